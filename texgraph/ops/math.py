"""Math ops with GLSL semantics.  Where GLSL leaves a result undefined, texgraph defines it and both
backends compute the guarded form (the GLSL lives in glsl/math.glsl)."""
from __future__ import annotations

import numpy as np

from ..ir import Node, NodeBuilder
from ..types import FLOAT
from . import precision as P
from .registry import PIECEWISE_CONSTANT, composite, op

F = "math"
# The smallest normal float32 (GLSL: 1.17549435e-38); log clamps its argument here.  Exactly
# 2^-126, so that the float64 reference clamps at the same value as float32 does.
FLT_MIN = 2.0**-126


def _w(ev):
    return ev.node.type.width


def _mix_d(d, node, dargs):
    """da·(1 − t) + db·t + (b − a)·dt."""
    (a, b, t), (da, db, dt) = node.args, dargs
    return d.add(d.add(d.mul(da, d.sub(d.const(1.0, node.type), t)), d.mul(db, t)), d.mul(d.sub(b, a), dt))


op("mix", "mix(a: T, b: T, t: T) -> T",
   """Linear blend `a·(1 − t) + b·t`, GLSL's `mix`; `t` outside [0, 1] extrapolates.""",
   numpy=lambda ev, a, b, t: a * (1 - t) + b * t, glsl="mix({a}, {b}, {t})", family=F,
   error=P.mix_error,
   derivative_doc=('`mix(a, b, t)`', '`da·(1 − t) + db·t + (b − a)·dt`', ''),
   derivative=_mix_d)


def _clamp_d(d, node, dargs):
    """As min(max(x, lo), hi) (see min and max): x's derivative strictly between the bounds, else
    the derivative of the bound the result rests on, also at a tie."""
    (x, lo, hi), (dx, dlo, dhi) = node.args, dargs
    low = d.op("max", (x, lo), node.type)
    return d.select_lt(low, hi, d.select_lt(lo, x, dx, dlo), dhi)


op("clamp", "clamp(x: N, lo: N, hi: N) -> N",
   """`min(max(x, lo), hi)`. Defined also when `lo > hi` (the result is `hi`), where GLSL's `clamp`
is undefined.""",
   numpy=lambda ev, x, lo, hi: np.minimum(np.maximum(x, lo), hi), glsl="min(max({x}, {lo}), {hi})", family=F,
   error=P.exact_result,
   derivative_doc=('`clamp(x, lo, hi)`',
                   "as `min(max(x, lo), hi)`: `dx` strictly inside, else the bound's",
                   "on a bound: the bound's (0 for constants)"),
   accuracy="exact",
   derivative=_clamp_d)

op("step", "step(edge: T, x: T) -> T", """`0` where `x < edge`, else `1` (GLSL's `step`).""",
   numpy=lambda ev, edge, x: np.where(x < edge, 0, 1), glsl="step({edge}, {x})", family=F,
   error=P.exact_result,
   derivative_doc=('`step`, `floor`, `ceil`, `sign`', '0', 'at the jumps: 0'), accuracy="exact",
   derivative=PIECEWISE_CONSTANT)


def _smoothstep(ev, e0, e1, x):
    same = e0 == e1
    t = np.clip((x - e0) / np.where(same, 1, e1 - e0), 0, 1)
    return np.where(same, np.where(x < e0, 0, 1), t * t * (3 - 2 * t))


def _smoothstep_d(d, node, dargs):
    """6t(1 − t) times t's derivative (the quotient rule, with t in place of the unclamped quotient
    where the factor is not 0), the product divided last so that it is 0, not 0·∞, outside the
    edges; 0 for equal edges (a step), as division by 0 is."""
    (e0, e1, x), (de0, de1, dx) = node.args, dargs
    t = node.type
    span = d.sub(e1, e0)
    w = d.op("clamp", (d.div(d.sub(x, e0), span), d.const(0.0, t), d.const(1.0, t)), t)
    slope = d.mul(d.mul(d.const(6.0, t), w), d.sub(d.const(1.0, t), w))
    return d.div(d.mul(slope, d.sub(d.sub(dx, de0), d.mul(w, d.sub(de1, de0)))), span)


op("smoothstep", "smoothstep(e0: T, e1: T, x: T) -> T",
   """Hermite step `t²(3 − 2t)` with `t = clamp((x − e0)/(e1 − e0), 0, 1)`. With equal edges it is
`step(e0, x)`; with `e0 > e1` it follows the same formula (a falling step). GLSL leaves both
undefined.""",
   numpy=_smoothstep, glsl="tg_smoothstep({e0}, {e1}, {x})", helpers=("smoothstep",), family=F,
   error=P.smoothstep_error,
   derivative_doc=('`smoothstep(e0, e1, x)`',
                   "`6t(1 − t)·dt`, `t`'s quotient rule",
                   'outside the edges 0 (the product is divided last, never 0·∞); equal edges 0 (a step)'),
   derivative=_smoothstep_d)

