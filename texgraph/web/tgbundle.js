// tgbundle.js: load a texgraph bundle (its essl300.json manifest, the complete shader and the
// texture levels it names) and draw it with WebGL2. Reads only the bundle; docs/embedding.md is
// the contract this follows. The same module drives `texgraph preview`'s page.

const VERTEX = `#version 300 es
void main() {
    vec2 p = vec2[3](vec2(-1.0, -1.0), vec2(3.0, -1.0), vec2(-1.0, 3.0))[gl_VertexID];
    gl_Position = vec4(p, 0.0, 1.0);
}`;

// Shows one float output on the canvas: colour outputs sRGB-encoded, data as it is, clamped.
const DISPLAY = `#version 300 es
precision highp float;
uniform highp sampler2D tg_image;
uniform int tg_colour;
uniform int tg_width;
out vec4 tg_shown;
void main() {
    vec4 v = texelFetch(tg_image, ivec2(gl_FragCoord.xy), 0);
    vec3 c = tg_width == 1 ? v.rrr : v.rgb;
    if (tg_colour == 1) {
        c = clamp(c, 0.0, 1.0);
        c = mix(c * 12.92, 1.055 * pow(c, vec3(1.0 / 2.4)) - 0.055, step(0.0031308, c));
    }
    tg_shown = vec4(clamp(c, 0.0, 1.0), 1.0);
}`;

const WIDTH = { float: 1, vec2: 2, vec3: 3, vec4: 4 };

// An uncompressed scanline OpenEXR file of FLOAT channels (what `texgraph bundle` writes) as
// RGBA float32 rows in file order: the first scanline first (for a bundle: GL's first row).
export function parseEXR(buffer) {
  const dv = new DataView(buffer);
  if (dv.getUint32(0, true) !== 20000630) throw new Error('not an OpenEXR file');
  let p = 8;
  const text = () => { let s = ''; while (dv.getUint8(p)) s += String.fromCharCode(dv.getUint8(p++)); p++; return s; };
  const header = {};
  for (let name = text(); name; name = text()) {
    text();  // the attribute's type
    const size = dv.getUint32(p, true); p += 4;
    const end = p + size;
    if (name === 'channels') {
      header.channels = [];
      while (dv.getUint8(p)) { const c = text(); header.channels.push({ name: c, type: dv.getInt32(p, true) }); p += 16; }
    } else if (name === 'dataWindow') {
      header.window = [0, 1, 2, 3].map(i => dv.getInt32(p + 4 * i, true));
    } else if (name === 'compression') {
      header.compression = dv.getUint8(p);
    }
    p = end;
  }
  if (header.compression !== 0) throw new Error('EXR: only uncompressed files are read here');
  const [x0, y0, x1, y1] = header.window;
  const width = x1 - x0 + 1, height = y1 - y0 + 1;
  const slot = { R: 0, G: 1, B: 2, A: 3 };
  const data = new Float32Array(width * height * 4);
  for (let k = 0; k < height; k++) {
    let q = Number(dv.getBigUint64(8 * k + p, true));  // the line offset table
    const y = dv.getInt32(q, true) - y0; q += 8;       // y, then the byte count
    for (const c of header.channels) {                 // channels in the file's (sorted) order
      if (c.type !== 2) throw new Error('EXR: only FLOAT channels are read here');
      const j = slot[c.name];
      for (let x = 0; x < width; x++, q += 4) if (j !== undefined) data[(y * width + x) * 4 + j] = dv.getFloat32(q, true);
    }
  }
  return { width, height, data };
}

async function fetchOk(url, kind) {
  const response = await fetch(url);
  if (!response.ok) throw new Error(`cannot load ${url}: ${response.status}`);
  return kind === 'json' ? response.json() : kind === 'text' ? response.text() : response.arrayBuffer();
}

