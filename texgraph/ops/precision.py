"""How far GLSL may be from the interpreter, op by op: the error model of the cross-check.

Each primitive's entry names its rule (``error=`` on :func:`texgraph.ops.registry.op`); an op
without one is bounded by its accuracy class (texgraph/crosscheck.py).  A rule sees a
:class:`Site`: the op's arguments and result as the interpreter's float32 computed them, and the
float64 implementation at the same arguments, and returns the two implementations' disagreement
on those inputs (per pixel and component) and the pixels it flags.  The bounds come from the
GLSL and Vulkan precision tables and from a derivation per op; docs/crosscheck.md gives them.

The rules read their per-op constants (the error of GLSL's division, sine, exponential, ...) from
the site's :class:`Precision`: :data:`SPEC`, what any conforming implementation may do (the
default), or one measured on the renderer in use by the precision probe (texgraph/probe.py) times
a safety factor (``crosscheck --calibrated``).  One set of rules serves both.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Callable

import numpy as np

from ..inputs import BAKE_CONSTANTS, MESH_INPUTS
from ..ir import Node
from ..types import Type

EPS = 2.0**-23  # float32 epsilon: a k-ulp error in a result r is at most k·EPS·|r|
FLT_MIN = 2.0**-126  # the smallest normal float32: GLSL may flush results below it to zero
SIN_COS_ABS = 2.0**-11  # Vulkan: sin/cos absolute error inside [-pi, pi]
LOG_ABS = 2.0**-21  # GLSL/Vulkan: log absolute error inside [0.5, 2]
ATAN_ULP = 4096  # Vulkan: atan, atan2
NUMPY_ULP = 4  # numpy's float32 sin/cos/exp/log (SIMD) and libm tan/atan2/pow: at most 4 ulp


@dataclass(frozen=True)
class Precision:
    """The per-op constants of the error model: how far GLSL's built-ins may be from the exact
    result and how its compiler may reorder arithmetic.  :data:`SPEC` holds the specifications'
    worst case; :meth:`texgraph.probe.Profile.precision` builds one from measurements.  Errors of
    GLSL are given for GLSL alone; the rules add the interpreter's (``numpy_ulp``) themselves."""

    kind: str = "spec"  # "spec" | "calibrated"
    source: str = "GLSL 4.60 §4.7.1 and Vulkan's precision tables"
    safety: float = 1.0  # the factor the measured errors were multiplied by (1 for the spec)
    div_ulp: float = 2.5  # GLSL division, ulps of the quotient
    sqrt_ulp: float = 4.5  # GLSL sqrt (1/inversesqrt), ulps
    correctly_rounded: frozenset = frozenset()  # ops GLSL was measured to round correctly
    sin_cos_abs: float = SIN_COS_ABS  # absolute, inside [-π, π]
    sin_cos_reduction: float = 1.0  # outside [-π, π]: this many ε·|x| more (argument reduction)
    tan_ulp: float = 2.5  # tan beyond what sin/cos carry into it: the division
    exp_ulp: float = 3.0  # exp, exp2: (exp_ulp + exp_slope·|x|) ulps
    exp_slope: float = 2.0
    log_abs: float = LOG_ABS  # log, log2: absolute inside [0.5, 2]
    log_ulp: float = 3.0  # log, log2: ulps outside [0.5, 2]
    pow_ulp: float = 0.0  # pow measured beyond exp2(y·log2 x)'s inheritance
    atan_ulp: float = ATAN_ULP  # atan, atan2
    numpy_ulp: float = NUMPY_ULP  # the interpreter's float32 built-ins
    input_ulp: float = 3.0  # uv = gl_FragCoord.xy / resolution and the seeds 1 / resolution
    # Noise ops measured by the probe (NOISE_MEASURED): their GLSL's largest difference from the
    # interpreter over the interpreter's own rounding; None (the spec): each side is allowed that.
    noise_ratio: float | None = None
    # The compiler (measured, or allowed by the spec): fused multiply-adds, reassociated sums and
    # products, factored sums of products.  Where none may happen and + − × are correctly rounded,
    # both sides compute the same float32 operations on the same inputs and agree exactly.
    contracts: bool = True
    reassociates: bool = True
    factors: bool = True
    exact_arith: bool = False  # + − × measured correctly rounded: charge only where code may move
    profile: str | None = None  # the profile file, for reports

    @property
    def div_total(self) -> float:
        """Division, both sides: ½ulp (numpy) + GLSL's; 0 where GLSL was measured correctly rounded."""
        return 0.0 if "div" in self.correctly_rounded else 0.5 + self.div_ulp

    @property
    def sqrt_total(self) -> float:
        return 0.0 if "sqrt" in self.correctly_rounded else 0.5 + self.sqrt_ulp

    def describe(self) -> str:
        """One line for reports: which bound, and from what."""
        if self.kind == "spec":
            return "specification bound (" + self.source + ")"
        return f"calibrated bound ({self.source}, measured error × {self.safety:g})"

    def to_json(self) -> dict:
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["correctly_rounded"] = sorted(self.correctly_rounded)
        return out


