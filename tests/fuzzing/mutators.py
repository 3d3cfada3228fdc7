"""Mutations of real programs, as hypothesis strategies: structural ones on tokens and syntax
subtrees (deleted, duplicated, swapped, replaced by a generated expression, nested deeply), lexical
ones (huge numbers, long identifiers, unicode, NUL, line endings, byte-order mark) and byte-level
ones (bit flips, invalid UTF-8, splices).  :func:`fuzz_inputs` is what a campaign draws from."""
from __future__ import annotations

import re
from typing import Callable

from hypothesis import strategies as st
from lark import Token, Tree
from lark.exceptions import LarkError

from .grammar import HELPER_LIKE, NUMBERS, expressions, grammar, programs, vocabulary
from .seeds import seed_programs

MAX_BYTES = 256_000  # an input larger than this is cut: size limits have tests of their own

_FALLBACK_TOKEN = re.compile(r"[A-Za-z_0-9.]+|\s+|.", re.S)
HUGE = ("1e99999", "9" * 5000, "1" + "0" * 400, "1e-99999", "0." + "0" * 500 + "1", "4294967297", "2147483648")
ODD_TEXT = ("\x00", "\ufeff", "\u200b", "\u202e", "\ufffd", "😀", "é", "e\u0301", "ℵ", "٣", "８", "\x1b[31m",
            "\x1b]0;t\x07", "\x0c", "\x7f", "\u2028", "\r", "\r\n", "\\", "'", "`", "$", "@", "#", "\t")
INVALID_UTF8 = (b"\xff", b"\xc3", b"\xed\xa0\x80", b"\xf4\x90\x80\x80", b"\xc0\xaf", b"\x80", b"\xfe\xff")
DEPTHS = (10, 60, 200, 400, 1000, 3000)


def tokens(text: str) -> list[tuple[int, int]]:
    """The ``(start, end)`` of each token, by lark's lexer for the grammar (comments included);
    by a plain split where the text does not lex."""
    try:
        return [(t.start_pos, t.end_pos) for t in grammar().lex(text, dont_ignore=True)
                if isinstance(t, Token) and t.type != "WS"]
    except LarkError:
        return [m.span() for m in _FALLBACK_TOKEN.finditer(text) if not m.group().isspace()]


def subtrees(text: str) -> list[tuple[int, int]]:
    """The ``(start, end)`` of each syntax subtree of ``text`` (none when it does not parse)."""
    try:
        tree = grammar().parse(text)
    except (LarkError, RecursionError):
        return []
    return [(t.meta.start_pos, t.meta.end_pos) for t in tree.iter_subtrees()
            if isinstance(t, Tree) and not t.meta.empty and t.data != "start"]


def _splice(text: str, span: tuple[int, int], new: str) -> str:
    return text[:span[0]] + new + text[span[1]:]


# Each text mutation: (draw, text) -> text.
Mutation = Callable[[st.DrawFn, str], str]


def _pick(draw: st.DrawFn, spans: list[tuple[int, int]]) -> tuple[int, int] | None:
    return spans[draw(st.integers(0, len(spans) - 1))] if spans else None


def delete_token(draw: st.DrawFn, text: str) -> str:
    span = _pick(draw, tokens(text))
    return _splice(text, span, "") if span else text


def duplicate_token(draw: st.DrawFn, text: str) -> str:
    span = _pick(draw, tokens(text))
    return _splice(text, span, text[span[0]:span[1]] * draw(st.sampled_from((2, 2, 3, 50)))) if span else text


def swap_tokens(draw: st.DrawFn, text: str) -> str:
    spans = tokens(text)
    a, b = _pick(draw, spans), _pick(draw, spans)
    if not a or not b or a == b:
        return text
    a, b = sorted((a, b))
    if a[1] > b[0]:
        return text
    return text[:a[0]] + text[b[0]:b[1]] + text[a[1]:b[0]] + text[a[0]:a[1]] + text[b[1]:]