// The manifest, the complete shader and every texture level, fetched relative to the manifest.
export async function loadBundle(manifestUrl) {
  const base = new URL(manifestUrl, location.href);
  const manifest = await fetchOk(base, 'json');
  const shader = await fetchOk(new URL(manifest.glsl.files.standalone, base), 'text');
  const levels = {};
  for (const s of manifest.samplers) {
    levels[s.glsl_name] = await Promise.all(s.texture.levels.map(
      async lv => parseEXR(await fetchOk(new URL(lv.file, base), 'bytes')).data));
  }
  return { manifest, shader, levels };
}

function compile(gl, vertex, fragment) {
  const program = gl.createProgram();
  for (const [type, source] of [[gl.VERTEX_SHADER, vertex], [gl.FRAGMENT_SHADER, fragment]]) {
    const s = gl.createShader(type);
    gl.shaderSource(s, source);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(`shader: ${gl.getShaderInfoLog(s)}`);
    gl.attachShader(program, s);
  }
  gl.linkProgram(program);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new Error(`link: ${gl.getProgramInfoLog(program)}`);
  return program;
}

// A texture as the manifest says: every level it lists, its sampler state, nothing generated.
function upload(gl, t, levels) {
  for (const need of t.requires) {  // extensions are enabled by asking for them
    const ext = need.split(' ')[0];
    if (/^(OES|EXT)_/.test(ext) && !gl.getExtension(ext)) throw new Error(`the texture needs ${need}`);
  }
  const target = gl[t.target];
  const tex = gl.createTexture();
  gl.bindTexture(target, tex);
  gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
  t.levels.forEach((lv, i) => {
    const [w, h] = lv.size, data = levels[i];
    if (t.target === 'TEXTURE_2D') {
      gl.texImage2D(target, lv.level, gl.RGBA32F, w, h, 0, gl.RGBA, gl.FLOAT, data);
    } else if (t.target === 'TEXTURE_CUBE_MAP') {
      for (let f = 0; f < 6; f++) {
        gl.texImage2D(gl.TEXTURE_CUBE_MAP_POSITIVE_X + f, lv.level, gl.RGBA32F, w, h, 0, gl.RGBA, gl.FLOAT,
                      data.subarray(f * w * h * 4, (f + 1) * w * h * 4));
      }
    } else {
      gl.texImage3D(target, lv.level, gl.RGBA32F, w, h, lv.depth ?? t.layers, 0, gl.RGBA, gl.FLOAT, data);
    }
  });
  const s = t.sampler_state;
  gl.texParameteri(target, gl.TEXTURE_BASE_LEVEL, s.base_level);
  gl.texParameteri(target, gl.TEXTURE_MAX_LEVEL, s.max_level);
  gl.texParameteri(target, gl.TEXTURE_MIN_FILTER, gl[s.min_filter]);
  gl.texParameteri(target, gl.TEXTURE_MAG_FILTER, gl[s.mag_filter]);
  for (const [key, pname] of [['wrap_s', gl.TEXTURE_WRAP_S], ['wrap_t', gl.TEXTURE_WRAP_T], ['wrap_r', gl.TEXTURE_WRAP_R]]) {
    if (s[key] === undefined) continue;
    if (gl[s[key]] === undefined) throw new Error(`WebGL2 has no ${s[key]}`);
    gl.texParameteri(target, pname, gl[s[key]]);
  }
  const aniso = gl.getExtension('EXT_texture_filter_anisotropic');
  if (s.max_anisotropy > 1 && aniso) gl.texParameterf(target, aniso.TEXTURE_MAX_ANISOTROPY_EXT, s.max_anisotropy);
  return { target, tex };
}

function setUniform(gl, loc, glslType, value) {
  const v = Array.isArray(value) ? value.map(Number) : [Number(value)];
  const n = v.length;
  if (glslType.startsWith('vec') || glslType === 'float') gl[`uniform${n}fv`](loc, v);
  else gl[`uniform${n}iv`](loc, v.map(x => Math.trunc(x)));  // int, bool and their vectors
}

