"""Programs that must fail, each with the exact place, message and hint of its diagnostic (as
Halide's error tests do), and the two renderings of diagnostics: text with a caret, and JSON."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import pytest

from texgraph.diagnostics import CompileError, Diagnostic, SourceCache, Span, render, render_json
from texgraph.lang.parse import MAX_NESTING, parse_text
from texgraph.lang.resolve import MAX_CHAIN, Resolver
from texgraph.ops.registry import OpDef, public_ops
from texgraph.pipeline import compile_file, compile_text


def diagnostics(src: str, name: str = "t.tg") -> list[Diagnostic]:
    """The diagnostics of compiling ``src``; it must fail with a CompileError and nothing else."""
    with pytest.raises(CompileError) as info:
        compile_text(src, name)
    return info.value.diagnostics


@dataclass
class Case:
    """One mistake: the source and the one diagnostic it must give (span end on the same line)."""

    id: str
    src: str
    line: int
    col: int
    end_col: int
    message: str
    hint: str | None = None


def check(d: Diagnostic, case: Case) -> None:
    assert (d.span.line, d.span.col, d.span.end_line, d.span.end_col, d.message, d.hint) == \
        (case.line, case.col, case.line, case.end_col, case.message, case.hint)


SYNTAX = [
    Case("unclosed paren at end of file", "output o: float = sin(uv.x\n", 1, 22, 23,
         "unclosed '('", "add ')' to close it"),
    Case("unclosed paren before next declaration", "let a = mix(uv.x, 1, 0.5\noutput o: float = a\n",
         1, 12, 13, "unclosed '('", "add ')' to close it"),
    Case("unclosed square bracket", "param p: float = 1 in [0, \noutput o: float = p\n", 1, 23, 24,
         "unclosed '['", "add ']' to close it"),
    Case("unclosed brace", "fn f(x: float) -> float { let a = x return a\noutput o: float = f(1)\n",
         1, 25, 26, "unclosed '{'", "add '}' to close it"),
    Case("unclosed bracket ignores brackets in comments", "output o: float = sin( // (\n", 1, 22, 23,
         "unclosed '('", "add ')' to close it"),
    Case("unmatched closing paren", "output o: float = 1)\n", 1, 20, 21, "unmatched ')'",
         "remove it, or open a bracket before it"),
    Case("mismatched bracket", "output o: float = (1, 2]\n", 1, 24, 25, "']' does not close the '(' at 1:19",
         "close it with ')' first"),
    Case("missing '=' in let", "let x 3\noutput o: float = x\n", 1, 7, 8, "missing '=' after 'x'",
         "bindings read 'let name = value'"),
    Case("missing '=' in output", "output o: float 3\n", 1, 17, 18, "missing '=' after 'float'",
         "outputs read 'output name: type = value'"),
    Case("missing '=' in param", "param p: float 1\noutput o: float = p\n", 1, 16, 17,
         "missing '=' after 'float'", "params read 'param name: type = default'"),
    Case("missing '=' found at the next declaration", "output o: float\nlet y = 1\n", 2, 1, 4,
         "missing '=' after 'float'", "outputs read 'output name: type = value'"),
    Case("missing ':'", "output o float = 1\n", 1, 10, 15, "unexpected 'float', expected ':'"),
    Case("missing '->'", "fn f(x: float) float { return x }\noutput o: float = f(1)\n", 1, 16, 21,
         "unexpected 'float', expected '->'"),
    Case("missing '{'", "fn f(x: float) -> float return x }\noutput o: float = f(1)\n", 1, 25, 31,
         "unexpected 'return', expected '{'"),
    Case("missing return", "fn f(x: float) -> float { let a = x }\noutput o: float = f(1)\n", 1, 37, 38,
         "missing 'return' at the end of the fn body", "a fn body is its lets, then 'return <expression>'"),
    Case("stray number", "output o: float = 1 2\n", 1, 21, 22, "unexpected '2'",
         "is an operator or a ',' missing before it?"),
    Case("stray name", "output o: float = uv.x uv\n", 1, 24, 26, "unexpected 'uv'",
         "is an operator or a ',' missing before it?"),
    Case("stray keyword", "output o: float = 1 then\n", 1, 21, 25,
         "unexpected 'then'", "declarations start with 'let', 'param', 'output', 'fn', 'import', 'texture' "
         "or a scene word ('camera', 'light', 'environment', 'material', 'object')"),
    Case("unexpected character", "output o: float = 1 $ 2\n", 1, 21, 22, "unexpected character '$'"),
    Case("unexpected non-ASCII character", "output o: float = \u2603\n", 1, 19, 20, "unexpected character '\u2603'"),
    Case("unexpected control character", "output o: float = 1 \x01\n", 1, 21, 22, "unexpected character U+0001"),
    Case("NUL in text", "output o: float = 1\x00\n", 1, 20, 21, "unexpected character U+0000"),
    Case("unterminated string", 'import "other.tg\noutput o: float = 1\n', 1, 8, 9, "unterminated string",
         "strings end on the same line with '\"'"),
    Case("malformed colour: bad digit", "output o: color = #12g\n", 1, 19, 23, "malformed colour '#12g'",
         "colours are #rgb, #rgba, #rrggbb or #rrggbbaa"),
    Case("malformed colour: too long", "output o: color = #ff00ff001\n", 1, 19, 29, "malformed colour '#ff00ff001'",
         "colours are #rgb, #rgba, #rrggbb or #rrggbbaa"),
    Case("malformed colour: five digits", "output o: color = #12345\n", 1, 19, 25, "malformed colour '#12345'",
         "colours are #rgb, #rgba, #rrggbb or #rrggbbaa"),
    Case("unterminated block comment", "output o: float = 1 /* note\n", 1, 21, 23, "unterminated comment",
         "block comments end with '*/'"),
    Case("end of file inside an expression", "output o: float = 1 +\n", 1, 22, 23,
         "unexpected end of file, expected an expression"),
    Case("end of file after a type", "output o: float", 1, 16, 17, "unexpected end of file, expected '='"),
    Case("unfinished declaration before a keyword", "output o: float = 1\nlet p = 1 +\noutput q: float = 2\n",
         3, 1, 7, "expected an expression, found 'output'", "the declaration before it is unfinished"),
    Case("missing name", "let = 3\noutput o: float = 1\n", 1, 5, 6, "expected a name after 'let', found '='"),
    Case("number as a name", "let 3 = 4\noutput o: float = 1\n", 1, 5, 6, "expected a name after 'let', found '3'"),
    Case("string in an expression", 'output o: float = "a"\n', 1, 19, 22, "a string is not a value",
         "strings name files: in 'import', 'texture' and mesh(...)"),
    Case("chained comparison", "output o: float = if 0 < uv.x < 1 then 1 else 0\n", 1, 31, 32,
         "unexpected '<': comparisons do not chain", "write 'a < b and b < c'"),
    Case("if inside an operator", "output o: float = 1 + if uv.x < 0.5 then 1 else 0\n", 1, 23, 25,
         "an 'if' inside an operator needs parentheses", "write '(if c then a else b)'"),
    Case("keyword where an expression goes", "output o: float = sin(in 1)\n", 1, 23, 25,
         "expected an expression, found 'in'"),
    Case("keyword argument without a value", "output o: float = remap(uv.x, in_lo: )\n", 1, 38, 39,
         "expected an expression, found ')'"),
]

SEMANTIC = [
    # names
    Case("unknown name, did you mean", "let scale = 2\noutput o: float = uv.x * scael\n", 2, 26, 31,
         "unknown name 'scael'", "did you mean 'scale'?"),
    Case("keyword used as a value", "output o: float = 1 + then\n", 1, 23, 27, "unknown name 'then'",
         "'then' is a keyword, not a name"),
    Case("unknown input, did you mean", "output o: float = positon.x\n", 1, 19, 26, "unknown name 'positon'",
         "did you mean 'position'?"),
    Case("a fn used as a value", "fn f(x: float) -> float { return x }\noutput o: float = f\n", 2, 19, 20,
         "unknown name 'f'", "'f' is a function: call it, 'f(...)'"),
    Case("an op used as a value", "output o: float = sin\n", 1, 19, 22, "unknown name 'sin'",
         "'sin' is a function: call it, 'sin(...)'"),
    Case("a fn cannot see top-level bindings", "let y = 1\nfn f(x: float) -> float { return y }\n"
         "output o: float = f(1)\n", 2, 34, 35, "unknown name 'y'",
         "a fn sees only its parameters, its lets and built-in inputs; pass 'y' as an argument"),
    # ops and calls
    Case("unknown op, did you mean", "output o: float = smoothstpe(0, 1, uv.x)\n", 1, 19, 29,
         "unknown op 'smoothstpe'", "did you mean 'smoothstep'?"),
    Case("unknown op, no close name", "output o: float = zzz(uv.x)\n", 1, 19, 22, "unknown op 'zzz'",
         "'texgraph ops' lists every op"),
    Case("calling a binding", "let p = 1\noutput o: float = p(1)\n", 2, 19, 20, "unknown op 'p'",
         "'p' is a value, not a function"),
    Case("calling a constant", "output o: float = pi(1)\n", 1, 19, 21, "unknown op 'pi'",
         "'pi' is a value, not a function"),
    Case("too many arguments", "output o: float = clamp(uv.x, 0, 1, 2)\n", 1, 37, 38,
         "too many arguments: 'clamp' takes 3", "clamp(x: N, lo: N, hi: N) -> N"),
    Case("missing argument", "output o: float = clamp(uv.x, 0)\n", 1, 19, 33, "missing argument 'hi' of 'clamp'",
         "clamp(x: N, lo: N, hi: N) -> N"),
    Case("too many arguments to a fn", "fn f(x: float) -> float { return x }\noutput o: float = f(1, 2)\n",
         2, 24, 25, "too many arguments: 'f' takes 1", "f(x: float) -> float"),
    Case("missing argument of a fn", "fn f(x: float, y: float) -> float { return x }\noutput o: float = f(1)\n",
         2, 19, 23, "missing argument 'y' of 'f'", "f(x: float, y: float) -> float"),
    Case("unknown keyword, did you mean", "output o: float = remap(uv.x, in_lo: 0, inlo: 1)\n", 1, 41, 45,
         "'remap' has no parameter 'inlo'", "did you mean 'in_lo'?"),
    Case("unknown keyword, signature", "output o: float = remap(uv.x, zz: 1)\n", 1, 31, 33,
         "'remap' has no parameter 'zz'",
         "remap(x: T, in_lo: T = 0.0, in_hi: T = 1.0, out_lo: T = 0.0, out_hi: T = 1.0) -> T"),
    Case("keyword given twice", "output o: float = remap(uv.x, in_lo: 0, in_lo: 1)\n", 1, 41, 46,
         "argument 'in_lo' of 'remap' is given twice"),
    Case("positional then keyword for the same parameter", "output o: float = remap(uv.x, 0, in_lo: 1)\n",
         1, 34, 39, "argument 'in_lo' of 'remap' is given twice"),
    Case("keywords on a constructor", "output o: vec2 = vec2(x: 1, y: 2)\n", 1, 23, 24,
         "vec2(...) takes no keyword arguments"),
    Case("no int conversion", "output o: float = int(uv.x)\n", 1, 19, 22, "there is no int(...) conversion",
         "use floor() for whole numbers, a comparison for a bool"),
    # types
    Case("bool where a number is needed", "output o: float = sin(true)\n", 1, 23, 27,
         "'sin': x must be a number, got bool", "'if b then 1 else 0' turns a bool into a number"),
    Case("number where a bool is needed", "output o: float = if uv.x then 1 else 0\n", 1, 22, 26,
         "'if' needs a bool, got float", "compare values to get a bool, e.g. 'x > 0.5'"),
    Case("not of a number", "output o: float = if not uv.x then 1 else 0\n", 1, 26, 30,
         "'not' needs a bool, got float", "compare values to get a bool, e.g. 'x > 0.5'"),
    Case("comparing vectors", "output o: float = if uv < 0.5 then 1 else 0\n", 1, 22, 24,
         "'<' compares numbers; a is vec2", "compare components, e.g. 'v.x < 0.5'"),
    Case("output type mismatch", "output o: float = uv\n", 1, 19, 21,
         "output 'o' is declared float, but the value is vec2", "take components with a swizzle, e.g. '.x'"),
    Case("rgba into color", "output o: color = #ff000080\n", 1, 19, 28,
         "output 'o' is declared color, but the value is rgba", "take the colour with '.rgb'"),
    Case("binding type mismatch", "let a: vec2 = position\noutput o: float = a.x\n", 1, 15, 23,
         "binding 'a' is declared vec2, but the value is vec3", "take components with a swizzle, e.g. '.xy'"),
    Case("argument of a fixed type", "output o: float = cross(uv, uv).x\n", 1, 25, 27,
         "argument 'a' of 'cross' must be vec3, but the value is vec2"),
    Case("vectors of different widths", "output o: vec2 = uv + position\n", 1, 18, 20,
         "'+': a is vec2, but b is vec3", "vectors of different widths do not mix; use a swizzle"),
    Case("vectors of different widths in a call", "output o: vec3 = mix(position, uv, 0.5)\n", 1, 32, 34,
         "'mix': b is vec2, but a is vec3", "vectors of different widths do not mix; use a swizzle"),
    Case("a vector op given a scalar", "output o: float = dot(1, 2)\n", 1, 23, 24, "'dot' needs vectors; a is int"),
    Case("fn argument type", "fn f(x: float) -> float { return x }\noutput o: float = f(uv)\n", 2, 21, 23,
         "parameter 'x' of 'f' is float, but the value is vec2", "take components with a swizzle, e.g. '.x'"),
    Case("fn result type", "fn f(x: float) -> float { return uv }\noutput o: float = f(1)\n", 1, 34, 36,
         "'f' returns float, but the value is vec2", "take components with a swizzle, e.g. '.x'"),
    Case("fn parameter default type", "fn f(x: float = uv) -> float { return x }\noutput o: float = f()\n",
         1, 17, 19, "the default of 'x' must be float, but the value is vec2",
         "take components with a swizzle, e.g. '.x'"),
    Case("int output", "output o: int = 1\n", 1, 11, 14, "output 'o' is int, but outputs are float types",
         "use float, vec2, vec3, vec4, color or rgba; 'if b then 1 else 0' turns a bool into a float"),
    Case("bool output", "output o: bool = uv.x > 0\n", 1, 11, 15, "output 'o' is bool, but outputs are float types",
         "use float, vec2, vec3, vec4, color or rgba; 'if b then 1 else 0' turns a bool into a float"),
    # vectors and swizzles
    Case("not a swizzle", "output o: float = uv.xq\n", 1, 22, 24, "'.xq' is not a swizzle",
         "use the components x, y, z, w or r, g, b, a"),
    Case("mixed swizzle sets", "output o: vec2 = position.xr\n", 1, 27, 29, "'.xr' is not a swizzle",
         "use the components x, y, z, w or r, g, b, a"),
    Case("swizzle past the width", "output o: float = uv.z\n", 1, 22, 23, "vec2 has no component 'z'",
         "a vec2 has 2 components"),
    Case("swizzle too long", "output o: vec4 = uv.xyxyx\n", 1, 21, 26,
         "a swizzle takes at most 4 components, '.xyxyx' has 5"),
    Case("swizzle of a scalar", "output o: float = uv.x.y\n", 1, 24, 25, "cannot take '.y' of a float",
         "swizzles apply to vectors and colours"),
    Case("vector of five", "output o: float = (1, 2, 3, 4, 5).x\n", 1, 19, 34,
         "a vector has 2 to 4 components, this one has 5"),
    Case("constructor width", "output o: vec3 = vec3(uv)\n", 1, 18, 26, "vec3 needs 3 components, got 2"),
    Case("constructor of a bool", "output o: vec2 = vec2(true, 1)\n", 1, 23, 27,
         "a vector component must be a number, got bool"),
    Case("list outside a ramp", "output o: float = [1, 2]\n", 1, 19, 25, "a list is only allowed as the stops of a ramp"),
    # literals
    Case("integer too large", "output o: float = 2147483648\n", 1, 19, 29, "integer 2147483648 does not fit in 32 bits",
         "write it as a float: add '.0'"),
    Case("float too large", "output o: float = 1e39\n", 1, 19, 23, "number 1e39 is too large for a float"),
    # params
    Case("param default not constant", "param p: float = uv.x\noutput o: float = p\n", 1, 18, 22,
         "the default of param 'p' must be a constant", "use literals and ops of literals, not params or inputs"),
    Case("param default of the wrong type", "param p: vec3 = (1, 2)\noutput o: float = p.x\n", 1, 17, 23,
         "the default of param 'p' must be vec3, but the value is vec2"),
    Case("param default outside its range", "param p: float = 2 in [0, 1]\noutput o: float = p\n", 1, 18, 19,
         "the default 2 of 'p' is outside its range [0, 1]"),
    Case("param empty range", "param p: float = 2 in [3, 1]\noutput o: float = p\n", 1, 24, 25, "empty range [3, 1]"),
    Case("param range bound not constant", "param p: float = 0 in [0, uv.x]\noutput o: float = p\n", 1, 27, 31,
         "a range bound must be a constant", "use literals and ops of literals, not params or inputs"),
    Case("bool param with a range", "param p: bool = true in [0, 1]\noutput o: float = if p then 1 else 0\n",
         1, 26, 27, "a bool param has no range"),
    # cycles and recursion
    Case("cycle between bindings", "let a = b + 1\nlet b = c\nlet c = a * 2\noutput o: float = a\n", 1, 5, 6,
         "cycle between bindings: a -> b -> c -> a", "a binding cannot depend on itself"),
    Case("binding using itself", "let c = c + 1\noutput o: float = c\n", 1, 5, 6, "cycle between bindings: c -> c",
         "a binding cannot depend on itself"),
    Case("output using itself", "output o: float = o * 2\n", 1, 8, 9, "cycle between bindings: o -> o",
         "a binding cannot depend on itself"),
    Case("cycle inside a fn body", "fn f(x: float) -> float { let a = b let b = a return a }\n"
         "output o: float = f(uv.x)\n", 1, 31, 32, "cycle between bindings: a -> b -> a"),
    Case("recursive fn", "fn f(x: float) -> float { return f(x) }\noutput o: float = f(uv.x)\n", 1, 34, 38,
         "recursive call: f -> f", "fns are inlined, so they cannot call themselves"),
    Case("mutually recursive fns, reported once",
         "fn f(x: float) -> float { return g(x) }\nfn g(x: float) -> float { return f(x) }\n"
         "output o: float = f(uv.x)\n", 2, 34, 38, "recursive call: f -> g -> f",
         "fns are inlined, so they cannot call themselves"),
    # names
    Case("'__' in a name", "let a__b = 1\noutput o: float = a__b + 1\n", 1, 5, 9,
         "'a__b': names start with a letter and never contain '__'", "'__' is reserved in GLSL"),
    Case("leading underscore", "let _a = 1\noutput o: float = _a\n", 1, 5, 7,
         "'_a': names start with a letter and never contain '__'", "'__' is reserved in GLSL"),
    Case("'__' in a fn parameter", "fn f(a__b: float) -> float { return a__b }\noutput o: float = f(1)\n",
         1, 6, 10, "'a__b': names start with a letter and never contain '__'", "'__' is reserved in GLSL"),
    Case("keyword as a name", "let color = #ff0000\noutput o: color = #000000\n", 1, 5, 10,
         "'color' is a keyword and cannot be a name", "choose another name, e.g. 'color_1'"),
    Case("redefining a built-in input", "let uv = 1\noutput o: float = 1\n", 1, 5, 7,
         "'uv' is a built-in input and cannot be redefined"),
    Case("redefining a built-in constant", "param pi: float = 3\noutput o: float = pi\n", 1, 7, 9,
         "'pi' is a built-in constant and cannot be redefined"),
    Case("fn hiding an op", "fn sin(x: float) -> float { return x }\noutput o: float = sin(1)\n", 1, 4, 7,
         "fn 'sin' would hide the built-in op 'sin'", "choose another name"),
    # whole files
    Case("no output", "let a = 1\n", 1, 1, 2, "the file declares no output",
         "add one, e.g. 'output albedo: color = #808080'"),
    Case("empty text", "", 1, 1, 2, "the file declares no output", "add one, e.g. 'output albedo: color = #808080'"),
    Case("only a comment", "// nothing yet\n", 1, 1, 2, "the file declares no output",
         "add one, e.g. 'output albedo: color = #808080'"),
]


@pytest.mark.parametrize("case", SYNTAX + SEMANTIC, ids=lambda c: c.id)
def test_mistake_gives_one_exact_diagnostic(case):
    ds = diagnostics(case.src)
    assert len(ds) == 1, [d.message for d in ds]
    check(ds[0], case)
    assert ds[0].span.file == "t.tg"


def test_unknown_op_did_you_mean_covers_every_registered_op():
    """Misspelling any op (one letter dropped) suggests it, whichever families are registered."""
    ops = public_ops()
    assert {"sin", "smoothstep", "normalize"} <= set(ops)
    for name in ops:
        if len(name) < 5:
            continue
        typo = name[:2] + name[3:]
        if typo in ops:
            continue
        d, = diagnostics(f"output o: float = {typo}(uv.x)\n")
        assert d.message == f"unknown op '{typo}'"
        assert d.hint == f"did you mean '{name}'?", typo


def test_turbulence_spelling():
    if "turbulence" not in public_ops():
        pytest.skip("the noise family is not registered")
    d, = diagnostics("output o: float = turbulance(position)\n")
    assert (d.span.col, d.span.end_col, d.message, d.hint) == \
        (19, 29, "unknown op 'turbulance'", "did you mean 'turbulence'?")


# ---------------------------------------------------------------- notes: duplicates

@pytest.mark.parametrize("src, line, col, first", [
    ("let a = 1\nlet a = 2\noutput o: float = a\n", 2, 5, (1, 5)),
    ("output a: float = 1\noutput a: float = 2\n", 2, 8, (1, 8)),
    ("param p: float = 1\nparam p: float = 2\noutput o: float = p\n", 2, 7, (1, 7)),
    ("let p = 1\nparam p: float = 2\noutput o: float = p\n", 2, 7, (1, 5)),
    ("fn f(x: float) -> float { return x }\nfn f(y: float) -> float { return y }\noutput o: float = f(1)\n",
     2, 4, (1, 4)),
    ("fn f(x: float) -> float { return x }\nlet f = 2\noutput o: float = f(1) + f\n", 2, 5, (1, 4)),
    ("let f = 2\nfn f(x: float) -> float { return x }\noutput o: float = f(1) + f\n", 2, 4, (1, 5)),
    ("fn f(x: float, x: float) -> float { return x }\noutput o: float = f(1, 2)\n", 1, 16, (1, 6)),
    ("fn f(x: float) -> float { let x = 1 return x }\noutput o: float = f(1)\n", 1, 31, (1, 6)),
    ("fn f(x: float) -> float { let a = 1 let a = 2 return a }\noutput o: float = f(1)\n", 1, 41, (1, 31)),
], ids=["let", "output", "param", "let and param", "fn", "fn then let", "let then fn", "fn parameters",
        "let shadowing a fn parameter", "fn lets"])
def test_duplicate_name_points_at_the_first(src, line, col, first):
    d, = diagnostics(src)
    name = d.message.split("'")[1]
    assert d.message == f"'{name}' is defined twice"
    assert (d.span.line, d.span.col, d.span.end_col) == (line, col, col + len(name))
    (note, where), = d.notes
    assert note == "first defined here"
    assert (where.file, where.line, where.col) == ("t.tg", *first)


# ---------------------------------------------------------------- several errors per run

def test_every_broken_declaration_is_reported_syntax():
    src = ("let a = sin(uv.x\n"          # unclosed
           "let b = 1 2\n"               # stray token
           "output o: float = a + b\n"   # fine
           "let c 3\n"                   # missing '='
           "output p: float = $\n"       # bad character
           "output q: float = 1 +\n")    # end of file
    ds = diagnostics(src)
    assert [(d.span.line, d.span.col, d.message) for d in ds] == [
        (1, 12, "unclosed '('"),
        (2, 11, "unexpected '2'"),
        (4, 7, "missing '=' after 'c'"),
        (5, 19, "unexpected character '$'"),
        (6, 22, "unexpected end of file, expected an expression"),
    ]


def test_every_broken_declaration_is_reported_semantic():
    src = ("let a = 1\n"
           "output o: float = a + bb\n"          # unknown name
           "output p: float = sni(a)\n"          # unknown op
           "output q: float = sin(1, 2)\n"       # argument count
           "let c = c\n"                         # cycle
           "output r: vec2 = uv + position\n"    # widths
           "output s: float = a\n"               # fine
           "let a = 3\n")                        # duplicate
    ds = diagnostics(src)
    assert [(d.span.line, d.span.col, d.message) for d in ds] == [
        (8, 5, "'a' is defined twice"),
        (2, 23, "unknown name 'bb'"),
        (3, 19, "unknown op 'sni'"),
        (4, 26, "too many arguments: 'sin' takes 1"),
        (5, 5, "cycle between bindings: c -> c"),
        (6, 18, "'+': a is vec2, but b is vec3"),
    ]


def test_a_failed_binding_does_not_cascade():
    """Users of a broken binding, of a rejected name and of a broken fn add no diagnostics."""
    src = ("let a = nope\nlet b = a * 2\noutput o: float = b + a\n"
           "let c__d = 1\noutput p: float = c__d\n"
           "fn f(x: float) -> float { return x + nope2 }\noutput q: float = f(1) + f(2)\n")
    ds = diagnostics(src)
    assert [d.message for d in ds] == ["'c__d': names start with a letter and never contain '__'",
                                       "unknown name 'nope'", "unknown name 'nope2'"]


def test_too_many_syntax_errors_stop_at_the_limit():
    from texgraph.lang.parse import MAX_ERRORS

    ds = diagnostics("".join(f"let a{i} = )\n" for i in range(MAX_ERRORS + 5)) + "output o: float = 1\n")
    assert len(ds) == MAX_ERRORS
    assert [d.span.line for d in ds] == list(range(1, MAX_ERRORS + 1))


# ---------------------------------------------------------------- const and enum arguments

KNOB = OpDef("knob", "knob(p: P, octaves: const int = 4, gain: const float = 0.5, kind: enum(signed|abs) = signed)"
             " -> float", "A test op with constant and enum arguments.", numpy=lambda ev, p, **kw: p[..., 0],
             glsl="{p}.x", family="test")


def resolve_with_knob(src: str) -> list[Diagnostic]:
    r = Resolver()
    r.ops["knob"] = KNOB  # this resolver only; the registry is untouched
    with pytest.raises(CompileError) as info:
        r.resolve(parse_text(src, "t.tg"))
    return info.value.diagnostics


@pytest.mark.parametrize("arg, col, end, message, hint", [
    ("octaves: n", 37, 38, "'octaves' of 'knob' must be a constant",
     "it shapes the generated code; params are uniforms"),
    ("octaves: 2.5", 37, 40, "'octaves' of 'knob' must be a whole number", None),
    ("gain: uv.x", 34, 38, "'gain' of 'knob' must be a constant", "it shapes the generated code; params are uniforms"),
    ("kind: ab", 34, 36, "'kind' of 'knob' is one of signed, abs; got ab", "did you mean 'abs'?"),
    ("kind: 1", 34, 35, "'kind' of 'knob' is one of signed, abs; got an expression", None),
])
def test_const_and_enum_arguments(arg, col, end, message, hint):
    d, = resolve_with_knob(f"param n: int = 3\noutput o: float = knob(uv, {arg})\n")
    assert (d.span.line, d.span.col, d.span.end_col, d.message, d.hint) == (2, col, end, message, hint)


def test_const_expression_of_literals_is_accepted():
    r = Resolver()
    r.ops["knob"] = KNOB
    g = r.resolve(parse_text("output o: float = knob(uv, octaves: 2 * 3 + 1, gain: 1 / 4, kind: abs)\n", "t.tg"))
    node = g.nodes[g.outputs["o"]]
    assert (node.attr("octaves"), node.attr("gain"), node.attr("kind")) == (7, 0.25, "abs")


def _value_arg(kind: str) -> str:
    """A well-typed argument for a value parameter of ``kind`` (a signature type)."""
    return {"P": "position", "T": "uv.x", "N": "uv.x", "V": "uv", "A": "uv.x", "S": "uv.x", "float": "uv.x",
            "vec2": "uv", "vec3": "position", "vec4": "(position, 1)", "color": "position", "rgba": "(position, 1)",
            "int": "1", "bool": "true"}[kind]


def _call(opdef: OpDef, override: str, value: str) -> str:
    parts = []
    for p in opdef.params:
        if p.name == override:
            parts.append(f"{p.name}: {value}")
        elif p.kind == "stops":
            parts.append(f"{p.name}: [(0, 0.0), (1, 1.0)]")
        elif p.kind == "texture":
            parts.append(f"{p.name}: tex")
        elif p.kind == "value" and not p.has_default:
            parts.append(f"{p.name}: {_value_arg(p.type)}")
    return f"{opdef.name}({', '.join(parts)})"


# The texture a 'texture' parameter names, declared after the output (declarations are unordered)
# so that the lines the test expects stay where they are.
_TEXTURE = Path(__file__).resolve().parents[1] / "examples" / "textures" / "one_texel.png"


def _texture_decl(opdef: OpDef) -> str:
    return f'texture tex: 2d = "{_TEXTURE}"\n' if any(p.kind == "texture" for p in opdef.params) else ""


def test_registered_const_and_enum_parameters_are_checked():
    """Every registered op's const parameters refuse a param, and its enums a name not listed."""
    checked = 0
    for opdef in public_ops().values():
        for p in opdef.params:
            if p.kind == "const":
                default = "true" if p.type == "bool" else "1"
                d = diagnostics(f"param n: {p.type} = {default}\noutput o: float = {_call(opdef, p.name, 'n')}.x\n"
                                + _texture_decl(opdef))[0]
                assert d.message == f"'{p.name}' of '{opdef.name}' must be a constant", opdef.name
            elif p.kind == "enum":
                d = diagnostics(f"output o: float = {_call(opdef, p.name, 'zzz')}.x\n" + _texture_decl(opdef))[0]
                assert d.message == f"'{p.name}' of '{opdef.name}' is one of {', '.join(p.choices)}; got zzz"
            else:
                continue
            assert d.span.line == 2 if p.kind == "const" else d.span.line == 1
            checked += 1
    assert checked == sum(p.kind in ("const", "enum") for o in public_ops().values() for p in o.params)


