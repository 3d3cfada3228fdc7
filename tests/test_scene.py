"""Scenes: declarations and their diagnostics, ray casting worked by hand, ray differentials, the
hard cases on both backends, and the effect-economy rules (docs/scenes.md)."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from texgraph.backends import gl, interp
from texgraph.backends.glsl import generate
from texgraph.crosscheck import crosscheck
from texgraph.diagnostics import CompileError
from texgraph.passes import domains, effects
from texgraph.lang.parse import parse_text
from texgraph.lang.resolve import resolve
from texgraph.pipeline import compile_text, optimise

ROOT = Path(__file__).resolve().parents[1]
SKY = ROOT / "examples" / "textures" / "sky_latlong.exr"
CHECKER = ROOT / "examples" / "textures" / "checker.png"

HEAD_ON = """
camera main = orthographic(eye: (0, 0, 5), target: (0, 0, 0), height: 4)
material m = surface(albedo: #ffffff, specular: 0)
object ball = sphere(radius: 1, material: m)
output depth: float = 5 - world_position.z
output n: vec3 = normal
output coords: vec2 = uv
"""


def scene(text: str, tmp_path: Path | None = None) -> object:
    name = str((tmp_path or ROOT / "examples") / "scene.tg")
    return compile_text(text, name).graph


def diagnostics(text: str) -> list:
    with pytest.raises(CompileError) as e:
        scene(text)
    return e.value.diagnostics


def both(graph, w: int = 32, h: int = 32) -> tuple[dict, dict]:
    return interp.evaluate(graph, w, h), gl.render(graph, w, h)


# ------------------------------------------------------------------------------ worked by hand
def test_orthographic_sphere_head_on_by_hand():
    out = interp.evaluate(scene(HEAD_ON), 8, 8, precision="f64")
    # Pixel (4, 3) (row 3 from the top) is the screen point (4.5/8, 4.5/8): the ray through
    # x = y = (2·4.5/8 − 1)·2 = 0.25 meets the unit sphere at z = √(1 − 2·0.25²).
    x = y = (2 * 4.5 / 8 - 1) * 2
    z = math.sqrt(1 - x * x - y * y)
    assert out["depth"][3, 4, 0] == pytest.approx(5 - z, abs=1e-12)
    np.testing.assert_allclose(out["n"][3, 4], (x, y, z), atol=1e-12)
    u = 0.5 + math.atan2(x, z) / (2 * math.pi)
    v = 0.5 + math.atan2(y, math.hypot(x, z)) / math.pi
    np.testing.assert_allclose(out["coords"][3, 4], (u, v), atol=1e-12)
    # A corner pixel misses: every output is 0 there (and the colour is the background).
    assert out["depth"][0, 0, 0] == 0 and np.all(out["n"][0, 0] == 0)


def test_perspective_rays_match_the_camera_module():
    from texgraph.scene.camera import Camera, rays

    cam = Camera("perspective", (1, 2, 5), (0, 0.5, 0), (0, 1, 0), fov=50)
    src = ("camera c = perspective(eye: (1, 2, 5), target: (0, 0.5, 0), fov: 50)\n"
           "material m = surface()\nobject floor = plane(material: m)\n"
           "output p: vec3 = world_position\n")
    out = interp.evaluate(scene(src), 16, 12, precision="f64")["p"].reshape(-1, 3)
    from texgraph.scene.camera import screen_uv

    o, d = rays(cam, screen_uv(16, 12), 16 / 12)
    t = -o[:, 1] / d[:, 1]
    expect = o + d * t[:, None]
    hit = t > 0
    np.testing.assert_allclose(out[hit], expect[hit], rtol=1e-9, atol=1e-9)


def test_ray_differentials_match_finite_differences():
    """dx(uv) on a plane seen in perspective is the change of uv to the next pixel (to first order)."""
    src = ("camera c = perspective(eye: (0, 1, 3), target: (0, 0, -2), fov: 50)\n"
           "material m = surface()\nobject floor = plane(material: m)\n"
           "output coords: vec2 = uv\noutput along: vec2 = dx(uv)\noutput up: vec2 = dy(uv)\n")
    out = interp.evaluate(scene(src), 128, 128, precision="f64")
    uv, ddx, ddy = out["coords"], out["along"], out["up"]
    # Central differences err by O(h²) of the perspective's curvature: 1e-3 relative this far
    # below the horizon.
    central_x = (uv[80:127, 2:] - uv[80:127, :-2]) / 2
    central_y = (uv[79:126, 1:-1] - uv[81:128, 1:-1]) / 2  # y grows upward: the row above
    np.testing.assert_allclose(ddx[80:127, 1:-1], central_x, rtol=1e-3, atol=1e-12)
    np.testing.assert_allclose(ddy[80:127, 1:-1], central_y, rtol=1e-3, atol=1e-12)


# ------------------------------------------------------------------------------ diagnostics
@pytest.mark.parametrize("text, message, line_col", [
    ("camera c = perspective(eye: (0, 0, 1), target: (0, 0, 1))\nmaterial m = surface()\n"
     "object o = sphere(material: m)\n", "eye and target are the same point", (1, 12)),
    ("camera c = perspective(eye: (0, 5, 0), target: (0, 0, 0), up: (0, 1, 0))\nmaterial m = surface()\n"
     "object o = sphere(material: m)\n", "parallel to its view direction", (1, 12)),
    ("camera c = perspective(eye: (0, 0, 4))\nmaterial m = surface()\nobject o = sphere(radius: 0, material: m)\n",
     "a sphere must have a positive size", (3, 27)),
    ("camera c = perspective(eye: (0, 0, 4))\nmaterial m = surface(albedo: (1, 0))\nobject o = sphere(material: m)\n",
     "the material channel 'albedo' is color", (2, 30)),
    ("camera c = perspective(eye: (0, 0, 4))\nmaterial m = surface()\nobject o = sphere(material: n)\n",
     "unknown material 'n'", (3, 29)),
    ("camera c = perspective(eye: (0, 0, 4))\nmaterial m = surface()\nobject o = sphere(material: m, scale: 0)\n",
     "scale cannot be zero", (3, 39)),
    ("camera c = perspective(eye: (0, 0, 4))\nmaterial m = surface()\nobject o = torus(material: m)\n",
     "unknown object 'torus'", (3, 12)),
    ("material m = surface()\nobject o = sphere(material: m)\n", "the scene has no camera", (1, 1)),
    ("camera c = perspective(eye: (0, 0, 4))\nmaterial m = surface(shine: 1)\nobject o = sphere(material: m)\n",
     "surface() has no argument 'shine'", (2, 22)),
    ("camera c = perspective(eye: (0, 0, 4))\nenvironment e = latlong(nothing)\nmaterial m = surface()\n"
     "object o = sphere(material: m)\n", "unknown texture 'nothing'", (2, 25)),
    ("camera c = perspective(eye: (0, 0, 4))\nmaterial m = surface()\nobject o = sphere(material: m)\n"
     "output x: float = m\n", "'m' is a scene material, not a value", (4, 19)),
])
def test_bad_scenes_are_diagnosed_at_their_place(text, message, line_col):
    diags = diagnostics(text)
    assert any(message in d.message and (d.span.line, d.span.col) == line_col for d in diags), \
        [(d.message, d.span and (d.span.line, d.span.col)) for d in diags]


def test_scene_words_stay_usable_as_names():
    src = ("param light: float = 0.5\nlet object = light * 2\noutput material: float = object\n")
    out = interp.evaluate(compile_text(src).graph, 2, 2)
    assert out["material"][0, 0, 0] == 1.0


# ------------------------------------------------------------------------------ hard cases
def _finite(images: dict) -> None:
    for name, img in images.items():
        assert np.isfinite(img).all(), name


@pytest.mark.parametrize("camera", [
    "perspective(eye: (0, 0.0001, 4), target: (0, 0.0001, 0))",  # grazing: the eye on the floor's plane
    "perspective(eye: (0, 3, 0.0001), target: (0, 0, 0), up: (0, 0, -1))",  # straight down on the pole
    "orthographic(eye: (0, 0.5, 6), target: (0, 0.5, 0), height: 3)",
    "perspective(eye: (0, 0.5, -4), target: (0, 0.5, 0))",  # behind: the seam of every longitude faces the eye
])
def test_hard_views_are_finite_and_agree(gl_context, camera, tmp_path):
    src = (f'texture sky: 2d = "{SKY}"\ntexture checks: 2d = "{CHECKER}"\n'
           f"camera c = {camera}\n"
           "light sun = directional(direction: (-1, -1, -1), intensity: 2)\n"
           "light lamp = point(position: (0, 2, 0), intensity: 4)\n"
           "environment e = latlong(sky)\n"
           "material globe = surface(albedo: sample(checks, spherical(position) * (8, 4)).rrr, roughness: 0.3)\n"
           "material floor_m = surface(albedo: sample(checks, uv, mip: linear, aniso: 8).rrr, metallic: 0.5)\n"
           "material post_m = surface(albedo: sample(checks, uv).rrr, normal: normalize((0.2, 0, 1)))\n"
           "object ball = sphere(radius: 0.5, material: globe, translate: (0, 0.5, 0))\n"
           "object floor = plane(material: floor_m)\n"
           "object post = cylinder(radius: 0.2, height: 1, material: post_m, translate: (1, 0.5, 0))\n"
           "object crate = box(size: (0.4, 0.4, 0.4), material: post_m, translate: (-1, 0.2, 0), rotate: (0, 45, 0))\n")
    graph = scene(src, tmp_path)
    cpu, gpu = both(graph)
    _finite(cpu)
    _finite(gpu)
    report = crosscheck(graph, 32, 32)
    assert report.passed, [o.to_json() for o in report.outputs]


def test_the_longitude_seam_keeps_its_mip_level():
    """Seen from behind, a globe's u jumps from 1 to 0 down the middle; the footprint there is the
    analytic derivative, so the seam's pixels are filtered like their neighbours, not at the
    coarsest level (which would be the checker's mean, 0.5)."""
    src = (f'texture checks: 2d = "{CHECKER}" (colorspace: "sRGB Encoded Rec.709 (sRGB)")\n'
           "camera c = orthographic(eye: (0, 0, -4), target: (0, 0, 0), height: 2.2)\n"
           "material m = surface()\nobject ball = sphere(radius: 1, material: m)\n"
           "output footprint: vec2 = abs(dx(spherical(position)))\n")
    fp = interp.evaluate(scene(src), 64, 64)["footprint"]
    middle = fp[20:44, 31:33, 0]
    beside = fp[20:44, 28:30, 0]
    assert np.all(middle < 0.05)
    np.testing.assert_allclose(middle[:, 0], beside[:, 1], rtol=0.2)


def test_a_miss_everywhere_shows_the_background(gl_context):
    src = ("camera c = perspective(eye: (0, 0, 4), target: (0, 0, 5))\n"
           "environment e = uniform(#336699)\nmaterial m = surface()\nobject o = sphere(material: m)\n")
    cpu, gpu = both(scene(src), 8, 8)
    from texgraph.io.color import decode_hex

    np.testing.assert_allclose(cpu["color"], np.broadcast_to(decode_hex("#336699"), (8, 8, 3)), rtol=1e-6)
    np.testing.assert_allclose(gpu["color"], cpu["color"], rtol=1e-6)


# ------------------------------------------------------------------------------ effect economy
BASE = ("camera c = perspective(eye: (0, 1, 4))\n"
        "light sun = directional(direction: (0, -1, -1))\n")


def names(graph) -> list[str]:
    return [e.name for e in effects.analyse(graph)]


def test_no_reflective_material_means_no_environment_lookup(tmp_path):
    dull = scene(f'texture sky: 2d = "{SKY}"\n' + BASE + "environment e = latlong(sky)\n"
                 "material m = surface(specular: 0, metallic: 0)\nobject o = sphere(material: m)\n", tmp_path)
    assert "environment reflection" not in names(dull)
    assert "tg_reflection" not in generate(dull).code
    shiny = scene(f'texture sky: 2d = "{SKY}"\n' + BASE + "environment e = latlong(sky)\n"
                  "material m = surface(metallic: 1)\nobject o = sphere(material: m)\n", tmp_path)
    assert "environment reflection" in names(shiny)


def test_a_uniform_environment_reads_no_texture():
    g = scene(BASE + "environment e = uniform(#808080)\nmaterial m = surface(metallic: 1)\n"
              "object o = sphere(material: m)\n")
    assert "sampler" not in generate(g).code


def test_no_normal_map_means_no_tangent_frame():
    plain = scene(BASE + "material m = surface(albedo: #808080)\nobject o = sphere(material: m)\n")
    assert "tangent frame" not in names(plain)
    assert not any(n.op == "input" and n.attr("name").endswith(("_dx", "_dy")) for n in plain.nodes)
    bumped = scene(BASE + "material m = surface(normal: normalize((0.3, 0, 1)))\nobject o = sphere(material: m)\n")
    assert "tangent frame" in names(bumped)


def test_no_minification_means_no_mip_chain():
    g = scene(f'texture checks: 2d = "{CHECKER}"\n' + BASE +
              "material m = surface(albedo: sample(checks, uv, mip: none).rrr)\nobject o = sphere(material: m)\n")
    assert not any("mip chain" in n for n in names(g))
    assert effects.textures_with_mips(g) == set()
    g2 = scene(f'texture checks: 2d = "{CHECKER}"\n' + BASE +
               "material m = surface(albedo: sample(checks, uv).rrr)\nobject o = sphere(material: m)\n")
    assert effects.textures_with_mips(g2) == {"checks"}


def test_a_texture_without_mip_mapped_lookups_gets_no_chain_on_either_backend(gl_context, tmp_path):
    import shutil

    shutil.copy(CHECKER, tmp_path / "fresh.png")  # a file no other test loaded: its own cache entry
    g = scene('texture checks: 2d = "fresh.png"\n' + BASE +
              "material m = surface(albedo: sample(checks, uv * 4, mip: none).rrr)\nobject o = sphere(material: m)\n",
              tmp_path)
    tex = g.textures["checks"].texture
    report = crosscheck(g, 16, 16)  # both backends and the tolerance analysis
    assert report.passed, [o.to_json() for o in report.outputs]
    assert not tex.pyramid_built
    assert tex.level_count == 7  # still known: the manifest reports it


def test_each_light_and_object_costs_only_itself():
    one = scene(BASE + "material m = surface()\nobject o = sphere(material: m)\n")
    assert names(one) == ["sphere o", "directional light sun"]
    assert "point light" not in " ".join(names(one))
    two = scene(BASE + "light bulb = point(position: (1, 1, 1))\nmaterial m = surface()\n"
                "object o = sphere(material: m)\n")
    assert "point light bulb" in names(two)


def test_an_unused_projection_is_not_emitted():
    src = BASE + "material m = surface(albedo: #808080)\nobject o = cylinder(material: m)\n"
    unused = scene(src)
    assert "projection 'cylindrical'" not in names(unused)  # the cylinder's uv: nothing reads it
    assert "tg_atan2" not in generate(unused).code
    used = scene(BASE + "material m = surface(albedo: (uv.x, uv.y, 0))\nobject o = cylinder(material: m)\n")
    assert "projection 'cylindrical'" in names(used) and "tg_atan2" in generate(used).code


# ------------------------------------------------------------------------------ meshes
MESH_SCENE = ("camera c = perspective(eye: (2, 2, 3))\nmaterial m = surface(albedo: {albedo})\n"
              'object o = mesh("{file}", material: m)\n')


def test_a_missing_or_malformed_mesh_is_diagnosed_at_the_call(tmp_path):
    diags = diagnostics_in(tmp_path, MESH_SCENE.format(albedo="#808080", file="nowhere.obj"))
    assert any("cannot use mesh 'nowhere.obj'" in d.message and (d.span.line, d.span.col) == (3, 17)
               for d in diags), [d.message for d in diags]
    (tmp_path / "bad.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 zero\nf 1 2 3\n")
    diags = diagnostics_in(tmp_path, MESH_SCENE.format(albedo="#808080", file="bad.obj"))
    assert any("bad.obj:3:" in d.message and (d.span.line, d.span.col) == (3, 17) for d in diags), \
        [d.message for d in diags]


def test_a_mesh_without_uvs_cannot_feed_a_uv_mapping(tmp_path):
    (tmp_path / "tri.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    diags = diagnostics_in(tmp_path, MESH_SCENE.format(albedo="(uv.x, uv.y, 0)", file="tri.obj"))
    assert any("has no texture coordinates" in d.message for d in diags), [d.message for d in diags]
    bumped = MESH_SCENE.format(albedo="#808080", file="tri.obj").replace(
        "surface(albedo: #808080)", "surface(normal: normalize((0.2, 0, 1)))")
    assert any("has a normal map" in d.message for d in diagnostics_in(tmp_path, bumped))
    by_position = scene(MESH_SCENE.format(albedo="position", file="tri.obj"), tmp_path)
    assert by_position.scene.meshes


def test_mesh_scenes_agree_with_gl_rasterising(gl_context):
    """The GL mesh pass (rasterised) and the CPU one (ray-cast) give the scene the same image,
    apart from pixels on a triangle's edge."""
    from texgraph.scene import render as scene_render

    graph = scene((ROOT / "examples" / "scene_crate.tg").read_text())
    w, h = 96, 72
    cpu = interp.evaluate(graph, w, h, extra=scene_render.mesh_records(graph, w, h, "cpu"))["color"]
    gpu = gl.render(graph, w, h, extra=scene_render.mesh_records(graph, w, h, "gl"))["color"]
    differs = np.abs(cpu - gpu).max(axis=-1) > 1e-3
    assert differs.mean() < 0.01, differs.mean()
    with scene_render.mesh_inputs(graph, w, h, "gl") as textures:  # the pass's textures, in place
        assert not any(isinstance(v, np.ndarray) for v in textures.values())
        assert np.array_equal(gl.render(graph, w, h, extra=textures)["color"], gpu)


def diagnostics_in(folder: Path, text: str) -> list:
    with pytest.raises(CompileError) as e:
        scene(text, folder)
    return e.value.diagnostics


def test_compile_explain_lists_effects_on_stderr(tmp_path):
    from click.testing import CliRunner

    from texgraph.cli import cli

    path = tmp_path / "s.tg"
    path.write_text(BASE + "light bulb = point(position: (1, 1, 1))\n"
                    "material m = surface(normal: normalize((0.2, 0, 1)))\nobject o = sphere(material: m)\n")
    result = CliRunner().invoke(cli, ["compile", str(path), "--explain"])
    assert result.exit_code == 0, result.stderr
    assert result.stdout.startswith("// Generated by texgraph")
    for line in ("sphere o: declared at", "directional light sun: declared at", "point light bulb: declared at",
                 "tangent frame: declared at", "derivatives (seeds uv_dx, uv_dy)", "GLSL helper 'normalize'"):
        assert line in result.stderr, result.stderr
    assert "effects included" not in result.stdout


def test_render_writes_a_scene_through_the_view_transform(tmp_path):
    from click.testing import CliRunner

    from texgraph.cli import cli
    from texgraph.io import color

    path = tmp_path / "s.tg"
    path.write_text("camera c = orthographic(eye: (0, 0, 3), height: 1)\n"
                    "environment e = uniform(#000000)\nmaterial m = surface(albedo: #000000, specular: 0, "
                    "emission: (0.18, 0.18, 0.18))\nobject o = sphere(radius: 3, material: m)\n")
    runner = CliRunner()
    for ext in ("png", "exr"):
        result = runner.invoke(cli, ["render", str(path), "-o", str(tmp_path / f"s.{ext}"), "--size", "4x4"])
        assert result.exit_code == 0, result.stderr
    import OpenImageIO as oiio

    png = oiio.ImageBuf(str(tmp_path / "s.png")).get_pixels(oiio.FLOAT)
    exr = oiio.ImageBuf(str(tmp_path / "s.exr")).get_pixels(oiio.FLOAT)
    np.testing.assert_allclose(exr, 0.18, rtol=1e-6)  # scene-linear, as computed
    shown = color.display_view(np.array([0.18, 0.18, 0.18]))
    np.testing.assert_allclose(png, np.broadcast_to(shown, png.shape), atol=0.6 / 255)
    bad = runner.invoke(cli, ["render", str(path), "-o", str(tmp_path / "t.png"), "--view", "Nope"])
    assert bad.exit_code == 1 and "unknown view 'Nope'" in bad.stderr


def test_the_language_server_knows_the_constructors():
    from texgraph.lsp.analysis import Document
    from texgraph.lsp.completion import complete

    text = "camera c = perspective(eye: (0, 0, 3))\nmaterial m = surface(rou"
    doc = Document(text, str(ROOT / "examples" / "x.tg"))
    labels = [c.label for c in complete(doc, 2, 25)]
    assert labels[:7] == ["albedo", "metallic", "roughness", "specular", "normal", "emission", "opacity"]
    sphere = doc.callee("sphere")
    assert sphere.detail.startswith("sphere(radius: float = 1, material: material") and "object" in sphere.detail


def test_each_material_is_evaluated_on_its_own_pixels_only(monkeypatch):
    """The interpreter evaluates what only one material needs on the pixels of the objects that
    wear it, and the image is bit for bit the one of evaluating everything everywhere."""
    graph = scene((ROOT / "examples" / "scene_filters.tg").read_text())
    masked = interp.evaluate(graph, 48, 36)["color"]
    sizes = []
    real = interp.eval_node

    def spy(ev, g, node, args):
        if node.op == "sample":
            sizes.append(np.shape(args[0])[0])
        return real(ev, g, node, args)

    monkeypatch.setattr(interp, "eval_node", spy)
    interp.evaluate(graph, 48, 36)
    assert len(sizes) == 4 and sum(sizes) < 48 * 36  # four strips, each sampled on its own pixels
    monkeypatch.setattr(interp, "plan", lambda g, roots: domains.Plan(*domains.schedule(g, roots)))  # no regions
    everywhere = interp.evaluate(graph, 48, 36)["color"]
    assert np.array_equal(masked, everywhere)


def test_a_scene_without_light_warns_but_compiles():
    g = scene("camera c = perspective(eye: (0, 0, 3))\nmaterial m = surface(emission: #ff8000)\n"
              "object o = sphere(material: m)\n")
    (w,) = g.warnings
    assert w.severity == "warning" and "no light and no environment" in w.message and w.span.line == 1
    lit = scene(BASE + "material m = surface()\nobject o = sphere(material: m)\n")
    assert not lit.warnings


def test_a_normal_mapped_mesh_takes_its_tangents_from_the_mesh_pass(gl_context):
    from texgraph.scene import render as scene_render

    src = ('texture bumps: 2d = "textures/normal.png" (data)\n'
           "camera c = perspective(eye: (1.5, 1.2, 2.5))\nlight l = directional(direction: (-1, -1, -0.5))\n"
           "material m = surface(normal: normal_from_map(sample(bumps, uv * 2).rgb))\n"
           'object a = mesh("models/sphere.obj", material: m)\n'
           "object b = sphere(radius: 0.5, material: m, translate: (1, 0, -0.5))\n")
    graph = scene(src)
    assert "mesh_tangent" in graph.used_inputs()  # the mesh's own, interpolated per vertex
    assert any(n.op == "dx" or (n.op == "input" and n.attr("name") == "uv_dx") for n in graph.nodes)  # the primitive's
    report = crosscheck(graph, 48, 48)
    assert report.passed, [o.to_json() for o in report.outputs]
    w = h = 48
    cpu = interp.evaluate(graph, w, h, extra=scene_render.mesh_records(graph, w, h, "cpu"))["color"]
    gpu = gl.render(graph, w, h, extra=scene_render.mesh_records(graph, w, h, "gl"))["color"]
    assert (np.abs(cpu - gpu).max(axis=-1) > 1e-3).mean() < 0.01


@pytest.mark.parametrize("material, light, gone", [
    # gloss = 1 − roughness scales the environment reflection: roughness 1 everywhere, none
    ("surface(albedo: #a0a0a0, metallic: 1, roughness: 1)", "", "environment reflection"),
    # a light of intensity 0, or a black one, adds nothing
    ("surface(albedo: #a0a0a0, roughness: 0.5)", "light off = point(position: (1, 2, 1), intensity: 0)\n",
     "point light off"),
    ("surface(albedo: #a0a0a0, roughness: 0.5)", "light off = directional(direction: (0, -1, 0), color: #000000)\n",
     "directional light off"),
])
def test_an_effect_scaled_to_nothing_is_not_built(material, light, gone):
    src = ('texture sky: 2d = "textures/sky_latlong.exr"\ncamera c = perspective(eye: (0, 1, 3))\n'
           "light l = directional(direction: (-1, -1, -1))\n" + light +
           f"environment env = latlong(sky)\nmaterial m = {material}\nobject o = sphere(material: m)\n")
    name = str(ROOT / "examples" / "scene.tg")
    pruned = compile_text(src, name).graph
    forced = optimise(resolve(parse_text(src, name)), force_effects=True).graph
    assert gone not in [e.name for e in effects.analyse(pruned)]
    assert gone in [e.name for e in effects.analyse(forced)]  # the same scene, every effect built
    a, b = interp.evaluate(pruned, 24, 16)["color"], interp.evaluate(forced, 24, 16)["color"]
    assert np.array_equal(a, b)  # what it would add is exactly 0

