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
from .noise import check_octaves, footprint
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


# ---------------------------------------------------------------- box filtering
# A periodic function of period 1, box-filtered over a footprint of width w: its mean over
# [x − w/2, x + w/2], from its integral (pbrt's filtered checkerboard, RenderMan's and OSL's
# antialiased step).  The interval is taken around the phase φ = x − ⌊x⌋ (exact at every
# magnitude), as [a, c] = [φ − w/2, φ + w/2]; with n = ⌊c⌋ − ⌊a⌋ periods crossed and qa, qc the
# ends' positions within their periods, the integral is the wave's own integral from qa to qc when
# n = 0, else the tail from qa to the end of its period, n − 1 whole periods (each the mean M) and
# the head from the start of qc's period.  Each wave writes these three pieces in a form without
# cancellation, and the mean is that integral divided by c − a, the width of the interval as
# rounded (so a width below the rounding of φ gives the point value, never 0/0).  A footprint that
# is 0 gives the point value exactly; one of WIDTH_LIMIT periods or more, infinite or NaN, the
# mean M (the integral's remainder is then below M(1 − M)/w < 2⁻²²).
WIDTH_LIMIT = 2.0**20


def _k(b: NodeBuilder, v: float) -> int:
    return b.const(float(v))


def _f(b: NodeBuilder, name: str, *args: int) -> int:
    return b.op(name, args, FLOAT)


def _lt(b: NodeBuilder, x: int, y: int) -> int:
    return b.op("lt", (x, y), BOOL)


def _pick(b: NodeBuilder, cond: int, x: int, y: int) -> int:
    return b.op("select", (cond, x, y), FLOAT)


def _sine(b: NodeBuilder, y: int) -> int:
    """sin(y), by its Taylor polynomial to y⁷ for |y| < ½ (error below y⁹/9! < 6e-9): accurate
    relative to y, where a GPU's sin may be off by 2⁻¹¹ absolute (Vulkan's bound), which a
    division by a small footprint would magnify."""
    y2 = b.mul(y, y)
    poly = b.add(_k(b, 1 / 120), b.mul(y2, _k(b, -1 / 5040)))
    poly = b.add(_k(b, -1 / 6), b.mul(y2, poly))
    poly = b.mul(y, b.add(_k(b, 1), b.mul(y2, poly)))
    return _pick(b, _lt(b, _f(b, "abs", y), _k(b, 0.5)), poly, _f(b, "sin", y))


class _Wave:
    """A period-1 wave on [0, 1): its mean, and the integrals ``inner(qa, qc)`` over [qa, qc],
    ``tail(q)`` over [q, 1] and ``head(q)`` over [0, q]."""

    def mean(self, b): raise NotImplementedError
    def inner(self, b, qa, qc): raise NotImplementedError
    def tail(self, b, q): raise NotImplementedError
    def head(self, b, q): raise NotImplementedError


class _Stripes(_Wave):
    """1 on [0, duty), 0 on [duty, 1): the square wave."""

    def __init__(self, duty: int):
        self.duty = duty

    def mean(self, b):
        return self.duty

    # (a tie of min or max takes its second argument's derivative: q's, so that an interval
    # ending exactly on an edge has the slope of the side it is about to cover)
    def inner(self, b, qa, qc):
        return b.sub(_f(b, "min", self.duty, qc), _f(b, "min", self.duty, qa))

    def tail(self, b, q):
        return _f(b, "max", _k(b, 0), b.sub(self.duty, q))

    def head(self, b, q):
        return _f(b, "min", self.duty, q)


class _Sawtooth(_Wave):
    """q itself: ∫ = q²/2, written as products of sums (no difference of squares)."""

    def mean(self, b):
        return _k(b, 0.5)

    def inner(self, b, qa, qc):
        return b.mul(b.mul(b.sub(qc, qa), b.add(qc, qa)), _k(b, 0.5))

    def tail(self, b, q):
        return b.mul(b.mul(b.sub(_k(b, 1), q), b.add(_k(b, 1), q)), _k(b, 0.5))

    def head(self, b, q):
        return b.mul(b.mul(q, q), _k(b, 0.5))