# ---------------------------------------------------------------- files: imports, garbage, empty

def test_missing_import(tmp_path):
    main = tmp_path / "main.tg"
    main.write_text('import "lib/nope.tg"\noutput o: float = 1\n')
    d, = _file_diagnostics(main)
    assert (d.span.line, d.span.col, d.span.end_col, d.message) == (1, 8, 21, "cannot find imported file 'lib/nope.tg'")
    assert d.hint == f"imports are relative to {tmp_path.resolve()}"


def test_import_cycle(tmp_path):
    (tmp_path / "a.tg").write_text('import "b.tg"\noutput o: float = f(1)\n')
    (tmp_path / "b.tg").write_text('import "a.tg"\nfn f(x: float) -> float { return x }\n')
    d, = _file_diagnostics(tmp_path / "a.tg")
    assert d.message == "import cycle: a.tg -> b.tg -> a.tg"
    assert d.span.file.endswith("b.tg") and (d.span.line, d.span.col, d.span.end_col) == (1, 8, 14)


def test_self_import(tmp_path):
    (tmp_path / "a.tg").write_text('import "a.tg"\noutput o: float = 1\n')
    d, = _file_diagnostics(tmp_path / "a.tg")
    assert d.message == "import cycle: a.tg -> a.tg"
    assert (d.span.line, d.span.col) == (1, 8)


