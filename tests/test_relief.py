"""Relief (texgraph/ops/relief.py, docs/relief.md): bump mapping, normal maps and their blends,
against values worked by hand on the interpreter (float32, float64) and on GL; the hard cases
(constant and step heights, zero and non-unit texels, degenerate derivatives, a NaN scale); the
scene's normal spaces and its economy.

Bounds (u = 2⁻²⁴): a bake's slope is exact to a few u of the height's own rounding (the seeds
1/W, 1/H are correctly rounded, the 2×2 solve and the cross products add a few u each), then
normalize adds (14 + 3/2)u per component: 64u covers every value below with room; GL may regroup
operations (docs/crosscheck.md), so GL is held to twice that against float32.
"""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from sampling import U, sample
from texgraph.backends import gl, interp
from texgraph.crosscheck import crosscheck
from texgraph.diagnostics import CompileError
from texgraph.passes import effects
from texgraph.pipeline import compile_text
from texgraph.scene import render as scene_render

ROOT = Path(__file__).resolve().parents[1]
W, H = 24, 16
BOUND = 64 * U


def bake(src: str, w: int = W, h: int = H, name: str = "relief.tg"):
    """Every output of ``src`` on the interpreter (f32, f64) and GL, as dicts of arrays."""
    graph = compile_text(src, str(ROOT / "examples" / name)).graph
    return (interp.evaluate(graph, w, h, precision="f32"), interp.evaluate(graph, w, h, precision="f64"),
            gl.render(graph, w, h))


def grid(w: int = W, h: int = H):
    """uv at pixel centres, row 0 at the top (v decreasing down the rows)."""
    u = (np.arange(w) + 0.5) / w
    v = (np.arange(h)[::-1] + 0.5) / h
    return np.meshgrid(u, v)


