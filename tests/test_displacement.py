"""Displacement (docs/relief.md, "Displacement"): worked values (a plane lifted exactly by s·h, a
sphere's radius grown by s·h), silhouettes that change, normals from the moved surface, crack-free
tessellation, adaptive refinement that follows the screen, CPU and GL vertex positions within the
derived bound, zero-area triangles that stay finite, effect economy, and each bad input as a
diagnostic at its line and column."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from texgraph.backends import interp
from texgraph.diagnostics import CompileError
from texgraph.passes import effects
from texgraph.pipeline import compile_text
from texgraph.scene import displace, heights, meshgl, render
from texgraph.scene.mesh import constants, parse_obj

ROOT = Path(__file__).resolve().parents[1]

HEAD = """camera main = perspective(eye: (0, 1.5, 4), target: (0, 0, 0), fov: 40)
light sun = directional(direction: (-1, -1, -1))
material m = surface(albedo: #c08040)
"""


def scene(text: str):
    return compile_text(HEAD + text, str(ROOT / "examples" / "scene.tg")).graph


def diagnostics(text: str) -> list:
    with pytest.raises(CompileError) as e:
        scene(text)
    return e.value.diagnostics


def at(diags, message: str, line: int, col: int) -> bool:
    """Whether a diagnostic containing ``message`` is at ``line``:``col`` (lines of the text after HEAD)."""
    return any(message in d.message and d.span and (d.span.line, d.span.col) == (line + 3, col) for d in diags)


def displaced(graph, name: str, width: int = 32, height: int = 24, backend: str = "cpu"):
    o = next(o for o in graph.scene.objects if o.name == name)
    stage = meshgl.displace_vertices if backend == "gl" else heights.cpu_vertex_stage
    return o, displace.displaced_mesh(graph.scene, o, width, height, backend, stage)


# ------------------------------------------------------------------------------ worked values
def test_plane_lifted_by_exactly_scale_times_height():
    g = scene("object p = plane(size: (2, 2), material: m, displacement: 0.75, displacement_scale: 0.4, tessellation: 3)\n")
    _, mesh = displaced(g, "p")
    assert mesh.count == 2 * 3 * 3 and mesh.dropped == 0
    np.testing.assert_array_equal(mesh.positions[..., 1], np.float64(np.float32(0.75)) * 0.4)
    np.testing.assert_allclose(np.abs(mesh.positions[..., [0, 2]]).max(), 1.0)  # x, z untouched
    np.testing.assert_array_equal(mesh.normals, np.broadcast_to([0.0, 1.0, 0.0], mesh.normals.shape))


def test_sphere_by_a_constant_grows_its_radius():
    g = scene("object s = sphere(radius: 0.5, material: m, displacement: 1, displacement_scale: 0.25, tessellation: 6)\n")
    _, mesh = displaced(g, "s")
    r = np.linalg.norm(mesh.positions, axis=2)
    np.testing.assert_allclose(r, 0.75, rtol=1e-14)
    # The pole rows' zero-area triangles (two corners at the pole) stay zero-area and are dropped.
    assert mesh.dropped == 2 * 2 * 6
    # Normals from the moved surface: radial to within the grid's faceting (cells of 30°).
    cos = np.einsum("tij,tij->ti", mesh.normals, mesh.positions / r[..., None])
    assert cos.min() > np.cos(np.radians(16))
    assert np.isfinite(mesh.normals).all()


def test_silhouettes_change():
    flat = scene("object s = sphere(radius: 0.8, material: m)\n")
    bumpy = scene("object s = sphere(radius: 0.8, material: m, displacement: 0.5 + 0.5 * sin(uv.x * 60), "
                  "displacement_scale: 0.15, tessellation: 16)\n")
    lifted = scene("object s = sphere(radius: 0.8, material: m, displacement: 1, displacement_scale: 0.15, "
                   "tessellation: 16)\n")
    w, h = 40, 30
    cover = {}
    for name, g in (("flat", flat), ("bumpy", bumpy), ("lifted", lifted)):
        extra = render.mesh_records(g, w, h, "cpu")
        hit = interp.evaluate(g, w, h, extra=extra)["color"].sum(axis=2) > 0
        cover[name] = hit.sum()
    assert cover["lifted"] > cover["flat"] * 1.2  # radius 0.95 against 0.8: about 1.4× the area
    assert cover["flat"] < cover["bumpy"] < cover["lifted"]


def test_normals_recomputed_from_the_moved_surface():
    # A ramp h = x on a plane lifted along +y: the surface y = s·(x + 1)/... tilts, so its normal
    # is (−s, 1, 0)/√(1 + s²) in the interior, whatever the base normal said.
    g = scene("object p = plane(size: (2, 2), material: m, displacement: position.x, displacement_scale: 0.5, "
              "tessellation: 4)\n")
    _, mesh = displaced(g, "p")
    expected = np.array([-0.5, 1.0, 0.0]) / np.sqrt(1.25)
    np.testing.assert_allclose(mesh.normals.reshape(-1, 3), np.broadcast_to(expected, (mesh.count * 3, 3)), atol=1e-7)


def test_uniform_mesh_tessellation_has_no_cracks():
    quad = parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n")
    soup = displace.mesh_soup(quad, 5)
    assert soup.count == 2 * 25
    # Every point on the shared diagonal is the same float64 number in both triangles' grids.
    p = soup.p.reshape(-1, 3)
    on_diag = p[np.abs(p[:, 0] - p[:, 1]) < 1e-12]
    assert len(np.unique(on_diag, axis=0)) == 6
    # Barycentric grid interpolation of uvs: uv = xy on this quad.
    np.testing.assert_allclose(soup.uv.reshape(-1, 2), p[:, :2], atol=1e-15)


def test_adaptive_refines_where_the_camera_sees():
    g = scene("object p = plane(size: (8, 8), material: m, displacement: 0, tessellation: 2, edge_pixels: 4)\n")
    o = g.scene.objects[0]
    small, levels_small = displace.tessellated(o, o.displacement, g.scene.camera, 24)
    large, levels_large = displace.tessellated(o, o.displacement, g.scene.camera, 96)
    assert 0 < levels_small <= levels_large and small.count < large.count
    lengths = displace.edge_pixels(large, o.matrix, g.scene.camera, 96)
    if levels_large < displace.ADAPTIVE_LEVELS:
        assert lengths.max() <= 4.0
    # More triangles near the camera (+z side of the plane) than far (−z).
    centre_z = large.p[:, :, 2].mean(axis=1)
    assert (centre_z > 0).sum() > 2 * (centre_z < 0).sum()
    # Crack-free: every edge of the refined soup is shared by exactly two triangles (interior) or
    # lies on the plane's border.
    edges = {}
    for t in large.p:
        for k in range(3):
            a, b = tuple(t[k]), tuple(t[(k + 1) % 3])
            key = (min(a, b), max(a, b))
            edges[key] = edges.get(key, 0) + 1
    border = [k for k, c in edges.items() if c == 1]
    assert all(max(abs(a[0]), abs(a[2]), abs(b[0]), abs(b[2])) >= 4.0 - 1e-12 and
               (abs(a[0]) == abs(b[0]) == 4.0 or abs(a[2]) == abs(b[2]) == 4.0) for a, b in border)
    assert all(c <= 2 for c in edges.values())


def _edge_uses(points: np.ndarray) -> np.ndarray:
    """How many triangles use each edge of a soup's ``(T, 3, 3)`` points, edges named by their ends
    (−0 is 0); the pole rows' triangles with two corners at the pole are left out."""
    _, ids = np.unique(points.reshape(-1, 3) + 0.0, axis=0, return_inverse=True)
    tri = ids.reshape(-1, 3)
    tri = tri[(tri[:, 0] != tri[:, 1]) & (tri[:, 1] != tri[:, 2]) & (tri[:, 2] != tri[:, 0])]
    edges = np.sort(np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]]), axis=1)
    return np.unique(edges, axis=0, return_counts=True)[1]


