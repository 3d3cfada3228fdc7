"""The GL mesh pass: the G-buffer of placed triangle meshes by rasterisation (moderngl, the shared
context of :func:`texgraph.backends.gl.context`).

Corners are projected to clip space on the CPU in float64 with :func:`.camera.view_projection`
(so coverage depends only on the rasteriser), with near and far planes from the meshes' world
bounds.  The rasteriser only chooses the triangle: the fragment shader rebuilds the pixel's ray
from gl_FragCoord with the formula of :func:`.camera.rays`, in world space and (from the camera
frame carried into the mesh's object space in float64, so that no large world coordinate is
transformed in float32) in object space, and intersects it with the fragment's triangle (read by
gl_PrimitiveID from a float texture of the per-triangle data of :func:`.mesh.constants`) by the
Möller–Trumbore formula of :mod:`.meshcast`.  It writes gl_FragDepth = t / t_max, so the depth
test keeps the nearest t, to the depth buffer's resolution (24 bits: t_max·2⁻²⁴); closer ties go
to the triangle drawn first (meshes in order, triangles by index), as exact ties do on the CPU.
Where the rasteriser covers a pixel that the float32 intersection places a hair outside the
triangle, the plane hit is kept (coverage is the rasteriser's); fragments with t <= T_MIN or a
ray parallel to the plane are discarded.

A displaced object (texgraph/scene/displace.py) first runs :func:`displace_vertices`: its height
graph's GLSL in a vertex stage, one point per distinct vertex, the moved positions captured by
transform feedback; the mesh it then rasterises is built from them.  No other scene compiles it.

The outputs are :func:`.meshcast.keys` as RGBA32F textures, rows from the bottom as GL stores
them; more outputs than the driver's draw buffers (8 on llvmpipe, 9 keys with tangents) are
rendered in more than one pass over the same triangles, which the depth test resolves alike.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from ..backends import gltextures as texgl
from ..backends.gl import MAX_SIZE, context
from ..backends.glsl import Emitter, function_name, generate
from ..glsl import names
from ..inputs import ALL_INPUTS
from ..passes import effects
from .displace import HEIGHT
from .camera import Camera, view_projection
from .mesh import constants, tangents as mesh_tangents
from .meshcast import T_MIN, PlacedMesh, inverse, keys

WRAP = 4096  # texels per row of the per-triangle data texture

VERTEX = """#version 330 core
in vec4 tg_clip;
void main() { gl_Position = tg_clip; }
"""

# The shared part of the fragment shader (ASCII, as GLSL requires); OUTPUTS and WRITES are filled
# per pass.
FRAGMENT = """#version 330 core
uniform sampler2D tg_tri;
uniform int tg_stride;
uniform vec3 tg_eye, tg_right, tg_up, tg_forward;  // the camera, in world space
uniform vec3 tg_o_eye, tg_o_right, tg_o_up, tg_o_forward;  // the same, in the mesh's object space
uniform vec2 tg_resolution;
uniform float tg_k, tg_aspect, tg_half, tg_tmax, tg_index;
uniform int tg_ortho;
OUTPUTS
vec4 tg_fetch(int j) {
    int k = gl_PrimitiveID * tg_stride + j;
    return texelFetch(tg_tri, ivec2(k % WRAP, k / WRAP), 0);
}
vec3 tg_unit(vec3 x, vec3 fallback) {
    float n = length(x);
    return n >= 1e-6 ? x / n : fallback;
}
vec3 tg_perp(vec3 n) {  // Duff et al. 2017, as texgraph.scene.mesh.orthonormal_basis
    float s = n.z >= 0.0 ? 1.0 : -1.0;
    float a = -1.0 / (s + n.z);
    float b = n.x * n.y * a;
    return vec3(1.0 + s * n.x * n.x * a, s * b, -s * n.x);
}
void main() {
    // The pixel's ray, as texgraph.scene.camera.rays computes it, in world space (O, D) and, with
    // the same coefficients on the frame carried into object space, in object space (oo, dd): no
    // float32 transform of a large world point, and dd = inverse(A) D is not renormalised, so t is
    // the world t.
    vec2 n = (gl_FragCoord.xy / tg_resolution) * 2.0 - 1.0;
    vec3 O, D, oo, dd;
    if (tg_ortho == 1) {
        float x = n.x * (tg_half * tg_aspect), y = n.y * tg_half;
        O = tg_eye + x * tg_right + y * tg_up;
        D = tg_forward;
        oo = tg_o_eye + x * tg_o_right + y * tg_o_up;
        dd = tg_o_forward;
    } else {
        float x = n.x * (tg_k * tg_aspect), y = n.y * tg_k;
        vec3 d = tg_forward + x * tg_right + y * tg_up;
        float len = length(d);
        O = tg_eye;
        D = d / len;
        oo = tg_o_eye;
        dd = (tg_o_forward + x * tg_o_right + y * tg_o_up) / len;
    }
    // Moller-Trumbore in object space.
    vec3 p0 = tg_fetch(0).xyz, e1 = tg_fetch(1).xyz, e2 = tg_fetch(2).xyz;
    vec3 pvec = cross(dd, e2);
    float det = dot(e1, pvec);
    if (det == 0.0) discard;
    float r = 1.0 / det;
    vec3 tvec = oo - p0;
    float u = dot(tvec, pvec) * r;
    vec3 qvec = cross(tvec, e1);
    float v = dot(dd, qvec) * r;
    float t = dot(e2, qvec) * r;
    if (!(t > T_MIN)) discard;
    gl_FragDepth = clamp(t / tg_tmax, 0.0, 1.0);
    vec3 b = vec3(1.0 - u - v, u, v);
    vec3 fn = tg_fetch(8).xyz;
    vec3 nrm = tg_unit(b.x * tg_fetch(3).xyz + b.y * tg_fetch(4).xyz + b.z * tg_fetch(5).xyz, fn);
    vec4 uv01 = tg_fetch(6);
    vec2 uv = b.x * uv01.xy + b.y * uv01.zw + b.z * tg_fetch(7).xy;
WRITES
}
"""

VALUES = {  # each key's value in the shader
    "mesh_hit": "vec4(t, tg_index, float(gl_PrimitiveID), 1.0)",
    "mesh_position": "vec4(O + t * D, 0.0)",
    "mesh_object_position": "vec4(p0 + u * e1 + v * e2, 0.0)",
    "mesh_normal": "vec4(nrm, 0.0)",
    "mesh_face_normal": "vec4(fn, 0.0)",
    "mesh_uv": "vec4(uv, 0.0, 0.0)",
    "mesh_grad_u": "vec4(tg_fetch(9).xyz, 0.0)",
    "mesh_grad_v": "vec4(tg_fetch(10).xyz, 0.0)",
    "mesh_tangent": None,  # below: it needs a few statements
}
TANGENT = """    vec4 tc = b.x * tg_fetch(11) + b.y * tg_fetch(12) + b.z * tg_fetch(13);
    vec3 tt = tc.xyz - nrm * dot(nrm, tc.xyz);
    tg_out_{i} = vec4(tg_unit(tt, tg_perp(nrm)), tc.w >= 0.0 ? 1.0 : -1.0);
