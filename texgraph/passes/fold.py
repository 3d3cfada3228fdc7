"""Constant folding: a pure node whose arguments are all constants becomes a constant, and a
choice whose condition is a constant becomes the side it picks (the other side, and whatever only
it needs, is then pruned: a composite's unused branch costs nothing).

Folding evaluates with the interpreter's own op implementations in float64, so a folded graph
computes what the unfolded one would (to float64 rounding), on both backends.
"""
from __future__ import annotations

import numpy as np

from ..ops.evaluate import Eval, eval_node
from ..ir import Graph, Node
from ..ops.registry import get


def _as_tuple(value, node: Node) -> tuple:
    flat = np.asarray(value).reshape(-1)
    py = {"f": float, "i": int, "b": bool}[node.type.base]
    return tuple(py(x) for x in flat)


def fold_node(graph: Graph, node: Node, values: dict[int, tuple]) -> tuple | None:
    """The constant value of ``node`` if its op is pure and all its arguments are known, else None."""
    if node.op == "const":
        return node.attr("value")
    if not get(node.op).pure or not all(a in values for a in node.args):
        return None
    ev = Eval(np.float64)
    args = []
    for a in node.args:
        v = np.array(values[a])
        args.append(v[0] if graph.nodes[a].type.width == 1 else v)
    with np.errstate(all="ignore"):
        out = eval_node(ev, graph, node, args)
    return _as_tuple(out, node)


def constant_value(graph: Graph, nid: int) -> tuple | None:
    """The value of node ``nid`` if it depends on constants only (used for `const` op arguments)."""
    values: dict[int, tuple] = {}
    for n in sorted(graph.reachable([nid])):
        v = fold_node(graph, graph.nodes[n], values)
        if v is None:
            return None
        values[n] = v
    return values[nid]


def _chosen(node: Node, values: dict[int, tuple]) -> int | None:
    """The argument a ``select`` or ``select_lt`` with a constant condition evaluates to."""
    if node.op == "select" and node.args[0] in values:
        return node.args[1] if values[node.args[0]][0] else node.args[2]
    if node.op == "select_lt" and node.args[0] in values and node.args[1] in values:
        below = {xi < yi for xi, yi in zip(values[node.args[0]], values[node.args[1]])}
        if len(below) == 1:  # per component: a side is taken only where every component takes it
            return node.args[2] if below.pop() else node.args[3]
    return None


def run(graph: Graph) -> Graph:
    values: dict[int, tuple] = {}
    forward: dict[int, int] = {}  # a choice fixed by a constant → the node it picks
    nodes: list[Node] = []
    for n in graph.nodes:
        n = Node(n.id, n.op, tuple(forward.get(a, a) for a in n.args), n.attrs, n.type, n.span)
        chosen = _chosen(n, values)
        if chosen is not None:
            forward[n.id] = chosen  # the choice itself stays, unused, for prune to remove
        v = fold_node(graph, n, values)
        if v is not None:
            values[n.id] = v
            n = Node(n.id, "const", (), (("value", v),), n.type, n.span)
        nodes.append(n)
    return graph.rebuild(nodes, {n.id: forward.get(n.id, n.id) for n in nodes})
