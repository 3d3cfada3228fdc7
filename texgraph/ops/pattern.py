"""Classic procedural patterns (Perlin 1985; Ebert et al., *Texturing and Modeling*): checker, gradient, wood, marble, and colour ramps.

Each is written as the same float operations in the same order in both backends (the GLSL lives in
``glsl/pattern.glsl``, except the ramp, which is emitted inline for its stops).
"""
from __future__ import annotations

import math

import numpy as np

from ..types import BOOL, FLOAT
from .noise import check_octaves, perlin, turbulence
from .registry import PIECEWISE_CONSTANT, op

F = "pattern"


def _phase(d: np.ndarray) -> np.ndarray:
    """``2π·(d − ⌊d⌋)``: the angle of a period-1 wave, reduced to [0, 2π) before sin/cos so that it
    stays accurate for large d (GLSL's sin/cos lose accuracy far from 0)."""
    return d.dtype.type(2 * math.pi) * (d - np.floor(d))


def _checker(ev, p):
    c = np.floor(p)
    c = c - 2 * np.floor(c * 0.5)
    s = c[..., 0] + c[..., 1] + c[..., 2]
    return s - 2 * np.floor(s * 0.5)


op("checker", "checker(p: P) -> float",
   """A 3D checkerboard of unit cells: `(⌊x⌋ + ⌊y⌋ + ⌊z⌋) mod 2`, so 0 or 1.

`mod` is GLSL's (`x − 2⌊x/2⌋`), which is 0 or 1 also for negative coordinates
(`checker((-0.5, 0, 0)) = 1`). It is computed as the sum of the three coordinates' parities, which
is exact at every magnitude.""",
   numpy=_checker, glsl="tg_checker({p})", helpers=("checker",), family=F, accuracy="exact",
   derivative=PIECEWISE_CONSTANT)


def _gradient(ev, p, axis):
    d = p[..., 0] * axis[..., 0] + p[..., 1] * axis[..., 1] + p[..., 2] * axis[..., 2]
    return d - np.floor(d)


def _gradient_d(d, node, dargs):
    """dp·axis + p·d axis (fract's slope is 1 between the jumps)."""
    (p, axis), (dp, daxis) = node.args, dargs
    return d.add(d.dot(dp, axis), d.dot(p, daxis))


op("gradient", "gradient(p: P, axis: vec3 = (0, 1, 0)) -> float",
   """A sawtooth ramp along an axis: `fract(dot(p, axis)) = d − ⌊d⌋` with `d = p·axis`, in [0, 1).

With the default axis it is the plain sawtooth `y − ⌊y⌋`; `axis: (1, 0, 0)` runs along x, a longer axis
repeats more often. Along a coordinate axis it is exact.""",
   numpy=_gradient, glsl="tg_gradient({p}, {axis})", helpers=("gradient",), family=F,
   derivative=_gradient_d)


def _wood(ev, p, amount, *, octaves):
    dt = p.dtype.type
    y, z = p[..., 1], p[..., 2]
    d = np.sqrt(y * y + z * z) + amount * turbulence(p, octaves, dt(1), False, perlin)
    return np.abs(np.cos(_phase(np.asarray(d))))


def _phase_ir(d, x: int) -> int:
    """_phase as IR (for derivative rules)."""
    return d.mul(d.const(2 * math.pi), d.op("fract", (x,), FLOAT))


def _turbulence_node(d, p: int, octaves: int, kind: str) -> int:
    """turbulence(p, octaves, kind) with frequency 1 and the Perlin basis, as wood and marble use."""
    return d.op("turbulence", (p, d.const(1.0)), FLOAT, octaves=octaves, kind=kind, basis="perlin")


def _wood_d(d, node, dargs):
    """The derivative of the formula written out as IR (the turbulence by its own rule)."""
    p, amount = node.args
    y, z = d.swizzle(p, 1), d.swizzle(p, 2)
    ring = d.add(d.op("sqrt", (d.add(d.mul(y, y), d.mul(z, z)),), FLOAT),
                 d.mul(amount, _turbulence_node(d, p, node.attr("octaves"), "signed")))
    return d.derive(d.op("abs", (d.op("cos", (_phase_ir(d, ring),), FLOAT),), FLOAT))


op("wood", "wood(p: P, amount: float = 0.2, octaves: const int = 4) -> float",
   """Wood rings around the x axis: `|cos(2π(d − ⌊d⌋))|` with `d = √(y² + z²) + a·turb(p)`.

Rings: 1 where d is a multiple of ½ and 0 halfway between, perturbed by `a` = `amount` times
`turbulence(p, octaves)` (signed, Perlin basis, frequency 1). The phase is reduced to [0, 1) before
the cosine, which keeps it accurate at large radii. Its error is the turbulence's times 2π·a,
plus the cosine's.""",
   numpy=_wood, glsl="tg_wood({p}, {amount}, {octaves})", helpers=("wood",), family=F, accuracy="noise",
   check_attrs=check_octaves,
   derivative=_wood_d)


