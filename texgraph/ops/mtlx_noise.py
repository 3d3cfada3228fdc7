"""MaterialX's noise: the ``mx_perlin_noise`` family of its standard library, exactly.

MaterialX's GLSL (``libraries/stdlib/genglsl/lib/mx_noise.glsl``, itself a port of OSL's
``oslnoise.h``) hashes lattice points with Bob Jenkins' lookup3 (``bjfinal`` of the point's
integer coordinates, each added to the seed ``0xdeadbeef + 4·n + 13`` for n coordinates), picks a
gradient from the hash's low bits (8 directions (±1, ±2), (±2, ±1) in 2D; Perlin's 12 cube edges
+ 4 repeated in 3D), blends the corners bilinearly or trilinearly with the quintic fade
``6t⁵ − 15t⁴ + 10t³`` and scales the result by 0.6616 (2D) or 0.9820 (3D).  The colour variants
split one hash into three bytes, one gradient per channel.  Cell noise is the hash as a float in
[0, 1]: ``float(h) / float(0xffffffff)``.

These ops compute the same float32 operations in the same order as MaterialX's GLSL (its bilerp
``(1 − t)·(v0·s1 + v1·s) + t·(v2·s1 + v3·s)`` with ``s1 = 1 − s``, its trilerp, its fade), so the
interpreter's float32 reproduces MaterialX's generated shader bit for bit on a GL that keeps them
(Mesa's llvmpipe does: tests/test_mtlx.py renders both on one context).  Where MaterialX's
``int(floor(x))`` is undefined (|x| ≥ 2³¹), texgraph clamps the cell into the int range as its own
lattice noises do, and takes the fraction as ``x − floor(x)``, which is MaterialX's
``x − float(int(floor(x)))`` wherever that is defined.  The GLSL lives in
``glsl/mtlx_noise.glsl``; ``fractal2d`` and ``fractal3d`` are composites of the 2D and 3D noise
with MaterialX's loop order (amplitude and point multiplied after each octave).  Worley noise
(``worleynoise2d/3d``) is MaterialX's ``mx_worley_noise``: one feature point per cell, placed by
its ``mx_cell_noise_vec3``, searched over the 3×3 (3×3×3) cells around the point in its loop order.
"""
from __future__ import annotations

import numpy as np

from ..ir import Node, NodeBuilder
from . import precision as P
from .noise import LATTICE_MAX, LATTICE_MIN, MAX_OCTAVES, check_octaves
from .registry import PIECEWISE_CONSTANT, DerivativeError, composite, not_differentiable, op

F = "materialx noise"
SEED = 0xDEADBEEF
SCALE_2D = 0.6616
SCALE_3D = 0.9820
# Same operations in the same order on both sides: they differ only where a GPU compiler fuses or
# regroups float arithmetic.  Bound on that, for the 3D noise (the 2D one is smaller): the fade's
# rounding (≤ 43u) times the spread of the corner terms (≤ 4) at each of three blend levels, plus
# the blends' own rounding, as for texgraph's perlin (ops/noise.py): 550u, u = 2⁻²⁴, × 0.982.
ROUNDING = 550 * 2.0**-24
_U32 = np.uint32


def _rotl(x: np.ndarray, k: int) -> np.ndarray:
    return (x << _U32(k)) | (x >> _U32(32 - k))