"""


def _shader(names: list[str]) -> str:
    outputs = "\n".join(f"layout(location = {i}) out vec4 tg_out_{i};" for i in range(len(names)))
    writes = "".join(TANGENT.format(i=i) if name == "mesh_tangent" else f"    tg_out_{i} = {VALUES[name]};\n"
                     for i, name in enumerate(names))
    return (FRAGMENT.replace("OUTPUTS", outputs).replace("WRITES", writes.rstrip("\n"))
            .replace("WRAP", str(WRAP)).replace("T_MIN", repr(float(T_MIN))))


@lru_cache(maxsize=8)
def _program(names: tuple[str, ...]):
    """The compiled program writing ``names`` (kept: every frame draws with the same few)."""
    return context().program(vertex_shader=VERTEX, fragment_shader=_shader(list(names)))


def triangle_data(pm: PlacedMesh, with_tangents: bool) -> np.ndarray:
    """The per-triangle texels ``(T, stride, 4)`` float32 the fragment shader reads: p0, e1, e2,
    the corner normals, the corner uvs (two texels), face normal, grad u, grad v, and with
    tangents the three corner tangents."""
    m = pm.mesh
    c = constants(m)
    T = m.count
    stride = 14 if with_tangents else 11
    data = np.zeros((T, stride, 4))
    for j, x in enumerate((c.p0, c.e1, c.e2, m.normals[:, 0], m.normals[:, 1], m.normals[:, 2])):
        data[:, j, :3] = x
    if m.uvs is not None:
        data[:, 6] = m.uvs[:, :2].reshape(T, 4)
        data[:, 7, :2] = m.uvs[:, 2]
    data[:, 8, :3], data[:, 9, :3], data[:, 10, :3] = c.face_normal, c.grad_u, c.grad_v
    if with_tangents:
        data[:, 11:14] = mesh_tangents(m)
    return data.astype(np.float32)


def _planes(placed: list[PlacedMesh], camera: Camera, aspect: float) -> tuple[float, float, float]:
    """(near, far, t_max) covering every mesh's world bounding box; near stays below the
    smallest visible t (``T_MIN``) where the meshes come that close."""
    r, u, f = camera.frame()
    eye = np.asarray(camera.eye, np.float64)
    corners = []
    for pm in placed:
        lo, hi = pm.mesh.bounds()
        box = np.array([[x, y, z, 1.0] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
        corners.append((box @ np.asarray(pm.matrix, np.float64).T)[:, :3])
    rel = np.concatenate(corners) - eye
    depth = rel @ f
    if camera.kind == "perspective":
        cos_corner = 1.0 / np.sqrt(1.0 + camera.tan_half ** 2 * (aspect ** 2 + 1.0))
        tmax = float(np.linalg.norm(rel, axis=1).max())
    else:
        cos_corner = 1.0
        tmax = float(depth.max())
    lowest = T_MIN * cos_corner * 0.5
    far = max(float(depth.max()) * 1.01, lowest * 4) + 1e-6
    near = max(float(depth.min()) * 0.5, lowest)
    return near, far, max(tmax * 1.01, T_MIN * 2) + 1e-6


def _set(program, name: str, value) -> None:
    if name in program:  # the driver may drop an unused uniform
        program[name].value = value


def gbuffer_textures(placed: list[PlacedMesh], camera: Camera, width: int, height: int,
                     tangents: bool = False) -> dict:
    """The G-buffer as RGBA32F textures of the shared context, one per key of
    :func:`.meshcast.keys` (rows from the bottom; read with texelFetch at gl_FragCoord).
    The caller releases them."""
    if not (0 < width <= MAX_SIZE and 0 < height <= MAX_SIZE):
        raise ValueError(f"image size {width}x{height} is outside 1..{MAX_SIZE}")
    placed = [pm for pm in placed if pm.mesh.count]
    inverses = [inverse(pm) for pm in placed]  # checked before anything is allocated
    ctx = context()
    names = list(keys(tangents))
    info = ctx.info
    per_pass = min(info["GL_MAX_DRAW_BUFFERS"], info["GL_MAX_COLOR_ATTACHMENTS"])
    out = {name: ctx.texture((width, height), 4, dtype="f4") for name in names}
    meshes = []
    try:
        fbo = ctx.framebuffer(color_attachments=[out["mesh_hit"]])
        fbo.clear(0.0, -1.0, -1.0, 0.0)  # the miss record
        fbo.release()
        others = [out[n] for n in names if n != "mesh_hit"]
        for i in range(0, len(others), per_pass):
            fbo = ctx.framebuffer(color_attachments=others[i:i + per_pass])
            fbo.clear(0.0, 0.0, 0.0, 0.0)
            fbo.release()
        if not placed:
            return out
        aspect = width / height
        near, far, tmax = _planes(placed, camera, aspect)
        vp = view_projection(camera, aspect, near, far)
        for pm, inv in zip(placed, inverses):  # uploads shared by every pass
            p = np.concatenate([pm.mesh.positions.reshape(-1, 3), np.ones((pm.mesh.count * 3, 1))], axis=1)
            clip = (p @ (vp @ np.asarray(pm.matrix, np.float64)).T).astype(np.float32)
            data = triangle_data(pm, tangents).reshape(-1, 4)
            rows = -(-len(data) // WRAP)
            padded = np.zeros((rows * WRAP, 4), np.float32)
            padded[:len(data)] = data
            tex = ctx.texture((WRAP, rows), 4, padded.tobytes(), dtype="f4")
            meshes.append((pm, ctx.buffer(clip.tobytes()), tex, inv))
        for i in range(0, len(names), per_pass):
            _pass(ctx, names[i:i + per_pass], out, meshes, camera, width, height, tmax, 14 if tangents else 11)
    except BaseException:
        for tex in out.values():
            tex.release()
        raise
    finally:
        for _, vbo, tex, _ in meshes:
            vbo.release()
            tex.release()
    return out


def _pass(ctx, names: list[str], out: dict, meshes: list, camera: Camera, width: int, height: int,
          tmax: float, stride: int) -> None:
    """Draw every mesh into the textures of ``names`` with a fresh depth buffer."""
    import moderngl

    program = _program(tuple(names))
    depth = ctx.depth_texture((width, height))
    fbo = ctx.framebuffer(color_attachments=[out[n] for n in names], depth_attachment=depth)
    r, u, f = camera.frame()
    try:
        for name, value in (("tg_eye", tuple(map(float, camera.eye))), ("tg_right", tuple(r)), ("tg_up", tuple(u)),
                            ("tg_forward", tuple(f)), ("tg_resolution", (float(width), float(height))),
                            ("tg_k", camera.tan_half), ("tg_aspect", width / height),
                            ("tg_half", camera.height / 2), ("tg_tmax", tmax),
                            ("tg_ortho", int(camera.kind == "orthographic")), ("tg_stride", stride), ("tg_tri", 0)):
            _set(program, name, value)
        fbo.use()
        ctx.viewport = (0, 0, width, height)
        depth_clear = ctx.framebuffer(depth_attachment=depth)
        depth_clear.clear(depth=1.0)
        depth_clear.release()
        fbo.use()
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<"
        for pm, vbo, tex, inv in meshes:
            _set(program, "tg_index", float(pm.index))
            a = inv[:3, :3]
            _set(program, "tg_o_eye", tuple(a @ np.asarray(camera.eye, np.float64) + inv[:3, 3]))
            for name, vec in (("tg_o_right", r), ("tg_o_up", u), ("tg_o_forward", f)):
                _set(program, name, tuple(a @ vec))
            tex.use(0)
            vao = ctx.vertex_array(program, [(vbo, "4f", "tg_clip")])
            vao.render(moderngl.TRIANGLES)
            vao.release()
        ctx.finish()
    finally:
        ctx.disable(moderngl.DEPTH_TEST)
        fbo.release()
        depth.release()


def gbuffer(placed: list[PlacedMesh], camera: Camera, width: int, height: int,
            tangents: bool = False) -> dict[str, np.ndarray]:
    """The G-buffer read back: every key of :func:`.meshcast.keys` as float32 ``(H·W, C)``, rows
    top first (the order of :func:`.camera.screen_uv`)."""
    textures = gbuffer_textures(placed, camera, width, height, tangents)
    widths = keys(tangents)
    try:
        result = {}
        for name, tex in textures.items():
            raw = np.frombuffer(tex.read(), np.float32).reshape(height, width, 4)[::-1]
            result[name] = np.ascontiguousarray(raw.reshape(-1, 4)[:, :widths[name]])
        return result
    finally:
        for tex in textures.values():
            tex.release()


# ---------------------------------------------------------------------------------------------
# The displacement vertex stage

DISPLACE_MAIN = """
in vec3 tg_a_position;
in vec3 tg_a_normal;
ATTRIBUTES
uniform float tg_scale;
out vec4 tg_displaced;
void main() {
LOCALS
    float h = CALL;
    if (isnan(h) || isinf(h)) h = 0.0;  // a non-finite height moves nothing (as on the CPU)
    tg_displaced = vec4(tg_a_position + (tg_scale * h) * tg_a_normal, h);
}
"""


def displace_shader(height) -> str:
    """The vertex shader displacing one vertex: the height graph's function (its uniforms,
    samplers and helpers) called on the vertex's attributes, zero derivative seeds."""
    prog = generate(height, "glsl330")
    inputs = prog.outputs[HEIGHT]
    attributes, locals_ = [], []
    for name in inputs:
        t = ALL_INPUTS[name][0].glsl
        if name in ("position", "normal"):
            locals_.append(f"    {t} {names.input(name)} = tg_a_{name};")
        elif name in ("uv", "world_position", "world_normal"):
            attributes.append(f"in {t} tg_a_{name};")
            locals_.append(f"    {t} {names.input(name)} = tg_a_{name};")
        else:  # a derivative seed: a vertex has no footprint
            locals_.append(f"    {t} {names.input(name)} = {t}(0.0);")
    call = f"{function_name(HEIGHT)}({', '.join(names.input(i) for i in inputs)})"
    main = (DISPLACE_MAIN.replace("ATTRIBUTES", "\n".join(attributes)).replace("LOCALS", "\n".join(locals_))
            .replace("CALL", call))
    return "#version 330 core\n" + prog.code + main


