"""One node evaluated by its op's numpy implementation: what every implementation sees (the
:class:`Eval` context) and the cast of its result to the node's type.  The interpreter
(:mod:`texgraph.backends.interp`) runs this over a graph; constant folding runs it on constants."""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ..ir import Graph, Node
from ..types import Type
from .composite import expand_node
from .registry import get


@dataclass
class Eval:
    """What an op's numpy implementation sees besides its arguments."""

    dtype: type
    inputs: dict[str, np.ndarray] = field(default_factory=dict)
    params: dict[str, np.ndarray] = field(default_factory=dict)
    node: Node | None = None
    arg_types: list[Type] = field(default_factory=list)

    def f(self, x) -> np.ndarray:
        """A float array of this evaluation's precision."""
        return np.asarray(x, dtype=self.dtype)


def cast(value, t: Type, dtype) -> np.ndarray:
    target = {"f": dtype, "i": np.int32, "b": np.bool_}[t.base]
    return np.asarray(value).astype(target, copy=False)


def eval_node(ev: Eval, graph: Graph, node: Node, args: list[np.ndarray]) -> np.ndarray:
    """Evaluate one node from its argument values (a composite kept whole, for its native GLSL,
    through its expansion: :func:`evaluate_composite`)."""
    ev.node = node
    ev.arg_types = [graph.nodes[a].type for a in node.args]
    impl = get(node.op).numpy
    if impl is None:
        return cast(evaluate_composite(ev, node, ev.arg_types, args), node.type, ev.dtype)
    return cast(impl(ev, *args, **node.attr_dict), node.type, ev.dtype)


ARG = "\0arg{}"  # the expansion's arguments: inputs no source name can spell


@lru_cache(maxsize=256)
def expansion(op: str, attrs: tuple, arg_types: tuple[Type, ...], type: Type) -> Graph:
    """The expansion of one composite call, on placeholder inputs for its arguments."""
    g = Graph()
    args = tuple(g.add("input", (), t, None, name=ARG.format(i)) for i, t in enumerate(arg_types))
    g.outputs["o"] = expand_node(g, Node(-1, op, args, attrs, type), args)
    return g


def evaluate_composite(ev: Eval, node: Node, arg_types: list[Type], args: list[np.ndarray]) -> np.ndarray:
    """A composite node's value: its expansion evaluated on ``args`` node by node, as the
    interpreter would evaluate it expanded in place."""
    g = expansion(node.op, node.attrs, tuple(arg_types), node.type)
    inner = Eval(ev.dtype, inputs={**ev.inputs, **{ARG.format(i): a for i, a in enumerate(args)}},
                 params=ev.params)
    values: dict[int, np.ndarray] = {}
    for n in g.nodes:
        values[n.id] = eval_node(inner, g, n, [values[a] for a in n.args])
    ev.node, ev.arg_types = node, list(arg_types)  # as the caller left them
    return values[g.outputs["o"]]