def tangent_normal(hu, hv, s):
    n = np.stack([-s * hu, -s * hv, np.ones_like(hu)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


# ---------------------------------------------------------------- bump in a bake, by hand
@pytest.mark.parametrize("form", ["gradient", "blinn"])
@pytest.mark.parametrize("space", ["tangent", "world"])
def test_bump_of_a_plane_height_is_its_slope(form, space, gl_context):
    # h = 0.3u − 0.7v: ∂h/∂u = 0.3, ∂h/∂v = −0.7 everywhere; n = normalize(−s·0.3, s·0.7, 1).
    f32, f64, g = bake(f"output o: vec3 = bump(0.3 * uv.x - 0.7 * uv.y, 0.5, form: {form}, space: {space})")
    want = tangent_normal(np.full((H, W), 0.3), np.full((H, W), -0.7), 0.5)
    np.testing.assert_allclose(f64["o"], want, rtol=0, atol=1e-14)
    np.testing.assert_allclose(f32["o"], want, rtol=0, atol=BOUND)
    np.testing.assert_allclose(g["o"], f32["o"], rtol=0, atol=2 * BOUND)


@pytest.mark.parametrize("form", ["gradient", "blinn"])
def test_bump_of_a_procedural_height_on_both_backends(form, gl_context):
    # h = ½ sin(2πu)·sin(2πv): h_u = π cos(2πu) sin(2πv), h_v = π sin(2πu) cos(2πv).
    src = f"output o: vec3 = bump(0.5 * sin(uv.x * {2 * math.pi!r}) * sin(uv.y * {2 * math.pi!r}), 0.05, form: {form})"
    f32, f64, g = bake(src)
    u, v = grid()
    want = tangent_normal(math.pi * np.cos(2 * math.pi * u) * np.sin(2 * math.pi * v),
                          math.pi * np.sin(2 * math.pi * u) * np.cos(2 * math.pi * v), 0.05)
    np.testing.assert_allclose(f64["o"], want, rtol=0, atol=1e-13)
    np.testing.assert_allclose(f32["o"], want, rtol=0, atol=BOUND)
    np.testing.assert_allclose(g["o"], f32["o"], rtol=0, atol=2 * BOUND)


def test_the_two_forms_agree_in_a_bake_under_any_affine_mapping(gl_context):
    # A height of a rotated, scaled position: the surface gradient needs no uv; Blinn's form reads
    # uv, which in a bake is orthogonal: the two are the same normal to rounding.
    h = "perlin((position.x * 3 + position.y, position.y * 5 - position.x, 0.25))"
    f32, f64, g = bake(f"output a: vec3 = bump({h}, 0.1)\noutput b: vec3 = bump({h}, 0.1, form: blinn)")
    np.testing.assert_allclose(f64["a"], f64["b"], rtol=0, atol=1e-14)
    np.testing.assert_allclose(f32["a"], f32["b"], rtol=0, atol=BOUND)
    np.testing.assert_allclose(g["a"], g["b"], rtol=0, atol=2 * BOUND)


def test_a_sampled_height_bakes_a_normal_map(gl_context):
    # The central difference of a bilinear lookup (docs/derivatives.md): along a ramp texture's
    # red channel (texel i has red i) between texel centres the slope is exact, 16 texels per
    # unit of u: h_u = 16·(texel value step) wherever both taps fall inside the image.
    src = ('texture ramp: 2d = "textures/ramp_16x1.png" (data, filter: bilinear, mip: none, wrap: clamp)\n'
           "output o: vec3 = bump(sample(ramp, uv).r, 0.01)\n")
    f32, f64, g = bake(src, 64, 4)
    assert np.isfinite(f32["o"]).all() and np.isfinite(g["o"]).all()
    np.testing.assert_allclose(g["o"], f32["o"], rtol=0, atol=2 * BOUND)
    assert (f64["o"][..., 0] <= 0).all()  # a height rising along u tilts the normal toward −u
    np.testing.assert_allclose(f64["o"][..., 1], 0, atol=1e-15)


def test_encode_normal_writes_the_bake_and_normal_from_map_reads_it_back(gl_context):
    src = ("let b = bump(0.5 * sin(uv.x * 6.283) * uv.y, 0.2)\n"
           "output enc: vec3 = encode_normal(b)\noutput dx: vec3 = encode_normal(b, convention: directx)\n"
           "output back: vec3 = normal_from_map(encode_normal(b))\n"
           "output back_dx: vec3 = normal_from_map(encode_normal(b, convention: directx), convention: directx)\n"
           "output n: vec3 = b\n")
    f32, f64, g = bake(src)
    for out in (f64, f32, g):
        np.testing.assert_allclose(out["enc"], out["n"] * 0.5 + 0.5, rtol=0, atol=2 * U)
        np.testing.assert_allclose(out["dx"][..., 1], 0.5 - out["n"][..., 1] * 0.5, rtol=0, atol=2 * U)
        np.testing.assert_allclose(out["back"], out["n"], rtol=0, atol=2 * BOUND)
        np.testing.assert_allclose(out["back_dx"], out["n"], rtol=0, atol=2 * BOUND)


# ---------------------------------------------------------------- hard cases
@pytest.mark.parametrize("height", ["0.25", "floor(uv.x * 4) / 4", "step(0.5, uv.y)", "k"])
@pytest.mark.parametrize("form", ["gradient", "blinn"])
def test_a_height_that_does_not_change_leaves_the_normal_exactly(height, form, gl_context):
    # Constant, piecewise constant (a staircase, a step: derivative 0 by their rules) or a param:
    # exactly (0, 0, 1), and exactly the world normal, bit for bit, on both backends.
    src = (f"param k: float = 0.5\noutput t: vec3 = bump({height}, 0.3, form: {form})\n"
           f"output w: vec3 = bump({height}, 0.3, form: {form}, space: world)\n")
    for out in bake(src):
        for name in ("t", "w"):
            want = np.zeros_like(out[name])
            want[..., 2] = 1
            assert out[name].tobytes() == want.astype(out[name].dtype).tobytes(), (height, name)


def test_a_constant_height_builds_no_derivative_and_no_bump():
    graph = compile_text("output o: vec3 = bump(0.25, 0.3)", "c.tg").graph
    assert not graph.used_inputs()
    assert not [e for e in effects.analyse(graph) if "bump" in e.name]


@pytest.mark.parametrize("height", ["smoothstep(0.5, 0.5000001, uv.x)", "if uv.x > 0.5 then 1 else 0",
                                    "1e30 * uv.x", "uv.x / (uv.x - 0.5)"])
def test_steep_and_discontinuous_heights_stay_finite(height, gl_context):
    src = f"output o: vec3 = bump({height}, 1.0)\noutput w: vec3 = bump({height}, 1.0, form: blinn, space: world)\n"
    for out in bake(src, 64, 8):
        for name in ("o", "w"):
            assert np.isfinite(out[name]).all(), (height, name)
            np.testing.assert_allclose(np.linalg.norm(out[name], axis=-1), 1, atol=1e-6)


def test_a_nearest_step_texture_gives_a_finite_tilt_at_its_edge(gl_context):
    # The central difference of a nearest lookup across a texel edge is the step itself.
    src = ('texture ramp: 2d = "textures/ramp_16x1.png" (data, filter: nearest, mip: none, wrap: clamp)\n'
           "output o: vec3 = bump(sample(ramp, uv).r, 0.05)\n")
    f32, _, g = bake(src, 80, 2)
    assert np.isfinite(f32["o"]).all() and np.isfinite(g["o"]).all()
    assert (f32["o"][..., 0] < 0).any() and (f32["o"][..., 0] == 0).any()
    np.testing.assert_allclose(g["o"], f32["o"], rtol=0, atol=2 * BOUND)


@pytest.mark.parametrize("form", ["gradient", "blinn"])
def test_degenerate_derivatives_give_the_unperturbed_normal(form):
    # Seeds of zero length (a surface seen edge-on, a uv that does not vary): the 2×2 solve and
    # Mikkelsen's determinant are 0, texgraph's division gives 0, the normal stays (0, 0, 1).
    graph = compile_text(f"output o: vec3 = bump(perlin(position * 4), 2.0, form: {form})", "d.tg").graph
    zero = {name: np.zeros((H, W, 3 if name.startswith("position") else 2))
            for name in ("position_dx", "position_dy", "uv_dx", "uv_dy")}
    for only in (("position_dx",), ("uv_dx", "uv_dy"), tuple(zero)):
        for precision in ("f32", "f64"):
            out = interp.evaluate(graph, W, H, precision=precision, extra={k: zero[k] for k in only})["o"]
            assert np.isfinite(out).all()
            if only == ("position_dx",) and form == "blinn" or only == ("uv_dx", "uv_dy") and form == "gradient":
                continue  # Blinn's slope along v is still there; the surface gradient reads no uv
            np.testing.assert_array_equal(out, np.broadcast_to((0.0, 0.0, 1.0), out.shape))


def test_a_nan_scale_is_a_diagnostic_at_its_place(tmp_path):
    f = tmp_path / "nan.tg"
    f.write_text("let h = perlin(position * 4)\noutput n: vec3 = bump(h, scale: exp(1000) - exp(1000))\n")
    result = subprocess.run([sys.executable, "-m", "texgraph", "compile", str(f)], capture_output=True, text=True)
    assert result.returncode == 1, result.stderr
    assert f"{f}:2:33: error: the scale of 'bump' is NaN" in result.stderr
    assert "Traceback" not in result.stderr
    with pytest.raises(CompileError, match="infinite"):
        compile_text("output n: vec3 = bump(uv.x, exp(1000))", "inf.tg")


# ---------------------------------------------------------------- normal maps
def test_normal_from_map_worked_by_hand(gl_context):
    pts = [(1.0, 0.5, 0.5),    # +x
           (0.75, 0.5, 0.5),   # non-unit (½, 0, 0): normalised to +x
           (0.5, 0.5, 0.5),    # the zero vector: the unperturbed +z, exactly
           (0.5, 1.0, 0.5),    # +y (green up, OpenGL)
           (0.5, 0.5, 1.0),    # +z
           (0.0, 0.0, 0.0)]    # black: (−1, −1, −1)/√3 (a direction like any other)
    r = 1 / math.sqrt(3)
    want = [(1, 0, 0), (1, 0, 0), (0, 0, 1), (0, 1, 0), (0, 0, 1), (-r, -r, -r)]
    for convention, flip in (("opengl", 1), ("directx", -1)):
        s = sample(f"normal_from_map(q, convention: {convention})", pts, out_type="vec3")
        w = np.array(want) * (1, flip, 1)
        w[2] = (0, 0, 1)  # a zero texel is unperturbed whatever the convention
        np.testing.assert_allclose(s.f64, w, rtol=0, atol=1e-15)
        np.testing.assert_allclose(s.f32, w, rtol=0, atol=BOUND)
        np.testing.assert_allclose(s.gl, s.f32, rtol=0, atol=2 * BOUND)
        assert s.f32[2].tobytes() == s.gl[2].tobytes() == np.float32([0, 0, 1]).tobytes()


def test_an_object_space_zero_texel_is_the_objects_own_normal(gl_context):
    s = sample("normal_from_map(q, space: object)", [(0.5, 0.5, 0.5), (0.5, 0.5, 0.0)], out_type="vec3")
    np.testing.assert_array_equal(s.f32, [(0, 0, 1), (0, 0, -1)])  # a bake's normal is +z
    np.testing.assert_array_equal(s.gl, s.f32)


def test_blend_normals_worked_by_hand(gl_context):
    s2 = 1 / math.sqrt(2)
    # q picks the case; base and detail are built from it so every backend runs the blend.
    cases = {  # (base, detail): (rnm, whiteout)
        ((s2, 0, s2), (s2, 0, s2)): ((1, 0, 0), np.array((2 * s2, 0, 0.5)) / math.sqrt(2.25)),
        ((0.6, 0, 0.8), (0, 0, 1)): ((0.6, 0, 0.8), (0.6, 0, 0.8)),  # a flat detail: the base
        ((0, 0, 1), (0, 0.6, 0.8)): ((0, 0.6, 0.8), (0, 0.6, 0.8)),  # a flat base: the detail
        ((0, 0, 3), (0, 1.2, 1.6)): ((0, 0.6, 0.8), (0, 0.6, 0.8)),  # non-unit inputs: normalised
        ((0.6, 0, 0.8), (0, 0, 0)): ((0.6, 0, 0.8), (0.6, 0, 0.8)),  # a zero detail counts as flat
        ((0, 0, -1), (0.6, 0, 0.8)): ((0.6, 0, -0.8), (0.6, 0, -0.8)),  # a base straight down: finite
    }
    pts = [(float(i), 0.0, 0.0) for i in range(len(cases))]

    def pick(which: int) -> str:
        chain = "(0, 0, 1)"
        for i, pair in reversed(list(enumerate(cases))):
            chain = f"if q.x < {i + 0.5} then {tuple(float(c) for c in pair[which])} else {chain}"
        return f"({chain})"

    for mode, k in (("rnm", 0), ("whiteout", 1)):
        s = sample(f"blend_normals({pick(0)}, {pick(1)}, mode: {mode})", pts, out_type="vec3")
        want = np.array([v[k] for v in cases.values()], dtype=np.float64)
        np.testing.assert_allclose(s.f64, want, rtol=0, atol=1e-15)
        np.testing.assert_allclose(s.f32, want, rtol=0, atol=BOUND)
        np.testing.assert_allclose(s.gl, s.f32, rtol=0, atol=2 * BOUND)


# ---------------------------------------------------------------- scenes
BASE = ("camera c = perspective(eye: (0.3, 1.4, 2.6), target: (0, 0.2, 0))\n"
        "light l = directional(direction: (-0.5, -1, -0.6), intensity: 2)\n"
        "let h = 0.5 + 0.5 * sin(uv.x * 60) * sin(uv.y * 30)\n")
SHAPES = {"plane": "plane(size: (3, 3), material: m)", "sphere": "sphere(radius: 0.7, material: m, translate: (0, 0.3, 0))",
          "cylinder": "cylinder(radius: 0.5, height: 1.2, material: m, rotate: (0, 30, 0))"}


def scene_color(material: str, shape: str, backend: str = "cpu", precision: str = "f32", size=(48, 36)):
    graph = compile_text(BASE + f"material m = surface({material})\nobject o = {SHAPES[shape]}\n",
                         str(ROOT / "examples" / "scene.tg")).graph
    w, h = size
    extra = scene_render.mesh_records(graph, w, h, "cpu")
    if backend == "gl":
        return gl.render(graph, w, h, extra=extra)["color"]
    return interp.evaluate(graph, w, h, precision=precision, extra=extra)["color"]


@pytest.mark.parametrize("shape", sorted(SHAPES))
def test_the_two_forms_agree_on_orthogonal_parametrisations(shape):
    # Planes, spheres and cylinders have orthogonal uv: Blinn's form with the tangent frame and the
    # surface gradient (in tangent space, and in world space with no frame at all) give one image.
    ref = scene_color("normal: bump(h, 0.01)", shape, precision="f64")
    flat = scene_color("", shape, precision="f64")
    assert np.abs(ref - flat).max() > 0.02  # the bumps show
    for material in ("normal: bump(h, 0.01, form: blinn)",
                     "normal: bump(h, 0.01, space: world), normal_space: world",
                     "normal: bump(h, 0.01, form: blinn, space: world), normal_space: world"):
        np.testing.assert_allclose(scene_color(material, shape, precision="f64"), ref, rtol=0, atol=1e-6,
                                   err_msg=material)


@pytest.mark.parametrize("backend", ["cpu", "gl"])
def test_an_unbumped_material_shades_exactly_as_one_without_a_normal(backend, gl_context):
    flat = scene_color("albedo: #a08060", "sphere", backend)
    for material in ("albedo: #a08060, normal: bump(floor(uv.x * 3), 0.2)",
                     "albedo: #a08060, normal: bump(floor(uv.x * 3), 0.2, space: world), normal_space: world",
                     "albedo: #a08060, normal: normal_from_map((0.5, 0.5, 0.5) + 0 * uv.x)",
                     "albedo: #a08060, normal: normal_from_map((0.5, 0.5, 0.5) + 0 * uv.xxx, space: object), "
                     "normal_space: object"):
        assert scene_color(material, "sphere", backend).tobytes() == flat.tobytes(), material


def test_an_object_space_map_is_carried_by_the_objects_transform():
    # A constant +y object-space normal on a sphere rotated −90° about z faces world +x at every
    # pixel: lit from l ∝ (0.5, 1, 0.6), a Lambert surface shows one colour, albedo·E·(n·l)/π.
    graph = compile_text(BASE + "material m = surface(normal: (0, 1, 0), normal_space: object, albedo: #ffffff, "
                         "specular: 0)\nobject o = sphere(radius: 0.7, material: m, rotate: (0, 0, -90))\n",
                         "o.tg").graph
    img = interp.evaluate(graph, 32, 24, precision="f64")["color"]
    hit = img[..., 0] > 0
    l = np.array([0.5, 1, 0.6]) / np.linalg.norm([0.5, 1, 0.6])
    assert hit.sum() > 50
    np.testing.assert_allclose(img[hit], 2 * l[0] / math.pi, rtol=1e-12)


@pytest.mark.parametrize("shape", ["plane", "sphere", "cylinder"])
def test_relief_scenes_cross_check(shape, gl_context):
    for material in ("normal: bump(h, 0.01)", "normal: bump(h, 0.01, form: blinn)",
                     "normal: bump(h, 0.01, space: world), normal_space: world",
                     "normal: blend_normals(bump(h, 0.01), normal_from_map((0.6, 0.5 + 0.1 * sin(uv.y * 40), 0.9)))"):
        graph = compile_text(BASE + f"material m = surface({material})\nobject o = {SHAPES[shape]}\n", "x.tg").graph
        report = crosscheck(graph, 40, 30)
        assert report.passed, (material, [o.to_json() for o in report.outputs])


def test_a_bumped_mesh_cross_checks_with_its_own_tangents(gl_context):
    src = (BASE + "material m = surface(normal: bump(h, 0.01))\n"
           'object o = mesh("models/torus.obj", material: m)\n')
    graph = compile_text(src, str(ROOT / "examples" / "mesh.tg")).graph
    assert "mesh_tangent" in graph.used_inputs()
    assert crosscheck(graph, 40, 30).passed


# ---------------------------------------------------------------- economy and --explain
def names(src: str) -> list[str]:
    return [e.line() for e in effects.analyse(compile_text(BASE + src, "e.tg").graph)]


def test_no_normal_or_a_default_one_builds_no_tangent_frame():
    for material in ("", "normal: (0, 0, 1)", "normal: normalize((0, 0, 2))", "normal: bump(0.5, 0.1)"):
        lines = names(f"material m = surface({material})\nobject o = sphere(material: m)\n")
        assert not any("tangent frame" in x or "derivatives" in x or "bump" in x for x in lines), (material, lines)


def test_explain_names_the_bump_and_what_it_needs():
    lines = names("material m = surface(normal: bump(h, 0.01))\nobject o = sphere(material: m)\n")
    assert "bump mapping 'bump': needed by 'bump' at e.tg:4:30" in lines, lines
    assert "tangent frame: declared at e.tg:4:30" in lines  # the frame the bump asked for
    assert any(x.startswith("derivatives") and x.endswith("at e.tg:4:30") for x in lines), lines
    # The surface gradient in world space needs no tangent frame.
    world = names("material m = surface(normal: bump(h, 0.01, space: world), normal_space: world)\n"
                  "object o = sphere(material: m)\n")
    assert any("bump mapping" in x for x in world) and not any("tangent frame" in x for x in world), world
    assert any("world-space normal of material m" in x for x in world)
    maps = names("material m = surface(normal: normal_from_map((0.6, 0.5, 0.9) + 0 * uv.xxx))\nobject o = sphere(material: m)\n")
    assert any(x.startswith("normal map 'normal_from_map'") for x in maps), maps


def test_a_normal_in_another_space_than_the_material_takes_is_a_diagnostic():
    with pytest.raises(CompileError) as e:
        compile_text(BASE + "material m = surface(normal: bump(h, 0.01, space: world))\nobject o = sphere(material: m)\n",
                     "s.tg")
    d = e.value.diagnostics[0]
    assert "'bump' gives a world-space normal here, but material 'm' takes its normal in tangent space" in d.message
    assert (d.span.line, d.span.col) == (4, 30) and "normal_space: world" in d.hint
    with pytest.raises(CompileError, match="normal_space' of surface\\(\\) is one of tangent, object, world; got screen"):
        compile_text(BASE + "material m = surface(normal_space: screen)\nobject o = sphere(material: m)\n", "s.tg")
