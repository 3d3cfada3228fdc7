"""Common-subexpression elimination: nodes with the same op, arguments, attributes and type merge."""
from __future__ import annotations

from ..ir import Graph, Node, exact_key
from ..ops.registry import get


def run(graph: Graph) -> Graph:
    seen: dict[tuple, int] = {}
    remap: dict[int, int] = {}
    nodes: list[Node] = []
    for n in graph.nodes:
        args = tuple(remap[a] for a in n.args)
        key = (n.op, args, exact_key(n.attrs), n.type)
        mergeable = get(n.op).pure or n.op in ("input", "param")
        if mergeable and key in seen:
            remap[n.id] = seen[key]
            continue
        new = Node(len(nodes), n.op, args, n.attrs, n.type, n.span)
        nodes.append(new)
        remap[n.id] = new.id
        if mergeable:
            seen[key] = new.id
    return graph.rebuild(nodes, remap)
