"""The noise ops (cell_noise, value_noise, perlin, gradient_noise, turbulence, fbm) against values worked by hand,
Ken Perlin's reference, and each other, on the interpreter (float32, float64) and GL.

Error bounds used below (u = 2⁻²⁴, the float32 unit roundoff), derived in texgraph/ops/noise.py:
- at a float32 point, float32 vs float64: perlin and gradient_noise ≤ 550u, value noise ≤ 52u (first-order bounds
  over the ops' arithmetic; the fractional part p − ⌊p⌋ is exact, so the bound does not grow with
  |p|);
- octave sums with power-of-two frequencies scale points exactly, so turbulence and fBm add at most
  Σ 2⁻ⁱ = 2 of those plus one rounding of the running sum (≤ 2u) per octave;
- a point computed in float32 moves the noise by at most its Lipschitz constant (perlin 25.5,
  value noise 9, per unit of max-norm displacement; times the octave count for a 1/f sum) times the
  input's error, which the tests measure per pixel by rendering the point too.
GL runs the same operations in the same order, but GLSL lets a compiler reassociate or fuse float
operations (nothing is `precise` in GLSL 3.30 / ESSL 3.00). Mesa's llvmpipe does: for a constant z
with fraction ½, both z weights fold to 0.5 and it computes the value-noise sum as
½·(((w0·x01 + w1·x11) + w0·x00) + w1·x10), a different rounding (found by matching every grouping
of the sum against its output, pixel for pixel). So GL is held to the same bound as float32 (both
lie within E of the exact value: 2E apart), and bit-exact only where the arithmetic is exact: integer
hashes and lattice values.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import perlin_reference as ref
from sampling import U, render_row, sample, validate_glsl
from texgraph.backends import gl, glsl, interp
from texgraph.diagnostics import CompileError
from texgraph.ops import noise
from texgraph.pipeline import compile_text

E_PERLIN = 550 * U
E_VALUE = 52 * U
L_PERLIN = 25.5
L_VALUE = 9.0
M32 = 0xFFFFFFFF


# ---------------------------------------------------------------- plain-integer references
def pcg3d_int(x: int, y: int, z: int) -> tuple[int, int, int]:
    """pcg3d (Jarzynski & Olano 2020) in Python integers, reduced mod 2³² after every step."""
    x, y, z = ((v * 1664525 + 1013904223) & M32 for v in (x, y, z))
    x = (x + y * z) & M32
    y = (y + z * x) & M32
    z = (z + x * y) & M32
    x, y, z = x ^ (x >> 16), y ^ (y >> 16), z ^ (z >> 16)
    x = (x + y * z) & M32
    y = (y + z * x) & M32
    z = (z + x * y) & M32
    return x, y, z


def cell_int(c: float) -> int:
    """The lattice coordinate of a float: ⌊c⌋ clamped to [−2³¹, 2³¹ − 128], as uint32 bits."""
    return min(max(math.floor(c), -2**31), 2**31 - 128) & M32


def r_value(i: float, j: float, k: float) -> float:
    """A value-noise lattice value: top 24 bits of pcg3d(i, j, k).x, times 2⁻²³, minus 1."""
    return (pcg3d_int(cell_int(i), cell_int(j), cell_int(k))[0] >> 8) * 2.0**-23 - 1


def fade(t: float) -> float:
    return 6 * t**5 - 15 * t**4 + 10 * t**3


def perlin_x_axis(x: float) -> float:
    """perlin(x, 0, 0) for 0 ≤ x < 1, worked by hand from Perlin's tables.

    The cell is X = Y = Z = 0: A = P[0] = 151, AA = P[151] = 17, B = P[1] = 160, BA = P[160] = 119.
    With y = z = 0 the fades v = w = 0, so only the two corners on the x edge count:
    grad(P[17] = 36, x, 0, 0): 36 & 15 = 4 → u = x, v = z = 0, both signs + → x;
    grad(P[119] = 86, x − 1, 0, 0): 86 & 15 = 6 → u = x − 1, v = −z = 0 → x − 1.
    So noise = lerp(s(x), x, x − 1) = x − s(x) with the fade s(x) = 6x⁵ − 15x⁴ + 10x³."""
    return x - fade(x)


def assert_gl_agrees(gl_values: np.ndarray, f32: np.ndarray, bound: float) -> None:
    """GL and the float32 interpreter: each within ``bound`` of the exact value."""
    np.testing.assert_allclose(gl_values, f32, rtol=0, atol=2 * bound)


# ---------------------------------------------------------------- hashing
def test_pcg3d_matches_integer_arithmetic():
    rng = np.random.default_rng(7)
    triples = [(0, 0, 0), (1, 2, 3), (M32, M32, M32), (2**31, 0, 1)] + \
        [tuple(int(v) for v in t) for t in rng.integers(0, 2**32, size=(50, 3), dtype=np.uint64)]
    got = noise.pcg3d(*(np.array(c, dtype=np.uint32) for c in zip(*triples)))
    for n, t in enumerate(triples):
        assert tuple(int(g[n]) for g in got) == pcg3d_int(*t)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_lattice_conversion_negative_and_huge(dtype):
    # floor, clamp to the float32 range of int, int -> uint bits: the same on both backends.
    xs = np.array([7.9, -0.5, -1.0, -2.0**31, -1e10, 2147483520.0, 3e9, 1e30, -1e30], dtype=dtype)
    want = [7, M32, M32, 2**31, 2**31, 2147483520, 2147483520, 2147483520, 2**31]
    assert noise.lattice(np.floor(xs)).tolist() == want
    assert noise.lattice(np.floor(xs)).dtype == np.uint32


CELL_POINTS = [(0.5, 0.5, 0.5), (-0.5, -1.5, 2.25), (1e5 + 0.5, -1e5, 3.0), (3e9, -3e9, 1e30),
               (-16777216.0, 16777216.0, 0.0), (123.75, -456.25, 789.5)]


def test_cell_noise_is_bit_identical_everywhere(gl_context):
    s = sample("cell_noise(q)", CELL_POINTS)
    want = [(pcg3d_int(*(cell_int(np.float32(c)) for c in p))[0] >> 8) * 2.0**-24 for p in CELL_POINTS]
    np.testing.assert_array_equal(s.f64, want)
    np.testing.assert_array_equal(s.f32, np.array(want, dtype=np.float32))
    np.testing.assert_array_equal(s.gl, s.f32)  # integer hashing: identical bits on any GL


# ---------------------------------------------------------------- value noise
LATTICE_POINTS = [(0.0, 0.0, 0.0), (1.0, 2.0, 3.0), (-1.0, -7.0, 4.0), (1e5, -123456.0, 7.0),
                  (16777216.0, -16777216.0, 2.0**24 + 2), (-5.0, 0.0, 99.0)]


def test_value_noise_at_lattice_points_is_the_lattice_value(gl_context):
    # ω(0) = 1 and ω(1) = 0, so at (i, j, k) the sum is r(i, j, k) exactly, on every backend.
    s = sample("value_noise(q)", LATTICE_POINTS)
    want = [r_value(*p) for p in LATTICE_POINTS]
    np.testing.assert_array_equal(s.f64, want)
    np.testing.assert_array_equal(s.f32, np.array(want, dtype=np.float32))
    np.testing.assert_array_equal(s.gl, s.f32)


def test_value_noise_between_lattice_points(gl_context):
    # ω(½) = 2/8 − 3/4 + 1 = ½; ω(¼) = 2/64 − 3/16 + 1 = 0.84375 and ω(¾) = 0.15625.
    pts = [(0.5, 0.0, 0.0), (-3.5, 2.0, 5.0), (0.25, 0.0, 0.0), (4.0, -2.75, 1.0), (0.5, 0.5, 0.5)]
    r = r_value
    want = [0.5 * r(0, 0, 0) + 0.5 * r(1, 0, 0),
            0.5 * r(-4, 2, 5) + 0.5 * r(-3, 2, 5),
            0.84375 * r(0, 0, 0) + 0.15625 * r(1, 0, 0),
            0.84375 * r(4, -3, 1) + 0.15625 * r(4, -2, 1),  # ⌊−2.75⌋ = −3, fraction ¼
            sum(r(i, j, k) for i in (0, 1) for j in (0, 1) for k in (0, 1)) / 8]
    s = sample("value_noise(q)", pts)
    np.testing.assert_allclose(s.f64, want, rtol=0, atol=1e-15)
    np.testing.assert_allclose(s.f32, want, rtol=0, atol=E_VALUE)
    assert_gl_agrees(s.gl, s.f32, E_VALUE)


# ---------------------------------------------------------------- Perlin
def test_reference_port_gives_the_published_values():
    # Values printed by Perlin's Java reference (Rosetta Code "Perlin noise" and ports' tests).
    assert ref.noise(3.14, 42, 7) == 0.13691995878400012
    assert ref.noise(-4.20, 10, 6) == 0.14208000000000043
    assert ref.noise(0.5, 0.5, 0.5) == -0.25
    assert ref.noise(0.1, 0.1, 0.1) == 0.1861607143544832


def test_perlin_float64_reproduces_the_reference():
    rng = np.random.default_rng(3)
    pts = np.concatenate([rng.uniform(-4, 4, (3000, 3)), rng.uniform(-1e5, 1e5, (3000, 3)),
                          rng.uniform(-1e9, 1e9, (500, 3)), rng.integers(-300, 300, (200, 3)) + 0.5,
                          [[-1e-12, 1e-12, -0.0], [255.999, -256.0, 256.5]]])
    got = noise.perlin(pts)
    want = np.array([ref.noise(*p) for p in pts])
    assert np.max(np.abs(got - want)) <= 1e-12


PUBLISHED = [(3.14, 42.0, 7.0), (-4.2, 10.0, 6.0), (0.5, 0.5, 0.5), (0.1, 0.1, 0.1),
             (-7.25, -0.5, 1e5 + 0.375), (123456.5, -98765.25, 0.125)]


def test_perlin_op_against_the_reference_on_every_backend(gl_context):
    s = sample("perlin(q)", PUBLISHED)
    np.testing.assert_allclose(s.f64, [ref.noise(*p) for p in PUBLISHED], rtol=0, atol=1e-12)
    at_f32 = [ref.noise(*(float(np.float32(c)) for c in p)) for p in PUBLISHED]  # the points float32 sees
    np.testing.assert_allclose(s.f32, at_f32, rtol=0, atol=E_PERLIN)
    assert_gl_agrees(s.gl, s.f32, E_PERLIN)


def test_perlin_worked_by_hand(gl_context):
    xs = [0.125, 0.25, 0.5, 0.75, 0.9]
    pts = [(x, 0.0, 0.0) for x in xs] + LATTICE_POINTS  # 0 at every lattice point: all offsets vanish
    want = [perlin_x_axis(x) for x in xs] + [0.0] * len(LATTICE_POINTS)
    s = sample("perlin(q)", pts)
    # 1e-14: the hand form 6x⁵ − 15x⁴ + 10x³ rounds differently from Perlin's nested one
    np.testing.assert_allclose(s.f64, want, rtol=0, atol=1e-14)
    np.testing.assert_allclose(s.f32, want, rtol=0, atol=E_PERLIN)
    assert_gl_agrees(s.gl, s.f32, E_PERLIN)
    assert want[1] == 0.146484375 and want[2] == 0.0  # the reference's own values there


# ---------------------------------------------------------------- hashed gradient noise
def perlin_grad_int(h: int, x: float, y: float, z: float) -> float:
    """Perlin's grad(h, x, y, z) for h in 0..15: one of his 12 (+4) cube-edge directions · (x, y, z)."""
    u = x if h < 8 else y
    v = y if h < 4 else (x if h in (12, 14) else z)
    return (-u if h & 1 else u) + (-v if h & 2 else v)


