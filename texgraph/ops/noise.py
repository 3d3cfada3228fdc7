"""Noise ops: integer-hashed lattice noise, Ken Perlin's improved noise, the hashed gradient noise
(his noise on the pcg3d lattice hash: the default basis of fbm and turbulence), turbulence and fBm.

Lattice values come from the pcg3d integer hash (Jarzynski & Olano 2020, "Hash Functions for GPU
Rendering") on 32-bit unsigned ints, so both backends get identical bits.  A point's lattice cell is
``floor(p)`` clamped to [-2³¹, 2³¹ − 128] (the float32 range of int; GLSL's ``int()`` of a larger
float is undefined), converted to int and then to uint with the same bits.  Beyond 2²⁴ every float32
is an integer, so noise there is sampled at lattice points only; beyond 2³¹ the cell stops moving.

Accuracy.  The fractional part ``p − ⌊p⌋`` is exact in float32 at every magnitude, so at a given
float32 point the float32 noise differs from float64 only by the rounding of its own arithmetic.
First-order error analysis with u = 2⁻²⁴ bounds that by 550u ≈ 3.3e-5 for ``perlin`` (the fade
polynomial's rounding, ≤ 43u, times the spread of the corner terms, ≤ 4, at each of three lerp
levels) and 52u ≈ 3.1e-6 for ``value_noise`` (weights ≤ 7.7u each over three levels); measured, the
worst cases are about 33u and 5u.  The float32 *input*, however, is only as fine as the float32
spacing at |p| (2⁻⁷ ≈ 0.0078 at 10⁵): a graph that computes p in float32 differs from float64 by up
to the noise's Lipschitz constant (25.5 for perlin, 9 for value noise, per unit of max-norm
displacement) times that input error.  The GLSL is the same operations in the same order (no
built-in ``mix``, ``fract`` or ``mod``), so a GLSL compiler that keeps them reproduces the interpreter
bit for bit (Mesa's llvmpipe mostly does).  GLSL lets compilers reassociate and fuse float
operations not marked ``precise`` (a qualifier GLSL 3.30 and ESSL 3.00 lack); llvmpipe does so when
constants allow it (a constant z with fraction ½ makes two weights 0.5, and it regroups the sum), and
GPUs fuse ``a·b + c``.  Those results differ by rounding only and obey the same bounds.  Integer
lattice values and hashes cannot be reordered: they are identical everywhere.  The GLSL lives in
``glsl/noise.glsl``.
"""
from __future__ import annotations

import numpy as np

from ..ir import Node, NodeBuilder
from ..types import BOOL, FLOAT, VEC3
from . import precision as P
from .registry import PIECEWISE_CONSTANT, composite, not_differentiable, op

F = "noise"
MAX_OCTAVES = 16
LATTICE_MIN = -2.0**31
LATTICE_MAX = 2147483520.0  # the largest float32 below 2³¹

# Ken Perlin's permutation table (ImprovedNoise, 2002), twice over so that p[i + 1] needs no wrap.
PERMUTATION = np.array([
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30, 69, 142,
    8, 99, 37, 240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94, 252, 219, 203, 117,
    35, 11, 32, 57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171, 168, 68, 175, 74, 165, 71,
    134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122, 60, 211, 133, 230, 220, 105, 92, 41,
    55, 46, 245, 40, 244, 102, 143, 54, 65, 25, 63, 161, 1, 216, 80, 73, 209, 76, 132, 187, 208, 89,
    18, 169, 200, 196, 135, 130, 116, 188, 159, 86, 164, 100, 109, 198, 173, 186, 3, 64, 52, 217, 226,
    250, 124, 123, 5, 202, 38, 147, 118, 126, 255, 82, 85, 212, 207, 206, 59, 227, 47, 16, 58, 17, 182,
    189, 28, 42, 223, 183, 170, 213, 119, 248, 152, 2, 44, 154, 163, 70, 221, 153, 101, 155, 167, 43,
    172, 9, 129, 22, 39, 253, 19, 98, 108, 110, 79, 113, 224, 232, 178, 185, 112, 104, 218, 246, 97,
    228, 251, 34, 242, 193, 238, 210, 144, 12, 191, 179, 162, 241, 81, 51, 145, 235, 249, 14, 239,
    107, 49, 192, 214, 31, 181, 199, 106, 157, 184, 84, 204, 176, 115, 121, 50, 45, 127, 4, 150, 254,
    138, 236, 205, 93, 222, 114, 67, 29, 24, 72, 243, 141, 128, 195, 78, 66, 215, 61, 156, 180,
], dtype=np.int64)
_PERM2 = np.concatenate([PERMUTATION, PERMUTATION])

# ---------------------------------------------------------------- integer hashing
def lattice(i: np.ndarray) -> np.ndarray:
    """uint32 lattice coordinates of floored points ``i`` (clamped to the int range, as in GLSL)."""
    return np.clip(i, LATTICE_MIN, LATTICE_MAX).astype(np.int32).astype(np.uint32)