op("fract", "fract(x: T) -> T", """`x − ⌊x⌋` (GLSL's `fract`); `fract(-0.25) = 0.75`. In [0, 1), but for a
tiny negative `x` (in float32, −2⁻²⁵ ≤ x < 0), where `1 + x` rounds to 1 as in GLSL's formula
(`fract(-1e-9) = 1`).""",
   numpy=lambda ev, x: x - np.floor(x), glsl="fract({x})", family=F,
   derivative_doc=('`fract(x)`', '`dx`', 'at the jumps: `dx` (the slope on either side)'), accuracy="exact",
   derivative=lambda d, node, dargs: dargs[0])
op("floor", "floor(x: T) -> T", """Largest integer ≤ x.""", numpy=lambda ev, x: np.floor(x),
   glsl="floor({x})", family=F,
   error=P.exact_result,
   derivative_doc=('`step`, `floor`, `ceil`, `sign`', '0', 'at the jumps: 0'), accuracy="exact",
   derivative=PIECEWISE_CONSTANT)
op("ceil", "ceil(x: T) -> T", """Smallest integer ≥ x.""", numpy=lambda ev, x: np.ceil(x),
   glsl="ceil({x})", family=F,
   error=P.exact_result,
   derivative_doc=('`step`, `floor`, `ceil`, `sign`', '0', 'at the jumps: 0'), accuracy="exact",
   derivative=PIECEWISE_CONSTANT)


def _mod(ev, x, y):
    zero = y == 0
    ys = np.where(zero, 1, y)
    q = x / ys
    return np.where(zero | np.isinf(q), 0, x - ys * np.floor(q))


def _mod_d(d, node, dargs):
    """dx − dy·⌊x/y⌋ between the jumps; 0 where mod is defined as 0: y = 0, and x/y overflowing."""
    (x, y), (dx, dy) = node.args, dargs
    t = node.type
    q = d.div(x, y)
    slope = d.sub(dx, d.mul(dy, d.op("floor", (q,), t)))
    # |q| < inf in the evaluation's own precision, as mod's own test of the quotient is
    finite = d.select_lt(d.op("abs", (q,), t), d.const(float("inf"), t), slope, None)
    zero = d.const(0.0, t)
    return d.select_lt(y, zero, finite, d.select_lt(zero, y, finite, None))


op("mod", "mod(x: T, y: T) -> T",
   """GLSL's `x − y·⌊x/y⌋`: the result has the sign of `y` (`mod(-1, 3) = 2`). `mod(x, 0)` is
defined as 0, and so is `mod(x, y)` where `x/y` overflows (GLSL's formula gives ±inf or NaN there;
the true value is smaller than `|y|`, which the precision cannot resolve next to `x`). The `%`
operator is this op.""",
   numpy=_mod, glsl="tg_mod({x}, {y})", helpers=("mod",), family=F,
   error=P.mod_error,
   derivative_doc=('`mod(x, y)`',
                   '`dx − dy·⌊x/y⌋`',
                   'jumps: as `fract`; `y = 0` and where `x/y` overflows: 0, as mod is there'),
   derivative=_mod_d)

op("abs", "abs(x: N) -> N", """Absolute value.""", numpy=lambda ev, x: np.abs(x), glsl="abs({x})",
   family=F, error=P.exact_result, derivative_doc=('`abs(x)`', '`sign(x)·dx`', '`x = 0`: 0'), accuracy="exact",
   derivative=lambda d, node, dargs: d.mul(d.op("sign", node.args, node.type), dargs[0]))
op("sign", "sign(x: N) -> N", """−1, 0 or 1 (GLSL's `sign`: `sign(0) = 0`).""",
   numpy=lambda ev, x: np.sign(x), glsl="sign({x})", family=F,
   error=P.exact_result,
   derivative_doc=('`step`, `floor`, `ceil`, `sign`', '0', 'at the jumps: 0'), accuracy="exact",
   derivative=PIECEWISE_CONSTANT)


def _min_d(d, node, dargs):
    """The derivative of the smaller; at a tie, of ``b`` (max likewise), on both backends."""
    (a, b), (da, db) = node.args, dargs
    return d.select_lt(a, b, da, db)


