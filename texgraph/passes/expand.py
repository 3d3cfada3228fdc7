"""Composite expansion: each node of a composite op becomes the nodes its IR builder makes.

A composite (:func:`texgraph.ops.registry.composite`) is written once, as a function that builds
IR from other ops; this pass calls it for every composite node, in graph order, so that the
passes after it and both backends see primitives only.  Derivatives, numpy and GLSL of a
composite therefore follow from its primitives: nothing about it is written twice.  A builder
may use other composites; they are expanded as they are built.  A composite with an effect
class (``effect=``) gets an ``effect`` marker around its result, so ``compile --explain`` still
names it after expansion (and pruning removes the marker with the value).
"""
from __future__ import annotations

from typing import Any

from ..ir import Graph, Node, NodeBuilder
from ..ops.registry import get
from ..types import Type


class Expander(NodeBuilder):
    """A node builder that expands composite ops as they are added."""

    def op(self, op_name: str, args: tuple[int, ...] | list[int], type: Type, **attrs: Any) -> int:
        definition = get(op_name)
        if definition.build is None:
            return super().op(op_name, args, type, **attrs)
        node = Node(-1, op_name, tuple(args), tuple(sorted(attrs.items())), type, self.span)
        result = definition.build(self, node, tuple(args))
        assert self.type(result) == type, f"composite {op_name} built {self.type(result)}, not {type}"
        if definition.effect is not None:
            result = super().op("effect", (result,), type, name=f"{definition.effect} '{op_name}'", by=op_name)
        return result


def run(graph: Graph) -> Graph:
    """``graph`` with every composite node replaced by primitives (unchanged if it has none)."""
    if not any(get(n.op).build is not None for n in graph.nodes):
        return graph
    out = graph.rebuild([], {n: n for n in graph.outputs.values()})
    b = Expander(out)
    remap: dict[int, int] = {}
    for n in graph.nodes:
        b.span = n.span
        remap[n.id] = b.op(n.op, [remap[a] for a in n.args], n.type, **dict(n.attrs))
    out.outputs = {k: remap[v] for k, v in graph.outputs.items()}
    return out
