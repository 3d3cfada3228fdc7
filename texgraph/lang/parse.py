"""Source text to AST: lark's LALR parser, named syntax errors and statement-level recovery."""
from __future__ import annotations

import re
import sys
from contextlib import contextmanager
from contextvars import ContextVar
from functools import lru_cache
from importlib import resources
from pathlib import Path

import lark
from lark import Lark, Token, Transformer, Tree, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken, VisitError

from ..diagnostics import SOURCES, CompileError, Diagnostic, Span, normalise_newlines
from ..io import cache
from ..io.inputs import InputError, read_file
from . import ast

MAX_ERRORS = 20
# How deeply expressions may nest (each call, operator, swizzle or keyword argument is a level).
# The tree walks after parsing are recursive; a deeper file gets a diagnostic, not a stack overflow.
MAX_NESTING = 1000
_STATEMENT_START = re.compile(r"^(import|param|let|output|fn|texture|camera|light|environment|material|object)\b",
                              re.M)
_OPEN = {"(": ")", "[": "]", "{": "}"}
_CLOSE = {v: k for k, v in _OPEN.items()}
_DECLARATION_KEYWORDS = ("IMPORT", "PARAM", "LET", "OUTPUT", "FN", "TEXTURE", "SCENE_KIND")
_DECLARATION_STARTS = {"$END", *_DECLARATION_KEYWORDS}
# How each declaration reads, for the hint of a missing '='.
_FORMS = {"let": ("bindings", "let name = value"), "output": ("outputs", "output name: type = value"),
          "param": ("params", "param name: type = default"), "fn": ("fn parameter defaults", "name: type = value")}
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_NOT_NEWLINE = re.compile(r"[^\n]+")


def grammar_text() -> str:
    """The grammar file, found both in a source checkout and in an installed package."""
    try:
        return resources.files("texgraph.grammar").joinpath("texgraph.lark").read_text(encoding="utf-8")
    except (ModuleNotFoundError, FileNotFoundError):
        return (Path(__file__).resolve().parents[2] / "grammar" / "texgraph.lark").read_text(encoding="utf-8")


# Comments are ignored by the grammar; the lexer hands them to this per-parse list (a context
# variable, so parses in several threads or tasks keep their own) for the formatter.
_COMMENTS: ContextVar[list[Token] | None] = ContextVar("_COMMENTS", default=None)


def _keep_comment(tok: Token) -> Token:
    sink = _COMMENTS.get()
    if sink is not None:
        sink.append(tok)
    return tok


def _tables_file() -> str | bool:
    """Where lark keeps the LALR tables it builds from the grammar (building them is most of a
    short command's start-up), or False (no cache).  lark checks the grammar's and its options'
    hash in the file and rebuilds on a mismatch or a file it cannot read."""
    folder = cache.ensure()
    if folder is None:
        return False
    return str(folder / f"grammar-lark{lark.__version__}-py{sys.version_info[0]}{sys.version_info[1]}.lalr")


@lru_cache(maxsize=1)
def parser() -> Lark:
    return Lark(grammar_text(), parser="lalr", propagate_positions=True, maybe_placeholders=False,
                lexer_callbacks={"COMMENT": _keep_comment, "BLOCK_COMMENT": _keep_comment}, cache=_tables_file())


def _span(file: str, meta_or_token) -> Span:
    m = meta_or_token
    return Span(file, m.line, m.column, m.end_line, m.end_column)