SPEC = Precision()
NOISE_MEASURED = frozenset({"perlin", "value_noise", "turbulence", "fbm"})  # texgraph/probe.py's NOISE_PROBES


@dataclass
class Site:
    """One node as a rule sees it: arguments and result are the interpreter's float32 values
    (as float64 arrays), ``exact`` the op's float64 implementation at those same arguments."""

    node: Node
    args: list[np.ndarray]
    arg_types: list[Type]
    out: np.ndarray
    exact: np.ndarray
    deltas: list[np.ndarray]  # how far each argument may differ between the backends
    precision: Precision = SPEC  # the per-op constants the rules read
    # The ops that compute each argument and that use the result, seen through moves (swizzle,
    # splat, construct, neg): where the compiler could fuse or reorder this op with them.
    producers: tuple[frozenset, ...] = ()
    consumers: frozenset = field(default_factory=frozenset)


# A rule: the two implementations' disagreement on the site's inputs, and the pixels it flags.
Rule = Callable[[Site], tuple[np.ndarray, np.ndarray | None]]


def relative(ulps: float) -> Rule:
    """A result whose two implementations together are off by at most ``ulps`` ulps of it."""
    def rule(s: Site):
        return ulps * EPS * np.abs(s.out), None
    return rule


def moved_rounding(s: Site, own: np.ndarray) -> np.ndarray:
    """``own``, a rule's bound on identical inputs, where it allows no difference at all (one
    correctly rounded operation in the same place on both sides) raised to an ulp of the result,
    2 EPS·|out|, where an argument may differ between the backends (its Δ > 0): two correctly
    rounded results of different exact values may be neighbouring floats, however close the
    values (p + (s·h)·n with h an ulp apart rounds to either of two floats)."""
    moved = np.zeros((), dtype=bool)  # per pixel: any component of any argument
    for d, t in zip(s.deltas, s.arg_types):
        d = np.asarray(d) > 0
        moved = moved | (d.any(axis=-1) if t.width > 1 and d.ndim >= 1 else d)
    if s.node.type.width > 1 and moved.ndim >= 1:
        moved = moved[..., None]
    # Each side within ½ulp ≤ EPS·|out| of its own exact value, and the interpreter's exactly on
    # it where its result is exact: 2 EPS·|out|, or EPS·|out| there.
    ulps = np.where(np.asarray(s.exact) == s.out, 1.0, 2.0)
    return np.where(moved & (np.asarray(own) == 0), ulps * EPS * np.abs(s.out), own)


def div_error(s: Site):
    """Division: ½ulp (numpy) + GLSL's 2.5 ulp (or the measured error; none where measured
    correctly rounded: the same quotient on both sides of the same operands)."""
    return moved_rounding(s, s.precision.div_total * EPS * np.abs(s.out)), None


def sqrt_error(s: Site):
    """sqrt: ½ulp (numpy) + GLSL's 4.5 ulp (1/inversesqrt), or the measured error."""
    return moved_rounding(s, s.precision.sqrt_total * EPS * np.abs(s.out)), None


SUMS = frozenset({"add", "sub"})


def _fed_by(s: Site, ops: frozenset | set) -> bool:
    return any(p & ops for p in s.producers)


def sum_may_move(s: Site) -> bool:
    """Whether the compiler, as measured (or as the spec allows), may compute this sum otherwise
    than as one correctly rounded addition of its two operands: reassociate it with a sum that
    feeds it, fuse a product that feeds it, or factor two products."""
    P = s.precision
    if not P.exact_arith:
        return True
    muls = sum(1 for p in s.producers if "mul" in p)
    return ((P.reassociates and _fed_by(s, SUMS)) or (P.contracts and muls > 0)
            or (P.factors and muls == 2))


