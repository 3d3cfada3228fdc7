"""The GLSL side of texture sampling: which helper of ``texgraph/glsl/texture.glsl`` samples which
kind of texture, the integer codes of the modes, and the call expression.

Two paths, one signature style:

* **explicit** (the default): ``tg_texture_sample_<kind>(t, levels, coord, dx, dy, wrap, filter, mip,
  a_max, border)`` computes the interpreter's taps with ``texelFetch`` and its weights, in its
  order, so the float32 interpreter and GLSL agree to float rounding.  ``levels`` is the number of
  mip levels uploaded (GLSL 3.30 and ESSL 3.00 cannot query it).
* **hardware**: ``tg_texture_hw_<kind>(t, coord, dx, dy, wrap)`` is ``textureGrad`` with the GL sampler
  state of :func:`texgraph.backends.gltextures.apply_sampler` (or a sampler object of
  :func:`texgraph.backends.gltextures.make_sampler`, as the GL runner binds ``sample(..., hardware: true)``).  Only nearest and bilinear interpolation
  exist there; clamp to border needs desktop GL or ES 3.2, and linear filtering of float32 textures
  needs ``OES_texture_float_linear`` on ES.

A cube map is a ``sampler2DArray`` of six layers in GL's face order on the explicit path
(``tg_texture_sample_cube(t, levels, dir, dx, dy, filter, mip, a_max)``: seamless taps need a
``texelFetch`` of any face, and cube maps have no wrap or border); the hardware path's
``samplerCube`` is ``tg_texture_hw_cube(t, dir, dx, dy)``.

A UDIM set is a ``sampler2DArray`` of one layer per tile on the explicit path:
``tg_texture_sample_udim(t, levels, uv, dx, dy, layer, filter, mip, a_max)`` samples layer
``layer`` at ``fract(uv)`` with clamp to edge (0 in every channel for ``layer`` −1), and the call
finds the layer in the set's tile table, a constant array the emitter declares
(:func:`udim_layer`).  It has no hardware path.

A 1D texture is a ``sampler2D`` one texel high (ESSL has no ``sampler1D``): the call passes
``vec2(u, 0.5)``, ``vec2(du, 0.0)`` and wrap clamp to edge in v.  Under ESSL 3.00 a shader that
declares a ``sampler3D`` or ``sampler2DArray`` must give it a precision (:data:`ESSL_PRECISION`).
"""
from __future__ import annotations

from .. import glsl as library
from ..types import BY_NAME
from . import udim
from .sampling import FILTERS, MIPS, WRAPS, Sampler

WRAP_CODE = {name: i for i, name in enumerate(WRAPS)}
FILTER_CODE = {name: i for i, name in enumerate(FILTERS)}
MIP_CODE = {name: i for i, name in enumerate(MIPS)}
SAMPLER_TYPE = {"1d": "sampler2D", "2d": "sampler2D", "3d": "sampler3D", "2darray": "sampler2DArray",
                "cube": "sampler2DArray", "udim": "sampler2DArray"}
HARDWARE_SAMPLER_TYPE = {**SAMPLER_TYPE, "cube": "samplerCube"}
_SUFFIX = {"1d": "2d", "2d": "2d", "3d": "3d", "2darray": "2darray", "cube": "cube", "udim": "udim"}
_AXES = {"1d": 1, "2d": 2, "3d": 3, "2darray": 2, "cube": 1, "udim": 2}  # cube maps and UDIM sets ignore wrap
HARDWARE_FILTERS = ("nearest", "bilinear")  # the interpolations a GL sampler has
ESSL_PRECISION = "precision highp sampler3D;\nprecision highp sampler2DArray;"


def helper(kind: str, hardware: bool = False) -> str:
    """The helper (without its ``tg_`` prefix) that samples a texture of ``kind``."""
    return f"texture_{'hw' if hardware else 'sample'}_{_SUFFIX[kind]}"


