"""Forward-mode automatic differentiation: ``dx``, ``dy`` and ``filterwidth`` become plain IR.

Each ``dx(e)`` node (``dy``, ``filterwidth``) is replaced by nodes that compute the derivative of
``e`` along the pixel grid, built by the derivative rules that the ops declare beside their two
implementations (the rule contract is in :mod:`texgraph.ops.registry`).  The chain starts at the
built-in inputs, whose derivatives are the seed inputs of :mod:`texgraph.inputs` (``uv`` →
``uv_dx``, ``uv_dy``), and ends in ordinary nodes: both backends evaluate the same IR and agree,
and fold, cse and prune, which run next, optimise the derivative like any other code.

The pass is demand-driven: only nodes some ``dx``/``dy`` reaches get a derivative, a node whose
arguments do not vary gets none (its derivative is zero and no node is built), and a graph that
asks for no derivative is returned unchanged.  docs/derivatives.md describes the rules.
"""
from __future__ import annotations

from ..diagnostics import CompileError, Diagnostic
from ..ir import Graph, Node, NodeBuilder
from ..ops.composite import expand_node
from ..ops.registry import PIECEWISE_CONSTANT, DerivativeError, get
from ..types import Type, float_type

# The ops this pass lowers: what each asks for.
LOWERED = ("dx", "dy", "filterwidth")
DERIVATIVES = ("analytic", "hardware")  # how: the IR of the derivative, or the GPU's dFdx/dFdy


class Builder(NodeBuilder):
    """Builds derivative nodes along one direction (``'x'`` or ``'y'``) into a graph; what a
    derivative rule receives as ``d``.  The arithmetic of :class:`texgraph.ir.NodeBuilder`
    treats ``None`` as zero, so a rule can pass an argument's missing derivative straight
    through."""

    def __init__(self, graph: Graph, direction: str):
        super().__init__(graph)
        self.direction = direction  # self.span: the node being differentiated
        self._memo: dict[int, int | None] = {}

    def dense(self, nid: int | None, type: Type) -> int:
        """``nid``, or a zero of ``type`` where it is None."""
        return self.const(0.0, type) if nid is None else nid

    def select_lt(self, x: int, y: int, a: int | None, b: int | None) -> int | None:
        """Per component, ``a`` where ``x < y``, else ``b`` (the deriv family's ``select_lt``)."""
        if a is None and b is None:
            return None
        widths = [self.type(n).width for n in (x, y) + tuple(n for n in (a, b) if n is not None)]
        t = float_type(max(widths))
        cx, cy = self._constant(x), self._constant(y)
        if cx is not None and cy is not None:  # a choice between constants is made now
            n = max(len(cx), len(cy))
            taken = {cx[i % len(cx)] < cy[i % len(cy)] for i in range(n)}
            if len(taken) == 1:
                pick = a if taken.pop() else b
                if pick is not None and self.type(pick).width < t.width:
                    pick = self.splat(pick, t)
                return pick
        args = [self.dense(n, t) for n in (x, y, a, b)]
        args = [self.splat(n, t) if self.type(n).width == 1 and t.width > 1 else n for n in args]
        return self.op("select_lt", args, t)

    def _constant(self, nid: int) -> tuple | None:
        node = self.graph.nodes[nid]
        if node.op == "const":
            return node.attr("value")
        if node.op == "splat" and self.graph.nodes[node.args[0]].op == "const":
            return self.graph.nodes[node.args[0]].attr("value")
        return None

    # ---------------------------------------------------------------- differentiation
    def derive(self, root: int) -> int | None:
        """The derivative of node ``root`` along this builder's direction (None: zero)."""
        if root in self._memo:
            return self._memo[root]
        g = self.graph
        pending: set[int] = set()
        stack = [root]
        while stack:  # the nodes that need a derivative, found without recursion (deep graphs)
            nid = stack.pop()
            if nid in self._memo or nid in pending:
                continue
            node = g.nodes[nid]
            if not node.type.is_float or get(node.op).derivative is PIECEWISE_CONSTANT:
                self._memo[nid] = None
                continue
            pending.add(nid)
            stack.extend(node.args)
        for nid in sorted(pending):  # ids are in topological order
            if nid not in self._memo:  # a rule's own derive() may have got there first
                self._memo[nid] = self._apply(g.nodes[nid])
        return self._memo[root]

    def _apply(self, node: Node) -> int | None:
        dargs = [self._memo[a] for a in node.args]
        if node.args and all(da is None for da in dargs):
            return None  # nothing it reads varies
        opdef = get(node.op)
        # A hidden op stands for part of what the user wrote (perlin's gradient for perlin): its
        # span is that expression's.
        what = "this expression" if opdef.hidden else f"'{node.op}'"
        rule = _through_expansion if opdef.is_composite else opdef.derivative
        if rule is None:
            raise CompileError(Diagnostic(f"cannot differentiate {what}: '{node.op}' has no derivative rule",
                                          node.span, hint="docs/derivatives.md lists the ops and their rules"))
        outer, self.span = self.span, node.span
        try:
            out = rule(self, node, dargs)
        except DerivativeError as e:
            raise CompileError(Diagnostic(f"cannot differentiate {what}: {e}", node.span)) from None
        finally:
            self.span = outer
        if out is not None:
            t = self.type(out)
            assert t.is_float and t.width == node.type.width, (node.op, t, node.type)
        return out


