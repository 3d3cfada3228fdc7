"""The optimisation passes: constant folding, common-subexpression elimination and pruning, each
on its own and through the pipeline, with the IR dumped after every step."""
from __future__ import annotations

import numpy as np
import pytest

from texgraph.backends import interp
from texgraph.backends.glsl import generate
from texgraph.diagnostics import CompileError
from texgraph.ir import Graph
from texgraph.lang.parse import parse_text
from texgraph.lang.resolve import resolve
from texgraph.passes import cse, domains, fold, prune
from texgraph.pipeline import PASSES, compile_text, optimise
from texgraph.types import FLOAT, VEC2


def resolved(src: str):
    return resolve(parse_text(src, "p.tg"))


def ops(graph) -> list[str]:
    return [n.op for n in graph.nodes]


def root(graph, name: str):
    return graph.nodes[graph.outputs[name]]


# ---------------------------------------------------------------- fold

FOLDABLE = """
output a: float = sin(1) + 2 * 3
output b: vec3 = normalize((3, 0, 4)) * pow(2, 0.5)
output c: float = 1 / 0 + mod(7, 0) + log(0) + sqrt(-4) + pow(-8, 1 / 3)
output d: float = if 1 < 2 and not false then smoothstep(1, 1, 0.5) else 9
output e: color = mix(#ff0000, #0000ff, 0.25)
output f: float = 2147483647 + 1
output g: vec2 = (atan2(0, -1), atan2(0, 0))
"""


def test_constants_fold_to_one_node_per_output():
    g = fold.run(resolved(FOLDABLE))
    for name in g.outputs:
        assert root(g, name).op == "const", name
    pruned = prune.run(cse.run(g))
    assert set(ops(pruned)) == {"const"}


def test_folded_values_equal_the_unfolded_evaluation():
    raw = resolved(FOLDABLE)
    folded = optimise(raw).graph
    before64 = interp.evaluate(raw, 3, 2, precision="f64")
    after64 = interp.evaluate(folded, 3, 2, precision="f64")
    after32 = interp.evaluate(folded, 3, 2, precision="f32")
    for name in raw.outputs:
        # Folding evaluates with the ops' own numpy code in float64: bit for bit the float64
        # interpreter's result, then rounded once to float32.
        assert np.array_equal(before64[name], after64[name]), name
        assert np.array_equal(after32[name], before64[name].astype(np.float32)), name
    assert after64["f"][0, 0, 0] == -(2.0**31)  # 32-bit wrap-around, as at run time
    assert after64["c"][0, 0, 0] == np.log(2.0**-126)  # every guarded case folds to its defined value
    assert tuple(after64["g"][0, 0]) == (np.pi, 0.0)


def test_params_and_inputs_do_not_fold():
    src = "param k: float = 2\noutput a: float = k * (2 + 3)\noutput b: float = uv.x + sin(0)\n"
    g = optimise(resolved(src)).graph
    a, b = root(g, "a"), root(g, "b")
    assert a.op == "mul" and [g.nodes[x].op for x in a.args] == ["param", "const"]
    assert g.nodes[a.args[1]].attr("value") == (5.0,)
    assert b.op == "add" and [g.nodes[x].op for x in b.args] == ["swizzle", "const"]
    assert interp.evaluate(g, 1, 1, params={"k": (4.0,)})["a"][0, 0, 0] == 20.0


def test_fold_keeps_spans_and_types():
    g = fold.run(resolved(FOLDABLE))
    for name in g.outputs:
        n = root(g, name)
        assert n.span is not None and n.span.file == "p.tg"
        assert n.type == resolved(FOLDABLE).nodes[n.id].type


@pytest.mark.parametrize("cond, taken", [("1 < 2", "fbm"), ("2 < 1", "checker"), ("not (1 < 2)", "checker")])
def test_a_constant_choice_becomes_the_side_it_takes(cond, taken):
    # The side not taken, and everything only it needs, is gone: from the IR and from the GLSL.
    src = f"output o: float = if {cond} then fbm(position * 3) else checker(uv * 4)\n"
    graph = compile_text(src, "p.tg").graph
    code = generate(graph, "glsl330").code
    other = {"fbm": "checker", "checker": "fbm"}[taken]
    names = {n.op for n in graph.nodes}
    assert taken in names and other not in names and "select" not in names
    assert f"tg_{other}" not in code
    img = interp.evaluate(graph, 8, 8)["o"]
    want = interp.evaluate(compile_text(f"output o: float = {taken}("
                                        f"{'position * 3' if taken == 'fbm' else 'uv * 4'})\n", "q.tg").graph, 8, 8)["o"]
    assert np.array_equal(img, want)