def replace_token(draw: st.DrawFn, text: str) -> str:
    """A token replaced by another word of the language, a huge number, a long name or a name
    that looks like a GLSL helper's."""
    span = _pick(draw, tokens(text))
    if not span:
        return text
    new = draw(st.one_of(st.sampled_from(vocabulary()), st.sampled_from(NUMBERS + HUGE),
                         st.sampled_from(HELPER_LIKE),
                         st.integers(200, 20_000).map(lambda n: "n" * n),
                         st.sampled_from(("let", "fn", "output", "param", "texture", "import", "return", "if",
                                          "then", "else", "(", ")", "{", "}", "[", "]", ",", ":", "=", "->",
                                          ".", "+", "-", "*", "/", "%", "<", "==", "and", "not", "#fff",
                                          "#12345678", "#zzz", '"', "true", "2d", "cube", "camera")),
                         ))
    return _splice(text, span, new)


def rename(draw: st.DrawFn, text: str) -> str:
    """One identifier renamed everywhere it occurs (so the program still resolves) to a name that
    looks like a GLSL helper's, a long one, or one with an odd prefix."""
    names = sorted(set(re.findall(r"(?:let|texture|fn|output|param|material|object)\s+([A-Za-z_]\w*)", text)))
    if not names:
        return text
    old = draw(st.sampled_from(names))
    new = draw(st.one_of(st.sampled_from(HELPER_LIKE + ("tg_" + old, "_", "__", "gl_x", "tg_tex_" + old)),
                         st.integers(100, 5000).map(lambda n: "r" * n)))
    return re.sub(rf"\b{old}\b", new, text)


def swap_subtrees(draw: st.DrawFn, text: str) -> str:
    spans = subtrees(text)
    a, b = _pick(draw, spans), _pick(draw, spans)
    if not a or not b:
        return text
    a, b = sorted((a, b))
    if a[1] > b[0]:  # nested: put the inner one in place of the outer one
        return _splice(text, a, text[b[0]:b[1]]) if b[1] <= a[1] else text
    return text[:a[0]] + text[b[0]:b[1]] + text[a[1]:b[0]] + text[a[0]:a[1]] + text[b[1]:]


def duplicate_subtree(draw: st.DrawFn, text: str) -> str:
    span = _pick(draw, subtrees(text))
    return _splice(text, span, text[span[0]:span[1]] + "\n" + text[span[0]:span[1]]) if span else text


def generated_subtree(draw: st.DrawFn, text: str) -> str:
    """A subtree replaced by an expression written from the grammar."""
    span = _pick(draw, subtrees(text))
    return _splice(text, span, "(" + draw(expressions()) + ")") if span else text


def deep_nesting(draw: st.DrawFn, text: str) -> str:
    """A subtree wrapped ``n`` deep in parentheses, negations, calls or a chain of operators."""
    span = _pick(draw, subtrees(text)) or (len(text), len(text))
    inner = text[span[0]:span[1]] or "1"
    n = draw(st.sampled_from(DEPTHS))
    open_, close = draw(st.sampled_from((("(", ")"), ("-", ""), ("abs(", ")"), ("not ", ""), ("[", "]"),
                                         ("(1 + ", ")"), ("if true then 1 else ", ""), ("mix(0, 1, ", ")"))))
    if draw(st.booleans()):
        return _splice(text, span, open_ * n + inner + close * n)
    return _splice(text, span, inner + " + 1" * n)  # long, not deep: a flat chain


