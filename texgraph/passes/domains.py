"""Evaluation plans: the order a backend that evaluates node by node (the interpreter) runs a
graph in, where each value can be dropped, and on which pixels each value is needed.

A node's *domain* is where its value is needed, as a conjunction of two kinds of fact:

* **objects.** A scene marks each material's channels with ``region(x, index) {objects}`` before
  it picks them per object (texgraph/scene/assemble.py): ``x`` is needed only where the pixel's
  hit object is one of ``objects``.  ``Plan.domain`` holds, per node, the set of hit objects on
  whose pixels its value is needed (``ALL``: every pixel);
* **conditions.** ``only(x, when)`` (texgraph/ops/noise.py) is ``x`` where ``when > 0`` and 0
  elsewhere: ``x`` is needed only where ``when > 0`` (and where ``only`` itself is needed).
  ``Plan.when`` holds, per node, the condition nodes that are all above 0 wherever it is needed
  (absent: none).  The octaves of a filtered ``fbm`` that a pixel cannot show are skipped this way.

Needs flow from the outputs back to the arguments.  A node needed by several takes the union of
their domains: the union of their object sets, and the *intersection* of their condition sets (a
conjunction that all of them imply; wider than the exact union of conjunctions, never narrower,
so a value is always there where it is needed).  Inputs are needed whole (they cost nothing to
read).  The order puts the hit-object index, and every condition, before the nodes whose domain
names it, so that a plan's executor knows a domain's pixels before it evaluates anything on them.
GLSL needs no plan: a choice per object is a branch there, and the octave loop ends early.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass, field

from ..ir import Graph, Node

ALL = None  # the domain of a node every pixel needs
Domain = frozenset | None
NONE: frozenset[int] = frozenset()  # no condition


@dataclass
class Plan:
    """How to evaluate ``roots``: ``order`` (topological), the position of each value's last use
    (after which it can be dropped), and, for a scene, the node of the hit-object index (``key``)
    and each node's domain of objects (a node absent from ``domain`` is needed on every object);
    ``when``: each node's conditions (absent: none)."""

    order: list[Node]
    last_use: dict[int, int]
    key: int | None = None
    domain: dict[int, Domain] = field(default_factory=dict)
    when: dict[int, frozenset[int]] = field(default_factory=dict)

    def widens(self, node: Node) -> bool:
        """Whether ``node`` passes its argument's value on into a larger domain (a region, or
        ``only``, which fills the rest with 0)."""
        return node.op in ("region", "only")

    @property
    def conditions(self) -> set[int]:
        """Every node some domain is conditioned on."""
        return {c for conds in self.when.values() for c in conds}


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


def conditions(order: list[Node], roots: list[int]) -> dict[int, frozenset[int]]:
    """Per node, the condition nodes that hold wherever its value is needed (the intersection
    over its uses; a root and an input: none).  A condition never conditions itself."""
    need: dict[int, frozenset[int]] = {r: NONE for r in roots}
    for n in reversed(order):
        mine = need.get(n.id, NONE)
        if n.op == "input":
            mine = need[n.id] = NONE
        for k, a in enumerate(n.args):
            wanted = mine | {n.args[1]} if n.op == "only" and k == 0 else mine
            need[a] = need[a] & wanted if a in need else wanted
    return {nid: conds - {nid} for nid, conds in need.items() if conds - {nid}}


def _after_conditions(order: list[Node], when: dict[int, frozenset[int]]) -> list[Node] | None:
    """``order`` rearranged (stably) so that every node comes after its arguments and after the
    conditions of its domain; None where that is impossible (a condition computed from the value
    it conditions)."""
    at = {n.id: pos for pos, n in enumerate(order)}
    deps = {n.id: {a for a in n.args if a in at} | set(when.get(n.id, ())) for n in order}
    users: dict[int, list[int]] = {n.id: [] for n in order}
    for nid, ds in deps.items():
        for d in ds:
            users[d].append(nid)
    waiting = {nid: len(ds) for nid, ds in deps.items()}
    ready = [at[nid] for nid, k in waiting.items() if k == 0]
    heapq.heapify(ready)
    out: list[Node] = []
    while ready:
        n = order[heapq.heappop(ready)]
        out.append(n)
        for u in users[n.id]:
            waiting[u] -= 1
            if waiting[u] == 0:
                heapq.heappush(ready, at[u])
    return out if len(out) == len(order) else None


def plan(graph: Graph, roots: list[int]) -> Plan:
    """The plan for ``roots``; for a graph with regions, the index's own ancestors come first
    (still topological), so the masks are known before any region's node is evaluated; for a graph
    with ``only``, each condition comes before the nodes it conditions."""
    order, last_use = schedule(graph, roots)
    key = next((n.args[1] for n in order if n.op == "region"), None)  # one index per scene
    domain: dict[int, Domain] = {}
    if key is not None:
        before = graph.reachable([key])
        order = [n for n in order if n.id in before] + [n for n in order if n.id not in before]
        domain = domains(order, roots)
    when: dict[int, frozenset[int]] = {}
    if any(n.op == "only" for n in order):
        when = conditions(order, roots)
        arranged = _after_conditions(order, when)
        if arranged is None:
            when = {}
        else:
            order = arranged
    if key is None and not when:
        return Plan(order, last_use)
    return Plan(order, _last_uses(order), key, domain, when)
