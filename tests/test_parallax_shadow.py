"""Parallax self-shadowing (texgraph/ops/relief.py `parallax_shadow`, docs/relief.md): the soft and
hard shadow toward the light against a march worked in numpy on a step map, on the interpreter
(float32, float64) and on GL; the hard cases (grazing and low lights, the zero light, one step,
all-zero and all-one maps); the interpreter's early exit, counted; the GLSL loop's bound; the
diagnostics; the scene's `shadow` channel (first light only), `to_light`, the economy and --explain.

A step map read with `filter: nearest, mip: none` makes the march a sum of exact comparisons: the
left half of the map is at the polygon (h = 1), the right half at the bottom (h = 0), so a point of
the right half near the step is shadowed by the left half toward a light on the left.
"""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from test_parallax import HEIGHT, ROOT, W, H, _count_lookups, bake, decl, explain, grid, height_map
from texgraph.backends import gl, glsl, interp
from texgraph.crosscheck import crosscheck
from texgraph.ops.relief import MAX_PARALLAX_STEPS, VIEW_Z_MIN
from texgraph.pipeline import compile_text

LIGHT = (-0.6, 0.0, 0.8)  # a unit tangent-space direction toward the light, 36.9° off the normal, from −u
STEP_MAP = np.where(np.arange(8) < 4, 1.0, 0.0)[None, :].repeat(8, axis=0)  # left half up, right half down
NEAREST = "data, filter: nearest, mip: none"


def reference(scale: float, light, n: int, mode: str, penumbra: float = 0.25) -> np.ndarray:
    """The docs' march in float64 on the step map with nearest lookups (repeat): the shadow factor
    at every pixel of the bake."""
    lv = np.asarray(light, dtype=np.float64) / np.linalg.norm(light)
    uv = grid()

    def h(c: np.ndarray) -> np.ndarray:
        return STEP_MAP[0][np.floor(c[..., 0] * 8).astype(int) % 8]
    if lv[2] <= 0:
        return np.zeros(uv.shape[:2])
    h0 = h(uv)
    run = (scale * lv[:2] / max(lv[2], VIEW_Z_MIN))[None, None, :] * (1 - h0)[..., None]
    occlusion = np.zeros(uv.shape[:2])
    marching = np.linalg.norm(run, axis=-1) > 0
    for j in range(1, n):
        t = j / n
        hj = h(uv + run * t)
        z = h0 + (1 - h0) * t
        s = (hj > z).astype(float) if mode == "hard" else np.clip((hj - z) * (1 - t) / penumbra, 0, 1)
        occlusion = np.where(marching, np.maximum(occlusion, s), 0.0)
    return 1 - occlusion