def sum_error(s: Site):
    # ½ulp of the result per side; and GLSL may reassociate a sum without `precise` (Mesa turns
    # (a + c₁) + c₂ into a + (c₁ + c₂)), so a partial sum's rounding, up to ½ulp of the larger
    # operand per side, may be made in another place.  Calibrated, on a renderer measured to round
    # + − × correctly: nothing where no reordering is possible (both sides give the same bits).
    a, b = s.args
    if not sum_may_move(s):
        return moved_rounding(s, np.zeros(())), None
    return EPS * (np.abs(s.out) + np.maximum(np.abs(a), np.abs(b))), None


def mix_error(s: Site):
    # numpy a(1-t) + bt: ½ulp on (1-t), a(1-t), bt and the sum; GLSL may use either that (the
    # spec's formula) or a + t(b-a) (a common lowering): ½ulp on (b-a), t(b-a) and the sum.
    a, b, t = s.args
    return EPS * (2 * np.abs(a * (1 - t)) + np.abs(b * t) + np.abs(t * (b - a)) + np.abs(s.out)), None


def smoothstep_error(s: Site):
    # t = clamp((x-e0)/(e1-e0)) has relative error 1.5 EPS (numpy) or 3.5 EPS (GLSL's 2.5-ulp
    # division); h = t²(3-2t) amplifies it by at most 6t²(1-t) ≤ 8/9 and adds 1.5 EPS of rounding.
    return np.full_like(s.out, 8 * EPS), None


def mod_error(s: Site):
    # x - y·floor(x/y): the quotient is rounded to 0.5 (numpy) or 2.5 (GLSL) ulp; within 3 ulp
    # of an integer the two floors may differ and the results by |y| (flagged); so may they for a
    # quotient below float32's smallest normal, which GLSL may flush to zero (floor(-2⁻¹²⁷) is −1,
    # floor(-0) is 0).  Otherwise ½ulp
    # on y·k (which GLSL may fuse) and on the difference, per side.
    x, y = s.args
    with np.errstate(all="ignore"):
        q = np.where(y == 0, 0.0, x / np.where(y == 0, 1.0, y))
    k = np.floor(q)
    near = ((np.abs(q - np.round(q)) <= 3 * EPS * np.abs(q)) | (np.abs(q) < FLT_MIN)) & (q != 0)
    r = np.where(near, np.abs(y), EPS * (np.abs(y * k) + np.abs(s.out)))
    return r, any_component(near, s.node.type)


def length_error(extra: float) -> Rule:
    def rule(s: Site):
        n = s.arg_types[0].width
        if n == 1:
            return extra * EPS * np.abs(s.out), None
        # tg_length: m·|v/m|: the division (0.5 | 2.5 ulp), squaring and n-1 sums, sqrt
        # (0.5 | 4.5 ulp: GLSL's 1/inversesqrt) and the product by m: (9 + n/2) ulp both sides.
        P = s.precision
        return (P.div_total + P.sqrt_total + 1 + n / 2 + extra) * EPS * np.abs(s.out), None
    return rule


def dot_error(s: Site):
    # n products and n-1 sums, ½ulp each per side, all bounded by Σ|aᵢbᵢ| (cancellation).
    a, b = np.broadcast_arrays(*s.args)
    n = s.arg_types[0].width
    return n * EPS * np.sum(np.abs(a * b), axis=-1), None


def cross_error(s: Site):
    # each component aⱼbₖ - aₖbⱼ: two products and a difference, ½ulp each per side.
    a, b = np.broadcast_arrays(*s.args)
    j, k = [1, 2, 0], [2, 0, 1]
    return 2 * EPS * (np.abs(a[..., j] * b[..., k]) + np.abs(a[..., k] * b[..., j])), None


def normalize_error(s: Site):
    # w = v/m, |w| as in length, w/|w|: (14 + n/2) ulp of each component, both sides.
    n = s.arg_types[0].width
    P = s.precision
    return (2 * P.div_total + P.sqrt_total + 3 + n / 2) * EPS * np.abs(s.out), None


def sin_cos_gl(x: np.ndarray, P: Precision = SPEC) -> np.ndarray:
    """GLSL sin/cos error: Vulkan's 2⁻¹¹ inside [-π, π]; outside, the spec says nothing, and we
    assume one ulp of x for the argument reduction (x·(1/2π) and its fraction, as GPUs do)."""
    return P.sin_cos_abs + np.where(np.abs(x) > math.pi, P.sin_cos_reduction * EPS * np.abs(x), 0.0)


