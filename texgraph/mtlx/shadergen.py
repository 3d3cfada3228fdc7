"""MaterialX's own GLSL for a document's output, rendered on texgraph's GL context: the third
evaluator of ``mtlx-crosscheck`` and the reference of the bit-for-bit noise tests.

The pixel shader is MaterialX ShaderGen's (``GlslShaderGenerator``, its colour management on),
unchanged except for where its geometric inputs come from: MaterialX reads them from its vertex
shader's ``VertexData`` block, which interpolation would make differ from texgraph's bake inputs
by rounding; here the block becomes a global set at the top of ``main`` from ``gl_FragCoord``
exactly as texgraph's standalone shader computes its inputs (uv = gl_FragCoord.xy / resolution,
position = (u, v, 0), normal (0, 0, 1)), so both evaluate the same points.  Textures are read
with OpenImageIO and uploaded with mipmaps and the sampler state MaterialX's renderer gives the
image node's uniforms (address modes, filter type, default colour as the border).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..backends.glcontext import VERTEX, context
from ..backends.gltextures import apply_sampler
from ..diagnostics import CompileError, Diagnostic
from ..textures.sampling import Sampler
from . import materialx
from .reader import Document, stdlib

# MaterialX's vertex data → texgraph's bake inputs (texgraph/inputs.py), in GLSL
VERTEX_DATA = {"texcoord_0": "tg_uv", "positionObject": "vec3(tg_uv, 0.0)", "positionWorld": "vec3(tg_uv, 0.0)",
               "normalObject": "vec3(0.0, 0.0, 1.0)", "normalWorld": "vec3(0.0, 0.0, 1.0)",
               "tangentObject": "vec3(1.0, 0.0, 0.0)", "tangentWorld": "vec3(1.0, 0.0, 0.0)",
               "bitangentObject": "vec3(0.0, 1.0, 0.0)", "bitangentWorld": "vec3(0.0, 1.0, 0.0)"}
_BLOCK = re.compile(r"in VertexData\s*\{(.*?)\}\s*vd;", re.S)
_MAIN = re.compile(r"void main\(\)\s*\{")
# GLTextureHandler asks for 16x anisotropy; the reference takes the document's isotropic trilinear
# filter instead, so it is not one GPU's anisotropy rule (llvmpipe's EWA blurs a 2x minified checker
# by 0.43 where trilinear keeps it sharp).
MATERIALX_ANISOTROPY = 1


@dataclass
class Shader:
    """MaterialX's pixel shader for one output, as rendered here, and its textures."""

    source: str
    textures: dict[str, str]  # sampler uniform → image file
    size: int  # bytes of MaterialX's own pixel shader
    sampling: dict[str, Sampler] = field(default_factory=dict)  # sampler uniform → its image's sampling


# MaterialX's ImageSamplingProperties enums (its image node's uniforms) → texgraph's sampler names
_ADDRESS = {0: "border", 1: "clamp", 2: "repeat", 3: "mirror"}


def _sampling(values: dict[str, object], variable: str) -> Sampler:
    """The sampling MaterialX's renderer (GLTextureHandler::bindImage) gives the image whose
    filename uniform is ``variable``: its node's address modes (constant: clamp to the border in
    its default colour), trilinear filtering but nearest-of-nearest for 'closest' (anisotropy:
    :data:`MATERIALX_ANISOTROPY`)."""
    prefix = variable[:-len("file")] if variable.endswith("file") else variable + "_"
    wrap = tuple(_ADDRESS.get(int(values.get(prefix + axis, 2)), "repeat") for axis in ("uaddressmode", "vaddressmode"))
    closest = int(values.get(prefix + "filtertype", 1)) == 0
    default = values.get(prefix + "default")
    comps = [float(c) for c in str(default).split(",")] if default is not None else [0.0]
    border = tuple((comps * 4)[:4] if len(comps) == 1 else (comps + [1.0] * 4)[:4])
    return Sampler("nearest" if closest else "bilinear", "nearest" if closest else "linear", wrap,
                   MATERIALX_ANISOTROPY, border)


def _generator():
    mx = materialx()
    from MaterialX import PyMaterialXGenGlsl as gg, PyMaterialXGenShader as gs
    gen = gg.GlslShaderGenerator.create()
    ctx = gs.GenContext(gen)
    ctx.registerSourceCodeSearchPath(mx.getDefaultDataSearchPath())
    cms = gs.DefaultColorManagementSystem.create(gen.getTarget())
    cms.loadLibrary(stdlib())
    gen.setColorManagementSystem(cms)
    opts = ctx.getOptions()
    opts.targetColorSpaceOverride = "lin_rec709"
    opts.hwSrgbEncodeOutput = False
    opts.fileTextureVerticalFlip = False
    return gen, ctx, gs


