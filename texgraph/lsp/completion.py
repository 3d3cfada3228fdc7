"""Completion: what may be typed at the cursor.

The text before the cursor is being typed, so it rarely parses; the context (after a '.', after a
keyword argument's ':', inside a call, at the start of a declaration) is read from its tokens, and
the names, types and signatures come from the analysed :class:`~texgraph.lsp.analysis.Document`.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from ..lang import ast
from ..lang.coerce import SWIZZLE_SETS
from ..types import BY_NAME
from .analysis import Document, Entry

DECLARATION_KEYWORDS = ("import", "param", "let", "output", "fn")
EXPRESSION_KEYWORDS = ("if", "then", "else", "and", "or", "not", "true", "false")
# Sort groups, best first.
RANK_ARGUMENT, RANK_LOCAL, RANK_GLOBAL, RANK_BUILTIN, RANK_FN, RANK_OP, RANK_KEYWORD = range(7)

_TOKEN = re.compile(r"""
    (?P<comment>//[^\n]*|/\*(?:.|\n)*?(?:\*/|\Z))
  | (?P<string>"[^"\n]*"?)
  | (?P<hex>\#\w*)
  | (?P<number>(?:\d+\.\d*|\.\d+|\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_]\w*)
  | (?P<punct>->|\S)
""", re.X)


@dataclass(frozen=True)
class Completion:
    label: str
    kind: str  # a definition's kind (texgraph.lang.symbols), or 'member', 'type', 'keyword'
    detail: str = ""
    doc: str = ""
    insert: str | None = None  # text to insert, when not the label
    rank: int = RANK_GLOBAL


@dataclass(frozen=True)
class _Tok:
    kind: str
    text: str
    start: int
    end: int


@dataclass(frozen=True)
class _Call:
    """The innermost call whose argument list holds the cursor."""

    callee: str
    is_fn_header: bool  # ``fn name(`` declares parameters rather than passing arguments
    given: frozenset[str]  # keyword arguments already written
    positional: int  # positional arguments before the current one
    at_argument_start: bool  # the cursor starts an argument (after '(' or ',')


def _tokens(text: str) -> list[_Tok]:
    return [_Tok(m.lastgroup, m.group(0), m.start(), m.end()) for m in _TOKEN.finditer(text)]


def complete(doc: Document, line: int, col: int) -> list[Completion]:
    """Completions at the cursor (1-based line and column, as in a Span)."""
    lines = doc.lines[:line]
    if not lines:
        return []
    lines[-1] = lines[-1][:col - 1]
    prefix = "\n".join(lines)
    toks = _tokens(prefix)
    if toks and toks[-1].end == len(prefix) and toks[-1].kind in ("comment", "string"):
        last = toks[-1].text
        if toks[-1].kind == "comment" and not (last.startswith("/*") and last.endswith("*/") and len(last) >= 4):
            return []  # inside a comment
        if toks[-1].kind == "string" and (len(last) == 1 or not last.endswith('"')):
            return []  # inside a string
    toks = [t for t in toks if t.kind != "comment"]
    word = toks[-1] if toks and toks[-1].kind == "name" and toks[-1].end == len(prefix) else None
    before = toks[:-1] if word else toks
    prev = before[-1].text if before else None
    fn = doc.fn_at(line, col)
    call = _open_call(before)

    if prev == ".":
        return _members(doc, prefix, before[:-1], fn)
    if prev in DECLARATION_KEYWORDS or (call and call.is_fn_header and prev in ("(", ",")):
        return []  # a new name is being written
    if prev == ":" or prev == "->":
        if call and not call.is_fn_header and prev == ":" and len(before) >= 3 \
                and before[-2].kind == "name" and before[-3].text in ("(", ","):
            return _argument_value(doc, call.callee, before[-2].text, fn)
        return [Completion(t, "type", rank=RANK_KEYWORD) for t in BY_NAME]
    items = _arguments(doc, call) if call and call.at_argument_start and not call.is_fn_header else []
    items += _expression(doc, fn)
    line_start = word.start if word else len(prefix)
    starts_line = prefix[prefix.rfind("\n", 0, line_start) + 1:line_start].strip() == ""
    if starts_line and not _inside_brackets(before):
        words = ("let", "return") if fn is not None else DECLARATION_KEYWORDS
        items += [Completion(k, "keyword", rank=RANK_KEYWORD) for k in words]
    return items


def _inside_brackets(toks: list[_Tok]) -> bool:
    depth = 0
    for t in toks:
        if t.text in ("(", "["):
            depth += 1
        elif t.text in (")", "]"):
            depth -= 1
    return depth > 0


def _open_call(toks: list[_Tok]) -> _Call | None:
    """The call whose argument list the end of ``toks`` is in, if the innermost open bracket is one."""
    depth = 0
    for i in range(len(toks) - 1, -1, -1):
        t = toks[i].text
        if t in (")", "]", "}"):
            depth += 1
        elif t in ("(", "[", "{"):
            if depth:
                depth -= 1
                continue
            if t != "(" or i == 0 or toks[i - 1].kind != "name":
                return None
            header = i >= 2 and toks[i - 2].text == "fn"
            return _call_state(toks[i - 1].text, header, toks[i + 1:])
    return None


def _call_state(callee: str, header: bool, args: list[_Tok]) -> _Call:
    segments: list[list[_Tok]] = [[]]
    depth = 0
    for t in args:
        if t.text in ("(", "[", "{"):
            depth += 1
        elif t.text in (")", "]", "}"):
            depth -= 1
        if t.text == "," and depth == 0:
            segments.append([])
        else:
            segments[-1].append(t)
    done = segments[:-1]
    given = frozenset(s[0].text for s in done if len(s) >= 2 and s[0].kind == "name" and s[1].text == ":")
    positional = sum(1 for s in done if not (len(s) >= 2 and s[0].kind == "name" and s[1].text == ":"))
    return _Call(callee, header, given, positional, not segments[-1])


def _definition_item(d: Entry, rank: int) -> Completion:
    return Completion(d.name, d.kind, d.detail, d.doc, rank=rank)


def _expression(doc: Document, fn: ast.Fn | None) -> list[Completion]:
    """Everything an expression may start with at the cursor."""
    items = []
    for d in doc.names_in_scope(fn):
        rank = RANK_BUILTIN if d.span is None else RANK_LOCAL if fn is not None else RANK_GLOBAL
        items.append(_definition_item(d, rank))
    for d in doc.callables():
        items.append(_definition_item(d, RANK_FN if d.kind == "fn" else RANK_OP))
    items += [Completion(k, "keyword", rank=RANK_KEYWORD) for k in EXPRESSION_KEYWORDS]
    return items


def _arguments(doc: Document, call: _Call) -> list[Completion]:
    """The keyword arguments of the call that are not given yet."""
    params = list(doc.call_params(call.callee).values())
    return [Completion(p.name, "op_param" if p.kind == "op_param" else "fn_param", p.detail, p.doc,
                       insert=f"{p.name}: ", rank=RANK_ARGUMENT)
            for p in params[call.positional:] if p.name not in call.given]


def _argument_value(doc: Document, callee: str, name: str, fn: ast.Fn | None) -> list[Completion]:
    """After ``name:`` in a call: an enum's choices, or any expression."""
    op = doc.op(callee)
    p = next((p for p in op.params if p.name == name), None) if op else None
    if p is not None and p.kind == "enum":
        return [Completion(c, "enum", f"{p.name}: {c}", f"One of {', '.join(p.choices)}", rank=RANK_ARGUMENT)
                for c in p.choices]
    return _expression(doc, fn)


def _postfix_start(toks: list[_Tok]) -> int | None:
    """Where the postfix expression that ends ``toks`` begins (``p``, ``f(x).xy``, ``(a + b)``)."""
    i = len(toks) - 1
    while i >= 0:
        t = toks[i]
        if t.text in (")", "]"):
            depth = 0
            for j in range(i, -1, -1):
                depth += toks[j].text in (")", "]")
                depth -= toks[j].text in ("(", "[")
                if depth == 0:
                    break
            else:
                return None
            i = j - 1 if j > 0 and toks[j - 1].kind == "name" and toks[j].text == "(" else j
        elif t.kind not in ("name", "number", "hex"):
            return None
        if i >= 2 and toks[i - 1].text == ".":
            i -= 2
            continue
        return i
    return None


def _members(doc: Document, prefix: str, base: list[_Tok], fn: ast.Fn | None) -> list[Completion]:
    """Swizzle members of the value before the '.', by its type (each member's type is the
    resolver's answer for that swizzle)."""
    start = _postfix_start(base) if base else None
    expr = doc.parse_expression(prefix[base[start].start:base[-1].end]) if start is not None else None
    t = doc.type_of(expr, fn) if expr is not None else None
    if t is None or t.width == 1 or not t.is_float:
        return []
    sets = sorted(SWIZZLE_SETS, key=lambda s: s != "rgba") if t.is_color else list(SWIZZLE_SETS)
    items = []
    for rank, charset in enumerate(sets):
        for m in list(charset[:t.width]) + [charset[:k] for k in range(2, t.width + 1)]:
            member_type = doc.type_of(ast.Swizzle(expr.span, expr, m, expr.span), fn)
            items.append(Completion(m, "member", str(member_type), f"of a {t}", rank=rank))
    return items
