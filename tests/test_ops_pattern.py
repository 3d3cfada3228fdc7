"""The pattern ops (checker, gradient, wood, marble, ramp) against values worked by hand from their
formulas, on the interpreter (float32, float64) and GL.

Bounds (u = 2⁻²⁴): checker is exact (sums of parities); gradient along a coordinate axis is exact;
wood and marble add to their phase error (2π times the error of d) the error of sin/cos, which for
GL is GLSL ES 3.00's and Vulkan's bound for highp sin/cos, 2⁻¹¹ absolute (llvmpipe is far better,
but no tighter bound is promised); ramps round a subtraction, a product and a sum (≤ 4u·|v|).
GL may regroup float operations (see test_ops_noise.py), so arithmetic is compared within bounds,
exact arithmetic exactly.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

import perlin_reference as ref
from sampling import U, sample, validate_glsl
from texgraph.backends import glsl, interp
from texgraph.diagnostics import CompileError
from texgraph.pipeline import compile_text

E_PERLIN = 550 * U  # float32 evaluation bound of one Perlin octave (texgraph/ops/noise.py)
GL_SINCOS = 2.0**-11


# ---------------------------------------------------------------- checker
CHECKER = [
    ((0.5, 0.5, 0.5), 0), ((1.5, 0.5, 0.5), 1), ((-0.5, 0.5, 0.5), 1),  # ⌊−0.5⌋ = −1: −1 mod 2 = 1
    ((-0.5, -0.5, 0.5), 0), ((-1.0, 0.0, 0.0), 1), ((2.0, 3.0, -7.0), 0),  # 2 + 3 − 7 = −2
    ((-0.25, -1.75, -2.5), 0),  # −1 − 2 − 3 = −6
    ((100000.5, 0.0, 0.0), 0), ((3e9, 1.0, 0.0), 1), ((1e20, -1e20, 1.0), 1),  # huge floats are even
    ((16777215.0, 0.0, 0.0), 1), ((-16777215.0, 0.5, 0.0), 1),
]


def test_checker_worked_by_hand(gl_context):
    s = sample("checker(q)", [p for p, _ in CHECKER])
    want = [v for _, v in CHECKER]
    np.testing.assert_array_equal(s.f64, want)
    np.testing.assert_array_equal(s.f32, want)
    np.testing.assert_array_equal(s.gl, want)


def test_checker_of_a_2d_point_pads_with_zero(gl_context):
    s = sample("checker(q.xy)", [(0.5, 1.5, 9.0), (-0.5, -0.5, 9.0)])
    np.testing.assert_array_equal(s.gl, [1, 0])
    np.testing.assert_array_equal(s.f32, [1, 0])


# ---------------------------------------------------------------- gradient
def test_gradient_worked_by_hand(gl_context):
    cases = [
        ("gradient(q)", (0.3, 0.25, 9.0), 0.25),  # y − ⌊y⌋
        ("gradient(q)", (0.0, -0.25, 0.0), 0.75),
        ("gradient(q)", (5.0, 7.0, 1.0), 0.0),
        ("gradient(q)", (0.0, 100000.5, 0.0), 0.5),
        ("gradient(q, axis: (1, 0, 0))", (2.75, 0.5, 0.5), 0.75),
        ("gradient(q, axis: (1, 1, 0))", (0.5, 0.75, 3.0), 0.25),  # fract(1.25)
        ("gradient(q, axis: (0, 0, 2))", (0.0, 0.0, -0.375), 0.25),  # fract(−0.75)
        ("gradient(q.x)", (0.7, 0.5, 0.0), 0.0),  # a float point is (x, 0, 0): y = 0
    ]
    for expr, p, want in cases:
        s = sample(expr, [p])
        assert s.f64[0] == want and s.f32[0] == want and s.gl[0] == want, expr


def test_gradient_along_an_oblique_axis_rounds_like_a_dot_product(gl_context):
    pts = [(0.1, 0.2, 0.3), (-1.7, 2.9, 0.05), (12.5, -3.3, 7.1)]
    axis = (0.3, -1.2, 2.0)
    s = sample("gradient(q, axis: (0.3, -1.2, 2.0))", pts)
    want = [d - math.floor(d) for d in (sum(a * b for a, b in zip(p, axis)) for p in pts)]
    np.testing.assert_allclose(s.f64, want, rtol=0, atol=1e-12)
    # float32: the points and axis round (u each), then three products and two sums (≤ 3u·Σ|pᵢaᵢ|)
    bound = max(5 * U * sum(abs(a * b) for a, b in zip(p, axis)) for p in pts)
    np.testing.assert_allclose(s.f32, want, rtol=0, atol=bound)
    np.testing.assert_allclose(s.gl, s.f32, rtol=0, atol=2 * bound)


# ---------------------------------------------------------------- wood and marble
def _turb(p, octaves, absolute=False):
    """Perlin's 1/f sum (turbulence) over his reference noise, in float64."""
    return sum((abs if absolute else float)(ref.noise(*(c * 2**i for c in p))) / 2**i for i in range(octaves))


