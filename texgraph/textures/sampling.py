"""The numpy texture sampler: the definition of every wrap, interpolation, mip and anisotropy mode.

The GLSL in ``texgraph/glsl/texture.glsl`` computes the same taps with the same weights in the same
order, so that the float32 interpreter and the explicit GLSL agree to float rounding; the formulas
are in docs/textures.md.  In brief, for a tap coordinate ``u`` on an axis of ``n`` texels:

* **Reduce** ``u`` first (exact in real arithmetic, and keeps every later number small): NaN → 0;
  repeat ``u − ⌊u⌋``; mirrored repeat ``u − 2⌊u/2⌋`` (±∞ → 0 for both); clamp modes
  ``clamp(u, −2, 3)``, beyond which no filter's taps reach the texture.
* **Taps** ``x = u·n − ½``, ``i = ⌊x⌋``, ``s = x − i`` (nearest: the single texel ``⌊u·n⌋``);
  a tap index is wrapped as GL 4.6 table 8.20 does (repeat ``i mod n``; mirrored repeat
  ``(n − 1) − mirror((i mod 2n) − n)`` with ``mirror(a) = a`` for ``a ≥ 0`` else ``−(1 + a)``;
  clamp to edge ``clamp(i, 0, n − 1)``; clamp to border: outside ``[0, n)`` reads the border colour).
* **Interpolation** in one level: nearest; bilinear weights ``(1 − s, s)``; "sharp" the same with
  ``s' = (1 − cos πs)/2``; bicubic Catmull-Rom over 4 taps per axis; "smooth" the 4×4 (4×4×4)
  neighbourhood weighted radially by ``w(r) = (1 − r²/4)²`` (``r < 2``, in texels), normalised.
* **Level**: ``ρ² = max(Pₓ², Pᵧ²)`` with ``Pₓ² = |∂(u·w, v·h)/∂x|²`` (texel-space derivative
  lengths); nearest-level picks ``d = ⌈λ + ½⌉ − 1`` (λ = log2 ρ, clamped to [0, levels − 1]),
  found by exact comparisons ``ρ² > 2^(2d+1)``; linear-level blends ``⌊λ⌋`` and the next level by
  ``λ − ⌊λ⌋`` with ``λ = clamp(½·log2 max(ρ², 1), 0, levels − 1)``.
* **Anisotropy**: ``N = min(a_max, ⌈Pmax/Pmin⌉)`` (the least ``N`` with ``N²·Pmin² ≥ Pmax²``;
  Pmin = 0 gives ``a_max``) taps at ``p + (k/(N + 1) − ½)·D``, ``k = 1..N``, along the major
  derivative ``D``, each at the level of ``ρ² = Pmax²/N²``, averaged.  That loop is one for
  every kind (:class:`Footprint`, :func:`filter_taps`; a cube map's too): a kind gives its
  footprint ``Pₓ², Pᵧ²`` and its one-level lookup, as the cases of the GLSL's ``texture_sample``
  template do.

A 1D texture is sampled as a 2D texture one texel high at ``v = ½`` with clamp to edge in v.
A UDIM set (:mod:`~texgraph.textures.udim`) is sampled at uv as its layer of tile ``floor(uv)``
at ``fract(uv)``, clamped to edge at the tile's sides (so neighbouring tiles never bleed into each
other), and reads 0 in every channel where uv is in no tile of the set (transparent black).
Derivative components are made finite first (NaN → 0, clamped to ±2^32: a footprint of 2^32
texture widths already selects the coarsest level), so every result is finite.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..types import PRECISIONS
from . import udim
from .texture import LAYERED, Texture

WRAPS = ("repeat", "mirror", "clamp", "border")
FILTERS = ("nearest", "bilinear", "bicubic", "sharp", "smooth")
MIPS = ("none", "nearest", "linear")
MAX_ANISOTROPY = 16
DERIV_LIMIT = 2.0**32
_SPATIAL = {"1d": 1, "2d": 2, "3d": 3, "2darray": 2, "udim": 2}


@dataclass(frozen=True)
class Sampler:
    """How to sample: interpolation ``filter``, ``mip`` level selection, ``wrap`` mode (one for
    every axis, or one per axis u, v[, w]), anisotropy ``a_max`` (1: isotropic) and the border
    colour (RGBA; a texture of C channels uses its first C)."""

    filter: str = "bilinear"
    mip: str = "linear"
    wrap: str | tuple[str, ...] = "repeat"
    anisotropy: int = 1
    border: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        wrap = (self.wrap,) if isinstance(self.wrap, str) else tuple(self.wrap)
        object.__setattr__(self, "wrap", wrap)
        for name, value, choices in (("filter", self.filter, FILTERS), ("mip", self.mip, MIPS)):
            if value not in choices:
                raise ValueError(f"unknown {name} {value!r}; expected one of {', '.join(choices)}")
        if not 1 <= len(wrap) <= 3 or any(w not in WRAPS for w in wrap):
            shown = wrap[0] if len(wrap) == 1 else wrap
            raise ValueError(f"wrap {shown!r}: give one or one per axis of {', '.join(WRAPS)}")
        if not (isinstance(self.anisotropy, int) and 1 <= self.anisotropy <= MAX_ANISOTROPY):
            raise ValueError(f"anisotropy {self.anisotropy!r} is outside 1..{MAX_ANISOTROPY}")
        if len(self.border) != 4 or not all(np.isfinite(self.border)):
            raise ValueError("the border colour has 4 finite components (RGBA)")

    def wraps(self, axes: int) -> tuple[str, ...]:
        """The wrap mode of each of ``axes`` sampled axes."""
        if len(self.wrap) == 1:
            return self.wrap * axes
        if len(self.wrap) != axes:
            raise ValueError(f"{len(self.wrap)} wrap modes for {axes} axes")
        return self.wrap


# ---- one axis

def reduce(u: np.ndarray, wrap: str) -> np.ndarray:
    """The coordinate reduction of the module docstring (same dtype)."""
    u = np.where(np.isnan(u), 0, u).astype(u.dtype)
    if wrap in ("clamp", "border"):
        return np.clip(u, -2, 3).astype(u.dtype)
    u = np.where(np.isinf(u), 0, u).astype(u.dtype)
    if wrap == "repeat":
        return u - np.floor(u)
    return u - 2 * np.floor(u * 0.5)


def wrap_index(i: np.ndarray, n: int, wrap: str) -> np.ndarray:
    """GL's wrap of integer tap indices ``i`` on an axis of ``n`` texels; −1 marks the border.
    Requires ``i ≥ −2n``, which reduced coordinates guarantee."""
    if wrap == "repeat":
        return (i + 2 * n) % n
    if wrap == "mirror":
        m = (i + 2 * n) % (2 * n) - n
        return n - 1 - np.where(m >= 0, m, -1 - m)
    if wrap == "clamp":
        return np.clip(i, 0, n - 1)
    return np.where((i >= 0) & (i < n), i, -1)


@dataclass
class _Axis:
    first: np.ndarray  # int64 index of the first tap (unwrapped)
    taps: int
    weights: list[np.ndarray]  # separable weights (every filter but smooth)
    offsets: list[np.ndarray]  # texel centre minus sample point, in texels (smooth)


def _catmull_rom(s: np.ndarray) -> list[np.ndarray]:
    # Keys' cubic with a = −½, in Horner form exactly as the GLSL writes it.
    return [s * (s * (-0.5 * s + 1.0) - 0.5), s * s * (1.5 * s - 2.5) + 1.0,
            s * (s * (-1.5 * s + 2.0) + 0.5), s * s * (0.5 * s - 0.5)]


def axis_taps(u: np.ndarray, n: int, wrap: str, filt: str) -> _Axis:
    F = u.dtype.type
    u = reduce(u, wrap)
    fn = F(n)
    if filt == "nearest":
        return _Axis(np.floor(u * fn).astype(np.int64), 1, [np.ones_like(u)], [])
    x = u * fn - F(0.5)
    fi = np.floor(x)
    s = x - fi
    first = fi.astype(np.int64)
    if filt in ("bilinear", "sharp"):
        c = s if filt == "bilinear" else F(0.5) - F(0.5) * np.cos(F(np.pi) * s)
        return _Axis(first, 2, [F(1.0) - c, c], [])
    if filt == "bicubic":
        return _Axis(first - 1, 4, _catmull_rom(s), [])
    return _Axis(first - 1, 4, [], [F(-1.0) - s, -s, F(1.0) - s, F(2.0) - s])


# ---- one level

def radial_weight(r2: np.ndarray) -> np.ndarray:
    q = np.maximum(1.0 - r2 * 0.25, 0.0).astype(r2.dtype)
    return q * q


def filter_level(level: np.ndarray, points: Sequence[np.ndarray], layer: np.ndarray | None,
                 wraps: Sequence[str], filt: str, border: np.ndarray) -> np.ndarray:
    """Interpolate one mip level (``(slices, h, w, c)``) at ``points`` (one coordinate array per
    sampled axis, u first); ``layer`` picks the slice of a 2D array.  Returns ``(P, c)``."""
    F = points[0].dtype.type
    sizes = (level.shape[2], level.shape[1], level.shape[0])[:len(points)]
    axes = [axis_taps(p, n, w, filt) for p, n, w in zip(points, sizes, wraps)]
    taps = axes[0].taps
    texels = level.astype(F, copy=False)
    count = points[0].shape[0]
    acc = np.zeros((count, level.shape[3]), dtype=F)
    wsum = np.zeros(count, dtype=F)
    slice0 = np.zeros(count, dtype=np.int64) if layer is None else layer
    # Loop order z (3D), then y, then x, as the GLSL nests its loops.
    for k in range(taps if len(axes) == 3 else 1):
        for j in range(taps):
            for i in range(taps):
                idx = [i, j, k][:len(axes)]
                wrapped = [wrap_index(a.first + t, n, w) for a, t, n, w in zip(axes, idx, sizes, wraps)]
                outside = np.zeros(count, dtype=bool)
                for c in wrapped:
                    outside |= c < 0
                clipped = [np.maximum(c, 0) for c in wrapped]
                z = clipped[2] if len(axes) == 3 else slice0
                fetched = texels[z, clipped[1], clipped[0]]
                fetched = np.where(outside[:, None], border, fetched)
                if filt == "smooth":
                    r2 = axes[0].offsets[i] * axes[0].offsets[i]
                    for a, t in zip(axes[1:], idx[1:]):
                        r2 = r2 + a.offsets[t] * a.offsets[t]
                    w = radial_weight(r2)
                else:
                    w = axes[0].weights[i]
                    for a, t in zip(axes[1:], idx[1:]):
                        w = w * a.weights[t]
                wsum = wsum + w
                acc = acc + w[:, None] * fetched
    return acc / wsum[:, None] if filt == "smooth" else acc


# ---- levels

def select_levels(r2: np.ndarray, levels: int, mip: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The two levels to blend and the weight of the second, from squared footprints ``r2``."""
    F = r2.dtype.type
    d0 = np.zeros(r2.shape, dtype=np.int64)
    f = np.zeros_like(r2)
    if mip == "nearest":
        edge = F(2.0)
        for _ in range(levels - 1):  # d = ⌈λ + ½⌉ − 1 ⇔ the count of edges 2^(2d+1) below ρ²
            d0 = d0 + (r2 > edge)
            edge = edge * F(4.0)
    elif mip == "linear":
        lam = np.clip(F(0.5) * np.log2(np.maximum(r2, F(1.0))), 0, levels - 1).astype(F)
        d0 = np.floor(lam).astype(np.int64)
        f = lam - d0.astype(F)
    return d0, np.minimum(d0 + 1, levels - 1), f