@pytest.mark.parametrize("shape", ["sphere(radius: 0.6", "cylinder(radius: 0.5, height: 1.2"])
def test_refinement_puts_its_midpoints_on_the_curved_surface(shape):
    # Split at the chord's midpoint, a sphere refined from a coarse cut kept that cut's polyhedron,
    # whose creases showed as dark notches along the coarse grid (scene_displaced's ball): every
    # midpoint is put onto the surface, its normal the surface's, and the soup stays closed.
    g = scene(f"object o = {shape}, material: m, displacement: 0, tessellation: 3, edge_pixels: 2)\n")
    o = g.scene.objects[0]
    soup, levels = displace.tessellated(o, o.displacement, g.scene.camera, 96)
    assert levels > 0
    p, n = soup.p.reshape(-1, 3), soup.n.reshape(-1, 3)
    if shape.startswith("sphere"):
        np.testing.assert_allclose(np.linalg.norm(p, axis=-1), 0.6, rtol=1e-12)
        np.testing.assert_allclose(n, p / 0.6, atol=1e-12)
    else:
        side = np.abs(n[:, 1]) < 0.5
        np.testing.assert_allclose(np.hypot(p[side, 0], p[side, 2]), 0.5, rtol=1e-12)
        np.testing.assert_allclose(n[side], p[side] * [1, 0, 1] / 0.5, atol=1e-12)
        np.testing.assert_array_equal(np.abs(p[~side, 1]), 0.6)  # the caps stay flat
        assert (np.hypot(p[~side, 0], p[~side, 2]) <= 0.5 * (1 + 1e-12)).all()
    assert (_edge_uses(soup.p) == 2).all()  # closed: no crack where neighbours split an edge