def gradient_ref(x: float, y: float, z: float) -> float:
    """gradient_noise in plain Python: the corner (i, j, k)'s gradient is picked by the top 4 bits
    of pcg3d(i, j, k).x, then Perlin's fade and trilinear lerps."""
    i, j, k = (cell_int(c) for c in (x, y, z))
    fx, fy, fz = (c - math.floor(c) for c in (x, y, z))
    w = [fade(t) for t in (fx, fy, fz)]
    total = 0.0
    for a in (0, 1):
        for b in (0, 1):
            for c in (0, 1):
                h = pcg3d_int((i + a) & M32, (j + b) & M32, (k + c) & M32)[0] >> 28
                weight = (w[0] if a else 1 - w[0]) * (w[1] if b else 1 - w[1]) * (w[2] if c else 1 - w[2])
                total += weight * perlin_grad_int(h, fx - a, fy - b, fz - c)
    return total


def gradient_y_axis(y: float) -> float:
    """gradient_noise(0, y, 0) for 0 ≤ y < 1, by hand: only the corners (0, 0, 0) and (0, 1, 0)
    weigh, and only their gradients' y components g0, g1 (±1 or 0) reach the dot product:
    pcg3d(0, 0, 0).x's top bits are 9 (direction (0, −1, ±1): g0 = −1) and pcg3d(0, 1, 0).x's are
    1 (direction (−1, 1, 0): g1 = 1)."""
    def gy(h: int) -> int:
        if h < 4:
            return -1 if h & 2 else 1
        return 0 if h < 8 else (-1 if h & 1 else 1)
    g0, g1 = (gy(pcg3d_int(0, c, 0)[0] >> 28) for c in (0, 1))
    assert (g0, g1) == (-1, 1)
    return g0 * y + fade(y) * (g1 * (y - 1) - g0 * y)