class _ToAst(Transformer):
    """lark tree -> texgraph AST, keeping a span on every node."""

    def __init__(self, file: str):
        super().__init__()
        self.file = file

    def _s(self, x) -> Span:
        return _span(self.file, x)

    # ---- declarations
    @v_args(meta=True)
    def start(self, meta, items):
        return list(items)

    @v_args(meta=True)
    def import_decl(self, meta, c):
        tok = c[0]
        return ast.Import(tok[1:-1], self._s(tok), self._s(meta), path=tok[1:-1])

    @v_args(meta=True)
    def param_decl(self, meta, c):
        name, typ, default, *rest = c
        return ast.Param(str(name), self._s(name), self._s(meta), type=typ, default=default,
                         range=rest[0] if rest else None)

    def range(self, c):
        return (c[0], c[1])

    @v_args(meta=True)
    def let_decl(self, meta, c):
        name = c[0]
        typ = c[1] if len(c) == 3 else None
        return ast.Let(str(name), self._s(name), self._s(meta), type=typ, value=c[-1])

    @v_args(meta=True)
    def output_decl(self, meta, c):
        name, typ, value = c
        return ast.Output(str(name), self._s(name), self._s(meta), type=typ, value=value)

    @v_args(meta=True)
    def fn_decl(self, meta, c):
        name, params, result, *lets, body = c
        return ast.Fn(str(name), self._s(name), self._s(meta), params=params, result=result,
                      lets=lets, body=body)

    @v_args(meta=True)
    def texture_decl(self, meta, c):
        name, kind, path, *settings = c
        return ast.Texture(str(name), self._s(name), self._s(meta), kind=str(kind), path=str(path)[1:-1],
                           path_span=self._s(path), settings=settings[0] if settings else [])

    @v_args(meta=True)
    def scene_decl(self, meta, c):
        kind, name, ctor, args = c
        positional = [a for a in args if not isinstance(a, ast.KeywordArg)]
        kwargs = [a for a in args if isinstance(a, ast.KeywordArg)]
        m = self._s(meta)
        c0 = self._s(ctor)
        call = ast.Call(Span(self.file, c0.line, c0.col, m.end_line, m.end_col), str(ctor), self._s(ctor), positional, kwargs)
        return ast.SceneDecl(str(name), self._s(name), self._s(meta), kind=str(kind), call=call)

    def texture_settings(self, c):
        return list(c)

    def texture_option(self, c):
        name, value = c
        if isinstance(value, tuple):  # a name_tuple: (span, names)
            span, names = value
            return ast.TextureSetting(str(name), tuple(str(n) for n in names), self._s(name), span,
                                      tuple(self._s(n) for n in names))
        text = str(value)[1:-1] if value.type == "STRING" else str(value)
        return ast.TextureSetting(str(name), text, self._s(name), self._s(value))

    @v_args(meta=True)
    def name_tuple(self, meta, c):
        return self._s(meta), list(c)

    def texture_flag(self, c):
        return ast.TextureSetting(str(c[0]), None, self._s(c[0]))

    def fn_params(self, c):
        return list(c)

    def fn_param(self, c):
        name, typ, *default = c
        return ast.FnParam(str(name), self._s(name), typ, default[0] if default else None)

    def type(self, c):
        tok = c[0]
        return ast.TypeRef(str(tok), self._s(tok))

    # ---- expressions
    @v_args(meta=True)
    def number(self, meta, c):
        return ast.Number(self._s(meta), str(c[0]))

    @v_args(meta=True)
    def hex_color(self, meta, c):
        return ast.HexColor(self._s(meta), str(c[0]))

    @v_args(meta=True)
    def true(self, meta, c):
        return ast.Bool(self._s(meta), True)

    @v_args(meta=True)
    def false(self, meta, c):
        return ast.Bool(self._s(meta), False)

    @v_args(meta=True)
    def name(self, meta, c):
        return ast.Name(self._s(meta), str(c[0]))

    @v_args(meta=True)
    def string(self, meta, c):
        return ast.String(self._s(meta), str(c[0])[1:-1])

    @v_args(meta=True)
    def vector(self, meta, c):
        return ast.Vector(self._s(meta), list(c))

    @v_args(meta=True)
    def list(self, meta, c):
        return ast.ListExpr(self._s(meta), list(c))

    @v_args(meta=True)
    def swizzle(self, meta, c):
        base, member = c
        return ast.Swizzle(self._s(meta), base, str(member), self._s(member))

    @v_args(meta=True)
    def call(self, meta, c):
        callee, args = c
        positional = [a for a in args if not isinstance(a, ast.KeywordArg)]
        kwargs = [a for a in args if isinstance(a, ast.KeywordArg)]
        return ast.Call(self._s(meta), str(callee), self._s(callee), positional, kwargs)

    def type_call(self, c):
        return c[0]

    def args(self, c):
        return list(c)

    def keyword_arg(self, c):
        name, value = c
        return ast.KeywordArg(str(name), value, self._s(name))

    @v_args(meta=True)
    def color_name(self, meta, c):
        return Token("NAME", "color", line=meta.line, column=meta.column, end_line=meta.end_line,
                     end_column=meta.end_column)

    @v_args(meta=True)
    def binary(self, meta, c):
        left, op, right = c
        return ast.Binary(self._s(meta), str(op), left, right, self._s(op))

    compare = binary

    @v_args(meta=True)
    def and_(self, meta, c):
        return ast.Binary(self._s(meta), "and", c[0], c[1], self._s(meta))

    @v_args(meta=True)
    def or_(self, meta, c):
        return ast.Binary(self._s(meta), "or", c[0], c[1], self._s(meta))

    @v_args(meta=True)
    def not_(self, meta, c):
        return ast.Unary(self._s(meta), "not", c[0])

    @v_args(meta=True)
    def neg(self, meta, c):
        return ast.Unary(self._s(meta), "-", c[0])

    @v_args(meta=True)
    def select(self, meta, c):
        return ast.Select(self._s(meta), c[0], c[1], c[2])


