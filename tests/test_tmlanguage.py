"""The TextMate grammar highlights every token class of the lark grammar, checked with a TextMate
engine (textmate-grammar-python, on the Oniguruma regex library editors use), and the committed
editor files are what tools/gen_tmlanguage.py generates."""
from __future__ import annotations

import json
import logging
import os
import re
import runpy
import string
from itertools import product
from pathlib import Path

import pytest
from lark import Lark

from texgraph.fmt import format_text
from texgraph.inputs import INPUTS
from texgraph.lang.parse import grammar_text
from texgraph.lang.resolve import CONSTANTS
from texgraph.lang.layers import LAYER_CALLS
from texgraph.ops.registry import public_ops

ROOT = Path(__file__).resolve().parents[1]
TMLANGUAGE = ROOT / "grammar" / "texgraph.tmLanguage.json"
CONFIGURATION = ROOT / "grammar" / "language-configuration.json"
LARK = Lark(grammar_text(), parser="lalr")
TERMINALS = {t.name: t for t in LARK.terminals}
WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

# Sample tokens of each named terminal (each must be a whole token by lark's own regex), and the
# scope a TextMate grammar conventionally gives that class.  A terminal added to the grammar
# fails test_every_named_terminal_has_samples until it is added here and to the generator.
SAMPLES = {
    "NAME": (["x", "_a1", "snow_line", "Tiles2"], "variable."),
    "NUMBER": (["0", "42", "1.0", "1.", ".5", "2e3", "1.5E-3", "7e+1"], "constant.numeric."),
    "HEX_COLOR": (["#fff", "#FFFF", "#4a4540", "#A0B1C2D3"], "constant.other.color."),
    "STRING": (['"lib/shapes.tg"', '""', '"a b // c"'], "string.quoted.double."),
    "COMMENT": (["// a comment", "//", "// \"not a string\" /* nor this"], "comment.line."),
    "BLOCK_COMMENT": (["/* a */", "/**/", "/* two\nlines */", "/* // */"], "comment.block."),
    "COMPARE": (["==", "!=", "<=", ">=", "<", ">"], "keyword.operator.comparison."),
    "ADD_OP": (["+", "-"], "keyword.operator.arithmetic."),
    "MUL_OP": (["*", "/", "%"], "keyword.operator.arithmetic."),
    "TEXTURE_KIND": (["1d", "2d", "3d", "2darray", "cube"], "storage.type."),
    "SCENE_KIND": (["camera", "light", "environment", "material", "object"], "keyword.declaration."),
}
OPERATOR_TERMINALS = ("COMPARE", "ADD_OP", "MUL_OP")
TYPE_WORDS = {TERMINALS[s.name].pattern.value for r in LARK.rules if r.origin.name == "type" for s in r.expansion}
# What a NAME may be highlighted as, by where it stands.
NAME_SCOPES = ("variable.", "entity.name.", "support.function.", "constant.language.math.")


def _expected_for_keyword(text: str) -> tuple[str, ...]:
    if text in TYPE_WORDS:
        return ("storage.type.",)
    if WORD.fullmatch(text):
        return ("keyword.", "constant.language.boolean.")
    return ("keyword.operator.", "punctuation.")


@pytest.fixture(scope="module")
def highlight(tmp_path_factory):
    """``highlight(text)``: the TextMate scopes of each character, keyed by (line, column), 0-based."""
    here = os.getcwd()
    os.chdir(tmp_path_factory.mktemp("textmate"))  # the engine makes a cache folder in the cwd on import
    try:
        from textmate_grammar.parsers.base import LanguageParser
    finally:
        os.chdir(here)
    logging.getLogger("textmate_grammar").setLevel(logging.ERROR)
    parser = LanguageParser(json.loads(TMLANGUAGE.read_text(encoding="utf-8")))

    def scopes(text: str) -> dict[tuple[int, int], list[str]]:
        out: dict[tuple[int, int], list[str]] = {}
        for (line, col), token, names in parser.parse_string(text).flatten():
            for k, ch in enumerate(token):
                out[(line, col + k)] = names
        return out

    return scopes


def _scope_of_span(scopes, line: int, col: int, text: str) -> set[str]:
    """The scopes every character of ``text`` (starting at line, col; 0-based) carries."""
    common: set[str] | None = None
    for k, ch in enumerate(text):
        if ch == "\n":
            line, col = line + 1, -k - 1
            continue
        got = set(scopes.get((line, col + k), []))
        common = got if common is None else common & got
    return common or set()


