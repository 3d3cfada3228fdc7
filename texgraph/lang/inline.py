"""Fn inlining: a user ``fn`` has no node of its own; each call builds its body again, with its
parameters bound to the call's argument nodes and its lets resolved on demand in that call's
:class:`Scope`.  Each fn is also checked once on its own (parameters standing for values of their
declared types), so a fn nothing calls is still checked, and recursion is a diagnostic.

Besides a diagnostic, resolving can fail in two ways, defined here: :class:`Poisoned` (quietly:
what failed was reported already) and :class:`Limit` (resolution stops).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from ..diagnostics import CompileError, Diagnostic, Span
from ..types import BY_NAME
from . import ast
from .coerce import as_declared
from .symbols import FnScope, name_problem


class Poisoned(CompileError):
    """A name whose definition already failed: its users fail quietly (no cascade of errors).

    A CompileError without diagnostics, so that code outside the resolver that catches
    CompileError around its calls into it (scene declarations, composites) lets it go quietly too,
    instead of it escaping as an internal exception."""

    def __init__(self) -> None:
        super().__init__([])


class Limit(CompileError):
    """Definitions nest past the resolver's MAX_CHAIN, or the graph grows past its size limit:
    reported once, and resolution stops (every later declaration of the chain would walk it again;
    the graph stays too large)."""


@dataclass
class Scope:
    """Local names of an inlined ``fn`` call (params bound to nodes, lets resolved on demand).
    ``names`` is the fn's scope in the symbol table, which says what a name in its body means."""

    fn: ast.Fn
    names: FnScope
    values: dict[str, int]
    lets: dict[str, ast.Let]
    memo: dict[str, int] = field(default_factory=dict)
    active: list[str] = field(default_factory=list)


class Inliner:
    """The inlining state of one resolution.  ``r`` is the :class:`~texgraph.lang.resolve.Resolver`,
    which evaluates expressions and calls :meth:`inline` through its ``_inline``."""

    def __init__(self, r: Any):
        self.r = r
        self.fn_stack: list[str] = []  # the fns being inlined, outermost first
        self.bad_fns: set[str] = set()  # fns whose body failed: calls to them fail quietly
        # fns whose check passed; while another fn is checked, a call to one of them stands for its
        # result (its declared type) instead of inlining it again, so checking is linear in the
        # fns' sizes (a chain of fns each calling the previous was quadratic)
        self.checked_fns: set[str] = set()
        self.checking = False

    def check(self, f: ast.Fn) -> None:
        """Type-check a fn once with its declared parameter types, even if nothing calls it."""
        g = self.r.graph
        args = []
        for p in f.params:
            t = BY_NAME[p.type.name]
            args.append(g.add("param", (), t, p.name_span, name=f"<{f.name}.{p.name}>"))
        mark = len(g.nodes)
        outer, self.checking = self.checking, True
        try:
            self.r._inline(f, args, f.name_span)
        finally:
            self.checking = outer
        del g.nodes[mark - len(args):]  # a check only: drop what it built
        self.checked_fns.add(f.name)

    def inline(self, f: ast.Fn, args: list[int], call_span: Span) -> int:
        """The node of ``f``'s body with its parameters bound to ``args`` (a call at ``call_span``)."""
        r = self.r
        if f.name in self.bad_fns:
            raise Poisoned()  # its body was already reported
        if self.checking and f.name in self.checked_fns:
            # A checked fn cannot be in a cycle (its check would have failed): its result suffices.
            return r.graph.add("param", (), BY_NAME[f.result.name], call_span, name=f"<{f.name}()>")
        if f.name in self.fn_stack:
            cycle = self.fn_stack[self.fn_stack.index(f.name):]
            self.bad_fns.update(cycle)
            raise CompileError(Diagnostic(f"recursive call: {' -> '.join(cycle + [f.name])}", call_span,
                                          hint="fns are inlined, so they cannot call themselves"))
        r.check_depth(call_span)
        if len(r.graph.nodes) > r.max_nodes:
            raise Limit(Diagnostic(f"the graph grows past {r.max_nodes:,} nodes here", call_span,
                                   hint="fns are inlined at every call: fns that call others "
                                        "several times multiply; use 'let' for shared values"))
        self.fn_stack.append(f.name)
        try:
            scope = Scope(f, r.symbols.fn_scope(f), {p.name: a for p, a in zip(f.params, args)}, self._locals(f))
            nid = r.expr(f.body, scope)
            return as_declared(r.graph, nid, BY_NAME[f.result.name], f.body.span,
                               f"'{f.name}' returns {f.result.name}")
        except (CompileError, Poisoned):
            self.bad_fns.add(f.name)
            raise
        finally:
            self.fn_stack.pop()

    def local(self, scope: Scope, name: str, use: Span) -> int:
        """The node of the let ``name`` of an inlined call (resolved once per call)."""
        if name in scope.memo:
            return scope.memo[name]
        if name in scope.active:
            chain = " -> ".join(scope.active[scope.active.index(name):] + [name])
            raise CompileError(Diagnostic(f"cycle between bindings: {chain}", scope.lets[name].name_span))
        self.r.check_depth(use, len(scope.active))
        scope.active.append(name)
        try:
            let = scope.lets[name]
            nid = self.r.expr(let.value, scope)
            if let.type is not None:
                nid = self.r.declared(nid, let.type, let.value.span, "binding", name)
        finally:
            scope.active.pop()
        scope.memo[name] = nid
        d = scope.names.lets.get(name)
        if d is not None and d.decl is let:
            d.type = self.r.graph.nodes[nid].type.name  # the same in every call: params have their declared types
        return nid

    def _locals(self, f: ast.Fn) -> dict[str, ast.Let]:
        """A fn's lets by name, after checking that its parameter and let names are valid and unique."""
        first: dict[str, Span] = {}
        lets: dict[str, ast.Let] = {}
        for name, span, let in [(p.name, p.name_span, None) for p in f.params] + \
                [(let.name, let.name_span, let) for let in f.lets]:
            if name in first:
                raise CompileError(Diagnostic(f"'{name}' is defined twice", span,
                                              notes=[("first defined here", first[name])]))
            problem = name_problem(name, span)
            if problem is not None:
                raise CompileError(problem)
            first[name] = span
            if let is not None:
                lets[name] = let
        return lets
