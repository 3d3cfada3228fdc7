"""How far GLSL may be from the interpreter, op by op: the error model of the cross-check.

Each primitive's entry names its rule (``error=`` on :func:`texgraph.ops.registry.op`); an op
without one is bounded by its accuracy class (texgraph/crosscheck.py).  A rule sees a
:class:`Site`: the op's arguments and result as the interpreter's float32 computed them, and the
float64 implementation at the same arguments, and returns the two implementations' disagreement
on those inputs (per pixel and component) and the pixels it flags.  The bounds come from the
GLSL and Vulkan precision tables and from a derivation per op; docs/crosscheck.md gives them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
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


# A rule: the two implementations' disagreement on the site's inputs, and the pixels it flags.
Rule = Callable[[Site], tuple[np.ndarray, np.ndarray | None]]


def relative(ulps: float) -> Rule:
    """A result whose two implementations together are off by at most ``ulps`` ulps of it."""
    def rule(s: Site):
        return ulps * EPS * np.abs(s.out), None
    return rule


def sum_error(s: Site):
    # ½ulp of the result per side; and GLSL may reassociate a sum without `precise` (Mesa turns
    # (a + c₁) + c₂ into a + (c₁ + c₂)), so a partial sum's rounding, up to ½ulp of the larger
    # operand per side, may be made in another place.
    a, b = s.args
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
        return (9 + n / 2 + extra) * EPS * np.abs(s.out), None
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
    return (14 + n / 2) * EPS * np.abs(s.out), None


def sin_cos_gl(x: np.ndarray) -> np.ndarray:
    """GLSL sin/cos error: Vulkan's 2⁻¹¹ inside [-π, π]; outside, the spec says nothing, and we
    assume one ulp of x for the argument reduction (x·(1/2π) and its fraction, as GPUs do)."""
    return SIN_COS_ABS + np.where(np.abs(x) > math.pi, EPS * np.abs(x), 0.0)


def sin_cos_error(s: Site):
    return sin_cos_gl(s.args[0]) + NUMPY_ULP * EPS * np.abs(s.out), None


def tan_error(s: Site):
    # GLSL: inherited from sin/cos with a 2.5-ulp division; near a pole (|cos| within the
    # sin/cos errors, or x within its Δ, of 0) the sign may flip: flagged, unbounded.
    x = s.args[0]
    e = sin_cos_gl(x)
    c = np.abs(np.cos(x))
    t = np.abs(s.out)
    pole = c <= 2 * e + s.deltas[0]  # cos moves by at most Δx when x does
    with np.errstate(all="ignore"):
        gl_err = np.where(pole, np.inf, e * (1 + t) / np.where(pole, 1.0, c) + 2.5 * EPS * t)
    return gl_err + NUMPY_ULP * EPS * t, any_component(pole, s.node.type)


def exp_error(s: Site):
    return (3 + 2 * np.abs(s.args[0]) + NUMPY_ULP) * EPS * np.abs(s.out), None


def log_error(s: Site):
    x = np.maximum(s.args[0], FLT_MIN)
    inside = (x >= 0.5) & (x <= 2.0)
    gl_err = np.where(inside, LOG_ABS, 3 * EPS * np.abs(s.out))
    return gl_err + NUMPY_ULP * EPS * np.abs(s.out), None


def pow_error(s: Site):
    # GLSL: inherited from exp2(y·log2|x|): log2's error (3 ulp, or 2⁻²¹ inside [0.5, 2]) times
    # |y|, ½ulp on the product z, then exp2's (3 + 2|z|) ulp and its slope ln 2 · out.
    x, y = np.broadcast_arrays(*s.args)
    ax = np.abs(x)
    with np.errstate(all="ignore"):
        lg = np.where(ax > 0, np.log2(np.where(ax > 0, ax, 1.0)), 0.0)
    e_lg = np.where((ax >= 0.5) & (ax <= 2.0), LOG_ABS, 3 * EPS * np.abs(lg))
    z = np.abs(y * lg)
    e_z = np.abs(y) * e_lg + 0.5 * EPS * z
    out = np.abs(s.out)
    return out * (math.log(2) * e_z + (3 + 2 * z + NUMPY_ULP) * EPS), None


def atan2_error(s: Site):
    return (ATAN_ULP + NUMPY_ULP) * EPS * np.abs(s.out), None


# ---- mapping ops (texgraph/ops/mapping.py; docs/mapping.md derives each bound)
def half_quotient(c: np.ndarray) -> np.ndarray:
    # ½(c + 1) with c a quotient: ½ + 2.5 ulp on c, ½ulp per side on c + 1, the halving exact.
    return EPS * (3 * np.abs(c) + np.abs(c + 1))


def cube_face_error(s: Site):
    st = half_quotient(2 * s.out[..., :2] - 1)
    return np.concatenate([st, np.zeros_like(s.out[..., 2:])], axis=-1), None  # the face: the same choice


def mul_error(s: Site):
    # ½ulp each side, + ½ulp where GLSL fuses it into an add (fma); none where the product of the
    # two float32 values is itself a float32 (a power-of-two scale, small integers): then every
    # correctly rounded multiply, and an fma, give it exactly.
    return np.where(s.exact == s.out, 0.0, 1.5 * EPS * np.abs(s.out)), None


def exact_result(s: Site):
    # The result is representable and both sides compute it exactly (GLSL and Vulkan require the
    # correct result for these), so only the arguments' own deviations move it.
    return np.zeros(()), None


def any_component(mask: np.ndarray, t: Type) -> np.ndarray:
    """Per-pixel flags from per-component ones of a value of type ``t``.  The component axis is
    the last one for vectors, whether the value varies per pixel ``(P, n)`` or is uniform ``(n,)``."""
    mask = np.asarray(mask)
    return mask.any(axis=-1) if t.width > 1 and mask.ndim >= 1 else mask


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