# ---------------------------------------------------------------- syntax errors

# Words the grammar uses only where a name cannot stand (a declaration's first word): the contextual
# lexer reads them as names everywhere else, so they stay usable as names ('texture' is a GLSL
# built-in's name too, and a common word).
CONTEXTUAL_KEYWORDS = frozenset({"texture", "camera", "light", "environment", "material", "object"})


@lru_cache(maxsize=1)
def keywords() -> frozenset[str]:
    """The language's reserved words, read from the grammar (its word-like string terminals, less
    :data:`CONTEXTUAL_KEYWORDS`)."""
    return frozenset(t.pattern.value for t in parser().terminals
                     if t.pattern.type == "str" and _WORD.fullmatch(t.pattern.value)) - CONTEXTUAL_KEYWORDS


@lru_cache(maxsize=1)
def _token_text() -> dict[str, str]:
    """How an expected terminal is named in a message: its text, or a word for a pattern."""
    names = {t.name: f"'{t.pattern.value}'" for t in parser().terminals if t.pattern.type == "str"}
    names.update(NAME="a name", NUMBER="a number", STRING="a string", HEX_COLOR="a colour",
                 COMPARE="a comparison", ADD_OP="'+' or '-'", MUL_OP="'*', '/' or '%'",
                 TEXTURE_KIND="a texture kind (1d, 2d, 3d, 2darray or cube)",
                 SCENE_KIND="a scene declaration (camera, light, environment, material or object)")
    return names


def _line_col(text: str, pos: int) -> tuple[int, int]:
    line = text.count("\n", 0, pos) + 1
    return line, pos - (text.rfind("\n", 0, pos) + 1) + 1


@lru_cache(maxsize=2)  # asked again for each syntax error of one (possibly long) text
def _code_only(text: str) -> str:
    """``text`` with comments and strings blanked (same length), so brackets in them do not count."""
    return re.sub(r"//[^\n]*|/\*(.|\n)*?\*/|\"[^\"\n]*\"", lambda m: re.sub(r"[^\n]", " ", m.group(0)), text)


def _unclosed_bracket(text: str, start: int, end: int) -> int | None:
    """Offset of the innermost bracket opened in text[start:end] and never closed, or None."""
    stack: list[int] = []
    code = _code_only(text)
    for i in range(start, min(end, len(code))):
        ch = code[i]
        if ch in _OPEN:
            stack.append(i)
        elif ch in _CLOSE and stack and code[stack[-1]] == _CLOSE[ch]:
            stack.pop()
    return stack[-1] if stack else None


def _describe(tok: Token) -> str:
    return "end of file" if tok.type == "$END" else f"'{tok}'"


def _expected(expected: set[str]) -> str:
    """'an expression', or the expected tokens when they are few enough to help."""
    if {"NAME", "NUMBER"} <= expected:
        return "an expression"
    text = _token_text()
    names = sorted({text.get(e, f"'{e.lower()}'") for e in expected})
    return " or ".join(names) if len(names) <= 6 else ""


def _expected_at_end(fragment: str) -> set[str]:
    """What the parser expects at the end of ``fragment`` (empty when it parses)."""
    try:
        parser().parse(fragment)
    except UnexpectedToken as e:
        if e.token.type == "$END":
            return set(e.expected)
    except UnexpectedInput:
        pass
    return set()


def _plausible(expected: set[str], text: str, stmt_start: int, pos: int) -> set[str]:
    """``expected`` less what LALR's merged states add but cannot fit here: closing brackets and
    ',' when no bracket is open, '{' outside a fn's head, '=' in a fn outside its parameters."""
    drop = set()
    inside = _unclosed_bracket(text, stmt_start, pos) is not None
    if not inside:
        drop |= {"RPAR", "RSQB", "RBRACE", "COMMA"}
    is_fn = text.startswith("fn", stmt_start)
    if inside or not is_fn:
        drop.add("LBRACE")
    if is_fn and not inside:
        drop.add("EQUAL")  # a fn's '=' are its parameters' defaults
    return (expected - drop) or expected


