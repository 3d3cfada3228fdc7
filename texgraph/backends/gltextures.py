"""Textures on GL (moderngl): uploading a texture with its own pyramid, the hardware sampler state
(on the texture object, or as a GL sampler object so one texture can be read several ways at once),
and sampling arbitrary coordinate arrays on GL with either GLSL path (for cross-checks and
benchmarks).  A cube map is a 2D array of six layers on the explicit path and a seamless GL cube
map on the hardware path.

Every level of the interpreter's pyramid is uploaded as RGBA32F (missing channels 0, alpha 1), so
both backends read the same working-space texels at every level; GL never builds its own mips.
moderngl has no mirrored-repeat or per-axis border state and cannot write the levels of 3D and
array textures, so those few calls go to GL directly (through EGL's ``eglGetProcAddress``).
"""
from __future__ import annotations

import ctypes
from functools import lru_cache
from typing import Sequence

import numpy as np

from ..textures import glsl
from ..textures.sampling import Sampler
from ..textures.texture import Texture
from .glcontext import VERTEX, context

_TARGET = {"1d": 0x0DE1, "2d": 0x0DE1, "3d": 0x806F, "2darray": 0x8C1A, "cube": 0x8C1A, "udim": 0x8C1A}
_CUBE_MAP, _CUBE_FACE0 = 0x8513, 0x8515  # GL_TEXTURE_CUBE_MAP, _POSITIVE_X (faces follow in GL order)
_CUBE_SEAMLESS = 0x884F  # GL_TEXTURE_CUBE_MAP_SEAMLESS
_WRAP_PARAMS = (0x2802, 0x2803, 0x8072)  # GL_TEXTURE_WRAP_S, _T, _R
_WRAP_GL = {"repeat": 0x2901, "mirror": 0x8370, "clamp": 0x812F, "border": 0x812D}
_MIN_FILTER, _MAG_FILTER, _BORDER_COLOR = 0x2801, 0x2800, 0x1004
_MAX_ANISOTROPY, _BASE_LEVEL, _MAX_LEVEL = 0x84FE, 0x813C, 0x813D
_NEAREST, _LINEAR = 0x2600, 0x2601
# (filter, mip) -> GL min filter
_MIN = {("nearest", "none"): 0x2600, ("bilinear", "none"): 0x2601,
        ("nearest", "nearest"): 0x2700, ("bilinear", "nearest"): 0x2701,
        ("nearest", "linear"): 0x2702, ("bilinear", "linear"): 0x2703}
HARDWARE_FILTERS = glsl.HARDWARE_FILTERS
_GRID = 256  # points per row of the coordinate textures in sample_gl


class _GL:
    """The handful of GL entry points moderngl does not wrap."""

    def __init__(self) -> None:
        egl = ctypes.CDLL("libEGL.so.1")
        egl.eglGetProcAddress.restype = ctypes.c_void_p
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]

        def fn(name: str, *args):
            address = egl.eglGetProcAddress(name.encode())
            if not address:
                raise RuntimeError(f"the GL driver has no {name}")
            return ctypes.CFUNCTYPE(None, *args)(address)

        u, i, f, p = ctypes.c_uint, ctypes.c_int, ctypes.c_float, ctypes.c_void_p
        self.tex_parameteri = fn("glTexParameteri", u, u, i)
        self.tex_parameterf = fn("glTexParameterf", u, u, f)
        self.tex_parameterfv = fn("glTexParameterfv", u, u, ctypes.POINTER(f))
        self.tex_sub_image_3d = fn("glTexSubImage3D", u, i, i, i, i, i, i, i, u, u, p)
        self.tex_sub_image_2d = fn("glTexSubImage2D", u, i, i, i, i, i, u, u, p)
        self.enable = fn("glEnable", u)
        self.sampler_parameteri = fn("glSamplerParameteri", u, u, i)
        self.sampler_parameterf = fn("glSamplerParameterf", u, u, f)
        self.sampler_parameterfv = fn("glSamplerParameterfv", u, u, ctypes.POINTER(f))


@lru_cache(maxsize=1)
def _gl() -> _GL:
    return _GL()