def generate(document: Document, element) -> Shader:
    """MaterialX's GLSL for ``element`` (a node graph output, a node, a material), patched to read
    texgraph's bake inputs."""
    gen, ctx, gs = _generator()
    try:
        shader = gen.generate("tg_mx", element, ctx)
    except Exception as e:  # ShaderGen raises its own exception types
        raise CompileError(Diagnostic(f"MaterialX's GLSL generator failed for '{element.getNamePath()}': {e}",
                                      document.span(element))) from None
    code = shader.getSourceCode(gs.PIXEL_STAGE)
    size = len(code.encode())
    block = _BLOCK.search(code)
    assigns = ["vec2 tg_uv = gl_FragCoord.xy / tg_mx_resolution;"]
    if block:
        fields = re.findall(r"(\w+)\s+(\w+)\s*;", block.group(1))
        for gtype, fname in fields:
            if fname not in VERTEX_DATA:
                raise CompileError(Diagnostic(f"MaterialX's shader reads the geometric input '{fname}', which a "
                                              "texgraph bake does not have", document.span(element)))
            assigns.append(f"vd.{fname} = {VERTEX_DATA[fname]};")
        decl = "struct VertexData {" + block.group(1) + "};\nVertexData vd;\n"
        code = code[:block.start()] + decl + code[block.end():]
    code = code.replace("#version 400", "#version 400\nuniform vec2 tg_mx_resolution;", 1)
    m = _MAIN.search(code)
    code = code[:m.end()] + "\n    " + "\n    ".join(assigns) + code[m.end():]
    textures: dict[str, str] = {}
    values: dict[str, object] = {}
    stage = shader.getStage(gs.PIXEL_STAGE)
    for block_name in ("PublicUniforms", "PrivateUniforms"):
        try:
            uniforms = stage.getUniformBlock(block_name)
        except Exception:
            continue
        for i in range(uniforms.size()):
            port = uniforms[i]
            if port.getValue() is None:
                continue
            values[port.getVariable()] = port.getValue().getValueString()
            if port.getType().getName() == "filename":
                textures[port.getVariable()] = port.getValue().getValueString()
    return Shader(code, textures, size, {v: _sampling(values, v) for v in textures})


def _upload(ctx, path: Path, sampling: Sampler):
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(str(path))
    pixels = buf.get_pixels(oiio.FLOAT)
    if pixels is None or buf.has_error:
        raise CompileError(Diagnostic(f"cannot read the image {path}: {buf.geterror()}", None))
    h, w = pixels.shape[:2]
    c = pixels.shape[2] if pixels.ndim == 3 else 1
    rgba = np.zeros((h, w, 4), np.float32)
    rgba[..., :min(c, 4)] = pixels.reshape(h, w, c)[..., :4]
    if c == 1:
        rgba[..., 1] = rgba[..., 2] = rgba[..., 0]
    if c < 4:
        rgba[..., 3] = 1.0
    tex = ctx.texture((w, h), 4, np.ascontiguousarray(rgba[::-1]).tobytes(), dtype="f4")
    tex.build_mipmaps()
    apply_sampler(tex, "2d", sampling)
    # MaterialX magnifies linearly even for 'closest' (the min filter as apply_sampler set it)
    tex.filter = (ctx.NEAREST_MIPMAP_NEAREST if sampling.filter == "nearest" else ctx.LINEAR_MIPMAP_LINEAR, ctx.LINEAR)
    return tex


def render(document: Document, element, width: int, height: int) -> np.ndarray:
    """MaterialX's GLSL of ``element`` rendered at ``width``×``height``: (H, W, 4) float32, row 0 at
    the top (as texgraph's renderers give images)."""
    shader = generate(document, element)
    ctx = context()
    try:
        program = ctx.program(vertex_shader=VERTEX, fragment_shader=shader.source)
    except Exception as e:
        raise CompileError(Diagnostic(f"MaterialX's GLSL for '{element.getNamePath()}' did not compile here: "
                                      f"{str(e).splitlines()[0] if str(e) else e}", document.span(element))) from None
    owned = []
    try:
        if "tg_mx_resolution" in program:
            program["tg_mx_resolution"].value = (float(width), float(height))
        unit = 0
        for uniform, file in shader.textures.items():
            if uniform not in program:
                continue
            tex = _upload(ctx, Path(document.path).parent / file, shader.sampling[uniform])
            owned.append(tex)
            tex.use(unit)
            program[uniform].value = unit
            unit += 1
        target = ctx.texture((width, height), 4, dtype="f4")
        fbo = ctx.framebuffer(color_attachments=[target])
        owned += [target, fbo]
        vao = ctx.vertex_array(program, [])
        owned.append(vao)
        fbo.use()
        ctx.viewport = (0, 0, width, height)
        vao.render(mode=ctx.TRIANGLES, vertices=3)
        data = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype=np.float32).reshape(height, width, 4)
        return data[::-1].copy()
    finally:
        for o in owned:
            o.release()
        program.release()
