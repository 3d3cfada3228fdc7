"""Editor queries over one document: diagnostics, definitions and references, hover text, the
outline and renames (completion lives in :mod:`texgraph.lsp.completion`).

Everything here speaks the compiler's terms: AST nodes and :class:`Span` positions (1-based lines
and columns, counted in characters, end exclusive); ``server.py`` turns them into LSP messages.  A
document is analysed from the editor's text, not the file on disk, with the document's real path
as the file name, so imports resolve relative to it.  Text that does not parse is still analysed:
the parser keeps every declaration that is well formed, and the queries work on those.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field, fields
from pathlib import Path

from ..diagnostics import SOURCES, CompileError, Diagnostic, Span, normalise_newlines
from ..inputs import INPUTS
from ..lang import scene as scene_ctors
from ..lang import ast
from ..lang.parse import decode_source, keywords, parse_partial
from ..lang.resolve import CONSTANTS, CONSTRUCTORS, Resolver, signature_text
from ..ops.registry import OpDef, OpParam
from ..pipeline import optimise
from ..types import Type

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
# Kinds of definition a rename may change: those the document itself declares.
RENAMEABLE = {"param", "let", "output", "fn", "fn_param", "fn_let"}


@dataclass(eq=False)
class Definition:
    """Something a name can refer to: a declaration of the document or of an imported file, or a
    built-in (op, op parameter, enum choice, input, constant, constructor).  Compared by identity."""

    name: str
    kind: str  # import param let output fn fn_param fn_let input constant op op_param enum constructor
    span: Span | None = None  # the defining name (the file, for an import); None for built-ins
    type: str | None = None  # declared or inferred type
    detail: str = ""  # one line, as it would be declared
    doc: str = ""  # longer text (markdown)
    owner: str | None = None  # the fn or op a parameter, local or enum choice belongs to


@dataclass(frozen=True)
class Occurrence:
    """A place in the document where a name refers to a definition (or defines it)."""

    span: Span
    definition: Definition
    is_definition: bool = False


@dataclass
class Symbol:
    """One entry of the outline."""

    name: str
    kind: str  # a Definition kind
    detail: str
    span: Span  # the whole declaration
    name_span: Span
    children: list[Symbol] = field(default_factory=list)


@dataclass(frozen=True)
class Hover:
    text: str  # markdown
    span: Span


class RenameError(Exception):
    """A rename that cannot be done; the message says why."""


@dataclass
class _FnInfo:
    fn: ast.Fn
    definition: Definition
    params: dict[str, Definition]
    lets: dict[str, Definition]


def contains(span: Span, line: int, col: int) -> bool:
    """Whether the cursor at (line, col) touches ``span``: inside it or just after its end."""
    return (span.line, span.col) <= (line, col) <= (span.end_line, span.end_col)


class Document:
    """One analysed version of a document's text."""

    def __init__(self, text: str, file: str):
        self.text = text
        self.file = file
        self.lines = normalise_newlines(text).split("\n")  # as the compiler counts lines
        self.module, syntax = parse_partial(text, file)
        self.resolver = Resolver()
        self.diagnostics = [self._place(d) for d in self._check(syntax)]
        self.occurrences: list[Occurrence] = []
        self._builtins: dict[tuple, Definition] = {}
        self.top: dict[str, Definition] = {}
        self.decls: dict[int, Definition] = {}  # id(declaration) -> its definition (fns aside)
        self.fns: dict[int, _FnInfo] = {}  # id(ast.Fn) -> its definitions
        self._index()

    # ------------------------------------------------------------------ diagnostics
    def _check(self, syntax: list[Diagnostic]) -> list[Diagnostic]:
        """The diagnostics ``texgraph check`` gives for this text.  The resolver runs even when the
        text has syntax errors (hover and completion need its types), but like ``check`` only the
        syntax errors are reported then."""
        try:
            graph = self.resolver.resolve(self.module)
            found: list[Diagnostic] = []
        except CompileError as e:
            graph, found = None, e.diagnostics
        try:
            # What reading the file as bytes would reject (a NUL, text that is not UTF-8).
            decode_source(self.file, self.text.encode("utf-8", "surrogatepass"))
        except CompileError as e:
            return e.diagnostics
        if syntax:
            return syntax
        if graph is not None:
            found = list(graph.warnings)
            try:
                optimise(graph)
            except CompileError as e:
                found += e.diagnostics
        return found

    def _place(self, d: Diagnostic) -> Diagnostic:
        """A diagnostic in an imported file moves to the import that brings that file in."""
        if d.span is None or d.span.file == self.file:
            return d
        imp = self._import_of(d.span.file)
        where = imp.name_span if imp is not None else Span.point(self.file)
        notes = [(d.message, d.span)] + [(m, s) for m, s in d.notes if s != where]
        return Diagnostic(f"in imported file {d.span}: {d.message}", where, d.severity, d.hint, notes)

    def _import_target(self, d: ast.Import, importer: str) -> Path:
        return (Path(importer).resolve().parent / d.path).resolve()

    def _import_of(self, file: str) -> ast.Import | None:
        """The import of this document that reaches ``file``, directly or through other imports."""
        target = Path(file).resolve()
        for d in self.module.decls:
            if isinstance(d, ast.Import) and target in self._reachable(self._import_target(d, self.file)):
                return d
        return None

    def _reachable(self, start: Path) -> set[Path]:
        seen: set[Path] = set()
        todo = [start]
        while todo:
            p = todo.pop()
            if p in seen:
                continue
            seen.add(p)
            info = self.resolver.modules.get(p)
            if info is not None:
                todo += [self._import_target(d, info.module.path) for d in info.module.decls
                         if isinstance(d, ast.Import)]
        return seen

    # ------------------------------------------------------------------ index
    def _index(self) -> None:
        for d in self.module.decls:
            if isinstance(d, ast.Fn):
                continue
            definition = self.decls[id(d)] = self._decl_definition(d)
            if not isinstance(d, ast.Import):
                self.top.setdefault(d.name, definition)  # the first wins, as in the resolver
            self._occur(d.name_span, definition, True)
        for f in list(self.resolver.fns.values()) + [d for d in self.module.decls if isinstance(d, ast.Fn)]:
            if id(f) not in self.fns:
                # The types of locals matter only where they are shown: in this document.
                self.fns[id(f)] = self._fn_info(f, with_locals=f.name_span.file == self.file)
        for d in self.module.decls:
            if isinstance(d, ast.Param):
                for e in [d.default, *(d.range or ())]:
                    self._walk(e, self._top_lookup)
            elif isinstance(d, (ast.Let, ast.Output)):
                self._walk(d.value, self._top_lookup)
            elif isinstance(d, ast.SceneDecl):
                for e in [*d.call.args, *(k.value for k in d.call.kwargs)]:
                    self._walk(e, self._top_lookup)
            elif isinstance(d, ast.Fn):
                self._index_fn(self.fns[id(d)])
        self.occurrences.sort(key=lambda o: (o.span.line, o.span.col))

    def _occur(self, span: Span, definition: Definition, is_definition: bool = False) -> None:
        self.occurrences.append(Occurrence(span, definition, is_definition))

    def _index_fn(self, info: _FnInfo) -> None:
        f = info.fn
        self._occur(f.name_span, info.definition, True)
        for p in f.params:
            self._occur(p.name_span, info.params[p.name], True)
            if p.default is not None:
                self._walk(p.default, self._top_lookup)  # defaults are evaluated at the top level
        for let in f.lets:
            if info.lets.get(let.name) is not None and info.lets[let.name].span == let.name_span:
                self._occur(let.name_span, info.lets[let.name], True)

        def lookup(name: str) -> Definition | None:
            return info.params.get(name) or info.lets.get(name) or self._builtin_value(name)

        for let in f.lets:
            self._walk(let.value, lookup)
        self._walk(f.body, lookup)

    def _top_lookup(self, name: str) -> Definition | None:
        return self.top.get(name) or self._builtin_value(name)

    def _walk(self, e: ast.Expr | None, lookup) -> None:
        """Record the names used in ``e`` (``lookup`` maps a name to what it means there)."""
        if isinstance(e, ast.Name):
            definition = lookup(e.name)
            if definition is not None:
                self._occur(e.span, definition)
        elif isinstance(e, ast.Call):
            self._walk_call(e, lookup)
        elif e is not None:
            for child in _children(e):
                self._walk(child, lookup)

    def _walk_call(self, e: ast.Call, lookup) -> None:
        callee = self.callee(e.callee)
        if callee is not None:
            self._occur(e.callee_span, callee)
        params = self.call_params(e.callee)
        names = list(params)
        for i, a in enumerate(e.args):
            self._walk_arg(a, params.get(names[i]) if i < len(names) else None, lookup)
        for kw in e.kwargs:
            p = params.get(kw.name)
            if p is not None:
                self._occur(kw.span, p)
            self._walk_arg(kw.value, p, lookup)

    def _walk_arg(self, a: ast.Expr, param: Definition | None, lookup) -> None:
        op = self.resolver.ops.get(param.owner) if param is not None and param.kind == "op_param" else None
        if op is not None and isinstance(a, ast.Name):
            p = next(p for p in op.params if p.name == param.name)
            if p.kind == "enum" and a.name in p.choices:
                self._occur(a.span, self._enum_definition(op, p, a.name))
                return
        self._walk(a, lookup)

    # ------------------------------------------------------------------ definitions
    def source(self, span: Span) -> str:
        """The source text of ``span`` (in this document or in a file the resolver read)."""
        text = self.text if span.file == self.file else SOURCES.texts.get(span.file, "")
        lines = normalise_newlines(text).split("\n")
        if span.line == span.end_line:
            return lines[span.line - 1][span.col - 1:span.end_col - 1] if span.line <= len(lines) else ""
        part = lines[span.line - 1:span.end_line]
        if not part:
            return ""
        part[-1] = part[-1][:span.end_col - 1]
        part[0] = part[0][span.col - 1:]
        return "\n".join(part)

    def _global_type(self, d: ast.Decl) -> str | None:
        nid = self.resolver.memo.get(d.name)
        if nid is not None and self.resolver.decls.get(d.name) is d:
            return self.resolver.graph.nodes[nid].type.name
        declared = getattr(d, "type", None)
        return declared.name if declared is not None else None

    def _decl_definition(self, d: ast.Decl) -> Definition:
        if isinstance(d, ast.Import):
            target = self._import_target(d, self.file)
            found = "" if target.is_file() else " (not found)"
            return Definition(d.path, "import", Span(str(target), 1, 1, 1, 1), None, f'import "{d.path}"',
                              f"{code_span(str(target))}{found}")
        if isinstance(d, ast.SceneDecl):  # camera, light, environment, material, object
            return Definition(d.name, d.kind, d.name_span, None, f"{d.kind} {d.name} = {d.call.callee}(...)")
        kind = type(d).__name__.lower()
        t = self._global_type(d)
        detail = f"{kind} {d.name}" + (f": {t}" if t else "")
        if isinstance(d, ast.Param):
            detail += f" = {self.source(d.default.span)}"
            if d.range is not None:
                detail += f" in [{self.source(d.range[0].span)}, {self.source(d.range[1].span)}]"
        return Definition(d.name, kind, d.name_span, t, detail)

    def _fn_info(self, f: ast.Fn, with_locals: bool) -> _FnInfo:
        def param_text(p: ast.FnParam) -> str:
            return f"{p.name}: {p.type.name}" + (f" = {self.source(p.default.span)}" if p.default else "")

        signature = f"fn {f.name}(" + ", ".join(param_text(p) for p in f.params) + f") -> {f.result.name}"
        definition = Definition(f.name, "fn", f.name_span, f.result.name, signature)
        params = {p.name: Definition(p.name, "fn_param", p.name_span, p.type.name, param_text(p),
                                     f"A parameter of `{f.name}`.", f.name) for p in f.params}
        lets: dict[str, Definition] = {}
        if with_locals:
            types = self.resolver.local_types(f)
            for let in f.lets:
                if let.name not in lets and let.name not in params:
                    t = types.get(let.name)
                    lets[let.name] = Definition(let.name, "fn_let", let.name_span, t and t.name,
                                                f"let {let.name}" + (f": {t}" if t else ""),
                                                f"A local binding of `{f.name}`.", f.name)
        return _FnInfo(f, definition, params, lets)

    def _builtin(self, key: tuple, make) -> Definition:
        if key not in self._builtins:
            self._builtins[key] = make()
        return self._builtins[key]

    def _builtin_value(self, name: str) -> Definition | None:
        """A built-in input or constant."""
        if name in INPUTS:
            t, doc = INPUTS[name]
            return self._builtin(("input", name), lambda: Definition(
                name, "input", None, t.name, f"{name}: {t}", f"Built-in input. {doc}"))
        if name in CONSTANTS:
            return self._builtin(("constant", name), lambda: Definition(
                name, "constant", None, "float", f"{name} = {CONSTANTS[name]!r}", "Built-in constant."))
        return None

    def callee(self, name: str) -> Definition | None:
        """What a call to ``name`` calls: a fn (the document's or an imported one), an op or a
        constructor."""
        f = self.resolver.fns.get(name)
        if f is not None:
            return self.fns[id(f)].definition
        op = self.resolver.ops.get(name)
        if op is not None:
            return self.op_definition(op)
        if name in CONSTRUCTORS:
            return self._builtin(("constructor", name), lambda: Definition(
                name, "constructor", None, name, f"{name}(...) -> {name}",
                f"Builds a {name} from scalars and shorter vectors, in order; one scalar fills every "
                "component."))
        kind = scene_ctors.constructor_kind(name)
        if kind is not None:
            return self._builtin(("scene", name), lambda: Definition(
                name, "constructor", None, kind, scene_ctors.signature(kind, name),
                f"{scene_ctors.DOCS[name]}\n\n*{kind} constructor (docs/scenes.md)*"))
        return None

    def op_definition(self, op: OpDef) -> Definition:
        return self._builtin(("op", op.name), lambda: Definition(
            op.name, "op", None, op.result, signature_text(op), f"{op.doc.strip()}\n\n*{op.family} op*"))

    def call_params(self, name: str) -> dict[str, Definition]:
        """The parameters of what ``name(...)`` calls, in order, by name."""
        f = self.resolver.fns.get(name)
        if f is not None:
            return self.fns[id(f)].params
        op = self.resolver.ops.get(name)
        if op is None:
            kind = scene_ctors.constructor_kind(name)
            if kind is None:
                return {}
            sig = scene_ctors.signature(kind, name)
            return {a.name: self._builtin(("scene_param", name, a.name), lambda a=a: Definition(
                a.name, "scene_param", None, None, a.name, f"An argument of `{sig}`.", name))
                for a in scene_ctors.CONSTRUCTORS[kind][name]}
        return {p.name: self._op_param_definition(op, p) for p in op.params}

    def _op_param_definition(self, op: OpDef, p: OpParam) -> Definition:
        return self._builtin(("op_param", op.name, p.name), lambda: Definition(
            p.name, "op_param", None, p.type, p.describe(), f"A parameter of `{signature_text(op)}`.", op.name))

    def _enum_definition(self, op: OpDef, p: OpParam, choice: str) -> Definition:
        return self._builtin(("enum", op.name, p.name, choice), lambda: Definition(
            choice, "enum", None, None, f"{p.name}: {choice}",
            f"One of {', '.join(f'`{c}`' for c in p.choices)}: the `{p.name}` of `{op.name}`.", op.name))

    # ------------------------------------------------------------------ queries
    def occurrence_at(self, line: int, col: int) -> Occurrence | None:
        """The name under the cursor: one that contains it, else one that ends just before it."""
        touching = [o for o in self.occurrences if contains(o.span, line, col)]
        inside = [o for o in touching if (line, col) < (o.span.end_line, o.span.end_col)]
        return (inside or touching or [None])[0]

    def definition(self, line: int, col: int) -> Span | None:
        """Where the name under the cursor is defined (None for built-ins)."""
        occ = self.occurrence_at(line, col)
        return occ.definition.span if occ is not None else None

    def references(self, line: int, col: int, include_declaration: bool = True) -> list[Span]:
        """Every use of what the name under the cursor refers to, in this document."""
        occ = self.occurrence_at(line, col)
        if occ is None:
            return []
        target = occ.definition
        spans = [o.span for o in self.occurrences
                 if o.definition is target and (include_declaration or not o.is_definition)]
        if include_declaration and target.span is not None and target.span.file != self.file:
            spans.insert(0, target.span)  # declared in an imported file
        return spans

    def hover(self, line: int, col: int) -> Hover | None:
        occ = self.occurrence_at(line, col)
        return Hover(self.describe(occ.definition), occ.span) if occ is not None else None

    def describe(self, d: Definition) -> str:
        """Markdown for a hover: the declaration, its documentation and where it is defined."""
        parts = [code_block(d.detail)]
        if d.doc:
            parts.append(d.doc)
        if d.span is not None and d.kind != "import":
            where = "" if d.span.file == self.file else f"{d.span.file}, "
            parts.append(f"Defined at {where}line {d.span.line}, column {d.span.col}.")
        return "\n\n".join(parts)

    def symbols(self) -> list[Symbol]:
        """The outline: imports, params, lets, outputs and fns (with their parameters and lets)."""
        out = []
        for d in self.module.decls:
            if isinstance(d, ast.Fn):
                info = self.fns[id(d)]
                children = [Symbol(p.name, "fn_param", info.params[p.name].detail,
                                   Span(self.file, p.name_span.line, p.name_span.col,
                                        p.type.span.end_line, p.type.span.end_col), p.name_span)
                            for p in d.params]
                children += [Symbol(let.name, "fn_let", info.lets[let.name].detail if let.name in info.lets
                                    else f"let {let.name}", let.span, let.name_span) for let in d.lets]
                out.append(Symbol(d.name, "fn", info.definition.detail, d.span, d.name_span, children))
            else:
                definition = self.decls[id(d)]
                out.append(Symbol(d.name, definition.kind, definition.detail, d.span, d.name_span))
        return out

    def prepare_rename(self, line: int, col: int) -> tuple[Span, Definition]:
        """The name under the cursor and its definition, if a rename may change it."""
        occ = self.occurrence_at(line, col)
        if occ is None:
            raise RenameError("there is no name here to rename")
        d = occ.definition
        if d.kind not in RENAMEABLE:
            raise RenameError(f"'{d.name}' is built in and cannot be renamed")
        if d.span.file != self.file:
            raise RenameError(f"'{d.name}' is defined in {d.span.file}; rename it there")
        return occ.span, d

    def rename(self, line: int, col: int, new_name: str) -> list[Span]:
        """The spans to replace with ``new_name`` to rename the name under the cursor."""
        _, d = self.prepare_rename(line, col)
        problem = self._name_problem(new_name, d)
        if problem:
            raise RenameError(problem)
        return [o.span for o in self.occurrences if o.definition is d]

    def _name_problem(self, new: str, d: Definition) -> str | None:
        if new == d.name:
            return None
        if not _NAME.fullmatch(new) or "__" in new:
            return f"'{new}' is not a valid name: a letter, then letters, digits and '_' (never '__')"
        if new in keywords():
            return f"'{new}' is a keyword"
        if new in INPUTS or new in CONSTANTS:
            return f"'{new}' is a built-in {'input' if new in INPUTS else 'constant'}"
        if d.kind in ("fn_param", "fn_let"):
            info = next(i for i in self.fns.values() if d in i.params.values() or d in i.lets.values())
            taken = {p.name for p in info.fn.params} | {let.name for let in info.fn.lets}
        else:
            taken = {x.name for x in self.module.decls if not isinstance(x, ast.Import)} | set(self.resolver.fns)
            if d.kind == "fn":
                taken |= set(self.resolver.ops) | CONSTRUCTORS
        if new in taken:
            return f"'{new}' is already defined"
        return None

    # ------------------------------------------------------------------ scopes (for completion)
    def fn_at(self, line: int, col: int) -> ast.Fn | None:
        """The fn whose body holds the cursor.  A fn being edited often does not parse: then it is
        looked for again with the cursor's line left out, or read as the fn's 'return'."""
        for d in self.module.decls:
            if isinstance(d, ast.Fn) and contains(d.span, line, col):
                return d
        # Only the lines between the declarations that parsed around the cursor are parsed again
        # (the others left empty, so lines keep their numbers): a long file is not parsed twice more.
        before = [d.span.end_line for d in self.module.decls if d.span.end_line < line]
        after = [d.span.line for d in self.module.decls if d.span.line > line]
        lo, hi = max(before, default=0), min(after, default=len(self.lines) + 1)
        for stand_in in ("", "return 0"):
            lines = [text if lo < i < hi else "" for i, text in enumerate(self.lines, start=1)]
            if line - 1 < len(lines):
                lines[line - 1] = stand_in
            # Another file name, so the document's text in the source cache stays the editor's.
            module, _ = parse_partial("\n".join(lines), f"{self.file} (edited)")
            for d in module.decls:
                if isinstance(d, ast.Fn) and d.span.line <= line <= d.span.end_line:
                    return d
        return None

    def names_in_scope(self, fn: ast.Fn | None) -> list[Definition]:
        """The names an expression can use: inside ``fn``, its parameters and lets; at the top level,
        every param, let and output; and the built-in inputs and constants."""
        if fn is None:
            names = list(self.top.values())
        else:
            info = self.fns.get(id(fn)) or self._fn_info(fn, with_locals=True)
            names = list(info.params.values()) + list(info.lets.values())
        return names + [self._builtin_value(n) for n in [*INPUTS, *CONSTANTS]]

    def callables(self) -> list[Definition]:
        """Every fn, op and constructor a call can name."""
        names = list(self.resolver.fns) + sorted(self.resolver.ops) + sorted(CONSTRUCTORS)
        return [self.callee(n) for n in names]

    def op(self, name: str) -> OpDef | None:
        """The op that ``name(...)`` calls, if it calls one."""
        return self.resolver.ops.get(name) if name not in self.resolver.fns else None

    def parse_expression(self, text: str) -> ast.Expr | None:
        """``text`` parsed as one expression, or None."""
        module, diags = parse_partial(f"let probe = {text}", "<expression>")
        if diags or len(module.decls) != 1:
            return None
        return module.decls[0].value

    def type_of(self, expr: ast.Expr, fn: ast.Fn | None) -> Type | None:
        """The type of ``expr`` written at the top level or in ``fn``'s body (None if it does not check)."""
        return self.resolver.type_of(expr, fn)


def _longest_backtick_run(text: str) -> int:
    return max((len(m) for m in re.findall(r"`+", text)), default=0)


def code_block(text: str, language: str = "texgraph") -> str:
    """``text`` as a fenced markdown code block whose fence is longer than any run of backticks in
    it, so nothing in it (a fence inside a block comment) can end the block early and let the rest
    render as markdown (links, HTML)."""
    fence = "`" * max(3, _longest_backtick_run(text) + 1)
    return f"{fence}{language}\n{text}\n{fence}"


def code_span(text: str) -> str:
    """``text`` as inline markdown code (the delimiter longer than any backtick run in it)."""
    tick = "`" * (_longest_backtick_run(text) + 1)
    pad = " " if text.startswith("`") or text.endswith("`") else ""
    return f"{tick}{pad}{text}{pad}{tick}"


def _children(e: ast.Expr):
    """The sub-expressions of ``e``, whatever kind of expression it is."""
    for f in fields(e):
        value = getattr(e, f.name)
        for item in value if isinstance(value, (list, tuple)) else [value]:
            if isinstance(item, ast.Expr):
                yield item
            elif isinstance(item, ast.KeywordArg):
                yield item.value