GRADIENT_POINTS = [(0.0, 0.125, 0.0), (0.0, 0.5, 0.0), (0.0, 0.9, 0.0), (0.3, 0.7, 0.2), (-0.3, 0.7, -2.2),
                   (-7.25, -0.5, 1e5 + 0.375), (123456.5, -98765.25, 0.125), (3.14, 42.5, 7.25), (-4.2, -10.0, -6.0)]


def test_gradient_noise_worked_by_hand(gl_context):
    ys = [0.125, 0.25, 0.5, 0.75, 0.9]
    assert [gradient_y_axis(y) for y in ys] == pytest.approx([gradient_ref(0.0, y, 0.0) for y in ys], abs=1e-15)
    assert gradient_y_axis(0.5) == -0.5 + 0.5 * (-0.5 + 0.5) and gradient_y_axis(0.25) == -0.25 - fade(0.25) * 0.5
    pts = GRADIENT_POINTS + LATTICE_POINTS
    want = [gradient_ref(*p) for p in GRADIENT_POINTS] + [0.0] * len(LATTICE_POINTS)  # 0 at a lattice point
    s = sample("gradient_noise(q)", pts)
    np.testing.assert_allclose(s.f64, want, rtol=0, atol=1e-14)
    at_f32 = [gradient_ref(*(float(np.float32(c)) for c in p)) for p in GRADIENT_POINTS] + [0.0] * len(LATTICE_POINTS)
    np.testing.assert_allclose(s.f32, at_f32, rtol=0, atol=E_PERLIN)
    assert_gl_agrees(s.gl, s.f32, E_PERLIN)
    assert np.all(s.f32[len(GRADIENT_POINTS):] == 0) and np.all(s.gl[len(GRADIENT_POINTS):] == 0)
    assert len({round(v, 6) for v in want[:len(GRADIENT_POINTS)]}) == len(GRADIENT_POINTS)  # not a constant


