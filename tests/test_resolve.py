"""The resolver: names, bindings in any order, types and their promotion, fn inlining, imports
and params, checked on the IR it builds.  (Programs it must refuse are in test_errors.py.)"""
from __future__ import annotations

import math

import numpy as np
import pytest

from texgraph.backends import interp
from texgraph.lang.parse import parse_text
from texgraph.lang.resolve import Resolver, resolve
from texgraph.pipeline import compile_file, compile_text
from texgraph.types import BOOL, COLOR, FLOAT, INT, RGBA, VEC2, VEC3, VEC4


def graph(src: str, name: str = "r.tg"):
    return resolve(parse_text(src, name))


def typed(expr: str):
    """The type the resolver gives ``expr`` (bound to a let, so no output type applies)."""
    r = Resolver()
    r.resolve(parse_text(f"let probe = {expr}\noutput o: float = 0\n", "r.tg"))
    return r.graph.nodes[r.memo["probe"]].type


@pytest.mark.parametrize("expr, t", [
    ("1", INT), ("1.0", FLOAT), ("1 + 2", INT), ("1 + 2.0", FLOAT), ("7 / 2", FLOAT), ("7 % 2", FLOAT),
    ("-3", INT), ("uv", VEC2), ("position", VEC3), ("uv * 2", VEC2), ("2 * uv", VEC2), ("uv.x", FLOAT),
    ("position.xy", VEC2), ("position.zyx", VEC3), ("(uv, 0, 1).rgba", RGBA), ("position.rgb", COLOR),
    ("#808080", COLOR), ("#80808080", RGBA), ("#808080 * 0.5", COLOR), ("#808080 + position", COLOR),
    ("(1, 2)", VEC2), ("(uv, 0, 1)", VEC4), ("vec4(1)", VEC4), ("color(1, 0, 0)", COLOR), ("rgba(1)", RGBA),
    ("1 < 2", BOOL), ("true and false", BOOL), ("if true then 1 else uv", VEC2),
    ("if true then 1 else 2", INT), ("if true then 1 else 2.5", FLOAT), ("pi", FLOAT), ("tau", FLOAT),
    ("sin(1)", FLOAT), ("sin(uv)", VEC2), ("length(position)", FLOAT), ("dot(uv, uv)", FLOAT),
    ("mix(#000000, #ffffff, 0.5)", COLOR), ("mix(uv, 1, 0.5)", VEC2), ("clamp(1, 0, 2)", INT),
    ("clamp(1, 0, 2.5)", FLOAT), ("abs(-2)", INT), ("min(uv, 0.5)", VEC2), ("cross(position, #ff0000)", VEC3),
    ("normalize(position.xy)", VEC2), ("remap(uv)", VEC2),
])
def test_expression_types(expr, t):
    assert typed(expr) == t


def test_promotions_insert_conversions():
    g = graph("param i: int = 2\nparam c: color = #ff0000\n"
              "output a: float = i\noutput b: vec3 = uv.x\noutput d: rgba = c\noutput e: color = position\n")
    a, b, d, e = (g.nodes[g.outputs[n]] for n in "abde")
    assert a.op == "to_float" and g.nodes[a.args[0]].op == "param"
    assert b.op == "splat" and b.type == VEC3
    assert d.op == "construct" and d.type == RGBA
    assert [g.nodes[x].op for x in d.args] == ["param", "const"] and g.nodes[d.args[1]].attr("value") == (1.0,)
    assert e.type == COLOR and e.op == "swizzle" and g.nodes[e.args[0]].op == "input"  # retyped, not converted
    values = interp.evaluate(compile_text("param c: color = #ff0000\noutput d: rgba = c\n", "r.tg").graph, 1, 1)
    assert tuple(values["d"][0, 0]) == (1.0, 0.0, 0.0, 1.0)


def test_constant_promotions_fold_at_once():
    g = graph("output a: vec3 = 2\noutput b: rgba = #ff0000\n")
    a, b = (g.nodes[g.outputs[n]] for n in "ab")
    assert (a.op, a.attr("value")) == ("const", (2.0, 2.0, 2.0))
    assert (b.op, b.type, b.attr("value")) == ("const", RGBA, (1.0, 0.0, 0.0, 1.0))