def bjfinal(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """lookup3's final mix of three uint32s (MaterialX's ``mx_bjfinal``)."""
    with np.errstate(over="ignore"):
        c = (c ^ b) - _rotl(b, 14)
        a = (a ^ c) - _rotl(c, 11)
        b = (b ^ a) - _rotl(a, 25)
        c = (c ^ b) - _rotl(b, 16)
        a = (a ^ c) - _rotl(c, 4)
        b = (b ^ a) - _rotl(a, 14)
        c = (c ^ b) - _rotl(b, 24)
    return c


def hash_int(*coords: np.ndarray) -> np.ndarray:
    """``mx_hash_int`` of 2 or 3 uint32 lattice coordinates (the int's bits)."""
    seed = _U32((SEED + (len(coords) << 2) + 13) & 0xFFFFFFFF)
    with np.errstate(over="ignore"):
        a = seed + coords[0]
        b = seed + coords[1]
        c = seed + coords[2] if len(coords) == 3 else np.broadcast_to(seed, np.shape(a))
    return bjfinal(a, b, c)


def cells(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lattice cell of each point (uint32 bits of ``int(floor(p))``, clamped into int range)
    and the fraction ``p − floor(p)``."""
    i = np.floor(p)
    c = np.clip(i, LATTICE_MIN, LATTICE_MAX).astype(np.int32).view(np.uint32)
    return c, p - i


def fade(t: np.ndarray) -> np.ndarray:
    dt = t.dtype.type
    return t * t * t * (t * (t * dt(6.0) - dt(15.0)) + dt(10.0))


def gradient2(h: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``mx_gradient_float(hash, x, y)``: (±1, ±2) or (±2, ±1) dotted with (x, y)."""
    h = h & _U32(7)
    low = h < 4
    u = np.where(low, x, y)
    v = x.dtype.type(2.0) * np.where(low, y, x)
    return np.where(h & _U32(1), -u, u) + np.where(h & _U32(2), -v, v)


def gradient3(h: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``mx_gradient_float(hash, x, y, z)``: Perlin's cube-edge directions dotted with (x, y, z)."""
    h = h & _U32(15)
    u = np.where(h < 8, x, y)
    v = np.where(h < 4, y, np.where((h == 12) | (h == 14), x, z))
    return np.where(h & _U32(1), -u, u) + np.where(h & _U32(2), -v, v)


def bilerp(v0, v1, v2, v3, s, t):
    one = s.dtype.type(1.0)
    s1 = one - s
    return (one - t) * (v0 * s1 + v1 * s) + t * (v2 * s1 + v3 * s)


def trilerp(v0, v1, v2, v3, v4, v5, v6, v7, s, t, r):
    one = s.dtype.type(1.0)
    s1, t1, r1 = one - s, one - t, one - r
    return (r1 * (t1 * (v0 * s1 + v1 * s) + t * (v2 * s1 + v3 * s)) +
            r * (t1 * (v4 * s1 + v5 * s) + t * (v6 * s1 + v7 * s)))


def _channels(h: np.ndarray, vector: bool) -> list[np.ndarray]:
    """The hash, or for a colour noise its three low bytes (``mx_hash_vec3``)."""
    if not vector:
        return [h]
    return [(h >> _U32(k)) & _U32(0xFF) for k in (0, 8, 16)]


_CORNERS3 = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (1, 1, 0), (0, 0, 1), (1, 0, 1), (0, 1, 1), (1, 1, 1)]


def _lattice2(p: np.ndarray):
    """p's cell corners' hashes (in bilerp's order) and the offsets f and f − 1 per axis."""
    c, f = cells(p)
    X, Y = c[..., 0], c[..., 1]
    one = _U32(1)
    with np.errstate(over="ignore"):
        hs = [hash_int(X, Y), hash_int(X + one, Y), hash_int(X, Y + one), hash_int(X + one, Y + one)]
    fx, fy = f[..., 0], f[..., 1]
    one_f = p.dtype.type(1.0)
    return hs, (fx, fy), (fx - one_f, fy - one_f)


def _lattice3(p: np.ndarray):
    """p's cell corners' hashes (in trilerp's order, :data:`_CORNERS3`) and the offsets f and
    f − 1 per axis."""
    c, f = cells(p)
    X, Y, Z = c[..., 0], c[..., 1], c[..., 2]
    one = _U32(1)
    with np.errstate(over="ignore"):
        hs = [hash_int(X + one * _U32(i), Y + one * _U32(j), Z + one * _U32(k)) for i, j, k in _CORNERS3]
    fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
    one_f = p.dtype.type(1.0)
    return hs, (fx, fy, fz), (fx - one_f, fy - one_f, fz - one_f)


def perlin2(p: np.ndarray, vector: bool = False) -> np.ndarray:
    """``mx_perlin_noise_float(vec2)`` (or ``_vec3`` with ``vector``), in the dtype of ``p``."""
    dt = p.dtype.type
    hs, (fx, fy), (gx, gy) = _lattice2(p)
    u, v = fade(fx), fade(fy)
    out = []
    for k in range(3 if vector else 1):
        h = [_channels(x, vector)[k] for x in hs]
        r = bilerp(gradient2(h[0], fx, fy), gradient2(h[1], gx, fy), gradient2(h[2], fx, gy),
                   gradient2(h[3], gx, gy), u, v)
        out.append(dt(SCALE_2D) * r)
    return np.stack(out, axis=-1) if vector else out[0]


def perlin3(p: np.ndarray, vector: bool = False) -> np.ndarray:
    """``mx_perlin_noise_float(vec3)`` (or ``_vec3`` with ``vector``), in the dtype of ``p``."""
    dt = p.dtype.type
    hs, (fx, fy, fz), (gx, gy, gz) = _lattice3(p)
    corners = _CORNERS3
    u, v, w = fade(fx), fade(fy), fade(fz)
    out = []
    for ch in range(3 if vector else 1):
        terms = [gradient3(_channels(h, vector)[ch], gx if i else fx, gy if j else fy, gz if k else fz)
                 for h, (i, j, k) in zip(hs, corners)]
        out.append(dt(SCALE_3D) * trilerp(*terms, u, v, w))
    return np.stack(out, axis=-1) if vector else out[0]


def _bilerp_d(v, dv, s, ds, t, dt_):
    """d bilerp: the corners' own change blended, plus the weights' change along s and t."""
    one = s.dtype.type(1.0)
    s1 = one - s
    a0, a1 = v[0] * s1 + v[1] * s, v[2] * s1 + v[3] * s
    return (bilerp(*dv, s, t) + ((one - t) * (v[1] - v[0]) + t * (v[3] - v[2])) * ds + (a1 - a0) * dt_)


def _trilerp_d(v, dv, s, ds, t, dt_, r, dr):
    one = s.dtype.type(1.0)
    s1, t1, r1 = one - s, one - t, one - r
    a = [v[2 * i] * s1 + v[2 * i + 1] * s for i in range(4)]
    d_s = r1 * (t1 * (v[1] - v[0]) + t * (v[3] - v[2])) + r * (t1 * (v[5] - v[4]) + t * (v[7] - v[6]))
    d_t = r1 * (a[1] - a[0]) + r * (a[3] - a[2])
    d_r = (t1 * a[2] + t * a[3]) - (t1 * a[0] + t * a[1])
    return trilerp(*dv, s, t, r) + d_s * ds + d_t * dt_ + d_r * dr


def fade_slope(t: np.ndarray) -> np.ndarray:
    """fade′(t) = 30t²(t − 1)²."""
    g = t - t.dtype.type(1.0)
    return t.dtype.type(30.0) * t * t * g * g


def perlin2_d(p: np.ndarray, dp: np.ndarray, vector: bool = False) -> np.ndarray:
    """The change of :func:`perlin2` along ``dp`` (its Jacobian times dp): each corner's gradient
    term is linear in the offset, so its change is the same gradient of dp."""
    dt = p.dtype.type
    hs, (fx, fy), (gx, gy) = _lattice2(p)
    ex, ey = dp[..., 0], dp[..., 1]
    offsets = [(fx, fy), (gx, fy), (fx, gy), (gx, gy)]
    out = []
    for k in range(3 if vector else 1):
        h = [_channels(x, vector)[k] for x in hs]
        v = [gradient2(hh, *o) for hh, o in zip(h, offsets)]
        dv = [gradient2(hh, ex, ey) for hh in h]
        out.append(dt(SCALE_2D) * _bilerp_d(v, dv, fade(fx), fade_slope(fx) * ex, fade(fy), fade_slope(fy) * ey))
    return np.stack(out, axis=-1) if vector else out[0]


def perlin3_d(p: np.ndarray, dp: np.ndarray, vector: bool = False) -> np.ndarray:
    """The change of :func:`perlin3` along ``dp``."""
    dt = p.dtype.type
    hs, (fx, fy, fz), (gx, gy, gz) = _lattice3(p)
    corners = _CORNERS3
    ex, ey, ez = dp[..., 0], dp[..., 1], dp[..., 2]
    out = []
    for ch in range(3 if vector else 1):
        h = [_channels(x, vector)[ch] for x in hs]
        v = [gradient3(hh, gx if i else fx, gy if j else fy, gz if k else fz) for hh, (i, j, k) in zip(h, corners)]
        dv = [gradient3(hh, ex, ey, ez) for hh in h]
        out.append(dt(SCALE_3D) * _trilerp_d(v, dv, fade(fx), fade_slope(fx) * ex, fade(fy), fade_slope(fy) * ey,
                                             fade(fz), fade_slope(fz) * ez))
    return np.stack(out, axis=-1) if vector else out[0]


def cell2(p: np.ndarray) -> np.ndarray:
    """``mx_cell_noise_float(vec2)``: the lattice hash of the cell as a float in [0, 1]."""
    c, _ = cells(p)
    h = hash_int(c[..., 0], c[..., 1])
    return _bits_to_01(h, p.dtype.type)


def cell3(p: np.ndarray) -> np.ndarray:
    """``mx_cell_noise_float(vec3)``."""
    c, _ = cells(p)
    return _bits_to_01(hash_int(c[..., 0], c[..., 1], c[..., 2]), p.dtype.type)


def _bits_to_01(h: np.ndarray, dt) -> np.ndarray:
    # float(bits) / float(uint(0xffffffff)): in float32 the divisor rounds to 2³².
    return h.astype(dt) / dt(float(np.float32(0xFFFFFFFF)) if dt is np.float32 else 4294967295.0)


def bjmix(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """lookup3's mix of three uint32s (MaterialX's ``mx_bjmix``)."""
    with np.errstate(over="ignore"):
        a = (a - c) ^ _rotl(c, 4); c = c + b
        b = (b - a) ^ _rotl(a, 6); a = a + c
        c = (c - b) ^ _rotl(b, 8); b = b + a
        a = (a - c) ^ _rotl(c, 16); c = c + b
        b = (b - a) ^ _rotl(a, 19); a = a + c
        c = (c - b) ^ _rotl(b, 4); b = b + a
    return a, b, c


def cell_vec3(c: list[np.ndarray], dt) -> list[np.ndarray]:
    """``mx_cell_noise_vec3`` of the cell with uint32 bits ``c`` (2 or 3 coordinates): three
    values in [0, 1]; in 2D the hashes of (x, y, k), in 3D one mix then ``bjfinal(a + k, b, c)``."""
    if len(c) == 2:
        return [_bits_to_01(hash_int(c[0], c[1], np.broadcast_to(_U32(k), np.shape(c[0]))), dt) for k in range(3)]
    seed = _U32((SEED + (4 << 2) + 13) & 0xFFFFFFFF)
    with np.errstate(over="ignore"):
        a, b, cc = bjmix(seed + c[0], seed + c[1], seed + c[2])
        return [_bits_to_01(bjfinal(a + _U32(k), b, cc), dt) for k in range(3)]


def _lattice(v: np.ndarray) -> np.ndarray:
    """The uint32 bits of MaterialX's ``int(floor(v))``, clamped into int range."""
    return np.clip(np.floor(v), LATTICE_MIN, LATTICE_MAX).astype(np.int32).view(np.uint32)


def worley_search(p: np.ndarray, jitter, nearest: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """MaterialX's search of ``mx_worley_noise`` (metric 0) around 2D or 3D points: the squared
    distances to the ``nearest`` closest feature points among the 3ⁿ cells around ``p`` (a point
    per cell at ``cell + (cell_noise_vec3 − ½)·jitter + ½``), closest first, and each one's offset
    from the point.  MaterialX's loop order (x, then y, then z, from −1 to 1), its strict ``<`` and
    its float32 operations in its order."""
    dt = p.dtype.type
    dim = p.shape[-1]
    cell, f = cells(p)
    jitter = np.asarray(jitter, p.dtype)
    half = dt(0.5)
    best = [np.full(p.shape[:-1], dt(1e6), p.dtype) for _ in range(nearest)]
    offsets = [np.zeros(p.shape, p.dtype) for _ in range(nearest)]
    for offset in _OFFSETS[dim]:
        with np.errstate(over="ignore"):  # MaterialX's int addition, wrapping
            q = [_lattice((cell[..., k] + _U32(o & 0xFFFFFFFF)).view(np.int32).astype(dt))
                 for k, o in enumerate(offset)]
        off = cell_vec3(q, dt)
        diff = np.stack([(dt(o) + ((off[k] - half) * jitter + half)) - f[..., k] for k, o in enumerate(offset)], -1)
        dist = diff[..., 0] * diff[..., 0] + diff[..., 1] * diff[..., 1]
        if dim == 3:
            dist = dist + diff[..., 2] * diff[..., 2]
        closer = [dist < b for b in best]
        for k in range(nearest - 1, -1, -1):  # MaterialX's if / else-if cascade, from the far end
            moved = np.logical_or.reduce(closer[:k]) if k else np.zeros_like(closer[0])
            best[k] = np.where(moved, best[k - 1] if k else best[k], np.where(closer[k], dist, best[k]))
            offsets[k] = np.where(moved[..., None], offsets[k - 1] if k else offsets[k],
                                  np.where(closer[k][..., None], diff, offsets[k]))
    return best, offsets


def worley(p: np.ndarray, jitter, nearest: int, solid: bool) -> np.ndarray:
    """MaterialX's ``mx_worley_noise`` (metric 0, Euclidean): the distances to the ``nearest`` (1
    to 3) closest feature points (:func:`worley_search`), or with ``solid`` the cell noise of the
    nearest one's cell: ``(..., nearest)``, or ``(...)`` for one."""
    dim = p.shape[-1]
    best, offsets = worley_search(p, jitter, nearest)
    if solid:
        at = offsets[0] + p
        if nearest == 1:
            return (cell2 if dim == 2 else cell3)(at)
        return np.stack(cell_vec3([_lattice(at[..., k]) for k in range(dim)], p.dtype.type)[:nearest], -1)
    out = np.sqrt(np.stack(best, -1))
    return out[..., 0] if nearest == 1 else out


def worley_d(p: np.ndarray, dp: np.ndarray, jitter, nearest: int) -> np.ndarray:
    """The change of :func:`worley`'s distances along ``dp``: a feature point stays put while the
    point moves, so each distance F changes by −(offset·dp)/F (0 where F is 0)."""
    dt = p.dtype.type
    best, offsets = worley_search(p, jitter, nearest)
    out = []
    for b, o in zip(best, offsets):
        dot = o[..., 0] * dp[..., 0] + o[..., 1] * dp[..., 1]
        if p.shape[-1] == 3:
            dot = dot + o[..., 2] * dp[..., 2]
        f = np.sqrt(b)
        with np.errstate(divide="ignore", invalid="ignore"):
            out.append(np.where(f > 0, -dot / np.where(f > 0, f, dt(1.0)), dt(0.0)))
    return out[0] if nearest == 1 else np.stack(out, -1)


_OFFSETS = {2: [(x, y) for x in (-1, 0, 1) for y in (-1, 0, 1)],
            3: [(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1)]}


# ---------------------------------------------------------------- ops
def _error(s: P.Site):
    return np.full(np.shape(s.out), ROUNDING * max(1.0, float(np.max(np.abs(s.out), initial=0.0)))), None


_SECOND = "MaterialX's noise has first derivatives only (a derivative of its derivative is not available)"
_DOC_D = ("`mx_noise2d(p)`, `mx_noise3d(p)` and their `_vec3` forms",
          "`J(p)·dp`: each corner's gradient of dp blended as the noise blends, plus the fade's slope "
          "30t²(t − 1)² times the blend's change along each axis", "")


_DOC_DD = ("`mx_noise2d_d`, `mx_noise3d_d` and their `_vec3` forms", "not available (an error where one is needed)",
           "")


def _chain(name: str):
    return lambda d, node, dargs: d.op(name + "_d", (node.args[0], dargs[0]), node.type)
_DOC_CELL = ("`mx_cellnoise2d`, `mx_cellnoise3d`", "0", "at cell faces: 0")


def _noise_doc(dim: int, vector: bool) -> str:
    what = "a colour: three gradients from the hash's three low bytes" if vector else "a float"
    scale = SCALE_2D if dim == 2 else SCALE_3D
    gradients = ("8 gradients (±1, ±2), (±2, ±1) chosen by `h & 7`" if dim == 2 else
                 "Perlin's 12 cube-edge gradients (+4 repeated) chosen by `h & 15`")
    blend = "bilinearly" if dim == 2 else "trilinearly"
    return f"""MaterialX's {dim}D Perlin noise (`mx_perlin_noise_{'vec3' if vector else 'float'}(vec{dim})`), {what}.

The hash of each corner of the cell `⌊p⌋` is lookup3's `bjfinal` of its integer coordinates
(MaterialX's `mx_hash_int`); {gradients}, dotted with the offset to the corner; the corners blended
{blend} with the fade `6t⁵ − 15t⁴ + 10t³` in MaterialX's order, times {scale}. The same float32
operations in the same order as MaterialX's GLSL: bit for bit on a GL that keeps them
(docs/materialx.md). MaterialX's `noise{dim}d` node is `mx_noise{dim}d{'_vec3' if vector else ''}(p)·amplitude + pivot`."""


for _dim, _vector in ((2, False), (3, False), (2, True), (3, True)):
    _name = f"mx_noise{_dim}d" + ("_vec3" if _vector else "")
    _fn = perlin2 if _dim == 2 else perlin3
    _fn_d = perlin2_d if _dim == 2 else perlin3_d
    _helper = f"mx_{'v' if _vector else ''}noise{_dim}d"  # (no type word in a helper's name: tests/test_names.py)
    _result = "vec3" if _vector else "float"
    op(_name, f"{_name}(p: vec{_dim}) -> {_result}", _noise_doc(_dim, _vector),
       numpy=(lambda fn, vec: lambda ev, p: fn(p, vec))(_fn, _vector),
       glsl=f"tg_{_helper}({{p}})", helpers=(_helper,), family=F, accuracy="noise", error=_error,
       derivative_doc=_DOC_D, derivative=_chain(_name))
    op(f"{_name}_d", f"{_name}_d(p: vec{_dim}, dp: vec{_dim}) -> {_result}",
       f"""The change of `{_name}` at p along dp: its Jacobian times dp, analytic.

What the derivatives of `{_name}` are built from (`dx({_name}(p))` is `{_name}_d(p, dx(p))`); also a
directional derivative of your own (a bump's slope along a direction). First derivatives only.""",
       numpy=(lambda fn, vec: lambda ev, p, dp: fn(p, dp, vec))(_fn_d, _vector),
       glsl=f"tg_{_helper}_d({{p}}, {{dp}})", helpers=(f"{_helper}_d",), family=F, accuracy="noise",
       error=_error, derivative=not_differentiable(_SECOND), derivative_doc=_DOC_DD)

op("mx_cellnoise2d", "mx_cellnoise2d(p: vec2) -> float",
   """MaterialX's 2D cell noise (`mx_cell_noise_float(vec2)`): one value in [0, 1] per unit cell.

`float(h) / float(0xffffffff)` of the lookup3 hash h of `⌊p⌋` (`mx_hash_int(x, y)`); the float32
divisor rounds to 2³², so the value is h rounded to float32 times 2⁻³², exactly on both backends.""",
   numpy=lambda ev, p: cell2(p), glsl="tg_mx_cellnoise2d({p})", helpers=("mx_cellnoise2d",), family=F,
   accuracy="exact", error=P.exact_result, derivative_doc=_DOC_CELL, derivative=PIECEWISE_CONSTANT)

op("mx_cellnoise3d", "mx_cellnoise3d(p: vec3) -> float",
   """MaterialX's 3D cell noise (`mx_cell_noise_float(vec3)`): one value in [0, 1] per unit cell.

As `mx_cellnoise2d`, of the three coordinates of `⌊p⌋` (`mx_hash_int(x, y, z)`).""",
   numpy=lambda ev, p: cell3(p), glsl="tg_mx_cellnoise3d({p})", helpers=("mx_cellnoise3d",), family=F,
   accuracy="exact", error=P.exact_result, derivative_doc=_DOC_CELL, derivative=PIECEWISE_CONSTANT)


_WORLEY_JITTER = ("the derivative of MaterialX's worley distance is taken along the point only: a jitter "
                  "that varies from pixel to pixel moves the feature points, which it does not follow")


def _worley_derivative(d, node: Node, dargs: list[int | None]) -> int | None:
    """Solid cells are piecewise constant (zero); a distance changes by −(offset·dp)/F, the op's
    ``_d``; refused where the jitter itself varies."""
    if node.attr("style") == "solid":
        return None
    if dargs[1] is not None:
        raise DerivativeError(_WORLEY_JITTER)
    if dargs[0] is None:
        return None
    return d.op(node.op + "_d", (node.args[0], dargs[0], node.args[1]), node.type)


def _worley_d_error(s: P.Site):
    """As the noise (:data:`ROUNDING`), but a distance's slope jumps where two feature points
    swap rank: pixels where one of the ranks it reads (and the next, which can take its place) are
    as near as rounding and the point's deviation allow are flagged."""
    p, dp, jitter = (np.asarray(a, np.float64) for a in s.args)
    nearest = s.node.type.width
    best, _ = worley_search(p, jitter, nearest + 1)
    delta = np.max(np.abs(np.asarray(s.deltas[0], np.float64)), axis=-1, initial=0.0) if np.ndim(s.deltas[0]) \
        else np.abs(float(s.deltas[0]))
    tie = np.zeros((), bool)
    for k in range(nearest):
        band = ROUNDING * np.maximum(1.0, best[k + 1]) + 4.0 * np.sqrt(best[k + 1]) * delta
        tie = tie | (best[k + 1] - best[k] <= band)  # shapes broadcast: a uniform point, a varying deviation
    bound, _ = _error(s)
    return bound, tie


def _worley_error(s: P.Site):
    """Distances: MaterialX's operations in its order, as the noise (:data:`ROUNDING`).  Solid
    cells: exact values, but a different cell (an unrelated value) where the two nearest feature
    points are as near as rounding and the point's own deviation can reorder them, or where the
    nearest one sits that close to a cell face: those pixels are flagged."""
    if s.node.attr("style") == "distance":
        return _error(s)
    p, jitter = (np.asarray(a, np.float64) for a in s.args)
    near = worley(p, jitter, 2, False)
    delta = np.max(np.abs(np.asarray(s.deltas[0], np.float64)), axis=-1, initial=0.0) if np.ndim(s.deltas[0]) \
        else np.abs(float(s.deltas[0]))
    band = ROUNDING * np.maximum(1.0, near[..., 1] ** 2) + 4.0 * near[..., 1] * delta
    tie = near[..., 1] ** 2 - near[..., 0] ** 2 <= band
    return np.zeros(()), tie


def _worley_doc(dim: int, nearest: int) -> str:
    what = {1: "a float: the nearest", 2: "a vec2: the nearest two", 3: "a vec3: the nearest three"}[nearest]
    return f"""MaterialX's `worleynoise{dim}d` ({what}; `mx_worley_noise_{'float' if nearest == 1 else f'vec{nearest}'}(vec{dim})`).

Each unit cell around ⌊p⌋ (the {3 ** dim} of the {'3×3' if dim == 2 else '3×3×3'} block) holds one feature point at
`cell + (mx_cell_noise_vec3(cell) − ½)·jitter + ½`; `style: distance` gives the Euclidean distances to
the nearest feature points, in increasing order, `solid` the cell noise of the nearest one's cell
(`mx_cell_noise_{'float' if nearest == 1 else 'vec3'}` there{'' if nearest != 2 else ', its first two'}). MaterialX's loop order, strict
`<` and float32 operations in its order; a GL compiler that fuses a multiply and an add (llvmpipe
does, in the squared distance) differs from the interpreter by an ulp or two (docs/materialx.md).
A jitter above 1 lets a point leave its cell, and then the 3ⁿ search can miss a nearer one, as in
MaterialX."""


_DOC_WORLEY = ("`mx_worley2d`, `mx_worley3d` and their `_vec2`, `_vec3` forms",
               "`style: distance`: each distance F changes by −(offset to its feature point · dp)/F, "
               "`mx_worley2d_d(p, dp, jitter)` (an error where the jitter varies); `style: solid`: 0",
               "where two feature points swap rank, the nearer one's; at a feature point 0; solid: 0")
_DOC_WORLEY_D = ("`mx_worley2d_d`, `mx_worley3d_d` and their `_vec2`, `_vec3` forms",
                 "not available (an error where one is needed)", "")
_SECOND_WORLEY = "MaterialX's worley distance has first derivatives only"

for _dim in (2, 3):
    for _nearest in (1, 2, 3):
        _name = f"mx_worley{_dim}d" + ("" if _nearest == 1 else f"_vec{_nearest}")
        _result = "float" if _nearest == 1 else f"vec{_nearest}"
        _pick = {1: ".x", 2: ".xy", 3: ""}[_nearest]
        op(_name, f"{_name}(p: vec{_dim}, jitter: float = 1.0, style: enum(distance|solid) = distance) -> {_result}",
           _worley_doc(_dim, _nearest),
           numpy=(lambda n: lambda ev, p, jitter, style: worley(p, jitter, n, style == "solid"))(_nearest),
           glsl=(lambda d, n, pick: lambda g, node, args: (
               f"tg_mx_worley{d}d({args['p']}, {args['jitter']}, {int(node.attr('style') == 'solid')}, {n}){pick}"))(
               _dim, _nearest, _pick),
           helpers=(f"mx_worley{_dim}d",), family=F, accuracy="noise", error=_worley_error,
           derivative=_worley_derivative, derivative_doc=_DOC_WORLEY)
        op(f"{_name}_d", f"{_name}_d(p: vec{_dim}, dp: vec{_dim}, jitter: float = 1.0) -> {_result}",
           f"""The change of `{_name}`'s distances at p along dp (`style: distance`): a feature point stays
put as the point moves, so each distance F changes by −(offset to its point · dp)/F, 0 at the point itself.

What `dx({_name}(p))` is built from (`{_name}_d(p, dx(p), jitter)`); also a directional derivative of
your own. Where two feature points swap rank the slope jumps; first derivatives only.""",
           numpy=(lambda n: lambda ev, p, dp, jitter: worley_d(p, dp, jitter, n))(_nearest),
           glsl=(lambda d, pick: lambda g, node, args: (
               f"tg_mx_worley{d}d_d({args['p']}, {args['dp']}, {args['jitter']}){pick}"))(_dim, _pick),
           helpers=(f"mx_worley{_dim}d_d",), family=F, accuracy="noise", error=_worley_d_error,
           derivative=not_differentiable(_SECOND_WORLEY), derivative_doc=_DOC_WORLEY_D)


def _fractal(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    """MaterialX's loop: ``result += amplitude·noise(p); amplitude *= diminish; p *= lacunarity``
    from amplitude 1, in that order (of the 2D or 3D noise, as the point is)."""
    p, lacunarity, diminish = args
    dim = b.type(p).width
    basis = f"mx_noise{dim}d_vec3" if node.type.width == 3 else f"mx_noise{dim}d"
    total, amplitude = None, None
    for _ in range(node.attr("octaves")):
        n = b.op(basis, (p,), node.type)
        term = n if amplitude is None else b.mul(amplitude, n)
        total = term if total is None else b.add(total, term)
        amplitude = diminish if amplitude is None else b.mul(amplitude, diminish)
        p = b.mul(p, lacunarity)
    return total


_FRACTAL_DOC = f"""MaterialX's `fractalD`: `Σ_{{i<octaves}} diminishⁱ · mx_noiseD(lacunarityⁱ · p)`WHAT.

MaterialX's loop, in its order: the sum starts at 0, each octave adds `amplitude · noise(p)`, then
multiplies the amplitude by `diminish` and the point by `lacunarity`; so the float32 sum is
MaterialX's bit for bit where the GL keeps each product and sum (a compiler that fuses
`sum + amplitude·noise` into one rounding, as llvmpipe does, agrees exactly only while the amplitudes
are powers of two: `diminish` 0.5, the default). `octaves` is 1 to {MAX_OCTAVES}. MaterialX's node multiplies the sum by its
`amplitude` input."""

for _dim in (2, 3):
    _doc = _FRACTAL_DOC.replace("fractalD", f"fractal{_dim}d").replace("noiseD", f"noise{_dim}d")
    composite(f"mx_fractal{_dim}d", f"mx_fractal{_dim}d(p: vec{_dim}, octaves: const int = 3, lacunarity: float = 2.0, "
              "diminish: float = 0.5) -> float", _doc.replace("WHAT", ""), build=_fractal, family=F,
              accuracy="noise", check_attrs=check_octaves)
    composite(f"mx_fractal{_dim}d_vec3", f"mx_fractal{_dim}d_vec3(p: vec{_dim}, octaves: const int = 3, "
              "lacunarity: float = 2.0, diminish: float = 0.5) -> vec3",
              _doc.replace("WHAT", f", of `mx_noise{_dim}d_vec3` (a colour)"),
              build=_fractal, family=F, accuracy="noise", check_attrs=check_octaves)