def _assert_scope(scopes, line: int, col: int, text: str, prefixes: tuple[str, ...], context: str) -> None:
    got = _scope_of_span(scopes, line, col, text)
    assert any(s.startswith(prefixes) for s in got), \
        f"{text!r} in {context!r} is highlighted {sorted(got)}, expected a scope starting {prefixes}"


# ---------------------------------------------------------------------------------- generated

def test_committed_editor_files_are_generated():
    generator = runpy.run_path(str(ROOT / "tools" / "gen_tmlanguage.py"))
    for path, text in generator["outputs"]().items():
        assert path.read_text(encoding="utf-8") == text, \
            f"{path.relative_to(ROOT)} is out of date: run 'python tools/gen_tmlanguage.py'"


# ---------------------------------------------------------------------------------- every token class

def test_every_named_terminal_has_samples():
    named = {t.name for t in LARK.terminals if t.pattern.type == "re" and t.name not in LARK.ignore_tokens}
    named |= {n for n in LARK.ignore_tokens if n != "WS"}
    assert named == set(SAMPLES), "add samples (and highlighting) for new terminals"
    for name, (samples, _) in SAMPLES.items():
        regex = re.compile(TERMINALS[name].pattern.to_regexp(), re.S)
        for s in samples:
            assert regex.fullmatch(s), f"{s!r} is not a {name} token"


@pytest.mark.parametrize("name", OPERATOR_TERMINALS)
def test_operator_samples_are_every_operator(name):
    """Every string of up to two punctuation characters that lark reads as the operator."""
    regex = re.compile(TERMINALS[name].pattern.to_regexp())
    found = {"".join(p) for n in (1, 2) for p in product(string.punctuation, repeat=n)
             if regex.fullmatch("".join(p))}
    assert found == set(SAMPLES[name][0])


@pytest.mark.parametrize("name", sorted(SAMPLES))
def test_named_terminals_are_highlighted(highlight, name):
    samples, prefix = SAMPLES[name]
    for s in samples:
        # A scene word is a keyword only where it opens a declaration (elsewhere it is a name).
        text = f"{s} x = f()" if name == "SCENE_KIND" else s
        _assert_scope(highlight(text), 0, 0, s, (prefix,), text)


def test_every_keyword_and_symbol_is_highlighted(highlight):
    keywords = [t.pattern.value for t in LARK.terminals if t.pattern.type == "str"]
    assert {"let", "fn", "float", "->", "("} <= set(keywords)
    for k in keywords:
        _assert_scope(highlight(k), 0, 0, k, _expected_for_keyword(k), k)
        # and in a line, next to other tokens
        line = f"a {k} b"
        _assert_scope(highlight(line), 0, 2, k, _expected_for_keyword(k), line)


def test_op_names_are_support_functions_when_called(highlight):
    ops = sorted([*public_ops(), *LAYER_CALLS])
    assert {"mix", "sin", "fbm", "decal", "detail"} <= set(ops)
    line = " ".join(f"{op}(x)" for op in ops)
    scopes = highlight(line)
    col = 0
    for op in ops:
        _assert_scope(scopes, 0, col, op, ("support.function.",), op)
        col += len(op) + 4
    # An enum value that is also an op name is a plain name.
    _assert_scope(highlight("turbulence(p, kind: abs)"), 0, 20, "abs", ("variable.other.",), "kind: abs")


def test_builtins_and_definitions(highlight):
    for name in INPUTS:
        _assert_scope(highlight(f"{name} * 2"), 0, 0, name, ("variable.language.",), name)
    for name in CONSTANTS:
        _assert_scope(highlight(f"2 * {name}"), 0, 4, name, ("constant.language.",), name)
    _assert_scope(highlight("let snow = 1"), 0, 4, "snow", ("variable.other.definition.",), "let")
    _assert_scope(highlight("fn grout(cell: vec2) -> float {"), 0, 3, "grout", ("entity.name.function.",), "fn")
    _assert_scope(highlight("fn grout(cell: vec2) -> float {"), 0, 9, "cell", ("variable.parameter.",), "fn")
    _assert_scope(highlight("grout(cell, width: 0.06)"), 0, 0, "grout", ("entity.name.function.call.",), "call")
    _assert_scope(highlight("grout(cell, width: 0.06)"), 0, 12, "width", ("variable.parameter.",), "kwarg")
    _assert_scope(highlight("p.xy"), 0, 2, "xy", ("variable.other.member.",), "swizzle")


