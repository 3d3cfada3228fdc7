"""Image ops: sampling a declared ``texture`` with the filters of :mod:`texgraph.textures`.

The numpy implementation is :func:`texgraph.textures.sample`, the definition; the GLSL is the
explicit-filtering helper of ``glsl/texture.glsl`` that mirrors it tap for tap, so the backends
agree to float rounding (docs/textures.md).  The footprint is the coordinate's derivatives along
the pixel grid, which the resolver asks the derive pass for (``dx(uv)``, ``dy(uv)``) unless the
call gives them, so both backends evaluate it as plain IR.
"""
from __future__ import annotations

import math

import numpy as np

from .. import textures
from ..diagnostics import CompileError, Diagnostic, Span, did_you_mean
from ..textures import glsl as texglsl
from ..textures.sampling import MAX_ANISOTROPY
from ..textures import cube, hardware, udim
from .precision import EPS, Site
from .registry import op

F = "image"

# Coordinate components per texture kind (a 2D array's layer is the third).
COORD_WIDTH = {"1d": 1, "2d": 2, "3d": 3, "2darray": 3, "cube": 3, "udim": 2}  # a cube map: a direction
UDIM_NO_WRAP = "a UDIM set has no wrap mode (each tile is clamped to its edges; a uv in no tile reads transparent black)"
UDIM_NO_HARDWARE = "the hardware sampler does not read UDIM sets; they are sampled by the explicit path"
# Declaration settings that become defaults of these parameters of 'sample' ('hardware' is a flag).
# Axes that take a wrap mode of their own, per texture kind (a 2D array's layer has none).
WRAP_AXES = {"1d": ("u",), "2d": ("u", "v"), "3d": ("u", "v", "w"), "2darray": ("u", "v")}


def wrap_modes(names: list[tuple[str | None, Span]], span: Span, kind: str, what: str) -> str | tuple[str, ...]:
    """The wrap attribute of one mode per axis, ``(repeat, clamp)``: each ``(name, span)`` checked
    against the modes (a name of None is an expression written there) and their number against the
    axes of a ``kind`` texture.  ``what`` names the setting in messages (``'wrap' of 'sample'``).
    Equal modes give the single mode, so ``wrap: (clamp, clamp)`` and ``wrap: clamp`` are one node."""
    for name, at in names:
        if name not in textures.WRAPS:
            raise CompileError(Diagnostic(f"{what} is one of {', '.join(textures.WRAPS)} per axis; "
                                          f"got {name or 'an expression'}", at,
                                          hint=did_you_mean(name, textures.WRAPS) if name else None))
    if kind == "cube":
        raise CompileError(Diagnostic(f"{what}: a cube map has no wrap mode (its faces join seamlessly)", span))
    if kind == "udim":
        raise CompileError(Diagnostic(f"{what}: {UDIM_NO_WRAP}", span))
    axes = WRAP_AXES.get(kind, ())
    if len(names) != len(axes):
        expected = f"{len(axes)} ({', '.join(axes)})" if axes else "one mode, not one per axis"
        raise CompileError(Diagnostic(f"{what} on a {kind} texture takes {expected}; got {len(names)} modes",
                                      span, hint=f"e.g. wrap: ({', '.join(['repeat'] * len(axes))})"
                                      if len(axes) > 1 else "give one mode, e.g. wrap: clamp"))
    modes = tuple(name for name, _ in names)
    return modes[0] if len(set(modes)) == 1 else modes


def sampler(node) -> textures.Sampler:
    """The :class:`~texgraph.textures.Sampler` a sample node's attributes describe.  The border
    keeps the texture's C channels and reads like a texel beyond them (0, alpha 1): the engine
    uses its first C channels, and GL's RGBA texels pad the same way."""
    channels = node.attr("tex").texture.channels
    b = tuple(float(c) for c in node.attr("border"))
    border = b[:channels] + (0.0, 0.0, 0.0, 1.0)[channels:] if channels < 4 else b
    return textures.Sampler(node.attr("filter"), node.attr("mip"), node.attr("wrap"),
                            int(node.attr("aniso")), border)


def _components(x: np.ndarray, width: int) -> list[np.ndarray]:
    x = np.asarray(x)
    return [x] if width == 1 else [x[..., i] for i in range(width)]


def _sample_numpy(ev, uv, ddx, ddy, tex, **attrs):
    tex = tex.texture
    n = COORD_WIDTH[tex.kind]
    dims = n - (tex.kind == "2darray")  # a layer has no derivative
    precision = "f64" if ev.dtype == np.float64 else "f32"
    texels = textures.sample(tex, sampler(ev.node), _components(uv, n), _components(ddx, n)[:dims],
                             _components(ddy, n)[:dims], precision)
    out = np.zeros(texels.shape[:-1] + (4,), dtype=texels.dtype)
    out[..., 3] = 1  # missing channels read 0, alpha 1 (as GL's RGBA upload)
    out[..., :tex.channels] = texels
    if tex.kind == "udim" and tex.channels < 4:  # in no tile: transparent black, alpha 0 too
        u, v = np.broadcast_arrays(*(np.asarray(c, dtype=texels.dtype) for c in _components(uv, 2)))
        out[..., 3] *= np.broadcast_to(udim.locate(tex.tiles, u, v)[0] >= 0, out.shape[:-1])
    return out


