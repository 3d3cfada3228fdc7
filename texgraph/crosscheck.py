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

The rules' per-op constants come from a :class:`~texgraph.ops.precision.Precision`: the
specifications' worst case by default, or (``--calibrated``, ``--profile FILE``) the errors the
precision probe measured on the renderer in use (texgraph/probe.py) times a safety factor.
"""
from __future__ import annotations

import functools
import json
import math
import dataclasses
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import click
import numpy as np

from .backends import interp
from .backends.registry import BACKENDS
from .backends.gl import GLUnavailable
from .commandline import (EXIT_OK, diagnosing, emit, nothing_to_render, parse_size, progress_bar,
                          report as report_diagnostics, set_option, size_option)
from .diagnostics import CompileError, Diagnostic
from .io import images
from .ir import Graph, Node
from . import probe
from .ops.precision import (EPS, FLT_MIN, INPUT_ERROR, NOISE_MEASURED, SPEC, Precision, Rule, Site, any_component,
                             input_ulps)
from .ops.registry import get
from .params import overrides, parse_assignments
from .passes.domains import schedule
from .pipeline import compile_file
from .scene import displace, heights, meshgl
from .scene import render as scene_render
from .types import VEC3, Type

EXIT_FAIL = 3
# The backends compared: the interpreter, the definition, and the GLSL on GL.  The error model
# below is that of GLSL (its specifications' precision) against the interpreter's float32.
REFERENCE, CHECKED = BACKENDS["cpu"], BACKENDS["gl"]

OWN_PERTURBATION = 2.0  # ops without a rule: inputs perturbed by this many EPS (backward error)
LINEARITY = 1 / 8  # how far from proportional a response may be before the pixel is flagged
ALLOWED_FRACTION = 0.02  # OSL's testsuite: up to 2% of pixels may exceed (here: flagged ones only)
ANALYSIS_TILE = 128 * 128


# =============================================================================== error model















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
# Moves a compiler sees through when it fuses or reorders arithmetic (a swizzle of a sum is a sum).
THROUGH = frozenset({"swizzle", "construct", "splat", "neg"})

# Noise ops that split their point p into a lattice cell and a fraction: ⌊p⌋ and p − ⌊p⌋ are exact
# in float32 at every magnitude, and so are the lattice hash and the cell index of the integer
# ⌊p⌋, so both backends start from the same cell and the same fraction (whose fade is then the
# same float32 arithmetic, bounded by the op's own rounding): the point needs no perturbation of
# its own.  Ops that first scale the point (the octaves) need none where every scale is a power
# of two, since then each octave's point is exact: the first tuple names those arguments
# (turbulence's frequency, its lacunarity being 2; fbm's lacunarity; noise_octaves' frequency and
# lacunarity).  The second names arguments that scale an octave's amplitude (1/f, gainⁱ), exact
# where they are powers of two: they too need no perturbation there.
LATTICE_POINT: dict[str, tuple[tuple[int, ...], tuple[int, ...]]] = {
    "perlin": ((), ()), "value_noise": ((), ()), "cell_noise": ((), ()), "perlin_gradient": ((), ()),
    "value_noise_gradient": ((), ()), "turbulence": ((1,), ()), "fbm": ((1,), (2,)),
    "noise_octaves": ((2, 4), (3, 5))}


def _power_of_two(x: np.ndarray) -> np.ndarray:
    """Per element: x is 0 or ±2^k (a scale by it is exact)."""
    with np.errstate(all="ignore"):
        mantissa, _ = np.frexp(np.asarray(x, dtype=np.float64))
    return (np.abs(mantissa) == 0.5) | (np.asarray(x) == 0)


def _links(graph: Graph, order: list[Node]) -> tuple[dict[int, tuple[frozenset, ...]], dict[int, frozenset]]:
    """Per node: the ops computing each argument and the ops using its result, seen through
    :data:`THROUGH` moves (what a compiler could fuse or reorder the node with)."""
    users: dict[int, list[Node]] = defaultdict(list)
    for n in order:
        for a in dict.fromkeys(n.args):
            users[a].append(n)
    made: dict[int, frozenset] = {}

    def maker(nid: int) -> frozenset:
        if nid not in made:
            node = graph.nodes[nid]
            made[nid] = (frozenset().union(*(maker(a) for a in node.args)) if node.op in THROUGH
                         else frozenset({node.op}))
        return made[nid]

    used: dict[int, frozenset] = {}

    def user(nid: int) -> frozenset:
        if nid not in used:
            ops: set[str] = set()
            for u in users.get(nid, ()):
                ops |= user(u.id) if u.op in THROUGH else {u.op}
            used[nid] = frozenset(ops)
        return used[nid]

    producers = {n.id: tuple(maker(a) for a in n.args) for n in order}
    return producers, {n.id: user(n.id) for n in order}


def _apart(a: np.ndarray, b: np.ndarray, deltas: list[np.ndarray], t: Type) -> np.ndarray:
    """Per pixel: whether the two sides ``a`` and ``b`` of a choice lie further apart than the
    ``deltas`` of its float arguments and rounding (8 ulps).  Where they do not, the choice joins
    them continuously (the segments of a linear ramp meet at its stops), and a flip of it moves
    the result no further than the deviation analysis already adds to Δ: no jump."""
    a, b = np.broadcast_arrays(np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64))
    near = sum(deltas, np.zeros(())) + 8 * EPS * np.maximum(np.abs(a), np.abs(b))
    with np.errstate(invalid="ignore"):
        return any_component(~(np.abs(a - b) <= near), t)  # NaN: apart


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
            doubt = mask(cond) & np.broadcast_to(_apart(args64[1], args64[2], [a.delta, b.delta], node.type),
                                                 (pixels,))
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

    def __init__(self, graph: Graph, ev32: interp.Eval, ev64: interp.Eval, pixels: int,
                 precision: Precision = SPEC, links: tuple[dict, dict] | None = None):
        self.graph, self.ev32, self.ev64, self.pixels = graph, ev32, ev64, pixels
        self.precision = precision
        self.producers, self.consumers = links if links is not None else ({}, {})

    def source(self, node: Node, v: np.ndarray) -> _Value:
        zero_flags = np.zeros(self.pixels, dtype=bool)
        if node.op == "input":
            name = node.attr("name")
            if name not in INPUT_ERROR:
                raise LookupError(f"crosscheck has no error model for the input '{name}' (add it to INPUT_ERROR)")
            delta = input_ulps(name, self.precision) * EPS * np.abs(v.astype(np.float64))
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
        site = Site(node, args64, types, out, exact, [a.delta for a in args], self.precision,
                    self.producers.get(node.id, ()), self.consumers.get(node.id, frozenset()))
        rule = opdef.error
        if opdef.accuracy == "transcendental" and rule is None:
            raise LookupError(f"the transcendental op '{node.op}' has no precision rule (give its entry "
                              "error=..., texgraph/ops/precision.py)")
        generic = rule is None and opdef.accuracy in ("arith", "noise")
        flagged = _inherited_flags(node, args, args64, self.pixels)
        for a, t, a64 in zip(args, types, args64):
            if t.base == "f":  # GLSL may flush a denormal input to zero: anything may follow
                tiny = (a64 != 0) & (np.abs(a64) < FLT_MIN)
                flagged |= any_component(np.broadcast_to(tiny, _pixel_shape(t, self.pixels)), t)
        delta = np.zeros(_pixel_shape(node.type, self.pixels))
        # How far the op moves when each argument component moves by its Δ (and, for ops
        # without a rule, by the backward error of their own float32 arithmetic).
        lattice = LATTICE_POINT.get(node.op)
        for i, (a, t) in enumerate(zip(args, types)):
            shift = np.asarray(a.delta, dtype=np.float64)
            if generic and t.base == "f":
                own = OWN_PERTURBATION * EPS * np.abs(np.broadcast_to(args64[i], shift.shape))
                if lattice is not None and (i == 0 or i in lattice[0] + lattice[1]):
                    # the point, exact where every scale of it is; a scale, where it is itself
                    scaled_exactly = np.ones(self.pixels, dtype=bool)
                    for j in (lattice[0] if i == 0 else (i,)):
                        scaled_exactly &= np.broadcast_to(_power_of_two(args64[j]), (self.pixels,))
                    own = np.where(scaled_exactly[:, None] if own.ndim > 1 else scaled_exactly, 0.0, own)
                shift = shift + own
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
                return dev, any_component(dev > 0, node.type)
            return dev, _apart(base, r, others, node.type)  # a jump only beyond the others' Δs

        def response(scale: float) -> np.ndarray:
            r = [np.abs(moved(scale, sign) - base) for sign in (1.0, -1.0)]
            with np.errstate(invalid="ignore"):
                return _nan_is_inf(np.maximum(*r))

        d = response(1.0)
        if node.type.base != "f":
            return d, any_component(d > 0, node.type)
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
        return d, any_component(jump | ~np.isfinite(d), node.type)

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
        m = float(finite.max()) if finite.size else 0.0
        P = site.precision
        if P.noise_ratio is not None and site.node.op in NOISE_MEASURED:
            # Calibrated: the probe's measured disagreement of this noise's GLSL with the
            # interpreter, relative to the interpreter's rounding (times the safety factor), and an
            # ulp of the result per side for a last operation reordered in its context.
            values = np.abs(site.out[np.isfinite(site.out)])
            top = float(values.max()) if values.size else 0.0
            return np.full(np.shape(site.out), min(2.0, P.noise_ratio) * m + 2 * EPS * top), None
        return np.full(np.shape(site.out), 2 * m), None


@dataclass
class Bounds:
    """Per-pixel tolerance (H, W, C) and flags (H, W) of each output."""

    tolerance: dict[str, np.ndarray]
    flagged: dict[str, np.ndarray]


def tolerance(graph: Graph, width: int, height: int, params: dict[str, tuple] | None = None,
              tile_pixels: int = ANALYSIS_TILE, extra: dict[str, np.ndarray] | None = None,
              precision: Precision = SPEC) -> Bounds:
    """The per-pixel bound on |interpreter − GLSL| of every output, and where it is flagged;
    ``precision``: the per-op constants (the specifications' by default, or a measured profile's)."""
    names = list(graph.outputs)
    roots = [graph.outputs[n] for n in names]
    order, last_use = schedule(graph, roots)
    links = _links(graph, order)
    tol = {n: np.zeros((height, width, graph.output_type(n).width)) for n in names}
    flags = {n: np.zeros((height, width), dtype=bool) for n in names}
    p32 = interp.param_values(graph, params, np.float32)
    for x0, y0, w, h in interp.tiles(width, height, tile_pixels):
        ev32 = interp.Eval(np.float32, inputs=interp.bake_inputs(x0, y0, w, h, width, height, np.float32, extra),
                           params=p32)
        ev64 = interp.Eval(np.float64, inputs=ev32.inputs, params=p32)
        analysis = _Analysis(graph, ev32, ev64, w * h, precision, links)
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
    bound: Precision = SPEC  # the per-op constants the tolerance was derived with
    # Each displaced object's vertex positions (named by the object), compared per vertex.
    vertices: list[OutputReport] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return all(o.passed for o in self.outputs) and all(v.passed for v in self.vertices)

    def bound_json(self) -> dict:
        """Which bound the tolerance is: ``spec`` or ``calibrated`` (with its profile and factor)."""
        b = self.bound
        return {"kind": b.kind, "description": b.describe(), "safety": b.safety, "profile": b.profile}

    def to_json(self) -> dict:
        """The object ``texgraph crosscheck --json`` prints."""
        return {"pass": self.passed, "backends": [REFERENCE.name, CHECKED.name], "renderer": self.renderer,
                "size": [self.width, self.height], "bound": self.bound_json(),
                "outputs": [o.to_json() for o in self.outputs], "vertices": [v.to_json() for v in self.vertices]}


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


def vertex_reports(graph: Graph, height: int, precision: Precision = SPEC) -> list[OutputReport]:
    """Each displaced object's vertex positions (tessellated for an image ``height`` pixels
    high), moved by the interpreter (float32; the reference float64) and by the GL vertex stage
    (transform feedback, :func:`texgraph.scene.meshgl.displace_vertices`), compared as the pixels
    of a bake (:func:`texgraph.scene.heights.vertex_layout`) against the error model's tolerance of
    the same formula (:func:`texgraph.scene.heights.position_graph`).  Params take their defaults,
    as the mesh passes' vertex stages do."""
    scene = graph.scene
    reports: list[OutputReport] = []
    for o in scene.objects if scene is not None else ():
        if o.displacement is None:
            continue
        soup, _ = displace.tessellated(o, o.displacement, scene.camera, height)
        v = displace.vertices(soup, o.matrix)
        count = len(v.position)
        pg = heights.position_graph(scene.heights[o.index], o.displacement.scale)
        w, rows, extra = heights.vertex_layout(v)

        def per_vertex(a: np.ndarray) -> np.ndarray:
            return a.reshape(w * rows, -1)[:count]
        cpu, ref = (per_vertex(interp.evaluate(pg, w, rows, precision=p, extra=extra)[heights.POSITION])
                    for p in ("f32", "f64"))
        gpu, _ = meshgl.displace_vertices(scene.heights[o.index], v, o.displacement.scale)
        bounds = tolerance(pg, w, rows, extra=extra, precision=precision)
        reports.append(compare(o.name, cpu, gpu, ref, per_vertex(bounds.tolerance[heights.POSITION]),
                               bounds.flagged[heights.POSITION].reshape(-1)[:count]))
    return reports


