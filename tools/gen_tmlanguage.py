#!/usr/bin/env python3
"""Generate the editor grammars from the language's own sources, so they cannot drift:

* grammar/texgraph.tmLanguage.json: the TextMate grammar (VS Code, Sublime Text, ...).  Its
  keywords, operators and token regexes come from grammar/texgraph.lark (through lark's loader);
  op names (highlighted as support.function) from the op registry; built-in inputs and constants
  from the resolver.
* grammar/language-configuration.json: comments, brackets and auto-closing pairs.

    python tools/gen_tmlanguage.py           rewrite both files
    python tools/gen_tmlanguage.py --check   exit 1 if either is out of date

tests/test_tmlanguage.py checks the committed files equal what this prints, and highlights every
token class of the lark grammar with a TextMate engine.
"""
from __future__ import annotations

import json
import re
import sys
from pathlib import Path

from lark import Lark

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from texgraph.inputs import INPUTS  # noqa: E402
from texgraph.lang.parse import grammar_text  # noqa: E402
from texgraph.lang.resolve import CONSTANTS  # noqa: E402
from texgraph.lang.layers import LAYER_CALLS  # noqa: E402
from texgraph.ops.registry import public_ops  # noqa: E402

TMLANGUAGE = ROOT / "grammar" / "texgraph.tmLanguage.json"
CONFIGURATION = ROOT / "grammar" / "language-configuration.json"
SUFFIX = "texgraph"

# Scopes of the words and symbols that have a conventional one; any other keyword the grammar
# grows is still highlighted, as keyword.other (words) or keyword.operator (symbols).
WORD_SCOPES = {
    "import": "keyword.control.import",
    "if": "keyword.control.conditional", "then": "keyword.control.conditional",
    "else": "keyword.control.conditional", "return": "keyword.control.return",
    "and": "keyword.operator.logical", "or": "keyword.operator.logical", "not": "keyword.operator.logical",
    "in": "keyword.operator.range",
    "true": "constant.language.boolean", "false": "constant.language.boolean",
}
DECLARATION = "keyword.declaration"  # the first word of a *_decl rule
TYPE = "storage.type.primitive"  # the words of the `type` rule
SYMBOL_SCOPES = {
    "->": "keyword.operator.arrow", "=": "keyword.operator.assignment",
    "+": "keyword.operator.arithmetic", "-": "keyword.operator.arithmetic",
    ":": "punctuation.separator.colon", ",": "punctuation.separator.comma", ".": "punctuation.accessor",
    "(": "punctuation.section.parens.begin", ")": "punctuation.section.parens.end",
    "[": "punctuation.section.brackets.begin", "]": "punctuation.section.brackets.end",
    "{": "punctuation.section.braces.begin", "}": "punctuation.section.braces.end",
}
# Named terminals whose lark regex is used as it is (a TextMate grammar matches one line at a time,
# which these regexes do too).
REGEX_TERMINALS = {
    "STRING": "string.quoted.double",
    "HEX_COLOR": "constant.other.color.rgb-value",
    "NUMBER": "constant.numeric",
    "COMPARE": "keyword.operator.comparison",
    "ADD_OP": "keyword.operator.arithmetic",
    "MUL_OP": "keyword.operator.arithmetic",
    "NAME": "variable.other",
    "TEXTURE_KIND": "storage.type.texture",
}
BRACKETS = {"(": ")", "[": "]", "{": "}"}
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_IDENT_BEFORE = r"(?<![A-Za-z0-9_])"
_IDENT_AFTER = r"(?![A-Za-z0-9_])"


def _lark() -> Lark:
    return Lark(grammar_text(), parser="lalr")


def _scope(name: str) -> dict:
    return {"name": f"{name}.{SUFFIX}"}


def _alternation(words) -> str:
    return "|".join(re.escape(w) for w in sorted(words, key=lambda w: (-len(w), w)))


