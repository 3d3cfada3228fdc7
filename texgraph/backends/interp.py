"""The numpy interpreter: the living definition of every op.

It evaluates a (pruned) graph over a 2D bake grid, tile by tile, in float32 (mirroring GLSL's float
and 32-bit integer semantics) or float64 (the reference).  Values are numpy arrays with the
components on the last axis: ``(P,)`` or ``(P, n)`` per pixel of a tile, ``()`` or ``(n,)`` for
constants and params, which broadcast.  Each value is dropped after its last use, so memory is
bounded by the tile size, not the image size; per-pixel ops make a tiled render equal an untiled one.
"""
from __future__ import annotations

import weakref
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from functools import lru_cache
from typing import Callable, Iterator

import numpy as np

from ..inputs import BAKE_ALIASES, BAKE_CONSTANTS
from ..ir import Graph, Node
from ..ops.evaluate import ARG, Eval, cast, expansion
from ..ops.evaluate import eval_node as eval_one
from ..ops.registry import get
from ..passes import expand
from ..passes.domains import ALL, plan
from ..types import PRECISIONS, Type

DEFAULT_TILE = 128 * 128


def param_values(graph: Graph, overrides: dict[str, tuple] | None, dtype) -> dict[str, np.ndarray]:
    """Uniform values: each param's default unless overridden (overrides are already validated)."""
    out = {}
    for name, p in graph.params.items():
        value = (overrides or {}).get(name, p.default)
        arr = cast(np.array(value), p.type, dtype)
        out[name] = arr[0] if p.type.width == 1 else arr
    return out


def bake_inputs(x0: int, y0: int, w: int, h: int, width: int, height: int, dtype,
                extra: dict[str, np.ndarray] | None = None,
                uv_offset: tuple[int, int] | None = None) -> dict[str, np.ndarray]:
    """The inputs (uv, position, the other surface inputs and the derivative seeds) for the tile
    whose top-left pixel is (x0, y0) (rows counted from the top).  ``extra`` holds whole-image
    renderer inputs ``(height·width, C)`` (a scene's mesh pass), of which the tile's pixels are
    taken.  ``uv_offset`` (a UDIM tile's corner, texgraph/textures/udim.py): the bake covers
    ``[u, u+1] × [v, v+1]`` instead of the unit square."""
    cols = np.arange(x0, x0 + w, dtype=dtype)
    rows_from_bottom = (height - 1 - np.arange(y0, y0 + h)).astype(dtype)
    u = (cols + dtype(0.5)) / dtype(width)
    v = (rows_from_bottom + dtype(0.5)) / dtype(height)
    if uv_offset is not None:
        u, v = u + dtype(uv_offset[0]), v + dtype(uv_offset[1])
    uu, vv = np.meshgrid(u, v)
    uv = np.stack([uu.ravel(), vv.ravel()], axis=-1)
    position = np.concatenate([uv, np.zeros((uv.shape[0], 1), dtype=dtype)], axis=-1)
    # Seeds (texgraph/inputs.py): one pixel right is 1/W in u, one pixel up 1/H in v.
    px, py = dtype(1) / dtype(width), dtype(1) / dtype(height)
    n = uv.shape[0]
    seeds = {"uv_dx": (px, 0), "uv_dy": (0, py), "position_dx": (px, 0, 0), "position_dy": (0, py, 0)}
    out = {"uv": uv, "position": position, "aspect": np.full(uv.shape[0], width / height, dtype=dtype),
           **{k: np.broadcast_to(np.array(v, dtype=dtype), (n, len(v))) for k, v in seeds.items()},
           **{k: np.broadcast_to(np.array(v, dtype=dtype), (n, len(v))) for k, v in BAKE_CONSTANTS.items()},
           **{k: position for k in BAKE_ALIASES}}
    for name, arr in (extra or {}).items():
        img = arr.reshape(height, width, -1)[y0:y0 + h, x0:x0 + w]
        out[name] = np.ascontiguousarray(img.reshape(w * h, -1).astype(dtype, copy=False))
    return out