STEPS = 5  # the mesh pass (and vertex stages), three renders and the bounds: what ``progress`` counts


def crosscheck(graph: Graph, width: int, height: int, params: dict[str, tuple] | None = None,
               progress: Callable[[int, int], None] | None = None, precision: Precision = SPEC,
               gpu: dict[str, np.ndarray] | None = None) -> Report:
    """Render every output of ``graph`` with the interpreter (float32), the GL runner and the
    float64 interpreter, and compare the first two against the derived per-pixel tolerance.
    ``params`` are validated overrides (see :func:`texgraph.params.overrides`).  A scene's mesh
    pass runs once, on the CPU, and both backends shade its records (the mesh passes themselves
    are compared in tests/test_mesh.py); a displaced object's vertex positions are compared too
    (:func:`vertex_reports`).  ``progress(done, STEPS)`` is called after each step.
    ``precision``: the error model's per-op constants (:data:`~texgraph.ops.precision.SPEC`, or
    :func:`calibrated`'s).  ``gpu``: the GL images, when already rendered (by a modified shader,
    as benchmarks/gate_sensitivity.py does)."""
    step = iter(range(1, STEPS + 1))

    def done() -> None:
        if progress:
            progress(next(step), STEPS)

    extra = scene_render.mesh_records(graph, width, height, REFERENCE.mesh_pass)
    vertices = vertex_reports(graph, height, precision)
    done()
    cpu = REFERENCE.render(graph, width, height, params=params, extra=extra)
    done()
    ref = REFERENCE.render(graph, width, height, params=params, extra=extra, precision="f64")
    done()
    if gpu is None:
        gpu = CHECKED.render(graph, width, height, params=params, extra=extra)
    done()
    bounds = tolerance(graph, width, height, params, extra=extra, precision=precision)
    done()
    outputs = [compare(n, cpu[n], gpu[n], ref[n], bounds.tolerance[n], bounds.flagged[n]) for n in graph.outputs]
    return Report(outputs, CHECKED.renderer(), width, height, precision, vertices)


