"""Box-filtered procedurals and octave clamping (docs/antialiasing.md): values against numerical
integration, the hard footprints on both backends, and the interpreter skipping faded octaves."""
from __future__ import annotations

import numpy as np
import pytest

from texgraph.backends import gl, interp
from texgraph.crosscheck import crosscheck
from texgraph.passes import domains
from texgraph.pipeline import compile_text

W = 97


def _fr(t):
    return t - np.floor(t)


WAVES = {
    "stripes(x, duty: 0.3, filter: box)": lambda t: (_fr(t) < 0.3) * 1.0,
    "sawtooth(x, filter: box)": _fr,
    "aastep(1.3, x)": lambda t: (t >= 1.3) * 1.0,
    "wood((0, x, 0), amount: 0, filter: box)": lambda t: np.abs(np.cos(2 * np.pi * t)),
    "checker_box((x, 0.5, 0.5))": lambda t: np.floor(t) % 2,
    "gradient_box((x, 0, 0), axis: (1, 0, 0))": _fr,
}


@pytest.mark.parametrize("expr", sorted(WAVES))
@pytest.mark.parametrize("scale, offset", [(3.0, -7.3), (40.0, 1e3), (70.81, 0.05), (3036.1, -2.2)])
def test_box_filter_is_the_mean_over_the_pixel(expr, scale, offset):
    # x = uv.x·scale + offset moves by scale/W across a pixel: the filtered value is the mean of the
    # point value over that interval (here by 4096 samples, whose own error is about 1/4096 at a jump).
    g = compile_text(f"let x = uv.x * {scale} + {offset}\noutput o: float = {expr}\n", "t.tg").graph
    got = interp.evaluate(g, W, 1, precision="f64")["o"][0, :, 0]
    u = (np.arange(W)[:, None] + (np.arange(4096)[None, :] + 0.5) / 4096) / W
    want = WAVES[expr](u * scale + offset).mean(axis=1)
    assert np.abs(got - want).max() < 1e-3


HARD = "\n".join([
    "let c = (1e6 + 0.25, -3.5, 1e30)",  # constant: footprint 0
    "let line = (uv.x * 8 - 4, 2.5, 0.5)",  # one derivative zero
    "let huge = position * 1e30",
    "let far = position * 3 + (1e6, -1e7, 0)",
    "let neg = -position * 5 - (7, 11, 0)",
])
CALLS = ["checker_box({p})", "gradient_box({p}, axis: (1, 0.5, 0))", "stripes({p}.x, filter: box)",
         "sawtooth({p}.x, filter: box)", "aastep(0.5, {p}.x)", "wood({p}, filter: box)",
         "marble({p}, filter: box)", "fbm({p}, filter: box)", "turbulence({p}, kind: abs, filter: box)"]
POINT = ["checker({p})", "gradient({p}, axis: (1, 0.5, 0))", "stripes({p}.x)", "sawtooth({p}.x)",
         "step(0.5, {p}.x)", "wood({p})", "marble({p})", "fbm({p})", "turbulence({p}, kind: abs)"]


def _hard(p: str, calls=CALLS) -> str:
    return HARD + "\n" + "".join(f"output o{i}: float = {c.format(p=p)}\n" for i, c in enumerate(calls))


@pytest.mark.parametrize("p", ["c", "line", "huge", "far", "neg"])
def test_hard_footprints_are_finite_on_the_interpreter(p):
    out = interp.evaluate(compile_text(_hard(p), "h.tg").graph, 16, 16)
    for name, img in out.items():
        assert np.isfinite(img).all(), (p, name)


def test_a_zero_footprint_gives_the_point_value_exactly():
    filtered = interp.evaluate(compile_text(_hard("c"), "h.tg").graph, 4, 4)
    point = interp.evaluate(compile_text(_hard("c", POINT), "h.tg").graph, 4, 4)
    for name in filtered:
        assert np.array_equal(filtered[name], point[name]), name
    # along a line: the axis without a footprint keeps its exact parity
    g = compile_text("output o: float = checker_box((uv.x * 8 - 4, uv.y * 0 + 2.5, 0.5))\n", "l.tg").graph
    img = interp.evaluate(g, 64, 1, precision="f64")["o"][0, :, 0]
    x = ((np.arange(64) + 0.5) / 64) * 8 - 4
    inside = np.abs(x - np.round(x)) > 0.07  # pixels whose footprint crosses no edge
    assert np.array_equal(img[inside], (np.floor(x[inside]) + 2 + 0) % 2)


def test_huge_footprints_converge_to_the_mean():
    g = compile_text(HARD + "\noutput ha: float = checker_box(huge)\noutput hb: float = stripes(huge.x, duty: 0.3, "
                     "filter: box)\noutput hc: float = fbm(huge, filter: box)\n", "m.tg").graph
    out = interp.evaluate(g, 8, 8)
    assert np.allclose(out["ha"], 0.5) and np.allclose(out["hb"], 0.3) and np.all(out["hc"] == 0)