def test_gradient_noise_is_not_perlins_table_but_has_his_statistics():
    rng = np.random.default_rng(8)
    p = rng.uniform(-300, 300, (200000, 3))
    g, q = noise.gradient_noise(p), noise.perlin(p)
    assert np.max(np.abs(g - q)) > 0.5  # another lattice
    assert abs(np.mean(np.abs(g)) - noise.ABS_MEAN["gradient"]) < 3e-3
    assert abs(np.mean(g)) < 3e-3 and np.max(np.abs(g)) < 1.1
    # no period of 256 cells, unlike Perlin's table
    assert np.max(np.abs(noise.gradient_noise(p + 256.0) - g)) > 0.5
    assert np.max(np.abs(noise.perlin(p + 256.0) - q)) < 1e-9


def test_gradient_noise_gradient_matches_central_differences():
    rng = np.random.default_rng(9)
    p = np.concatenate([rng.uniform(-20, 20, (3000, 3)), rng.uniform(-20, 20, (500, 3)) * [1, 1, 0]])
    h = 1e-6
    want = np.stack([(noise.gradient_noise(p + h * e) - noise.gradient_noise(p - h * e)) / (2 * h)
                     for e in np.eye(3)], axis=-1)
    got = noise.gradient_noise_gradient(p)
    # the third derivative is below 30·(2 + 4·... ) ≈ 2000 per axis: h²/6 of it, and rounding 1e-16/h
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-6)
    assert np.max(np.abs(got)) > 1  # and it is not trivially 0