def many_declarations(draw: st.DrawFn, text: str) -> str:
    """Many lets or outputs (graph size, the quadratic cases of issue 15)."""
    n = draw(st.sampled_from((50, 300, 1500)))
    kind = draw(st.sampled_from(("let", "output", "fn")))
    if kind == "let":
        body = "".join(f"let v{i} = v{i - 1} * 1.01 + 0.1\n" for i in range(1, n))
        return text + "\nlet v0 = uv.x\n" + body + f"output vo: float = v{n - 1}\n"
    if kind == "output":
        return text + "".join(f"output o{i}: float = uv.x * {i}\n" for i in range(n))
    body = "".join(f"fn f{i}(x: float) -> float {{ return f{i - 1}(x) + 1 }}\n" for i in range(1, n // 5 + 1))
    return text + "fn f0(x: float) -> float { return x }\n" + body + f"output fo: float = f{n // 5}(uv.x)\n"


def insert_text(draw: st.DrawFn, text: str) -> str:
    """Odd characters anywhere: unicode, controls, escapes, a NUL."""
    at = draw(st.integers(0, len(text)))
    new = draw(st.one_of(st.sampled_from(ODD_TEXT), st.text(min_size=1, max_size=8)))
    return text[:at] + new + text[at:]


def delete_range(draw: st.DrawFn, text: str) -> str:
    at = draw(st.integers(0, len(text)))
    return text[:at] + text[at + draw(st.integers(1, 40)):]


def line_endings(draw: st.DrawFn, text: str) -> str:
    return text.replace("\n", draw(st.sampled_from(("\r\n", "\r", "\n\r", "\u2028"))))


def truncate(draw: st.DrawFn, text: str) -> str:
    return text[:draw(st.integers(0, len(text)))]


MUTATIONS: tuple[Mutation, ...] = (delete_token, duplicate_token, swap_tokens, replace_token, replace_token, rename,
                                   swap_subtrees, duplicate_subtree, generated_subtree, generated_subtree,
                                   deep_nesting, many_declarations, insert_text, delete_range, line_endings,
                                   truncate)


@st.composite
def mutated_text(draw: st.DrawFn, sources: st.SearchStrategy[str] | None = None, max_mutations: int = 4) -> str:
    """A seed program (or one from ``sources``) after one to ``max_mutations`` structural or
    lexical mutations."""
    text = draw(sources if sources is not None else st.sampled_from(seed_programs()))
    for _ in range(draw(st.integers(1, max_mutations))):
        text = draw(st.sampled_from(MUTATIONS))(draw, text)
        if len(text) > MAX_BYTES:
            break
    return text


@st.composite
def byte_mutation(draw: st.DrawFn, data: bytes) -> bytes:
    """One byte-level change: a bit flipped, bytes inserted, deleted or repeated, invalid UTF-8,
    a byte-order mark."""
    at = draw(st.integers(0, len(data)))
    kind = draw(st.integers(0, 5))
    if kind == 0 and data:
        i = min(at, len(data) - 1)
        return data[:i] + bytes([data[i] ^ (1 << draw(st.integers(0, 7)))]) + data[i + 1:]
    if kind == 1:
        return data[:at] + draw(st.binary(min_size=1, max_size=16)) + data[at:]
    if kind == 2:
        return data[:at] + data[at + draw(st.integers(1, 64)):]
    if kind == 3:
        return data[:at] + data[at:at + draw(st.integers(1, 64))] * draw(st.integers(2, 4)) + data[at:]
    if kind == 4:
        return data[:at] + draw(st.sampled_from(INVALID_UTF8)) + data[at:]
    return b"\xef\xbb\xbf" + data


@st.composite
def fuzz_inputs(draw: st.DrawFn) -> bytes:
    """One input file's bytes: most often a mutated seed, else a program from the grammar or a
    seed mutated after the grammar replaced part of it; a byte-level change now and then."""
    source = draw(st.sampled_from(("mutated", "mutated", "mutated", "grammar", "seed")))
    if source == "grammar":
        text = draw(programs())
    elif source == "seed":
        text = draw(st.sampled_from(seed_programs()))
    else:
        text = draw(mutated_text())
    data = text.encode("utf-8", errors="surrogatepass")
    if draw(st.integers(0, 4)) == 0:
        data = draw(byte_mutation(data))
    return data[:MAX_BYTES]