def source(*names: str) -> str:
    """The text of helpers ``names`` and everything they need, each once, dependencies first (what
    the GLSL emitter includes for an op that lists them)."""
    out: dict[tuple[str, str | None], str] = {}

    def include(name: str, type_name: str | None) -> None:
        t = BY_NAME[type_name] if type_name else None
        h = library.lookup(name, t)
        key = (name, type_name if h.variant else None)
        if key in out:
            return
        for dep, dep_type in h.needs:
            include(dep, dep_type)
        out[key] = library.instantiate(h, t)

    for name in names:
        include(name, None)
    return "".join(out.values())


def literals(sampler: Sampler, kind: str) -> dict[str, str]:
    """GLSL literals for ``sampler``'s modes on a texture of ``kind`` (arguments of :func:`call`)."""
    wraps = [str(WRAP_CODE[w]) for w in sampler.wraps(_AXES[kind])]
    b = ", ".join(repr(float(c)) for c in sampler.border)
    return {"wrap": wraps[0] if len(wraps) == 1 else f"ivec{len(wraps)}({', '.join(wraps)})",
            "filter": str(FILTER_CODE[sampler.filter]), "mip": str(MIP_CODE[sampler.mip]),
            "anisotropy": str(sampler.anisotropy), "border": f"vec4({b})"}


def table(name: str, tiles: tuple[int, ...]) -> str:
    """The declaration of a UDIM set's tile table ``name`` (:func:`texgraph.textures.udim.glsl_table`):
    the layer of each tile of the box of the set's tiles, row by row, then −1 for outside it."""
    _, entries = udim.glsl_table(tiles)
    return f"const int {name}[{len(entries)}] = int[{len(entries)}]({', '.join(map(str, entries))});\n"


def udim_layer(name: str, coord: str, tiles: tuple[int, ...]) -> str:
    """The GLSL int expression of the layer of a UDIM set (tile table ``name``) that the vec2
    ``coord`` falls in, −1 for none."""
    box = ", ".join(map(str, udim.glsl_table(tiles)[0]))
    return f"{name}[tg_texture_udim_cell({coord}, ivec4({box}))]"


def call(kind: str, texture: str, coord: str, dx: str, dy: str, modes: dict[str, str],
         levels: str = "1", hardware: bool = False, layer: str | None = None) -> str:
    """The GLSL expression sampling ``texture`` (a sampler of :data:`SAMPLER_TYPE`) at ``coord``
    (float, vec2, vec3; a 2D array's layer in z) with derivatives ``dx``, ``dy``; ``modes`` holds
    GLSL expressions for wrap (int, ivec2 or ivec3 by axes), filter, mip, anisotropy and border,
    e.g. from :func:`literals`; ``layer`` the int expression of a UDIM set's layer
    (:func:`udim_layer`).  The result is a vec4 (RGBA; missing channels read 0, alpha 1)."""
    wrap = modes["wrap"]
    if kind == "1d":
        coord, dx, dy = f"vec2({coord}, 0.5)", f"vec2({dx}, 0.0)", f"vec2({dy}, 0.0)"
        wrap = f"ivec2({wrap}, 2)"
    name = "tg_" + helper(kind, hardware)
    if kind == "cube":
        if hardware:
            return f"{name}({texture}, {coord}, {dx}, {dy})"
        return (f"{name}({texture}, {levels}, {coord}, {dx}, {dy}, {modes['filter']}, {modes['mip']}, "
                f"{modes['anisotropy']})")
    if kind == "udim":
        if hardware or layer is None:
            raise ValueError("a UDIM set is sampled by the explicit path, with its layer expression")
        return (f"{name}({texture}, {levels}, {coord}, {dx}, {dy}, {layer}, {modes['filter']}, {modes['mip']}, "
                f"{modes['anisotropy']})")
    if hardware:
        return f"{name}({texture}, {coord}, {dx}, {dy}, {wrap})"
    return (f"{name}({texture}, {levels}, {coord}, {dx}, {dy}, {wrap}, {modes['filter']}, {modes['mip']}, "
            f"{modes['anisotropy']}, {modes['border']})")