def pcg3d(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The pcg3d hash of uint32 triples (wrapping 32-bit arithmetic, as GLSL's uint)."""
    with np.errstate(over="ignore"):
        x = np.asarray(x, np.uint32) * np.uint32(1664525) + np.uint32(1013904223)
        y = np.asarray(y, np.uint32) * np.uint32(1664525) + np.uint32(1013904223)
        z = np.asarray(z, np.uint32) * np.uint32(1664525) + np.uint32(1013904223)
        x = x + y * z
        y = y + z * x
        z = z + x * y
        x, y, z = x ^ (x >> np.uint32(16)), y ^ (y >> np.uint32(16)), z ^ (z >> np.uint32(16))
        x = x + y * z
        y = y + z * x
        z = z + x * y
    return x, y, z


def _top24(h: np.ndarray, dt) -> np.ndarray:
    """The top 24 bits of a hash as a float (exact in float32)."""
    return (h >> np.uint32(8)).astype(dt)


# ---------------------------------------------------------------- the noises
def cell_noise(p: np.ndarray) -> np.ndarray:
    """pcg3d of the lattice cell of ``p``, as a float in [0, 1)."""
    dt = p.dtype.type
    c = lattice(np.floor(p))
    return _top24(pcg3d(c[..., 0], c[..., 1], c[..., 2])[0], dt) * dt(2.0**-24)


def _omega(t: np.ndarray) -> np.ndarray:
    """The cubic Hermite weight ω(t) = 2|t|³ − 3t² + 1, for |t| in [0, 1]."""
    return (2 * t - 3) * t * t + 1


def value_noise(p: np.ndarray) -> np.ndarray:
    """Σ ω(x − i)·ω(y − j)·ω(z − k)·r(i, j, k) over the 8 lattice points around ``p``."""
    dt = p.dtype.type
    i = np.floor(p)
    f = p - i
    w0, w1 = _omega(f), _omega(1 - f)
    c = lattice(i)
    d = c + np.uint32(1)  # wraps like GLSL's uint

    def r(x, y, z):
        return _top24(pcg3d(x, y, z)[0], dt) * dt(2.0**-23) - 1

    cx, cy, cz = c[..., 0], c[..., 1], c[..., 2]
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    wx0, wy0, wz0 = w0[..., 0], w0[..., 1], w0[..., 2]
    wx1, wy1, wz1 = w1[..., 0], w1[..., 1], w1[..., 2]
    x00 = wx0 * r(cx, cy, cz) + wx1 * r(dx, cy, cz)
    x10 = wx0 * r(cx, dy, cz) + wx1 * r(dx, dy, cz)
    x01 = wx0 * r(cx, cy, dz) + wx1 * r(dx, cy, dz)
    x11 = wx0 * r(cx, dy, dz) + wx1 * r(dx, dy, dz)
    return wz0 * (wy0 * x00 + wy1 * x10) + wz1 * (wy0 * x01 + wy1 * x11)


def _grad(h: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """Perlin's 12 (+4 repeated) gradient directions, chosen by ``h & 15``, dotted with (x, y, z)."""
    h = h & 15
    u = np.where(h < 8, x, y)
    v = np.where(h < 4, y, np.where((h == 12) | (h == 14), x, z))
    return np.where(h & 1 == 0, u, -u) + np.where(h & 2 == 0, v, -v)


def _lerp(t, a, b):
    return a + t * (b - a)


def _perlin_cell(p: np.ndarray):
    """p's lattice cell as Perlin's reference walks it: the offsets f and f − 1 from its corners,
    the fade weights s, and the permutation-table indices aa, ab, ba, bb of its corners."""
    i = np.floor(p)
    f = p - i
    # ⌊p⌋ mod 256 in float is exact at every magnitude; "& 255" keeps NaN inputs from indexing out.
    c = (i - 256 * np.floor(i * 0.00390625)).astype(np.int64) & 255
    s = f * f * f * (f * (f * 6 - 15) + 10)
    P = _PERM2
    a = P[c[..., 0]] + c[..., 1]
    aa, ab = P[a] + c[..., 2], P[a + 1] + c[..., 2]
    b = P[c[..., 0] + 1] + c[..., 1]
    ba, bb = P[b] + c[..., 2], P[b + 1] + c[..., 2]
    return f, f - 1, s, (aa, ab, ba, bb)


def perlin(p: np.ndarray) -> np.ndarray:
    """Ken Perlin's improved noise (2002), vectorised; in float64 it is his reference, bit for bit."""
    f, g, s, (aa, ab, ba, bb) = _perlin_cell(p)
    P = _PERM2
    fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
    gx, gy, gz = g[..., 0], g[..., 1], g[..., 2]
    u, v, w = s[..., 0], s[..., 1], s[..., 2]
    return _lerp(w, _lerp(v, _lerp(u, _grad(P[aa], fx, fy, fz), _grad(P[ba], gx, fy, fz)),
                          _lerp(u, _grad(P[ab], fx, gy, fz), _grad(P[bb], gx, gy, fz))),
                 _lerp(v, _lerp(u, _grad(P[aa + 1], fx, fy, gz), _grad(P[ba + 1], gx, fy, gz)),
                          _lerp(u, _grad(P[ab + 1], fx, gy, gz), _grad(P[bb + 1], gx, gy, gz))))


# ---------------------------------------------------------------- hashed gradient noise
# Perlin's improved noise with his permutation table replaced by the pcg3d hash of each corner:
# the same fade, the same 16 gradients (picked by the top 4 bits of pcg3d(corner).x) and the same
# trilinear lerps, in the same order.  GPUs and llvmpipe read a dynamically indexed constant
# array slowly; integer arithmetic they do at full speed.  Where the z fade is exactly 0 (a point
# on a lattice plane of z: a 2D bake's position.z = 0) the four upper corners carry no weight and
# are not computed, on both backends (the value is the lower face's, bit for bit: see
# _gradient_noise_corners for why no −0 can appear).
_PCG_MUL, _PCG_ADD = np.uint32(1664525), np.uint32(1013904223)


def _pcg3d_x(x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """``pcg3d(...)[0]`` of coordinates already through pcg3d's first step (v·1664525 + 1013904223),
    which the corners of a cell share: the x output only (the other two are not computed)."""
    with np.errstate(over="ignore"):
        x = x + y * z
        y = y + z * x
        z = z + x * y
        x, y, z = x ^ (x >> np.uint32(16)), y ^ (y >> np.uint32(16)), z ^ (z >> np.uint32(16))
        return x + y * z


def _gradient_cell(p: np.ndarray):
    """p's cell: offsets f and f − 1, fade s, and the corners' coordinates through pcg3d's first
    step, lower (``lo``) and upper (``hi``) per axis: (c + 1)·a + b wraps to c·a + b + a."""
    i = np.floor(p)
    f = p - i
    s = f * f * f * (f * (f * 6 - 15) + 10)
    with np.errstate(over="ignore"):
        lo = lattice(i) * _PCG_MUL + _PCG_ADD
        hi = lo + _PCG_MUL
    return f, f - 1, s, lo, hi


def _gradient_hash(lo, hi, corner: str) -> np.ndarray:
    """The top 4 bits of pcg3d(corner).x, the corner named by 0 (lower) or 1 (upper) per axis."""
    x, y, z = ((hi if b == "1" else lo)[..., k] for k, b in enumerate(corner))
    return _pcg3d_x(x, y, z) >> np.uint32(28)


def gradient_noise(p: np.ndarray) -> np.ndarray:
    """Hashed gradient noise: Perlin's improved noise (2002) whose corner gradients are picked by
    the top 4 bits of ``pcg3d(corner).x`` instead of his permutation table."""
    f, g, s, lo, hi = _gradient_cell(p)
    fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
    gx, gy, gz = g[..., 0], g[..., 1], g[..., 2]
    u, v, w = s[..., 0], s[..., 1], s[..., 2]
    h = lambda corner: _gradient_hash(lo, hi, corner)  # noqa: E731
    y0 = _lerp(v, _lerp(u, _grad(h("000"), fx, fy, fz), _grad(h("100"), gx, fy, fz)),
               _lerp(u, _grad(h("010"), fx, gy, fz), _grad(h("110"), gx, gy, fz)))
    flat = w == 0
    if flat.all():  # every point on a lattice plane of z: the upper corners weigh 0
        return y0
    y1 = _lerp(v, _lerp(u, _grad(h("001"), fx, fy, gz), _grad(h("101"), gx, fy, gz)),
               _lerp(u, _grad(h("011"), fx, gy, gz), _grad(h("111"), gx, gy, gz)))
    return np.where(flat, y0, _lerp(w, y0, y1))


# ---------------------------------------------------------------- analytic gradients
# Each corner (or partial sum) is a (gradient, value) pair on the last axis, (..., 4), blended as
# the noise blends values, with the blend weights' slopes applied to the values' difference.
def _perlin_dlerp(s, ds, axis: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """lerp(s, a, b) of (gradient, value) pairs, plus s′·(b − a)'s value along ``axis``."""
    r = a + s[..., None] * (b - a)
    r[..., axis] += ds * (b[..., 3] - a[..., 3])
    return r


def _perlin_corner(h: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
    """A corner's (gradient direction, grad(h, x, y, z)): the two signed unit axes grad() adds."""
    h = h & 15
    eye = np.eye(3, dtype=x.dtype)
    u = eye[np.where(h < 8, 0, 1)] * np.where(h & 1 == 0, 1, -1)[..., None].astype(x.dtype)
    v = eye[np.where(h < 4, 1, np.where((h == 12) | (h == 14), 0, 2))] * \
        np.where(h & 2 == 0, 1, -1)[..., None].astype(x.dtype)
    return np.concatenate([u + v, _grad(h, x, y, z)[..., None]], axis=-1)


def perlin_gradient(p: np.ndarray) -> np.ndarray:
    """∇perlin(p), analytic: the trilinear blend of the corners' gradients plus the fade's slope
    s′(t) = 30t²(t − 1)² times the blend's change along each axis."""
    f, g, s, (aa, ab, ba, bb) = _perlin_cell(p)
    ds = 30 * f * f * g * g
    P = _PERM2
    fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
    gx, gy, gz = g[..., 0], g[..., 1], g[..., 2]
    u, v, w = s[..., 0], s[..., 1], s[..., 2]
    du, dv, dw = ds[..., 0], ds[..., 1], ds[..., 2]
    x00 = _perlin_dlerp(u, du, 0, _perlin_corner(P[aa], fx, fy, fz), _perlin_corner(P[ba], gx, fy, fz))
    x10 = _perlin_dlerp(u, du, 0, _perlin_corner(P[ab], fx, gy, fz), _perlin_corner(P[bb], gx, gy, fz))
    x01 = _perlin_dlerp(u, du, 0, _perlin_corner(P[aa + 1], fx, fy, gz), _perlin_corner(P[ba + 1], gx, fy, gz))
    x11 = _perlin_dlerp(u, du, 0, _perlin_corner(P[ab + 1], fx, gy, gz), _perlin_corner(P[bb + 1], gx, gy, gz))
    y0, y1 = _perlin_dlerp(v, dv, 1, x00, x10), _perlin_dlerp(v, dv, 1, x01, x11)
    return _perlin_dlerp(w, dw, 2, y0, y1)[..., :3]


def gradient_noise_gradient(p: np.ndarray) -> np.ndarray:
    """∇gradient_noise(p), analytic, as perlin_gradient: the trilinear blend of the corners'
    gradients plus the fade's slope s′(t) = 30t²(t − 1)² times the blend's change along each axis
    (on a lattice plane of z, where both the fade and its slope are 0, the lower face's alone)."""
    f, g, s, lo, hi = _gradient_cell(p)
    ds = 30 * f * f * g * g
    fx, fy, fz = f[..., 0], f[..., 1], f[..., 2]
    gx, gy, gz = g[..., 0], g[..., 1], g[..., 2]
    u, v, w = s[..., 0], s[..., 1], s[..., 2]
    du, dv, dw = ds[..., 0], ds[..., 1], ds[..., 2]
    h = lambda corner: _gradient_hash(lo, hi, corner)  # noqa: E731
    x00 = _perlin_dlerp(u, du, 0, _perlin_corner(h("000"), fx, fy, fz), _perlin_corner(h("100"), gx, fy, fz))
    x10 = _perlin_dlerp(u, du, 0, _perlin_corner(h("010"), fx, gy, fz), _perlin_corner(h("110"), gx, gy, fz))
    y0 = _perlin_dlerp(v, dv, 1, x00, x10)
    flat = (w == 0) & (dw == 0)
    if flat.all():
        return y0[..., :3]
    x01 = _perlin_dlerp(u, du, 0, _perlin_corner(h("001"), fx, fy, gz), _perlin_corner(h("101"), gx, fy, gz))
    x11 = _perlin_dlerp(u, du, 0, _perlin_corner(h("011"), fx, gy, gz), _perlin_corner(h("111"), gx, gy, gz))
    y1 = _perlin_dlerp(v, dv, 1, x01, x11)
    return np.where(flat[..., None], y0, _perlin_dlerp(w, dw, 2, y0, y1))[..., :3]


def _value_dblend(w0, w1, k, axis: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """w0·a + w1·b of (gradient, value) pairs, whose weights' slopes along ``axis`` are −k, +k."""
    r = w0[..., None] * a + w1[..., None] * b
    r[..., axis] += k * (b[..., 3] - a[..., 3])
    return r


def value_noise_gradient(p: np.ndarray) -> np.ndarray:
    """∇value_noise(p), analytic: ω′(t) = 6t(t − 1), so the weights ω(f) and ω(1 − f) have slopes
    −k and +k with k = 6f(1 − f)."""
    dt = p.dtype.type
    i = np.floor(p)
    f = p - i
    w0, w1 = _omega(f), _omega(1 - f)
    k = 6 * f * (1 - f)
    c = lattice(i)
    d = c + np.uint32(1)

    def r(x, y, z):
        value = _top24(pcg3d(x, y, z)[0], dt) * dt(2.0**-23) - 1
        return np.concatenate([np.zeros(np.shape(value) + (3,), dtype=dt), value[..., None]], axis=-1)

    cx, cy, cz = c[..., 0], c[..., 1], c[..., 2]
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    wx0, wy0, wz0 = w0[..., 0], w0[..., 1], w0[..., 2]
    wx1, wy1, wz1 = w1[..., 0], w1[..., 1], w1[..., 2]
    kx, ky, kz = k[..., 0], k[..., 1], k[..., 2]
    x00 = _value_dblend(wx0, wx1, kx, 0, r(cx, cy, cz), r(dx, cy, cz))
    x10 = _value_dblend(wx0, wx1, kx, 0, r(cx, dy, cz), r(dx, dy, cz))
    x01 = _value_dblend(wx0, wx1, kx, 0, r(cx, cy, dz), r(dx, cy, dz))
    x11 = _value_dblend(wx0, wx1, kx, 0, r(cx, dy, dz), r(dx, dy, dz))
    y0, y1 = _value_dblend(wy0, wy1, ky, 1, x00, x10), _value_dblend(wy0, wy1, ky, 1, x01, x11)
    return _value_dblend(wz0, wz1, kz, 2, y0, y1)[..., :3]


BASIS_OPS = {"perlin": "perlin", "value": "value_noise", "gradient": "gradient_noise"}  # each basis's op


def check_octaves(attrs: dict) -> tuple[str, str] | None:
    """A diagnostic for an octave count the ops do not accept, or None."""
    n = attrs.get("octaves")
    if not 1 <= n <= MAX_OCTAVES:
        return "octaves", f"octaves must be between 1 and {MAX_OCTAVES}, got {n}"
    return None


# ---------------------------------------------------------------- ops
def _chain(gradient: str):
    """The rule of a noise: ∇noise(p)·dp."""
    return lambda d, node, dargs: d.dot(d.op(gradient, node.args, VEC3), dargs[0])


op("cell_noise", "cell_noise(p: P) -> float",
   """A random value in [0, 1) per unit lattice cell: the top 24 bits of `pcg3d(⌊p⌋)` times 2⁻²⁴.

White noise constant over each cell (OSL's `cellnoise`); the same bits on every backend. Cells are
`⌊p⌋` clamped to [−2³¹, 2³¹ − 128].""",
   numpy=lambda ev, p: cell_noise(p), glsl="tg_cell_noise({p})", helpers=("cell_noise",), family=F,
   derivative_doc=('`cell_noise`, `checker`', '0', 'at cell faces: 0'),
   accuracy="exact",
   derivative=PIECEWISE_CONSTANT)

op("value_noise", "value_noise(p: P) -> float",
   """Value-lattice noise in [−1, 1] (the interpolated lattice of random values that older texts call "Perlin noise").

`n(p) = Σ ω(x − i)·ω(y − j)·ω(z − k)·r(i, j, k)` over the 8 lattice points (i, j, k) around p, with
the cubic weight `ω(t) = 2|t|³ − 3t² + 1` (ω(0) = 1, ω(±1) = 0, ω(t) + ω(1 − t) = 1) and lattice
values `r(i, j, k) = top24(pcg3d(i, j, k).x)·2⁻²³ − 1` in [−1, 1). At a lattice point it is r exactly.
Lipschitz constant ≤ 3·1.5·2 = 9 (|ω′| ≤ 1.5, |Δr| < 2 per axis).

Accuracy: at a float32 point, within 52·2⁻²⁴ of float64 at any magnitude (the fractional part
p − ⌊p⌋ is exact); a point computed in float32 adds 9 times its error (the float32 spacing at |p|
is 2⁻⁷ at 10⁵).""",
   numpy=lambda ev, p: value_noise(p), glsl="tg_value_noise({p})", helpers=("value_noise",), family=F,
   derivative_doc=('`perlin(p)`, `value_noise(p)`', '`∇noise(p)·dp`, with the analytic gradients below', ''),
   accuracy="noise",
   derivative=_chain("value_noise_gradient"))

op("perlin", "perlin(p: P) -> float",
   """Ken Perlin's improved gradient noise (2002), in about [−1, 1]; 0 at every lattice point.

Exactly his reference `ImprovedNoise`: cell `⌊p⌋ mod 256` through his permutation table `P`, fade
`s(t) = 6t⁵ − 15t⁴ + 10t³`, and at each corner the gradient `grad(h, x, y, z)` picked by `h & 15`
from the 12 cube-edge directions (+4 repeated), dotted with the offset to the corner; the 8 are
blended by trilinear `lerp` with weights s(fract p). In float64 it reproduces the reference to
rounding. Lipschitz constant ≤ 3·(1.875·4 + 1) = 25.5 (|s′| ≤ 1.875, |grad·d| ≤ 2).

Accuracy: at a float32 point, within 550·2⁻²⁴ of float64 at any magnitude (the fractional part
p − ⌊p⌋ is exact); a point computed in float32 adds 25.5 times its error (the float32 spacing at
|p| is 2⁻⁷ at 10⁵).""",
   numpy=lambda ev, p: perlin(p), glsl="tg_perlin({p})", helpers=("perlin",), family=F,
   derivative_doc=('`perlin(p)`, `value_noise(p)`', '`∇noise(p)·dp`, with the analytic gradients below', ''),
   accuracy="noise",
   derivative=_chain("perlin_gradient"))

op("gradient_noise", "gradient_noise(p: P) -> float",
   """Hashed gradient noise in about [−1, 1]: Perlin's improved noise on the pcg3d lattice hash; 0 at every lattice point.

Perlin's `perlin` with one change: the gradient at a lattice point c is picked by the top 4 bits
of `pcg3d(c).x` (the integer hash of `cell_noise` and `value_noise`, the same bits on every
backend) instead of by his permutation table, from the same 12 cube-edge directions (+4
repeated). The fade `s(t) = 6t⁵ − 15t⁴ + 10t³`, the corner terms and the trilinear lerps are his,
in his order, so every bound of `perlin` holds: Lipschitz constant ≤ 25.5, |n| below about 1
(measured extremes −0.93, 0.99), mean of |n| 0.2202. Cells are `⌊p⌋` clamped to
[−2³¹, 2³¹ − 128] as for `value_noise`; it does not repeat every 256 cells as `perlin` does.

Faster than `perlin` on the GPU (no dynamically indexed array: docs/performance.md), and the
default basis of `fbm` and `turbulence`. On a lattice plane of z (`p.z` an integer: a 2D bake's
`position.z` is 0) the fade along z is 0 and the four upper corners are skipped on both backends,
with the same value bit for bit: the interpreter then computes half the corners (a 2D bake's fBm
takes 0.66× Perlin's time, a 3D one 1.12×); on llvmpipe, which runs both sides of a branch, only a
z the shader compiler sees as a constant saves the work. A NaN or infinite component gives NaN.

Accuracy: at a float32 point, within 550·2⁻²⁴ of float64 at any magnitude (the fractional part
p − ⌊p⌋ is exact); a point computed in float32 adds 25.5 times its error.""",
   numpy=lambda ev, p: gradient_noise(p), glsl="tg_gradient_noise({p})", helpers=("gradient_noise",), family=F,
   derivative_doc=('`gradient_noise(p)`', '`∇gradient_noise(p)·dp`, with its analytic gradient', ''),
   accuracy="noise", error=P.gradient_noise_error,
   derivative=_chain("gradient_noise_gradient"))

_SECOND = "noise has first derivatives only (a derivative of a noise's derivative is not available)"

op("perlin_gradient", "perlin_gradient(p: vec3) -> vec3",
   """The analytic gradient ∇perlin(p), from which derivatives of `perlin` are built.""",
   numpy=lambda ev, p: perlin_gradient(p), glsl="tg_perlin_gradient({p})", helpers=("perlin_gradient",),
   family=F, hidden=True, accuracy="noise", derivative=not_differentiable(_SECOND))

op("gradient_noise_gradient", "gradient_noise_gradient(p: vec3) -> vec3",
   """The analytic gradient ∇gradient_noise(p), from which derivatives of `gradient_noise` are built.""",
   numpy=lambda ev, p: gradient_noise_gradient(p), glsl="tg_gradient_noise_gradient({p})",
   helpers=("gradient_noise_gradient",), family=F, hidden=True, accuracy="noise",
   error=P.gradient_noise_gradient_error, derivative=not_differentiable(_SECOND))

op("value_noise_gradient", "value_noise_gradient(p: vec3) -> vec3",
   """The analytic gradient ∇value_noise(p), from which derivatives of `value_noise` are built.""",
   numpy=lambda ev, p: value_noise_gradient(p), glsl="tg_value_noise_gradient({p})",
   helpers=("value_noise_gradient",), family=F, hidden=True, accuracy="noise",
   derivative=not_differentiable(_SECOND))


# ---------------------------------------------------------------- octaves a pixel can show
# An octave of frequency f sampled with a footprint w (in p's units) spans t = f·w lattice cells per
# pixel.  It is kept whole while t ≤ FADE_START, faded linearly to its mean until t = 2·FADE_START
# (one octave further: the next octave's t is twice this one's, so the fade spans about one
# octave and leaves no band), and replaced by its mean beyond.  The noise's main frequency is
# about one cycle per lattice cell, so t = ½ is its Nyquist limit.
FADE_START = 0.5
FADE_SLOPE = 1.0 / FADE_START  # a = clamp(2 − t·FADE_SLOPE, 0, 1)
# Means over many cells, measured in float64 (3.2M points each, standard error 1e-4): the value a
# faded octave is replaced by.  Signed noise has mean 0 (Perlin's by the symmetry of its
# gradients, value noise's by the symmetry of its lattice values about 0).
ABS_MEAN = {"perlin": 0.2204, "value": 0.3030, "gradient": 0.2202}
# A footprint that is NaN, infinite or above this counts as this: every octave fades to its mean.
HUGE_FOOTPRINT = 1e30


def footprint(b: NodeBuilder, p: int) -> int:
    """The scalar footprint of a point p: the largest component of ``filterwidth(p)`` (the extent of
    the pixel's box along each axis), each component NaN or above :data:`HUGE_FOOTPRINT` taken as
    that (before the max, which GLSL leaves undefined for NaN)."""
    t = b.type(p)
    fw = b.op("filterwidth", (p,), t)
    huge = b.const(HUGE_FOOTPRINT)
    out = None
    for i in range(t.width):
        c = fw if t.width == 1 else b.swizzle(fw, i)
        c = b.op("select", (b.op("lt", (c, huge), BOOL), c, huge), FLOAT)
        out = c if out is None else b.op("max", (out, c), FLOAT)
    return out


def faded_octaves(b: NodeBuilder, p: int, width: int, frequency: int, amplitude: int, lacunarity: int,
                  gain: int, octaves: int, kind: str, basis: str) -> int:
    """The hidden ``noise_octaves`` node (kept whole for its GLSL loop, expanded by the interpreter)."""
    return b.op("noise_octaves", (p, width, frequency, amplitude, lacunarity, gain), FLOAT, octaves=octaves,
                kind=kind, basis=basis)


def _noise_octaves(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    """Σ amplitude·(a·n + (1 − a)·mean) over the octaves, n = noise(frequency·p) (|noise| for
    ``kind: abs``) and a = clamp(2 − frequency·width·FADE_SLOPE, 0, 1); n is needed only where
    a > 0 (``only(n, a)``), which is what lets the interpreter skip it (docs/antialiasing.md)."""
    p, width, frequency, amplitude, lacunarity, gain = args
    huge = b.const(HUGE_FOOTPRINT)
    width = b.op("abs", (width,), FLOAT)
    width = b.op("select", (b.op("lt", (width, huge), BOOL), width, huge), FLOAT)  # NaN, ∞: huge
    absolute = node.attr("kind") == "abs"
    mean = b.const(ABS_MEAN[node.attr("basis")]) if absolute else None
    total = None
    for _ in range(node.attr("octaves")):
        t = b.mul(b.mul(frequency, width), b.const(FADE_SLOPE))
        a = b.op("min", (b.op("max", (b.sub(b.const(2.0), t), b.const(0.0)), FLOAT), b.const(1.0)), FLOAT)
        n = b.op(BASIS_OPS[node.attr("basis")], (b.mul(frequency, p),), FLOAT)
        if absolute:
            n = b.op("abs", (n,), FLOAT)
        term = b.mul(a, b.op("only", (n, a), FLOAT))
        if absolute:
            term = b.add(term, b.mul(b.sub(b.const(1.0), a), mean))
        total = b.add(total, b.mul(amplitude, term))
        frequency, amplitude = b.mul(frequency, lacunarity), b.mul(amplitude, gain)
    return total


def _noise_octaves_glsl(g, node, args):
    """The native lowering: one loop (``glsl/noise.glsl``) that ends at the first octave faded out
    when every later one is too (a signed sum, lacunarity ≥ 1), and skips the noise of a faded one."""
    basis = node.attr("basis")
    fn = g.helper(f"octaves_{BASIS_OPS[basis]}", user="noise_octaves")
    absolute = node.attr("kind") == "abs"
    mean = repr(ABS_MEAN[basis]) if absolute else "0.0"
    return (f"{fn}({args['p']}, {node.attr('octaves')}, {args['width']}, {args['frequency']}, "
            f"{args['amplitude']}, {args['lacunarity']}, {args['gain']}, {'true' if absolute else 'false'}, {mean})")


composite("noise_octaves",
          "noise_octaves(p: P, width: float, frequency: float, amplitude: float, lacunarity: float, gain: float, "
          "octaves: const int = 6, kind: enum(signed|abs) = signed, basis: enum(perlin|value|gradient) = gradient) -> float",
          """The octave sum of `fbm` and `turbulence` with `filter: box`, for a footprint of your own:
`Σ amplitudeᵢ·(aᵢ·nᵢ + (1 − aᵢ)·m)` with `nᵢ = noise(frequencyᵢ·p)` (`|noise|` for `kind: abs`,
whose mean m is 0.2202 for the hashed gradient noise, 0.2204 for Perlin's and 0.3030 for value
noise; 0 for signed), frequency and
amplitude scaled by `lacunarity` and `gain` per octave, and the fade
`aᵢ = clamp(2 − 2·frequencyᵢ·width, 0, 1)`: an octave is whole while it spans at most half a lattice
cell per pixel (`width` is p's footprint, as `max(filterwidth(p))`), its mean from one cell on.

`fbm(p, filter: box)` is `noise_octaves(p, w, 1, 1, lacunarity, gain)` with w the largest
component of `filterwidth(p)`; `turbulence(p, filter: box)` starts at `frequency` with amplitude
1/frequency. The GLSL loop ends at the first faded-out octave of a signed sum, and the interpreter
computes each octave's noise only where its weight is above 0 (docs/antialiasing.md). `width: 0`
gives the point-sampled sum's value exactly.""",
          build=_noise_octaves, glsl=_noise_octaves_glsl, family=F, accuracy="noise",
          check_attrs=check_octaves)


def _only_d(d, node, dargs):
    return None if dargs[0] is None else d.op("only", (dargs[0], node.args[1]), FLOAT)


op("only", "only(x: float, when: float) -> float",
   """`x` where `when > 0`, else 0: `if when > 0 then x else 0`, with the promise that x is needed
nowhere else (a NaN `when` counts as not above 0).

The interpreter's evaluation plan (texgraph/passes/domains.py) computes x, and everything only x
needs, on the pixels where `when > 0` alone, so work that most pixels skip costs them nothing:
this is how `fbm` and `turbulence` with `filter: box` skip the octaves a pixel cannot show
(docs/antialiasing.md). In GLSL it is the choice `when > 0.0 ? x : 0.0`.""",
   numpy=lambda ev, x, when: np.where(when > 0, x, 0), glsl="({when} > 0.0 ? {x} : 0.0)", family=F, accuracy="exact",
   derivative_doc=("`only(x, when)`", "`only(dx, when)`", "where `when > 0` changes: a jump of the value only"),
   derivative=_only_d)


def _point(attrs: dict) -> bool:
    """The point-sampled call keeps the plain loop; ``filter: box`` expands to the faded octaves."""
    return attrs.get("filter", "point") == "point"


def _octaves(b: NodeBuilder, p: int, frequency: int, amplitude: int, octaves: int, absolute: bool,
             basis: str, lacunarity: int, gain: int) -> int:
    """The octave sum Σ amplitude·noise(frequency·p), each octave's frequency and amplitude scaled
    by ``lacunarity`` and ``gain``: fbm and turbulence are this sum."""
    total = None
    for _ in range(octaves):
        n = b.op(BASIS_OPS[basis], (b.mul(frequency, p),), FLOAT)
        if absolute:
            n = b.op("abs", (n,), FLOAT)
        total = b.add(total, b.mul(amplitude, n))
        frequency, amplitude = b.mul(frequency, lacunarity), b.mul(amplitude, gain)
    return total


def _turbulence(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    """Frequency f, amplitude 1/f (0 for f = 0, texgraph's x / 0), doubling and halving."""
    p, frequency = args
    if node.attr("filter") == "box":
        return faded_octaves(b, p, footprint(b, p), frequency, b.div(b.const(1.0), frequency), b.const(2.0),
                             b.const(0.5), node.attr("octaves"), node.attr("kind"), node.attr("basis"))
    return _octaves(b, p, frequency, b.div(b.const(1.0), frequency), node.attr("octaves"),
                    node.attr("kind") == "abs", node.attr("basis"), b.const(2.0), b.const(0.5))


def _turbulence_glsl(g, node, args):
    """The native lowering: one loop (``glsl/noise.glsl``), the expansion's operations in order."""
    fn = g.helper(f"turbulence_{BASIS_OPS[node.attr('basis')]}", user="turbulence")
    absolute = "true" if node.attr("kind") == "abs" else "false"
    return f"{fn}({args['p']}, {node.attr('octaves')}, {args['frequency']}, {absolute})"


composite("turbulence",
          "turbulence(p: P, octaves: const int = 4, kind: enum(signed|abs) = signed, "
          "basis: enum(perlin|value|gradient) = gradient, frequency: float = 1.0, "
          "filter: enum(point|box) = point) -> float",
          f"""Perlin's 1/f sum (Perlin 1985) of noise over `octaves` doublings of frequency.

`turb(p) = Σ_{{i<octaves}} noise(2ⁱf·p) / (2ⁱf)` with f = `frequency` and noise = `basis`
(`gradient_noise` by default, `perlin` for Ken Perlin's own table, `value_noise`); `kind: abs`
sums `|noise|` instead (Perlin's turbulence, whose creases make marble veins). The amplitude is the
reciprocal of each octave's frequency, so the sum scales as 1/f; `frequency: 0` gives 0.
`octaves` is 1 to {MAX_OCTAVES}. The derivative of `kind: abs` is sign(noise) times the noise's (0
on a crease, where the noise is 0).

Accuracy: with f = 1 the octaves' points scale exactly, so at a float32 point the sum is within
2·E + 2·2⁻²⁴ per octave of float64, E the basis's bound (550·2⁻²⁴ gradient and Perlin, 52·2⁻²⁴
value); a point
computed in float32 adds `octaves` times the basis's Lipschitz constant times its error.""",
          build=_turbulence, glsl=_turbulence_glsl, family=F, accuracy="noise", check_attrs=check_octaves,
          native=_point)


def _fbm(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    p, lacunarity, gain = args
    if node.attr("filter") == "box":
        return faded_octaves(b, p, footprint(b, p), b.const(1.0), b.const(1.0), lacunarity, gain,
                             node.attr("octaves"), "signed", node.attr("basis"))
    return _octaves(b, p, b.const(1.0), b.const(1.0), node.attr("octaves"), False, node.attr("basis"),
                    lacunarity, gain)


def _fbm_glsl(g, node, args):
    """The native lowering: one loop (``glsl/noise.glsl``), the expansion's operations in order."""
    fn = g.helper(f"fbm_{BASIS_OPS[node.attr('basis')]}", user="fbm")
    return f"{fn}({args['p']}, {node.attr('octaves')}, {args['lacunarity']}, {args['gain']})"


composite("fbm",
          "fbm(p: P, octaves: const int = 6, lacunarity: float = 2.0, gain: float = 0.5, "
          "basis: enum(perlin|value|gradient) = gradient, filter: enum(point|box) = point) -> float",
          f"""Fractional Brownian motion: `Σ_{{i<octaves}} gainⁱ · noise(lacunarityⁱ · p)`.

noise = `basis`: `gradient_noise` by default (the hashed lattice, faster on the GPU), `perlin` for
Ken Perlin's own permutation table, `value_noise`. With the defaults each octave doubles the
frequency and halves the amplitude.
`octaves` is 1 to {MAX_OCTAVES}.

Accuracy: with a power-of-two lacunarity the octaves' points scale exactly, so at a float32 point
the sum is within Σ gainⁱ·E + 2·2⁻²⁴ per octave of float64, E the basis's bound (550·2⁻²⁴
gradient and Perlin, 52·2⁻²⁴ value); a point computed in float32 adds Σ (gain·lacunarity)ⁱ times the basis's Lipschitz
constant times its error.""",
          build=_fbm, glsl=_fbm_glsl, family=F, accuracy="noise", check_attrs=check_octaves,
          native=_point)