def calibrated(profile_file: str | Path | None = None, refresh: bool = False,
               safety: float = probe.SAFETY) -> tuple[Precision, list[str]]:
    """The calibrated error model and any warnings: from the profile in ``profile_file``, or the
    cached profile of the renderer in use (measured now when missing, unusable, of another driver,
    or with ``refresh``; with ``refresh`` and a file, the new measurement is written there).
    A file that is not a usable profile is a :class:`CompileError` (a mistake on the command line)."""
    warnings: list[str] = []
    if profile_file is None:
        prof, path = probe.current(refresh=refresh)
    elif refresh:
        prof, path = probe.measure(), Path(profile_file)
        try:
            probe.save(prof, path)
        except OSError as e:
            raise CompileError(Diagnostic(f"cannot write the profile {profile_file}: {e.strerror or e}", None)) from None
    else:
        path = Path(profile_file)
        try:
            prof = probe.load(path)
        except (OSError, probe.ProfileError) as e:
            why = e.strerror if isinstance(e, OSError) and e.strerror else str(e)
            raise CompileError(Diagnostic(f"cannot use the precision profile {profile_file}: {why}", None,
                                          hint="run 'texgraph crosscheck --probe --profile FILE' to measure one")) from None
        here = probe.driver()
        if not prof.matches(here):
            warnings.append(f"the profile {profile_file} was measured on {prof.driver['renderer']} "
                            f"({prof.driver['version']}, numpy {prof.numpy}), not on the renderer in use, "
                            f"{here['renderer']} ({here['version']}, numpy {np.__version__})")
    precision = prof.precision(safety)
    return dataclasses.replace(precision, profile=str(path) if path else None), warnings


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
    lines = [f"crosscheck {report.width}x{report.height}: {REFERENCE.name} (float32) vs {CHECKED.name} ({report.renderer}); "
             f"bound: {report.bound.describe()}" + (f", {report.bound.profile}" if report.bound.profile else "")]
    for label, o in [(o.name, o) for o in report.outputs] + [(f"vertices of {v.name}", v) for v in report.vertices]:
        if o.flagged_fraction >= 1:  # no steady pixel: there is no worst ratio to give
            worst = "every pixel flagged"
        else:
            worst = "worst " + ("unbounded" if o.max_ratio is None else f"{o.max_ratio:.3g}") + " of it"
        lines.append(f"  {'PASS' if o.passed else 'FAIL'} {label}: max_abs {o.max_abs:.3g}, rmse {o.rmse:.3g}, "
                     f"tolerance {o.tolerance:.3g} ({worst}), over {o.over_fraction:.2%}, "
                     f"flagged {o.flagged_fraction:.2%}")
    lines.append("pass" if report.passed else "FAIL")
    return "\n".join(lines)


