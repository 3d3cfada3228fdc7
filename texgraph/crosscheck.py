"""The cross-check: every output rendered by the numpy interpreter (float32) and by the GL runner,
compared pixel by pixel against a tolerance derived from the graph, with a pass/fail verdict.

The tolerance is a per-pixel bound on how far two conforming float32 implementations of the graph
may disagree (docs/crosscheck.md gives the model and its reasons).  It is propagated through the
graph in the interpreter's own tiles:

    Δ(node) = Σ over arguments of how far the op moves when that argument moves by its Δ
              + what the op's two implementations may disagree by on the same inputs.

The first term is measured, not assumed: the op's float64 implementation is evaluated at the
interpreter's float32 arguments shifted by ±Δ, one component at a time.  The second comes from the
op's rule (the GLSL/Vulkan precision tables for built-ins, a derivation for each math op) or, for
ops without one, from its accuracy class.  A pixel whose arguments lie within Δ of a jump (floor,
step, a comparison, a select) is *flagged*: there the two backends may legitimately round to
opposite sides.  A check passes when every unflagged pixel is within its tolerance and at most
:data:`ALLOWED_FRACTION` of all pixels exceed theirs.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Callable

import click
import numpy as np

from .backends import interp
from .backends.registry import BACKENDS
from .commandline import EXIT_OK, diagnosing, emit, parse_size, set_option, size_option
from .inputs import BAKE_CONSTANTS, MESH_INPUTS
from .io import images
from .ir import Graph, Node
from .ops.image import COORD_WIDTH, sampler as node_sampler
from .ops.registry import get
from .params import overrides, parse_assignments
from .pipeline import compile_file
from .scene import render as scene_render
from .textures import cube, hardware
from .types import VEC3, Type

EXIT_FAIL = 3
# The backends compared: the interpreter, the definition, and the GLSL on GL.  The error model
# below is that of GLSL (its specifications' precision) against the interpreter's float32.
REFERENCE, CHECKED = BACKENDS["cpu"], BACKENDS["gl"]

EPS = 2.0**-23  # float32 epsilon: a k-ulp error in a result r is at most k·EPS·|r|
SMALLEST_NORMAL = 2.0**-126  # float32: GLSL may flush anything smaller to zero
FLT_MIN = 2.0**-126  # the smallest normal float32: GLSL may flush results below it to zero
SIN_COS_ABS = 2.0**-11  # Vulkan: sin/cos absolute error inside [-pi, pi]
LOG_ABS = 2.0**-21  # GLSL/Vulkan: log absolute error inside [0.5, 2]
ATAN_ULP = 4096  # Vulkan: atan, atan2
NUMPY_ULP = 4  # numpy's float32 sin/cos/exp/log (SIMD) and libm tan/atan2/pow: at most 4 ulp
OWN_PERTURBATION = 2.0  # ops without a rule: inputs perturbed by this many EPS (backward error)
LINEARITY = 1 / 8  # how far from proportional a response may be before the pixel is flagged
ALLOWED_FRACTION = 0.02  # OSL's testsuite: up to 2% of pixels may exceed (here: flagged ones only)
ANALYSIS_TILE = 128 * 128


# =============================================================================== error model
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


def _rel(ulps: float) -> Rule:
    """A result whose two implementations together are off by at most ``ulps`` ulps of it."""
    def rule(s: Site):
        return ulps * EPS * np.abs(s.out), None
    return rule


def _sum(s: Site):
    # ½ulp of the result per side; and GLSL may reassociate a sum without `precise` (Mesa turns
    # (a + c₁) + c₂ into a + (c₁ + c₂)), so a partial sum's rounding, up to ½ulp of the larger
    # operand per side, may be made in another place.
    a, b = s.args
    return EPS * (np.abs(s.out) + np.maximum(np.abs(a), np.abs(b))), None


def _mix(s: Site):
    # numpy a(1-t) + bt: ½ulp on (1-t), a(1-t), bt and the sum; GLSL may use either that (the
    # spec's formula) or a + t(b-a) (a common lowering): ½ulp on (b-a), t(b-a) and the sum.
    a, b, t = s.args
    return EPS * (2 * np.abs(a * (1 - t)) + np.abs(b * t) + np.abs(t * (b - a)) + np.abs(s.out)), None


def _smoothstep(s: Site):
    # t = clamp((x-e0)/(e1-e0)) has relative error 1.5 EPS (numpy) or 3.5 EPS (GLSL's 2.5-ulp
    # division); h = t²(3-2t) amplifies it by at most 6t²(1-t) ≤ 8/9 and adds 1.5 EPS of rounding.
    return np.full_like(s.out, 8 * EPS), None


def _mod(s: Site):
    # x - y·floor(x/y): the quotient is rounded to 0.5 (numpy) or 2.5 (GLSL) ulp; within 3 ulp
    # of an integer the two floors may differ and the results by |y| (flagged); so may they for a
    # quotient below float32's smallest normal, which GLSL may flush to zero (floor(-2⁻¹²⁷) is −1,
    # floor(-0) is 0).  Otherwise ½ulp
    # on y·k (which GLSL may fuse) and on the difference, per side.
    x, y = s.args
    with np.errstate(all="ignore"):
        q = np.where(y == 0, 0.0, x / np.where(y == 0, 1.0, y))
    k = np.floor(q)
    near = ((np.abs(q - np.round(q)) <= 3 * EPS * np.abs(q)) | (np.abs(q) < SMALLEST_NORMAL)) & (q != 0)
    r = np.where(near, np.abs(y), EPS * (np.abs(y * k) + np.abs(s.out)))
    return r, _any_component(near, s.node.type)


def _length_rule(extra: float) -> Rule:
    def rule(s: Site):
        n = s.arg_types[0].width
        if n == 1:
            return extra * EPS * np.abs(s.out), None
        # tg_length: m·|v/m|: the division (0.5 | 2.5 ulp), squaring and n-1 sums, sqrt
        # (0.5 | 4.5 ulp: GLSL's 1/inversesqrt) and the product by m: (9 + n/2) ulp both sides.
        return (9 + n / 2 + extra) * EPS * np.abs(s.out), None
    return rule


def _dot(s: Site):
    # n products and n-1 sums, ½ulp each per side, all bounded by Σ|aᵢbᵢ| (cancellation).
    a, b = np.broadcast_arrays(*s.args)
    n = s.arg_types[0].width
    return n * EPS * np.sum(np.abs(a * b), axis=-1), None


def _cross(s: Site):
    # each component aⱼbₖ - aₖbⱼ: two products and a difference, ½ulp each per side.
    a, b = np.broadcast_arrays(*s.args)
    j, k = [1, 2, 0], [2, 0, 1]
    return 2 * EPS * (np.abs(a[..., j] * b[..., k]) + np.abs(a[..., k] * b[..., j])), None


def _normalize(s: Site):
    # w = v/m, |w| as in length, w/|w|: (14 + n/2) ulp of each component, both sides.
    n = s.arg_types[0].width
    return (14 + n / 2) * EPS * np.abs(s.out), None


def _sin_cos_gl(x: np.ndarray) -> np.ndarray:
    """GLSL sin/cos error: Vulkan's 2⁻¹¹ inside [-π, π]; outside, the spec says nothing, and we
    assume one ulp of x for the argument reduction (x·(1/2π) and its fraction, as GPUs do)."""
    return SIN_COS_ABS + np.where(np.abs(x) > math.pi, EPS * np.abs(x), 0.0)


def _sin_cos(s: Site):
    return _sin_cos_gl(s.args[0]) + NUMPY_ULP * EPS * np.abs(s.out), None


def _tan(s: Site):
    # GLSL: inherited from sin/cos with a 2.5-ulp division; near a pole (|cos| within the
    # sin/cos errors, or x within its Δ, of 0) the sign may flip: flagged, unbounded.
    x = s.args[0]
    e = _sin_cos_gl(x)
    c = np.abs(np.cos(x))
    t = np.abs(s.out)
    pole = c <= 2 * e + s.deltas[0]  # cos moves by at most Δx when x does
    with np.errstate(all="ignore"):
        gl_err = np.where(pole, np.inf, e * (1 + t) / np.where(pole, 1.0, c) + 2.5 * EPS * t)
    return gl_err + NUMPY_ULP * EPS * t, _any_component(pole, s.node.type)


def _exp(s: Site):
    return (3 + 2 * np.abs(s.args[0]) + NUMPY_ULP) * EPS * np.abs(s.out), None


def _log(s: Site):
    x = np.maximum(s.args[0], FLT_MIN)
    inside = (x >= 0.5) & (x <= 2.0)
    gl_err = np.where(inside, LOG_ABS, 3 * EPS * np.abs(s.out))
    return gl_err + NUMPY_ULP * EPS * np.abs(s.out), None


def _pow(s: Site):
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


def _atan2(s: Site):
    return (ATAN_ULP + NUMPY_ULP) * EPS * np.abs(s.out), None


# ---- mapping ops (texgraph/ops/mapping.py; docs/mapping.md derives each bound)
def _half_quotient(c: np.ndarray) -> np.ndarray:
    # ½(c + 1) with c a quotient: ½ + 2.5 ulp on c, ½ulp per side on c + 1, the halving exact.
    return EPS * (3 * np.abs(c) + np.abs(c + 1))


def _cube_face(s: Site):
    st = _half_quotient(2 * s.out[..., :2] - 1)
    return np.concatenate([st, np.zeros_like(s.out[..., 2:])], axis=-1), None  # the face: the same choice


def _reflection(s: Site):
    # n̂ (normalize: 15.5 ulp per component, both sides), k = 2n̂·v (dot: 3ε Σ|n̂ᵢvᵢ| per side and
    # n̂'s error), k·n̂ᵢ (fused or not) and − v: ε(73|n̂ᵢ|Σ|n̂ⱼvⱼ| + |rᵢ| + |vᵢ|).
    v, n = np.broadcast_arrays(*s.args)
    m = np.max(np.abs(n), axis=-1, keepdims=True)
    w = n / np.where(m == 0, 1.0, m)
    length = np.sqrt(np.sum(w * w, axis=-1, keepdims=True))
    unit = np.where(m == 0, 0.0, w / np.where(length == 0, 1.0, length))
    terms = np.sum(np.abs(unit * v), axis=-1, keepdims=True)
    return EPS * (73 * np.abs(unit) * terms + np.abs(s.out) + np.abs(v)), None


def _triplanar_weights(s: Site):
    # Blended: the deficit (sub, division: 4ε), its ratio to the blend (3ε more, ≤ 1 where it
    # counts), 1 − that (ε), h's slope 1.5 and own rounding (6ε): 18ε per raw weight; their sum
    # 60ε; the normalising division (≥ 1): 18ε + w·60ε + 3ε ≤ 81ε.  Hard: exactly 0 or 1.
    blend = np.asarray(s.args[1])
    soft = (np.minimum(blend, 1) > 0)[..., None]
    return np.where(soft, 81 * EPS, EPS * np.abs(s.out)), None


# Texture sampling (docs/textures.md, "Agreement, measured"): the explicit GLSL path takes the
# interpreter's taps with its weight formulas in its order, so the two differ only where a weight
# goes through a built-in GLSL may round differently: cos (the "sharp" weights, one per axis) and
# log2 (the blend between two levels of trilinear selection).  A weight off by e moves the result
# by at most e·R, R the texels' and border's range; sums of taps round by 8u·M per tap (u = 2^-24,
# M the largest magnitude), once per anisotropic tap.  Nearest-level selection compares squared
# footprints with powers of two (no log2), so it adds nothing.
TEX_COS_ABS = 7.5e-8 + NUMPY_ULP * EPS  # llvmpipe's cos within 7.5e-8 of float64; numpy's float32 4 ulp
TEX_LOG2_ABS = 1.1e-6 + NUMPY_ULP * EPS * 32  # llvmpipe's log2 within 1.1e-6; numpy 4 ulp of λ ≤ 32


# Cube maps (docs/textures.md, "Cube maps"): on top of the above, the face coordinates and the
# footprint come from divisions, 2.5 ulp in GLSL against numpy's ½: s = ½(sc/m + 1) may differ by
# 2ε, a tap position by 3ε·n texels (n the face size), which moves the result by at most
# K·3ε·n·R per axis, K = ½ Σ|∂w/∂s| of the filter's weights (bilinear 1, sharp π/2, bicubic
# Catmull-Rom 1.875, smooth 0.58).  Where an exact comparison decides on a value so computed (the
# texel of nearest interpolation, the level of nearest-level selection, the anisotropic count and
# the major axis), a pixel within CUBE_WINDOW of the edge is flagged.
CUBE_WEIGHT_SLOPE = {"nearest": 0.0, "bilinear": 1.0, "sharp": math.pi / 2, "bicubic": 1.875, "smooth": 0.58}
CUBE_WINDOW = 16 * EPS  # relative: the squared footprints' rounding (quotient, products, sums)


def _sample_cube(s: Site, tex) -> tuple[np.ndarray, np.ndarray]:
    node = s.node
    smp = node_sampler(node)
    texels = np.concatenate([lv.reshape(-1) for lv in _levels_read(tex, node)])
    r, m = float(np.ptp(texels)), float(np.max(np.abs(texels)))
    n = tex.size(0)[0]
    own = 8 * 2.0**-24 * m * smp.anisotropy + 2 * CUBE_WEIGHT_SLOPE[smp.filter] * 3 * EPS * n * r
    if smp.filter == "sharp":
        own += 2 * 0.5 * TEX_COS_ABS * r
    if smp.mip == "linear":
        own += 0.5 * (TEX_LOG2_ABS + CUBE_WINDOW) * r
    shape = np.shape(s.out)[:-1]
    args = [np.broadcast_to(np.asarray(a, dtype=np.float64), shape + (3,)).reshape(-1, 3) for a in s.args[:3]]
    fp = cube.footprint(tex, smp.anisotropy, *args)
    flags = np.zeros(fp.r.shape[0], dtype=bool)

    def near(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.abs(a - b) <= CUBE_WINDOW * np.maximum(np.abs(a), np.abs(b))

    if smp.mip == "nearest":
        for d in range(tex.level_count - 1):
            flags |= near(fp.r2, 2.0 ** (2 * d + 1))
    if smp.anisotropy > 1:
        lo, hi = np.minimum(fp.px, fp.py), np.maximum(fp.px, fp.py)
        flags |= near(fp.px, fp.py) & (hi > 0)
        for k in range(1, smp.anisotropy):
            flags |= near(k * k * lo, hi) & (hi > 0)
    if smp.filter == "nearest":
        for k in range(1, smp.anisotropy + 1):
            idx, c = fp.tap(k)
            x = c[:, :2] * n
            flags[idx] |= np.any(np.abs(x - np.round(x)) <= 4 * EPS * n, axis=-1)
    return np.full(np.shape(s.out), own), flags.reshape(shape)


def _levels_read(tex, node) -> tuple:
    """The levels a sample node can read: level 0 alone without mip-mapping (no chain is built)."""
    return (tex.level(0),) if node.attr("mip") == "none" else tex.levels


def _sample_hardware(s: Site, tex) -> np.ndarray:
    """What a hardware sample (the GL sampler, ``hardware: true``) may differ from the definition
    by, per pixel and channel: :func:`texgraph.textures.hardware.disagreement`."""
    n = COORD_WIDTH[tex.kind]
    c = np.asarray(s.args[0], dtype=np.float64)
    coords = [c] if n == 1 else [c[..., i] for i in range(n)]
    d = np.asarray(hardware.disagreement(tex, node_sampler(s.node), coords), dtype=np.float64)
    out = np.zeros(np.shape(s.out))
    if d.ndim == 0:
        out[...] = d
    else:
        out[..., :tex.channels] = d  # the channels the image lacks are constants (0, alpha 1)
    return out


def _sample(s: Site):
    node = s.node
    tex = node.attr("tex").texture
    if node.attr("hardware", False):  # the explicit path's rule, plus what the GPU's sampler may add
        own, flags = _sample_explicit(s, tex)
        return own + _sample_hardware(s, tex), flags
    return _sample_explicit(s, tex)


def _sample_explicit(s: Site, tex):
    node = s.node
    if tex.kind == "cube":
        return _sample_cube(s, tex)
    texels = np.concatenate([lv.reshape(-1) for lv in _levels_read(tex, node)] + [np.asarray(node.attr("border"), float)])
    r, m = float(np.ptp(texels)), float(np.max(np.abs(texels)))
    dims = {"1d": 1, "2d": 2, "3d": 3, "2darray": 2}[tex.kind]
    own = 8 * 2.0**-24 * m * int(node.attr("aniso"))
    if node.attr("filter") == "sharp":
        own += dims * 0.5 * TEX_COS_ABS * r
    if node.attr("mip") == "linear":
        own += 0.5 * TEX_LOG2_ABS * r
    return np.full(np.shape(s.out), own), None


# Ops whose disagreement is derived here (docs/crosscheck.md has the table).  Every
# 'transcendental' op needs an entry; other ops without one use their accuracy class.
def _mul(s: Site):
    # ½ulp each side, + ½ulp where GLSL fuses it into an add (fma); none where the product of the
    # two float32 values is itself a float32 (a power-of-two scale, small integers): then every
    # correctly rounded multiply, and an fma, give it exactly.
    return np.where(s.exact == s.out, 0.0, 1.5 * EPS * np.abs(s.out)), None


def _exact_result(s: Site):
    # The result is representable and both sides compute it exactly (GLSL and Vulkan require the
    # correct result for these), so only the arguments' own deviations move it.
    return np.zeros(()), None


RULES: dict[str, Rule] = {
    **{name: _exact_result for name in ("floor", "ceil", "abs", "sign", "min", "max", "clamp", "step")},
    "add": _sum, "sub": _sum,
    "mul": _mul,
    "div": _rel(3),  # ½ulp numpy, 2.5 ulp GLSL
    "mix": _mix, "smoothstep": _smoothstep, "mod": _mod,
    "sqrt": _rel(5),  # ½ulp numpy, 4.5 ulp GLSL (1/inversesqrt)
    "length": _length_rule(0), "distance": _length_rule(1), "dot": _dot, "cross": _cross,
    "normalize": _normalize,
    "sin": _sin_cos, "cos": _sin_cos, "tan": _tan, "exp": _exp, "log": _log, "pow": _pow, "atan2": _atan2,
    "cube_face": _cube_face,
    "reflection": _reflection, "triplanar_weights": _triplanar_weights,
    "sample": _sample,
}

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


def _any_component(mask: np.ndarray, t: Type) -> np.ndarray:
    """Per-pixel flags from per-component ones of a value of type ``t``.  The component axis is
    the last one for vectors, whether the value varies per pixel ``(P, n)`` or is uniform ``(n,)``."""
    mask = np.asarray(mask)
    return mask.any(axis=-1) if t.width > 1 and mask.ndim >= 1 else mask


# =============================================================================== propagation
@dataclass
class _Value:
    v: np.ndarray  # the interpreter's float32 value (uniform values keep their small shape)
    delta: np.ndarray  # per pixel and component: how far the GLSL value may be from it
    flagged: np.ndarray  # per pixel: within Δ of a discontinuity somewhere upstream


def _pixel_shape(t: Type, pixels: int) -> tuple[int, ...]:
    return (pixels,) if t.width == 1 else (pixels, t.width)


def _shift(a: np.ndarray, t: Type, comp: int, amount: np.ndarray, pixels: int) -> np.ndarray:
    """``a`` with component ``comp`` moved by ``amount`` (per pixel); bools flip where amount > 0."""
    shape = _pixel_shape(t, pixels)
    out = np.array(np.broadcast_to(a, shape))
    if t.base == "b":
        return np.where(np.broadcast_to(amount, shape) > 0, ~out, out)
    if t.width == 1:
        out = out + amount
    else:
        out[..., comp] += amount
    return out


def _nan_is_inf(x: np.ndarray) -> np.ndarray:
    return np.where(np.isnan(x), np.inf, x)


def _noise_floor(*values: np.ndarray) -> np.ndarray:
    """What float64 rounding alone can move a difference of these values by."""
    return 64 * 2.0**-52 * sum(np.abs(v) for v in values)


# Ops that move values without arithmetic: both backends give the very bits they were given.
MOVES = frozenset({"select", "select_lt", "swizzle", "construct", "splat", "neg", "effect", "region"})


def _differ(a: "_Value", b: "_Value", a64: np.ndarray, b64: np.ndarray, t: Type, pixels: int) -> np.ndarray:
    """Per pixel: whether two sides of a choice differ by more than their own Δs and rounding.
    Where they do not, the choice joins them continuously (the segments of a linear ramp meet
    at its stops), and a flip of it moves the result no further than the deviation analysis
    already adds to Δ."""
    shape = _pixel_shape(t, pixels)
    a64, b64, da, db = (np.broadcast_to(np.asarray(x, dtype=np.float64), shape)
                        for x in (a64, b64, a.delta, b.delta))
    with np.errstate(invalid="ignore"):
        far = ~(np.abs(a64 - b64) <= da + db + 8 * EPS * np.maximum(np.abs(a64), np.abs(b64)))  # NaN: far
    return _any_component(far, t)


def _inherited_flags(node: Node, args: list["_Value"], args64: list, pixels: int) -> np.ndarray:
    """The flags a node takes from its arguments.  A choice (``select``, ``select_lt``) takes the
    flags of its condition and of the side it picks only: what the other side does at a pixel
    (a missed object's intersection, a branch not taken) cannot reach the result, unless the
    condition may flip, and then the condition is flagged itself, where the two sides differ by
    more than rounding."""
    def mask(a: "_Value") -> np.ndarray:
        return np.broadcast_to(np.asarray(a.flagged, dtype=bool), (pixels,))

    if node.op == "select":
        cond, a, b = args
        pick = np.broadcast_to(np.asarray(args64[0], dtype=bool), (pixels,))
        if node.type.base == "f":
            doubt = mask(cond) & _differ(a, b, args64[1], args64[2], node.type, pixels)
        else:
            doubt = mask(cond)
        return doubt | np.where(pick, mask(a), mask(b))
    if node.op == "select_lt":
        x, y, a, b = args
        less = np.asarray(args64[0] < args64[1])
        # Per component (the operands' type is a vector: the last axis, for per-pixel and uniform
        # values alike): a pixel whose components choose both sides takes both sides' flags.
        if node.type.width > 1 and less.ndim >= 1:
            pick_a, pick_b = less.any(axis=-1), (~less).any(axis=-1)
        else:
            pick_a, pick_b = less, ~less
        pick_a, pick_b = (np.broadcast_to(p, (pixels,)) for p in (pick_a, pick_b))
        return mask(x) | mask(y) | (pick_a & mask(a)) | (pick_b & mask(b))
    if node.op in ("and", "or"):
        # A side that settles the result (false for 'and', true for 'or') and is not itself in
        # doubt makes the other side's doubt irrelevant.
        settles = (lambda v: ~v) if node.op == "and" else (lambda v: v)
        va, vb = (np.broadcast_to(np.asarray(v, dtype=bool), (pixels,)) for v in args64)
        fa, fb = mask(args[0]), mask(args[1])
        return (fa & ~(settles(vb) & ~fb)) | (fb & ~(settles(va) & ~fa))
    out = np.zeros(pixels, dtype=bool)
    for a in args:
        out = out | mask(a)
    return out


class _Analysis:
    """Δ and flags for every node of one tile."""

    def __init__(self, graph: Graph, ev32: interp.Eval, ev64: interp.Eval, pixels: int):
        self.graph, self.ev32, self.ev64, self.pixels = graph, ev32, ev64, pixels

    def source(self, node: Node, v: np.ndarray) -> _Value:
        zero_flags = np.zeros(self.pixels, dtype=bool)
        if node.op == "input":
            name = node.attr("name")
            if name not in INPUT_ERROR:
                raise LookupError(f"crosscheck has no error model for the input '{name}' (add it to INPUT_ERROR)")
            delta = INPUT_ERROR[name] * EPS * np.abs(v.astype(np.float64))
        else:  # const and param: the same float32 value on both sides
            delta = np.zeros(np.shape(v))
        return _Value(v, np.broadcast_to(delta, _pixel_shape(node.type, self.pixels)), zero_flags)

    def node(self, node: Node, args: list[_Value]) -> _Value:
        g = self.graph
        v = interp.eval_node(self.ev32, g, node, [a.v for a in args])
        if node.op in ("const", "param", "input"):
            return self.source(node, v)
        opdef = get(node.op)
        types = [g.nodes[a].type for a in node.args]
        args64 = [np.asarray(a.v).astype(np.float64) if t.base == "f" else np.asarray(a.v)
                  for a, t in zip(args, types)]
        with np.errstate(all="ignore"):
            exact = np.asarray(interp.eval_node(self.ev64, g, node, args64))
        out = np.asarray(v).astype(np.float64) if node.type.base == "f" else np.asarray(v)
        site = Site(node, args64, types, out, exact, [a.delta for a in args])
        rule = RULES.get(node.op)
        if opdef.accuracy == "transcendental" and rule is None:
            raise LookupError(f"crosscheck has no precision rule for the transcendental op '{node.op}' "
                              "(add it to RULES)")
        generic = rule is None and opdef.accuracy in ("arith", "noise")
        flagged = _inherited_flags(node, args, args64, self.pixels)
        for a, t, a64 in zip(args, types, args64):
            if t.base == "f":  # GLSL may flush a denormal input to zero: anything may follow
                tiny = (a64 != 0) & (np.abs(a64) < FLT_MIN)
                flagged |= _any_component(np.broadcast_to(tiny, _pixel_shape(t, self.pixels)), t)
        delta = np.zeros(_pixel_shape(node.type, self.pixels))
        # How far the op moves when each argument component moves by its Δ (and, for ops
        # without a rule, by the backward error of their own float32 arithmetic).
        for i, (a, t) in enumerate(zip(args, types)):
            shift = np.asarray(a.delta, dtype=np.float64)
            if generic and t.base == "f":
                shift = shift + OWN_PERTURBATION * EPS * np.abs(np.broadcast_to(args64[i], shift.shape))
            if not np.any(shift > 0):
                continue
            for c in range(t.width):
                amount = shift if t.width == 1 else shift[..., c]
                if not np.any(amount > 0):
                    continue
                dev, jump = self._deviation(node, args64, types, i, c, amount, exact,
                                            [a.delta for j, a in enumerate(args) if j != i and types[j].base == "f"])
                delta = delta + dev
                flagged |= jump
        own, own_flags = self._own(site, rule, opdef.accuracy)
        if own_flags is not None:
            flagged |= own_flags
        if node.type.base == "f":
            # GLSL may flush a denormal result to zero.
            delta = delta + own + np.where(np.abs(out) < FLT_MIN, np.abs(out), 0.0)
        return _Value(v, delta, flagged)

    def _deviation(self, node: Node, args64: list, types: list[Type], i: int, c: int, amount: np.ndarray,
                   exact: np.ndarray, others: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """max over ±amount of |f(a') − f(a)|, per output component, and where it jumps.
        ``others``: the Δs of the node's other float arguments."""
        def moved(scale: float, sign: float) -> np.ndarray:
            shifted = list(args64)
            shifted[i] = _shift(args64[i], types[i], c, sign * scale * amount, self.pixels)
            with np.errstate(all="ignore"):
                r = np.asarray(interp.eval_node(self.ev64, self.graph, node, shifted)).astype(np.float64)
            return r

        base = np.asarray(exact).astype(np.float64)
        if types[i].base == "b":  # a bool that may flip: one alternative
            r = moved(1.0, 1.0)
            dev = _nan_is_inf(np.abs(r - base))
            if node.type.base != "f":
                return dev, _any_component(dev > 0, node.type)
            # A jump only where the alternative lies beyond the other arguments' Δs and rounding:
            # short of that the choice joins its sides continuously (a linear ramp's segments at
            # a stop), and dev, added to Δ, covers the flip.
            near = sum(others, np.zeros(())) + 8 * EPS * np.maximum(np.abs(base), np.abs(r))
            with np.errstate(invalid="ignore"):
                return dev, _any_component(~(dev <= near), node.type)

        def response(scale: float) -> np.ndarray:
            r = [np.abs(moved(scale, sign) - base) for sign in (1.0, -1.0)]
            with np.errstate(invalid="ignore"):
                return _nan_is_inf(np.maximum(*r))

        d = response(1.0)
        if node.type.base != "f":
            return d, _any_component(d > 0, node.type)
        # Where the op is smooth at this scale, the response is proportional to the step:
        # d(Δ) = 2·d(Δ/2) = 3·d(Δ/3).  A jump within the step breaks that, and so do features
        # smaller than the step (a period, a lattice cell), where the samples would not bound it.
        # Responses under an ulp of the op's values in this tile (the second-order term at a
        # stationary point, x^2.2 at 0) cannot hide a jump that matters.
        finite = np.abs(base[np.isfinite(base)])
        scale = float(finite.max()) if finite.size else 0.0
        if get(node.op).accuracy == "noise":
            # Noise spans about [−1, 1]: a jump under an ulp of that range cannot matter, even in
            # a tile where the noise is 0 at every pixel (points on the lattice).
            scale = max(scale, 1.0)
        slack = LINEARITY * d + EPS * scale + _noise_floor(base, d)
        with np.errstate(invalid="ignore"):
            jump = (np.abs(d - 2 * response(0.5)) > slack) | (np.abs(d - 3 * response(1 / 3)) > slack)
        return d, _any_component(jump | ~np.isfinite(d), node.type)

    def _own(self, site: Site, rule: Rule | None, accuracy: str) -> tuple[np.ndarray, np.ndarray | None]:
        """What the two implementations may disagree by on identical inputs."""
        if site.node.type.base != "f":
            return np.zeros(()), None
        if rule is not None:
            return rule(site)
        if site.node.op in MOVES:  # values copied, not computed: nothing to round
            return np.zeros(()), None
        if accuracy == "exact":  # exact, or one correctly rounded operation (fract)
            return EPS * np.abs(site.out), None
        # Same operations in the same order on both sides (each family's contract): each side's
        # own rounding is the interpreter's, measured over the tile.
        err = np.abs(site.out - site.exact)
        finite = err[np.isfinite(err)]
        return np.full(np.shape(site.out), 2 * float(finite.max()) if finite.size else 0.0), None


@dataclass
class Bounds:
    """Per-pixel tolerance (H, W, C) and flags (H, W) of each output."""

    tolerance: dict[str, np.ndarray]
    flagged: dict[str, np.ndarray]


def tolerance(graph: Graph, width: int, height: int, params: dict[str, tuple] | None = None,
              tile_pixels: int = ANALYSIS_TILE, extra: dict[str, np.ndarray] | None = None) -> Bounds:
    """The per-pixel bound on |interpreter − GLSL| of every output, and where it is flagged."""
    names = list(graph.outputs)
    roots = [graph.outputs[n] for n in names]
    order, last_use = interp.schedule(graph, roots)
    tol = {n: np.zeros((height, width, graph.output_type(n).width)) for n in names}
    flags = {n: np.zeros((height, width), dtype=bool) for n in names}
    p32 = interp.param_values(graph, params, np.float32)
    for x0, y0, w, h in interp.tiles(width, height, tile_pixels):
        ev32 = interp.Eval(np.float32, inputs=interp.bake_inputs(x0, y0, w, h, width, height, np.float32, extra),
                           params=p32)
        ev64 = interp.Eval(np.float64, inputs=ev32.inputs, params=p32)
        analysis = _Analysis(graph, ev32, ev64, w * h)
        values: dict[int, _Value] = {}
        with np.errstate(all="ignore"):
            for pos, n in enumerate(order):
                values[n.id] = analysis.node(n, [values[a] for a in n.args])
                for a in dict.fromkeys(n.args):
                    if last_use.get(a) == pos and a not in roots:
                        del values[a]
        for name, nid in zip(names, roots):
            c = graph.output_type(name).width
            d = np.broadcast_to(values[nid].delta, (w * h, c) if c > 1 else (w * h,))
            tol[name][y0:y0 + h, x0:x0 + w, :] = d.reshape(h, w, c)
            flags[name][y0:y0 + h, x0:x0 + w] = values[nid].flagged.reshape(h, w)
    return Bounds(tol, flags)


# =============================================================================== the check
def _number(x: float | None) -> float | None:
    """``x`` for JSON: infinities and NaN become null."""
    return x if x is not None and math.isfinite(x) else None


@dataclass
class OutputReport:
    """One output's comparison."""

    name: str
    max_abs: float
    rmse: float
    over_fraction: float  # pixels where some channel differs by more than its tolerance
    tolerance: float  # the largest per-pixel tolerance among unflagged pixels
    flagged_fraction: float  # pixels within rounding of a discontinuity
    max_ratio: float | None  # max difference/tolerance over unflagged pixels (None: unbounded)
    vs_f64: dict[str, float]  # each backend's max abs difference from the float64 interpreter
    passed: bool
    ratio: np.ndarray = field(repr=False)  # per pixel: max over channels of difference/tolerance
    over: np.ndarray = field(repr=False)
    flagged: np.ndarray = field(repr=False)

    def to_json(self) -> dict:
        """The output's entry in ``--json`` (an infinite or NaN number is written as null)."""
        return {"name": self.name, "pass": self.passed, "max_abs": _number(self.max_abs),
                "rmse": _number(self.rmse), "over_fraction": self.over_fraction,
                "tolerance": _number(self.tolerance), "flagged_fraction": self.flagged_fraction,
                "max_ratio": _number(self.max_ratio),
                "vs_f64": {k: _number(v) for k, v in self.vs_f64.items()}}


@dataclass
class Report:
    """The whole cross-check: passes when every output does."""

    outputs: list[OutputReport]
    renderer: str
    width: int
    height: int

    @property
    def passed(self) -> bool:
        return all(o.passed for o in self.outputs)

    def to_json(self) -> dict:
        """The object ``texgraph crosscheck --json`` prints."""
        return {"pass": self.passed, "backends": [REFERENCE.name, CHECKED.name], "renderer": self.renderer,
                "size": [self.width, self.height], "outputs": [o.to_json() for o in self.outputs]}


def _difference(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """|a − b| per channel; equal values (infinities included) differ by 0, a NaN by infinity."""
    a, b = a.astype(np.float64), b.astype(np.float64)
    with np.errstate(invalid="ignore"):
        d = np.where(a == b, 0.0, np.abs(a - b))
    return _nan_is_inf(d)


def _finite_max(x: np.ndarray) -> float:
    return float(np.max(x)) if x.size else 0.0


def compare(name: str, cpu: np.ndarray, gpu: np.ndarray, ref: np.ndarray, tol: np.ndarray,
            flagged: np.ndarray) -> OutputReport:
    """One output's statistics and verdict from the three images and its bounds."""
    d = _difference(cpu, gpu)
    over_c = d > tol
    over = over_c.any(axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio_c = np.where((d == 0) | np.isinf(tol), 0.0, d / tol)
    ratio = ratio_c.max(axis=-1)
    steady = ~flagged
    tolerance_value = _finite_max(tol[steady]) if steady.any() else _finite_max(tol[np.isfinite(tol)])
    worst = float(ratio[steady].max()) if steady.any() else 0.0
    over_fraction = float(over.mean())
    passed = not (over & steady).any() and over_fraction <= ALLOWED_FRACTION
    return OutputReport(
        name=name, max_abs=float(d.max()), rmse=float(np.sqrt(np.mean(d * d))), over_fraction=over_fraction,
        tolerance=tolerance_value, flagged_fraction=float(flagged.mean()),
        max_ratio=worst if math.isfinite(worst) else None,
        vs_f64={REFERENCE.name: float(_difference(cpu, ref).max()), CHECKED.name: float(_difference(gpu, ref).max())},
        passed=passed, ratio=ratio, over=over, flagged=flagged)


def crosscheck(graph: Graph, width: int, height: int, params: dict[str, tuple] | None = None) -> Report:
    """Render every output of ``graph`` with the interpreter (float32), the GL runner and the
    float64 interpreter, and compare the first two against the derived per-pixel tolerance.
    ``params`` are validated overrides (see :func:`texgraph.params.overrides`).  A scene's mesh
    pass runs once, on the CPU, and both backends shade its records (the mesh passes themselves
    are compared in tests/test_mesh.py)."""
    extra = scene_render.mesh_records(graph, width, height, REFERENCE.mesh_pass)
    cpu = REFERENCE.render(graph, width, height, params=params, extra=extra)
    ref = REFERENCE.render(graph, width, height, params=params, extra=extra, precision="f64")
    gpu = CHECKED.render(graph, width, height, params=params, extra=extra)
    bounds = tolerance(graph, width, height, params, extra=extra)
    outputs = [compare(n, cpu[n], gpu[n], ref[n], bounds.tolerance[n], bounds.flagged[n]) for n in graph.outputs]
    return Report(outputs, CHECKED.renderer(), width, height)


# =============================================================================== heatmap
def heatmap(report: Report) -> np.ndarray:
    """One (H, W·n, 3) image of every output side by side, in output order.  Within tolerance:
    grey, log-scaled from black (difference ≤ 10⁻⁴ of the tolerance) to white (at it); flagged
    pixels within tolerance are tinted blue; pixels over tolerance are red (orange if flagged)."""
    tiles = []
    for o in report.outputs:
        with np.errstate(divide="ignore"):
            level = np.clip(1 + np.log10(np.where(o.ratio > 0, o.ratio, 1e-30)) / 4, 0, 1)
        img = np.repeat(level[..., None], 3, axis=-1)
        img[o.flagged & ~o.over] *= (0.6, 0.6, 1.0)
        img[o.flagged & ~o.over, 2] = np.maximum(img[o.flagged & ~o.over, 2], 0.5)
        img[o.over] = (1.0, 0.0, 0.0)
        img[o.over & o.flagged] = (1.0, 0.6, 0.0)
        tiles.append(img)
    return np.concatenate(tiles, axis=1)


def write_heatmap(path: str, report: Report) -> None:
    """Write :func:`heatmap` as data (no colour encoding), atomically, through OpenImageIO."""
    images.write_image(path, heatmap(report), VEC3)


# =============================================================================== command line
def _text_report(report: Report) -> str:
    lines = [f"crosscheck {report.width}x{report.height}: {REFERENCE.name} (float32) vs {CHECKED.name} ({report.renderer})"]
    for o in report.outputs:
        ratio = "unbounded" if o.max_ratio is None else f"{o.max_ratio:.3g}"
        lines.append(f"  {'PASS' if o.passed else 'FAIL'} {o.name}: max_abs {o.max_abs:.3g}, rmse {o.rmse:.3g}, "
                     f"tolerance {o.tolerance:.3g} (worst {ratio} of it), over {o.over_fraction:.2%}, "
                     f"flagged {o.flagged_fraction:.2%}")
    lines.append("pass" if report.passed else "FAIL")
    return "\n".join(lines)


@click.command("crosscheck")
@click.argument("file", type=click.Path(dir_okay=False))
@size_option("256x256")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object on stdout.")
@click.option("--heatmap", "heatmap_path", metavar="PNG", help="Write the per-pixel error as an image.")
@set_option()
@click.pass_context
def crosscheck_command(ctx: click.Context, file: str, size: str, as_json: bool, heatmap_path: str | None,
                       sets: tuple[str, ...]) -> None:
    """Render FILE with the interpreter and with GLSL, compare every output pixel by pixel.

    Exit status 0 when every output is within its tolerance (docs/crosscheck.md), 3 when one is
    not, 1 for a mistake in the input or the command line, 2 without an OpenGL context.
    """
    ctx.exit(_crosscheck_file(file, size, as_json, heatmap_path, sets))


@diagnosing
def _crosscheck_file(file: str, size: str, as_json: bool, heatmap_path: str | None, sets: tuple[str, ...]) -> int:
    w, h = parse_size(size)
    assignments = parse_assignments(sets)
    graph = compile_file(file).graph
    values = overrides(graph, assignments)
    if heatmap_path:
        images.check_depth(heatmap_path, None, False)  # an unsupported format is reported before rendering
    report = crosscheck(graph, w, h, values)
    if heatmap_path:
        write_heatmap(heatmap_path, report)
    if as_json:
        emit(json.dumps(report.to_json(), allow_nan=False))
    else:
        emit(_text_report(report))
    return EXIT_OK if report.passed else EXIT_FAIL