def _phase_bound(p, d_max: float, lip: float, noise_err: float) -> float:
    """float32 error of the angle 2π(d − ⌊d⌋): the point's rounding (u·|p|) moves d by up to
    (1 + lip)·u·|p|, d's own arithmetic by 3u·|d|, the turbulence's evaluation by noise_err, and 2π
    itself rounds (u)."""
    dp = U * max(map(abs, p))
    return 2 * math.pi * (dp * (1 + lip) + 3 * U * d_max + noise_err + U)


E_TURB = 2 * E_PERLIN + 16 * 2 * U  # a 1/f Perlin sum of up to 16 octaves at a float32 point


@pytest.mark.parametrize("p,amount,octaves,want", [
    # amount 0: |cos(2π(d − ⌊d⌋))| with d = √(y² + z²)
    ((7.0, 0.6, 0.8), 0.0, 4, 1.0),  # d = 1
    ((0.0, 0.25, 0.0), 0.0, 4, 0.0),  # cos(π/2)
    ((0.0, 0.0, 0.125), 0.0, 4, math.sqrt(0.5)),  # cos(π/4)
    ((0.0, 3.0, -4.0), 0.0, 4, 1.0),  # d = 5
    ((0.0, 0.3, 0.4), 0.0, 4, 1.0),  # d = ½: |cos π| = 1
    # on the lattice every octave of the turbulence is at a lattice point: turb = 0
    ((2.0, 1.0, 1.0), 0.2, 4, abs(math.cos(2 * math.pi * (math.sqrt(2) - 1)))),
    # turb(¼, 0, 0) = n(¼) + n(½)/2 + 0 = 0.146484375 (perlin(x, 0, 0) = x − fade(x)), so
    # d = 0.7 · 0.146484375 = 0.1025390625
    ((0.25, 0.0, 0.0), 0.7, 4, abs(math.cos(2 * math.pi * 0.1025390625))),
    ((0.3, 1.2, -0.4), 0.7, 3,
     abs(math.cos(2 * math.pi * ((math.hypot(1.2, 0.4) + 0.7 * _turb((0.3, 1.2, -0.4), 3)) % 1.0)))),
    ((-1.3, 0.45, 2.2), 2.0, 4,
     abs(math.cos(2 * math.pi * ((math.hypot(0.45, 2.2) + 2 * _turb((-1.3, 0.45, 2.2), 4)) % 1.0)))),
])
def test_wood_worked_by_hand(p, amount, octaves, want, gl_context):
    s = sample(f"wood(q, amount: {amount}, octaves: {octaves})", [p])
    assert abs(s.f64[0] - want) <= 1e-12
    phase = _phase_bound(p, math.hypot(p[1], p[2]) + 2 * amount, amount * octaves * 25.5, amount * E_TURB)
    assert abs(s.f32[0] - want) <= phase + 2 * U  # |d/dθ |cos θ|| ≤ 1
    assert abs(s.gl[0] - s.f32[0]) <= GL_SINCOS + 2 * phase


def _marble(p, octaves: int) -> float:
    return 0.5 + 0.5 * math.sin(2 * math.pi * ((p[0] + _turb(p, octaves, True)) % 1.0))


