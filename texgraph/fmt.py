"""The formatter: the canonical layout of a ``.tg`` file, printed from its syntax tree, comments kept.

Canonical style: one declaration per line, at most one blank line kept between declarations,
4-space indentation in ``fn`` bodies, spaces around binary operators, only the parentheses that
precedence needs (the grammar's, ``grammar/texgraph.lark``), ``name: value`` keyword arguments
(after the positional ones), colour literals in lower case, numbers exactly as written (``1`` is an
int, ``1.0`` a float).  A call, list or vector that does not fit in :data:`WIDTH` columns is broken
one item per line with a trailing comma; a call whose last argument is a list (a ramp's stops)
keeps its head on the first line when that fits.

Comments stay where they were relative to the code: a comment on its own line is printed on its
own line before what follows it; one after code on the same line stays at the end of that line
(``//``) or just after that code (``/* */``); a ``/* */`` comment right before an item on its line
stays before it.  A comment inside an expression where no line can break (``a + /* c */ b``)
moves to before its item or declaration.

Formatting never changes meaning: :func:`format_text` re-parses what it prints and checks the
syntax tree is the same, so a formatter bug can never silently rewrite a file.
"""
from __future__ import annotations

import dataclasses
import re
import sys
from bisect import bisect_right
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from .diagnostics import SOURCES, CompileError, Diagnostic, Span, normalise_newlines
from .io.inputs import InputError, read_stream
from .lang import ast
from .lang.parse import decode_source, parse_text, read_source, recursion_headroom
from .layout import BREAK_PARENT, HARD, LINE, SOFT, Choice, Doc, Group, IfBreak, Indent, LineSuffix, render

WIDTH = 100

Pos = tuple[int, int]  # (line, column), 1-based, as in spans

# Binding strength, loosest first, as the grammar's expression rules nest.
_SELECT, _OR, _AND, _NOT, _COMPARE, _SUM, _PRODUCT, _UNARY, _POSTFIX, _ATOM = range(10)
_BINARY = {"or": _OR, "and": _AND, "+": _SUM, "-": _SUM, "*": _PRODUCT, "/": _PRODUCT, "%": _PRODUCT}
_COMPARISONS = {"==", "!=", "<", "<=", ">", ">="}


def _start(span: Span) -> Pos:
    return (span.line, span.col)


def _end(span: Span) -> Pos:
    return (span.end_line, span.end_col)


@dataclass(frozen=True)
class _Comment:
    text: str
    start: Pos
    end: Pos

    @property
    def is_line(self) -> bool:
        return self.text.startswith("//")

    @property
    def inline(self) -> bool:
        """A ``/* */`` comment on one line: it can sit between code on a line."""
        return not self.is_line and "\n" not in self.text


@dataclass
class _Slot:
    """The comments that belong to one item of a block or a bracketed list."""

    leading: list[tuple[_Comment, bool]] = field(default_factory=list)  # (comment, stays inline)
    inner: list[_Comment] = field(default_factory=list)  # inside the item's span
    trailing: list[_Comment] = field(default_factory=list)


@dataclass
class _Item:
    """An item of a block (declarations, a fn body) or a bracketed list, in source order."""

    start: Pos
    end: Pos
    build: Callable[[list[_Comment]], tuple[Doc, list[_Comment]]]  # inner comments -> doc, unplaced


def _attach(items: list[_Item], comments: list[_Comment], block: bool) -> tuple[list[_Slot], list[_Comment]]:
    """Give each comment to an item: inside it, trailing the item it follows on that item's last
    line, or leading the next item; what follows the last item on later lines is returned apart.
    In a ``block`` (one item per line) leading comments always take their own line."""
    slots = [_Slot() for _ in items]
    ends = [it.end for it in items]
    rest: list[_Comment] = []
    for c in comments:
        i = bisect_right(ends, c.start)  # the first item that ends after the comment starts
        if i < len(items) and items[i].start <= c.start:
            slots[i].inner.append(c)
            continue
        prev = items[i - 1] if i > 0 else None
        nxt = items[i] if i < len(items) else None
        on_prev_line = prev is not None and c.start[0] == prev.end[0]
        if not block and c.inline and nxt is not None and nxt.start[0] == c.end[0]:
            slots[i].leading.append((c, True))
        elif on_prev_line:
            slots[i - 1].trailing.append(c)
        elif nxt is not None:
            slots[i].leading.append((c, False))
        else:
            rest.append(c)
    return slots, rest


def _inside(comments: list[_Comment], start: Pos, end: Pos) -> list[_Comment]:
    return [c for c in comments if start <= c.start and c.end <= end]