def _rgba(level: np.ndarray) -> np.ndarray:
    """``(slices, h, w, c)`` as contiguous float32 RGBA (missing channels 0, alpha 1)."""
    s, h, w, c = level.shape
    out = np.zeros((s, h, w, 4), dtype=np.float32)
    out[..., 3] = 1.0
    out[..., :c] = level
    return out


def upload(ctx, tex: Texture, hardware: bool = False, mips: bool = True):
    """A moderngl texture holding every level of ``tex`` (a 1D texture as a 2D one texel high; a
    cube map as a 2D array of its six faces, or with ``hardware`` as a GL cube map; a UDIM set as
    a 2D array of its tiles).  Without ``mips`` only level 0 (what no mip-mapped lookup reads needs
    no chain, texgraph/passes/effects.py)."""
    count = tex.level_count if mips else 1
    if hardware and tex.kind == "cube":
        return _upload_cube(ctx, tex, count)
    base = _rgba(tex.level(0))
    s, h, w, _ = base.shape
    if tex.kind in ("1d", "2d"):
        gltex = ctx.texture((w, h), 4, base[0].tobytes(), dtype="f4")
    elif tex.kind == "3d":
        gltex = ctx.texture3d((w, h, s), 4, base.tobytes(), dtype="f4")
    else:
        gltex = ctx.texture_array((w, h, s), 4, base.tobytes(), dtype="f4")
    gltex.build_mipmaps(0, count - 1)  # allocates every level; each is overwritten below
    target = _TARGET[tex.kind]
    gl = _gl()
    for d in range(1, count):
        level = _rgba(tex.level(d))
        if tex.kind in ("1d", "2d"):
            gltex.write(level[0].tobytes(), level=d)
        else:
            ls, lh, lw, _ = level.shape
            gltex.use(0)  # the raw calls act on the texture bound to the active unit
            gl.tex_sub_image_3d(target, d, 0, 0, 0, lw, lh, ls, 0x1908, 0x1406,  # GL_RGBA, GL_FLOAT
                                level.ctypes.data_as(ctypes.c_void_p))
    gltex.use(0)
    gl.tex_parameteri(target, _BASE_LEVEL, 0)
    gl.tex_parameteri(target, _MAX_LEVEL, count - 1)
    gl.tex_parameteri(target, _MIN_FILTER, 0x2700)  # texelFetch ignores filters; this keeps it complete
    gl.tex_parameteri(target, _MAG_FILTER, _NEAREST)
    return gltex


def _upload_cube(ctx, tex: Texture, count: int):
    """A GL cube map of ``tex``'s six faces at its first ``count`` levels (face f is GL's
    POSITIVE_X + f)."""
    base = _rgba(tex.level(0))
    n = base.shape[1]
    gltex = ctx.texture_cube((n, n), 4, base.tobytes(), dtype="f4")
    gltex.build_mipmaps(0, count - 1)  # allocates every level; each is overwritten below
    gl = _gl()
    gltex.use(0)
    for d in range(1, count):
        level = _rgba(tex.level(d))
        for f in range(6):
            face = np.ascontiguousarray(level[f])
            gl.tex_sub_image_2d(_CUBE_FACE0 + f, d, 0, 0, face.shape[1], face.shape[0], 0x1908, 0x1406,
                                face.ctypes.data_as(ctypes.c_void_p))
    gl.tex_parameteri(_CUBE_MAP, _BASE_LEVEL, 0)
    gl.tex_parameteri(_CUBE_MAP, _MAX_LEVEL, count - 1)
    gl.tex_parameteri(_CUBE_MAP, _MIN_FILTER, 0x2700)
    gl.tex_parameteri(_CUBE_MAP, _MAG_FILTER, _NEAREST)
    return gltex


