"""The layering ops (over, blend) against values worked by hand from their formulas, on the
interpreter (float32, float64) and GL.

Bounds (u = 2⁻²⁴): `over` rounds two products, a sum and a division per channel (≤ 6u·|C|);
`blend` rounds its mode (≤ 4u) and the opacity mix (≤ 4u), so ≤ 8u for values in [0, 1] (add:
values up to 2). GL may regroup float operations (see test_ops_noise.py): 2× the bound between them.
"""
from __future__ import annotations

import numpy as np
import pytest

from sampling import U, sample, validate_glsl
from texgraph.backends import glsl
from texgraph.lang.parse import parse_text
from texgraph.lang.resolve import resolve
from texgraph.pipeline import compile_text


def _check(s, want, bound):
    np.testing.assert_allclose(s.f64, want, rtol=0, atol=1e-15)
    np.testing.assert_allclose(s.f32, want, rtol=0, atol=bound)
    np.testing.assert_allclose(s.gl, s.f32, rtol=0, atol=2 * bound)


# ---------------------------------------------------------------- over
def test_over_worked_by_hand(gl_context):
    # top = (q.x, 0, 0, q.y) over bottom = (0, 0, 1, q.z): αo = αt + αb(1 − αt),
    # Co = (Ct·αt + Cb·αb(1 − αt))/αo
    pts = [(1.0, 0.5, 1.0),   # kb = ½, α = 1: C = (½, 0, ½)
           (1.0, 0.5, 0.5),   # kb = ¼, α = ¾: C = (½/¾, 0, ¼/¾) = (⅔, 0, ⅓)
           (1.0, 1.0, 0.7),   # opaque top: the top
           (1.0, 0.0, 0.25),  # transparent top: the bottom, α = ¼
           (0.3, 0.0, 0.0)]   # nothing: (0, 0, 0, 0)
    want = [(0.5, 0, 0.5, 1), (2 / 3, 0, 1 / 3, 0.75), (1, 0, 0, 1), (0, 0, 1, 0.25), (0, 0, 0, 0)]
    s = sample("over(rgba(q.x, 0, 0, q.y), rgba(0, 0, 1, q.z))", pts, out_type="rgba")
    np.testing.assert_allclose(s.f64, want, rtol=0, atol=1e-15)
    np.testing.assert_allclose(s.f32, want, rtol=0, atol=6 * U)
    np.testing.assert_allclose(s.gl, s.f32, rtol=0, atol=12 * U)


def test_over_a_colour_bottom_is_opaque(gl_context):
    # color(0, 1, 0) promotes to (0, 1, 0, 1): α = αt + (1 − αt) = 1, C = Ct·αt + Cb(1 − αt)
    s = sample("over(rgba(q.x, 0, 0, q.y), color(0, 1, 0))", [(1.0, 0.25, 0.0), (0.5, 0.5, 0.0)],
               out_type="rgba")
    _check(s, [(0.25, 0.75, 0, 1), (0.25, 0.5, 0, 1)], 6 * U)
    g = resolve(parse_text("output o: rgba = over(rgba(uv, 0, 0.5), color(uv, 0))", "o.tg"))  # before expansion
    node = next(n for n in g.nodes if n.op == "over")
    bottom = g.nodes[node.args[1]]  # the colour, promoted in the IR: construct(colour, 1.0)
    assert str(bottom.type) == "rgba" and bottom.op == "construct"
    assert g.nodes[bottom.args[1]].attr("value") == (1.0,)


# ---------------------------------------------------------------- blend
@pytest.mark.parametrize("mode,cases", [
    # (base, top, opacity) -> result
    ("normal", [((0.25, 0.5, 1.0), 0.5), ((0.25, 0.5, 0.5), 0.375), ((0.25, 0.5, 0.0), 0.25)]),
    ("multiply", [((0.25, 0.5, 1.0), 0.125), ((0.5, 0.5, 0.5), 0.375)]),  # ½·½ + ¼·½
    ("screen", [((0.25, 0.5, 1.0), 0.625), ((0.0, 0.75, 1.0), 0.75), ((1.0, 0.2, 1.0), 1.0)]),
    ("add", [((0.25, 0.5, 1.0), 0.75), ((0.75, 0.75, 1.0), 1.5), ((0.5, 0.25, 0.5), 0.625)]),
    # overlay: 2bt where b < ½, else 1 − 2(1 − b)(1 − t)
    ("overlay", [((0.25, 0.5, 1.0), 0.25), ((0.75, 0.5, 1.0), 0.75), ((0.5, 0.2, 1.0), 0.2),
                 ((0.75, 0.25, 1.0), 0.625), ((0.25, 0.75, 0.5), 0.3125)]),  # ¼·½ + (2·¼·¾)·½
])
def test_scalar_blend_modes_worked_by_hand(mode, cases, gl_context):
    s = sample(f"blend(q.x, q.y, mode: {mode}, opacity: q.z)", [p for p, _ in cases])
    _check(s, [v for _, v in cases], 16 * U)


def test_vector_overlay_is_per_component(gl_context):
    # base (¼, ¾, ½), top (½, ½, 0.2): 2·¼·½, 1 − 2·¼·½, 1 − 2·½·0.8
    s = sample("blend(color(q.x, 1 - q.x, 0.5), color(q.y, q.y, q.z), mode: overlay)", [(0.25, 0.5, 0.2)],
               out_type="color")
    _check(s, [(0.25, 0.75, 0.2)], 8 * U)


def test_blend_on_rgba_applies_to_alpha_too(gl_context):
    s = sample("blend(rgba(q.x, 0.5, 0.5, q.y), rgba(0.5, 0.5, 0.5, q.z), mode: multiply)", [(0.5, 0.5, 0.5)],
               out_type="rgba")
    _check(s, [(0.25, 0.25, 0.25, 0.25)], 8 * U)


def test_mix_by_a_mask_is_math_mix(gl_context):
    s = sample("mix(color(1, 0, 0), color(0, 0, 1), q.x)", [(0.25, 0, 0)], out_type="color")
    _check(s, [(0.75, 0, 0.25)], 4 * U)


# ---------------------------------------------------------------- GLSL
def _helpers(src: str) -> set[str]:
    return set(glsl.generate(compile_text(src, "h.tg").graph, "glsl330").helpers)


def test_only_the_helpers_a_layer_needs_are_emitted():
    # Composites: only the helpers of their primitives (over divides by the result's alpha).
    assert _helpers("output o: rgba = over(rgba(uv, 0, 0.5), #336699)") == {"div"}
    assert _helpers("output o: color = blend(color(uv, 0), #336699, mode: screen)") == set()
    assert _helpers("output o: color = blend(color(uv, 0), #336699, mode: overlay)") == set()


def test_layer_glsl_validates_on_every_target():
    g = compile_text("param o: float = 0.5\nlet c = color(uv, 0.5)\n"
                     "output a: rgba = over(rgba(uv, 0.3, uv.x), #336699)\n"
                     "output b: color = blend(c, #224466, mode: overlay, opacity: o)"
                     " + blend(c, c, mode: screen)\n"
                     "output d: float = blend(uv.x, uv.y, mode: overlay) + blend(uv.x, uv.y, mode: add)\n"
                     "output e: rgba = blend(rgba(uv, 0, 1), rgba(uv, 1, 0.5), mode: overlay)\n",
                     "l.tg").graph
    validate_glsl(g)
