"""The parser: source text to the AST, with precedence, literals, every declaration and the span
of every node.  (Programs that must not parse are in test_errors.py.)"""
from __future__ import annotations

import re

import pytest

from texgraph.diagnostics import Span
from texgraph.lang import ast
from texgraph.lang.parse import CONTEXTUAL_KEYWORDS, grammar_text, keywords, parse_file, parse_text


def sexpr(e) -> str:
    """An expression as an s-expression, to check its shape at a glance."""
    if isinstance(e, ast.Number):
        return e.text
    if isinstance(e, ast.HexColor):
        return e.text
    if isinstance(e, ast.Bool):
        return str(e.value).lower()
    if isinstance(e, ast.Name):
        return e.name
    if isinstance(e, ast.Binary):
        return f"({e.op} {sexpr(e.left)} {sexpr(e.right)})"
    if isinstance(e, ast.Unary):
        return f"({e.op} {sexpr(e.operand)})"
    if isinstance(e, ast.Select):
        return f"(if {sexpr(e.cond)} {sexpr(e.then)} {sexpr(e.otherwise)})"
    if isinstance(e, ast.Swizzle):
        return f"(. {sexpr(e.base)} {e.members})"
    if isinstance(e, ast.Vector):
        return "(vec " + " ".join(sexpr(x) for x in e.items) + ")"
    if isinstance(e, ast.ListExpr):
        return " ".join(["(list"] + [sexpr(x) for x in e.items]) + ")"
    if isinstance(e, ast.Call):
        parts = [sexpr(a) for a in e.args] + [f"{k.name}={sexpr(k.value)}" for k in e.kwargs]
        return f"({e.callee} {' '.join(parts)})".replace(" )", ")")
    raise AssertionError(e)


def expr(text: str):
    decl, = parse_text(f"output o: float = {text}\n", "p.tg").decls
    return decl.value


@pytest.mark.parametrize("text, shape", [
    ("1 + 2 * 3", "(+ 1 (* 2 3))"),
    ("(1 + 2) * 3", "(* (+ 1 2) 3)"),
    ("a - b - c", "(- (- a b) c)"),
    ("a / b * c % d", "(% (* (/ a b) c) d)"),
    ("-a * b", "(* (- a) b)"),
    ("- -a", "(- (- a))"),
    ("+a", "a"),
    ("-a.x", "(- (. a x))"),
    ("a.xy.x", "(. (. a xy) x)"),
    ("f(a).x", "(. (f a) x)"),
    ("a + b < c * d", "(< (+ a b) (* c d))"),
    ("a < b and c >= d or not e == f", "(or (and (< a b) (>= c d)) (not (== e f)))"),
    ("not not a", "(not (not a))"),
    ("a or b and c", "(or a (and b c))"),
    ("if a < b then 1 else 2 + 3", "(if (< a b) 1 (+ 2 3))"),
    ("if a then if b then 1 else 2 else 3", "(if a (if b 1 2) 3)"),
    ("1 + (if a then 1 else 0)", "(+ 1 (if a 1 0))"),
    ("(1, 2)", "(vec 1 2)"),
    ("(1, 2, 3, 4,)", "(vec 1 2 3 4)"),
    ("((a))", "a"),
    ("[(0, #000), (1, #fff)]", "(list (vec 0 #000) (vec 1 #fff))"),
    ("[]", "(list)"),
    ("f()", "(f)"),
    ("f(a, b,)", "(f a b)"),
    ("mix(a, b, t: 0.5)", "(mix a b t=0.5)"),
    ("vec3(uv, 1)", "(vec3 uv 1)"),
    ("color(1)", "(color 1)"),
    ("true", "true"),
    ("false", "false"),
])
def test_precedence_and_shape(text, shape):
    assert sexpr(expr(text)) == shape


@pytest.mark.parametrize("text, is_int", [("1", True), ("42", True), ("1.5", False), (".5", False),
                                          ("1.", False), ("1e3", False), ("2.5E-3", False), ("0", True)])
def test_numbers(text, is_int):
    e = expr(text)
    assert isinstance(e, ast.Number) and e.text == text and e.is_int == is_int


@pytest.mark.parametrize("text", ["#fff", "#FfFf", "#a0b1c2", "#a0b1c2d3"])
def test_hex_colours(text):
    e = expr(text)
    assert isinstance(e, ast.HexColor) and e.text == text