def test_gradient_noise_on_a_lattice_plane_of_z_skips_the_upper_corners_bit_for_bit():
    rng = np.random.default_rng(10)
    for dt in (np.float32, np.float64):
        xy = rng.uniform(-50, 50, (4000, 2)).astype(dt)
        for z in (0.0, -3.0, 7.0, 1e5):
            flat = np.concatenate([xy, np.full((len(xy), 1), z, dt)], axis=-1)
            mixed = np.concatenate([flat, [[0.5, 0.5, 0.5]]]).astype(dt)  # one point off the plane
            for fn in (noise.gradient_noise, noise.gradient_noise_gradient):
                alone, among = fn(flat), fn(mixed)[:len(flat)]
                assert alone.dtype == dt
                np.testing.assert_array_equal(alone.view(np.uint8), among.view(np.uint8))  # the same bits


def test_gradient_noise_hard_inputs():
    # negative coordinates, beyond float32's integers (sampled at lattice points: 0), beyond the
    # lattice's int range (the cell stops moving: still 0), and non-finite input (NaN, documented)
    p = np.array([[-0.5, -1.25, -3.75], [2.0**24 + 2, -2.0**25, 3.0], [3e9, -5e9, 1e30], [-1e38, 1e38, 0.5]])
    for dt in (np.float32, np.float64):
        v = noise.gradient_noise(p.astype(dt))
        assert v[0] == pytest.approx(gradient_ref(-0.5, -1.25, -3.75), abs=E_PERLIN)
        assert v[1] == 0 and v[2] == 0 and np.isfinite(v[3])
        g = noise.gradient_noise_gradient(p.astype(dt))
        assert np.all(np.isfinite(g))
        with np.errstate(invalid="ignore"):
            bad = noise.gradient_noise(np.array([[np.nan, 0, 0], [np.inf, 0, 0], [0, -np.inf, 0.5]], dt))
        assert np.all(np.isnan(bad))


def test_fbm_and_turbulence_default_to_the_gradient_basis(gl_context):
    p = (0.3, 0.7, 0.2)
    want = sum(0.5**i * gradient_ref(*(c * 2**i for c in p)) for i in range(6))
    s = sample("fbm(q)", [p])
    assert abs(s.f64[0] - want) <= 1e-12
    assert abs(s.f32[0] - want) <= 4 * E_PERLIN + 6 * L_PERLIN * U
    assert_gl_agrees(s.gl, s.f32, 4 * E_PERLIN)
    same = sample("fbm(q, basis: gradient) - fbm(q) + turbulence(q, basis: gradient) - turbulence(q)", [p])
    assert same.f64[0] == 0 and same.f32[0] == 0
    want = sum(abs(gradient_ref(*(c * 2**i for c in p))) / 2**i for i in range(4))
    assert abs(sample("turbulence(q, kind: abs)", [p]).f64[0] - want) <= 1e-12


# ---------------------------------------------------------------- turbulence and fBm
def test_turbulence_worked_by_hand(gl_context):
    n = perlin_x_axis
    r0 = r_value(0, 0, 0)
    cases = [
        # Σ noise(2ⁱp)/2ⁱ: octaves at 0.125, 0.25, 0.5 (n(½) = 0), 1 (a lattice point)
        ("turbulence(q, basis: perlin)", (0.125, 0, 0), n(0.125) + n(0.25) / 2 + n(0.5) / 4),
        ("turbulence(q, kind: abs, basis: perlin)", (0.125, 0, 0), abs(n(0.125)) + abs(n(0.25)) / 2),
        # frequency f: Σ noise(2ⁱf·p)/(2ⁱf)
        ("turbulence(q, frequency: 2, basis: perlin)", (0.0625, 0, 0), n(0.125) / 2 + n(0.25) / 4),
        ("turbulence(q, octaves: 2, basis: perlin)", (0.375, 0, 0), n(0.375) + n(0.75) / 2),
        ("turbulence(q, octaves: 2, kind: abs, basis: perlin)", (0.375, 0, 0), abs(n(0.375)) + abs(n(0.75)) / 2),
        ("turbulence(q, basis: perlin)", (3.0, -2.0, 5.0), 0.0),
        ("turbulence(q, basis: value)", (0, 0, 0), r0 * (1 + 1 / 2 + 1 / 4 + 1 / 8)),
        ("turbulence(q, basis: value, kind: abs, octaves: 2)", (0, 0, 0), abs(r0) * 1.5),
        ("turbulence(q, frequency: 0, basis: perlin)", (0.3, 0.2, 0.1), 0.0),
        ("turbulence(q, kind: abs, octaves: 3, basis: perlin)", (-0.3, 0.7, 2.2),
         sum(abs(ref.noise(-0.3 * 2**i, 0.7 * 2**i, 2.2 * 2**i)) / 2**i for i in range(3))),
    ]
    for expr, p, want in cases:
        s = sample(expr, [p])
        assert abs(s.f64[0] - want) <= 1e-12, expr
        # evaluation error of the sum, plus the octaves' Lipschitz constant times the float32
        # rounding of the point (≤ u·|p|)
        assert abs(s.f32[0] - want) <= 2 * E_PERLIN + 4 * 2 * U + 4 * L_PERLIN * max(map(abs, p)) * U, expr
        assert_gl_agrees(s.gl, s.f32, 2 * E_PERLIN)


