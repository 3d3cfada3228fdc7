"""Classic procedural patterns (Perlin 1985; Ebert et al., *Texturing and Modeling*): checker,
gradient, wood, marble, and colour ramps.

Wood, marble and the ramp are composites (texgraph/passes/expand.py): written once as IR of the
math and noise ops, so both backends run the same float operations in the same order and their
derivatives are those ops'.  Checker and gradient are primitives, their GLSL in
``glsl/pattern.glsl``.
"""
from __future__ import annotations

import math

import numpy as np

from ..ir import Node, NodeBuilder
from ..types import BOOL, FLOAT
from .noise import check_octaves
from .registry import PIECEWISE_CONSTANT, composite, op

F = "pattern"


def _phase(b: NodeBuilder, d: int) -> int:
    """``2π·(d − ⌊d⌋)``: the angle of a period-1 wave, reduced to [0, 2π) before sin/cos so that it
    stays accurate for large d (GLSL's sin/cos lose accuracy far from 0)."""
    return b.mul(b.const(2 * math.pi), b.op("fract", (d,), FLOAT))


def _checker(ev, p):
    c = np.floor(p)
    c = c - 2 * np.floor(c * 0.5)
    s = c[..., 0] + c[..., 1] + c[..., 2]
    return s - 2 * np.floor(s * 0.5)


# A primitive, not a composite: its result is exact at every magnitude, which the cross-check's
# per-operation error model could not see through the parity arithmetic (it would flag every
# even cell sum as near a jump).
op("checker", "checker(p: P) -> float",
   """A 3D checkerboard of unit cells: `(⌊x⌋ + ⌊y⌋ + ⌊z⌋) mod 2`, so 0 or 1.

`mod` is GLSL's (`x − 2⌊x/2⌋`), which is 0 or 1 also for negative coordinates
(`checker((-0.5, 0, 0)) = 1`). It is computed as the sum of the three coordinates' parities, which
is exact at every magnitude.""",
   numpy=_checker, glsl="tg_checker({p})", helpers=("checker",), family=F,
   derivative_doc=('`cell_noise`, `checker`', '0', 'at cell faces: 0'), accuracy="exact",
   derivative=PIECEWISE_CONSTANT)


def _gradient(ev, p, axis):
    d = p[..., 0] * axis[..., 0] + p[..., 1] * axis[..., 1] + p[..., 2] * axis[..., 2]
    return d - np.floor(d)


def _gradient_d(d, node, dargs):
    """dp·axis + p·d axis (fract's slope is 1 between the jumps)."""
    (p, axis), (dp, daxis) = node.args, dargs
    return d.add(d.dot(dp, axis), d.dot(p, daxis))


# A primitive for the same reason: along a coordinate axis it is exact.
op("gradient", "gradient(p: P, axis: vec3 = (0, 1, 0)) -> float",
   """A sawtooth ramp along an axis: `fract(dot(p, axis)) = d − ⌊d⌋` with `d = p·axis`, in [0, 1).

With the default axis it is the plain sawtooth `y − ⌊y⌋`; `axis: (1, 0, 0)` runs along x, a longer axis
repeats more often. Along a coordinate axis it is exact. As `fract`, a tiny negative d
(−2⁻²⁵ ≤ d < 0 in float32) gives 1: `d − ⌊d⌋ = d + 1` rounds to 1 there, on both backends.""",
   numpy=_gradient, glsl="tg_gradient({p}, {axis})", helpers=("gradient",), family=F,
   derivative_doc=('`gradient(p, axis)`', '`dp·axis + p·d axis`', 'at the jumps: as `fract`'),
   derivative=_gradient_d)


def _turbulence(b: NodeBuilder, p: int, octaves: int, kind: str) -> int:
    """turbulence(p, octaves, kind) with frequency 1 and the Perlin basis, as wood and marble use."""
    return b.op("turbulence", (p, b.const(1.0)), FLOAT, octaves=octaves, kind=kind, basis="perlin")


