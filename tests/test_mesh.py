"""Triangle meshes: the OBJ loader (good files give the expected arrays, each malformed case its
line), per-triangle constants, tangents, and the CPU ray caster on hits worked by hand and against
an uncull'd brute-force Möller–Trumbore."""
from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import numpy as np
import pytest

from texgraph.scene import mesh as meshes
from texgraph.scene.camera import Camera, rays, screen_uv
from texgraph.scene.mesh import MeshError, constants, load_obj, parse_obj, tangents
from texgraph.scene.meshcast import PlacedMesh, cast, keys, margin_pixels

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "examples" / "models"
EXAMPLES = ("crate", "sphere", "torus", "column")

QUAD = """# a unit quad in z = 0
mtllib scene.mtl
o quad
g group
s off
usemtl stone
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
vt 0 0
vt 1 0
vt 1 1
vt 0 1
vn 0 0 2
f 1/1/1 2/2/1 3/3/1 4/4/1
l 1 2
p 3
"""


def test_quad_is_fanned_with_uvs_and_normals():
    m = parse_obj(QUAD)
    assert m.count == 2 and m.has_uv and m.has_normals and m.dropped == 0
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    np.testing.assert_array_equal(m.positions, p[[[0, 1, 2], [0, 2, 3]]])
    np.testing.assert_array_equal(m.uvs, p[[[0, 1, 2], [0, 2, 3]]][:, :, :2])
    np.testing.assert_array_equal(m.normals, np.broadcast_to([0.0, 0.0, 1.0], (2, 3, 3)))  # normalised
    assert m.positions.dtype == np.float64 and m.uvs.dtype == np.float64
    lo, hi = m.bounds()
    np.testing.assert_array_equal(lo, [0, 0, 0])
    np.testing.assert_array_equal(hi, [1, 1, 0])


def test_polygon_fan_and_negative_indices():
    pentagon = "\n".join(f"v {np.cos(a):.6f} {np.sin(a):.6f} 0" for a in np.linspace(0, 2 * np.pi, 6)[:5])
    pos = parse_obj(pentagon + "\nf 1 2 3 4 5\n")
    neg = parse_obj(pentagon + "\nf -5 -4 -3 -2 -1\n")
    assert pos.count == 3
    np.testing.assert_array_equal(pos.positions, neg.positions)
    v = pos.positions
    for k in range(3):  # fanned from the first corner: (0, 1, 2), (0, 2, 3), (0, 3, 4)
        np.testing.assert_array_equal(v[k, 0], v[0, 0])
        np.testing.assert_array_equal(v[k, 2], v[k + 1, 1] if k < 2 else v[k, 2])
    # Negative indices count from the end of what is defined so far, not of the file.
    m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\nv 5 5 5\nf -4 -3 -1\n")
    np.testing.assert_array_equal(m.positions[1], [[0, 0, 0], [1, 0, 0], [5, 5, 5]])


def test_missing_uvs_and_normals():
    bare = parse_obj("v 0 0 0\nv 2 0 0\nv 0 2 0\nf 1 2 3\n")
    assert not bare.has_uv and bare.uvs is None and not bare.has_normals
    np.testing.assert_array_equal(bare.normals, np.broadcast_to([0.0, 0.0, 1.0], (1, 3, 3)))  # face normal
    normal_only = parse_obj("v 0 0 0\nv 2 0 0\nv 0 2 0\nvn 1 0 0\nvn 0 1 0\nvn 0 0 1\nf 1//1 2//2 3//3\n")
    assert not normal_only.has_uv and normal_only.has_normals
    np.testing.assert_array_equal(normal_only.normals[0], np.eye(3))
    uv_only = parse_obj("v 0 0 0\nv 2 0 0\nv 0 2 0\nvt 0 0\nvt 1 0\nvt 0.5\nf 1/1 2/2 3/3\n")
    assert uv_only.has_uv and not uv_only.has_normals
    np.testing.assert_array_equal(uv_only.uvs[0], [[0, 0], [1, 0], [0.5, 0]])  # a missing v is 0
    # Vertex colours and w components are read past; comments are stripped.
    m = parse_obj("v 0 0 0 1 0 0  # red\nv 1 0 0 0 1 0\nv 0 1 0 1.0\nf 1 2 3 # one\n")
    np.testing.assert_array_equal(m.positions[0], [[0, 0, 0], [1, 0, 0], [0, 1, 0]])