class _Rings(_Wave):
    """|cos(πq)| (wood's rings, mean 2/π), with u = q − ½: |sin(πu)|, whose integral from 0 is
    K(u) = sign(u)·2 sin²(πu/2)/π.  Differences of K on one side of the kink are written as
    2 sin(π(ua + uc)/2)·sin(π(uc − ua)/2)/π (sin² A − sin² B = sin(A + B) sin(A − B)); across it
    they are sums; the tail and head near the period's ends are cos(πu)/π as a sine of the
    distance to the end."""

    def _s2(self, b, u):  # 2 sin²(πu/2)/π
        s = _sine(b, b.mul(u, _k(b, math.pi / 2)))
        return b.mul(b.mul(s, s), _k(b, 2 / math.pi))

    def mean(self, b):
        return _k(b, 2 / math.pi)

    def inner(self, b, qa, qc):
        ua, uc = b.sub(qa, _k(b, 0.5)), b.sub(qc, _k(b, 0.5))
        same = _f(b, "abs", _f(b, "sin", b.mul(b.add(ua, uc), _k(b, math.pi / 2))))
        same = b.mul(b.mul(same, _sine(b, b.mul(b.sub(uc, ua), _k(b, math.pi / 2)))), _k(b, 2 / math.pi))
        across = b.add(self._s2(b, ua), self._s2(b, uc))
        one_side = b.op("or", (b.op("ge", (ua, _k(b, 0)), BOOL), b.op("le", (uc, _k(b, 0)), BOOL)), BOOL)
        return _pick(b, one_side, same, across)

    def tail(self, b, q):  # ∫ from u to ½: 1/π + K(|u|) for u ≤ 0, cos(πu)/π = sin(π(1 − q))/π else
        u = b.sub(q, _k(b, 0.5))
        near_end = b.mul(_sine(b, b.mul(b.sub(_k(b, 1), q), _k(b, math.pi))), _k(b, 1 / math.pi))
        return _pick(b, b.op("gt", (u, _k(b, 0)), BOOL), near_end, b.add(_k(b, 1 / math.pi), self._s2(b, u)))

    def head(self, b, q):  # ∫ from −½ to u: 1/π + K(u) for u ≥ 0, cos(πu)/π = sin(πq)/π else
        u = b.sub(q, _k(b, 0.5))
        near_start = b.mul(_sine(b, b.mul(q, _k(b, math.pi))), _k(b, 1 / math.pi))
        return _pick(b, _lt(b, u, _k(b, 0)), near_start, b.add(_k(b, 1 / math.pi), self._s2(b, u)))


def box_filtered(b: NodeBuilder, phase: int, width: int, wave: _Wave, point: int) -> int:
    """The mean of ``wave`` over [phase − width/2, phase + width/2] (``phase`` in [0, 1), ``width`` ≥ 0
    in periods), ``point`` where the width rounds to nothing, the wave's mean where it is
    WIDTH_LIMIT or more, infinite or NaN."""
    half = b.mul(width, _k(b, 0.5))
    a, c = b.sub(phase, half), b.add(phase, half)
    fa, fc = _f(b, "floor", a), _f(b, "floor", c)
    qa, qc = b.sub(a, fa), b.sub(c, fc)
    n = b.sub(fc, fa)
    mean = wave.mean(b)
    across = b.add(b.add(wave.tail(b, qa), b.mul(b.sub(n, _k(b, 1)), mean)), wave.head(b, qc))
    integral = _pick(b, _lt(b, n, _k(b, 0.5)), wave.inner(b, qa, qc), across)
    filtered = _pick(b, _lt(b, a, c), b.div(integral, b.sub(c, a)), point)
    return _pick(b, _lt(b, width, _k(b, WIDTH_LIMIT)), filtered, mean)


def _fract(b: NodeBuilder, x: int) -> int:
    return b.op("fract", (x,), FLOAT)