def tiles(width: int, height: int, tile_pixels: int) -> Iterator[tuple[int, int, int, int]]:
    """Tiles (x0, y0, w, h) covering the image, rows first; each holds at most ``tile_pixels``."""
    tw = min(width, max(1, int(np.sqrt(tile_pixels))))
    th = min(height, max(1, tile_pixels // tw))
    for y0 in range(0, height, th):
        for x0 in range(0, width, tw):
            yield x0, y0, min(tw, width - x0), min(th, height - y0)


class _Masks:
    """Per tile: which pixels each domain of the plan (texgraph/passes/domains.py) holds, and moving
    a value between a domain and a smaller or larger one.  A domain here is a pair (objects,
    conditions): the pixels whose hit object (from the index) is one of ``objects`` (``ALL``: any)
    and where every condition node is above 0.  A value of a domain holds its pixels only, in order (a
    compact array); the domain (``ALL``, no conditions) holds every pixel of the tile."""

    def __init__(self, pixels: int):
        self.pixels = pixels
        self.index: np.ndarray | None = None
        self.holds: dict[int, np.ndarray] = {}  # a condition node's value on every pixel (False where unknown)
        self._masks: dict[tuple, np.ndarray] = {}

    def condition(self, nid: int, value: np.ndarray, dom: tuple) -> None:
        """Record where condition ``nid`` (``only``'s ``when``) is above 0, from its value computed on
        domain ``dom``, for the masks."""
        full = np.zeros(self.pixels, dtype=bool)
        full[self.mask(dom)] = np.broadcast_to(np.asarray(value) > 0, (int(self.count(dom)),))
        self.holds[nid] = full

    def mask(self, dom: tuple) -> np.ndarray:
        if dom not in self._masks:
            objects, conds = dom
            m = np.ones(self.pixels, dtype=bool) if objects is ALL else \
                np.isin(self.index, np.array(sorted(objects), dtype=self.index.dtype))
            for c in sorted(conds):
                m = m & self.holds[c]
            self._masks[dom] = m
        return self._masks[dom]

    def count(self, dom: tuple) -> int:
        return self.pixels if dom == EVERYWHERE else int(self.mask(dom).sum())

    def narrow(self, value: np.ndarray, have: tuple, want: tuple) -> np.ndarray:
        """A value of domain ``have`` restricted to ``want`` (a subset of it)."""
        if have == want:
            return value
        if have == EVERYWHERE:
            return np.asarray(value)[self.mask(want)]
        return np.asarray(value)[self.mask(want)[self.mask(have)]]

    def widen(self, value: np.ndarray, have: tuple, within: tuple, want: tuple, uniform: bool) -> np.ndarray:
        """A value known on ``within`` (a subset of ``have``, the domain it was computed on, and of
        ``want``) in the larger domain ``want``, zero on want's other pixels."""
        value = np.asarray(value)
        part = np.broadcast_to(value, (self.count(within),) + value.shape) if uniform else \
            self.narrow(value, have, within)
        if within == want:
            return part
        out = np.zeros((self.count(want),) + part.shape[1:], dtype=part.dtype)
        out[self.mask(within)[self.mask(want)]] = part
        return out


EVERYWHERE = (ALL, frozenset())


def eval_node(ev: Eval, graph: Graph, node: Node, args: list[np.ndarray]) -> np.ndarray:
    """One node's value from its arguments' values, as :func:`texgraph.ops.evaluate.eval_node`
    gives it; a composite kept whole (for its native GLSL) through its expansion's plan, so that
    it costs what the interpreter spends on it in a render (no octave a pixel cannot show, no
    parallax step after the last)."""
    if get(node.op).numpy is not None:
        return eval_one(ev, graph, node, args)
    types = tuple(graph.nodes[a].type for a in node.args)
    uniform = tuple(np.ndim(a) == (0 if t.width == 1 else 1) for a, t in zip(args, types))
    varying = [np.shape(a)[0] for a, u in zip(args, uniform) if not u]
    if not varying:
        return eval_one(ev, graph, node, args)
    runner = _composite_runner(node.op, node.attrs, types, node.type, uniform)
    inner = Eval(ev.dtype, inputs={**ev.inputs, **{ARG.format(i): a for i, a in enumerate(args)}},
                 params=ev.params)
    return cast(runner.run(inner, varying[0])[runner.roots[0]], node.type, ev.dtype)


@lru_cache(maxsize=256)
def _composite_runner(op: str, attrs: tuple, arg_types: tuple[Type, ...], type: Type,
                      uniform: tuple[bool, ...]) -> "PlanRunner":
    """The runner of one composite call's expansion; its first inputs are the call's arguments
    (:func:`texgraph.ops.evaluate.expansion`), those of ``uniform`` the same on every pixel."""
    g = expansion(op, attrs, arg_types, type)
    names = {ARG.format(i) for i, u in enumerate(uniform) if u}
    return PlanRunner(g, [g.outputs["o"]], frozenset(n.id for n in g.nodes if n.op == "input" and n.attr("name") in names))


class PlanRunner:
    """Executes the plan (texgraph/passes/domains.py) of ``roots`` on a tile of pixels: each node on
    the pixels of its domain only, each value dropped after its last use.  Nodes that depend on no
    varying input (constants, params, and the inputs named ``uniform_inputs``) are evaluated once
    and broadcast."""

    def __init__(self, graph: Graph, roots: list[int], uniform_inputs: frozenset[int] = frozenset()):
        self.graph, self.roots = graph, roots
        self.plan = plan(graph, roots)
        self.conds = self.plan.conditions
        self.is_uniform: dict[int, bool] = {}
        for n in self.plan.order:
            self.is_uniform[n.id] = (n.op != "input" or n.id in uniform_inputs) and \
                all(self.is_uniform[a] for a in n.args)

    def domain_of(self, nid: int) -> tuple:
        return self.plan.domain.get(nid, ALL), self.plan.when.get(nid, frozenset())

    def uniform_values(self, ev: Eval) -> dict[int, np.ndarray]:
        """The values of the uniform nodes (the same on every tile of one evaluation)."""
        values: dict[int, np.ndarray] = {}
        for n in self.plan.order:
            if self.is_uniform[n.id]:
                values[n.id] = eval_node(ev, self.graph, n, [values[a] for a in n.args])
        return values

    def run(self, ev: Eval, pixels: int, uniform: dict[int, np.ndarray] | None = None) -> dict[int, np.ndarray]:
        """The roots' values on a tile of ``pixels`` pixels whose varying inputs are ``ev.inputs``
        (a root needed on every pixel holds every pixel); ``uniform``: :meth:`uniform_values`
        for ``ev``, when the caller keeps them between tiles."""
        graph, order, last_use, index, conds = self.graph, self.plan.order, self.plan.last_use, self.plan.key, self.conds
        is_uniform, domain_of = self.is_uniform, self.domain_of
        keep = set(self.roots)
        values: dict[int, np.ndarray] = dict(self.uniform_values(ev) if uniform is None else uniform)
        masks = _Masks(pixels)
        for pos, n in enumerate(order):
            if not is_uniform[n.id]:
                dom = domain_of(n.id)
                if n.id == index:
                    values[n.id] = eval_node(ev, graph, n, [values[a] for a in n.args])
                    masks.index = np.asarray(values[n.id])
                elif dom == EVERYWHERE and not (n.op == "region" and index is not None) and not \
                        (n.op == "only" and n.args[1] in conds):
                    values[n.id] = eval_node(ev, graph, n, [values[a] for a in n.args])
                elif n.op == "region" and index is not None:  # x on its objects' pixels, widened
                    x = n.args[0]
                    if is_uniform[x]:
                        values[n.id] = values[x]
                    else:
                        objects = frozenset(n.attr("objects"))
                        within = (objects if dom[0] is ALL else dom[0] & objects, dom[1])
                        x_dom = domain_of(x)
                        values[n.id] = masks.widen(values[x], x_dom, _meet(within, x_dom), dom, False)
                elif n.op == "only" and n.args[1] in conds:  # x where the condition holds, else 0
                    x, c = n.args
                    within = (dom[0], dom[1] | {c})
                    values[n.id] = masks.widen(values[x], domain_of(x), within, dom, is_uniform[x])
                else:
                    args = [values[a] if is_uniform[a] else masks.narrow(values[a], domain_of(a), dom)
                            for a in n.args]
                    values[n.id] = eval_node(ev, graph, n, args)
                if n.id in conds:
                    masks.condition(n.id, values[n.id], dom)
            elif n.id in conds:
                masks.condition(n.id, values[n.id], EVERYWHERE)
            for a in dict.fromkeys(n.args):  # once each: `q * q` uses one value twice
                if last_use.get(a) == pos and a not in keep and not is_uniform[a]:
                    del values[a]
        return values


def expand_native(graph: Graph) -> Graph:
    """``graph`` with each composite kept whole for its native GLSL (fbm's loop) replaced by its
    expansion: the same operations the interpreter evaluates for it node by node
    (:func:`texgraph.ops.evaluate.evaluate_composite`), but now in the plan, so that a value the
    expansion needs only on some pixels (``only``) is computed on those pixels alone."""
    return expand.run(graph, keep_native=False)


def _meet(a: tuple, b: tuple) -> tuple:
    """The pixels of both domains."""
    objects = b[0] if a[0] is ALL else a[0] if b[0] is ALL else a[0] & b[0]
    return objects, a[1] | b[1]


def strips(width: int, height: int, tile_pixels: int) -> list[tuple[int, int]]:
    """The rows of :func:`tiles` as ``(y0, h)``: strips of whole tiles, top to bottom, so a strip
    evaluated on its own gives the pixels the whole image's tiling gives."""
    return list(dict.fromkeys((y0, h) for _, y0, _, h in tiles(width, height, tile_pixels)))


def evaluate(graph: Graph, width: int, height: int, *, outputs: list[str] | None = None,
             precision: str = "f32", params: dict[str, tuple] | None = None,
             tile_pixels: int = DEFAULT_TILE, extra: dict[str, np.ndarray] | None = None,
             progress: Callable[[int, int], None] | None = None, jobs: int = 1) -> dict[str, np.ndarray]:
    """Render the named outputs (all by default) into ``(height, width, channels)`` arrays; row 0 is
    the top of the image.  ``extra``: renderer inputs, see :func:`bake_inputs`; ``jobs``: see
    :func:`evaluate_tiles`."""
    dtype = PRECISIONS[precision]
    names = list(outputs or graph.outputs)
    results = {n: np.zeros((height, width, graph.nodes[graph.outputs[n]].type.width), dtype=dtype) for n in names}
    for x0, y0, w, h, values in evaluate_tiles(graph, width, height, outputs=names, precision=precision,
                                               params=params, tile_pixels=tile_pixels, extra=extra,
                                               progress=progress, jobs=jobs):
        for name, v in values.items():
            results[name][y0:y0 + h, x0:x0 + w, :] = v
    return results


def evaluate_strip(graph: Graph, width: int, height: int, y0: int, h: int, **kwargs) -> dict[str, np.ndarray]:
    """The rows ``y0 .. y0 + h`` (a strip of :func:`strips`) of every named output, as
    ``(h, width, channels)`` arrays: what :func:`evaluate` puts there.  ``kwargs`` as for
    :func:`evaluate_tiles` (``rows`` excepted)."""
    names = list(kwargs.pop("outputs", None) or graph.outputs)
    dtype = PRECISIONS[kwargs.get("precision", "f32")]
    out = {n: np.zeros((h, width, graph.nodes[graph.outputs[n]].type.width), dtype=dtype) for n in names}
    for x0, ty, w, th, values in evaluate_tiles(graph, width, height, outputs=names, rows=[y0], **kwargs):
        for name, v in values.items():
            out[name][ty - y0:ty - y0 + th, x0:x0 + w, :] = v
    return out


def evaluate_tiles(graph: Graph, width: int, height: int, *, outputs: list[str] | None = None,
                   precision: str = "f32", params: dict[str, tuple] | None = None,
                   tile_pixels: int = DEFAULT_TILE, extra: dict[str, np.ndarray] | None = None,
                   progress: Callable[[int, int], None] | None = None,
                   rows: list[int] | None = None,
                   uv_offset: tuple[int, int] | None = None,
                   jobs: int = 1) -> Iterator[tuple[int, int, int, int, dict[str, np.ndarray]]]:
    """Evaluate tile by tile, yielding ``(x0, y0, w, h, {output: (h, w, channels) array})`` as each
    tile is done, in :func:`tiles` order (rows first).  ``rows``: only the tiles whose top row is one
    of these (strips, see :func:`strips`); a tile's pixels do not depend on which others are
    evaluated.  Memory is that of one tile, whatever the image size.  ``uv_offset``: see
    :func:`bake_inputs`.  ``jobs`` > 1 evaluates that many tiles at once on threads (numpy
    releases the GIL in its loops), at most twice as many in flight, still yielded in order: the
    same pixels, bit for bit."""
    dtype = PRECISIONS[precision]
    names = list(outputs or graph.outputs)
    graph, runner = prepared(graph, names)
    roots = runner.roots
    params_of = param_values(graph, params, dtype)
    all_tiles = list(tiles(width, height, tile_pixels))
    if rows is not None:
        wanted = set(rows)
        all_tiles = [t for t in all_tiles if t[1] in wanted]
    with np.errstate(all="ignore"):
        uniform = runner.uniform_values(Eval(dtype, params=params_of))

    def tile(x0: int, y0: int, w: int, h: int) -> dict[str, np.ndarray]:
        ev = Eval(dtype, params=params_of, inputs=bake_inputs(x0, y0, w, h, width, height, dtype, extra, uv_offset))
        with np.errstate(all="ignore"):  # (numpy's error state is per thread)
            values = runner.run(ev, w * h, uniform)
        out = {}
        for name, nid in zip(names, roots):
            width_c = graph.nodes[nid].type.width
            shape = (w * h, width_c) if width_c > 1 else (w * h,)
            out[name] = np.broadcast_to(np.asarray(values[nid]), shape).reshape(h, w, width_c)
        return out

    for t_index, (x0, y0, w, h, tile_values) in enumerate(_in_order(tile, all_tiles, jobs)):
        yield x0, y0, w, h, tile_values
        del tile_values
        if progress:
            progress(t_index + 1, len(all_tiles))


# Per graph (while it lives), its expansion and the plan of each set of outputs asked for: a
# graph rendered again (a crosscheck, the preview, a benchmark's frames) is expanded and planned
# once.  The key holds what a caller could still change on a graph it built: nodes are only ever
# appended, and outputs may be reassigned.
_PREPARED: dict[int, tuple[weakref.ref, dict]] = {}


def prepared(graph: Graph, names: list[str]) -> tuple[Graph, PlanRunner]:
    """``graph``'s expansion (:func:`expand_native`) and the runner of the outputs ``names``."""
    entry = _PREPARED.get(id(graph))
    if entry is None or entry[0]() is not graph:
        for key in [k for k, (ref, _) in _PREPARED.items() if ref() is None]:  # graphs gone
            del _PREPARED[key]
        entry = _PREPARED[id(graph)] = (weakref.ref(graph), {})
    cache = entry[1]
    want = (len(graph.nodes), tuple(sorted(graph.outputs.items())), tuple(names))
    if want not in cache:
        expanded = expand_native(graph)
        cache[want] = expanded, PlanRunner(expanded, [expanded.outputs[n] for n in names])
    return cache[want]


def _in_order(work: Callable[..., dict], items: list[tuple], jobs: int) -> Iterator[tuple]:
    """``(*item, work(*item))`` for each item, in order; ``jobs`` > 1: on that many threads."""
    if jobs <= 1:
        for item in items:
            yield (*item, work(*item))
        return
    with ThreadPoolExecutor(max_workers=jobs, thread_name_prefix="texgraph-tile") as pool:
        pending: deque = deque()
        queue = iter(items)
        for item in queue:
            pending.append((item, pool.submit(work, *item)))
            if len(pending) >= 2 * jobs:
                break
        while pending:
            item, future = pending.popleft()
            result = future.result()
            following = next(queue, None)
            if following is not None:
                pending.append((following, pool.submit(work, *following)))
            yield (*item, result)