def test_a_seam_vertex_written_twice_shares_its_normal():
    # torus.obj writes its seams' vertices twice, once rounded otherwise (1.35 0 0 and
    # 1.35 -8.573e-17 0): counted apart, each side's normal was summed over its own faces alone,
    # up to 39° apart, a hard seam across the ring.
    g = scene('object r = mesh("models/torus.obj", material: m, displacement: 0.5 + 0.5 * sin(uv.x * tau * 24), '
              "displacement_scale: 0.06, tessellation: 2)\n")
    _, mesh = displaced(g, "r")
    p, n = mesh.positions.reshape(-1, 3), mesh.normals.reshape(-1, 3)
    _, group = np.unique(np.round(p / 1e-6) + 0.0, axis=0, return_inverse=True)
    group = group.reshape(-1)
    first = np.zeros((group.max() + 1, 3))
    first[group] = n
    assert len(np.unique(group)) < len(np.unique(p, axis=0))  # there are seams: points written twice
    np.testing.assert_allclose(n, first[group], atol=1e-6)


def test_degenerate_triangles_stay_finite():
    # A mesh with a zero-area sliver is dropped by the loader; a sphere's pole rows are zero-area
    # before moving and get area when the height differs across the pole (uv.x varies there).
    g = scene("object s = sphere(radius: 1, material: m, displacement: uv.x, displacement_scale: 0.2, tessellation: 4)\n")
    _, mesh = displaced(g, "s")
    c = constants(mesh)
    for a in (mesh.positions, mesh.normals, c.face_normal, c.grad_u, c.grad_v):
        assert np.isfinite(a).all()
    # A height that collapses the sphere to a point: every triangle zero-area, all dropped, no NaN.
    g = scene("object s = sphere(radius: 1, material: m, displacement: -1, tessellation: 3)\n")
    _, mesh = displaced(g, "s")
    assert mesh.count == 0
    extra = render.mesh_records(g, 16, 12, "cpu")
    assert np.isfinite(interp.evaluate(g, 16, 12, extra=extra)["color"]).all()
    # A non-finite height moves nothing.
    soup = displace.primitive_soup("sphere", (1.0,), 3)
    v = displace.vertices(soup, np.eye(4))
    h = np.full(len(v.position), np.nan)
    h[::2] = np.inf
    mesh = displace.displaced(soup, v, h, 0.5)
    np.testing.assert_allclose(np.linalg.norm(mesh.positions, axis=2), 1.0, rtol=1e-14)


# ------------------------------------------------------------------------------ CPU and GL
@pytest.fixture(scope="module")
def gl():
    from texgraph.backends import gl as glb

    try:
        glb.context()
    except Exception as e:  # pragma: no cover - a machine without GL
        import os
        if os.environ.get("CI"):
            raise
        pytest.skip(f"no GL context: {e}")
    from texgraph.scene import meshgl
    return meshgl


@pytest.mark.parametrize("height", ["0.5 + 0.5 * sin(uv.x * 40) * cos(uv.y * 17)",
                                    "fbm(position * 3, octaves: 3)", "world_position.y * 2 + normal.x"])