def _stripes(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    x, duty = args
    duty = _f(b, "min", _f(b, "max", duty, _k(b, 0)), _k(b, 1))
    phase = _fract(b, x)
    point = _pick(b, _lt(b, phase, duty), _k(b, 1), _k(b, 0))
    if node.attr("filter") == "point":
        return point
    return box_filtered(b, phase, b.op("filterwidth", (x,), FLOAT), _Stripes(duty), point)


composite("stripes", "stripes(x: float, duty: float = 0.5, filter: enum(point|box) = point) -> float",
          """A square wave of period 1: 1 where `fract(x) < duty`, else 0 (`duty` clamped to [0, 1]).

`filter: box` gives its mean over the pixel's footprint of x, [x − w/2, x + w/2] with
`w = filterwidth(x)`, in closed form from its integral `⌊t⌋·duty + min(fract(t), duty)`
(docs/antialiasing.md): a ramp across each edge one pixel wide, and `duty` where a pixel covers
many periods. A footprint of 0 gives the point value exactly; a huge, infinite or NaN one
(2²⁰ periods or more) gives `duty`.""",
          build=_stripes, family=F)


def _sawtooth(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    (x,) = args
    phase = _fract(b, x)
    if node.attr("filter") == "point":
        return phase
    return box_filtered(b, phase, b.op("filterwidth", (x,), FLOAT), _Sawtooth(), phase)


composite("sawtooth", "sawtooth(x: float, filter: enum(point|box) = point) -> float",
          """A sawtooth wave of period 1: `fract(x) = x − ⌊x⌋`, in [0, 1).

`filter: box` gives its mean over the pixel's footprint of x (`w = filterwidth(x)`) from its
integral `(⌊t⌋ + fract(t)²)/2`: the ramp where the pixel is inside one period, the jump blended
across the pixel, ½ where a pixel covers many periods. A footprint of 0 gives `fract(x)`
exactly; a huge, infinite or NaN one gives ½.""",
          build=_sawtooth, family=F)


def _aastep(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    edge, x = args
    w = b.op("filterwidth", (x,), FLOAT)
    point = b.op("step", (edge, x), FLOAT)
    ramp = _f(b, "min", _f(b, "max", b.add(b.div(b.sub(x, edge), w), _k(b, 0.5)), _k(b, 0)), _k(b, 1))
    return _pick(b, b.op("gt", (w, _k(b, 0)), BOOL), ramp, point)


composite("aastep", "aastep(edge: float, x: float) -> float",
          """The antialiased step (RenderMan's and OSL's `aastep`): `step(edge, x)` box-filtered over
the pixel's footprint of x.

The mean of the step over [x − w/2, x + w/2], `w = filterwidth(x)`, is the ramp
`clamp((x − edge)/w + ½, 0, 1)`. A footprint of 0 or NaN gives `step(edge, x)` exactly; an
infinite one ½.""",
          build=_aastep, family=F)


def _checker_box(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    """Per axis, the parity of ⌊x⌋ is 1 − [fract(x/2) < ½]: stripes of period 2, filtered over the
    footprint's extent along that axis; the checker is the parities' sum mod 2, whose mean over a
    box is ½(1 − Π(1 − 2·Eᵢ)) for independent axes (E the mean parity)."""
    (p,) = args
    t = b.type(p)
    fw = b.op("filterwidth", (p,), t)
    product = None
    for i in range(t.width):
        x, w = (p, fw) if t.width == 1 else (b.swizzle(p, i), b.swizzle(fw, i))
        y = b.mul(x, _k(b, 0.5))
        phase = _fract(b, y)
        half = _k(b, 0.5)
        even = box_filtered(b, phase, b.mul(w, half), _Stripes(half), _pick(b, _lt(b, phase, half), _k(b, 1), _k(b, 0)))
        s = b.sub(b.mul(even, _k(b, 2)), _k(b, 1))  # 1 − 2·parity
        product = s if product is None else b.mul(product, s)
    return b.mul(b.sub(_k(b, 1), product), _k(b, 0.5))


composite("checker_box", "checker_box(p: P) -> float",
          """`checker(p)` box-filtered over the pixel's footprint (pbrt's filtered checkerboard): the
mean of the checkerboard over the box of extent `filterwidth(p)` around p.

Along each axis the parity of `⌊x⌋` is a square wave of period 2, whose box filter is its
integral's difference over the footprint (docs/antialiasing.md); the checker is the parities'
sum mod 2, so its mean is `½(1 − Π (1 − 2·Eᵢ))` with Eᵢ each axis's mean parity. It tends to ½
where the footprint covers many cells; along an axis with a footprint of 0 the parity is exact,
and where every axis has one, the result is `checker(p)` exactly. `checker` itself stays the
point-sampled primitive.""",
          build=_checker_box, family=F)


def _gradient_box(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    p, axis = args
    g = b.op("gradient", (p, axis), FLOAT)
    return box_filtered(b, g, b.op("filterwidth", (g,), FLOAT), _Sawtooth(), g)


composite("gradient_box", "gradient_box(p: P, axis: vec3 = (0, 1, 0)) -> float",
          """`gradient(p, axis)` box-filtered over the pixel's footprint: the sawtooth
`fract(p·axis)` as `sawtooth(p·axis, filter: box)`.

The phase is `gradient(p, axis)` itself (exact at every magnitude along a coordinate axis), the
footprint `filterwidth` of it; a footprint of 0 gives `gradient(p, axis)` exactly, a huge,
infinite or NaN one ½. `gradient` itself stays the point-sampled primitive.""",
          build=_gradient_box, family=F)


def _turbulence(b: NodeBuilder, p: int, octaves: int, kind: str, filter: str = "point") -> int:
    """turbulence(p, octaves, kind) with frequency 1 and the Perlin basis, as wood and marble use."""
    return b.op("turbulence", (p, b.const(1.0)), FLOAT, octaves=octaves, kind=kind, basis="perlin", filter=filter)


def _wood(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    p, amount = args
    y, z = b.swizzle(p, 1), b.swizzle(p, 2)
    box = node.attr("filter") == "box"
    radius = b.op("sqrt", (b.add(b.mul(y, y), b.mul(z, z)),), FLOAT)
    ring = b.add(radius, b.mul(amount, _turbulence(b, p, node.attr("octaves"), "signed", node.attr("filter"))))
    point = b.op("abs", (b.op("cos", (_phase(b, ring),), FLOAT),), FLOAT)
    if not box:
        return point
    # |cos 2πd| is |cos πs| with s = 2d, of period 1 in s: filtered over s's footprint, taken from
    # the point-sampled d (its turbulence's derivative without the fade weights' own, which would
    # differentiate the footprint: a second derivative that changes the width by a fraction of
    # itself and only makes the footprint less certain)
    s = b.mul(ring, _k(b, 2))
    width = b.op("filterwidth", (b.add(radius, b.mul(amount, _turbulence(b, p, node.attr("octaves"), "signed"))),), FLOAT)
    return box_filtered(b, _fract(b, s), b.mul(width, _k(b, 2)), _Rings(), point)


composite("wood", "wood(p: P, amount: float = 0.2, octaves: const int = 4, filter: enum(point|box) = point) -> float",
          """Wood rings around the x axis: `|cos(2π(d − ⌊d⌋))|` with `d = √(y² + z²) + a·turb(p)`.

Rings: 1 where d is a multiple of ½ and 0 halfway between, perturbed by `a` = `amount` times
`turbulence(p, octaves)` (signed, Perlin basis, frequency 1). The phase is reduced to [0, 1) before
the cosine, which keeps it accurate at large radii. Its error is the turbulence's times 2π·a,
plus the cosine's.

`filter: box` box-filters the rings over the pixel's footprint of d, in closed form from the
integral of |cos| (docs/antialiasing.md), with the turbulence's octaves faded as
`turbulence(filter: box)` fades them: the rings blur to their mean 2/π where a pixel covers many.
A footprint of 0 gives the point value exactly.""",
          build=_wood, family=F, check_attrs=check_octaves)


def _marble(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    (p,) = args
    vein = b.add(b.swizzle(p, 0), _turbulence(b, p, node.attr("octaves"), "abs", node.attr("filter")))
    wave = b.op("sin", (_phase(b, vein),), FLOAT)
    if node.attr("filter") == "box":  # the footprint from the point-sampled vein, as wood's
        # the mean of sin(2πt) over [v − w/2, v + w/2] is sin(2πv)·sin(πw)/(πw); sin(πw) is taken as
        # the sine of 2π·fract(w/2), accurate at any w, and the factor is 1 at w = 0, 0 past WIDTH_LIMIT
        w = b.op("filterwidth", (b.add(b.swizzle(p, 0), _turbulence(b, p, node.attr("octaves"), "abs")),), FLOAT)
        pw = b.mul(w, _k(b, math.pi))
        sine = _pick(b, _lt(b, w, _k(b, 0.125)), _sine(b, pw), b.op("sin", (_phase(b, b.mul(w, _k(b, 0.5))),), FLOAT))
        ratio = b.div(sine, pw)
        factor = _pick(b, b.op("gt", (w, _k(b, 0)), BOOL), ratio, _k(b, 1))
        wave = b.mul(wave, _pick(b, _lt(b, w, _k(b, WIDTH_LIMIT)), factor, _k(b, 0)))
    return b.add(b.const(0.5), b.mul(b.const(0.5), wave))


composite("marble", "marble(p: P, octaves: const int = 6, filter: enum(point|box) = point) -> float",
          """Marble veins along x: `½ + ½·sin(2π(x + turb₂(p)))`, in [0, 1].

Perlin's marble is `½ + sin(2π(x + turb₂(p)))`, which spans [−½, 3/2]; halving the sine's amplitude
maps that affinely onto [0, 1] (a ramp's domain) and keeps the veins where they were, where
clamping would flatten a third of each period. turb₂ is `turbulence(p, octaves, kind: abs)`, whose
creases make the veins. The phase is reduced to [0, 1) before the sine.

`filter: box` box-filters the sine over the pixel's footprint w of its phase, which multiplies it
by `sin(πw)/(πw)` (docs/antialiasing.md), with the turbulence's octaves faded as
`turbulence(filter: box)` fades them: the veins fade to ½ where a pixel covers many. A footprint
of 0 gives the point value exactly.""",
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