def _trailing_doc(slot: _Slot) -> list[Doc]:
    """A slot's trailing comments, to print after the item and its separator: a ``//`` comment at
    the end of the line (breaking the list it is in), a ``/* */`` comment right there."""
    out: list[Doc] = []
    for c in slot.trailing:
        out += [LineSuffix("  " + c.text), BREAK_PARENT] if c.is_line else [" " + c.text]
    return out


def _precedence(e: ast.Expr) -> int:
    if isinstance(e, ast.Select):
        return _SELECT
    if isinstance(e, ast.Binary):
        return _COMPARE if e.op in _COMPARISONS else _BINARY[e.op]
    if isinstance(e, ast.Unary):
        return _NOT if e.op == "not" else _UNARY
    if isinstance(e, (ast.Swizzle, ast.Call)):
        return _POSTFIX
    return _ATOM


class _Printer:
    """Builds the layout document of one module."""

    def __init__(self, text: str, module: ast.Module):
        self.module = module
        self.comments = [_Comment(_clean(c.text), _start(c.span), _end(c.span)) for c in module.comments]
        # The source with comments blanked out, for finding brackets the tree does not record.
        self.line_starts = [0] + [m.end() for m in re.finditer("\n", text)]
        code = list(text)
        for c in module.comments:
            for i in range(self._offset(_start(c.span)), self._offset(_end(c.span))):
                if code[i] != "\n":
                    code[i] = " "
        self.code = "".join(code)

    def _offset(self, pos: Pos) -> int:
        return self.line_starts[pos[0] - 1] + pos[1] - 1

    def _pos(self, offset: int) -> Pos:
        line = bisect_right(self.line_starts, offset)
        return (line, offset - self.line_starts[line - 1] + 1)

    def _next_char(self, after: Pos, char: str) -> Pos:
        """Where ``char`` is, the first code after ``after`` (it must be there: the file parsed)."""
        i = self._offset(after)
        while self.code[i] != char:
            i += 1
        return self._pos(i)

    # ------------------------------------------------------------------ blocks

    def module_doc(self) -> Doc:
        items = [_Item(_start(d.span), _end(d.span), lambda inner, d=d: self.decl(d, inner))
                 for d in self.module.decls]
        return self.block(items, self.comments)

    def block(self, items: list[_Item], comments: list[_Comment]) -> list[Doc]:
        """Items one per line, comments on their lines, at most one blank line kept between them."""
        slots, rest = _attach(items, comments, block=True)
        out: list[Doc] = []
        last_line = 0  # the source line the previous element ended on

        def element(start: Pos, end_line: int, *lines: Doc) -> None:
            nonlocal last_line
            if out:
                out.append(HARD)
                if start[0] - last_line > 1:
                    out.append(HARD)
            out.extend(x for k, line in enumerate(lines) for x in ([HARD, line] if k else [line]))
            last_line = end_line

        for item, slot in zip(items, slots):
            for c, _ in slot.leading:
                element(c.start, c.end[0], c.text)
            doc, unplaced = item.build(slot.inner)
            end_line = max([item.end[0]] + [c.end[0] for c in slot.trailing])
            # Comments from inside an expression go on their own lines before it.
            element(item.start, end_line, *[c.text for c in unplaced], [doc, *_trailing_doc(slot)])
        for c in rest:
            element(c.start, c.end[0], c.text)
        return out

    # ------------------------------------------------------------------ declarations

    def decl(self, d: ast.Decl, comments: list[_Comment]) -> tuple[Doc, list[_Comment]]:
        if isinstance(d, ast.Fn):
            return self.fn(d, comments)
        if isinstance(d, ast.Import):
            return f'import "{d.path}"', comments
        if isinstance(d, ast.Texture):
            return self.texture(d, comments)
        if isinstance(d, ast.Param):
            head = f"param {d.name}: {d.type.name} = "
            value = d.default
        elif isinstance(d, ast.SceneDecl):
            head = f"{d.kind} {d.name} = "
            value = d.call
        else:
            assert isinstance(d, (ast.Let, ast.Output))
            keyword = "let" if isinstance(d, ast.Let) else "output"
            head = f"{keyword} {d.name}{f': {d.type.name}' if d.type is not None else ''} = "
            value = d.value
        mine = _inside(comments, _start(value.span), _end(value.span))
        doc, unplaced = self.expr(value, mine)
        rest = [c for c in comments if c not in mine]
        out: list[Doc] = [head, doc]
        if isinstance(d, ast.Param) and d.range is not None:
            in_range = [c for c in rest if c.start >= _end(value.span)]
            rest = [c for c in rest if c not in in_range]
            items = [self._expr_item(x) for x in d.range]
            out += [" in ", self.seq("[", items, "]", in_range, trailing_comma=False)]
        return out, sorted(rest + unplaced, key=lambda c: c.start)

    def texture(self, d: ast.Texture, comments: list[_Comment]) -> tuple[Doc, list[_Comment]]:
        """``texture name: kind = "path"`` and its settings, a bracketed list like a call's."""
        head = f'texture {d.name}: {d.kind} = "{d.path}"'
        if not d.settings:
            return head, comments
        after = [c for c in comments if c.start >= _end(d.path_span)]
        items = [self._setting_item(st) for st in d.settings]
        return [head, " ", self.seq("(", items, ")", after)], [c for c in comments if c not in after]

    def _setting_item(self, st: ast.TextureSetting) -> _Item:
        if st.value is None:
            text = st.name
        elif isinstance(st.value, tuple):  # one mode per axis
            text = f"{st.name}: ({', '.join(st.value)})"
        elif st.name == "colorspace" or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", st.value):
            text = f'{st.name}: "{st.value}"'
        else:
            text = f"{st.name}: {st.value}"
        return _Item(_start(st.span), _end(st.value_span or st.span), lambda inner: (text, inner))

    def fn(self, f: ast.Fn, comments: list[_Comment]) -> tuple[Doc, list[_Comment]]:
        brace = self._next_char(_end(f.result.span), "{")
        params_region = [c for c in comments if _end(f.name_span) <= c.start and c.end <= _start(f.result.span)]
        header = [c for c in comments if c.end <= brace and c not in params_region]
        body = [c for c in comments if c.start > brace]
        items = [self._let_item(let) for let in f.lets]
        items.append(_Item(_start(f.body.span), _end(f.body.span),
                           lambda inner: self._return(f.body, inner)))
        # A comment after '{' on its line, before the first statement, stays after the '{'.
        on_brace_line = [c for c in body if c.start[0] == brace[0] and c.end <= items[0].start
                         and items[0].start[0] != brace[0]]
        body = [c for c in body if c not in on_brace_line]
        params = [self._fn_param_item(p) for p in f.params]
        doc: list[Doc] = [f"fn {f.name}", self.seq("(", params, ")", params_region), f" -> {f.result.name} {{"]
        doc += _trailing_doc(_Slot(trailing=on_brace_line))
        doc += [Indent([HARD, self.block(items, body)]), HARD, "}"]
        return doc, header

    def _let_item(self, let: ast.Let) -> _Item:
        return _Item(_start(let.span), _end(let.span), lambda inner: self.decl(let, inner))

    def _return(self, e: ast.Expr, comments: list[_Comment]) -> tuple[Doc, list[_Comment]]:
        doc, unplaced = self.expr(e, comments)
        return ["return ", doc], unplaced

    def _fn_param_item(self, p: ast.FnParam) -> _Item:
        end = _end(p.default.span) if p.default is not None else _end(p.type.span)

        def build(inner: list[_Comment]) -> tuple[Doc, list[_Comment]]:
            doc: list[Doc] = [f"{p.name}: {p.type.name}"]
            unplaced = inner
            if p.default is not None:
                mine = _inside(inner, _start(p.default.span), _end(p.default.span))
                value, lost = self.expr(p.default, mine)
                doc += [" = ", value]
                unplaced = [c for c in inner if c not in mine] + lost
            return doc, unplaced

        return _Item(_start(p.name_span), end, build)

    # ------------------------------------------------------------------ bracketed lists

    def _expr_item(self, e: ast.Expr) -> _Item:
        return _Item(_start(e.span), _end(e.span), lambda inner: self.expr(e, inner))

    def _kwarg_item(self, kw: ast.KeywordArg) -> _Item:
        def build(inner: list[_Comment]) -> tuple[Doc, list[_Comment]]:
            mine = _inside(inner, _start(kw.value.span), _end(kw.value.span))
            value, lost = self.expr(kw.value, mine)
            return [f"{kw.name}: ", value], [c for c in inner if c not in mine] + lost

        return _Item(_start(kw.span), _end(kw.value.span), build)

    def seq(self, open_: str, items: list[_Item], close: str, comments: list[_Comment],
            order: list[int] | None = None, hug: Callable[[list[_Comment]], Doc] | None = None,
            trailing_comma: bool = True) -> Doc:
        """``open item, item, ... close``: flat if it fits, else one item per line with a trailing
        comma (where the grammar allows one).  ``items`` are in source order; ``order`` is the
        order to print them in.  ``hug`` builds the last item with its own brackets broken, for
        the layout ``f(a, [`` ... ``])``, used when the head fits on the first line."""
        slots, rest = _attach(items, comments, block=False)
        order = order if order is not None else list(range(len(items)))
        if not items:
            if all(c.inline for c in rest):
                return [open_, " ".join(c.text for c in rest), close]
            return [open_, Indent([x for c in rest for x in (HARD, c.text)]), HARD, close]
        docs = []
        for i in order:
            slot = slots[i]
            parts: list[Doc] = []
            doc, unplaced = items[i].build(slot.inner)
            leading = slot.leading + [(c, c.inline) for c in unplaced]
            # A comment stays on the item's line only if every comment after it does too.
            for k, (c, inline) in enumerate(leading):
                inline = all(keep for _, keep in leading[k:])
                parts += [c.text, " "] if inline else [c.text, HARD]
            docs.append(([*parts, doc], _trailing_doc(slot)))
        body: list[Doc] = [SOFT]
        for k, (doc, after_sep) in enumerate(docs):
            last = k == len(docs) - 1
            body += [doc, (IfBreak(",") if trailing_comma else "") if last else ",", *after_sep]
            if not last:
                body.append(LINE)
        for c in rest:
            body += [HARD, c.text]
        contents = [open_, Indent(body), SOFT, close]
        plain = all(not s.leading and not s.trailing for s in slots) and not rest
        head_clean = all(not slots[i].inner for i in order[:-1])
        if hug is None or not (plain and head_clean):
            return Group(contents)
        head = [x for doc, _ in docs[:-1] for x in (doc, ", ")]
        hugged = [open_, *head, hug(slots[order[-1]].inner), close]
        return Choice([contents, hugged, contents])

    # ------------------------------------------------------------------ expressions

    def expr(self, e: ast.Expr, comments: list[_Comment]) -> tuple[Doc, list[_Comment]]:
        """The document of ``e`` and the comments inside it that no list inside it could place."""
        if isinstance(e, ast.Number):
            return e.text, comments
        if isinstance(e, ast.HexColor):
            return e.text.lower(), comments
        if isinstance(e, ast.Bool):
            return ("true" if e.value else "false"), comments
        if isinstance(e, ast.String):
            return f'"{e.text}"', comments
        if isinstance(e, ast.Name):
            return e.name, comments
        if isinstance(e, ast.Vector):
            return self.seq("(", [self._expr_item(x) for x in e.items], ")", comments), []
        if isinstance(e, ast.ListExpr):
            return self.seq("[", [self._expr_item(x) for x in e.items], "]", comments), []
        if isinstance(e, ast.Call):
            return self.call(e, comments), []
        if isinstance(e, ast.Swizzle):
            # A number needs brackets: '1.x' would read as the number '1.' then 'x'.
            need = _ATOM + 1 if isinstance(e.base, ast.Number) else _POSTFIX
            base, lost = self.child(e.base, need, comments)
            return [base, "." + e.members], self._rest(comments, [e.base]) + lost
        if isinstance(e, ast.Unary):
            operand, lost = self.child(e.operand, _NOT if e.op == "not" else _UNARY, comments)
            return ["not " if e.op == "not" else "-", operand], self._rest(comments, [e.operand]) + lost
        if isinstance(e, ast.Binary):
            p = _precedence(e)
            if p == _COMPARE:  # comparisons do not chain: both sides are sums
                lp, rp = _SUM, _SUM
            else:
                lp, rp = p, p + 1  # left-associative
            left, lost_l = self.child(e.left, lp, comments)
            right, lost_r = self.child(e.right, rp, comments)
            return [left, f" {e.op} ", right], self._rest(comments, [e.left, e.right]) + lost_l + lost_r
        if isinstance(e, ast.Select):
            parts = []
            lost: list[_Comment] = self._rest(comments, [e.cond, e.then, e.otherwise])
            for sub in (e.cond, e.then, e.otherwise):
                doc, l = self.child(sub, _SELECT, comments)
                parts.append(doc)
                lost += l
            return ["if ", parts[0], " then ", parts[1], " else ", parts[2]], lost
        raise AssertionError(f"unhandled expression {e!r}")  # pragma: no cover

    def child(self, e: ast.Expr, need: int, comments: list[_Comment]) -> tuple[Doc, list[_Comment]]:
        """``e`` (given the comments inside it), bracketed when it binds looser than ``need``."""
        doc, lost = self.expr(e, _inside(comments, _start(e.span), _end(e.span)))
        return (["(", doc, ")"] if _precedence(e) < need else doc), lost

    @staticmethod
    def _rest(comments: list[_Comment], children: list[ast.Expr]) -> list[_Comment]:
        """The comments in none of ``children``."""
        return [c for c in comments
                if not any(_start(x.span) <= c.start and c.end <= _end(x.span) for x in children)]

    def call(self, e: ast.Call, comments: list[_Comment]) -> Doc:
        items = [self._expr_item(a) for a in e.args] + [self._kwarg_item(k) for k in e.kwargs]
        printed = list(range(len(items)))  # positional first, then keywords, as the tree has them
        by_source = sorted(printed, key=lambda i: items[i].start)
        source_items = [items[i] for i in by_source]
        order = [by_source.index(i) for i in printed]
        hug = None
        if items:
            last = (e.args + e.kwargs)[-1]
            value = last.value if isinstance(last, ast.KeywordArg) else last
            # Only a list whose item holds no comment outside the list can be hugged.
            if isinstance(value, ast.ListExpr) and all(
                    _start(value.span) <= c.start and c.end <= _end(value.span)
                    for c in _inside(comments, items[-1].start, items[-1].end)):
                hug = self._hugged(last, value)
        return [e.callee, self.seq("(", source_items, ")", comments, order, hug)]

    def _hugged(self, last: ast.Expr | ast.KeywordArg, value: ast.ListExpr) -> Callable[[list[_Comment]], Doc]:
        """Builds a call's last argument, the list ``value``, with the list broken."""
        def build(inner: list[_Comment]) -> Doc:
            lst = self.seq("[", [self._expr_item(x) for x in value.items], "]", inner)
            forced = Group(lst.contents, breaks=True) if isinstance(lst, Group) else lst
            return [f"{last.name}: ", forced] if isinstance(last, ast.KeywordArg) else forced

        return build