def test_hex_colours_decode_to_linear():
    g = graph("output a: color = #ffffff\noutput b: color = #000000\noutput c: rgba = #ff000080\n")
    assert g.nodes[g.outputs["a"]].attr("value") == pytest.approx((1.0, 1.0, 1.0))
    assert g.nodes[g.outputs["b"]].attr("value") == (0.0, 0.0, 0.0)
    r, gg, bb, alpha = g.nodes[g.outputs["c"]].attr("value")
    assert (r, gg, bb) == pytest.approx((1.0, 0.0, 0.0)) and alpha == pytest.approx(128 / 255)


def test_bindings_in_any_order():
    src = "output o: float = b * 2\nlet b = a + 1\nlet a = k\nparam k: float = 3\n"
    g = compile_text(src, "r.tg").graph
    assert interp.evaluate(g, 1, 1, precision="f64")["o"][0, 0, 0] == 8.0
    assert interp.evaluate(g, 1, 1, precision="f64", params={"k": (0.5,)})["o"][0, 0, 0] == 3.0


def test_declared_types_are_kept():
    """A binding or output declared color (or vec3) has that type even when its value has the
    other name of the same shape: outputs are written sRGB-encoded or as data by it."""
    g = graph("let a: vec3 = 0.5\nlet b: color = position\nlet c = a + b\n"
              "output o: vec3 = c\noutput p: color = position * 2\noutput q: vec4 = #ff000080\n"
              "output r: rgba = (position, 1)\n")
    assert [g.output_type(n) for n in "opqr"] == [VEC3, COLOR, VEC4, RGBA]
    r = Resolver()
    r.resolve(parse_text("let a: vec3 = 0.5\nlet b: color = position\nlet c = a + b\noutput o: float = 0\n", "r.tg"))
    assert [r.graph.nodes[r.memo[n]].type for n in "abc"] == [VEC3, COLOR, COLOR]  # colour-ness wins in +
    values = interp.evaluate(compile_text("output p: color = position * 2\n", "r.tg").graph, 2, 1, precision="f64")
    assert tuple(values["p"][0, 0]) == (0.5, 1.0, 0.0)


def test_fn_is_inlined_at_each_call():
    src = ("fn lift(x: float, amount: float = 0.5) -> float { let y = x * amount return y + 1 }\n"
           "output a: float = lift(uv.x)\noutput b: float = lift(uv.y, amount: 2) + lift(0)\n")
    g = graph(src)
    assert sum(n.op == "param" for n in g.nodes) == 0  # the fn check's placeholder params are gone
    assert [n.op for n in g.nodes].count("add") == 4  # three calls, one '+' between two of them
    c = compile_text(src, "r.tg").graph
    out = interp.evaluate(c, 2, 1, precision="f64")
    u, v = 0.25, 0.5
    assert out["a"][0, 0, 0] == u * 0.5 + 1
    assert out["b"][0, 0, 0] == v * 2 + 1 + 1


def test_fn_calling_fn_and_using_inputs():
    src = ("fn sq(x: float) -> float { return x * x }\n"
           "fn r2(p: vec2) -> float { return sq(p.x) + sq(p.y) }\n"
           "fn here() -> float { return r2(uv - 0.5) }\n"
           "output o: float = here()\n")
    out = interp.evaluate(compile_text(src, "r.tg").graph, 4, 4, precision="f64")["o"][..., 0]
    u = (np.arange(4) + 0.5) / 4 - 0.5
    v = ((3 - np.arange(4)) + 0.5) / 4 - 0.5
    assert np.allclose(out, u[None, :] ** 2 + v[:, None] ** 2, rtol=0, atol=1e-15)


def test_fn_result_and_arguments_convert():
    g = graph("fn f(c: color, k: float) -> rgba { return c * k }\noutput o: rgba = f(position, 2)\n")
    o = g.nodes[g.outputs["o"]]
    assert o.type == RGBA and o.op == "construct"


def test_imports_are_relative_and_transitive(tmp_path):
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "base.tg").write_text("fn half(x: float) -> float { return x * 0.5 }\n")
    (tmp_path / "lib" / "more.tg").write_text('import "base.tg"\nfn quarter(x: float) -> float { return half(half(x)) }\n')
    (tmp_path / "main.tg").write_text('import "lib/more.tg"\nimport "lib/base.tg"\n'
                                      "output o: float = quarter(uv.x) + half(1)\n")
    c = compile_file(tmp_path / "main.tg")
    assert interp.evaluate(c.graph, 2, 1, precision="f64")["o"][0, 0, 0] == 0.25 * 0.25 + 0.5