@pytest.mark.parametrize("p,octaves", [
    ((3.0, -1.0, 2.0), 6), ((0.25, 0.0, 0.0), 6), ((0.125, 0.0, 0.0), 2), ((-2.7, 0.35, 1.15), 3),
    ((1e5 + 0.375, -2.5, 0.75), 6),
])
def test_marble_worked_by_hand(p, octaves, gl_context):
    want = _marble(p, octaves)
    s = sample(f"marble(q, octaves: {octaves})", [p])
    assert abs(s.f64[0] - want) <= 1e-12
    phase = _phase_bound(p, abs(p[0]) + 2, octaves * 25.5, E_TURB)
    assert abs(s.f32[0] - want) <= 0.5 * phase + 2 * U  # ½·sin: half the phase error
    assert abs(s.gl[0] - s.f32[0]) <= 0.5 * GL_SINCOS + phase
    assert 0 <= s.f32[0] <= 1 and 0 <= s.gl[0] <= 1


def test_marble_values_worked_by_hand():
    # on the lattice turb₂ = 0 and sin(2π·3) = 0: ½
    assert _marble((3.0, -1.0, 2.0), 6) == 0.5
    # turb₂(¼, 0, 0) = |n(¼)| + |n(½)|/2 = 0.146484375 + 0
    assert _turb((0.25, 0, 0), 6, True) == 0.146484375


def test_marble_stays_in_the_unit_interval():
    c = compile_text("output m: float = marble(position * 8 - 4)", "m.tg")
    m = interp.evaluate(c.graph, 48, 48)["m"]
    assert m.min() >= 0 and m.max() <= 1 and m.max() - m.min() > 0.9


# ---------------------------------------------------------------- ramps
STOPS3 = "[(0, 0.0), (0.5, 1.0), (1, 0.25)]"


@pytest.mark.parametrize("expr,cases", [
    (f"ramp(q.x, {STOPS3})", [(-1.0, 0.0), (0.0, 0.0), (0.25, 0.5), (0.5, 1.0), (0.75, 0.625),
                              (1.0, 0.25), (2.0, 0.25)]),
    # a hard edge: two stops at 0.5; the later holds from 0.5 on
    ("ramp(q.x, [(0, 0.0), (0.5, 0.25), (0.5, 0.75), (1, 1.0)])",
     [(0.25, 0.125), (0.4375, 0.21875), (0.5, 0.75), (0.75, 0.875), (1.5, 1.0)]),
    ("ramp(q.x, [(0, 0.125), (0.25, 0.5), (1, 0.875)], interp: constant)",
     [(-1.0, 0.125), (0.0, 0.125), (0.2, 0.125), (0.25, 0.5), (0.99, 0.5), (1.0, 0.875), (7.0, 0.875)]),
    ("ramp(q.x, [(0.5, 0.25)])", [(-3.0, 0.25), (0.5, 0.25), (9.0, 0.25)]),  # a single stop
    ("ramp(q.x, [(0.25, 0.0), (0.25, 1.0)])", [(0.0, 0.0), (0.24, 0.0), (0.25, 1.0), (3.0, 1.0)]),
    ("ramp(q.x, [(-1, 2.0), (1, -2.0)])", [(-2.0, 2.0), (-0.5, 1.0), (0.0, 0.0), (0.75, -1.5), (5.0, -2.0)]),
])
def test_scalar_ramps_worked_by_hand(expr, cases, gl_context):
    s = sample(expr, [(t, 0.0, 0.0) for t, _ in cases])
    want = [v for _, v in cases]
    np.testing.assert_allclose(s.f64, want, rtol=0, atol=1e-15)
    np.testing.assert_allclose(s.f32, want, rtol=0, atol=8 * U)
    np.testing.assert_allclose(s.gl, s.f32, rtol=0, atol=16 * U)


def test_colour_ramp_worked_by_hand(gl_context):
    expr = "ramp(q.x, [(0, color(0, 0, 0)), (0.5, color(1, 0, 0)), (1, color(1, 1, 1))])"
    cases = [(-0.5, (0, 0, 0)), (0.25, (0.5, 0, 0)), (0.5, (1, 0, 0)), (0.75, (1, 0.5, 0.5)),
             (1.25, (1, 1, 1))]
    s = sample(expr, [(t, 0.0, 0.0) for t, _ in cases], out_type="color")
    want = np.array([v for _, v in cases], dtype=float)
    np.testing.assert_allclose(s.f64, want, rtol=0, atol=1e-15)
    np.testing.assert_allclose(s.f32, want, rtol=0, atol=8 * U)
    np.testing.assert_allclose(s.gl, s.f32, rtol=0, atol=16 * U)