def _stop_token(e: UnexpectedToken) -> Token | None:
    """The token the parser stopped at (None at the end of the file).

    Where a keyword cannot stand but a name can, the lexer reads the keyword as a name and the
    parser stops one token later: a declaration keyword that starts the next line (``let a = f(``
    then ``output o: ...``), or ``if`` right after an operator.  The keyword is where the mistake
    is, so it is reported there."""
    history = getattr(e, "token_history", None) or []
    last = history[-1] if history else None
    if last is not None and last.type == "NAME" and str(last) in keywords() and \
            (last.column == 1 or not _STATEMENT_START.fullmatch(str(last))):
        return Token.new_borrow_pos(str(last).upper(), str(last), last)
    return None if e.token.type == "$END" else e.token


def _syntax_diagnostic(file: str, text: str, e: UnexpectedInput, tok: Token | None, pos: int,
                       stmt_start: int) -> Diagnostic:
    """Turn a lark error into a named texgraph diagnostic."""
    if isinstance(e, UnexpectedCharacters):
        ch = text[pos] if pos < len(text) else ""
        span = Span(file, e.line, e.column, e.line, e.column + 1)
        if ch == "#":
            word = re.match(r"#\w*", text[pos:]).group(0)
            return Diagnostic(f"malformed colour '{word}'", Span(file, e.line, e.column, e.line, e.column + len(word)),
                              hint="colours are #rgb, #rgba, #rrggbb or #rrggbbaa")
        if ch == '"':
            rest = text[pos + 1:].split("\n", 1)[0]
            bad = re.search(r'[\x00-\x1f\x7f]', rest.split('"', 1)[0]) if '"' in rest else None
            if bad is not None:  # a file name never holds one (nor may one reach a diagnostic raw)
                at = Span(file, e.line, e.column + 1 + bad.start(), e.line, e.column + 2 + bad.start())
                return Diagnostic(f"a string cannot hold the control character {ascii(bad.group(0))}", at,
                                  hint="strings are file names: printable characters only")
            return Diagnostic("unterminated string", span, hint="strings end on the same line with '\"'")
        shown = f"'{ch}'" if ch.isprintable() else f"U+{ord(ch):04X}"
        return Diagnostic(f"unexpected character {shown}", span)

    expected = set(getattr(e, "expected", ()) or ())
    if tok is None:
        # Point just past the last character of the file that is not white space.
        line, col = _line_col(text, len(text.rstrip()))
    else:
        line, col = tok.line, tok.column

    # An unclosed bracket: the statement ends (file end or the next declaration) inside a bracket.
    if tok is None or tok.type in _DECLARATION_KEYWORDS or tok.type == "RETURN":
        open_at = _unclosed_bracket(text, stmt_start, pos)
        if open_at is not None:
            ol, oc = _line_col(text, open_at)
            bracket = text[open_at]
            return Diagnostic(f"unclosed '{bracket}'", Span(file, ol, oc, ol, oc + 1),
                              hint=f"add '{_OPEN[bracket]}' to close it")
    if tok is None:
        exp = _expected(_plausible(expected, text, stmt_start, pos))
        return Diagnostic("unexpected end of file" + (f", expected {exp}" if exp else ""),
                          Span(file, line, col, line, col + 1))

    span = Span(file, line, col, tok.end_line or line, tok.end_column or col + len(tok))
    hint = None
    borrowed = tok is not getattr(e, "token", tok)  # a keyword the lexer took for a name
    if (borrowed or tok.type in _DECLARATION_KEYWORDS) and pos > stmt_start:
        expected = _expected_at_end(text[stmt_start:pos]) or expected  # what the keyword met
        if tok.type in _DECLARATION_KEYWORDS:
            hint = "the declaration before it is unfinished"
    if tok.type == "IF" and "IF" not in expected:
        return Diagnostic("an 'if' inside an operator needs parentheses", span,
                          hint="write '(if c then a else b)'")
    if text.startswith("/*", pos - 1) and str(tok) == "*":
        return Diagnostic("unterminated comment", Span(file, line, col - 1, line, col + 1),
                          hint="block comments end with '*/'")
    expected = _plausible(expected, text, stmt_start, pos)
    if tok.type == "RBRACE" and "RETURN" in expected:
        return Diagnostic("missing 'return' at the end of the fn body", span,
                          hint="a fn body is its lets, then 'return <expression>'")
    if "EQUAL" in expected and len(expected) <= 2:
        prev = text[stmt_start:pos].split()
        after = f" after '{prev[-1]}'" if prev else ""
        form = _FORMS.get(prev[0] if prev else "", _FORMS["fn"])
        return Diagnostic(f"missing '='{after}", span, hint=f"{form[0]} read '{form[1]}'")
    if str(tok) in _CLOSE:
        open_at = _unclosed_bracket(text, stmt_start, pos)
        if open_at is None:
            return Diagnostic(f"unmatched '{tok}'", span, hint="remove it, or open a bracket before it")
        if text[open_at] != _CLOSE[str(tok)]:
            ol, oc = _line_col(text, open_at)
            return Diagnostic(f"'{tok}' does not close the '{text[open_at]}' at {ol}:{oc}", span,
                              hint=f"close it with '{_OPEN[text[open_at]]}' first")
    if tok.type == "COMPARE" and "COMPARE" not in expected:
        return Diagnostic(f"unexpected '{tok}': comparisons do not chain", span,
                          hint="write 'a < b and b < c'")
    if expected == {"NAME"}:
        prev = text[stmt_start:pos].split()
        after = f" after '{prev[-1]}'" if prev else ""
        return Diagnostic(f"expected a name{after}, found {_describe(tok)}", span, hint=hint)
    if {"NAME", "NUMBER"} <= expected:
        if tok.type == "STRING":
            hint = "strings are only for import paths"
        return Diagnostic(f"expected an expression, found {_describe(tok)}", span, hint=hint)
    if tok.type in ("NAME", "NUMBER", "HEX_COLOR") and (expected <= _DECLARATION_STARTS or not _expected(expected)):
        return Diagnostic(f"unexpected {_describe(tok)}", span, hint="is an operator or a ',' missing before it?")
    if expected <= _DECLARATION_STARTS:  # a complete declaration, then something that starts none
        return Diagnostic(f"unexpected {_describe(tok)}", span,
                          hint="declarations start with 'let', 'param', 'output', 'fn', 'import', 'texture' "
                               "or a scene word ('camera', 'light', 'environment', 'material', 'object')")
    exp = _expected(expected)
    return Diagnostic(f"unexpected {_describe(tok)}" + (f", expected {exp}" if exp else ""), span, hint=hint)