@click.command("crosscheck")
@click.argument("file", type=click.Path(dir_okay=False))
@size_option("256x256")
@click.option("--json", "as_json", is_flag=True,
              help="Print one JSON object on stdout: the report, or {\"pass\": false, \"diagnostics\": [...]} "
                   "when FILE cannot be checked.")
@click.option("--heatmap", "heatmap_path", metavar="PNG", help="Write the per-pixel error as an image.")
@click.option("--progress/--no-progress", default=None,
              help="Show the steps on stderr  [default: when stderr is a terminal]")
@set_option()
@click.option("--calibrated", is_flag=True,
              help="Bound each op by the error measured on this renderer (its cached precision profile, "
                   "measured when missing) times the safety factor, instead of the specifications' worst case.")
@click.option("--profile", "profile_file", metavar="FILE", type=click.Path(dir_okay=False),
              help="Use the precision profile in FILE (implies --calibrated); with --probe, write it there.")
@click.option("--probe", "refresh", is_flag=True,
              help="Measure this renderer's precision now, replacing the cached profile (implies --calibrated).")
@click.option("--safety", type=click.FloatRange(min=1.0), default=probe.SAFETY, show_default=True,
              help="The calibrated bound: each measured error times this.")
@click.pass_context
def crosscheck_command(ctx: click.Context, file: str, size: str, as_json: bool, heatmap_path: str | None,
                       progress: bool | None, sets: tuple[str, ...], calibrated: bool, profile_file: str | None,
                       refresh: bool, safety: float) -> None:
    """Render FILE with the interpreter and with GLSL, compare every output pixel by pixel.

    Exit status 0 when every output is within its tolerance (docs/crosscheck.md), 3 when one is
    not, 1 for a mistake in the input or the command line, 2 without an OpenGL context.
    """
    mode = (calibrated or profile_file is not None or refresh, profile_file, refresh, safety)
    ctx.exit(_crosscheck_file(file, size, as_json, heatmap_path, progress, sets, mode))


