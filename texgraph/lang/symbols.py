"""The symbol table: what each name of a file means.  Its definitions (every declaration, fn
parameter and local, and the built-ins a name can refer to), the scopes that see them, and each
use of a name with the definition it refers to (an :class:`Occurrence`).

Scoping is decided here and only here.  The resolver asks :meth:`SymbolTable.lookup` and
:meth:`SymbolTable.callee` what a name means before it gives it a value, and the language server
reads the same table for definitions, references, hover, rename, the outline and completion.

The scopes:

- the top level sees its declarations (params, lets, outputs, textures, scene declarations) in any
  order, and the built-in inputs and constants (which no declaration can redefine);
- a fn body sees its parameters, its lets and the built-ins, nothing of the top level; its
  parameters' defaults are written at the top level;
- a call names a vector constructor, a fn (declared or imported), an op or a layer call, and a
  keyword argument names a parameter of what is called; a scene declaration's call names a
  constructor of its kind;
- an op's enum argument names one of its choices, and a texture argument names a top-level texture,
  wherever the call is written.

:meth:`SymbolTable.index` records the occurrences from the syntax tree alone, so a declaration that
fails to resolve (or a file that does not fully parse) keeps every name it uses.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Callable, Iterator

from ..diagnostics import Diagnostic, Span
from ..inputs import INPUTS
from ..ops.registry import OpDef, OpParam
from . import ast
from . import scene
from .layers import LAYER_CALLS
from .parse import keywords

CONSTANTS = {"pi": math.pi, "tau": 2 * math.pi}
CONSTRUCTORS = {"float", "vec2", "vec3", "vec4", "color", "rgba"}
# Longest name: mangled into GLSL (``tg_frag_<name>``), a name must stay well inside the limits of
# GLSL tools and drivers (ESSL: 1024 characters; moderngl reads uniform names into 256 bytes).
MAX_NAME = 64


@dataclass(eq=False)
class Definition:
    """Something a name can refer to, compared by identity.

    ``kind`` is one of: ``import``, ``param``, ``let``, ``output``, ``texture``, a scene declaration's
    kind (``camera``, ``light``, ``environment``, ``material``, ``object``), ``fn``, ``fn_param``,
    ``fn_let`` (declared in a file), and ``input``, ``constant``, ``constructor``, ``op``,
    ``op_param``, ``enum``, ``layer``, ``scene_param`` (built in)."""

    name: str
    kind: str
    span: Span | None = None  # the defining name (the file's start, for an import); None if built in
    type: str | None = None  # the type's name, declared or as resolved (an op's may be a variable: T)
    # What defines it: the declaration, FnParam or Let; for a built-in its OpDef, OpParam (of an
    # op parameter or an enum choice), LayerCall, or a scene constructor's list of scene.Arg (or
    # that Arg, for its parameter); None for inputs, constants and vector constructors.
    decl: Any = None
    owner: str | None = None  # the fn, op or constructor a parameter, local or choice belongs to


@dataclass(frozen=True)
class Occurrence:
    """A place in the file where a name refers to a definition, or defines it."""

    span: Span
    definition: Definition
    is_definition: bool = False


@dataclass(eq=False)
class FnScope:
    """The names a fn's body sees besides the built-ins: its parameters, then its lets (the
    first of each name; a let named like a parameter is an error, and stands for nothing)."""

    fn: ast.Fn
    definition: Definition
    params: dict[str, Definition]
    lets: dict[str, Definition]


def name_problem(name: str, span: Span) -> Diagnostic | None:
    """Why ``name`` cannot be declared (a built-in, reserved, too long, a keyword), or None."""
    if name in INPUTS or name in CONSTANTS:
        what = "built-in input" if name in INPUTS else "built-in constant"
        return Diagnostic(f"'{name}' is a {what} and cannot be redefined", span)
    if name.startswith("_") or "__" in name:
        return Diagnostic(f"'{name}': names start with a letter and never contain '__'", span,
                          hint="'__' is reserved in GLSL")
    if len(name) > MAX_NAME:
        return Diagnostic(f"'{name[:16]}...' is {len(name)} characters long; names have at most "
                          f"{MAX_NAME}", span, hint="GLSL tools and drivers truncate long names")
    if name in keywords():
        return Diagnostic(f"'{name}' is a keyword and cannot be a name", span,
                          hint=f"choose another name, e.g. '{name}_1'")
    return None


def duplicate(name: str, span: Span, first: Span) -> Diagnostic:
    """The diagnostic of a second definition of ``name``."""
    return Diagnostic(f"'{name}' is defined twice", span, notes=[("first defined here", first)])


def import_target(d: ast.Import, importer: str) -> Path:
    """The file that import ``d`` of the file ``importer`` names (imports are relative to it)."""
    return (Path(importer).resolve().parent / d.path).resolve()


def children(e: ast.Expr) -> Iterator[ast.Expr]:
    """The sub-expressions of ``e``, whatever kind of expression it is."""
    for f in fields(e):
        value = getattr(e, f.name)
        for item in value if isinstance(value, (list, tuple)) else [value]:
            if isinstance(item, ast.Expr):
                yield item
            elif isinstance(item, ast.KeywordArg):
                yield item.value


class SymbolTable:
    """The names of one file being resolved: :meth:`declare` builds its scopes (and reports the
    declarations it refuses), :meth:`index` records the uses.  ``ops`` are the ops a call can name."""

    def __init__(self, ops: dict[str, OpDef]):
        self.ops = ops
        self.declared: dict[str, ast.Decl] = {}  # the top-level values that resolve, by name
        self.fns: dict[str, ast.Fn] = {}  # the fns a call can name: imported and declared
        self.rejected: set[str] = set()  # values whose declaration was refused: their uses fail quietly
        self.rejected_fns: set[str] = set()  # likewise for fns
        self.values: dict[str, Definition] = {}  # the top-level scope (the first declaration of each name)
        self.occurrences: list[Occurrence] = []  # in source order, after index()
        self._decls: dict[int, Definition] = {}  # id(top-level declaration) -> its definition (fns aside)
        self._scopes: dict[int, FnScope] = {}  # id(ast.Fn) -> its scope
        self._scope_of: dict[int, FnScope] = {}  # id(fn_param or fn_let definition) -> its fn's scope
        self._builtins: dict[tuple, Definition] = {}

    # ------------------------------------------------------------------ declarations
    def declare(self, module: ast.Module, imported: dict[str, ast.Fn], diags: list[Diagnostic]) -> None:
        """Enter the declarations of ``module`` (and the fns it imports); the names it refuses
        (invalid, hiding a built-in, defined twice) become diagnostics in ``diags``."""
        self.fns = dict(imported)
        for d in module.decls:
            if isinstance(d, ast.Import):
                self._decls[id(d)] = Definition(d.path, "import", Span(str(import_target(d, module.path)), 1, 1, 1, 1),
                                                decl=d)
                continue
            if isinstance(d, ast.Fn):
                problem = name_problem(d.name, d.name_span)
                if problem is not None:
                    diags.append(problem)
                elif d.name in self.ops or d.name in CONSTRUCTORS:
                    diags.append(Diagnostic(f"fn '{d.name}' would hide the built-in op '{d.name}'",
                                            d.name_span, hint="choose another name"))
                elif (prev := self.fns.get(d.name) or self.declared.get(d.name)) is not None:
                    diags.append(duplicate(d.name, d.name_span, prev.name_span))
                else:
                    self.fns[d.name] = d
                if d.name not in self.fns:
                    self.rejected_fns.add(d.name)  # calls to a rejected fn fail quietly
                continue
            problem = name_problem(d.name, d.name_span)
            if problem is not None:
                diags.append(problem)
                if d.name not in INPUTS and d.name not in CONSTANTS:
                    self.rejected.add(d.name)  # its uses fail quietly: the declaration was reported
            elif (prev := self.declared.get(d.name) or self.fns.get(d.name)) is not None:
                diags.append(duplicate(d.name, d.name_span, prev.name_span))
                if d.name not in self.declared:
                    self.rejected.add(d.name)
            else:
                self.declared[d.name] = d
            kind = d.kind if isinstance(d, ast.SceneDecl) else type(d).__name__.lower()
            declared_type = getattr(d, "type", None)
            definition = Definition(d.name, kind, d.name_span, declared_type.name if declared_type else None, d)
            self._decls[id(d)] = definition
            if d.name not in INPUTS and d.name not in CONSTANTS:  # those always mean the built-in
                self.values.setdefault(d.name, definition)

    def definition_of(self, d: ast.Decl) -> Definition:
        """The definition that top-level declaration ``d`` of the declared file makes."""
        return self.fn_scope(d).definition if isinstance(d, ast.Fn) else self._decls[id(d)]

    def fn_scope(self, f: ast.Fn) -> FnScope:
        """The scope of ``f``'s body (made on first use: for a fn of the file or of an import, or
        one parsed on its own, as an editor does for a fn being written)."""
        s = self._scopes.get(id(f))
        if s is not None and s.fn is f:
            return s
        params: dict[str, Definition] = {}
        for p in f.params:
            params.setdefault(p.name, Definition(p.name, "fn_param", p.name_span, p.type.name, p, f.name))
        lets: dict[str, Definition] = {}
        for let in f.lets:
            if let.name not in lets and let.name not in params:
                lets[let.name] = Definition(let.name, "fn_let", let.name_span,
                                            let.type.name if let.type else None, let, f.name)
        s = FnScope(f, Definition(f.name, "fn", f.name_span, f.result.name, f), params, lets)
        self._scopes[id(f)] = s
        for d in [*params.values(), *lets.values()]:
            self._scope_of[id(d)] = s
        return s

    def fn_scope_of(self, d: Definition) -> FnScope | None:
        """The scope a fn parameter or local belongs to (None for any other definition)."""
        return self._scope_of.get(id(d))

    # ------------------------------------------------------------------ what a name means
    def lookup(self, name: str, scope: FnScope | None = None) -> Definition | None:
        """What the value ``name`` refers to at the top level (``scope`` None) or in a fn's body."""
        if scope is not None:
            d = scope.params.get(name) or scope.lets.get(name)
        else:
            d = self.values.get(name)
        return d or self.builtin_value(name)

    def visible(self, scope: FnScope | None = None) -> list[Definition]:
        """Every value an expression can name at the top level (``scope`` None) or in a fn's body."""
        names = list(self.values.values()) if scope is None else [*scope.params.values(), *scope.lets.values()]
        return names + [self.builtin_value(n) for n in [*INPUTS, *CONSTANTS]]

    def builtin_value(self, name: str) -> Definition | None:
        """The built-in input or constant ``name``, or None."""
        if name in INPUTS:
            return self._builtin(("input", name), lambda: Definition(name, "input", type=INPUTS[name][0].name))
        if name in CONSTANTS:
            return self._builtin(("constant", name), lambda: Definition(name, "constant", type="float"))
        return None

    def callee(self, name: str) -> Definition | None:
        """What a call ``name(...)`` in an expression calls: a vector constructor, a fn, an op or a
        layer call, in that order; None for anything else."""
        if name in CONSTRUCTORS:
            return self._builtin(("constructor", name), lambda: Definition(name, "constructor", type=name))
        f = self.fns.get(name)
        if f is not None:
            return self.fn_scope(f).definition
        op = self.ops.get(name)
        if op is not None:
            return self._builtin(("op", name, id(op)), lambda: Definition(name, "op", type=op.result, decl=op))
        layer = LAYER_CALLS.get(name)
        if layer is not None:
            return self._builtin(("layer", name), lambda: Definition(name, "layer", decl=layer))
        return None

    def scene_constructor(self, name: str, kind: str | None = None) -> Definition | None:
        """The constructor ``name`` of the scene declarations of ``kind`` (of any kind, for None)."""
        kind = kind or scene.constructor_kind(name)
        args = scene.CONSTRUCTORS.get(kind, {}).get(name) if kind else None
        if args is None:
            return None
        return self._builtin(("scene", kind, name), lambda: Definition(name, "constructor", type=kind, decl=args))

    def params_of(self, callee: Definition) -> dict[str, Definition]:
        """The parameters of what a call names, in order, by name ({} for a layer call, whose
        arguments are checked as it expands, and for a vector constructor)."""
        if callee.kind == "fn":
            return self.fn_scope(callee.decl).params
        if callee.kind == "op":
            op = callee.decl
            return {p.name: self._builtin(("op_param", op.name, id(op), p.name), lambda p=p: Definition(
                p.name, "op_param", type=p.type, decl=p, owner=op.name)) for p in op.params}
        if callee.kind == "constructor" and callee.decl is not None:
            return {a.name: self._builtin(("scene_param", callee.name, a.name), lambda a=a: Definition(
                a.name, "scene_param", decl=a, owner=callee.name)) for a in callee.decl}
        return {}

    def callables(self) -> list[Definition]:
        """Every fn, op and vector constructor a call can name (fns in their order, then ops and
        constructors by name)."""
        return [self.callee(n) for n in [*self.fns, *sorted(self.ops), *sorted(CONSTRUCTORS)]]

    def _enum(self, op: str, p: OpParam, choice: str) -> Definition:
        return self._builtin(("enum", op, p.name, choice), lambda: Definition(choice, "enum", decl=p, owner=op))

    def _builtin(self, key: tuple, make: Callable[[], Definition]) -> Definition:
        """One definition per built-in, so that references can compare them by identity."""
        if key not in self._builtins:
            self._builtins[key] = make()
        return self._builtins[key]

    # ------------------------------------------------------------------ occurrences
    def index(self, module: ast.Module) -> None:
        """Record every definition and use of a name in ``module`` (entered with :meth:`declare`)."""
        self.occurrences = []
        for d in module.decls:
            if not isinstance(d, ast.Fn):
                self._occur(d.name_span, self.definition_of(d), True)
        for d in module.decls:
            if isinstance(d, ast.Param):
                for e in [d.default, *(d.range or ())]:
                    self._walk(e, None)
            elif isinstance(d, (ast.Let, ast.Output)):
                self._walk(d.value, None)
            elif isinstance(d, ast.SceneDecl):
                self._walk_call(d.call, None, self.scene_constructor(d.call.callee, d.kind))
            elif isinstance(d, ast.Fn):
                self._index_fn(self.fn_scope(d))
        self.occurrences.sort(key=lambda o: (o.span.line, o.span.col))

    def at(self, line: int, col: int) -> Occurrence | None:
        """The occurrence under a cursor at (line, col): one that contains it, else one that ends
        just before it."""
        touching = [o for o in self.occurrences if _touches(o.span, line, col)]
        inside = [o for o in touching if (line, col) < (o.span.end_line, o.span.end_col)]
        return (inside or touching or [None])[0]

    def uses(self, d: Definition) -> list[Occurrence]:
        """The occurrences of ``d`` (its definition's among them, when it is in this file)."""
        return [o for o in self.occurrences if o.definition is d]

    def _occur(self, span: Span, definition: Definition, is_definition: bool = False) -> None:
        self.occurrences.append(Occurrence(span, definition, is_definition))

    def _index_fn(self, s: FnScope) -> None:
        f = s.fn
        self._occur(f.name_span, s.definition, True)
        for p in f.params:
            self._occur(p.name_span, s.params[p.name], True)
            if p.default is not None:
                self._walk(p.default, None)  # defaults are evaluated at the top level
        for let in f.lets:
            d = s.lets.get(let.name)
            if d is not None and d.decl is let:
                self._occur(let.name_span, d, True)
        for let in f.lets:
            self._walk(let.value, s)
        self._walk(f.body, s)

    def _walk(self, e: ast.Expr | None, scope: FnScope | None) -> None:
        """Record the names used in ``e``, written in ``scope`` (None: the top level)."""
        if isinstance(e, ast.Name):
            d = self.lookup(e.name, scope)
            if d is not None:
                self._occur(e.span, d)
        elif isinstance(e, ast.Call):
            self._walk_call(e, scope, self.callee(e.callee))
        elif e is not None:
            for child in children(e):
                self._walk(child, scope)

    def _walk_call(self, e: ast.Call, scope: FnScope | None, callee: Definition | None) -> None:
        if callee is not None:
            self._occur(e.callee_span, callee)
        params = self.params_of(callee) if callee is not None else {}
        names = list(params)
        for i, a in enumerate(e.args):
            self._walk_arg(a, params.get(names[i]) if i < len(names) else None, scope)
        for kw in e.kwargs:
            p = params.get(kw.name)
            if p is not None:
                self._occur(kw.span, p)
            self._walk_arg(kw.value, p, scope)

    def _walk_arg(self, a: ast.Expr, param: Definition | None, scope: FnScope | None) -> None:
        if param is not None and param.kind == "op_param" and isinstance(a, ast.Name):
            p: OpParam = param.decl
            if p.kind == "enum" and a.name in p.choices:
                self._occur(a.span, self._enum(param.owner, p, a.name))
                return
            if p.kind == "texture":
                scope = None  # the resolver looks a texture up among the top-level declarations
        self._walk(a, scope)


def _touches(span: Span, line: int, col: int) -> bool:
    return (span.line, span.col) <= (line, col) <= (span.end_line, span.end_col)