op("min", "min(a: N, b: N) -> N", """The smaller of `a` and `b`, per component.""",
   numpy=lambda ev, a, b: np.minimum(a, b), glsl="min({a}, {b})", family=F,
   error=P.exact_result,
   derivative_doc=('`min(a, b)`, `max(a, b)`', 'the derivative of the one chosen', "a tie: `b`'s"),
   accuracy="exact",
   derivative=_min_d)
op("max", "max(a: N, b: N) -> N", """The larger of `a` and `b`, per component.""",
   numpy=lambda ev, a, b: np.maximum(a, b), glsl="max({a}, {b})", family=F,
   error=P.exact_result,
   derivative_doc=('`min(a, b)`, `max(a, b)`', 'the derivative of the one chosen', "a tie: `b`'s"),
   accuracy="exact",
   derivative=lambda d, node, dargs: d.select_lt(node.args[1], node.args[0], *dargs))


def _pow(ev, x, y):
    ax = np.abs(x)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        r = np.power(ax, y)
    is_int = y == np.floor(y)
    odd = is_int & (np.abs(np.fmod(y, 2)) == 1)
    r = np.where(x < 0, np.where(is_int, np.where(odd, -r, r), 0), r)
    return np.where(y == 0, 1, np.where(x == 0, 0, r))


def _pow_d(d, node, dargs):
    """y·pow(x, y − 1)·dx + xʸ·ln x·dy, the y term only where x > 0.  pow's own definitions carry
    over: at x = 0 it is dx for y = 1 and 0 otherwise (finite also for y < 1), for x < 0 the
    real power's slope where y is an integer and 0 where it is not."""
    (x, y), (dx, dy) = node.args, dargs
    t = node.type
    out = None
    if dx is not None:
        out = d.mul(d.mul(y, d.op("pow", (x, d.sub(y, d.const(1.0, t))), t)), dx)
    if dy is not None:
        along_y = d.mul(d.mul(node.id, d.op("log", (x,), t)), dy)
        out = d.add(out, d.select_lt(d.const(0.0, t), x, along_y, None))
    return out


op("pow", "pow(x: T, y: T) -> T",
   """`xʸ`. Defined everywhere GLSL's `pow` is not: `pow(x, 0) = 1`, `pow(0, y) = 0` for y ≠ 0
(also y < 0, so the result stays finite), and for `x < 0` the real power `(−1)ʸ·|x|ʸ` when `y` is
an integer, else 0 (as OSL's `safe_pow`).""",
   numpy=_pow, glsl="tg_pow({x}, {y})", helpers=("pow",), family=F,
   error=P.pow_error,
   derivative_doc=('`pow(x, y)`',
                   '`y·pow(x, y − 1)·dx + pow(x, y)·ln x·dy` (the `dy` term only for `x > 0`)',
                   '`x = 0`: `dx` for `y = 1`, else 0 (finite for `y < 1` too, as `pow(0, y)` is); `x < 0`:'
                   " the integer power's slope, 0 for non-integer `y` (where pow is 0)"),
   accuracy="transcendental",
   derivative=_pow_d)


def _sqrt_d(d, node, dargs):
    """dx / (2√x); 0 where x ≤ 0 (sqrt is 0 there, and the division by 0 gives 0)."""
    return d.div(dargs[0], d.mul(d.const(2.0, node.type), node.id))


op("sqrt", "sqrt(x: T) -> T", """Square root; `sqrt(x) = 0` for x < 0.""",
   numpy=lambda ev, x: np.sqrt(np.maximum(x, 0)), glsl="sqrt(max({x}, 0.0))", family=F,
   error=P.sqrt_error,
   derivative_doc=('`sqrt(x)`', '`dx/(2√x)`', '`x ≤ 0`: 0 (finite at 0)'),
   derivative=_sqrt_d)
op("exp", "exp(x: T) -> T", """`eˣ`; overflows to +inf past x ≈ 88.7 in float32, as IEEE says.""",
   numpy=lambda ev, x: np.exp(x), glsl="exp({x})", family=F,
   error=P.exp_error,
   derivative_doc=('`exp(x)`', '`exp(x)·dx`', ''), accuracy="transcendental",
   derivative=lambda d, node, dargs: d.mul(node.id, dargs[0]))


def _log_d(d, node, dargs):
    """dx / x; 0 below the clamp at FLT_MIN, where log is constant."""
    (x,), (dx,) = node.args, dargs
    return d.select_lt(x, d.const(FLT_MIN, node.type), None, d.div(dx, x))