def _statement_bounds(text: str, pos: int) -> tuple[int, int]:
    """The declaration around ``pos``: from its keyword to the next top-level keyword after ``pos``."""
    starts = [m.start() for m in _STATEMENT_START.finditer(text)]
    begin = max([s for s in starts if s <= pos], default=0)
    end = min([s for s in starts if s > pos], default=len(text))
    return begin, end


def _error_at(text: str, e: UnexpectedInput) -> tuple[Token | None, int]:
    """The token the parser stopped at (None at the end of the file) and its offset in ``text``."""
    if isinstance(e, UnexpectedCharacters):
        return None, e.pos_in_stream
    tok = _stop_token(e) if isinstance(e, UnexpectedToken) else None
    if tok is not None and tok.start_pos is not None:
        return tok, tok.start_pos
    return None, len(text)


def decode_source(file: str, data: bytes) -> str:
    """Bytes to text (a UTF-8 byte-order mark is dropped), or a diagnostic at the first byte that is
    not UTF-8."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        prefix = data[: e.start].decode("utf-8", errors="replace")
        line, col = _line_col(prefix, len(prefix))
        raise CompileError(Diagnostic("file is not UTF-8 text", Span(file, line, col, line, col + 1),
                                      hint="texgraph sources are plain UTF-8 text files",
                                      quote=False)) from None  # its bytes are not echoed
    text = text.removeprefix("\ufeff")
    if "\x00" in text:
        line, col = _line_col(text, text.index("\x00"))
        raise CompileError(Diagnostic("file contains a NUL byte; is it a binary file?",
                                      Span(file, line, col, line, col + 1), quote=False))
    return text


def parse_text(text: str, file: str = "<input>") -> ast.Module:
    """Parse a whole file; syntax errors are collected (one per declaration) and raised together."""
    module, diags = parse_partial(text, file)
    if diags:
        raise CompileError(diags)
    return module


def parse_partial(text: str, file: str = "<input>") -> tuple[ast.Module, list[Diagnostic]]:
    """Parse what parses: a module of the well-formed declarations, and the syntax errors of the
    others (an editor analyses text while it is being typed).  A lone '\\r' ends a line, as in
    editors (:func:`~texgraph.diagnostics.normalise_newlines`)."""
    text = normalise_newlines(text)
    SOURCES.add(file, text)
    diags: list[Diagnostic] = []
    pieces: list[Tree] = []  # the declarations that parsed, in runs between broken ones
    comments: list[Token] = []
    work = text  # what is left to parse; everything before 'done' is blanked (newlines kept)
    done = 0
    while True:
        try:
            tree, found = _parse_piece(work)
            pieces.append(tree)
            comments += found
            break
        except UnexpectedInput as e:
            tok, pos = _error_at(work, e)
            begin, end = _statement_bounds(work, min(pos, len(work) - 1) if work else 0)
            if begin == pos and tok is not None and begin > 0:
                # The error is the keyword of the next declaration: the previous one is unfinished.
                begin, end = _statement_bounds(work, pos - 1)[0], pos
            diags.append(_syntax_diagnostic(file, text, e, tok, pos, begin))
            if len(diags) >= MAX_ERRORS or end <= begin:
                break
            if begin > done and work[done:begin].strip():
                # What came before the broken declaration parsed up to it: parse it once more
                # alone and keep it, so that the rest is parsed without it.  Each part of a long
                # file is then parsed about twice, not once per syntax error before it.
                try:
                    tree, found = _parse_piece(work[:begin])
                except UnexpectedInput:
                    # 'begin' is no boundary between declarations (a 'let' at the start of a line
                    # inside a fn): blank only the broken declaration and parse that run again.
                    work = work[:begin] + _blank(work[begin:end]) + work[end:]
                    continue
                pieces.append(tree)
                comments += found
            # Blank the parsed run and the broken declaration (same length: positions stay right).
            work = work[:done] + _blank(work[done:end]) + work[end:]
            done = end
    if not pieces:
        return ast.Module(file, []), diags
    tree = pieces[0] if len(pieces) == 1 else Tree("start", [c for p in pieces for c in p.children])
    try:
        _check_nesting(file, tree)
        with recursion_headroom():
            decls = _ToAst(file).transform(tree)
    except CompileError as e:  # too deeply nested: reported when there is no syntax error to fix first
        return ast.Module(file, []), diags or e.diagnostics
    except VisitError as e:  # pragma: no cover - a transformer bug, not a user error
        raise e.orig_exc
    return ast.Module(file, decls, [ast.Comment(str(t), _span(file, t)) for t in comments]), diags


def _blank(text: str) -> str:
    """``text`` with every character but '\\n' replaced by a space (same length and lines)."""
    return _NOT_NEWLINE.sub(lambda m: " " * len(m.group(0)), text)


def _parse_piece(text: str) -> tuple[Tree, list[Token]]:
    """lark's tree of ``text`` and the comments its lexer saw (raises lark's UnexpectedInput)."""
    comments: list[Token] = []
    reset = _COMMENTS.set(comments)
    try:
        return parser().parse(text), comments
    finally:
        _COMMENTS.reset(reset)


@contextmanager
def recursion_headroom():
    """Room on Python's call stack for recursive walks of trees up to MAX_NESTING deep (the default
    limit of 1000 frames stops at a few hundred nested ops; a level takes up to four frames)."""
    old = sys.getrecursionlimit()
    sys.setrecursionlimit(max(old, 8 * MAX_NESTING))
    try:
        yield
    finally:
        sys.setrecursionlimit(old)


def _check_nesting(file: str, tree: Tree) -> None:
    """A diagnostic at the first place where expressions nest deeper than MAX_NESTING."""
    stack = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_NESTING:
            raise CompileError(Diagnostic(f"expression nested more than {MAX_NESTING} deep",
                                          _span(file, node.meta),
                                          hint="split it into several 'let' bindings"))
        inner = depth if node.data in ("start", "args") else depth + 1  # 'args' only groups a call's
        stack.extend((c, inner) for c in node.children if isinstance(c, Tree))


def parse_file(path: str | Path, display_name: str | None = None) -> ast.Module:
    """Read and parse a file (a regular file within the input limit, :mod:`texgraph.io.inputs`);
    unreadable files become diagnostics."""
    name = display_name or str(path)
    return parse_text(decode_source(name, read_source(path, name)), name)


def read_source(path: str | Path, name: str, span: Span | None = None) -> bytes:
    """The bytes of source file ``path`` (shown as ``name``), or a diagnostic at ``span`` saying
    why it cannot be read (not a regular file, too large, missing)."""
    try:
        return read_file(path)
    except InputError as e:
        raise CompileError(Diagnostic(f"cannot read '{name}': {e.message}", span, hint=e.hint)) from None