def test_fbm_worked_by_hand(gl_context):
    n = perlin_x_axis
    r0 = r_value(0, 0, 0)
    cases = [
        ("fbm(q, basis: perlin)", (0.125, 0, 0), n(0.125) + n(0.25) / 2),  # 2ⁱ·0.125 hits the lattice from i = 3
        ("fbm(q, octaves: 3, gain: 0.25, basis: perlin)", (0.125, 0, 0), n(0.125) + 0.25 * n(0.25)),
        ("fbm(q, octaves: 2, lacunarity: 3, basis: perlin)", (0.25, 0, 0), n(0.25) + 0.5 * n(0.75)),
        ("fbm(q, basis: value)", (0, 0, 0), r0 * sum(0.5**i for i in range(6))),
        ("fbm(q, octaves: 2, basis: value, gain: 2)", (0.5, 0, 0),
         (r0 + r_value(1, 0, 0)) / 2 + 2 * r_value(1, 0, 0)),
    ]
    for expr, p, want in cases:
        s = sample(expr, [p])
        assert abs(s.f64[0] - want) <= 1e-12, expr
        assert abs(s.f32[0] - want) <= 4 * E_PERLIN, expr
        assert_gl_agrees(s.gl, s.f32, 4 * E_PERLIN)


def _turbulence_ref(p: np.ndarray, octaves: int, f: float, absolute: bool) -> np.ndarray:
    """Perlin's reference noise summed as the docs define turbulence, point by point."""
    terms = [np.array([ref.noise(*(q * f * 2**i)) for q in p]) / (f * 2**i) for i in range(octaves)]
    return sum(np.abs(t) if absolute else t for t in terms)


def _fbm_ref(p: np.ndarray, octaves: int, lacunarity: float, gain: float) -> np.ndarray:
    return sum(gain**i * np.array([ref.noise(*(q * lacunarity**i)) for q in p]) for i in range(octaves))


def test_octave_sums_match_their_definition_in_float64():
    rng = np.random.default_rng(11)
    p = rng.uniform(-50, 50, (40, 3))
    points = [tuple(q) for q in p]
    t = sample("turbulence(q, octaves: 5, kind: abs, frequency: 1.5, basis: perlin)", points)
    np.testing.assert_allclose(t.f64, _turbulence_ref(p, 5, 1.5, True), rtol=0, atol=1e-12)
    f = sample("fbm(q, octaves: 4, lacunarity: 1.9, gain: 0.6, basis: perlin)", points)
    np.testing.assert_allclose(f.f64, _fbm_ref(p, 4, 1.9, 0.6), rtol=0, atol=1e-12)
    assert_gl_agrees(t.gl, t.f32, 16 * E_PERLIN)  # GL's native loops against the expansion
    assert_gl_agrees(f.gl, f.f32, 16 * E_PERLIN)


# ---------------------------------------------------------------- large coordinates
W, H = 64, 16
# Points float32 holds exactly near ±10⁵: x steps by 2⁻⁷ (the float32 spacing there) across the
# lattice line x = 10⁵, y by ½, z fixed.
EXACT_LARGE = f"(100000.0 + (floor(uv.x * {W}) - {W // 2}) * 0.0078125, " \
              f"-100000.0 + floor(uv.y * {H}) * 0.5 + 0.25, 37.5)"