def _state(kind: str, sampler: Sampler) -> list[tuple[int, int | float | tuple[float, ...]]]:
    """The GL parameters of ``sampler``'s hardware state: (pname, value) pairs, an int for
    ``glTex/SamplerParameteri``, a float for ``...f`` and a tuple for ``...fv``."""
    if sampler.filter not in HARDWARE_FILTERS:
        raise ValueError(f"the hardware sampler has no '{sampler.filter}' interpolation; "
                         f"it has {', '.join(HARDWARE_FILTERS)}")
    state: list[tuple[int, int | float | tuple[float, ...]]] = []
    if kind != "cube":  # a cube map is seamless, with no wrap or border
        # a 1D texture is 2D one texel high: clamped in v
        wraps = sampler.wraps(1) + ("clamp",) if kind == "1d" else sampler.wraps(3 if kind == "3d" else 2)
        state += [(param, _WRAP_GL[w]) for param, w in zip(_WRAP_PARAMS, wraps)]
        state.append((_BORDER_COLOR, tuple(float(c) for c in sampler.border)))
    state += [(_MIN_FILTER, _MIN[(sampler.filter, sampler.mip)]),
              (_MAG_FILTER, _NEAREST if sampler.filter == "nearest" else _LINEAR),
              (_MAX_ANISOTROPY, float(sampler.anisotropy))]
    return state


def _set_state(setters: tuple, target: int, state: list) -> None:
    seti, setf, setfv = setters
    for pname, value in state:
        if isinstance(value, tuple):
            setfv(target, pname, (ctypes.c_float * len(value))(*value))
        elif isinstance(value, float):
            setf(target, pname, value)
        else:
            seti(target, pname, value)


def apply_sampler(gltex, kind: str, sampler: Sampler) -> None:
    """Set ``gltex``'s sampler state for the hardware path: wrap per axis (and the border colour),
    min/mag filter with the mip mode, and anisotropy ``a_max``."""
    gl = _gl()
    state = _state(kind, sampler)
    gltex.use(0)
    if kind == "cube":  # seamless (moderngl turns it on; so do we)
        gl.enable(_CUBE_SEAMLESS)
    _set_state((gl.tex_parameteri, gl.tex_parameterf, gl.tex_parameterfv),
               _CUBE_MAP if kind == "cube" else _TARGET[kind], state)


def make_sampler(ctx, kind: str, sampler: Sampler):
    """A GL sampler object (moderngl ``Sampler``) holding ``sampler``'s hardware state, so that
    one texture can be read with several states at once, each on its own unit (GL 3.3 keeps
    sampler state on the texture object otherwise).  Bind it with ``.use(unit)``."""
    gl = _gl()
    state = _state(kind, sampler)
    if kind == "cube":
        gl.enable(_CUBE_SEAMLESS)
    smp = ctx.sampler()
    _set_state((gl.sampler_parameteri, gl.sampler_parameterf, gl.sampler_parameterfv), smp._glo, state)  # moderngl keeps the GL name private
    return smp


_COORD = {"1d": "c.x", "2d": "c.xy", "3d": "c.xyz", "2darray": "c.xyz", "cube": "c.xyz"}
_DERIV = {"1d": ".x", "2d": ".xy", "3d": ".xyz", "2darray": ".xy", "cube": ".xyz"}
_WRAP_UNIFORM = {"1d": "tg_wrap.x", "2d": "tg_wrap.xy", "3d": "tg_wrap", "2darray": "tg_wrap.xy",
                 "cube": "tg_wrap.x"}


def shader(kind: str, hardware: bool) -> str:
    """The fragment shader of :func:`sample_gl`: pixel k samples the texture at the coordinates and
    derivatives stored in pixel k of three float textures; the modes are uniforms."""
    modes = {"wrap": _WRAP_UNIFORM[kind], "filter": "tg_filter", "mip": "tg_mip",
             "anisotropy": "tg_amax", "border": "tg_border"}
    expr = glsl.call(kind, "tg_tex", _COORD[kind], "a" + _DERIV[kind], "b" + _DERIV[kind], modes,
                     "tg_levels", hardware)
    return f"""#version 330 core
uniform sampler2D tg_coords;
uniform sampler2D tg_dx;
uniform sampler2D tg_dy;
uniform {(glsl.HARDWARE_SAMPLER_TYPE if hardware else glsl.SAMPLER_TYPE)[kind]} tg_tex;
uniform int tg_levels;
uniform ivec3 tg_wrap;
uniform int tg_filter;
uniform int tg_mip;
uniform int tg_amax;
uniform vec4 tg_border;
out vec4 tg_result;

{glsl.source(glsl.helper(kind, hardware))}
void main() {{
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 c = texelFetch(tg_coords, p, 0);
    vec4 a = texelFetch(tg_dx, p, 0);
    vec4 b = texelFetch(tg_dy, p, 0);
    tg_result = {expr};
}}
"""