def _through_expansion(d: Builder, node: Node, dargs: list[int | None]) -> int | None:
    """The derivative of a composite kept whole for its native GLSL: that of its expansion, built
    beside it (the value keeps the native lowering; the derivative reads the expansion's nodes)."""
    return d.derive(expand_node(d.graph, node, node.args))


def _lower(node: Node, arg: int, builders: dict[str, Builder]) -> int:
    """The node replacing ``dx(e)``, ``dy(e)`` or ``filterwidth(e)``, whose ``e`` is ``arg``."""
    for b in builders.values():
        b.span = node.span
    if node.op != "filterwidth":
        b = builders["x" if node.op == "dx" else "y"]
        return b.dense(b.derive(arg), node.type)
    b = builders["x"]  # both build into the same graph
    total = None
    for direction in builders.values():
        da = direction.derive(arg)
        total = b.add(total, None if da is None else b.op("abs", (da,), b.type(da)))
    return b.dense(total, node.type)


def hardware(graph: Graph) -> Graph:
    """The opt-in: keep every ``dx``, ``dy`` and ``filterwidth`` node, marked ``hardware``, for
    the GLSL to compute as ``dFdx``, ``dFdy``, ``fwidth`` of the value (differences across the
    GPU's 2×2 pixel quads).  The interpreter cannot evaluate them (docs/derivatives.md)."""
    out = Graph(params=dict(graph.params), source=graph.source)
    remap: dict[int, int] = {}
    for n in graph.nodes:
        attrs = {**n.attr_dict, "hardware": True} if n.op in LOWERED else n.attr_dict
        remap[n.id] = out.add(n.op, tuple(remap[a] for a in n.args), n.type, n.span, **attrs)
    return graph.rebuild(out.nodes, remap)


def run(graph: Graph, derivatives: str = "analytic") -> Graph:
    """Replace every ``dx``, ``dy`` and ``filterwidth`` node by the IR of the derivative (with
    ``derivatives='hardware'``, mark them for the GPU's differences instead: :func:`hardware`)."""
    if not any(n.op in LOWERED for n in graph.nodes):
        return graph
    if derivatives == "hardware":
        return hardware(graph)
    out = Graph(params=dict(graph.params), source=graph.source)
    builders = {d: Builder(out, d) for d in ("x", "y")}
    remap: dict[int, int] = {}
    diags: list[Diagnostic] = []
    for n in graph.nodes:
        args = tuple(remap.get(a, -1) for a in n.args)
        if -1 in args:
            continue  # it reads a derivative that failed (reported once, below)
        if n.op not in LOWERED:
            remap[n.id] = out.add(n.op, args, n.type, n.span, **n.attr_dict)
            continue
        try:
            remap[n.id] = _lower(n, args[0], builders)
        except CompileError as e:
            for diag in e.diagnostics:
                if n.span is not None and diag.span != n.span:
                    diag.notes.append((f"the derivative is asked for here, by '{n.op}'", n.span))
                if (diag.message, diag.span) not in {(x.message, x.span) for x in diags}:
                    diags.append(diag)
    if diags:
        raise CompileError(diags)
    return graph.rebuild(out.nodes, remap)