def hardware_sampler(node) -> textures.Sampler | None:
    """The GL sampler state of a ``hardware: true`` sample node, None for the explicit path."""
    return sampler(node) if node.attr("hardware", False) else None


def _sample_glsl(g, node, args):
    ref = node.attr("tex")
    tex = ref.texture
    hw = hardware_sampler(node)
    if hw is not None and g.target == "essl300" and "border" in hw.wrap:
        raise CompileError(Diagnostic("the hardware sampler has no clamp to border under essl300 "
                                      "(it needs OpenGL ES 3.2)", node.span,
                                      hint="drop 'hardware: true' here (the explicit path has every wrap mode), "
                                           "or choose another wrap mode"))
    g.helper(texglsl.helper(tex.kind, hw is not None), user=node.op)
    sw = {"1d": "x", "2d": "xy", "3d": "xyz", "2darray": "xy", "cube": "xyz", "udim": "xy"}[tex.kind]
    d = (args["ddx"], args["ddy"]) if tex.kind != "2darray" else (f"{args['ddx']}.{sw}", f"{args['ddy']}.{sw}")
    name = g.texture_name(ref.name) if hw is None else g.hardware_texture_name(ref.name, hw)
    layer = texglsl.udim_layer(g.udim_table_name(ref.name), args["uv"], tex.tiles) if tex.kind == "udim" else None
    return texglsl.call(tex.kind, name, args["uv"], *d, texglsl.literals(sampler(node), tex.kind),
                        str(tex.level_count), hardware=hw is not None, layer=layer)


def _sample_derivative(d, node, dargs):
    """The central difference of the filtered lookup across the pixel, at the same footprint:
    ``sample(uv + ½·∂uv) − sample(uv − ½·∂uv)`` with ``∂uv`` the coordinate's derivative along
    the direction (docs/derivatives.md).  The footprint is held, as hardware holds one level of
    detail across a 2×2 quad, so its change (the derivative of ``ddx``, ``ddy``) is not asked for."""
    duv = dargs[0]
    if duv is None:
        return None  # the coordinate does not move: neither does the lookup
    uv, ddx, ddy = node.args
    half = d.mul(duv, d.const(0.5))
    attrs = node.attr_dict
    ahead = d.op("sample", (d.add(uv, half), ddx, ddy), node.type, **attrs)
    behind = d.op("sample", (d.sub(uv, half), ddx, ddy), node.type, **attrs)
    return d.sub(ahead, behind)


def _check(attrs):
    if not 1 <= attrs["aniso"] <= MAX_ANISOTROPY:
        return "aniso", f"'aniso' of 'sample' is 1 (isotropic) to {MAX_ANISOTROPY}, not {attrs['aniso']}"
    if attrs["tex"].texture.kind == "cube" and attrs["wrap"] != "repeat":
        return "wrap", f"a cube map has no wrap mode (its filtering is seamless); got wrap {attrs['wrap']}"
    if attrs["tex"].texture.kind == "udim" and attrs["wrap"] != "repeat":
        return "wrap", f"{UDIM_NO_WRAP}; got wrap {attrs['wrap']}"
    if attrs["tex"].texture.kind == "udim" and attrs.get("hardware"):
        return "hardware", UDIM_NO_HARDWARE
    if attrs.get("hardware") and attrs["filter"] not in texglsl.HARDWARE_FILTERS:
        return "filter", (f"the hardware sampler has no '{attrs['filter']}' interpolation; it has "
                          f"{' and '.join(texglsl.HARDWARE_FILTERS)} (drop 'hardware: true' for the explicit path, "
                          f"which has every filter)")
    return None


# ---------------------------------------------------------------- the cross-check's rule
# Texture sampling (docs/textures.md, "Agreement, measured"): the explicit GLSL path takes the
# interpreter's taps with its weight formulas in its order, so the two differ only where a weight
# goes through a built-in GLSL may round differently: cos (the "sharp" weights, one per axis) and
# log2 (the blend between two levels of trilinear selection).  A weight off by e moves the result
# by at most e·R, R the texels' and border's range; sums of taps round by 8u·M per tap (u = 2^-24,
# M the largest magnitude), once per anisotropic tap.  Nearest-level selection compares squared
# footprints with powers of two (no log2), so it adds nothing.  The built-ins' errors are the
# precision context's (the specification's, or the probe's measurements): cos(πs) has its
# argument in [0, π]; the blend is λ − ⌊λ⌋ with λ = ½·log2 ρ², ρ² ≥ 1, and matters only where
# λ ≤ levels − 1, so log2's result is at most 2·(levels − 1) (its absolute error inside [0.5, 2],
# its ulps of that beyond); each side adds the interpreter's float32 ulps of the same values.