@lru_cache(maxsize=16)
def _program(ctx, kind: str, hardware: bool):
    program = ctx.program(vertex_shader=VERTEX, fragment_shader=shader(kind, hardware))
    return program, ctx.vertex_array(program, [])


def _set(program, name: str, value) -> None:
    if name in program:  # the driver drops uniforms a path does not read
        program[name].value = value


def sample_gl(tex: Texture, sampler: Sampler, coords: Sequence, dx: Sequence | None = None,
              dy: Sequence | None = None, *, hardware: bool = False) -> np.ndarray:
    """:func:`texgraph.textures.sampling.sample` on GL: the explicit GLSL path, or with
    ``hardware`` the GL sampler.  Same arguments and result shape; float32.  Points of a 2D array
    are drawn as that grid (row 0 at the bottom), so that neighbouring points share pixel quads,
    as a real mapping's do; any other shape is drawn in rows of 256."""
    ctx = context()
    dims = {"1d": 1, "2d": 2, "3d": 3, "2darray": 2, "cube": 3}[tex.kind]
    zeros = [0.0] * dims
    dx, dy = list(dx if dx is not None else zeros), list(dy if dy is not None else zeros)
    arrays = np.broadcast_arrays(*[np.asarray(a, dtype=np.float32) for a in list(coords) + dx + dy])
    shape = arrays[0].shape
    flat = [a.reshape(-1) for a in arrays]
    count = flat[0].shape[0]
    if len(shape) == 2:  # a 2D grid keeps its layout: neighbours in it are neighbours on screen
        h, w = shape
    else:
        w = min(max(count, 1), _GRID)
        h = -(-count // w) or 1
    ncoords = len(coords)

    def grid(parts: list[np.ndarray]) -> bytes:
        g = np.zeros((w * h, 4), dtype=np.float32)
        for k, part in enumerate(parts):
            g[:count, k] = part
        return g.tobytes()

    inputs = [ctx.texture((w, h), 4, grid(flat[:ncoords]), dtype="f4"),
              ctx.texture((w, h), 4, grid(flat[ncoords:ncoords + dims]), dtype="f4"),
              ctx.texture((w, h), 4, grid(flat[ncoords + dims:]), dtype="f4")]
    gltex = upload(ctx, tex, hardware)
    target = ctx.texture((w, h), 4, dtype="f4")
    fbo = ctx.framebuffer(color_attachments=[target])
    try:
        if hardware:
            apply_sampler(gltex, tex.kind, sampler)
        program, vao = _program(ctx, tex.kind, hardware)
        for unit, (name, t) in enumerate(zip(("tg_coords", "tg_dx", "tg_dy", "tg_tex"), inputs + [gltex])):
            t.use(unit)
            _set(program, name, unit)
        codes = glsl.WRAP_CODE
        wraps = [codes[x] for x in sampler.wraps(1 if tex.kind == "cube" else dims)]
        wraps += [codes["clamp"]] * (3 - len(wraps))
        _set(program, "tg_levels", tex.level_count)
        _set(program, "tg_wrap", tuple(wraps))
        _set(program, "tg_filter", glsl.FILTER_CODE[sampler.filter])
        _set(program, "tg_mip", glsl.MIP_CODE[sampler.mip])
        _set(program, "tg_amax", sampler.anisotropy)
        _set(program, "tg_border", tuple(float(c) for c in sampler.border))
        fbo.use()
        ctx.viewport = (0, 0, w, h)
        vao.render(mode=ctx.TRIANGLES, vertices=3)
        out = np.frombuffer(fbo.read(components=4, dtype="f4"), dtype=np.float32).reshape(-1, 4)
    finally:
        fbo.release()
        target.release()
        gltex.release()
        for t in inputs:
            t.release()
    return np.ascontiguousarray(out[:count, :tex.channels]).reshape(shape + (tex.channels,))

