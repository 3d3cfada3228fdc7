"""Composite expansion: each node of a composite op becomes the nodes its IR builder makes.

A composite (:func:`texgraph.ops.registry.composite`) is written once, as a function that builds
IR from other ops; this pass calls it for every composite node, in graph order, so that the
passes after it and both backends see primitives only.  Derivatives, numpy and GLSL of a
composite therefore follow from its primitives: nothing about it is written twice.  A builder
may use other composites; they are expanded as they are built.  A composite with an effect
class (``effect=``) gets an ``effect`` marker around its result, so ``compile --explain`` still
names it after expansion (and pruning removes the marker with the value).

A composite with a native GLSL lowering (fbm's and turbulence's octave loops) stays one node:
the GLSL emitter calls the lowering, while the interpreter evaluates it, and the derive pass
differentiates it, through its expansion (:mod:`texgraph.ops.composite`), and the cross-check
holds the lowering to that definition.
"""
from __future__ import annotations

from ..ir import Graph
from ..ops.composite import Expander
from ..ops.registry import get


def run(graph: Graph, keep_native: bool = True) -> Graph:
    """``graph`` with every composite node replaced by primitives (unchanged if it has none); with
    ``keep_native``, a composite call that keeps a native GLSL lowering (fbm's loop) stays whole."""
    if not any(get(n.op).build is not None and not (keep_native and get(n.op).keeps_native(n.attr_dict))
               for n in graph.nodes):
        return graph
    out = graph.rebuild([], {n: n for n in graph.outputs.values()})
    b = Expander(out, keep_native=keep_native)
    remap: dict[int, int] = {}
    for n in graph.nodes:
        b.span = n.span
        remap[n.id] = b.op(n.op, [remap[a] for a in n.args], n.type, **dict(n.attrs))
    out.outputs = {k: remap[v] for k, v in graph.outputs.items()}
    return out