def tex_cos_abs(P) -> float:
    """How far the two sides' cos of a "sharp" weight may differ."""
    return P.sin_cos_abs + P.numpy_ulp * EPS


def tex_log2_abs(P, levels: int) -> float:
    """How far the two sides' log2 of a squared footprint may differ where it picks the blend."""
    top = 2.0 * max(levels - 1, 1)
    return max(P.log_abs, P.log_ulp * EPS * top) + P.numpy_ulp * EPS * top


# Cube maps (docs/textures.md, "Cube maps"): on top of the above, the face coordinates and the
# footprint come from divisions, 2.5 ulp in GLSL against numpy's ½: s = ½(sc/m + 1) may differ by
# 2ε, a tap position by 3ε·n texels (n the face size), which moves the result by at most
# K·3ε·n·R per axis, K = ½ Σ|∂w/∂s| of the filter's weights (bilinear 1, sharp π/2, bicubic
# Catmull-Rom 1.875, smooth 0.58).  Where an exact comparison decides on a value so computed (the
# texel of nearest interpolation, the level of nearest-level selection, the anisotropic count and
# the major axis), a pixel within CUBE_WINDOW of the edge is flagged.
CUBE_WEIGHT_SLOPE = {"nearest": 0.0, "bilinear": 1.0, "sharp": math.pi / 2, "bicubic": 1.875, "smooth": 0.58}
CUBE_WINDOW = 16 * EPS  # relative: the squared footprints' rounding (quotient, products, sums)


