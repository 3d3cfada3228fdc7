"""Editor queries over one document: diagnostics, definitions and references, hover text, the
outline and renames (completion lives in :mod:`texgraph.lsp.completion`).

Everything here speaks the compiler's terms: AST nodes and :class:`Span` positions (1-based lines
and columns, counted in characters, end exclusive); ``server.py`` turns them into LSP messages.  A
document is analysed from the editor's text, not the file on disk, with the document's real path
as the file name, so imports resolve relative to it.  Text that does not parse is still analysed:
the parser keeps every declaration that is well formed, and the queries work on those.

What a name means is the compiler's answer: the resolver's symbol table
(:class:`texgraph.lang.symbols.SymbolTable`) gives every definition and every use of a name; this
module only words them for the editor (:class:`Entry`).
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

from ..diagnostics import SOURCES, CompileError, Diagnostic, Span, normalise_newlines
from ..inputs import INPUTS
from ..lang import ast
from ..lang import scene as scene_ctors
from ..lang.binding import signature_text
from ..lang.parse import decode_source, keywords, parse_partial
from ..lang.resolve import Resolver
from ..lang.symbols import CONSTANTS, CONSTRUCTORS, Definition, Occurrence, import_target
from ..ops.registry import OpDef
from ..pipeline import optimise
from ..types import Type

_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]*")
# Kinds of definition a rename may change: those the document itself declares.
RENAMEABLE = {"param", "let", "output", "fn", "fn_param", "fn_let"}
SCENE_KINDS = {"camera", "light", "environment", "material", "object"}


@dataclass(frozen=True)
class Entry:
    """A definition as the editor shows it: the symbol table's :class:`Definition` with its text."""

    definition: Definition
    detail: str  # one line, as it would be declared
    doc: str = ""  # longer text (markdown)

    @property
    def name(self) -> str:
        return self.definition.name

    @property
    def kind(self) -> str:
        return self.definition.kind

    @property
    def span(self) -> Span | None:
        return self.definition.span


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
        self.table = self.resolver.symbols
        for d in self.module.decls:
            if isinstance(d, ast.Fn):
                self.resolver.local_types(d)  # the types of its lets, for hover, the outline, completion
        self._entries: dict[int, Entry] = {}

    @property
    def occurrences(self) -> list[Occurrence]:
        """Every definition and use of a name in the document, in source order."""
        return self.table.occurrences

    # ------------------------------------------------------------------ diagnostics
    def _check(self, syntax: list[Diagnostic]) -> list[Diagnostic]:
        """The diagnostics ``texgraph check`` gives for this text.  The resolver runs even when the
        text has syntax errors (its symbol table and types serve every query), but like ``check``
        only the syntax errors are reported then."""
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

    def _import_of(self, file: str) -> ast.Import | None:
        """The import of this document that reaches ``file``, directly or through other imports."""
        target = Path(file).resolve()
        for d in self.module.decls:
            if isinstance(d, ast.Import) and target in self.resolver.imports.reachable(import_target(d, self.file)):
                return d
        return None

    # ------------------------------------------------------------------ the words for a definition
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

    def entry(self, d: Definition) -> Entry:
        """``d`` with the text hover, completion and the outline show for it."""
        e = self._entries.get(id(d))
        if e is None or e.definition is not d:
            e = self._entries[id(d)] = Entry(d, *self._words(d))
        return e

    def _param_text(self, p: ast.FnParam) -> str:
        return f"{p.name}: {p.type.name}" + (f" = {self.source(p.default.span)}" if p.default else "")

    def _words(self, d: Definition) -> tuple[str, str]:
        """The detail line and the documentation of ``d``."""
        k, typed = d.kind, f": {d.type}" if d.type else ""
        if k == "import":
            found = "" if Path(d.span.file).is_file() else " (not found)"
            return f'import "{d.name}"', f"{code_span(d.span.file)}{found}"
        if k in SCENE_KINDS:
            return f"{k} {d.name} = {d.decl.call.callee}(...)", ""
        if k == "param":
            p: ast.Param = d.decl
            detail = f"param {d.name}{typed} = {self.source(p.default.span)}"
            if p.range is not None:
                detail += f" in [{self.source(p.range[0].span)}, {self.source(p.range[1].span)}]"
            return detail, ""
        if k in ("let", "output", "texture"):
            return f"{k} {d.name}{typed}", ""
        if k == "fn":
            f: ast.Fn = d.decl
            return f"fn {f.name}(" + ", ".join(self._param_text(p) for p in f.params) + f") -> {f.result.name}", ""
        if k == "fn_param":
            return self._param_text(d.decl), f"A parameter of `{d.owner}`."
        if k == "fn_let":
            return f"let {d.name}{typed}", f"A local binding of `{d.owner}`."
        if k == "input":
            t, doc = INPUTS[d.name]
            return f"{d.name}: {t}", f"Built-in input. {doc}"
        if k == "constant":
            return f"{d.name} = {CONSTANTS[d.name]!r}", "Built-in constant."
        if k == "constructor" and d.decl is None:
            return f"{d.name}(...) -> {d.name}", (f"Builds a {d.name} from scalars and shorter vectors, in order; "
                                                 "one scalar fills every component.")
        if k == "constructor":  # of a scene declaration; its type is the declaration's kind
            return scene_ctors.signature(d.type, d.name), \
                f"{scene_ctors.DOCS[d.name]}\n\n*{d.type} constructor (docs/scenes.md)*"
        if k == "op":
            op: OpDef = d.decl
            return signature_text(op), f"{op.doc.strip()}\n\n*{op.family} op*"
        if k == "op_param":
            return d.decl.describe(), f"A parameter of `{signature_text(self.table.ops[d.owner])}`."
        if k == "enum":
            p = d.decl
            return f"{p.name}: {d.name}", \
                f"One of {', '.join(f'`{c}`' for c in p.choices)}: the `{p.name}` of `{d.owner}`."
        if k == "scene_param":
            sig = scene_ctors.signature(scene_ctors.constructor_kind(d.owner), d.owner)
            return d.name, f"An argument of `{sig}`."
        if k == "layer":
            return d.decl.signature, d.decl.doc
        return d.name, ""

    # ------------------------------------------------------------------ what a call names
    def _callee(self, name: str) -> Definition | None:
        # Completion does not know whether a call is a scene declaration's, so a scene constructor
        # is what a name means when nothing else is called by it.
        return self.table.callee(name) or self.table.scene_constructor(name)

    def callee(self, name: str) -> Entry | None:
        """What a call to ``name`` calls: a fn (the document's or an imported one), an op, a layer
        call or a constructor."""
        d = self._callee(name)
        return self.entry(d) if d is not None else None

    def call_params(self, name: str) -> dict[str, Entry]:
        """The parameters of what ``name(...)`` calls, in order, by name."""
        d = self._callee(name)
        return {n: self.entry(p) for n, p in self.table.params_of(d).items()} if d is not None else {}

    def op(self, name: str) -> OpDef | None:
        """The op that ``name(...)`` calls, if it calls one."""
        d = self.table.callee(name)
        return d.decl if d is not None and d.kind == "op" else None

    def callables(self) -> list[Entry]:
        """Every fn, op and constructor a call can name."""
        return [self.entry(d) for d in self.table.callables()]

    # ------------------------------------------------------------------ queries
    def occurrence_at(self, line: int, col: int) -> Occurrence | None:
        """The name under the cursor: one that contains it, else one that ends just before it."""
        return self.table.at(line, col)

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
        spans = [o.span for o in self.table.uses(target) if include_declaration or not o.is_definition]
        if include_declaration and target.span is not None and target.span.file != self.file:
            spans.insert(0, target.span)  # declared in an imported file
        return spans

    def hover(self, line: int, col: int) -> Hover | None:
        occ = self.occurrence_at(line, col)
        return Hover(self.describe(occ.definition), occ.span) if occ is not None else None

    def describe(self, d: Definition) -> str:
        """Markdown for a hover: the declaration, its documentation and where it is defined."""
        e = self.entry(d)
        parts = [code_block(e.detail)]
        if e.doc:
            parts.append(e.doc)
        if d.span is not None and d.kind != "import":
            where = "" if d.span.file == self.file else f"{d.span.file}, "
            parts.append(f"Defined at {where}line {d.span.line}, column {d.span.col}.")
        return "\n\n".join(parts)

    def symbols(self) -> list[Symbol]:
        """The outline: imports, params, lets, outputs and fns (with their parameters and lets)."""
        out = []
        for d in self.module.decls:
            if isinstance(d, ast.Fn):
                scope = self.table.fn_scope(d)
                children = [Symbol(p.name, "fn_param", self.entry(scope.params[p.name]).detail,
                                   Span(self.file, p.name_span.line, p.name_span.col,
                                        p.type.span.end_line, p.type.span.end_col), p.name_span)
                            for p in d.params]
                children += [Symbol(let.name, "fn_let", self.entry(scope.lets[let.name]).detail
                                    if let.name in scope.lets else f"let {let.name}", let.span, let.name_span)
                             for let in d.lets]
                out.append(Symbol(d.name, "fn", self.entry(scope.definition).detail, d.span, d.name_span, children))
            else:
                definition = self.table.definition_of(d)
                out.append(Symbol(d.name, definition.kind, self.entry(definition).detail, d.span, d.name_span))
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
        return [o.span for o in self.table.uses(d)]

    def _name_problem(self, new: str, d: Definition) -> str | None:
        if new == d.name:
            return None
        if not _NAME.fullmatch(new) or "__" in new:
            return f"'{new}' is not a valid name: a letter, then letters, digits and '_' (never '__')"
        if new in keywords():
            return f"'{new}' is a keyword"
        if new in INPUTS or new in CONSTANTS:
            return f"'{new}' is a built-in {'input' if new in INPUTS else 'constant'}"
        scope = self.table.fn_scope_of(d)
        if scope is not None:
            taken = {p.name for p in scope.fn.params} | {let.name for let in scope.fn.lets}
        else:
            taken = {x.name for x in self.module.decls if not isinstance(x, ast.Import)} | set(self.table.fns)
            if d.kind == "fn":
                taken |= set(self.table.ops) | CONSTRUCTORS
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

    def names_in_scope(self, fn: ast.Fn | None) -> list[Entry]:
        """The names an expression can use: inside ``fn``, its parameters and lets; at the top level,
        every param, let and output; and the built-in inputs and constants."""
        scope = None
        if fn is not None:
            if not any(d is fn for d in self.module.decls):
                self.resolver.local_types(fn)  # a fn parsed again around the cursor: type its lets
            scope = self.table.fn_scope(fn)
        return [self.entry(d) for d in self.table.visible(scope)]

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
