"""Composite ops: written once as IR, expanded before the other passes, so that no backend and no
derivative rule sees them, and what they are (an effect class) survives the expansion."""
from __future__ import annotations

import numpy as np
import pytest

from texgraph.backends import interp
from texgraph.ir import Graph, NodeBuilder
from texgraph.ops.registry import all_ops, composite
from texgraph.passes import effects, expand
from texgraph.pipeline import compile_text
from texgraph.types import VEC2

COMPOSITES = sorted(name for name, o in all_ops().items() if o.is_composite)


def test_the_composites_are_the_ones_meant():
    assert set(COMPOSITES) >= {"over", "blend", "remap", "translate_uv", "scale_uv", "rotate_uv", "transform_uv",
                               "planar", "cylindrical", "spherical", "latlong", "projective"}


@pytest.mark.parametrize("name", COMPOSITES)
def test_only_composites_with_a_native_lowering_survive_the_pipeline(name):
    from test_registry import HEIGHT_TEXTURE, TEXTURE, _reduce  # the registry's own call of every op

    op = all_ops()[name]
    src = f"output o: float = {_reduce(op)}\n"
    if any(p.kind == "texture" for p in op.params):  # a height map for relief, else the colour image
        src = f"texture tex: 2d = {HEIGHT_TEXTURE if op.family == 'relief' else repr(str(TEXTURE))}\n" + src
    graph = compile_text(src, f"{name}.tg").graph
    assert all(all_ops()[n.op].glsl is not None for n in graph.nodes if all_ops()[n.op].is_composite)


def test_a_composite_cannot_be_given_its_own_implementations():
    for own in ("numpy", "derivative"):
        with pytest.raises(ValueError, match="follows from its IR"):
            composite("not_an_op", "not_an_op(x: float) -> float", "-", build=lambda b, n, a: a[0],
                      family="test", **{own: None})
    with pytest.raises(ValueError, match="native GLSL lowering"):
        composite("not_an_op", "not_an_op(x: float) -> float", "-", build=lambda b, n, a: a[0],
                  family="test", helpers=("div",))
    assert "not_an_op" not in all_ops()


def test_a_native_lowering_is_glsl_only_and_the_rest_follows_from_the_expansion():
    from texgraph.backends import glsl

    g = compile_text("output o: float = fbm(position * 4, octaves: 4, basis: perlin)", "f.tg").graph
    assert [n.op for n in g.nodes].count("fbm") == 1  # kept whole for its loop
    body = glsl.generate(g, "glsl330").code
    body = body[body.rindex("float tg_out_o("):]
    assert "tg_fbm_perlin(" in body and "tg_perlin(" not in body
    # The interpreter's value is the expansion's, bit for bit, in both precisions: the same sum
    # written out by hand in the language.
    by_hand = compile_text("let p = position * 4\noutput o: float = 1.0 * perlin(1.0 * p) + "
                           "0.5 * perlin(2.0 * p) + 0.25 * perlin(4.0 * p) + 0.125 * perlin(8.0 * p)", "h.tg").graph
    for precision in ("f32", "f64"):
        assert np.array_equal(interp.evaluate(g, 16, 8, precision=precision)["o"],
                              interp.evaluate(by_hand, 16, 8, precision=precision)["o"])
    # A derivative is that of the expansion, built beside the node.
    d = compile_text("output o: float = dx(fbm(position * 4, octaves: 2, basis: perlin)) * 64", "d.tg").graph
    assert sum(n.op == "perlin_gradient" for n in d.nodes) == 2


def test_expansion_keeps_an_effect_class_as_a_marker():
    g = compile_text("output o: vec2 = spherical(position) + planar(position)", "e.tg").graph
    named = [e.line() for e in effects.analyse(g)]
    assert any(line.startswith("projection 'spherical': needed by 'spherical' at e.tg:1:18") for line in named)
    assert any("projection 'planar'" in line for line in named)
    assert compile_text("output o: vec2 = uv", "e.tg").graph.nodes[-1].op == "input"  # nothing added


def test_a_graph_without_composites_is_returned_unchanged():
    g = Graph()
    b = NodeBuilder(g)
    g.outputs["o"] = b.input("uv", VEC2)
    assert expand.run(g) is g


def test_over_expansion_worked_by_hand():
    # top (1, 0, 0, ½) over bottom (0, 0, 1, ½): α = ½ + ½·½ = ¾, C = (½·(1,0,0) + ¼·(0,0,1)) / ¾.
    g = compile_text("output o: rgba = over(rgba(1, 0, 0, 0.5 + uv.x * 0), rgba(0, 0, 1, 0.5))", "o.tg").graph
    px = interp.evaluate(g, 2, 2, precision="f64")["o"]
    assert np.allclose(px[0, 0], [2 / 3, 0, 1 / 3, 0.75], atol=1e-15)
    clear = compile_text("output o: rgba = over(rgba(1, 0, 0, 0), rgba(0, 1, 0, 0 * uv.x))", "c.tg").graph
    assert np.array_equal(interp.evaluate(clear, 2, 2, precision="f64")["o"][0, 0], [0, 0, 0, 0])


def test_a_composite_that_passes_an_argument_of_the_wrong_type_is_caught_when_built():
    # Builders call ops past the resolver: only's `when` takes a float, a comparison is a bool.
    from texgraph.ops.composite import Expander
    from texgraph.types import BOOL, FLOAT

    b = Expander(Graph())
    x = b.const(1.0)
    flag = b.op("lt", (x, b.const(2.0)), BOOL)
    with pytest.raises(TypeError, match="only's when is a float, given a bool"):
        b.op("only", (x, flag), FLOAT)
    assert b.op("only", (x, x), FLOAT) is not None