def _marble(ev, p, *, octaves):
    dt = p.dtype.type
    d = p[..., 0] + turbulence(p, octaves, dt(1), True, perlin)
    return 0.5 + 0.5 * np.sin(_phase(np.asarray(d)))


def _marble_d(d, node, dargs):
    """The derivative of the formula written out as IR (the turbulence by its own rule)."""
    p = node.args[0]
    vein = d.add(d.swizzle(p, 0), _turbulence_node(d, p, node.attr("octaves"), "abs"))
    return d.derive(d.add(d.const(0.5), d.mul(d.const(0.5), d.op("sin", (_phase_ir(d, vein),), FLOAT))))


op("marble", "marble(p: P, octaves: const int = 6) -> float",
   """Marble veins along x: `½ + ½·sin(2π(x + turb₂(p)))`, in [0, 1].

The seed writes `½ + sin(2π(x + turb₂(p)))`, which spans [−½, 3/2]; halving the sine's amplitude
maps that affinely onto [0, 1] (a ramp's domain) and keeps the veins where they were, where
clamping would flatten a third of each period. turb₂ is `turbulence(p, octaves, kind: abs)`, whose
creases make the veins. The phase is reduced to [0, 1) before the sine.""",
   numpy=_marble, glsl="tg_marble({p}, {octaves})", helpers=("marble",), family=F, accuracy="noise",
   check_attrs=check_octaves,
   derivative=_marble_d)


# ---------------------------------------------------------------- ramps
def _segments(stops: tuple[float, ...]) -> list[int]:
    """Indices k of the stops that end a non-empty segment [stop k−1, stop k)."""
    return [k for k in range(1, len(stops)) if stops[k] > stops[k - 1]]


def _ramp(ev, t, *values, stops, interp):
    dt = ev.dtype
    vector = ev.node.type.width > 1
    t = np.asarray(t)
    tv = t[..., None] if vector else t
    out = values[-1]
    for k in reversed(_segments(stops)):
        a, b = values[k - 1], values[k]
        if interp == "linear":
            w = (t - dt(stops[k - 1])) * dt(1 / (stops[k] - stops[k - 1]))
            seg = a + (b - a) * (w[..., None] if vector else w)
        else:
            seg = a
        out = np.where(tv < dt(stops[k]), seg, out)
    return np.where(tv < dt(stops[0]), values[0], out)


def _ramp_glsl(g, node, args):
    t, *values = args["*"]
    stops, interp = node.attr("stops"), node.attr("interp")

    def lit(x: float) -> str:
        return g.literal((x,), FLOAT)

    expr = values[-1]
    for k in reversed(_segments(stops)):
        a, b = values[k - 1], values[k]
        if interp == "linear":
            w = f"({t} - {lit(stops[k - 1])}) * {lit(1 / (stops[k] - stops[k - 1]))}"
            seg = f"{a} + ({b} - {a}) * ({w})"
        else:
            seg = a
        expr = f"{t} < {lit(stops[k])} ? {seg} : {expr}"
    return f"({t} < {lit(stops[0])} ? {values[0]} : {expr})"


def _ramp_d(d, node, dargs):
    """The derivative of the ramp written out as IR: per segment, the slope of its interpolation
    (zero for constant interpolation), with the ramp's own comparisons choosing the segment."""
    t, *values = node.args
    stops, linear = node.attr("stops"), node.attr("interp") == "linear"

    def below(x: float) -> int:
        return d.op("lt", (t, d.const(x)), BOOL)

    out = values[-1]
    for k in reversed(_segments(stops)):
        a, b = values[k - 1], values[k]
        seg = a
        if linear:
            w = d.mul(d.sub(t, d.const(stops[k - 1])), d.const(1 / (stops[k] - stops[k - 1])))
            seg = d.add(a, d.mul(d.sub(b, a), w))
        out = d.op("select", (below(stops[k]), seg, out), node.type)
    return d.derive(d.op("select", (below(stops[0]), values[0], out), node.type))


op("ramp", "ramp(t: float, stops: stops, interp: enum(linear|constant) = linear) -> T",
   """A colour (or any value) ramp: `ramp(t, [(0, #000000), (0.5, #ff0000), (1, #ffffff)])`.

Stops are `(position, value)` pairs with constant, non-decreasing positions pᵢ. With
`interp: linear`, for pᵢ ≤ t < pᵢ₊₁ the result is `vᵢ + (vᵢ₊₁ − vᵢ)·(t − pᵢ)/(pᵢ₊₁ − pᵢ)`; with
`interp: constant` it is vᵢ, the last stop at or below t. Below the first stop the result is the
first value, at or above the last stop the last value (clamped, not extrapolated). Two stops at
the same position make a hard edge: the later one's value holds from that position on. A single
stop gives its value everywhere.""",
   numpy=_ramp, glsl=_ramp_glsl, family=F,
   derivative=_ramp_d)