def test_every_declaration_with_its_spans():
    src = ('import "lib/a.tg"\n'
           "param k: float = 2 in [0, 4]\n"
           "let a: vec2 = uv * k  // comment\n"
           "/* block\n   comment */ output o: color = mix(#fff, #00000080.rgb, t: a.x)\n"
           "fn f(x: float, y: vec2 = (1, 2,),) -> float { let z = x * 2 return z + y.x }\n")
    imp, param, let, out, fn = parse_text(src, "p.tg").decls
    s = lambda line, col, end: Span("p.tg", line, col, line, end)  # noqa: E731

    assert isinstance(imp, ast.Import) and imp.path == "lib/a.tg" and imp.name_span == s(1, 8, 18)
    assert isinstance(param, ast.Param) and (param.name, param.type.name) == ("k", "float")
    assert param.name_span == s(2, 7, 8) and param.type.span == s(2, 10, 15) and param.span == s(2, 1, 29)
    assert sexpr(param.default) == "2" and [sexpr(b) for b in param.range] == ["0", "4"]
    assert [b.span for b in param.range] == [s(2, 24, 25), s(2, 27, 28)]

    assert isinstance(let, ast.Let) and let.type.name == "vec2" and sexpr(let.value) == "(* uv k)"
    assert let.value.span == s(3, 15, 21) and let.value.op_span == s(3, 18, 19)

    assert isinstance(out, ast.Output) and out.name_span == s(5, 22, 23) and out.type.name == "color"
    call = out.value
    assert call.callee_span == s(5, 33, 36) and call.span == s(5, 33, 65)
    assert [a.span for a in call.args] == [s(5, 37, 41), s(5, 43, 56)]
    assert call.args[1].member_span == s(5, 53, 56)
    kw, = call.kwargs
    assert (kw.name, kw.span, kw.value.span) == ("t", s(5, 58, 59), s(5, 61, 64))

    assert isinstance(fn, ast.Fn) and fn.result.name == "float" and fn.name_span == s(6, 4, 5)
    assert [(p.name, p.type.name, p.default and sexpr(p.default)) for p in fn.params] == \
        [("x", "float", None), ("y", "vec2", "(vec 1 2)")]
    assert [(z.name, sexpr(z.value)) for z in fn.lets] == [("z", "(* x 2)")]
    assert sexpr(fn.body) == "(+ z (. y x))"


def test_whitespace_and_newlines_do_not_matter():
    one = parse_text("output o: float = mix(1, 2, 0.5)\n", "a.tg").decls[0]
    many = parse_text("output\n  o\n  :\n  float =\n    mix(1,\n        2,\n        0.5)\n", "a.tg").decls[0]
    assert sexpr(one.value) == sexpr(many.value) and (one.name, one.type.name) == (many.name, many.type.name)
    assert many.value.span == Span("a.tg", 5, 5, 7, 13)


def test_several_declarations_on_one_line():
    decls = parse_text("let a = 1 let b = a output o: float = b", "a.tg").decls
    assert [d.name for d in decls] == ["a", "b", "o"]


def test_comments_are_ignored_where_they_stand():
    src = "// head\noutput /* here */ o: float = 1 + // tail\n 2 /* end */\n"
    decl, = parse_text(src, "c.tg").decls
    assert sexpr(decl.value) == "(+ 1 2)"


def test_empty_source_parses_to_no_declarations():
    assert parse_text("", "e.tg").decls == []
    assert parse_text("  \n// only a comment\n", "e.tg").decls == []


def test_parse_file_names_the_file(tmp_path):
    path = tmp_path / "f.tg"
    path.write_text("output o: float = 1\n")
    assert parse_file(path).decls[0].name_span.file == str(path)
    assert parse_file(path, "shown.tg").decls[0].name_span.file == "shown.tg"


def test_keywords_come_from_the_grammar():
    words = keywords()
    assert {"let", "param", "output", "fn", "import", "return", "if", "then", "else", "and", "or", "not",
            "true", "false", "in", "float", "vec2", "vec3", "vec4", "color", "rgba", "int", "bool"} <= words
    scene_words = re.search(r"SCENE_KIND\.\d+: /\(([a-z|]+)\)", grammar_text()).group(1).split("|")
    for w in words | CONTEXTUAL_KEYWORDS:
        assert f'"{w}"' in grammar_text() or w in scene_words
    assert not words & CONTEXTUAL_KEYWORDS  # those stay usable as names
