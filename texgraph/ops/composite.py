"""Composite ops built as IR: a node builder that expands composites as they are added.

The expand pass (texgraph/passes/expand.py) builds every graph through it; the interpreter's
evaluation and the derive pass use it for a composite kept whole for its native GLSL lowering
(:func:`expand_node`), so that such a composite's numpy and derivative still follow from its
expansion.
"""
from __future__ import annotations

from typing import Any

from ..diagnostics import Span
from ..ir import Graph, Node, NodeBuilder
from ..types import BY_NAME, Type
from .registry import OpDef, get


def check_args(definition: OpDef, types: list[Type]) -> None:
    """Raise where an argument's type cannot be the op's parameter: a composite's ``build`` calls
    ops directly, past the resolver that checks what a user writes (a bool passed where a float
    is taken would otherwise reach the backends, which read it differently)."""
    params = definition.value_params
    if len(params) != len(types):  # stops become arguments; structural ops (construct) list none
        return
    for p, t in zip(params, types):
        want = BY_NAME.get(p.type)
        if want is not None and (want.base, want.width) != (t.base, t.width):
            raise TypeError(f"{definition.name}'s {p.name} is a {p.type}, given a {t.name}")
        if p.type == "P" and not (t.is_float and t.width <= 3):
            raise TypeError(f"{definition.name}'s {p.name} is a point (float, vec2 or vec3), given a {t.name}")


class Expander(NodeBuilder):
    """A node builder that expands composite ops as they are added.  With ``keep_native``, a
    composite that has a native GLSL lowering is added whole, as one node."""

    def __init__(self, graph: Graph, keep_native: bool = False):
        super().__init__(graph)
        self.keep_native = keep_native

    def op(self, op_name: str, args: tuple[int, ...] | list[int], type: Type, **attrs: Any) -> int:
        definition = get(op_name)
        check_args(definition, [self.type(a) for a in args])
        if definition.build is None or (self.keep_native and definition.keeps_native(attrs)):
            return super().op(op_name, args, type, **attrs)
        node = Node(-1, op_name, tuple(args), tuple(sorted(attrs.items())), type, self.span)
        result = definition.build(self, node, tuple(args))
        assert self.type(result) == type, f"composite {op_name} built {self.type(result)}, not {type}"
        if definition.effect is not None:
            result = super().op("effect", (result,), type, name=f"{definition.effect} '{op_name}'", by=op_name)
        return result


def expand_node(graph: Graph, node: Node, args: tuple[int, ...], span: Span | None = None) -> int:
    """Build the whole expansion of composite ``node`` into ``graph``, on the arguments ``args``
    (ids in ``graph``); return the id of its result."""
    b = Expander(graph)
    b.span = span if span is not None else node.span
    return b.op(node.op, args, node.type, **dict(node.attrs))