def test_a_per_component_choice_folds_only_when_every_component_agrees():
    for x, y, folded in [((0.0, 1.0), (2.0, 2.0), "a"), ((3.0, 4.0), (2.0, 2.0), "b"), ((0.0, 4.0), (2.0, 2.0), None)]:
        g = Graph([], {})
        cx, cy = g.add("const", (), VEC2, value=x), g.add("const", (), VEC2, value=y)
        a = g.add("input", (), VEC2, name="uv")
        b = g.add("neg", (a,), VEC2)
        g.outputs["o"] = g.add("select_lt", (cx, cy, a, b), VEC2)
        out = fold.run(g)
        assert out.outputs["o"] == {"a": a, "b": b, None: g.outputs["o"]}[folded]


def test_constant_value_of_a_subgraph():
    g = resolved("param k: float = 1\nlet c = 2 * pi\noutput a: float = c + k\n")
    add = root(g, "a")
    assert fold.constant_value(g, add.args[0]) == (2 * np.pi,)
    assert fold.constant_value(g, add.args[1]) is None
    assert fold.constant_value(g, add.id) is None


# ---------------------------------------------------------------- cse

def test_identical_subexpressions_merge():
    g = cse.run(resolved("output a: float = sin(uv.x * 3) + sin(uv.x * 3)\n"))
    live = prune.run(g)
    assert ops(live).count("sin") == 1 and ops(live).count("mul") == 1 and ops(live).count("input") == 1
    add = root(live, "a")
    assert add.args[0] == add.args[1]


def test_cse_merges_across_outputs_and_bindings():
    src = ("let n = sin(position.x * 4) * 0.5\n"
           "output a: float = n + 1\noutput b: float = sin(position.x * 4) * 0.5 - 1\noutput c: float = n\n")
    g = prune.run(cse.run(resolved(src)))
    assert ops(g).count("sin") == 1
    shared = root(g, "c").id
    assert shared in root(g, "a").args and shared in root(g, "b").args


def test_cse_does_not_merge_what_differs():
    src = ("output a: vec2 = (uv.x, uv.y)\noutput b: float = uv.x - uv.y\n"
           "output c: vec2 = vec2(1) + uv\noutput d: float = 1 + uv.x\n")
    g = prune.run(cse.run(fold.run(resolved(src))))
    swizzles = [n for n in g.nodes if n.op == "swizzle"]
    assert sorted(n.attr("index") for n in swizzles) == [(0,), (1,)]  # .x and .y, once each
    consts = [(n.type.name, n.attr("value")) for n in g.nodes if n.op == "const"]
    assert sorted(consts) == [("float", (1.0,)), ("vec2", (1.0, 1.0))]  # same value, other types


def test_cse_merges_params_by_name():
    g = prune.run(cse.run(resolved("param k: float = 1\noutput a: float = k * k + k\n")))
    assert ops(g).count("param") == 1


def test_cse_preserves_values():
    src = "param k: float = 0.3\nlet q = uv * k\noutput a: vec2 = fract(q * 9) + fract(q * 9) * q\n"
    raw = resolved(src)
    for precision in ("f32", "f64"):
        assert np.array_equal(interp.evaluate(raw, 9, 7, precision=precision)["a"],
                              interp.evaluate(cse.run(raw), 9, 7, precision=precision)["a"])


# ---------------------------------------------------------------- prune

SEVERAL = """
param used: float = 2
param only_b: float = 3
param unused: float = 4
let dead = sin(uv.x) * 100
fn helper(x: float) -> float { return pow(x, 3) }
output a: float = uv.x * used
output b: float = mod(uv.y, only_b) + atan2(uv.y, uv.x)
"""