_READ: list = []


def _record(token):
    _READ.append(token)
    return token


# The parser's own (contextual) lexer, reporting every token it reads: a word like 'light' is a
# scene keyword where a declaration starts and a name elsewhere, as the parser reads it.
_CONTEXTUAL = Lark(grammar_text(), parser="lalr", lexer_callbacks={t.name: _record for t in LARK.terminals})


def _lark_tokens(text: str):
    """Every token lark reads in ``text`` while parsing it, comments included."""
    _READ.clear()
    _CONTEXTUAL.parse(text)
    return [t for t in _READ if t.type != "WS"]


def _expected(token) -> tuple[str, ...]:
    if token.type in SAMPLES:
        return NAME_SCOPES if token.type == "NAME" else (SAMPLES[token.type][1],)
    return _expected_for_keyword(str(token))


SOURCES = sorted((ROOT / "examples").rglob("*.tg"))


@pytest.mark.parametrize("path", SOURCES, ids=lambda p: str(p.relative_to(ROOT / "examples")))
def test_files_highlight_as_lark_reads_them(highlight, path):
    """Each token lark reads in a real file is highlighted with a scope of its class."""
    text = path.read_text(encoding="utf-8")
    _check_file(highlight, text, str(path))


def test_every_construct_highlights_as_lark_reads_it(highlight):
    text = format_text("""// every construct
import "lib/shapes.tg" /* block */
param scale: float = 4.0 in [0.5, 32]
param tint: color = #A0B1C2
let p: vec3 = position * scale + vec3(.5, 1., 2e-3)
let b = not (p.x < 1) and p.y >= 0 or (p.z != 2) == true
let q = if b then -p.x % 2 else +p.y / 3
fn f(x: float, k: float = 2) -> float {
    let t = x * k
    return t - tau
}
output albedo: color = ramp(f(q, k: 3), [(0, #000), (1, tint)])
""")
    _check_file(highlight, text, "constructs")


def _check_file(highlight, text: str, name: str) -> None:
    scopes = highlight(text)
    tokens = _lark_tokens(text)
    assert tokens
    for tok in tokens:
        _assert_scope(scopes, tok.line - 1, tok.column - 1, str(tok), _expected(tok), f"{name}:{tok.line}")


# ---------------------------------------------------------------------------------- configuration

def test_language_configuration_matches_the_grammar():
    config = json.loads(CONFIGURATION.read_text(encoding="utf-8"))
    line, (open_, close) = config["comments"]["lineComment"], config["comments"]["blockComment"]
    assert re.fullmatch(TERMINALS["COMMENT"].pattern.to_regexp(), line + " x")
    assert re.fullmatch(TERMINALS["BLOCK_COMMENT"].pattern.to_regexp(), f"{open_} x {close}", re.S)
    symbols = {t.pattern.value for t in LARK.terminals if t.pattern.type == "str"}
    pairs = {tuple(p) for p in config["brackets"]}
    assert pairs == {p for p in [("(", ")"), ("[", "]"), ("{", "}")] if set(p) <= symbols}
    assert pairs <= {(p["open"], p["close"]) for p in config["autoClosingPairs"]}
    assert pairs <= {tuple(p) for p in config["surroundingPairs"]}


def test_vscode_extension_wires_the_grammar_and_the_server():
    ext = ROOT / "editors" / "vscode"
    package = json.loads((ext / "package.json").read_text(encoding="utf-8"))
    grammar = json.loads(TMLANGUAGE.read_text(encoding="utf-8"))
    (language,) = package["contributes"]["languages"]
    (tm,) = package["contributes"]["grammars"]
    assert language["id"] == tm["language"] == "texgraph"
    assert language["extensions"] == [".tg"] and grammar["fileTypes"] == ["tg"]
    assert tm["scopeName"] == grammar["scopeName"] == "source.texgraph"
    # The grammar files are copied in by sync-grammar.js (run before packaging) from grammar/.
    sync = (ext / "sync-grammar.js").read_text(encoding="utf-8")
    for target, source in [(tm["path"], TMLANGUAGE), (language["configuration"], CONFIGURATION)]:
        assert Path(target).name == source.name and source.name in sync
        assert f'"{Path(target).parent.name}"' in sync or Path(target).parent == Path(".")
    extension = (ext / package["main"]).read_text(encoding="utf-8")
    assert '"lsp"' in extension and "vscode-languageclient" in package["dependencies"]