def test_degenerate_triangles_are_dropped_and_counted():
    m = parse_obj("v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 1 0\nf 1 2 3\nf 1 1 4\nf 1 2 4\n")
    assert m.count == 1 and m.dropped == 2
    np.testing.assert_array_equal(m.positions[0], [[0, 0, 0], [1, 0, 0], [0, 1, 0]])


TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\n"
BAD = [
    ("v 0 0 0\nv 1 x 0\n", 2, "malformed number 'x'"),
    ("v 0 0\n", 1, "'v' needs 3 to 7 numbers, got 2"),
    ("v 0 0 nan\n", 1, "non-finite number 'nan'"),
    (TRI + "vt 0 1e999\n", 4, "non-finite number '1e999'"),
    (TRI + "vn 0 0\n", 4, "'vn' needs 3 numbers, got 2"),
    (TRI + "f 1 2 4\n", 4, "vertex index 4 is out of range (3 defined so far)"),
    (TRI + "f 1 2 -4\n", 4, "vertex index -4 is out of range"),
    (TRI + "f 0 1 2\n", 4, "vertex index 0 (OBJ indices start at 1)"),
    (TRI + "f 1 2\n", 4, "a face needs at least 3 vertices, got 2"),
    (TRI + "f 1/1 2/1 3/1\n", 4, "texture coordinate index 1 is out of range (0 defined so far)"),
    (TRI + "vn 0 0 1\nf 1//1 2//2 3//1\n", 5, "normal index 2 is out of range"),
    (TRI + "f 1/a 2 3\n", 4, "malformed texture coordinate index 'a'"),
    (TRI + "f 1/1/1/1 2 3\n", 4, "malformed face vertex '1/1/1/1'"),
    (TRI + "f /1 2 3\n", 4, "malformed face vertex '/1'"),
    (TRI + "f 1.5 2 3\n", 4, "malformed vertex index '1.5'"),
    (TRI + "vt 0 0\nf 1/1 2/1 3/1\n\nf 1 2 3\n", 7, "some faces have texture coordinates (vt) and this one"),
    (TRI + "o only_vertices\n", None, "the file has no faces"),
    ("", None, "the file has no faces"),
    (TRI + "f 1 1 2\n", None, "every face has zero area (1 degenerate triangles)"),
]


@pytest.mark.parametrize("text, line, message", BAD, ids=[m for _, _, m in BAD])
def test_malformed_obj_gives_its_line(text, line, message):
    with pytest.raises(MeshError) as e:
        parse_obj(text)
    assert message in str(e.value)
    assert e.value.line == line


def test_size_cap(monkeypatch):
    monkeypatch.setattr(meshes, "MAX_TRIANGLES", 2)
    with pytest.raises(MeshError) as e:
        parse_obj(TRI + "v 1 1 0\nf 1 2 3\nf 1 2 3 4\n")  # the quad makes triangles 2 and 3
    assert e.value.line == 6 and "more than 2 triangles" in str(e.value)
    path = ROOT / "examples" / "models" / "crate.obj"
    monkeypatch.setenv("TEXGRAPH_MAX_INPUT_BYTES", "100")  # the input limit, checked before reading
    with pytest.raises(MeshError) as e:
        load_obj(str(path))
    assert e.value.line is None and "over the limit of 100 bytes" in str(e.value)
    monkeypatch.delenv("TEXGRAPH_MAX_INPUT_BYTES")
    monkeypatch.setattr(meshes, "MAX_VERTICES", 3)
    with pytest.raises(MeshError) as e:
        parse_obj(TRI + "v 1 1 0\n")
    assert e.value.line == 4 and "more than 3 vertices" in str(e.value)


def test_missing_file_and_cache(tmp_path):
    with pytest.raises(MeshError) as e:
        load_obj(str(tmp_path / "nope.obj"))
    assert e.value.line is None and "the file does not exist" in str(e.value)
    with pytest.raises(MeshError) as e:
        load_obj(str(tmp_path))  # a directory
    assert e.value.line is None and "it is a directory, not a regular file" in str(e.value)
    path = tmp_path / "t.obj"
    path.write_text(TRI + "f 1 2 3\n")
    first = load_obj(str(path))
    assert load_obj(str(path)) is first
    path.write_text(TRI + "v 1 1 0\nf 1 2 3 4\n")
    os.utime(path, ns=(first_mtime := path.stat().st_mtime_ns, first_mtime + 10**9))
    assert load_obj(str(path)).count == 2