def test_prune_keeps_only_what_the_requested_outputs_reach():
    g = compile_text(SEVERAL, "p.tg", outputs=["a"]).graph
    assert list(g.outputs) == ["a"]
    assert sorted(ops(g)) == sorted(["input", "swizzle", "param", "mul"])
    assert g.reachable(g.outputs.values()) == {n.id for n in g.nodes}


def test_prune_of_all_outputs_drops_dead_bindings_and_unused_fns():
    g = compile_text(SEVERAL, "p.tg").graph
    assert "sin" not in ops(g) and "pow" not in ops(g)
    assert g.reachable(g.outputs.values()) == {n.id for n in g.nodes}
    assert [n.id for n in g.nodes] == list(range(len(g.nodes)))  # renumbered densely, in order
    for n in g.nodes:
        assert all(a < n.id for a in n.args)  # still topological


def test_unused_params_are_not_uniforms():
    code_a = generate(compile_text(SEVERAL, "p.tg", outputs=["a"]).graph, "glsl330", standalone=True).code
    assert "uniform float tg_p_used;" in code_a
    assert "tg_p_only_b" not in code_a and "tg_p_unused" not in code_a
    code_all = generate(compile_text(SEVERAL, "p.tg").graph, "glsl330").code
    assert "tg_p_only_b" in code_all and "tg_p_unused" not in code_all
    for target in ("glsl450",):
        code = generate(compile_text(SEVERAL, "p.tg", outputs=["a"]).graph, target, standalone=True).code
        assert "tg_p_used;" in code and "tg_p_only_b" not in code


def test_unused_helpers_are_not_emitted():
    only_a = generate(compile_text(SEVERAL, "p.tg", outputs=["a"]).graph, "glsl330")
    assert "tg_mod" not in only_a.code and "tg_atan2" not in only_a.code and "tg_pow" not in only_a.code
    assert only_a.helpers == {}
    both = generate(compile_text(SEVERAL, "p.tg").graph, "glsl330")
    assert "float tg_mod(float x, float y)" in both.code and "float tg_atan2(float y, float x)" in both.code
    assert "tg_pow" not in both.code  # only the unused fn would need it
    assert set(both.helpers) == {"mod", "atan2"}


def test_a_helper_is_emitted_once_per_type():
    src = "output a: vec2 = mod(uv, 0.3) + mod(uv.yx, 0.7)\noutput b: float = mod(uv.x, 0.2)\n"
    code = generate(compile_text(src, "p.tg").graph, "glsl330").code
    assert code.count("vec2 tg_mod(vec2 x, vec2 y)") == 1
    assert code.count("float tg_mod(float x, float y)") == 1


def test_selecting_an_unknown_output():
    with pytest.raises(CompileError) as info:
        compile_text(SEVERAL, "p.tg", outputs=["c"])
    d, = info.value.diagnostics
    assert d.message == "no output named 'c'" and d.hint == "outputs: a, b"
    with pytest.raises(CompileError) as info:
        compile_text(SEVERAL, "p.tg", outputs=["aa"])
    assert info.value.diagnostics[0].hint == "did you mean 'a'?"


# ---------------------------------------------------------------- the pipeline and its dumps

def test_stage_dumps_follow_the_pipeline():
    c = compile_text(SEVERAL + "output z: float = (2 + 3) * uv.x + (2 + 3) * uv.x\n", "p.tg", keep_stages=True)
    names = [name for name, _ in c.stages]
    assert names == ["resolve"] + [name for name, _ in PASSES]
    dumps = dict(c.stages)
    assert dumps["prune"] == c.graph.dump()
    lines = {name: text.splitlines() for name, text in dumps.items()}
    # fold: the sums of literals are constants, nodes are replaced in place (same count)
    assert len(lines["fold"]) == len(lines[names[names.index("fold") - 1]])
    assert any("= const() {value=(5.0)} : float" in line for line in lines["fold"])
    before = names[names.index("fold") - 1]
    literal_sum = [line for line in lines[before] if line.split(" = ")[1].startswith("add(") and "@ p.tg:9:20" in line]
    assert len(literal_sum) == 1  # the first (2 + 3)
    assert not any(line.split(" = ")[1].startswith("add(") and "@ p.tg:9:20" in line for line in lines["fold"])
    # cse: strictly fewer nodes; prune: fewer again, and no dead binding left
    assert len(lines["cse"]) < len(lines["fold"]) and len(lines["prune"]) < len(lines["cse"])
    assert not any(" sin(" in line for line in lines["prune"])
    for line in lines["prune"]:
        assert line.startswith("output ") or "  @ p.tg:" in line  # every node keeps its source span
    assert lines["prune"][-3:] == [line for line in lines["prune"] if line.startswith("output ")]


