"""One node evaluated by its op's numpy implementation: what every implementation sees (the
:class:`Eval` context) and the cast of its result to the node's type.  The interpreter
(:mod:`texgraph.backends.interp`) runs this over a graph; constant folding runs it on constants."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..ir import Graph, Node
from ..types import Type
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
    """Evaluate one node from its argument values."""
    ev.node = node
    ev.arg_types = [graph.nodes[a].type for a in node.args]
    impl = get(node.op).numpy
    return cast(impl(ev, *args, **node.attr_dict), node.type, ev.dtype)