def test_params_are_recorded():
    g = graph("param k: float = 2 in [0, 4]\nparam c: color = #ff0000\nparam n: int = 3\nparam b: bool = true\n"
              "param v: vec2 = (1, 2) in [-1, 5]\noutput o: float = k\n")
    p = g.params
    assert list(p) == ["k", "c", "n", "b", "v"]
    assert (p["k"].type, p["k"].default, p["k"].range) == (FLOAT, (2.0,), (0.0, 4.0))
    assert p["c"].type == COLOR and p["c"].default == pytest.approx((1.0, 0.0, 0.0))
    assert (p["n"].type, p["n"].default, p["n"].range) == (INT, (3,), None)
    assert (p["b"].type, p["b"].default) == (BOOL, (True,))
    assert (p["v"].default, p["v"].range) == ((1.0, 2.0), (-1.0, 5.0))
    assert p["k"].span.line == 1 and p["k"].span.col == 7


def test_param_defaults_may_be_constant_expressions():
    g = graph("param k: float = 2 * pi\nparam v: vec3 = normalize((1, 1, 0)) * 2\noutput o: float = k\n")
    assert g.params["k"].default == (2 * math.pi,)
    assert g.params["v"].default == pytest.approx((math.sqrt(2), math.sqrt(2), 0.0))


def test_points_are_padded_to_vec3():
    g = graph("output o: float = perlin(uv)\noutput p: float = perlin(1)\n")
    o = g.nodes[g.outputs["o"]]
    pt = g.nodes[o.args[0]]
    assert pt.op == "construct" and pt.type == VEC3
    assert [g.nodes[a].type for a in pt.args] == [VEC2, FLOAT]


def test_outputs_keep_order_and_spans():
    g = graph("output z: float = 1\noutput a: float = 2\noutput m: vec2 = uv\n", "order.tg")
    assert list(g.outputs) == ["z", "a", "m"]
    assert [(s.line, s.col) for s in g.output_spans.values()] == [(1, 8), (2, 8), (3, 8)]
    assert g.source == "order.tg"


def test_every_node_has_a_span_in_its_file():
    src = "param k: float = 1\nlet q = uv * k\nfn f(x: vec2) -> float { return length(x) }\noutput o: float = f(q)\n"
    g = graph(src, "spans.tg")
    assert all(n.span is not None and n.span.file == "spans.tg" for n in g.nodes)


def test_keyword_arguments_bind_by_name_in_any_order():
    a = compile_text("output o: float = remap(uv.x, out_hi: 10, in_lo: 0.5)\n", "r.tg").graph
    b = compile_text("output o: float = remap(uv.x, 0.5, 1.0, 0.0, 10)\n", "r.tg").graph
    assert np.array_equal(interp.evaluate(a, 4, 1)["o"], interp.evaluate(b, 4, 1)["o"])


def test_checking_a_chain_of_fns_is_linear_in_its_length(monkeypatch):
    # Each fn is checked once; a call, inside a check, to a fn already checked stands for its
    # result instead of inlining it again. Counting the inlines keeps this from regressing to
    # the quadratic walk (N checks of 1..N levels each) without timing anything.
    from texgraph.lang import resolve as r

    calls = []
    original = r.Resolver._inline

    def counted(self, f, args, span):
        calls.append(f.name)
        return original(self, f, args, span)

    monkeypatch.setattr(r.Resolver, "_inline", counted)
    n = 60
    src = "fn f0(x: float) -> float {\n    return x * 1.5\n}\n" + \
        "".join(f"fn f{i}(x: float) -> float {{\n    return f{i - 1}(x) + {i}\n}}\n" for i in range(1, n)) + \
        f"output o: float = f{n - 1}(position.x)\n"
    g = compile_text(src, "chain.tg").graph
    assert len(calls) <= 3 * n  # n checks, n - 1 stand-ins, n inlines for the output
    # and the output is still the whole chain, inlined: 1.5x + 1 + 2 + ... + (n - 1)
    x = (np.arange(4) + 0.5) / 4
    out = interp.evaluate(g, 4, 1, precision="f64")["o"][0, :, 0]
    np.testing.assert_allclose(out, 1.5 * x + n * (n - 1) / 2, rtol=1e-12)