def _words(parser: Lark) -> dict[str, str]:
    """Each keyword of the grammar and its scope."""
    by_name = {t.name: t.pattern.value for t in parser.terminals if t.pattern.type == "str"}
    types = {by_name[s.name] for r in parser.rules if r.origin.name == "type" for s in r.expansion}
    decls = {by_name[r.expansion[0].name] for r in parser.rules
             if r.origin.name.endswith("_decl") and r.expansion and r.expansion[0].name in by_name}
    scopes = {}
    for word in filter(_WORD.fullmatch, by_name.values()):
        scopes[word] = TYPE if word in types else DECLARATION if word in decls else \
            WORD_SCOPES.get(word, "keyword.other")
    return scopes


def _declarations(parser: Lark) -> dict[str, str]:
    """Declaration keywords followed by the name they declare, and the scope of that name."""
    names = {}
    for r in parser.rules:
        exp = [s.name for s in r.expansion]
        if r.origin.name.endswith("_decl") and len(exp) >= 2 and exp[1] == "NAME":
            pattern = next(t.pattern for t in parser.terminals if t.name == exp[0])
            # A word, or a terminal of alternative words (SCENE_KIND: "(camera|light|...)").
            keywords = [pattern.value] if pattern.type == "str" else \
                re.match(r"\(([A-Za-z|]+)\)", pattern.value).group(1).split("|")
            for keyword in keywords:
                names[keyword] = "entity.name.function" if r.origin.name == "fn_decl" else "variable.other.definition"
    return names


def tmlanguage() -> dict:
    """The TextMate grammar, as a JSON-able dict."""
    parser = _lark()
    terminals = {t.name: t for t in parser.terminals}
    name_re = terminals["NAME"].pattern.value
    words = _words(parser)
    repo: dict[str, dict] = {}

    repo["comments"] = {"patterns": [
        {"name": f"comment.line.double-slash.{SUFFIX}", "match": terminals["COMMENT"].pattern.value},
        {"name": f"comment.block.{SUFFIX}", "begin": r"/\*", "end": r"\*/"},
    ]}
    repo["literals"] = {"patterns": [
        # A kind word called like a function is a name: `cube(room)` is an environment constructor.
        {**_scope(REGEX_TERMINALS["TEXTURE_KIND"]),
         "match": _IDENT_BEFORE + terminals["TEXTURE_KIND"].pattern.value + r"(?!\s*\()"},
        {**_scope(REGEX_TERMINALS["STRING"]), "match": terminals["STRING"].pattern.value},
        {**_scope(REGEX_TERMINALS["HEX_COLOR"]), "match": terminals["HEX_COLOR"].pattern.value},
        {**_scope(REGEX_TERMINALS["NUMBER"]),
         "match": _IDENT_BEFORE + terminals["NUMBER"].pattern.value + _IDENT_AFTER},
    ]}
    decl_patterns = []
    for scope in sorted(set(_declarations(parser).values())):
        keys = [k for k, v in _declarations(parser).items() if v == scope]
        decl_patterns.append({"match": rf"\b({_alternation(keys)})\s+({name_re})\b",
                              "captures": {"1": _scope(DECLARATION), "2": _scope(scope)}})
    repo["declarations"] = {"patterns": decl_patterns}
    by_scope: dict[str, list[str]] = {}
    for word, scope in words.items():
        by_scope.setdefault(scope, []).append(word)
    repo["keywords"] = {"patterns": [{**_scope(scope), "match": rf"\b({_alternation(ws)})\b"}
                                     for scope, ws in sorted(by_scope.items())]}
    ops = sorted([*public_ops(), *LAYER_CALLS])  # the layer calls are called like ops
    repo["builtins"] = {"patterns": [
        {**_scope("support.function.builtin"), "match": rf"\b({_alternation(ops)})\b(?=\s*\()"},
        {**_scope("variable.language.input"), "match": rf"\b({_alternation(INPUTS)})\b"},
        {**_scope("constant.language.math"), "match": rf"\b({_alternation(CONSTANTS)})\b"},
    ]}
    repo["names"] = {"patterns": [
        {**_scope("entity.name.function.call"), "match": rf"\b{name_re}\b(?=\s*\()"},
        {**_scope("variable.parameter"), "match": rf"\b{name_re}\b(?=\s*:)"},
        {"match": rf"(\.)\s*({name_re})\b",
         "captures": {"1": _scope(SYMBOL_SCOPES["."]), "2": _scope("variable.other.member")}},
        {**_scope(REGEX_TERMINALS["NAME"]), "match": rf"\b{name_re}\b"},
    ]}
    # Longer symbols first, so '->' is not read as '-' then '>', nor '==' as '=' twice.
    symbols = [t.pattern.value for t in parser.terminals
               if t.pattern.type == "str" and not _WORD.fullmatch(t.pattern.value)]
    longer = sorted((s for s in symbols if len(s) > 1), key=lambda s: (-len(s), s))
    single = sorted(s for s in symbols if len(s) == 1)
    operators = [{**_scope(SYMBOL_SCOPES.get(s, "keyword.operator")), "match": re.escape(s)} for s in longer]
    operators += [{**_scope(REGEX_TERMINALS[n]), "match": terminals[n].pattern.value}
                  for n in ("COMPARE", "ADD_OP", "MUL_OP")]
    operators += [{**_scope(SYMBOL_SCOPES.get(s, "keyword.operator")), "match": re.escape(s)} for s in single]
    repo["operators"] = {"patterns": operators}
    order = ["comments", "literals", "declarations", "keywords", "builtins", "names", "operators"]
    return {
        "information_for_contributors": [
            "Generated by tools/gen_tmlanguage.py from grammar/texgraph.lark and the op registry: "
            "do not edit, run 'python tools/gen_tmlanguage.py'."],
        "name": "texgraph",
        "scopeName": f"source.{SUFFIX}",
        "fileTypes": ["tg"],
        "patterns": [{"include": f"#{k}"} for k in order],
        "repository": repo,
    }