def test_cpu_and_gl_vertex_positions_agree_within_the_bound(gl, height):
    g = scene(f"object s = sphere(radius: 0.7, material: m, translate: (0.3, 0.1, 0), rotate: (20, 30, 0), "
              f"displacement: {height}, displacement_scale: 0.3, tessellation: 10)\n")
    o = g.scene.objects[0]
    soup, _ = displace.tessellated(o, o.displacement, g.scene.camera, 24)
    v = displace.vertices(soup, o.matrix)
    hgraph = g.scene.heights[o.index]
    p_cpu, h_cpu = heights.cpu_positions(hgraph, v, 0.3)
    p_gl, h_gl = gl.displace_vertices(hgraph, v, 0.3)
    assert np.abs(h_gl - h_cpu).max() < 2e-5  # the height's own backend difference, small
    bound = displace.position_bound(v, h_cpu, h_gl, 0.3)
    assert (np.abs(p_gl - p_cpu) <= bound).all(), np.abs(p_gl - p_cpu).max()


def test_gl_mesh_pass_draws_the_gl_displaced_mesh(gl):
    g = scene("object s = sphere(radius: 0.7, material: m, displacement: 0.5 + 0.5 * sin(uv.x * 30), "
              "displacement_scale: 0.2, tessellation: 8)\n")
    _, cpu = displaced(g, "s", backend="cpu")
    _, glm = displaced(g, "s", backend="gl")
    assert cpu.count == glm.count
    np.testing.assert_allclose(glm.positions, cpu.positions, atol=1e-6)
    w, h = 32, 24
    a = render.mesh_records(g, w, h, "cpu")
    b = render.mesh_records(g, w, h, "gl")
    same = (a["mesh_hit"][:, 3] == b["mesh_hit"][:, 3]).mean()
    assert same > 0.97  # coverage differs only along edges


def test_example_cross_checks(gl):
    from texgraph.crosscheck import crosscheck
    from texgraph.pipeline import compile_file

    g = compile_file(ROOT / "examples" / "scene_displaced.tg").graph
    report = crosscheck(g, 40, 30)
    assert all(o.passed for o in report.outputs)
    assert [v.name for v in report.vertices] == ["ring", "ball"] and report.passed
    assert [v["name"] for v in report.to_json()["vertices"]] == ["ring", "ball"]


VERTEX_SCENE = ("object s = sphere(radius: 0.7, material: m, translate: (0.3, 0.1, 0), rotate: (20, 30, 0), "
                "displacement: {}, displacement_scale: 0.3, tessellation: 10)\n"
                "object p = plane(size: (2, 2), material: m, translate: (0, -0.8, 0))\n")


@pytest.mark.parametrize("height", ["0.5 + 0.5 * sin(uv.x * 40) * cos(uv.y * 17)", "fbm(position * 3, octaves: 3)",
                                    "world_position.y * 2 + normal.x", "0.75"])
def test_crosscheck_compares_the_displaced_vertex_positions(gl, height):
    from texgraph.crosscheck import crosscheck, vertex_reports

    g = scene(VERTEX_SCENE.format(height))
    (v,) = vertex_reports(g, 24)
    assert v.name == "s" and v.passed, v.to_json()
    # the error model's bound of p + (s·h)·n: the height's own (sin's error on GL is the larger
    # part) carried by s, and a few float32 ulp of |p| for the sum
    assert 0 < v.tolerance < (1e-6 if height == "0.75" else 1e-3)
    o = g.scene.objects[0]
    count = len(displace.vertices(displace.tessellated(o, o.displacement, g.scene.camera, 24)[0], o.matrix).position)
    assert v.ratio.shape == (count,)  # one entry per vertex
    report = crosscheck(g, 32, 24)
    assert report.passed and report.vertices[0].to_json() == v.to_json()


@pytest.mark.parametrize("plant", ["(tg_scale * h * 1.0001) * tg_a_normal", "(tg_scale * h) * tg_a_normal + 1e-6"])
def test_a_planted_error_in_the_gl_vertex_stage_fails_the_crosscheck(gl, plant, monkeypatch):
    from texgraph.crosscheck import _text_report, crosscheck

    monkeypatch.setattr(meshgl, "DISPLACE_MAIN", meshgl.DISPLACE_MAIN.replace("(tg_scale * h) * tg_a_normal", plant))
    g = scene(VERTEX_SCENE.format("world_position.y * 2 + normal.x"))
    report = crosscheck(g, 32, 24)
    assert all(o.passed for o in report.outputs)  # both shade the CPU mesh pass's records
    assert not report.vertices[0].passed and not report.passed
    assert not report.to_json()["pass"] and not report.to_json()["vertices"][0]["pass"]
    assert "  FAIL vertices of s: " in _text_report(report)