export class Renderer {
  constructor(gl, bundle, width, height) {
    if (!gl.getExtension('EXT_color_buffer_float')) throw new Error('WebGL2 cannot render to float targets here');
    const m = this.manifest = bundle.manifest;
    this.gl = gl; this.width = width; this.height = height;
    this.program = compile(gl, VERTEX, bundle.shader);
    this.display = compile(gl, VERTEX, DISPLAY);
    this.vao = gl.createVertexArray();
    this.values = Object.fromEntries(m.uniforms.map(u => [u.name, u.default]));
    this.textures = m.samplers.map(s => upload(gl, s.texture, bundle.levels[s.glsl_name]));
    this.fbo = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.fbo);
    this.targets = m.standalone.fragment_outputs.map(o => {
      const t = gl.createTexture();
      gl.bindTexture(gl.TEXTURE_2D, t);
      gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA32F, width, height);
      gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0 + o.location, gl.TEXTURE_2D, t, 0);
      return t;
    });
    gl.drawBuffers(m.standalone.fragment_outputs.map(o => gl.COLOR_ATTACHMENT0 + o.location));
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  set(name, value) { this.values[name] = value; }

  draw() {
    const gl = this.gl, m = this.manifest;
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.fbo);
    gl.viewport(0, 0, this.width, this.height);
    gl.useProgram(this.program);
    for (const u of m.uniforms) setUniform(gl, gl.getUniformLocation(this.program, u.glsl_name), u.glsl_type, this.values[u.name]);
    m.samplers.forEach((s, unit) => {
      gl.activeTexture(gl.TEXTURE0 + unit);
      gl.bindTexture(this.textures[unit].target, this.textures[unit].tex);
      gl.uniform1i(gl.getUniformLocation(this.program, s.glsl_name), unit);
    });
    gl.uniform2f(gl.getUniformLocation(this.program, m.standalone.resolution.glsl_name), this.width, this.height);
    gl.bindVertexArray(this.vao);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  // An output's float RGBA pixels, rows in GL order (the first is the bottom one).
  read(output) {
    const gl = this.gl;
    const o = this.manifest.standalone.fragment_outputs.find(f => f.output === output);
    if (!o) throw new Error(`no output '${output}'`);
    const pixels = new Float32Array(this.width * this.height * 4);
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, this.fbo);
    gl.readBuffer(gl.COLOR_ATTACHMENT0 + o.location);
    gl.readPixels(0, 0, this.width, this.height, gl.RGBA, gl.FLOAT, pixels);
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, null);
    return pixels;
  }

  // Draws an output on the canvas (the default framebuffer).
  show(output) {
    const gl = this.gl;
    const k = this.manifest.standalone.fragment_outputs.findIndex(f => f.output === output);
    if (k < 0) throw new Error(`no output '${output}'`);
    const type = this.manifest.outputs.find(o => o.name === output);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    gl.viewport(0, 0, gl.drawingBufferWidth, gl.drawingBufferHeight);
    gl.useProgram(this.display);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, this.targets[k]);
    gl.uniform1i(gl.getUniformLocation(this.display, 'tg_image'), 0);
    gl.uniform1i(gl.getUniformLocation(this.display, 'tg_colour'), type.type === 'color' || type.type === 'rgba' ? 1 : 0);
    gl.uniform1i(gl.getUniformLocation(this.display, 'tg_width'), WIDTH[type.glsl_type]);
    gl.bindVertexArray(this.vao);
    gl.drawArrays(gl.TRIANGLES, 0, 3);
  }

  dispose() {
    const gl = this.gl;
    for (const t of this.textures) gl.deleteTexture(t.tex);
    for (const t of this.targets) gl.deleteTexture(t);
    gl.deleteFramebuffer(this.fbo);
    gl.deleteProgram(this.program);
    gl.deleteProgram(this.display);
    gl.deleteVertexArray(this.vao);
  }
}