def _wood(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    p, amount = args
    y, z = b.swizzle(p, 1), b.swizzle(p, 2)
    ring = b.add(b.op("sqrt", (b.add(b.mul(y, y), b.mul(z, z)),), FLOAT),
                 b.mul(amount, _turbulence(b, p, node.attr("octaves"), "signed")))
    return b.op("abs", (b.op("cos", (_phase(b, ring),), FLOAT),), FLOAT)


composite("wood", "wood(p: P, amount: float = 0.2, octaves: const int = 4) -> float",
          """Wood rings around the x axis: `|cos(2π(d − ⌊d⌋))|` with `d = √(y² + z²) + a·turb(p)`.

Rings: 1 where d is a multiple of ½ and 0 halfway between, perturbed by `a` = `amount` times
`turbulence(p, octaves)` (signed, Perlin basis, frequency 1). The phase is reduced to [0, 1) before
the cosine, which keeps it accurate at large radii. Its error is the turbulence's times 2π·a,
plus the cosine's.""",
          build=_wood, family=F, check_attrs=check_octaves)


def _marble(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    (p,) = args
    vein = b.add(b.swizzle(p, 0), _turbulence(b, p, node.attr("octaves"), "abs"))
    return b.add(b.const(0.5), b.mul(b.const(0.5), b.op("sin", (_phase(b, vein),), FLOAT)))


composite("marble", "marble(p: P, octaves: const int = 6) -> float",
          """Marble veins along x: `½ + ½·sin(2π(x + turb₂(p)))`, in [0, 1].

Perlin's marble is `½ + sin(2π(x + turb₂(p)))`, which spans [−½, 3/2]; halving the sine's amplitude
maps that affinely onto [0, 1] (a ramp's domain) and keeps the veins where they were, where
clamping would flatten a third of each period. turb₂ is `turbulence(p, octaves, kind: abs)`, whose
creases make the veins. The phase is reduced to [0, 1) before the sine.""",
          build=_marble, family=F, check_attrs=check_octaves)


# ---------------------------------------------------------------- ramps
def _segments(stops: tuple[float, ...]) -> list[int]:
    """Indices k of the stops that end a non-empty segment [stop k−1, stop k)."""
    return [k for k in range(1, len(stops)) if stops[k] > stops[k - 1]]


def _ramp(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    """A chain of choices from the last segment down, one node each (so the GLSL is one statement
    per stop, never a nested expression)."""
    t, *values = args
    stops, linear = node.attr("stops"), node.attr("interp") == "linear"

    def below(x: float) -> int:
        return b.op("lt", (t, b.const(x)), BOOL)

    out = values[-1]
    for k in reversed(_segments(stops)):
        a, c = values[k - 1], values[k]
        seg = a
        if linear:
            w = b.mul(b.sub(t, b.const(stops[k - 1])), b.const(1 / (stops[k] - stops[k - 1])))
            seg = b.add(a, b.mul(b.sub(c, a), w))
        out = b.op("select", (below(stops[k]), seg, out), node.type)
    return b.op("select", (below(stops[0]), values[0], out), node.type)


composite("ramp", "ramp(t: float, stops: stops, interp: enum(linear|constant) = linear) -> T",
          """A colour (or any value) ramp: `ramp(t, [(0, #000000), (0.5, #ff0000), (1, #ffffff)])`.

Stops are `(position, value)` pairs with constant, non-decreasing positions pᵢ. With
`interp: linear`, for pᵢ ≤ t < pᵢ₊₁ the result is `vᵢ + (vᵢ₊₁ − vᵢ)·(t − pᵢ)/(pᵢ₊₁ − pᵢ)`; with
`interp: constant` it is vᵢ, the last stop at or below t. Below the first stop the result is the
first value, at or above the last stop the last value (clamped, not extrapolated). Two stops at
the same position make a hard edge: the later one's value holds from that position on. A single
stop gives its value everywhere.""",
          build=_ramp, family=F)