def test_syntax_error_in_an_imported_file_notes_the_import(tmp_path):
    (tmp_path / "lib.tg").write_text("fn g(x: float) -> float { return x + }\n")
    (tmp_path / "main.tg").write_text('\nimport "lib.tg"\noutput o: float = g(1)\n')
    d, = _file_diagnostics(tmp_path / "main.tg")
    assert d.span.file.endswith("lib.tg")
    assert (d.span.line, d.span.col, d.message) == (1, 38, "expected an expression, found '}'")
    (note, where), = d.notes
    assert note == "imported here" and where.file.endswith("main.tg") and (where.line, where.col) == (2, 8)


def test_calls_into_an_unparsable_import_are_quiet_but_other_unknown_ops_are_not(tmp_path):
    (tmp_path / "lib.tg").write_text("fn g(x: float) -> float { return x + }\n")
    (tmp_path / "main.tg").write_text('import "lib.tg"\noutput o: float = g(1)\noutput p: float = hh(2)\n')
    syntax, unknown = _file_diagnostics(tmp_path / "main.tg")
    assert syntax.span.file.endswith("lib.tg")
    assert (unknown.span.line, unknown.span.col, unknown.message) == (3, 19, "unknown op 'hh'")


def test_imported_fn_resolves_relative_to_the_importer(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "shapes.tg").write_text("fn twice(x: float) -> float { return 2 * x }\n")
    (tmp_path / "main.tg").write_text('import "lib/shapes.tg"\noutput o: float = twice(uv.x)\n')
    assert list(compile_file(tmp_path / "main.tg").graph.outputs) == ["o"]