def language_configuration() -> dict:
    """Comments, brackets and pairs for VS Code's language configuration."""
    symbols = {t.pattern.value for t in _lark().terminals if t.pattern.type == "str"}
    pairs = [[o, c] for o, c in BRACKETS.items() if o in symbols and c in symbols]
    return {
        "comments": {"lineComment": "//", "blockComment": ["/*", "*/"]},
        "brackets": pairs,
        "autoClosingPairs": [{"open": o, "close": c} for o, c in pairs]
        + [{"open": '"', "close": '"', "notIn": ["string", "comment"]},
           {"open": "/*", "close": " */", "notIn": ["string"]}],
        "surroundingPairs": pairs + [['"', '"']],
        "indentationRules": {"increaseIndentPattern": r"\{[^}\"]*$", "decreaseIndentPattern": r"^\s*\}"},
    }


def dumps(obj: dict) -> str:
    return json.dumps(obj, indent=2, ensure_ascii=False) + "\n"


def outputs() -> dict[Path, str]:
    """Each generated file and its text."""
    return {TMLANGUAGE: dumps(tmlanguage()), CONFIGURATION: dumps(language_configuration())}


def main(argv: list[str]) -> int:
    check = argv == ["--check"]
    if argv and not check:
        print(__doc__, file=sys.stderr)
        return 2
    stale = [p for p, text in outputs().items() if not p.is_file() or p.read_text(encoding="utf-8") != text]
    for path in stale:
        rel = path.relative_to(ROOT)
        if check:
            print(f"{rel} is out of date: run 'python tools/gen_tmlanguage.py'", file=sys.stderr)
        else:
            path.write_text(outputs()[path], encoding="utf-8")
            print(f"wrote {rel}", file=sys.stderr)
    return 1 if check and stale else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