INFINITE = ("let inf = uv.x * 1e30 * 1e30\nlet minus = inf - uv.x * 1e30 * 2e30\n"
            "output a: float = noise_octaves(position * 4, inf, 1, 1, 2, 0.5)\n"
            "output b: float = noise_octaves(position * 4, minus, 1, 1, 2, 0.5, kind: abs)\n"
            "output c: float = noise_octaves(position * 4, 0, 1, 1, 2, 0.5)\n"
            "output d: float = fbm(position * 4)\n")


def test_infinite_and_nan_footprints_fade_every_octave(gl_context):
    # (the waves take an infinite or NaN footprint as the huge one above: `width < 2^20` is false)
    # (a NaN made in GLSL is not one GLSL promises to keep: llvmpipe gives 0 for `minus`, so the
    # NaN footprint is checked on the interpreter, the infinite one on both)
    g = compile_text(INFINITE, "i.tg").graph
    out = interp.evaluate(g, 8, 8)
    assert np.all(out["a"] == 0) and np.allclose(out["b"], 0.2202 * (1 + 0.5 + 0.25 + 0.125 + 0.0625 + 0.03125))
    for out in (out, gl.render(g, 8, 8)):
        assert np.all(out["a"] == 0) and np.isfinite(out["b"]).all()
        assert np.array_equal(out["c"], out["d"])  # width 0: the point-sampled sum


@pytest.mark.parametrize("p", ["c", "line", "huge", "far", "neg"])
def test_hard_footprints_cross_check(p, gl_context):
    report = crosscheck(compile_text(_hard(p), "h.tg").graph, 16, 16)
    assert report.passed, [o.to_json() for o in report.outputs]
    gpu = gl.render(compile_text(_hard(p), "h.tg").graph, 16, 16)
    for name, img in gpu.items():
        assert np.isfinite(img).all(), (p, name)


def test_faded_octaves_are_computed_on_no_pixel(monkeypatch):
    # Near the horizon every pixel passes the Nyquist limit of the fine octaves: their noise is
    # evaluated on the pixels that still show them only, and the image is bit for bit the one of
    # evaluating every octave everywhere.
    src = ("let d = 1.05 - uv.y\nlet p = (4 * (uv.x - 0.5) / d, 4 / d, 0.5)\n"
           "output o: float = fbm(p, octaves: 8, filter: box)\n")
    g = compile_text(src, "f.tg").graph
    sizes = []
    real = interp.eval_node

    def spy(ev, graph, node, args):
        if node.op == "gradient_noise":  # the default basis
            sizes.append(np.shape(args[0])[0] if np.ndim(args[0]) > 1 else 0)
        return real(ev, graph, node, args)

    monkeypatch.setattr(interp, "eval_node", spy)
    masked = interp.evaluate(g, 32, 32)["o"]
    assert len(sizes) == 8 and sizes[0] > 0.5 * 32 * 32 and sum(sizes) < 0.5 * 8 * 32 * 32
    assert all(a >= b for a, b in zip(sizes, sizes[1:]))  # each octave on fewer pixels
    monkeypatch.setattr(interp, "plan", lambda graph, roots: domains.Plan(*domains.schedule(graph, roots)))
    sizes.clear()
    everywhere = interp.evaluate(compile_text(src, "f.tg").graph, 32, 32)["o"]  # (a new graph: planned anew)
    assert sum(sizes) == 8 * 32 * 32
    assert np.array_equal(masked, everywhere)


def test_the_glsl_loop_ends_early_and_the_point_form_is_unchanged():
    from texgraph.backends.glsl import generate

    box = generate(compile_text("output o: float = fbm(position * 4, filter: box)\n", "b.tg").graph, "glsl330").code
    assert "tg_octaves_gradient_noise(" in box and "break;" in box
    point = generate(compile_text("output o: float = fbm(position * 4)\n", "p.tg").graph, "glsl330").code
    assert "tg_fbm_gradient_noise(" in point and "tg_octaves" not in point


def test_a_plan_conditions_a_value_on_only():
    from texgraph.ir import Graph
    from texgraph.types import FLOAT

    g = Graph([], {})
    x = g.add("input", (), FLOAT, name="u")
    cond = g.add("sub", (x, g.add("const", (), FLOAT, value=(0.5,))), FLOAT)
    heavy = g.add("sin", (x,), FLOAT)
    both = g.add("cos", (x,), FLOAT)
    g.outputs["o"] = g.add("add", (g.add("only", (g.add("mul", (heavy, both), FLOAT), cond), FLOAT), both), FLOAT)
    p = domains.plan(g, [g.outputs["o"]])
    assert p.when[heavy] == frozenset({cond}) and both not in p.when and cond not in p.when
    at = {n.id: pos for pos, n in enumerate(p.order)}
    assert at[cond] < at[heavy]