def _sample_cube(s: Site, tex) -> tuple[np.ndarray, np.ndarray]:
    node = s.node
    smp = sampler(node)
    texels = np.concatenate([lv.reshape(-1) for lv in _levels_read(tex, node)])
    r, m = float(np.ptp(texels)), float(np.max(np.abs(texels)))
    n = tex.size(0)[0]
    own = 8 * 2.0**-24 * m * smp.anisotropy + 2 * CUBE_WEIGHT_SLOPE[smp.filter] * 3 * EPS * n * r
    if smp.filter == "sharp":
        own += 2 * 0.5 * tex_cos_abs(s.precision) * r
    if smp.mip == "linear":
        own += 0.5 * (tex_log2_abs(s.precision, tex.level_count) + CUBE_WINDOW) * r
    shape = np.shape(s.out)[:-1]
    args = [np.broadcast_to(np.asarray(a, dtype=np.float64), shape + (3,)).reshape(-1, 3) for a in s.args[:3]]
    fp = cube.footprint(tex, smp.anisotropy, *args)
    flags = np.zeros(fp.r.shape[0], dtype=bool)

    def near(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.abs(a - b) <= CUBE_WINDOW * np.maximum(np.abs(a), np.abs(b))

    if smp.mip == "nearest":
        for d in range(tex.level_count - 1):
            flags |= near(fp.r2, 2.0 ** (2 * d + 1))
    if smp.anisotropy > 1:
        lo, hi = np.minimum(fp.px, fp.py), np.maximum(fp.px, fp.py)
        flags |= near(fp.px, fp.py) & (hi > 0)
        for k in range(1, smp.anisotropy):
            flags |= near(k * k * lo, hi) & (hi > 0)
    if smp.filter == "nearest":
        for k in range(1, smp.anisotropy + 1):
            idx, c = fp.tap(k)
            x = c[:, :2] * n
            flags[idx] |= np.any(np.abs(x - np.round(x)) <= 4 * EPS * n, axis=-1)
    return np.full(np.shape(s.out), own), flags.reshape(shape)


def _levels_read(tex, node) -> tuple:
    """The levels a sample node can read: level 0 alone without mip-mapping (no chain is built)."""
    return (tex.level(0),) if node.attr("mip") == "none" else tex.levels


def _sample_hardware(s: Site, tex) -> np.ndarray:
    """What a hardware sample (the GL sampler, ``hardware: true``) may differ from the definition
    by, per pixel and channel: :func:`texgraph.textures.hardware.disagreement`."""
    n = COORD_WIDTH[tex.kind]
    c = np.asarray(s.args[0], dtype=np.float64)
    coords = [c] if n == 1 else [c[..., i] for i in range(n)]
    d = np.asarray(hardware.disagreement(tex, sampler(s.node), coords), dtype=np.float64)
    out = np.zeros(np.shape(s.out))
    if d.ndim == 0:
        out[...] = d
    else:
        out[..., :tex.channels] = d  # the channels the image lacks are constants (0, alpha 1)
    return out


def sample_error(s: Site):
    node = s.node
    tex = node.attr("tex").texture
    if node.attr("hardware", False):  # the explicit path's rule, plus what the GPU's sampler may add
        own, flags = _sample_explicit(s, tex)
        return own + _sample_hardware(s, tex), flags
    return _sample_explicit(s, tex)


def _sample_explicit(s: Site, tex):
    node = s.node
    if tex.kind == "cube":
        return _sample_cube(s, tex)
    texels = np.concatenate([lv.reshape(-1) for lv in _levels_read(tex, node)] + [np.asarray(node.attr("border"), float)])
    r, m = float(np.ptp(texels)), float(np.max(np.abs(texels)))
    dims = {"1d": 1, "2d": 2, "3d": 3, "2darray": 2, "udim": 2}[tex.kind]
    own = 8 * 2.0**-24 * m * int(node.attr("aniso"))
    if node.attr("filter") == "sharp":
        own += dims * 0.5 * tex_cos_abs(s.precision) * r
    if node.attr("mip") == "linear":
        own += 0.5 * tex_log2_abs(s.precision, tex.level_count) * r
    return np.full(np.shape(s.out), own), None


# Ops whose disagreement is derived here (docs/crosscheck.md has the table).  Every
# 'transcendental' op needs an entry; other ops without one use their accuracy class.


op("sample",
   "sample(tex: texture, uv: T, ddx: T = 0, ddy: T = 0, wrap: enum(repeat|mirror|clamp|border) = repeat, "
   "filter: enum(nearest|bilinear|bicubic|sharp|smooth) = bilinear, mip: enum(none|nearest|linear) = linear, "
   "aniso: const int = 1, border: const rgba = (0, 0, 0, 0), hardware: const bool = false) -> rgba",
   """The texture `tex` at coordinate `uv`, filtered over the pixel's footprint; RGBA in the working space.

`uv` is a float for a 1d texture, a vec2 for 2d, a vec3 for 3d, (u, v, layer) for a 2darray
(the layer is rounded to the nearest whole index and clamped), and a direction for a cube map
(GL's faces and tie rule, as `cube_face`; filtering is seamless across faces, and `wrap` and
`border` do not apply). A UDIM set (a 2d texture declared with `<UDIM>` in its file name) reads
the tile floor(uv) at fract(uv), filtered within that tile (clamped to its edges; `wrap`, `border`
and `hardware` do not apply), and transparent black (0, 0, 0, 0) where uv is in no tile of the set.
Parametric space is normalised: texel centres sit at (i + ½)/size. Channels the image lacks read 0 and alpha 1, so a grey map's
value is `.r` (the border colour too keeps only the image's channels). `wrap` (repeat, mirrored repeat, clamp to edge, clamp to the `border` colour;
one mode for every axis, or one per axis, `wrap: (repeat, clamp)` for u and v) and
`filter` (nearest; bilinear; bicubic, the Catmull–Rom kernel; sharp, cosine-weighted; smooth,
16 radially weighted taps) follow docs/textures.md. `mip` picks none (level 0), the nearest level
or a blend of the two nearest (trilinear) by λ = log2 of the footprint in texels; `aniso` > 1
takes up to that many taps along the footprint's major axis. `wrap`, `filter` and `mip` default
to the texture declaration's settings when it gives them.

The footprint comes from `ddx` and `ddy`, the coordinate's change from one pixel to the next
along x and y: when not given, the compiler's exact derivatives `dx(uv)` and `dy(uv)` (for a
2darray, of u and v only). Both backends filter explicitly with the same taps and weights.

`hardware: true` (or the texture declaration's `hardware` flag) makes the GLSL use the GPU's
sampler instead, `textureGrad` with GL sampler state for these settings: faster, with 8-bit
sub-texel weights on most GPUs and the GPU's own level and anisotropy rules. It has nearest and
bilinear interpolation only (another `filter` is an error), every wrap mode (clamp to border not
under essl300) and mip none, nearest or linear. The interpreter evaluates the explicit definition.

`dx(sample(...))` (and `dy`) is the difference of two lookups half a pixel either side at the same
footprint, `sample(uv + ½·dx(uv)) − sample(uv − ½·dx(uv))` (docs/derivatives.md): what bump
mapping from a height map needs.""",
   numpy=_sample_numpy, glsl=_sample_glsl, family=F,
   error=sample_error,
   derivative_doc=('`sample(tex, c, ddx, ddy)`',
                   '`sample(c + ½·dc) − sample(c − ½·dc)` at the same `ddx`, `ddy`: [a difference across '
                   'the pixel](#sample)',
                   'none: every lookup is finite'),
   accuracy="transcendental", check_attrs=_check,
   derivative=_sample_derivative)