def sin_cos_error(s: Site):
    return sin_cos_gl(s.args[0], s.precision) + s.precision.numpy_ulp * EPS * np.abs(s.out), None


def tan_error(s: Site):
    # GLSL: inherited from sin/cos with a 2.5-ulp division; near a pole (|cos| within the
    # sin/cos errors, or x within its Δ, of 0) the sign may flip: flagged, unbounded.
    P = s.precision
    x = s.args[0]
    e = sin_cos_gl(x, P)
    c = np.abs(np.cos(x))
    t = np.abs(s.out)
    pole = c <= 2 * e + s.deltas[0]  # cos moves by at most Δx when x does
    with np.errstate(all="ignore"):
        gl_err = np.where(pole, np.inf, e * (1 + t) / np.where(pole, 1.0, c) + P.tan_ulp * EPS * t)
    return gl_err + P.numpy_ulp * EPS * t, any_component(pole, s.node.type)


def exp_error(s: Site):
    P = s.precision
    return (P.exp_ulp + P.exp_slope * np.abs(s.args[0]) + P.numpy_ulp) * EPS * np.abs(s.out), None


def log_error(s: Site):
    P = s.precision
    x = np.maximum(s.args[0], FLT_MIN)
    inside = (x >= 0.5) & (x <= 2.0)
    gl_err = np.where(inside, P.log_abs, P.log_ulp * EPS * np.abs(s.out))
    return gl_err + P.numpy_ulp * EPS * np.abs(s.out), None


def pow_error(s: Site):
    # GLSL: inherited from exp2(y·log2|x|): log2's error (3 ulp, or 2⁻²¹ inside [0.5, 2]) times
    # |y|, ½ulp on the product z, then exp2's (3 + 2|z|) ulp and its slope ln 2 · out.
    P = s.precision
    x, y = np.broadcast_arrays(*s.args)
    ax = np.abs(x)
    with np.errstate(all="ignore"):
        lg = np.where(ax > 0, np.log2(np.where(ax > 0, ax, 1.0)), 0.0)
    e_lg = np.where((ax >= 0.5) & (ax <= 2.0), P.log_abs, P.log_ulp * EPS * np.abs(lg))
    z = np.abs(y * lg)
    e_z = np.abs(y) * e_lg + 0.5 * EPS * z
    out = np.abs(s.out)
    return out * (math.log(2) * e_z + (P.exp_ulp + P.exp_slope * z + P.pow_ulp + P.numpy_ulp) * EPS), None


def atan2_error(s: Site):
    return (s.precision.atan_ulp + s.precision.numpy_ulp) * EPS * np.abs(s.out), None


# ---- mapping ops (texgraph/ops/mapping.py; docs/mapping.md derives each bound)
def half_quotient(c: np.ndarray, P: Precision = SPEC) -> np.ndarray:
    # ½(c + 1) with c a quotient: ½ + 2.5 ulp on c, ½ulp per side on c + 1, the halving exact.
    return EPS * (P.div_total * np.abs(c) + np.abs(c + 1))


def cube_face_error(s: Site):
    st = half_quotient(2 * s.out[..., :2] - 1, s.precision)
    return np.concatenate([st, np.zeros_like(s.out[..., 2:])], axis=-1), None  # the face: the same choice


def mul_may_move(s: Site) -> bool:
    """Whether the compiler may compute this product otherwise than as one correctly rounded
    multiplication: reassociate it with a product that feeds it, or fuse it into a sum it feeds."""
    P = s.precision
    if not P.exact_arith:
        return True
    return (P.reassociates and _fed_by(s, {"mul", "div"})) or (P.contracts and bool(s.consumers & SUMS))


def mul_error(s: Site):
    # ½ulp each side, + ½ulp where GLSL fuses it into an add (fma); none where the product of the
    # two float32 values is itself a float32 (a power-of-two scale, small integers): then every
    # correctly rounded multiply, and an fma, give it exactly.  Calibrated, none either where no
    # fusion or reordering is possible on a renderer measured to round × correctly.
    if not mul_may_move(s):
        own = moved_rounding(s, np.zeros(()))
    else:
        # Reassociated, (x·a)·b is computed as x·(a·b) (Mesa folds constant factors together):
        # another product, so that the written one being exact says nothing of it.
        exact = (s.exact == s.out) & ~(s.precision.reassociates and _fed_by(s, {"mul", "div"}))
        own = moved_rounding(s, np.where(exact, 0.0, 1.5 * EPS * np.abs(s.out)))
    # A scale by a power of two is exact whatever the other factor, on either side and in any
    # order: nothing to round, even where that factor differs between the backends.
    scaled = (_power_of_two(s.args[0]) | _power_of_two(s.args[1])) & (s.exact == s.out)
    return np.where(scaled, 0.0, own), None


