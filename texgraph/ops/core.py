"""Core IR ops: constants, inputs, params, conversions, vector construction, swizzles, operators.

These are what the resolver lowers literals and operators to; most are not callable by name.
"""
from __future__ import annotations

import numpy as np

from ..inputs import DERIVATIVES, HELD, SEEDS
from . import precision as P
from .registry import PIECEWISE_CONSTANT, DerivativeError, op

F = "core"


def _const(ev, *, value):
    t = ev.node.type
    dt = {"f": ev.dtype, "i": np.int32, "b": np.bool_}[t.base]
    arr = np.array(value, dtype=dt)
    return arr[0] if t.width == 1 else arr


def _const_glsl(g, node, args):
    return g.literal(node.attr("value"), node.type)


op("const", "const() -> A", "A literal value.", numpy=_const, glsl=_const_glsl, family=F, hidden=True,
   accuracy="exact", derivative=PIECEWISE_CONSTANT)


def _input(ev, *, name):
    return ev.inputs[name]


def _input_d(d, node, dargs):
    """An input's derivative is its seed; a seed's own is zero (constant across a pixel)."""
    name = node.attr("name")
    if name in SEEDS or name in HELD or (name in DERIVATIVES and DERIVATIVES[name] is None):
        return None
    if name not in DERIVATIVES:
        raise DerivativeError(f"the input '{name}' has no derivative seeds")
    seed = DERIVATIVES[name][0 if d.direction == "x" else 1]
    return d.input(seed, SEEDS[seed][0])


op("input", "input() -> A", "A built-in per-pixel input (uv, position, ...).", numpy=_input,
   glsl=lambda g, node, args: g.input_name(node.attr("name")), family=F, hidden=True, accuracy="exact",
   pure=False, derivative=_input_d)


def _param(ev, *, name):
    return ev.params[name]


op("param", "param() -> A", "A `param`: a uniform in GLSL.", numpy=_param,
   glsl=lambda g, node, args: g.param_name(node.attr("name")), family=F, hidden=True, accuracy="exact",
   pure=False, derivative=PIECEWISE_CONSTANT)  # the same value at every pixel

op("to_float", "to_float(x: int) -> float", "Integer to float conversion.",
   numpy=lambda ev, x: x.astype(ev.dtype), glsl="float({x})", family=F, hidden=True, accuracy="exact",
   derivative=PIECEWISE_CONSTANT)  # ints change only in whole steps


def _splat(ev, x):
    w = ev.node.type.width
    return np.broadcast_to(np.asarray(x)[..., None], np.shape(x) + (w,))


op("splat", "splat(x: float) -> A", "A scalar repeated into every component of a vector.", numpy=_splat,
   glsl=lambda g, node, args: f"{node.type.glsl}({args['x']})", family=F,
   derivative_doc=('a scalar widened to a vector', 'the derivative widened', ''), hidden=True, accuracy="exact",
   derivative=lambda d, node, dargs: d.splat(dargs[0], node.type))


def _construct(ev, *parts):
    arrays = [np.asarray(p) for p in parts]
    widths = [t.width for t in ev.arg_types]
    lead = np.broadcast_shapes(*[a.shape[:-1] if w > 1 else a.shape for a, w in zip(arrays, widths)])
    cols = [np.broadcast_to(a[..., None] if w == 1 else a, lead + (w,)) for a, w in zip(arrays, widths)]
    return np.concatenate(cols, axis=-1).astype(ev.dtype, copy=False)


def _construct_d(d, node, dargs):
    parts = [d.dense(da, d.type(a)) for a, da in zip(node.args, dargs)]
    return d.op("construct", parts, node.type)


op("construct", "construct() -> A", "A vector built from scalars and shorter vectors, in order.",
   numpy=_construct, glsl=lambda g, node, args: f"{node.type.glsl}({', '.join(args['*'])})", family=F,
   derivative_doc=('vectors `(a, b, ...)`', 'the vector of the derivatives', ''),
   hidden=True, accuracy="exact", derivative=_construct_d)

_SWIZZLE = "xyzw"


def _swizzle(ev, v, *, index):
    return v[..., index[0]] if len(index) == 1 else v[..., list(index)]


op("swizzle", "swizzle(v: A) -> A", "Components of a vector by index (`.x`, `.xy`, `.rgb`, ...).",
   numpy=_swizzle, glsl=lambda g, node, args: f"{args['v']}.{''.join(_SWIZZLE[i] for i in node.attr('index'))}",
   family=F, derivative_doc=('swizzles', 'the same swizzle of the derivative', ''), hidden=True, accuracy="exact",
   derivative=lambda d, node, dargs: d.op("swizzle", dargs, node.type, index=node.attr("index")))


def _select(ev, c, a, b):
    c = np.asarray(c)
    if ev.node.type.width > 1:
        c = c[..., None]
    return np.where(c, a, b)