op("log", "log(x: T) -> T",
   """Natural logarithm; for `x` below the smallest normal float (`1.1755e-38`, zero and negatives
included) it is `log(1.1755e-38) ≈ −87.34`, so the result stays finite.""",
   numpy=lambda ev, x: np.log(np.maximum(x, FLT_MIN)), glsl="log(max({x}, 1.17549435e-38))", family=F,
   error=P.log_error,
   derivative_doc=('`log(x)`', '`dx/x`', 'below 2⁻¹²⁶, where log is clamped: 0'),
   accuracy="transcendental",
   derivative=_log_d)
op("sin", "sin(x: T) -> T", """Sine (radians).""", numpy=lambda ev, x: np.sin(x), glsl="sin({x})", family=F,
   error=P.sin_cos_error,
   derivative_doc=('`sin(x)`', '`cos(x)·dx`', ''),
   accuracy="transcendental",
   derivative=lambda d, node, dargs: d.mul(d.op("cos", node.args, node.type), dargs[0]))
op("cos", "cos(x: T) -> T", """Cosine (radians).""", numpy=lambda ev, x: np.cos(x), glsl="cos({x})",
   family=F, error=P.sin_cos_error, derivative_doc=('`cos(x)`', '`−sin(x)·dx`', ''), accuracy="transcendental",
   derivative=lambda d, node, dargs: d.mul(d.neg(d.op("sin", node.args, node.type)), dargs[0]))


def _tan_d(d, node, dargs):
    """(1 + tan²x)·dx, from the result: no 1/cos² to divide by 0."""
    return d.mul(d.add(d.const(1.0, node.type), d.mul(node.id, node.id)), dargs[0])


op("tan", "tan(x: T) -> T", """Tangent (radians).""", numpy=lambda ev, x: np.tan(x), glsl="tan({x})",
   family=F,
   error=P.tan_error,
   derivative_doc=('`tan(x)`', '`(1 + tan²x)·dx` (from the result: no `1/cos²`)', ''), accuracy="transcendental",
   derivative=_tan_d)


def _atan2(ev, y, x):
    on_axis = y == 0
    return np.where(on_axis, np.where(x < 0, np.pi, 0), np.arctan2(y, np.where(on_axis, 1, x)))


def _atan2_d(d, node, dargs):
    """(x·dy − y·dx)/(x² + y²), with x and y scaled by m = max(|x|, |y|) first so that the squares
    neither overflow nor underflow; 0 at the origin (m = 0 makes it a division by 0)."""
    (y, x), (dy, dx) = node.args, dargs
    t = node.type
    m = d.op("max", (d.op("abs", (x,), t), d.op("abs", (y,), t)), t)
    xs, ys = d.div(x, m), d.div(y, m)
    return d.div(d.sub(d.mul(xs, dy), d.mul(ys, dx)), d.mul(m, d.add(d.mul(xs, xs), d.mul(ys, ys))))


op("atan2", "atan2(y: T, x: T) -> T",
   """Angle of the point (x, y) in (−π, π] (GLSL's two-argument `atan`). On the x axis (y = 0, either
sign of zero) it is π for x < 0 and 0 otherwise, so `atan2(0, 0) = 0` and the seam is one-sided.""",
   numpy=_atan2, glsl="tg_atan2({y}, {x})", helpers=("atan2",), family=F,
   error=P.atan2_error,
   derivative_doc=('`atan2(y, x)`',
                   '`(x·dy − y·dx)/(x² + y²)`, with `x`, `y` divided by `m = max(|x|, |y|)` first',
                   'the origin: 0; the seam (y = 0, x < 0) is a jump of the value only'),
   accuracy="transcendental",
   derivative=_atan2_d)


def _length(ev, v):
    if ev.arg_types[0].width == 1:
        return np.abs(v)
    m = np.max(np.abs(v), axis=-1)
    w = v / np.where(m == 0, 1, m)[..., None]
    return m * np.sqrt(np.sum(w * w, axis=-1))


def _length_glsl(g, node, args):
    t = g.arg_type(node, 0)
    return f"abs({args['v']})" if t.width == 1 else f"{g.helper('length', t)}({args['v']})"


def _length_d(d, node, dargs):
    """normalize(v)·dv (sign(v)·dv for a scalar): 0 at the zero vector, as normalize(0) is."""
    return _length_of(d, node.args[0], dargs[0])


def _length_of(d, v, dv):
    t = d.type(v)
    if t.width == 1:
        return d.mul(d.op("sign", (v,), t), dv)
    return d.dot(d.op("normalize", (v,), t), dv)