def _power_of_two(x: np.ndarray) -> np.ndarray:
    """Where ``x`` is ±2^k (a scale that every float32 product takes exactly, short of the range's ends)."""
    m, _ = np.frexp(np.asarray(x, dtype=np.float64))
    return np.abs(m) == 0.5


def exact_result(s: Site):
    # The result is representable and both sides compute it exactly (GLSL and Vulkan require the
    # correct result for these), so only the arguments' own deviations move it.
    return np.zeros(()), None


def any_component(mask: np.ndarray, t: Type) -> np.ndarray:
    """Per-pixel flags from per-component ones of a value of type ``t``.  The component axis is
    the last one for vectors, whether the value varies per pixel ``(P, n)`` or is uniform ``(n,)``."""
    mask = np.asarray(mask)
    return mask.any(axis=-1) if t.width > 1 and mask.ndim >= 1 else mask


def input_ulps(name: str, P: Precision = SPEC) -> float:
    """How many ulps of its value the built-in input ``name`` may differ by (KeyError: no model)."""
    ulps = INPUT_ERROR[name]
    return P.input_ulp if ulps == 3.0 else ulps


# Built-in inputs: what GLSL's main computes them with (uv = gl_FragCoord.xy / resolution, and
# the derivative seeds 1 / resolution: a 2.5-ulp division, against the interpreter's correctly
# rounded one).
INPUT_ERROR: dict[str, float] = {"uv": 3.0, "position": 3.0, "uv_dx": 3.0, "uv_dy": 3.0,
                                 "position_dx": 3.0, "position_dy": 3.0, "aspect": 3.0,
                                 "world_position": 3.0, "eye_position": 3.0,
                                 # literals in main(): the same float32 value on both sides
                                 **{name: 0.0 for name in BAKE_CONSTANTS},
                                 # the mesh pass's records reach both backends as the same float32
                                 # texels (texelFetch of an RGBA32F texture is exact)
                                 **{name: 0.0 for name in MESH_INPUTS}}


# ---- noise ops (texgraph/ops/noise.py)
U24 = 2.0**-24  # the unit roundoff of float32


def gradient_noise_error(s: Site):
    # gradient_noise is perlin's arithmetic on a hashed lattice: the cell ⌊p⌋, the fraction
    # p − ⌊p⌋ and the pcg3d hash are exact on both sides (the same corners, offsets and gradient
    # bits), so only the float arithmetic differs.  Its first-order bound is perlin's: the fade
    # s = f³(f(6f − 15) + 10) within 43u, times the spread of the corner terms (≤ 4), at each of the
    # three lerp levels, plus the lerps' own rounding: 550u per side, whatever a compiler fuses or
    # reorders (each form is the same operations rounded in other places, within the same
    # magnitudes).  Measured: 27u.  On a lattice plane of z both sides skip the upper corners where
    # their fade is 0; where one side's fade is a flushed denormal and the other's is not, the
    # values differ by 4·s < 2⁻¹²⁰.
    return np.full(np.shape(s.out), 2 * 550 * U24), None


def gradient_noise_gradient_error(s: Site):
    # ∇gradient_noise, component by component, per side (u = 2⁻²⁴): the corners' directions are
    # exact (components in {−1, 0, 1}) and their terms within 2u.  Each lerp level adds the fade's
    # error (43u) times the spread of what it blends (≤ 2 on the first level, ≤ 2·8.5 after the
    # slope terms, |∂n/∂xᵢ| ≤ 1.875·4 + 1), ≤ 731u a level, and the slope term of its own axis,
    # s′·Δn with s′ = 30f²(f − 1)² ≤ 1.875 within 5u relative and Δn ≤ 4 within twice the values'
    # error (≤ 180u after one level, 360u after two): ≤ 1.875·724u + 4·9.4u ≈ 1400u.  Over three
    # levels 3·731u + 1400u + the sums' rounding is under 4000u per side.  Measured: 91u.
    return np.full(np.shape(s.out), 2 * 4000 * U24), None