def _json_failure(fn: Callable[..., int]) -> Callable[..., int]:
    """With ``--json``, a file that cannot be checked is also a JSON object on stdout."""

    @functools.wraps(fn)
    def wrapper(file: str, size: str, as_json: bool, *args: Any) -> int:
        try:
            return fn(file, size, as_json, *args)
        except (CompileError, GLUnavailable) as e:
            if as_json:
                diags = e.diagnostics if isinstance(e, CompileError) else [Diagnostic(str(e), None)]
                emit(json.dumps({"pass": False, "diagnostics": [d.to_json() for d in diags]}))
            raise

    return wrapper


@diagnosing
@_json_failure
def _crosscheck_file(file: str, size: str, as_json: bool, heatmap_path: str | None, progress: bool | None,
                     sets: tuple[str, ...], mode: tuple = (False, None, False, probe.SAFETY)) -> int:
    w, h = parse_size(size)
    assignments = parse_assignments(sets)
    graph = compile_file(file).graph
    report_diagnostics(graph.warnings + nothing_to_render(graph, file))
    values = overrides(graph, assignments)
    if heatmap_path:
        images.check_depth(heatmap_path, None, False)  # an unsupported format is reported before rendering
    use_profile, profile_file, refresh, safety = mode
    precision = SPEC
    if use_profile:
        precision, warnings = calibrated(profile_file, refresh, safety)
        report_diagnostics([Diagnostic(w_, None, severity="warning") for w_ in warnings])
    with progress_bar(f"crosscheck {Path(file).name}", force=bool(progress)) as update:
        report = crosscheck(graph, w, h, values, progress=None if progress is False else update, precision=precision)
    if heatmap_path:
        write_heatmap(heatmap_path, report)
    if as_json:
        emit(json.dumps(report.to_json(), allow_nan=False))
    else:
        emit(_text_report(report))
    return EXIT_OK if report.passed else EXIT_FAIL