def _file_diagnostics(path) -> list[Diagnostic]:
    with pytest.raises(CompileError) as info:
        compile_file(path)
    return info.value.diagnostics


@pytest.mark.parametrize("data, line, col, message", [
    (bytes(range(256)) * 4, 2, 118, "file is not UTF-8 text"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR", 1, 1, "file is not UTF-8 text"),
    (b"output o: float = 1\n\x00\x00", 2, 1, "file contains a NUL byte; is it a binary file?"),
    (b"output o: float = 1\nlet \xff = 2\n", 2, 5, "file is not UTF-8 text"),
    (b"", 1, 1, "the file declares no output"),
    (b"\n\n   \n", 1, 1, "the file declares no output"),
], ids=["all bytes", "png header", "nul", "bad utf-8 later", "empty", "blank"])
def test_garbage_files_give_a_diagnostic(tmp_path, data, line, col, message):
    path = tmp_path / "x.tg"
    path.write_bytes(data)
    d = _file_diagnostics(path)[0]
    assert (d.span.line, d.span.col, d.message) == (line, col, message)
    text = render(d)  # rendering garbage must not fail either
    assert text.startswith(f"{path}:{line}:{col}: error: {message}")
    assert text.isprintable() or "\n" in text and all(p.isprintable() for p in text.split("\n"))


def test_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.tg"
    path.write_bytes(b"\xef\xbb\xbfoutput o: float = uv.x\n")
    assert list(compile_file(path).graph.outputs) == ["o"]


def test_unreadable_file(tmp_path):
    d, = _file_diagnostics(tmp_path / "missing.tg")
    assert d.span is None and d.message.startswith(f"cannot read '{tmp_path / 'missing.tg'}'")
    d, = _file_diagnostics(tmp_path)
    assert d.span is None and d.message.startswith("cannot read")
    assert render(d).startswith("texgraph: error: cannot read")


def test_random_bytes_never_raise_anything_but_compile_error(tmp_path):
    import random

    rng = random.Random(7)
    alphabet = b"output let fn param ( ) [ ] { } , : = + - * / % < . # \" \n 0 1 x uv \x00 \xff \xc3"
    for i in range(200):
        path = tmp_path / f"r{i}.tg"
        path.write_bytes(bytes(rng.choice(alphabet) for _ in range(rng.randint(0, 60))))
        try:
            compile_file(path)  # a random file may be valid: then there is nothing to report
        except CompileError as e:  # anything else would escape and fail the test
            assert e.diagnostics
            for d in e.diagnostics:
                assert d.message and ": error: " in render(d)


# ---------------------------------------------------------------- nesting limits

def test_nesting_beyond_the_limit_is_a_diagnostic():
    n = MAX_NESTING + 10
    d, = diagnostics("output o: float = " + "sin(" * n + "uv.x" + ")" * n + "\n")
    assert d.message == f"expression nested more than {MAX_NESTING} deep"
    assert d.hint == "split it into several 'let' bindings"
    assert d.span.line == 1 and 19 < d.span.col < 19 + 4 * n


def test_deep_parentheses_are_not_nesting():
    n = 5 * MAX_NESTING
    assert compile_text("output o: float = " + "(" * n + "uv.x" + ")" * n + "\n", "t.tg").graph.outputs


def test_a_very_long_chain_of_bindings_is_a_diagnostic():
    n = 4 * MAX_NESTING
    src = "".join(f"let a{i} = a{i + 1} + 1\n" for i in range(n)) + f"let a{n} = uv.x\noutput o: float = a0\n"
    d, = diagnostics(src)  # reported once, where the chain passes the limit
    assert d.message == f"definitions nest more than {MAX_CHAIN} deep here"
    assert (d.span.line, d.span.col) == (MAX_CHAIN + 1, 13)


# ---------------------------------------------------------------- rendering

def test_render_text_format():
    src = "let scale = 2\noutput o: float = uv.x * scael + 1\n"
    d, = diagnostics(src, "dir/marble.tg")
    assert render(d) == (
        "dir/marble.tg:2:26: error: unknown name 'scael'\n"
        "    output o: float = uv.x * scael + 1\n"
        "                             ^~~~~\n"
        "  hint: did you mean 'scale'?")


def test_render_note_and_no_hint():
    d, = diagnostics("let a = 1\nlet a = 2\noutput o: float = a\n")
    assert render(d) == (
        "t.tg:2:5: error: 'a' is defined twice\n"
        "    let a = 2\n"
        "        ^\n"
        "  note: t.tg:1:5: first defined here")


def test_render_caret_spans_the_whole_token():
    d, = diagnostics("output o: float = clamp(uv.x, 0)\n")
    line_with_caret = render(d).split("\n")[2]
    assert line_with_caret == "    " + " " * 18 + "^" + "~" * 13


def test_render_with_tabs_keeps_the_caret_under_the_token():
    d, = diagnostics("\toutput\to: float =\t1 $\n")
    _, source, caret = render(d).split("\n")
    assert source[caret.index("^")] == "$"


def test_render_multiline_span_marks_its_start():
    sources = SourceCache()
    sources.add("m.tg", "let a = f(1,\n  2)\n")
    d = Diagnostic("boom", Span("m.tg", 1, 9, 2, 5))
    assert render(d, sources).split("\n")[1:] == ["    let a = f(1,", "            ^"]


def test_render_span_past_the_end_of_the_line():
    d, = diagnostics("output o: float = 1 +")
    _, source, caret = render(d).split("\n")
    assert caret == "    " + " " * 21 + "^"


def test_render_without_source_or_span():
    assert render(Diagnostic("no output named 'x'", None, hint="outputs: a")) == \
        "texgraph: error: no output named 'x'\n  hint: outputs: a"
    assert render(Diagnostic("boom", Span("gone.tg", 3, 4, 3, 5)), SourceCache()) == "gone.tg:3:4: error: boom"


def test_render_json():
    ds = diagnostics("let a = 1\nlet a = 2\noutput o: float = scael\n")
    out = json.loads(render_json(ds))
    assert out == {"diagnostics": [
        {"severity": "error", "message": "'a' is defined twice", "file": "t.tg", "line": 2, "column": 5,
         "end_line": 2, "end_column": 6,
         "notes": [{"message": "first defined here", "file": "t.tg", "line": 1, "column": 5}]},
        {"severity": "error", "message": "unknown name 'scael'", "file": "t.tg", "line": 3, "column": 19,
         "end_line": 3, "end_column": 24},
    ]}
    d, = diagnostics("output o: float = sni(uv.x)\n")
    assert json.loads(render_json([d]))["diagnostics"][0]["hint"] == "did you mean 'sin'?"
    assert json.loads(render_json([Diagnostic("x", None)])) == {"diagnostics": [{"severity": "error", "message": "x"}]}