def displace_vertices(height, v, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The displaced positions ``(V, 3)`` and heights ``(V,)`` (float32) of the vertices ``v``
    (:class:`texgraph.scene.displace.Vertices`), computed by :func:`displace_shader` on GL."""
    import moderngl  # the GL binding, imported where GL is used (fast start-up of the other commands)

    ctx = context()
    V = len(v.position)
    owned = []
    program = ctx.program(vertex_shader=displace_shader(height), varyings=["tg_displaced"])
    try:
        for name, p in height.params.items():
            if name in height.used_params() and names.param(name) in program:
                value = tuple(p.default)
                program[names.param(name)].value = value[0] if len(value) == 1 else value
        slots = Emitter(height).slots()
        mipmapped = effects.textures_with_mips(height)
        uploads: dict = {}
        for unit, slot in enumerate(slots):
            tex = height.textures[slot.texture].texture
            key = (slot.texture, slot.hardware is not None and tex.kind == "cube")
            if key not in uploads:
                uploads[key] = texgl.upload(ctx, tex, hardware=key[1], mips=slot.texture in mipmapped)
                owned.append(uploads[key])
        for unit, slot in enumerate(slots):
            kind = height.textures[slot.texture].texture.kind
            uploads[(slot.texture, slot.hardware is not None and kind == "cube")].use(unit)
            if slot.hardware is not None:
                smp = texgl.make_sampler(ctx, kind, slot.hardware)
                owned.append(smp)
                smp.use(unit)
            _set(program, slot.glsl_name, unit)
        _set(program, "tg_scale", float(scale))
        content = []
        for name, arr in v.inputs().items():
            attr = f"tg_a_{name}"
            if attr in program:
                buf = ctx.buffer(np.ascontiguousarray(arr, np.float32).tobytes())
                owned.append(buf)
                content.append((buf, f"{arr.shape[1]}f", attr))
        out = ctx.buffer(reserve=max(V, 1) * 16)
        owned.append(out)
        vao = ctx.vertex_array(program, content)
        owned.append(vao)
        # A draw needs a complete framebuffer even with the rasteriser discarding (a headless
        # context has none of its own).
        target = ctx.texture((1, 1), 4, dtype="f4")
        owned.append(target)
        fbo = ctx.framebuffer(color_attachments=[target])
        owned.append(fbo)
        fbo.use()
        vao.transform(out, mode=moderngl.POINTS, vertices=V)
        ctx.finish()
        res = np.frombuffer(out.read(), np.float32).reshape(-1, 4)[:V]
        if slots:
            ctx.clear_samplers(0, len(slots))
        return res[:, :3].copy(), res[:, 3].copy()
    finally:
        for o in reversed(owned):
            o.release()
        program.release()
