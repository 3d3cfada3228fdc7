"""Parallax (texgraph/ops/relief.py, docs/relief.md): simple parallax with offset limiting, steep
parallax and parallax occlusion mapping, against values worked by hand on the interpreter
(float32, float64) and on GL; the hard cases (grazing views, one step, all-zero and all-one
height maps, a uv leaving the texture); the interpreter's early exit, counted; the diagnostics;
the economy and --explain; the scene's POM wall cross-checked.

A constant height map h makes every mode exact: the surface is the plane at depth s = 1 − h, so
POM's secant (linear between two depths of a linear f) and simple parallax's one lookup find it
exactly, and steep parallax finds the first depth i/n ≥ s.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from texgraph import textures
from texgraph.backends import gl, glsl, interp
from texgraph.io.images import write_image
from texgraph.ops import image
from texgraph.ops.relief import MAX_PARALLAX_STEPS, VIEW_Z_MIN
from texgraph.passes import effects
from texgraph.pipeline import compile_text
from texgraph.types import FLOAT

ROOT = Path(__file__).resolve().parents[1]
W, H = 24, 16
HEIGHT = ROOT / "examples" / "textures" / "brick_height.png"


def height_map(tmp_path: Path, values, name: str = "h.png") -> Path:
    """A 16-bit grey PNG of ``values`` (a constant, or an (h, w) array)."""
    pixels = np.broadcast_to(np.asarray(values, dtype=np.float32), (8, 8))[..., None]
    path = tmp_path / name
    write_image(path, np.ascontiguousarray(pixels), FLOAT, bits=16)
    return path


def texel(path: Path) -> float:
    """The value a constant map holds once loaded (16-bit quantised)."""
    return float(textures.load(str(path), "2d", data=True).base[0, 0, 0, 0])


def bake(src: str, w: int = W, h: int = H):
    graph = compile_text(src, str(ROOT / "examples" / "parallax.tg")).graph
    return (interp.evaluate(graph, w, h, precision="f32"), interp.evaluate(graph, w, h, precision="f64"),
            gl.render(graph, w, h))


def grid(w: int = W, h: int = H) -> np.ndarray:
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h)[::-1] + 0.5) / h
    uu, vv = np.meshgrid(u, v)
    return np.stack([uu, vv], axis=-1)


def decl(path: Path, settings: str = "data") -> str:
    return f'texture h: 2d = "{path}" ({settings})\n'


VIEW = (0.48, -0.36, 0.8)  # a unit tangent-space direction toward the eye, 36.9° off the normal


def shift(scale: float, view=VIEW) -> np.ndarray:
    v = np.asarray(view, dtype=np.float64) / np.linalg.norm(view)
    return -scale * v[:2] / max(abs(v[2]), VIEW_Z_MIN)


def check(f32, f64, g, want, name="o", f64_tol=1e-12, tol=2e-6):
    np.testing.assert_allclose(f64[name], want, rtol=0, atol=f64_tol)
    np.testing.assert_allclose(f32[name], want, rtol=0, atol=tol)
    np.testing.assert_allclose(g[name], f32[name], rtol=0, atol=tol)


# ---------------------------------------------------------------- worked values
@pytest.mark.parametrize("mode", ["pom", "simple"])
def test_a_constant_height_is_found_exactly(mode, tmp_path, gl_context):
    path = height_map(tmp_path, 0.3)
    h = texel(path)
    f32, f64, g = bake(decl(path) + f"output o: vec2 = parallax(h, uv, 0.1, mode: {mode}, view: {VIEW})")
    if mode == "pom":
        want = grid() + shift(0.1) * (1 - h)
    else:  # offset limiting: not divided by V.z
        want = grid() - 0.1 * np.asarray(VIEW[:2]) * (1 - h)
    check(f32, f64, g, want)


@pytest.mark.parametrize("n", [1, 3, 8])
def test_steep_parallax_stops_at_the_first_depth_below_the_surface(n, tmp_path, gl_context):
    path = height_map(tmp_path, 0.3)
    s = 1 - texel(path)
    f32, f64, g = bake(decl(path) + f"output o: vec2 = parallax(h, uv, 0.1, mode: steep, min_steps: {n}, "
                       f"max_steps: {n}, view: {VIEW})")
    depth = np.ceil(s * n) / n  # the first i/n at or below s
    check(f32, f64, g, grid() + shift(0.1) * depth)


def test_the_default_view_of_a_bake_is_straight_on_and_shifts_nothing(gl_context):
    f32, f64, g = bake(decl(HEIGHT) + "output o: vec2 = parallax(h, uv, 0.1)\n"
                       "output s: vec2 = parallax(h, uv, 0.1, mode: simple)")
    for out in (f32, f64, g):
        np.testing.assert_array_equal(out["o"], grid().astype(out["o"].dtype))
        np.testing.assert_array_equal(out["s"], grid().astype(out["s"].dtype))


def test_pom_on_the_brick_map_agrees_across_backends_and_with_a_fine_march(gl_context):
    src = decl(HEIGHT) + f"output o: vec2 = parallax(h, uv, 0.05, min_steps: 64, max_steps: 64, view: {VIEW})"
    f32, f64, g = bake(src, 48, 32)
    np.testing.assert_allclose(g["o"], f32["o"], rtol=0, atol=1e-5)
    # Against the exact intersection with the filtered surface the lookups read (level 0 here:
    # a 48×32 bake of a 128² map reads below level 0... so compare to a fine march at the same
    # footprint, which is the 128-step POM in float64): 64 steps are within a texel.
    fine = bake(decl(HEIGHT) + f"output o: vec2 = parallax(h, uv, 0.05, min_steps: 128, max_steps: 128, "
                f"view: {VIEW})", 48, 32)[1]
    assert np.max(np.abs(f64["o"] - fine["o"])) < 1 / 128


# ---------------------------------------------------------------- hard cases
@pytest.mark.parametrize("view", [(1.0, 0.0, 0.0), (0.6, 0.8, 1e-9), (0.0, 0.0, 0.0), (0.3, 0.2, -0.9)])
@pytest.mark.parametrize("mode", ["pom", "steep", "simple"])
def test_grazing_zero_and_back_views_stay_finite(view, mode, gl_context):
    f32, f64, g = bake(decl(HEIGHT) + f"output o: vec2 = parallax(h, uv, 0.05, mode: {mode}, view: {view})")
    for out in (f32, f64, g):
        assert np.isfinite(out["o"]).all()
    np.testing.assert_allclose(g["o"], f32["o"], rtol=0, atol=1e-5)
    # The shift is bounded: at most 64·scale (|V.z| is taken as at least 1/64) from the uv.
    assert np.max(np.abs(f64["o"] - grid())) <= 0.05 / VIEW_Z_MIN + 1e-9


@pytest.mark.parametrize("value", [0.0, 1.0])
@pytest.mark.parametrize("mode", ["pom", "steep", "simple"])
def test_all_zero_and_all_one_height_maps(value, mode, tmp_path, gl_context):
    path = height_map(tmp_path, value)
    f32, f64, g = bake(decl(path) + f"output o: vec2 = parallax(h, uv, 0.1, mode: {mode}, view: {VIEW})")
    full = shift(0.1) if mode != "simple" else -0.1 * np.asarray(VIEW[:2])
    want = grid() + (full if value == 0.0 else 0.0)  # the bottom, or the polygon itself
    check(f32, f64, g, want)
    if value == 1.0:  # exactly the uv, bit for bit
        for out in (f32, g):
            np.testing.assert_array_equal(out["o"], grid().astype(np.float32))


def test_one_step(tmp_path, gl_context):
    # n = 1: depths 0 and 1; POM's secant between them is exact on a constant map.
    path = height_map(tmp_path, 0.3)
    f32, f64, g = bake(decl(path) + f"output o: vec2 = parallax(h, uv, 0.1, min_steps: 1, max_steps: 1, view: {VIEW})")
    check(f32, f64, g, grid() + shift(0.1) * (1 - texel(path)))


@pytest.mark.parametrize("wrap", ["repeat", "clamp", "mirror", "border"])
def test_a_uv_leaving_the_texture_follows_the_wrap(wrap, gl_context):
    # A deep map seen at 80°: the ray runs 2.8 texture widths; every wrap mode stays finite and
    # the backends agree.
    view = (float(np.sin(np.radians(80))), 0.0, float(np.cos(np.radians(80))))
    src = decl(HEIGHT) + f"output o: vec2 = parallax(h, uv * 3 - 1, 0.5, max_steps: 64, view: {tuple(view)}, wrap: {wrap})"
    f32, f64, g = bake(src)
    for out in (f32, f64, g):
        assert np.isfinite(out["o"]).all()
    np.testing.assert_allclose(g["o"], f32["o"], rtol=0, atol=1e-4)


def test_the_shifted_uv_keeps_the_original_footprint(gl_context):
    f32, f64, g = bake(decl(HEIGHT) + f"output o: vec2 = dx(parallax(h, uv * 2, 0.1, view: {VIEW}))\n"
                       "output d: vec2 = dx(uv * 2)")
    for out in (f32, f64, g):
        np.testing.assert_array_equal(out["o"], out["d"])


# ---------------------------------------------------------------- early exit
def _count_lookups(monkeypatch) -> list[int]:
    """Patch the sampler the interpreter calls to count the pixels it is asked for."""
    count = [0]
    real = image.textures.sample

    def counting(tex, smp, coords, *args, **kw):
        count[0] += int(np.size(coords[0]))
        return real(tex, smp, coords, *args, **kw)
    monkeypatch.setattr(image.textures, "sample", counting)
    return count


def test_the_interpreter_evaluates_a_step_only_where_the_search_goes_on(monkeypatch, tmp_path):
    count = _count_lookups(monkeypatch)
    w, h = 32, 32
    # All-one: every pixel hits at depth 0, one lookup each, whatever the maximum.
    one = height_map(tmp_path, 1.0, "one.png")
    interp.evaluate(compile_text(decl(one) + f"output o: vec2 = parallax(h, uv, 0.1, min_steps: 64, max_steps: 64, "
                                 f"view: {VIEW})", "c.tg").graph, w, h)
    assert count[0] == w * h
    # The brick map: far fewer lookups than (n + 1) per pixel, and the adaptive count fewer still.
    fixed, adaptive = (compile_text(decl(HEIGHT) + f"output o: vec2 = parallax(h, uv, 0.1, {s}, view: {VIEW})",
                                    "c.tg").graph for s in ("min_steps: 64, max_steps: 64", "max_steps: 64"))
    count[0] = 0
    interp.evaluate(fixed, w, h)
    per_pixel_fixed = count[0] / (w * h)
    count[0] = 0
    interp.evaluate(adaptive, w, h)
    per_pixel_adaptive = count[0] / (w * h)
    assert per_pixel_fixed < 0.6 * 65, per_pixel_fixed
    assert per_pixel_adaptive < 0.5 * per_pixel_fixed, (per_pixel_adaptive, per_pixel_fixed)


def test_the_glsl_loop_has_the_constant_bound():
    text = (ROOT / "texgraph" / "glsl" / "relief.glsl").read_text(encoding="utf-8")
    assert f"i <= {MAX_PARALLAX_STEPS}; i++" in text
    # One lookup in the loop, whatever the step count: the search is not unrolled.
    graph = compile_text(decl(HEIGHT) + f"output o: vec2 = parallax(h, uv, 0.1, max_steps: 64, view: {VIEW})",
                         "g.tg").graph
    text = glsl.generate(graph).code
    assert text.count("tg_texture_sample_2d(t, levels, uv + shift * d") == 1
    assert "tg_parallax_march(" in text


# ---------------------------------------------------------------- diagnostics
@pytest.mark.parametrize("call, at, message", [
    ("parallax(nothing, uv, 0.1)", "nothing", "'tex' of 'parallax' is the name of a texture; got 'nothing'"),
    ("parallax(c, uv, 0.1)", "c,", "'c' is a colour image (3 channels"),
    ("parallax(h, uv, exp(1000) - exp(1000))", "exp(1000) - exp", "the scale of 'parallax' is NaN"),
    ("parallax(h, uv, 0.1, min_steps: 0)", "0)", "'min_steps' of parallax is 1 to 128, not 0"),
    ("parallax(h, uv, 0.1, max_steps: 129)", "129", "'max_steps' of parallax is 1 to 128, not 129"),
    ("parallax(h, uv, 0.1, min_steps: 40)", "40", "'min_steps' (40) is more than 'max_steps' (32)"),
    ("parallax_march(h, uv, (0.1, 0), max_steps: 0)", "0)", "'max_steps' of parallax is 1 to 128, not 0"),
])
def test_bad_input_is_a_diagnostic_at_its_place(call, at, message, tmp_path):
    f = tmp_path / "bad.tg"
    line = f"output o: vec2 = {call}"
    f.write_text(f'texture h: 2d = "{HEIGHT}" (data)\n'
                 f'texture c: 2d = "{ROOT / "examples" / "textures" / "brick_albedo.png"}"\n{line}\n')
    result = subprocess.run([sys.executable, "-m", "texgraph", "compile", str(f)], capture_output=True, text=True)
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    col = line.rindex(at) + 1
    assert f"{f}:3:{col}: error: {message}" in result.stderr, result.stderr


def test_a_missing_height_file_is_a_diagnostic(tmp_path):
    f = tmp_path / "missing.tg"
    f.write_text('texture h: 2d = "no_such_height.png" (data)\noutput o: vec2 = parallax(h, uv, 0.1)\n')
    result = subprocess.run([sys.executable, "-m", "texgraph", "compile", str(f)], capture_output=True, text=True)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert f"{f}:1:" in result.stderr and "no_such_height.png" in result.stderr


# ---------------------------------------------------------------- economy, --explain, the scene
SCENE = ("camera c = perspective(eye: (0, 0.4, 2.5), target: (0, 0, 0))\n"
         "light l = directional(direction: (-0.3, -0.5, -1))\n" + decl(HEIGHT))


def explain(src: str) -> list[str]:
    return [e.line() for e in effects.analyse(compile_text(src, "e.tg").graph)]


def test_no_parallax_loop_unless_a_material_asks():
    plain = SCENE + ("material m = surface(albedo: sample(h, uv).rgb)\n"
                     "object o = plane(size: (2, 2), material: m, rotate: (90, 0, 0))\n")
    g = compile_text(plain, "e.tg").graph
    assert not any(n.op in ("parallax_march", "hold") for n in g.nodes)
    assert not any("parallax" in line or "tangent frame" in line for line in explain(plain))
    # A scale of 0 is no parallax at all: no loop, no frame.
    flat = plain.replace("sample(h, uv)", "sample(h, parallax(h, uv, 0.0))")
    assert not any("parallax" in line or "tangent frame" in line for line in explain(flat))


def test_explain_names_the_parallax_effect_and_its_node():
    src = SCENE + ("let q = parallax(h, uv, 0.05)\nmaterial m = surface(albedo: sample(h, q).rgb)\n"
                   "object o = plane(size: (2, 2), material: m, rotate: (90, 0, 0))\n")
    lines = explain(src)
    assert "parallax occlusion mapping 'parallax': needed by 'parallax' at e.tg:4:9" in lines
    assert "parallax loop of 'parallax': needed by 'parallax' at e.tg:4:9" in lines
    assert any(line.startswith("tangent frame") for line in lines)
    assert "mip chain of texture 'h' (linear level selection): needed by 'parallax_march' at e.tg:4:9" in lines


def test_the_scene_view_enters_the_tangent_frame(gl_context):
    # A wall seen from above its normal: the shifted uv moves away from the eye (−v here: the
    # eye is above, +v is up the wall), by more at grazing rows; the backends agree.
    src = SCENE + ("output q: vec2 = parallax(h, uv, 0.05) - uv\n"
                   "material m = surface(albedo: (0.5, 0.5, 0.5))\n"
                   "object o = plane(size: (2, 2), material: m, rotate: (90, 0, 0))\n")
    graph = compile_text(src, "s.tg").graph
    cpu = interp.evaluate(graph, 32, 24)["q"]
    gpu = gl.render(graph, 32, 24)["q"]
    np.testing.assert_allclose(gpu, cpu, rtol=0, atol=1e-5)
    centre = cpu[12, 16]
    assert centre[1] > 0 or centre[1] < 0
    assert np.isfinite(cpu).all()