op("length", "length(v: T) -> float",
   """Euclidean length, computed as `m·|v/m|` with `m = max|vᵢ|` so that it neither overflows for
huge vectors nor underflows for tiny ones; `length(0) = 0`.""",
   numpy=_length, glsl=_length_glsl, family=F,
   error=P.length_error(0),
   derivative_doc=('`length(v)`, `distance(a, b)`',
                   '`normalize(v)·dv` (`sign(v)·dv` for a scalar), `v = a − b`',
                   '`v = 0`: 0'),
   derivative=_length_d)


def _distance(ev, a, b):
    ev_len = _length
    return ev_len(ev, a - b)


def _distance_glsl(g, node, args):
    t = g.arg_type(node, 0)
    d = f"({args['a']} - {args['b']})"
    return f"abs{d}" if t.width == 1 else f"{g.helper('length', t)}{d}"


def _distance_d(d, node, dargs):
    """length's rule at a − b."""
    (a, b), (da, db) = node.args, dargs
    return _length_of(d, d.sub(a, b), d.sub(da, db))


op("distance", "distance(a: T, b: T) -> float", """`length(a − b)`, with length's stable form.""",
   numpy=_distance, glsl=_distance_glsl, family=F,
   error=P.length_error(1),
   derivative_doc=('`length(v)`, `distance(a, b)`',
                   '`normalize(v)·dv` (`sign(v)·dv` for a scalar), `v = a − b`',
                   '`v = 0`: 0'),
   derivative=_distance_d)

op("dot", "dot(a: V, b: V) -> float", """Dot product `Σ aᵢbᵢ`.""",
   numpy=lambda ev, a, b: np.sum(a * b, axis=-1), glsl="dot({a}, {b})", family=F,
   error=P.dot_error,
   derivative_doc=('`dot`, `cross`', 'product rules', ''),
   derivative=lambda d, node, dargs: d.add(d.dot(dargs[0], node.args[1]), d.dot(node.args[0], dargs[1])))


def _cross(ev, a, b):
    a, b = np.broadcast_arrays(a, b)
    return np.stack([a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]], axis=-1)


def _cross_d(d, node, dargs):
    """da × b + a × db."""
    (a, b), (da, db) = node.args, dargs
    return d.add(None if da is None else d.op("cross", (da, b), node.type),
                 None if db is None else d.op("cross", (a, db), node.type))


op("cross", "cross(a: vec3, b: vec3) -> vec3", """Cross product `a × b`.""", numpy=_cross,
   glsl="cross({a}, {b})", family=F, error=P.cross_error, derivative_doc=('`dot`, `cross`', 'product rules', ''),
   derivative=_cross_d)


def normalize_vectors(ev, v):
    """v/|v| per vector, scaled by the largest component first; the zero vector stays zero."""
    m = np.max(np.abs(v), axis=-1)
    safe = np.where(m == 0, 1, m)[..., None]
    w = v / safe
    return np.where((m == 0)[..., None], 0, w / np.sqrt(np.sum(w * w, axis=-1))[..., None])


def _normalize_d(d, node, dargs):
    """(dv − n·(n·dv))/|v| with n the result; 0 at the zero vector (|v| = 0)."""
    n, dv = node.id, dargs[0]
    return d.div(d.sub(dv, d.mul(n, d.dot(n, dv))), d.op("length", node.args, FLOAT))


op("normalize", "normalize(v: V) -> V",
   """`v/|v|`, scaled by the largest component first (stable for huge and tiny vectors).
`normalize(0)` is the zero vector, where GLSL's is undefined.""",
   numpy=normalize_vectors, glsl="tg_normalize({v})", helpers=("normalize",), family=F,
   error=P.normalize_error,
   derivative_doc=('`normalize(v)`', '`(dv − n·(n·dv))/length(v)`, `n` the result', '`v = 0`: 0'),
   derivative=_normalize_d)


def _remap(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    x, in_lo, in_hi, out_lo, out_hi = args
    return b.add(out_lo, b.mul(b.div(b.sub(x, in_lo), b.sub(in_hi, in_lo)), b.sub(out_hi, out_lo)))


composite("remap", "remap(x: T, in_lo: T = 0.0, in_hi: T = 1.0, out_lo: T = 0.0, out_hi: T = 1.0) -> T",
          """Maps `[in_lo, in_hi]` linearly onto `[out_lo, out_hi]`:
`out_lo + (x − in_lo)/(in_hi − in_lo)·(out_hi − out_lo)`, not clamped. An empty input range maps
everything to `out_lo` (texgraph's division: x / 0 = 0).""",
          build=_remap, family=F)