def anisotropic_taps(px: np.ndarray, py: np.ndarray, a_max: int) -> np.ndarray:
    """N = min(a_max, ⌈Pmax/Pmin⌉) from the squared lengths, by exact comparisons."""
    lo, hi = np.minimum(px, py), np.maximum(px, py)
    n = np.ones(px.shape, dtype=np.int64)
    for _ in range(a_max - 1):
        n = n + ((n < a_max) & ((n * n).astype(px.dtype) * lo < hi))
    return n


def finite_derivative(d: np.ndarray) -> np.ndarray:
    """A derivative component made finite: NaN → 0, clamped to ±DERIV_LIMIT."""
    return np.where(np.isnan(d), 0, np.clip(d, -DERIV_LIMIT, DERIV_LIMIT)).astype(d.dtype)


# ---- the anisotropic tap loop, one for every kind (texture.glsl's texture_sample template)

@dataclass
class Footprint:
    """Where a lookup's anisotropic taps go: the point ``origin`` they move from along the major
    screen derivative ``major`` (each ``(P, d)``), the squared texel-space footprints ``px``,
    ``py`` (the kind's), the tap count ``taps`` and the squared footprint of each tap, ``r2``;
    ``locate`` turns tap points into the kind's level-lookup coordinates (a cube map: face
    coordinates; None: the points themselves)."""

    origin: np.ndarray
    major: np.ndarray
    px: np.ndarray
    py: np.ndarray
    taps: np.ndarray
    r2: np.ndarray
    locate: Callable[[np.ndarray], np.ndarray] | None = None

    @classmethod
    def of(cls, origin: np.ndarray, dx: np.ndarray, dy: np.ndarray, px: np.ndarray, py: np.ndarray,
           a_max: int, locate: Callable[[np.ndarray], np.ndarray] | None = None) -> "Footprint":
        """The footprint of points ``origin`` with finite screen derivatives ``dx``, ``dy``
        (``(P, d)``) whose squared texel-space lengths are ``px``, ``py``: N = min(a_max,
        ⌈Pmax/Pmin⌉) taps along the longer derivative, each at ``ρ² = max(px, py)/N²``."""
        F = px.dtype.type
        taps = anisotropic_taps(px, py, a_max)
        major = np.where((px >= py)[:, None], dx, dy)
        return cls(origin, major, px, py, taps, np.maximum(px, py) / (taps * taps).astype(F), locate)

    def tap(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """The points that take tap ``k`` (1-based) and that tap's coordinates for them: the point
        ``origin + (k/(N + 1) − ½)·major``, located."""
        F = self.origin.dtype.type
        idx = np.nonzero(self.taps >= k)[0]
        off = F(k) / (self.taps[idx] + 1).astype(F) - F(0.5)
        p = self.origin[idx] + off[:, None] * self.major[idx]
        return idx, p if self.locate is None else self.locate(p)


LevelLookup = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def filter_taps(tex: Texture, sampler: Sampler, fp: Footprint, at_level: LevelLookup) -> np.ndarray:
    """The mean of ``fp``'s taps, each filtered at the level(s) its ``r2`` selects and blended:
    ``at_level(level, idx, coords)`` interpolates one level (``(slices, h, w, c)``) for points
    ``idx`` at their tap's ``coords``.  Returns ``(P, channels)``."""
    F = fp.px.dtype.type
    d0, d1, f = select_levels(fp.r2, tex.level_count, sampler.mip)
    acc = np.zeros((fp.px.shape[0], tex.channels), dtype=F)

    def at(d: np.ndarray, idx: np.ndarray, coords: np.ndarray) -> np.ndarray:
        out = np.empty((idx.shape[0], tex.channels), dtype=F)
        for level in np.unique(d):
            sub = np.nonzero(d == level)[0]
            out[sub] = at_level(tex.level(int(level)), idx[sub], coords[sub])
        return out

    for k in range(1, sampler.anisotropy + 1):
        idx, coords = fp.tap(k)
        a = at(d0[idx], idx, coords)
        if sampler.mip == "linear":
            a = a * (1 - f[idx])[:, None] + at(d1[idx], idx, coords) * f[idx][:, None]
        acc[idx] = acc[idx] + a
    return acc / fp.taps.astype(F)[:, None]


def sample(tex: Texture, sampler: Sampler, coords: Sequence, dx: Sequence | None = None,
           dy: Sequence | None = None, precision: str = "f32") -> np.ndarray:
    """Sample ``tex`` at ``coords`` (u; u, v; u, v, w; or u, v, layer for a 2D array: arrays or
    scalars that broadcast together) with screen derivatives ``dx`` = (∂u/∂x, ∂v/∂x[, ∂w/∂x]) and
    ``dy`` likewise (None: zero, i.e. the finest level).  Returns ``shape + (channels,)`` in the
    precision's float type ('f32' mirrors GLSL, 'f64' is the reference).  A cube map takes a
    direction (x, y, z) and its derivatives: :func:`texgraph.textures.cube.sample` (and
    :func:`texgraph.textures.lookup.sample` takes either kind).  A UDIM set takes (u, v) and
    their derivatives (the module docstring)."""
    if tex.kind == "cube":
        raise ValueError("a cube map is sampled by texgraph.textures.cube.sample")
    if tex.kind == "udim":
        return _sample_udim(tex, sampler, coords, dx, dy, precision)
    return _sample_texels(tex, sampler, coords, dx, dy, precision)


def _sample_udim(tex: Texture, sampler: Sampler, coords: Sequence, dx: Sequence | None, dy: Sequence | None,
                 precision: str) -> np.ndarray:
    """A UDIM set at uv ``coords``: each point's tile layer at ``fract(uv)``, as a 2D array's layer
    with clamp to edge (``sampler``'s wrap and border do not apply); 0 where uv is in no tile."""
    if len(coords) != 2:
        raise ValueError(f"a udim texture takes 2 coordinates, not {len(coords)}")
    F = PRECISIONS[precision]
    u, v = np.broadcast_arrays(np.asarray(coords[0], dtype=F), np.asarray(coords[1], dtype=F))
    layer, s, t = udim.locate(tex.tiles, u, v)
    within = Sampler(sampler.filter, sampler.mip, "clamp", sampler.anisotropy)
    out = _sample_texels(tex, within, (s, t, layer.astype(F)), dx, dy, precision)
    out[np.broadcast_to(layer < 0, out.shape[:-1])] = 0
    return out


def _sample_texels(tex: Texture, sampler: Sampler, coords: Sequence, dx: Sequence | None, dy: Sequence | None,
                   precision: str) -> np.ndarray:
    """:func:`sample` of every kind but cube maps and UDIM sets, whose layers it samples as a 2D
    array's (coordinates u, v, layer)."""
    F = PRECISIONS[precision]
    dims = _SPATIAL[tex.kind]
    ncoords = dims + (tex.kind in LAYERED)
    if len(coords) != ncoords:
        raise ValueError(f"a {tex.kind} texture takes {ncoords} coordinates, not {len(coords)}")
    zeros = [0.0] * dims
    dx, dy = list(dx if dx is not None else zeros), list(dy if dy is not None else zeros)
    if len(dx) != dims or len(dy) != dims:
        raise ValueError(f"a {tex.kind} texture takes {dims} derivatives per screen axis")
    arrays = np.broadcast_arrays(*[np.asarray(a, dtype=F) for a in list(coords) + dx + dy])
    shape = arrays[0].shape
    flat = [a.reshape(-1) for a in arrays]
    pts, dxs, dys = flat[:dims], flat[ncoords:ncoords + dims], flat[ncoords + dims:]
    layer = None
    if tex.kind in LAYERED:
        r = np.where(np.isnan(flat[dims]), 0, flat[dims]).astype(F)
        layer = np.clip(np.floor(r + F(0.5)), 0, tex.layers - 1).astype(np.int64)
    wraps = sampler.wraps(dims)
    size = tex.size(0)
    if tex.kind == "1d":  # a 2D texture one texel high, at v = ½, clamped in v
        pts = pts + [np.full_like(pts[0], 0.5)]
        dxs, dys = dxs + [np.zeros_like(dxs[0])], dys + [np.zeros_like(dys[0])]
        wraps, size = wraps + ("clamp",), size + (1,)
    dxs = [finite_derivative(d) for d in dxs]
    dys = [finite_derivative(d) for d in dys]
    px = py = None
    for a, b, n in zip(dxs, dys, size):
        ex, ey = a * F(n), b * F(n)
        px = ex * ex if px is None else px + ex * ex
        py = ey * ey if py is None else py + ey * ey
    fp = Footprint.of(np.stack(pts, axis=-1), np.stack(dxs, axis=-1), np.stack(dys, axis=-1), px, py,
                      sampler.anisotropy)
    border = np.asarray(sampler.border[:tex.channels], dtype=F)

    def at_level(level: np.ndarray, idx: np.ndarray, p: np.ndarray) -> np.ndarray:
        return filter_level(level, list(p.T), None if layer is None else layer[idx], wraps, sampler.filter,
                            border)

    return filter_taps(tex, sampler, fp, at_level).reshape(shape + (tex.channels,))
