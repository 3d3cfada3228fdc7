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
def test_no_composite_node_survives_the_pipeline(name):
    from test_registry import _reduce  # the registry's own call of every op, from its signature

    graph = compile_text(f"output o: float = {_reduce(all_ops()[name])}\n", f"{name}.tg").graph
    assert not any(all_ops()[n.op].is_composite for n in graph.nodes)


def test_a_composite_cannot_be_given_its_own_implementations():
    for own in ("numpy", "glsl", "derivative", "helpers"):
        with pytest.raises(ValueError, match="follows from its IR"):
            composite("not_an_op", "not_an_op(x: float) -> float", "-", build=lambda b, n, a: a[0],
                      family="test", **{own: None})
    assert "not_an_op" not in all_ops()


def test_composites_may_build_from_composites():
    # transform_uv's expansion is arithmetic and trig only; over-of-blend nests two composites.
    g = compile_text("output o: rgba = over(rgba(blend(uv.x, uv.y, mode: screen), 0, 0, 0.5), "
                     "rgba(transform_uv(uv, rotate: 1), 0, 1))", "n.tg").graph
    assert {n.op for n in g.nodes} <= {"input", "swizzle", "const", "construct", "add", "sub", "mul", "div",
                                       "splat", "sin", "cos", "neg"}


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