def _make_meshes():
    spec = importlib.util.spec_from_file_location("make_meshes", ROOT / "tools" / "make_meshes.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_examples_are_regenerated_byte_for_byte(tmp_path):
    tool = _make_meshes()
    assert tool.main(["make_meshes.py", str(tmp_path)]) == 0
    for name in tool.MESHES:
        assert (tmp_path / name).read_bytes() == (MODELS / name).read_bytes(), name


@pytest.mark.parametrize("name", EXAMPLES)
def test_examples_load(name):
    m = load_obj(str(MODELS / f"{name}.obj"))
    c = constants(m)
    assert m.has_uv and m.has_normals and m.dropped == 0 and m.count >= 12
    assert (MODELS / f"{name}.obj").stat().st_size < 24_000
    # Outward-facing windings: each face normal agrees with its vertex normals.
    assert np.einsum("tij,tj->ti", m.normals, c.face_normal).min() > 0.9


def test_constants_uv_gradients():
    """grad u, grad v lie in the plane and reproduce the uv differences along both edges."""
    m = load_obj(str(MODELS / "torus.obj"))
    c = constants(m)
    d1, d2 = m.uvs[:, 1] - m.uvs[:, 0], m.uvs[:, 2] - m.uvs[:, 0]
    for g, k in ((c.grad_u, 0), (c.grad_v, 1)):
        np.testing.assert_allclose(np.einsum("ij,ij->i", g, c.e1), d1[:, k], atol=1e-14)
        np.testing.assert_allclose(np.einsum("ij,ij->i", g, c.e2), d2[:, k], atol=1e-14)
        np.testing.assert_allclose(np.einsum("ij,ij->i", g, c.face_normal), 0, atol=1e-14)
    flat = parse_obj(TRI + "vt 0.5 0.5\nvt 1 1\nf 1/1 2/1 3/1\nf 1/1 2/2 3/2\n")
    np.testing.assert_array_equal(constants(flat).grad_u, 0)  # coincident, then collinear uvs
    np.testing.assert_array_equal(constants(parse_obj(TRI + "f 1 2 3\n")).grad_v, 0)


# ---------------------------------------------------------------------------------------------
# Tangents


@pytest.mark.parametrize("name", EXAMPLES)
def test_tangents_orthonormal(name):
    m = load_obj(str(MODELS / f"{name}.obj"))
    t = tangents(m)
    assert t.shape == (m.count, 3, 4) and np.isfinite(t).all()
    np.testing.assert_allclose(np.linalg.norm(t[..., :3], axis=-1), 1, atol=1e-12)
    np.testing.assert_allclose(np.einsum("tij,tij->ti", t[..., :3], m.normals), 0, atol=1e-12)
    assert set(np.unique(t[..., 3])) <= {-1.0, 1.0}


def test_tangents_follow_u_on_the_crate():
    """On each crate face, the tangent is ∂P/∂u and w·(n × t) is ∂P/∂v (both unit: the uvs are
    the face's full square)."""
    m = load_obj(str(MODELS / "crate.obj"))
    t = tangents(m)
    c = constants(m)
    for k in range(m.count):
        np.testing.assert_allclose(t[k, :, :3], np.broadcast_to(c.grad_u[k], (3, 3)), atol=1e-12)
        bitangent = t[k, :, 3:] * np.cross(m.normals[k], t[k, :, :3])
        np.testing.assert_allclose(bitangent, np.broadcast_to(c.grad_v[k], (3, 3)), atol=1e-12)


def test_tangents_average_over_shared_vertices():
    """A quad folded along its diagonal, with one normal n = (0, -1, 1)/√2 for every corner.
    ∂P/∂u is (1, 0, 0) on the flat triangle and (1, 0, -1) on the folded one; the two corners on
    the fold sum them to (2, 0, -1), and each sum is projected off n (Gram-Schmidt)."""
    m = parse_obj("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 1\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                  "vn 0 -1 1\nf 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n")
    t = tangents(m)
    shared = np.array([2, -0.5, -0.5]) / np.sqrt(4.5)
    for k, j in ((0, 0), (0, 2), (1, 0), (1, 1)):  # vertices 1 and 3, on the fold
        np.testing.assert_allclose(t[k, j, :3], shared, atol=1e-12)
    np.testing.assert_allclose(t[0, 1, :3], [1, 0, 0], atol=1e-12)  # vertex 2: the flat one's alone
    np.testing.assert_allclose(t[1, 2, :3], np.array([1, -0.5, -0.5]) / np.sqrt(1.5), atol=1e-12)
    np.testing.assert_array_equal(t[..., 3], 1)  # ∂P/∂v points along n × t on both


@pytest.mark.parametrize("uvs", ["vt 0.5 0.5\nf 1/1 2/1 3/1\n", "vt 0 0\nvt 1 1\nvt 2 2\nf 1/1 2/2 3/3\n",
                                 "f 1 2 3\n"], ids=["coincident", "collinear", "none"])
def test_tangents_finite_on_degenerate_uvs(uvs):
    for normal in ("0 0 1", "0 0 -1", "1 0 0"):
        m = parse_obj("v 0 0 0\nv 1 0 0\nv 0 1 0\n" + uvs.replace("f 1", f"vn {normal}\nf 1").replace(
            "f 1/1 2/1 3/1", "f 1/1/1 2/1/1 3/1/1").replace("f 1/1 2/2 3/3", "f 1/1/1 2/2/1 3/3/1").replace(
            "f 1 2 3", "f 1//1 2//1 3//1"))
        t = tangents(m)
        assert np.isfinite(t).all()
        np.testing.assert_allclose(np.linalg.norm(t[..., :3], axis=-1), 1, atol=1e-12)
        np.testing.assert_allclose(np.einsum("tij,tij->ti", t[..., :3], m.normals), 0, atol=1e-12)
        np.testing.assert_array_equal(t[..., 3], 1)


# ---------------------------------------------------------------------------------------------
# The CPU ray caster


def _placed(text: str, matrix=None, index: int = 0) -> PlacedMesh:
    return PlacedMesh(parse_obj(text), np.eye(4) if matrix is None else np.asarray(matrix, float), index)


TRIANGLE = TRI + "vt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"


def test_single_triangle_by_hand():
    m = np.diag([2.0, 2.0, 2.0, 1.0])
    m[:3, 3] = (0, 0, -3)  # object (x, y, 0) is world (2x, 2y, -3)
    o = np.array([[0.5, 0.5, 1.0], [3.0, 3.0, 1.0], [0.5, 0.5, -4.0], [0.5, 0.5, -3.0 + 5e-5]])
    d = np.array([[0, 0, -1.0], [0, 0, -1.0], [0, 0, -1.0], [0, 0, -1.0]])
    g = cast([_placed(TRIANGLE, m, 7)], o, d)
    assert set(g) == set(keys()) | {"mesh_margin"}
    assert all(a.dtype == np.float32 and a.shape == (4, c) for a, c in zip(g.values(), [*keys().values(), 2]))
    # Ray 0 hits at world distance 4, object point (0.25, 0.25, 0), uv = (x, y).
    np.testing.assert_array_equal(g["mesh_hit"][0], [4, 7, 0, 1])
    np.testing.assert_array_equal(g["mesh_position"][0], [0.5, 0.5, -3])
    np.testing.assert_array_equal(g["mesh_object_position"][0], [0.25, 0.25, 0])
    np.testing.assert_array_equal(g["mesh_normal"][0], [0, 0, 1])
    np.testing.assert_array_equal(g["mesh_face_normal"][0], [0, 0, 1])
    np.testing.assert_array_equal(g["mesh_uv"][0], [0.25, 0.25])
    np.testing.assert_array_equal(g["mesh_grad_u"][0], [1, 0, 0])  # object space: u = x
    np.testing.assert_array_equal(g["mesh_grad_v"][0], [0, 1, 0])
    # Its margin: the nearest edge line, 2·0.25 = 0.5 world units away (x = 0 and y = 0), at t = 4.
    np.testing.assert_allclose(g["mesh_margin"][0], [0.5, 4], rtol=1e-7)
    # Ray 1 misses beside the triangle, ray 2 starts behind it, ray 3 is within T_MIN of it.
    for i in (1, 2, 3):
        np.testing.assert_array_equal(g["mesh_hit"][i], [0, -1, -1, 0])
        for name in keys():
            if name != "mesh_hit":
                np.testing.assert_array_equal(g[name][i], 0)
    # Ray 1 passes (3, 3), (3 + 3 - 2)/√2 = 2√2 world units from the hypotenuse x + y = 2.
    np.testing.assert_allclose(g["mesh_margin"][1], [-2 * np.sqrt(2), 4], rtol=1e-7)
    assert g["mesh_margin"][2, 0] == -np.inf  # nothing in front of it at all


def test_cube_along_an_axis():
    """The crate from +z with an orthographic camera: the front face at t = 4.5, uv = (x, y) + ½;
    the margin at (0.3, 0.1) is the distance to the face's diagonal, 0.2/√2."""
    cam = Camera("orthographic", (0, 0, 5), (0, 0, 0), (0, 1, 0), height=2.0)
    W = H = 20  # pixel centres at ±0.05, ±0.15, ... ±0.95
    o, d = rays(cam, screen_uv(W, H), 1.0)
    crate = PlacedMesh(load_obj(str(MODELS / "crate.obj")), np.eye(4), 3)
    g = cast([crate], o, d, tangents=True)
    x, y = o[:, 0], o[:, 1]
    inside = (np.abs(x) < 0.5) & (np.abs(y) < 0.5)
    assert inside.sum() == 100
    np.testing.assert_array_equal(g["mesh_hit"][:, 3] > 0, inside)
    np.testing.assert_allclose(g["mesh_hit"][inside, 0], 4.5, rtol=1e-7)
    np.testing.assert_array_equal(g["mesh_hit"][inside, 1], 3)
    np.testing.assert_array_equal(g["mesh_face_normal"][inside], np.broadcast_to([0, 0, 1], (100, 3)))
    np.testing.assert_array_equal(g["mesh_normal"][inside], np.broadcast_to([0, 0, 1], (100, 3)))
    np.testing.assert_allclose(g["mesh_uv"][inside], np.stack([x, y], 1)[inside] + 0.5, atol=1e-7)
    np.testing.assert_allclose(g["mesh_object_position"][inside, 2], 0.5)
    np.testing.assert_allclose(g["mesh_position"][inside], np.stack([x, y, np.full_like(x, 0.5)], 1)[inside],
                               atol=1e-7)
    np.testing.assert_allclose(g["mesh_tangent"][inside], np.broadcast_to([1, 0, 0, 1], (100, 4)), atol=1e-7)
    i = np.argmin(np.abs(x - 0.35) + np.abs(y - 0.15))  # a pixel centre at (0.35, 0.15)
    np.testing.assert_allclose(g["mesh_margin"][i], [0.2 / np.sqrt(2), 4.5], rtol=1e-6)
    # In pixels (20 pixels per 2 units): 1.41.  Just outside the face, the miss is 0.05 away.
    np.testing.assert_allclose(margin_pixels(g["mesh_margin"][i:i + 1], cam, H), [0.2 / np.sqrt(2) * 10],
                               rtol=1e-6)
    j = np.argmin(np.abs(x - 0.55) + np.abs(y - 0.05))
    np.testing.assert_allclose(g["mesh_margin"][j], [-0.05, 4.5], rtol=1e-5)


def _brute(placed: list[PlacedMesh], o: np.ndarray, d: np.ndarray):
    """The nearest hit over every triangle of every mesh, one triangle at a time (no culling)."""
    best = np.full(len(o), np.inf)
    which = np.full((len(o), 2), -1)
    for pm in placed:
        inv = np.linalg.inv(pm.matrix)
        oo, dd = o @ inv[:3, :3].T + inv[:3, 3], d @ inv[:3, :3].T
        c = constants(pm.mesh)
        for k in range(pm.mesh.count):
            pvec = np.cross(dd, c.e2[k])
            det = pvec @ c.e1[k]
            tvec = oo - c.p0[k]
            u = np.einsum("ij,ij->i", tvec, pvec) / det
            q = np.cross(tvec, c.e1[k])
            v = np.einsum("ij,ij->i", dd, q) / det
            t = q @ c.e2[k] / det
            hit = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-4) & (t < best)
            best[hit] = t[hit]
            which[hit] = (pm.index, k)
    return best, which


def test_culled_search_matches_brute_force():
    """Incoherent rays (random origins and directions, so culling groups are wide) and coherent
    camera rays find the same nearest triangles as the brute force, at the same t."""
    rng = np.random.default_rng(3)
    placed = []
    for i, name in enumerate(("torus", "sphere", "column")):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        m = np.eye(4)
        m[:3, :3] = q @ np.diag(rng.uniform(0.5, 1.5, 3))
        m[:3, 3] = rng.uniform(-1, 1, 3)
        placed.append(PlacedMesh(load_obj(str(MODELS / f"{name}.obj")), m, 10 + i))
    o1 = rng.uniform(-3, 3, (400, 3))
    d1 = rng.normal(size=(400, 3))
    cam = Camera("perspective", (1, 2, 5), (0, 0, 0), (0, 1, 0), fov=50)
    o2, d2 = rays(cam, screen_uv(40, 30), 40 / 30)
    for o, d in ((o1, d1 / np.linalg.norm(d1, axis=1, keepdims=True)), (o2, d2)):
        g = cast(placed, o, d)
        t, which = _brute(placed, o, d)
        hit = which[:, 0] >= 0
        assert hit.sum() > len(o) // 10
        np.testing.assert_array_equal(g["mesh_hit"][:, 1:3], np.where(hit[:, None], which, -1))
        np.testing.assert_allclose(g["mesh_hit"][hit, 0], t[hit], rtol=2**-23)
        assert all(np.isfinite(a).all() for k, a in g.items() if k != "mesh_margin")


def test_margin_is_a_lower_bound_on_the_distance_to_a_visible_edge():
    """Rays moved sideways by less than |margin| keep their hit or miss status (what the margin
    promises), here for an orthographic camera, where it is a world distance across the ray."""
    cam = Camera("orthographic", (2, 1.5, 3), (0, 0, 0), (0, 1, 0), height=3.0)
    o, d = rays(cam, screen_uv(48, 48), 1.0)
    placed = [PlacedMesh(load_obj(str(MODELS / "sphere.obj")), np.eye(4), 0)]
    g = cast(placed, o, d)
    r, u, _ = cam.frame()
    for angle in np.linspace(0, 2 * np.pi, 8, endpoint=False):
        shift = (np.cos(angle) * r + np.sin(angle) * u) * 0.99 * np.minimum(np.abs(g["mesh_margin"][:, :1]), 1.0)
        moved = cast(placed, o + shift, d)
        np.testing.assert_array_equal(moved["mesh_hit"][:, 3], g["mesh_hit"][:, 3])


def test_no_meshes_and_no_rays():
    o, d = np.zeros((3, 3)), np.tile([0.0, 0.0, 1.0], (3, 1))
    g = cast([], o, d, tangents=True)
    np.testing.assert_array_equal(g["mesh_hit"], np.tile([0, -1, -1, 0], (3, 1)))
    assert g["mesh_tangent"].shape == (3, 4) and not g["mesh_tangent"].any()
    assert cast([_placed(TRIANGLE)], np.zeros((0, 3)), np.zeros((0, 3)))["mesh_uv"].shape == (0, 2)


def test_singular_placement_is_refused():
    flat = np.diag([1.0, 0.0, 1.0, 1.0])
    with pytest.raises(ValueError, match="scene object 5 is not an invertible"):
        cast([_placed(TRIANGLE, flat, 5)], np.zeros((1, 3)), np.array([[0.0, 0.0, 1.0]]))


def test_displaced_mesh_constants_and_tangents_are_finite():
    """A displaced mesh (texgraph/scene/displace.py) keeps the Mesh contract: read-only arrays,
    unit normals, finite per-triangle constants and tangents, no zero-area triangle."""
    from texgraph.scene import displace

    base = load_obj(str(MODELS / "sphere.obj"))
    soup = displace.mesh_soup(base, 2)
    v = displace.vertices(soup, np.eye(4))
    h = np.sin(7 * v.position[:, 0].astype(np.float64))
    m = displace.displaced(soup, v, h, 0.1)
    assert m.count + m.dropped == 4 * base.count and m.has_uv
    assert not m.positions.flags.writeable
    np.testing.assert_allclose(np.linalg.norm(m.normals, axis=2), 1.0, rtol=1e-12)
    c = constants(m)
    for a in (c.face_normal, c.grad_u, c.grad_v, tangents(m)):
        assert np.isfinite(a).all()
    assert not meshes._degenerate(m.positions).any()