def check(f32, f64, g, want, name="o", tol=2e-6):
    np.testing.assert_allclose(f64[name][..., 0], want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(f32[name][..., 0], want, rtol=0, atol=tol)
    np.testing.assert_allclose(g[name], f32[name], rtol=0, atol=tol)


# ---------------------------------------------------------------- worked values
@pytest.mark.parametrize("mode", ["soft", "hard"])
@pytest.mark.parametrize("n", [2, 8, 32])
def test_the_step_shadows_the_bottom_near_it(mode, n, tmp_path, gl_context):
    path = height_map(tmp_path, STEP_MAP)
    f32, f64, g = bake(decl(path, NEAREST) + f"output o: float = parallax_shadow(h, uv, 0.1, light: {LIGHT}, "
                       f"mode: {mode}, min_steps: {n}, max_steps: {n})")
    want = reference(0.1, LIGHT, n, mode)
    check(f32, f64, g, want)
    u = grid()[0, :, 0]
    if n == 32:  # the shadow reaches scale·|L.x|/L.z = 0.075 from the step, and not beyond it
        assert (want[:, (u > 0.5) & (u < 0.5 + 0.07)] < 1).all()
        assert (want[:, (u > 0.5 + 0.0751) | (u < 0.5)] == 1).all()


def test_a_softer_penumbra_shadows_less(tmp_path, gl_context):
    path = height_map(tmp_path, STEP_MAP)
    src = decl(path, NEAREST) + "".join(
        f"output o{k}: float = parallax_shadow(h, uv, 0.1, light: {LIGHT}, penumbra: {p}, min_steps: 8, max_steps: 8)\n"
        for k, p in enumerate((0.1, 0.5)))
    f32, f64, g = bake(src)
    for k, p in enumerate((0.1, 0.5)):
        check(f32, f64, g, reference(0.1, LIGHT, 8, "soft", p), f"o{k}")
    assert (f64["o0"] <= f64["o1"]).all() and (f64["o0"] < f64["o1"]).any()


def test_the_brick_map_agrees_across_backends(gl_context):
    # A pixel of the 96² bake is 1.3 texels of the 128² map: at much coarser footprints the level
    # the lookups read is blurred so far that no brick rises above the ray out of its mortar.
    src = decl(HEIGHT) + "".join(f"output {m}: float = parallax_shadow(h, uv, 0.05, light: (0.6, 0.3, 0.5), "
                                 f"mode: {m}, max_steps: 64)\n" for m in ("soft", "hard"))
    f32, f64, g = bake(src, 96, 96)
    for m in ("soft", "hard"):
        assert ((f64[m] >= 0) & (f64[m] <= 1)).all()
        assert f64[m].min() < 0.5 < f64[m].max(), m  # it does shadow, and not everywhere
    np.testing.assert_allclose(g["soft"], f32["soft"], rtol=0, atol=1e-5)
    np.testing.assert_allclose(f32["soft"], f64["soft"], rtol=0, atol=1e-4)
    assert np.mean(g["hard"] != f32["hard"]) <= 0.01  # a test within rounding of its threshold may flip


# ---------------------------------------------------------------- hard cases
@pytest.mark.parametrize("light, want", [
    ((1.0, 0.0, 0.0), 0.0),  # in the surface's plane: fully shadowed
    ((0.3, 0.2, -0.9), 0.0),  # below it
    ((0.0, 0.0, 0.0), 1.0),  # no direction: straight above, as the default of a bake
    ((0.0, 0.0, 1.0), 1.0),  # straight above: nothing to march
])
@pytest.mark.parametrize("mode", ["soft", "hard"])
def test_lights_in_the_plane_below_and_above_are_exact(light, want, mode, gl_context):
    f32, f64, g = bake(decl(HEIGHT) + f"output o: float = parallax_shadow(h, uv, 0.05, light: {light}, mode: {mode})")
    for out in (f32, f64, g):
        np.testing.assert_array_equal(out["o"], np.full((H, W, 1), want, dtype=out["o"].dtype))


@pytest.mark.parametrize("mode", ["soft", "hard"])
def test_a_grazing_light_stays_finite_and_agrees(mode, gl_context):
    src = decl(HEIGHT) + f"output o: float = parallax_shadow(h, uv, 0.05, light: (0.6, 0.8, 1e-9), mode: {mode}, " \
                         "max_steps: 64)"
    f32, f64, g = bake(src)
    for out in (f32, f64, g):
        assert np.isfinite(out["o"]).all() and ((out["o"] >= 0) & (out["o"] <= 1)).all()
    tol = 1e-5 if mode == "soft" else 0.0
    assert np.mean(np.abs(g["o"] - f32["o"]) > tol) <= 0.01


@pytest.mark.parametrize("value", [0.0, 1.0])
@pytest.mark.parametrize("mode", ["soft", "hard"])
def test_all_zero_and_all_one_maps_cast_no_shadow(value, mode, tmp_path, gl_context):
    path = height_map(tmp_path, value)
    f32, f64, g = bake(decl(path) + f"output o: float = parallax_shadow(h, uv, 0.1, light: {LIGHT}, mode: {mode})")
    for out in (f32, f64, g):
        np.testing.assert_array_equal(out["o"], np.ones((H, W, 1), dtype=out["o"].dtype))


def test_one_step_marches_nothing(tmp_path, gl_context):
    path = height_map(tmp_path, STEP_MAP)
    f32, f64, g = bake(decl(path, NEAREST) + f"output o: float = parallax_shadow(h, uv, 0.1, light: {LIGHT}, "
                       "mode: hard, min_steps: 1, max_steps: 1)")
    for out in (f32, f64, g):
        np.testing.assert_array_equal(out["o"], np.ones((H, W, 1), dtype=out["o"].dtype))


def test_a_scale_of_zero_builds_nothing():
    graph = compile_text(decl(HEIGHT) + f"output o: float = parallax_shadow(h, uv, 0.0, light: {LIGHT})", "z.tg").graph
    assert not any(n.op in ("parallax_shadow_march", "sample") for n in graph.nodes)


# ---------------------------------------------------------------- early exit, the GLSL loop
def test_the_interpreter_marches_only_where_the_shadow_is_open(monkeypatch, tmp_path):
    count = _count_lookups(monkeypatch)
    w, h = 32, 32
    # All-one: every point is at the polygon (an empty run): one lookup each, at 64 steps.
    one = height_map(tmp_path, 1.0, "one.png")
    interp.evaluate(compile_text(decl(one) + f"output o: float = parallax_shadow(h, uv, 0.1, light: {LIGHT}, "
                                 "min_steps: 64, max_steps: 64)", "c.tg").graph, w, h)
    assert count[0] == w * h
    # The step map, a hard shadow: a point ends at its first blocker; the left half does not march.
    step = height_map(tmp_path, STEP_MAP, "step.png")
    count[0] = 0
    interp.evaluate(compile_text(decl(step, NEAREST) + f"output o: float = parallax_shadow(h, uv, 0.1, "
                                 f"light: {LIGHT}, mode: hard, min_steps: 64, max_steps: 64)", "c.tg").graph, w, h)
    assert count[0] < 0.5 * 64 * w * h, count[0] / (w * h)


def test_the_glsl_loop_has_the_constant_bound():
    text = (ROOT / "texgraph" / "glsl" / "relief.glsl").read_text(encoding="utf-8")
    assert f"j < {MAX_PARALLAX_STEPS}; j++" in text
    graph = compile_text(decl(HEIGHT) + f"output o: float = parallax_shadow(h, uv, 0.1, light: {LIGHT}, "
                         "max_steps: 64)", "g.tg").graph
    code = glsl.generate(graph).code
    assert code.count("tg_texture_sample_2d(t, levels, uv + run * tj") == 1  # not unrolled
    assert "tg_parallax_shadow_march(" in code


# ---------------------------------------------------------------- diagnostics
@pytest.mark.parametrize("call, at, message", [
    ("parallax_shadow(h, uv, 0.1, penumbra: 0)", "0)", "the penumbra of 'parallax_shadow' is 0; a soft shadow's is above 0"),
    ("parallax_shadow(h, uv, 0.1, penumbra: -1)", "-1", "the penumbra of 'parallax_shadow' is -1"),
    ("parallax_shadow(h, uv, exp(1000) - exp(1000))", "exp(1000) - exp", "the scale of 'parallax_shadow' is NaN"),
    ("parallax_shadow(h, uv, 0.1, min_steps: 0)", "0)", "'min_steps' of parallax_shadow is 1 to 128, not 0"),
    ("parallax_shadow(c, uv, 0.1)", "c,", "'c' is a colour image (3 channels"),
])
def test_bad_input_is_a_diagnostic_at_its_place(call, at, message, tmp_path):
    f = tmp_path / "bad.tg"
    line = f"output o: float = {call}"
    f.write_text(f'texture h: 2d = "{HEIGHT}" (data)\n'
                 f'texture c: 2d = "{ROOT / "examples" / "textures" / "brick_albedo.png"}"\n{line}\n')
    result = subprocess.run([sys.executable, "-m", "texgraph", "compile", str(f)], capture_output=True, text=True)
    assert result.returncode == 1 and "Traceback" not in result.stderr, result.stderr
    assert f"{f}:3:{line.rindex(at) + 1}: error: {message}" in result.stderr, result.stderr


def test_a_hard_shadow_takes_any_penumbra():
    compile_text(decl(HEIGHT) + "output o: float = parallax_shadow(h, uv, 0.1, mode: hard, penumbra: 0)", "p.tg")


# ---------------------------------------------------------------- the scene
LIGHTS = ("light key = directional(direction: (-0.6, -0.3, -0.7), color: #ffeedd)\n"
          "light fill = point(position: (1, 1, 2), intensity: 3)\n")
SCENE = "camera c = perspective(eye: (0.3, 0.4, 2.5), target: (0, 0, 0))\nenvironment e = uniform(#202020)\n"
WALL = "object o = plane(size: (2, 2), material: m, rotate: (90, 0, 0))\n"


def scene(lights: str, shadow: str | None, extra: str = "") -> str:
    channel = f", shadow: {shadow}" if shadow else ""
    return (SCENE + lights + decl(HEIGHT) + extra
            + f"material m = surface(albedo: (0.6, 0.5, 0.4), roughness: 0.7{channel})\n" + WALL)


def test_the_shadow_channel_scales_the_first_light_only(gl_context):
    dark = compile_text(scene(LIGHTS, "0"), "s.tg").graph
    fill_only = compile_text(scene(LIGHTS.splitlines()[1] + "\n", None), "s.tg").graph
    for render in (lambda g: interp.evaluate(g, 32, 24)["color"], lambda g: gl.render(g, 32, 24)["color"]):
        np.testing.assert_array_equal(render(dark), render(fill_only))


def test_to_light_is_the_direction_toward_the_first_light():
    out = interp.evaluate(compile_text(scene(LIGHTS, None, "output t: vec3 = to_light\n"), "s.tg").graph, 32, 24,
                          precision="f64")["t"]
    want = np.array([0.6, 0.3, 0.7]) / np.linalg.norm([0.6, 0.3, 0.7])
    hit = np.any(out != 0, axis=-1)
    assert hit.mean() > 0.3
    np.testing.assert_allclose(out[hit], np.broadcast_to(want, out[hit].shape), rtol=0, atol=1e-12)
    # In a scene without lights it is the zero vector, and parallax_shadow gives 0 there.
    none = interp.evaluate(compile_text(scene("", None, "output t: vec3 = to_light\n"
                                              "output s: float = parallax_shadow(h, uv, 0.05)\n"), "s.tg").graph,
                           32, 24)
    assert not none["t"].any() and not none["s"].any()


def test_no_shadow_is_built_unless_a_material_asks():
    for src in (scene(LIGHTS, None), scene(LIGHTS, "1.0")):
        g = compile_text(src, "e.tg").graph
        assert not any(n.op == "parallax_shadow_march" for n in g.nodes)
        assert not any("shadow" in line for line in explain(src))


def test_explain_names_the_shadow_and_its_node(gl_context):
    src = scene(LIGHTS, "parallax_shadow(h, q, 0.05)", "let q = parallax(h, uv, 0.05)\n")
    lines = explain(src)
    at = f"e.tg:{src.splitlines().index(next(s for s in src.splitlines() if s.startswith('material m'))) + 1}"
    assert any(line.startswith("parallax self-shadowing (soft) 'parallax_shadow': needed by 'parallax_shadow' at "
                               f"{at}:") for line in lines), lines
    assert any(line.startswith("parallax shadow loop of 'parallax_shadow'") for line in lines)
    assert any(line.startswith("shadow channel for light key") for line in lines), lines
    report = crosscheck(compile_text(src, "e.tg").graph, 48, 32)
    assert report.passed, [o.to_json() for o in report.outputs]