def test_ramp_values_may_vary_per_pixel(gl_context):
    # stop values are ordinary expressions; only positions are constant
    s = sample("ramp(q.x, [(0, q.y), (1, q.z)])", [(0.25, 1.0, 3.0), (0.5, -2.0, 2.0), (2.0, 0.0, 5.0)])
    np.testing.assert_allclose(s.f64, [1.5, 0.0, 5.0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(s.gl, s.f64, rtol=0, atol=8 * U * 5)


def test_ramp_of_turbulence_composes(gl_context):
    p = (0.3, -1.1, 2.4)
    t = _turb(p, 4, True)
    s = sample(f"ramp(turbulence(q, kind: abs, basis: perlin), {STOPS3})", [p])
    assert abs(s.f64[0] - (2 * t if t < 0.5 else 1 - 1.5 * (t - 0.5))) <= 1e-12
    # the ramp's slope is at most 2: twice the turbulence's error, plus the ramp's rounding
    t_err = E_TURB + 4 * 25.5 * U * 2.4
    assert abs(s.f32[0] - s.f64[0]) <= 2 * t_err + 8 * U
    assert abs(s.gl[0] - s.f32[0]) <= 2 * 2 * t_err + 16 * U


def test_decreasing_stop_positions_are_a_diagnostic():
    with pytest.raises(CompileError) as e:
        compile_text("output o: float = ramp(uv.x, [(0.5, 0.0), (0.25, 1.0)])", "r.tg")
    d = e.value.diagnostics[0]
    assert (d.span.line, d.span.col, d.message) == (1, 44, "stop positions must not decrease")


# ---------------------------------------------------------------- GLSL
def _helpers(src: str) -> set[str]:
    return set(glsl.generate(compile_text(src, "h.tg").graph, "glsl330").helpers)


def test_only_the_helpers_a_pattern_needs_are_emitted():
    # Wood, marble and ramp are composites: the helpers of what they build (turbulence's loop).
    assert _helpers("output o: float = checker(position * 4)") == {"checker"}
    assert _helpers("output o: float = gradient(position * 4)") == {"gradient"}
    assert _helpers("output o: float = wood(position * 4)") == {"turbulence_perlin", "perlin"}
    assert _helpers("output o: float = marble(position * 4)") == {"turbulence_perlin", "perlin"}
    assert _helpers("output o: color = ramp(uv.x, [(0, #000000), (1, #ffffff)])") == set()


def test_pattern_glsl_validates_on_every_target():
    g = compile_text("let p = position * 8 - 4\n"
                     "output a: float = checker(p) + gradient(p) + gradient(p, axis: (1, 2, 3))\n"
                     "output b: float = wood(p) + marble(p, octaves: 3)\n"
                     "output c: color = ramp(uv.x, [(0, #000), (0.5, #f00), (0.5, #0f0), (1, #fff)])\n"
                     "output d: float = ramp(uv.y, [(0.25, 1.0), (0.75, 0.0)], interp: constant)\n",
                     "v.tg").graph
    validate_glsl(g)


def test_gradient_of_a_tiny_negative_coordinate_is_one_on_both_backends(gl_context):
    # Documented: d − ⌊d⌋ = d + 1 rounds to 1 in float32 for −2⁻²⁵ ≤ d < 0 (as fract does);
    # float64 keeps 1 − 1e-8.
    s = sample("gradient(q)", [(0.0, -1e-8, 0.0)])
    assert s.f32[0] == 1.0 and s.gl[0] == 1.0
    assert s.f64[0] == 1.0 - 1e-8


def test_a_ramp_of_two_thousand_stops_is_valid_glsl_on_every_target():
    # Once one nested ?: expression that glslang could not parse ("memory exhausted"); the
    # composite is a chain of choices, one GLSL statement per stop.
    n = 2000
    stops = ", ".join(f"({i / (n - 1)!r}, {(i * 7919 % n) / n!r})" for i in range(n))
    validate_glsl(compile_text(f"output o: float = ramp(position.x, [{stops}])\n", "ramp.tg").graph)
