"""Hypothesis strategies that write programs from the grammar itself.

The rules and terminals come from lark's own loading of ``grammar/texgraph.lark`` (the compiled
rules, with ``*``, ``?`` and ``|`` already turned into plain alternatives), so the generator
follows the grammar as it changes.  Names are drawn mostly from a vocabulary of what a program can
mean (ops, their keyword arguments, built-in inputs, swizzles, declared-looking names, names that
look like GLSL helpers) so that generated programs get past name resolution often enough to reach
the backends.
"""
from __future__ import annotations

from functools import lru_cache

from hypothesis import strategies as st
from lark import Lark
from lark.grammar import Rule, Terminal
from lark.lexer import PatternStr, TerminalDef

from texgraph.inputs import ALL_INPUTS
from texgraph.lang.parse import grammar_text, keywords
from texgraph.ops.registry import public_ops

MAX_DEPTH = 12   # past this, every rule takes its shallowest alternative
MAX_TOKENS = 600  # past this too: keeps one program a few kilobytes at most

# Names a texture or binding may take that the GLSL helpers of textures also use: they must
# mangle apart (issue 15).
HELPER_LIKE = ("sample_2d", "lod", "wrap", "axis", "reduce", "deriv", "taps", "radial", "level_2d", "mip_2d",
               "main", "tg_x", "gl_FragColor", "texture", "sampler2D", "uniform", "precision", "out")
LOCAL_NAMES = ("a", "b", "c", "n", "p", "q", "t", "x", "y", "o", "albedo", "height", "scale", "tex", "m", "cam")
SWIZZLES = ("x", "y", "z", "w", "xy", "xyz", "rgb", "r", "a", "zyx", "xxxx", "q", "xyzwx")
NUMBERS = ("0", "1", "2", "0.5", "1.0", "3", "8", "16", "1e-8", "1e30", "1e39", "1e999999", "0.0", "4294967296",
           "340282356779733661637539395458142568448", "9" * 400, ".5", "1.", "1e-400")
STRINGS = ('"lib/shapes.tg"', '"textures/checker.png"', '"textures/brick_albedo.png"', '"models/sphere.obj"',
           '"textures/room_px.png"', '"nowhere.tg"', '"/dev/null"', '"."', '"lib"', '""', '"' + "d/" * 300 + 'x"',
           '"' + "x" * 5000 + '.png"', '"textures/sky.hdr"', '"abs"', '"sRGB Encoded Rec.709 (sRGB)"')
# Between tokens: mostly a space, sometimes a line break or a comment (which fmt must keep).
SEPARATORS = (" ",) * 8 + ("\n", "\n\n", "\t", " /* c */ ", " // c\n", "\r\n")


@lru_cache(maxsize=1)
def grammar() -> Lark:
    """lark's compiled form of the grammar file (the same file the parser reads)."""
    return Lark(grammar_text(), parser="lalr", propagate_positions=True)


@lru_cache(maxsize=1)
def vocabulary() -> tuple[str, ...]:
    """Identifiers worth drawing: ops, their parameter names and enum values, inputs, locals."""
    words: set[str] = set(ALL_INPUTS) | set(LOCAL_NAMES) | set(SWIZZLES) | set(HELPER_LIKE)
    for name, op in public_ops().items():
        words.add(name)
        for p in op.params:
            words.add(p.name)
            words.update(str(c) for c in p.choices)
    words.update(("pi", "tau", "sphere", "plane", "box", "mesh", "surface", "perspective", "directional",
                  "point", "uniform", "repeat", "clamp", "mirror", "mipmap", "linear", "nearest"))
    return tuple(sorted(w for w in words if w.isidentifier() and w not in keywords()))


def _rules() -> dict[str, list[Rule]]:
    out: dict[str, list[Rule]] = {}
    for r in grammar().rules:
        out.setdefault(r.origin.name, []).append(r)
    return out


@lru_cache(maxsize=1)
def _alternatives() -> dict[str, tuple[tuple[str, ...], ...]]:
    """Each rule's alternatives as tuples of symbol names, shallowest first (hypothesis shrinks
    towards the first), with every rule's minimal derivation height computed to a fixpoint."""
    rules = _rules()
    height: dict[str, float] = {name: float("inf") for name in rules}

    def h(sym) -> float:
        return 0 if isinstance(sym, Terminal) else height[sym.name]

    changed = True
    while changed:
        changed = False
        for name, alts in rules.items():
            best = min(1 + max((h(s) for s in r.expansion), default=0) for r in alts)
            if best < height[name]:
                height[name], changed = best, True
    return {name: tuple(tuple(s.name for s in r.expansion)
                        for r in sorted(alts, key=lambda r: 1 + max((h(s) for s in r.expansion), default=0)))
            for name, alts in rules.items()}


@lru_cache(maxsize=1)
def _terminals() -> dict[str, TerminalDef]:
    return {t.name: t for t in grammar().terminals}


def _regex(term: TerminalDef) -> st.SearchStrategy[str]:
    return st.from_regex(term.pattern.to_regexp(), fullmatch=True)


def terminal(name: str) -> st.SearchStrategy[str]:
    """Text for one token of terminal ``name``: a curated choice for names, numbers and strings,
    with the terminal's own pattern as the alternative."""
    term = _terminals()[name]
    if isinstance(term.pattern, PatternStr):
        return st.just(term.pattern.value)
    curated = {"NAME": vocabulary(), "NUMBER": NUMBERS, "STRING": STRINGS}.get(name)
    if curated is None:
        return _regex(term)
    names = _regex(term).filter(lambda s: s not in keywords()) if name == "NAME" else _regex(term)
    return st.one_of(st.sampled_from(curated), names) if name != "STRING" else st.one_of(
        st.sampled_from(curated), names.filter(lambda s: "\r" not in s))


@st.composite
def derivation(draw: st.DrawFn, symbol: str = "start", max_depth: int = MAX_DEPTH) -> str:
    """A sentence of the grammar derived from ``symbol`` (``start``: a whole program, ``expr``: an
    expression), its tokens joined by spaces, line breaks or comments."""
    alternatives = _alternatives()
    tokens: list[str] = []

    def expand(sym: str, depth: int) -> None:
        if sym not in alternatives:
            tokens.append(draw(terminal(sym)))
            return
        alts = alternatives[sym]
        if depth >= max_depth or len(tokens) >= MAX_TOKENS:
            alts = alts[:1]  # the shallowest: every derivation ends
        for s in alts[draw(st.integers(0, len(alts) - 1))]:
            expand(s, depth + 1)

    expand(symbol, 0)
    return "".join(t + draw(st.sampled_from(SEPARATORS)) for t in tokens)


def programs() -> st.SearchStrategy[str]:
    """Whole programs written from the grammar."""
    return derivation("start")


def expressions(max_depth: int = 8) -> st.SearchStrategy[str]:
    """Expressions written from the grammar (to replace a subtree of a real program)."""
    return derivation("expr", max_depth)