# ------------------------------------------------------------------------------ economy
def test_no_displacement_no_effect_and_explain_names_it():
    plain = compile_text(HEAD + "object s = sphere(material: m)\n", str(ROOT / "examples" / "scene.tg")).graph
    assert not plain.scene.heights
    assert not any("displacement" in e.name for e in effects.analyse(plain))
    g = scene("object s = sphere(material: m, displacement: uv.y, tessellation: 4)\n")
    lines = [e.line() for e in effects.analyse(g)]
    assert any("displacement of sphere s (tessellation 4; vertex stage on GL): needed by 'displacement'" in x
               and ":4:46" in x for x in lines), lines


# ------------------------------------------------------------------------------ bad input
def col(line: str, what: str) -> int:
    return line.index(what) + 1


def test_nan_scale():
    line = "object s = sphere(material: m, displacement: 1, displacement_scale: exp(1000) - exp(1000))\n"
    d = diagnostics(line)
    assert at(d, "the displacement scale must be a finite number, not nan", 1, col(line, "exp")), \
        [(x.message, x.span) for x in d]


def test_mesh_without_uvs_when_the_height_reads_uv(tmp_path):
    obj = tmp_path / "tri.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    line = 'object t = mesh("tri.obj", material: m, displacement: uv.x * 2)\n'
    with pytest.raises(CompileError) as e:
        compile_text(HEAD + line, str(tmp_path / "scene.tg"))
    assert at(e.value.diagnostics, "the displacement reads uv, but the mesh 'tri.obj' has no texture coordinates",
              1, col(line, "uv.x")), [(x.message, x.span) for x in e.value.diagnostics]
    # Reading position instead is fine.
    compile_text(HEAD + 'object t = mesh("tri.obj", material: m, displacement: position.x)\n', str(tmp_path / "s.tg"))


@pytest.mark.parametrize("value", ["0", "65", "2.5", "-3"])
def test_tessellation_out_of_range(value):
    d = diagnostics(f"object s = sphere(material: m, displacement: 1, tessellation: {value})\n")
    assert at(d, "the tessellation is a whole number of segments per edge from 1 to 64", 1, 63), \
        [(x.message, x.span) for x in d]


def test_other_mistakes():
    assert at(diagnostics("object s = sphere(material: m, displacement: 1, edge_pixels: 0)\n"),
              "'edge_pixels' is a length on screen of at least 0.5 pixel", 1, 62)
    assert at(diagnostics("object s = sphere(material: m, tessellation: 4)\n"),
              "'tessellation' does nothing without 'displacement'", 1, 46)
    assert at(diagnostics("object p = plane(material: m, displacement: 1)\n"),
              "an infinite plane cannot be displaced", 1, 45)
    assert at(diagnostics("object s = sphere(material: m, displacement: dot(view, normal))\n"),
              "a displacement is evaluated at the vertices, where there is no 'view'", 1, 46)



def test_too_many_triangles(tmp_path):
    # 250 triangles cut 64 × 64 each: over the limit, at the tessellation.
    rows = ["v 0 0 0"] + [f"v {np.cos(a):.6f} {np.sin(a):.6f} 0" for a in np.linspace(0, 6.2, 251)]
    rows += [f"f 1 {i + 2} {i + 3}" for i in range(250)]
    (tmp_path / "fan.obj").write_text("\n".join(rows) + "\n")
    line = 'object f = mesh("fan.obj", material: m, displacement: position.x, tessellation: 64)\n'
    with pytest.raises(CompileError) as e:
        compile_text(HEAD + line, str(tmp_path / "scene.tg"))
    assert at(e.value.diagnostics, "tessellation 64 makes 1024000 triangles, more than the 1000000", 1,
              col(line, "64)")), [(x.message, x.span) for x in e.value.diagnostics]


def test_vertex_stage_validates(tmp_path):
    import shutil
    import subprocess

    from texgraph.scene import meshgl

    validator = shutil.which("glslangValidator")
    assert validator, "glslangValidator is needed (Debian: glslang-tools)"
    g = scene("object s = sphere(material: m, displacement: fbm(world_position * 2, octaves: 2) + uv.x, tessellation: 4)\n")
    shader = tmp_path / "displace.vert"
    shader.write_text(meshgl.displace_shader(g.scene.heights[0]))
    result = subprocess.run([validator, str(shader)], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