def _select_d(d, node, dargs):
    """The derivative of the side the condition picks (the condition's jumps contribute none)."""
    cond, a, b = node.args
    return d.op("select", (cond, d.dense(dargs[1], d.type(a)), d.dense(dargs[2], d.type(b))), node.type)


op("select", "select(cond: bool, a: A, b: A) -> A",
   "`if cond then a else b`: both sides are evaluated, the condition picks one per pixel.",
   numpy=_select, glsl="({cond} ? {a} : {b})", family=F,
   derivative_doc=('`if c then a else b`',
                   '`if c then da else db`',
                   "the condition's jumps: the side it picks"),
   hidden=True, accuracy="exact", derivative=_select_d)

# ---- arithmetic operators.  Division and % are defined at zero (see math.py: div, mod).
op("add", "add(a: N, b: N) -> N", "`a + b`.", numpy=lambda ev, a, b: a + b, glsl="({a} + {b})", family=F,
   error=P.sum_error,
   derivative_doc=('`a + b`', '`da + db`', ''),
   hidden=True, derivative=lambda d, node, dargs: d.add(*dargs))
op("sub", "sub(a: N, b: N) -> N", "`a - b`.", numpy=lambda ev, a, b: a - b, glsl="({a} - {b})", family=F,
   error=P.sum_error,
   derivative_doc=('`a − b`', '`da − db`', ''),
   hidden=True, derivative=lambda d, node, dargs: d.sub(*dargs))


def _mul_d(d, node, dargs):
    (a, b), (da, db) = node.args, dargs
    return d.add(d.mul(da, b), d.mul(a, db))


op("mul", "mul(a: N, b: N) -> N", "`a * b` (component-wise for vectors).", numpy=lambda ev, a, b: a * b,
   glsl="({a} * {b})", family=F,
   error=P.mul_error,
   derivative_doc=('`a * b`', '`da·b + a·db`', ''), hidden=True, derivative=_mul_d)
op("neg", "neg(a: N) -> N", "`-a`.", numpy=lambda ev, a: -a, glsl="(-{a})", family=F,
   derivative_doc=('`−a`', '`−da`', ''), hidden=True,
   accuracy="exact", derivative=lambda d, node, dargs: d.neg(dargs[0]))


def _div(ev, a, b):
    zero = b == 0
    return np.where(zero, 0, a / np.where(zero, 1, b))


def _div_d(d, node, dargs):
    """(da − q·db)/b with q = a/b the node itself: no b² to overflow, and 0 where b = 0 (as q is)."""
    (a, b), (da, db) = node.args, dargs
    return d.div(d.sub(da, d.mul(node.id, db)), b)


op("div", "div(a: T, b: T) -> T",
   "`a / b`, always in float. Division by zero is defined as 0 (as in OSL), on both backends.",
   numpy=_div, glsl="tg_div({a}, {b})", helpers=("div",), family=F,
   error=P.div_error,
   derivative_doc=('`a / b`', '`(da − q·db)/b`, `q = a/b`', '`b = 0`: 0, as `a/0` is (no `b²` to overflow)'),
   hidden=True, derivative=_div_d)

# ---- comparisons and logic: scalar only.
for _name, _sym, _fn in (("lt", "<", np.less), ("le", "<=", np.less_equal), ("gt", ">", np.greater),
                         ("ge", ">=", np.greater_equal), ("eq", "==", np.equal), ("ne", "!=", np.not_equal)):
    op(_name, f"{_name}(a: S, b: S) -> bool", f"`a {_sym} b`.", numpy=lambda ev, a, b, _f=_fn: _f(a, b),
       glsl=f"({{a}} {_sym} {{b}})", family=F,
       derivative_doc=("comparisons, `and`, `or`, `not`", "0", "at the jumps: 0"),
       hidden=True, accuracy="exact", derivative=PIECEWISE_CONSTANT),

# bools: piecewise constant (and never differentiated: only float nodes are).
op("and", "and(a: bool, b: bool) -> bool", "`a and b`.", numpy=lambda ev, a, b: np.logical_and(a, b),
   glsl="({a} && {b})", family=F,
   derivative_doc=('comparisons, `and`, `or`, `not`', '0', 'at the jumps: 0'),
   hidden=True, accuracy="exact", derivative=PIECEWISE_CONSTANT)
op("or", "or(a: bool, b: bool) -> bool", "`a or b`.", numpy=lambda ev, a, b: np.logical_or(a, b),
   glsl="({a} || {b})", family=F,
   derivative_doc=('comparisons, `and`, `or`, `not`', '0', 'at the jumps: 0'),
   hidden=True, accuracy="exact", derivative=PIECEWISE_CONSTANT)
op("not", "not(a: bool) -> bool", "`not a`.", numpy=lambda ev, a: np.logical_not(a), glsl="(!{a})",
   family=F,
   derivative_doc=('comparisons, `and`, `or`, `not`', '0', 'at the jumps: 0'),
   hidden=True, accuracy="exact", derivative=PIECEWISE_CONSTANT)