def test_dump_format():
    c = compile_text("param k: float = 2\noutput o: vec2 = uv * k\n", "d.tg")
    assert c.graph.dump().splitlines() == [
        "%0 = param() {name=k} : float  @ d.tg:1:7",
        "%1 = input() {name=uv} : vec2  @ d.tg:2:18",
        "%2 = splat(%0) : vec2  @ d.tg:2:23",
        "%3 = mul(%1, %2) : vec2  @ d.tg:2:18",
        "output o = %3 : vec2",
    ]


def test_compilation_is_deterministic():
    first = compile_text(SEVERAL, "p.tg", keep_stages=True)
    second = compile_text(SEVERAL, "p.tg", keep_stages=True)
    assert first.stages == second.stages
    assert generate(first.graph, "glsl450", standalone=True).code == \
        generate(second.graph, "glsl450", standalone=True).code


def test_passes_do_not_change_results():
    src = ("param k: float = 1.5\nlet q = position * k + (1 + 2)\n"
           "output a: color = mix(#202020, #e0c080, smoothstep(0.2, 0.8, fract(q.x) * fract(q.y)))\n"
           "output b: float = length(q) + length(q) * atan2(q.y, q.x)\n")
    raw = resolved(src)
    done = optimise(raw).graph
    assert len(done.nodes) < len(raw.nodes)
    for precision in ("f32", "f64"):
        before = interp.evaluate(raw, 11, 6, precision=precision)
        after = interp.evaluate(done, 11, 6, precision=precision)
        for name in raw.outputs:
            if precision == "f64":
                assert np.array_equal(before[name], after[name]), name
            else:  # folded constants are rounded once from float64, not computed in float32
                assert np.allclose(before[name], after[name], rtol=4e-7, atol=0), name


def test_a_negative_zero_literal_keeps_its_sign():
    # CSE once merged -0.0 with 0.0 (equal as Python floats); nodes now compare constants by bits.
    import math

    from texgraph.backends import interp
    from texgraph.backends.glsl import generate

    g = compile_text("output o: float = -0.0\noutput z: float = 0.0\n", "z.tg").graph
    assert g.outputs["o"] != g.outputs["z"]
    out = interp.evaluate(g, 1, 1, precision="f64")
    assert math.copysign(1, float(out["o"][0, 0, 0])) == -1 and math.copysign(1, float(out["z"][0, 0, 0])) == 1
    code = generate(g, "glsl330").code
    assert "return -0.0;" in code and "return 0.0;" in code


# ---------------------------------------------------------------- evaluation plans

def test_a_plan_gives_each_value_the_objects_that_need_it():
    # A value inside one region is needed on that region's objects; one shared by two regions on
    # both; one an output reads directly everywhere; the index first, before every region.
    g = Graph([], {})
    index = g.add("input", (), FLOAT, name="hit")
    x = g.add("input", (), FLOAT, name="u")
    only_a = g.add("sin", (x,), FLOAT)
    shared = g.add("cos", (x,), FLOAT)
    ra = g.add("region", (g.add("add", (only_a, shared), FLOAT), index), FLOAT, objects=(0,))
    rb = g.add("region", (g.add("mul", (shared, shared), FLOAT), index), FLOAT, objects=(1, 2))
    g.outputs["o"] = g.add("add", (ra, rb), FLOAT)
    p = domains.plan(g, [g.outputs["o"]])
    assert p.key == index and p.order[0].id == index
    assert p.domain[only_a] == frozenset({0}) and p.domain[shared] == frozenset({0, 1, 2})
    assert p.domain[ra] is domains.ALL and p.domain[x] is domains.ALL  # the region's own value; an input
    at = {n.id: pos for pos, n in enumerate(p.order)}
    assert all(at[a] < at[n.id] for n in p.order for a in n.args)  # still topological
    assert domains.plan(g, [shared]).key is None  # no region on the way: no domains