def _clean(text: str) -> str:
    """A comment's text as printed: line endings normalised, a ``//`` comment right-trimmed."""
    text = text.replace("\r\n", "\n")
    return text.rstrip() if text.startswith("//") else text


def _shape(node):
    """A syntax tree without its spans (and colours in lower case): what formatting must keep."""
    if isinstance(node, ast.HexColor):
        return ("HexColor", node.text.lower())
    if dataclasses.is_dataclass(node):
        return (type(node).__name__,) + tuple(
            _shape(getattr(node, f.name)) for f in dataclasses.fields(node)
            if not f.name.endswith(("span", "spans")))
    if isinstance(node, (list, tuple)):
        return tuple(_shape(x) for x in node)
    return node


def format_text(text: str, file: str = "<input>", width: int = WIDTH) -> str:
    """The canonical layout of ``text`` (lines broken to fit ``width`` columns where they can);
    raises :class:`CompileError` if it does not parse."""
    text = normalise_newlines(text)  # a lone '\r' ends a line, as the parser reads it
    module = parse_text(text, file)
    with recursion_headroom():  # the printer walks the tree recursively, as deep as it may nest
        out = render(_Printer(text, module).module_doc(), width)
    out = out + "\n" if out else ""
    try:
        again = parse_text(out, file)
    except CompileError:
        again = None
    finally:
        SOURCES.add(file, text)  # diagnostics quote the file as it is, not as printed
    kept = [_clean(c.text) for c in module.comments]
    with recursion_headroom():
        same = again is not None and _shape(again.decls) == _shape(module.decls)
    if not same or \
            sorted(c.text for c in again.comments) != sorted(kept):
        raise AssertionError(f"formatting {file} would change it; please report this file")
    return out


def expand(paths: list[str]) -> list[str]:
    """The files named, and every ``.tg`` file under the folders named (sorted); ``-`` is kept."""
    out: list[str] = []
    for p in paths:
        if p != "-" and Path(p).is_dir():
            out += sorted(str(f) for f in Path(p).rglob("*.tg") if f.is_file())
        else:
            out.append(p)
    return out


def format_bytes(data: bytes, name: str) -> str:
    """The canonical text of a file's bytes (UTF-8); raises CompileError for one that is invalid."""
    return format_text(decode_source(name, data), name)


def read_stdin() -> bytes:
    """Standard input's bytes (``fmt -``), up to the input limit (:mod:`texgraph.io.inputs`)."""
    try:
        return read_stream(sys.stdin.buffer)
    except InputError as e:
        raise CompileError(Diagnostic(f"cannot read '<stdin>': {e.message}", None, hint=e.hint)) from None


def format_file(path: str | Path) -> tuple[bytes, str]:
    """A file's bytes and its canonical text; unreadable or invalid files raise CompileError."""
    name = str(path)
    data = read_source(path, name)
    return data, format_bytes(data, name)