LARGE_CASES = [  # expression, float32 evaluation bound, Lipschitz constant
    ("perlin(q)", E_PERLIN, L_PERLIN),
    ("value_noise(q)", E_VALUE, L_VALUE),
    ("turbulence(q, octaves: 5)", 2 * E_PERLIN + 5 * 2 * U, 5 * L_PERLIN),
    ("turbulence(q, octaves: 5, kind: abs, basis: value)", 2 * E_VALUE + 5 * 2 * U, 5 * L_VALUE),
    ("fbm(q, octaves: 6)", 2 * E_PERLIN + 6 * 2 * U, 6 * L_PERLIN),
    ("gradient_noise(q)", E_PERLIN, L_PERLIN),
    ("fbm(q, octaves: 6, basis: perlin)", 2 * E_PERLIN + 6 * 2 * U, 6 * L_PERLIN),
]


def _large(expr: str, point: str):
    c = compile_text(f"let q = {point}\noutput o: float = {expr}\noutput pt: vec3 = q\n", "large.tg")
    a = interp.evaluate(c.graph, W, H, precision="f32")
    b = interp.evaluate(c.graph, W, H, precision="f64")
    return a, b, gl.render(c.graph, W, H)


@pytest.mark.parametrize("expr,bound,lip", LARGE_CASES)
def test_noise_at_1e5_is_finite_continuous_and_accurate(expr, bound, lip, gl_context):
    a, b, g = _large(expr, EXACT_LARGE)
    np.testing.assert_array_equal(a["pt"], b["pt"])  # the points are exact in float32
    n32, n64 = a["o"][..., 0], b["o"][..., 0]
    assert np.all(np.isfinite(n32)) and np.all(np.isfinite(g["o"]))
    assert np.max(np.abs(n32 - n64)) <= bound  # does not grow with |p|
    # Continuous: neighbours 2⁻⁷ apart (across the lattice line too) differ by at most L·2⁻⁷.
    assert np.max(np.abs(np.diff(n32, axis=1))) <= lip * 0.0078125 + 2 * bound
    assert np.std(n64) > 0.01  # and it is noise, not a constant
    assert_gl_agrees(g["o"], a["o"], bound)


@pytest.mark.parametrize("expr,bound,lip", LARGE_CASES)
def test_noise_at_1e5_from_float32_points_within_lipschitz_bound(expr, bound, lip, gl_context):
    # p computed in float32 (not exact): |n32(p32) − n64(p64)| ≤ E + L·|p32 − p64|∞ per pixel.
    a, b, g = _large(expr, "position * 200000.0 - 100000.0 + (0.0, 0.0, 0.3)")
    dp = np.max(np.abs(a["pt"].astype(np.float64) - b["pt"]), axis=-1)
    assert np.max(dp) <= 3 * U * 2e5  # three float32 roundings of values up to 2·10⁵
    err = np.abs(a["o"][..., 0].astype(np.float64) - b["o"][..., 0])
    assert np.all(err <= bound + lip * dp)
    assert np.all(np.isfinite(a["o"])) and np.all(np.isfinite(g["o"]))
    assert_gl_agrees(g["o"], a["o"], bound)


# ---------------------------------------------------------------- compositions, knobs, GLSL
def test_domain_warping_and_math_of_turbulence_compose(gl_context):
    rng = np.random.default_rng(5)
    pts = [tuple(p) for p in np.round(rng.uniform(-8, 8, (24, 3)), 3)]
    s = sample("perlin(q + 0.5 * turbulence(q, octaves: 3, basis: perlin))", pts)
    for p, got in zip(pts, s.f64):
        t = sum(ref.noise(*(np.array(p) * 2**i)) / 2**i for i in range(3))
        assert abs(got - ref.noise(*(np.array(p) + 0.5 * t))) <= 1e-12
    # float32 error: the points round (|Δq| ≤ 8u), the turbulence adds 2E + 3·2u + 3L·|Δq|, the
    # warped point half of that plus its own rounding (≤ 10u), and the outer noise E + L·|Δwarp|.
    dq = 8 * U
    dwarp = dq + 0.5 * (2 * E_PERLIN + 6 * U + 3 * L_PERLIN * dq) + 10 * U
    assert np.max(np.abs(s.f32 - s.f64)) <= E_PERLIN + L_PERLIN * dwarp
    assert_gl_agrees(s.gl, s.f32, E_PERLIN)
    s = sample("0.5 + 0.5 * sin(6 * turbulence(q, kind: abs, basis: perlin))", pts[:8])
    want = [0.5 + 0.5 * math.sin(6 * sum(abs(ref.noise(*(np.array(p) * 2**i))) / 2**i for i in range(4)))
            for p in pts[:8]]
    np.testing.assert_allclose(s.f64, want, rtol=0, atol=1e-12)
    # GL's sin: GLSL ES 3.0 highp allows 2⁻¹¹ absolute error
    np.testing.assert_allclose(s.gl, s.f32, rtol=0, atol=2.0**-11)


