"""Evaluation plans: the order a backend that evaluates node by node (the interpreter) runs a
graph in, where each value can be dropped, and on which pixels each value is needed.

A scene marks each material's channels with ``region(x, index) {objects}`` before it picks them
per object (texgraph/scene/assemble.py): ``x`` is needed only where the pixel's hit object is one
of ``objects``.  This pass turns those marks into a *domain* per node, the set of hit objects on
whose pixels its value is needed (``ALL``: every pixel), so a plan's executor can compute a
material only where it shows.  GLSL needs no plan: the choice per object is a branch there.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from ..ir import Graph, Node

ALL = None  # the domain of a node every pixel needs
Domain = frozenset | None


@dataclass
class Plan:
    """How to evaluate ``roots``: ``order`` (topological), the position of each value's last use
    (after which it can be dropped), and, for a scene, the node of the hit-object index (``key``)
    and each node's domain (a node absent from ``domain`` is needed everywhere)."""

    order: list[Node]
    last_use: dict[int, int]
    key: int | None = None
    domain: dict[int, Domain] = field(default_factory=dict)

    def widens(self, node: Node) -> bool:
        """Whether ``node`` passes its argument's value on into a larger domain (a region)."""
        return node.op == "region"


def schedule(graph: Graph, roots: list[int]) -> tuple[list[Node], dict[int, int]]:
    """The nodes ``roots`` need, in evaluation order, and the position of each value's last use."""
    needed = graph.reachable(roots)
    order = [n for n in graph.nodes if n.id in needed]
    return order, _last_uses(order)


def _last_uses(order: list[Node]) -> dict[int, int]:
    return {a: pos for pos, n in enumerate(order) for a in n.args}


def domains(order: list[Node], roots: list[int]) -> dict[int, Domain]:
    """Per node, the hit objects on whose pixels its value is needed (``ALL``: every pixel).

    Needs flow from the outputs back to the arguments, and a node needed by several takes the
    union; inputs are always whole (they cost nothing to read)."""
    need: dict[int, Domain] = {r: ALL for r in roots}
    for n in reversed(order):
        mine = need.get(n.id, frozenset())
        if n.op == "input":
            mine = need[n.id] = ALL
        for k, a in enumerate(n.args):
            wanted = mine
            if n.op == "region" and k == 0:
                objects = frozenset(n.attr("objects"))
                wanted = objects if mine is ALL else mine & objects
            have = need.get(a, frozenset())
            need[a] = ALL if have is ALL or wanted is ALL else have | wanted
    return need


def plan(graph: Graph, roots: list[int]) -> Plan:
    """The plan for ``roots``; for a graph with regions, the index's own ancestors come first
    (still topological), so the masks are known before any region's node is evaluated."""
    order, last_use = schedule(graph, roots)
    key = next((n.args[1] for n in order if n.op == "region"), None)  # one index per scene
    if key is None:
        return Plan(order, last_use)
    before = graph.reachable([key])
    order = [n for n in order if n.id in before] + [n for n in order if n.id not in before]
    return Plan(order, _last_uses(order), key, domains(order, roots))