def test_frequency_lacunarity_and_gain_can_be_params(gl_context):
    g = compile_text("param f: float = 1.5\nparam gain: float = 0.4\n"
                     "output o: float = turbulence(position * 4, frequency: f, basis: perlin)"
                     " + fbm(position * 4, gain: gain, basis: perlin)",
                     "p.tg").graph
    code = glsl.generate(g, "glsl330").code
    assert "uniform float tg_p_f;" in code and "uniform float tg_p_gain;" in code
    s = render_row(g, 32, params={"f": (2.5,), "gain": (0.7,)})
    uv = (np.arange(32) + 0.5) / 32
    p = np.stack([uv * 4, np.full(32, 2.0), np.zeros(32)], axis=-1)  # one row: v = ½, so y = 2
    want = _turbulence_ref(p, 4, 2.5, False) + _fbm_ref(p, 6, 2.0, 0.7)
    np.testing.assert_allclose(s.f64, want, rtol=0, atol=1e-12)
    assert_gl_agrees(s.gl, s.f32, 8 * E_PERLIN)


@pytest.mark.parametrize("src,col,message", [
    ("output o: float = turbulence(position, octaves: 0)", 49, "octaves must be between 1 and 16, got 0"),
    ("output o: float = fbm(position, octaves: 17)", 42, "octaves must be between 1 and 16, got 17"),
    ("output o: float = fbm(position, octaves: 2.5)", 42, "'octaves' of 'fbm' must be a whole number"),
    ("output o: float = perlin(position, 2)", 36, "too many arguments: 'perlin' takes 1"),
    ("output o: float = turbulence(position, kind: ab)", 46,
     "'kind' of 'turbulence' is one of signed, abs; got ab"),
])
def test_knob_mistakes_are_diagnostics(src, col, message):
    with pytest.raises(CompileError) as e:
        compile_text(src, "k.tg")
    d = e.value.diagnostics[0]
    assert (d.span.line, d.span.col, d.message) == (1, col, message)


def _code(src: str) -> str:
    return glsl.generate(compile_text(src, "h.tg").graph, "glsl330").code


def test_only_the_helpers_an_op_needs_are_emitted():
    value = _code("output o: float = value_noise(position * 8)")
    assert "tg_pcg3d" in value and "tg_perlin" not in value and "151,160" not in value
    perlin = _code("output o: float = perlin(position * 8)")
    assert "tg_perlin_perm" in perlin and "tg_pcg3d" not in perlin and "tg_value" not in perlin
    turb = _code("output o: float = turbulence(position, basis: value)")
    assert "tg_turbulence_value_noise" in turb and "tg_perlin" not in turb and "tg_fbm" not in turb
    fbm = _code("output o: float = fbm(position, basis: perlin)")
    assert "tg_fbm_perlin" in fbm and "tg_turbulence" not in fbm and "tg_pcg3d" not in fbm
    default = _code("output o: float = fbm(position)")  # the hashed gradient basis: no table
    assert "tg_fbm_gradient_noise" in default and "tg_perlin" not in default and "tg_pcg3d" in default
    cell = _code("output o: float = cell_noise(position)")
    assert "tg_value" not in cell and "tg_perlin" not in cell


def test_generated_glsl_stays_small():
    # The project's aim: under 3 KB for a one-noise-node graph (MaterialX emits 25.6 KB for fractal3d).
    assert len(_code("output n: float = perlin(position * 8)").encode()) < 3000
    assert len(_code("output n: float = fbm(position * 8, octaves: 6)").encode()) < 3000


def test_noise_glsl_validates_on_every_target():
    g = compile_text("param f: float = 2.0\nlet p = position * 8 - 4\n"
                     "output a: float = perlin(p) + value_noise(p) + cell_noise(p)\n"
                     "output b: float = turbulence(p, kind: abs, frequency: f) + turbulence(p, basis: value)"
                     " + fbm(p, basis: value) + fbm(p, gain: f, lacunarity: 1.9)\n"
                     "output c: float = gradient_noise(p) + fbm(p, basis: perlin) + dx(gradient_noise(p))"
                     " + fbm(p, filter: box)\n", "v.tg").graph
    validate_glsl(g)
