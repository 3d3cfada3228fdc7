"""The GL mesh G-buffer (rasterised on llvmpipe) against the CPU ray caster, on the example meshes
under rotated, non-uniformly scaled placements, for perspective and orthographic cameras.

Coverage: every pixel where the two disagree on which triangle (or whether any) is hit must be
flagged by the CPU's edge margin (``|margin_pixels| < FLAG_PIXELS``).

Values, where both hit the same triangle and the pixel is not flagged.  GL evaluates in float32
(unit roundoff u = 2⁻²⁴) what the CPU evaluates in float64, from the same float64 data rounded
once (GL builds the object-space ray from the camera frame carried into object space in float64,
so no large world coordinate is transformed in float32); the CPU's rounding to float32 adds
u·|value|.  In object space let the ray be o + t·d (d = A⁻¹D, not unit), the triangle p0, e1, e2
with unit normal n̂, cos θ = |d·n̂|/|d|, and

    S = |o| + t·|d| + |p0| + |e1| + |e2|     (the lengths every float32 operation rounds)

Each rounding of the ray (frame, normalisation, the inverse transform) and of the triangle
(storage, the cross and dot products of Möller–Trumbore) displaces o, t·d or the plane by a few u
times a term of S; a displacement δ moves the plane hit by at most δ / cos θ.  So the object-space
hit point moves by δX ≤ K·u·S / cos θ with K = 16 (the rounding steps counted generously; about
8 is measured), which gives

    t:                  δt  ≤ δX / |d|
    world position:     K·u·(|O| + t) + δt                  (O + t·D in float32)
    object position:    δX + K·u·S                          (p0 + u·e1 + v·e2 in float32)
    barycentrics:       δb  ≤ δX / h_min                    (h_min: the triangle's least altitude)
    uv, normal, tangent: δb·(|a1 − a0| + |a2 − a0|) + K·u   (interpolation of corner values a;
                        unit vectors are normalised from near-unit sums)
    face normal, grad u, grad v, object and triangle index: equal (per-triangle constants)

each plus u·|value| for the final rounding.  Misses are zero on both sides (the hit record
(0, −1, −1, 0)).
"""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from texgraph.scene import meshgl
from texgraph.scene.camera import Camera, rays, screen_uv
from texgraph.scene.mesh import constants, load_obj, parse_obj, tangents
from texgraph.scene.meshcast import FLAG_PIXELS, PlacedMesh, cast, keys, margin_pixels

U = 2.0**-24
K = 16.0
MODELS = Path(__file__).resolve().parents[1] / "examples" / "models"


def _scene(seed: int) -> list[PlacedMesh]:
    """The four example meshes, each rotated, non-uniformly scaled and moved (seeded)."""
    rng = np.random.default_rng(seed)
    placed = []
    for i, name in enumerate(("torus", "crate", "sphere", "column")):
        q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
        m = np.eye(4)
        m[:3, :3] = q @ np.diag(rng.uniform(0.4, 1.5, 3))
        m[:3, 3] = rng.uniform(-1, 1, 3)
        placed.append(PlacedMesh(load_obj(str(MODELS / f"{name}.obj")), m, 2 * i + 1))
    return placed


CAMERAS = {
    "perspective": (Camera("perspective", (0.7, 2.0, 4.5), (0, 0, 0), (0, 1, 0), fov=45), 96, 72, 1),
    "orthographic": (Camera("orthographic", (4.0, 1.0, -3.0), (0, 0.2, 0), (0, 1, 0), height=4.0), 80, 80, 2),
    "telephoto": (Camera("perspective", (40.0, 25.0, 30.0), (0, 0, 0), (0, 0, 1), fov=5), 64, 96, 3),
}


def _bounds(placed: list[PlacedMesh], o: np.ndarray, d: np.ndarray, g: dict, sel: np.ndarray) -> dict:
    """The per-pixel bound of the module docstring for the pixels ``sel`` (CPU values)."""
    t = g["mesh_hit"][sel, 0].astype(np.float64)
    out = {name: np.zeros(len(sel)) for name in ("t", "mesh_position", "mesh_object_position", "mesh_uv",
                                                 "mesh_normal", "mesh_tangent")}
    for pm in placed:
        rows = np.nonzero(g["mesh_hit"][sel, 1] == pm.index)[0]
        tri = g["mesh_hit"][sel[rows], 2].astype(int)
        c = constants(pm.mesh)
        inv = np.linalg.inv(pm.matrix)
        oo = o[sel[rows]] @ inv[:3, :3].T + inv[:3, 3]
        dd = d[sel[rows]] @ inv[:3, :3].T
        nd = np.linalg.norm(dd, axis=1)
        cos = np.abs(np.einsum("ij,ij->i", dd, c.face_normal[tri])) / nd
        length = lambda a: np.linalg.norm(a, axis=-1)  # noqa: E731
        S = length(oo) + t[rows] * nd + length(c.p0[tri]) + length(c.e1[tri]) + length(c.e2[tri])
        dX = K * U * S / cos
        area = length(np.cross(c.e1, c.e2))
        h_min = area / np.max([length(c.e1), length(c.e2), length(c.e2 - c.e1)], axis=0)
        db = dX / h_min[tri]
        spread = lambda a: length(a[:, 1] - a[:, 0]) + length(a[:, 2] - a[:, 0])  # noqa: E731
        out["t"][rows] = dX / nd
        out["mesh_position"][rows] = K * U * (length(o[sel[rows]]) + t[rows]) + dX / nd
        out["mesh_object_position"][rows] = dX + K * U * S
        out["mesh_uv"][rows] = db * spread(pm.mesh.uvs[tri]) + K * U
        out["mesh_normal"][rows] = db * spread(pm.mesh.normals[tri]) + K * U
        out["mesh_tangent"][rows] = db * spread(tangents(pm.mesh)[tri][:, :, :3]) + K * U
    return out


def _compare(camera: Camera, placed: list[PlacedMesh], W: int, H: int, min_hits: float) -> None:
    """GL against CPU: coverage differences only at flagged pixels, values within the bound."""
    o, d = rays(camera, screen_uv(W, H), W / H)
    cpu = cast(placed, o, d, tangents=True)
    gl = meshgl.gbuffer(placed, camera, W, H, tangents=True)
    assert set(gl) == set(keys(tangents=True))
    for name, c in keys(tangents=True).items():
        assert gl[name].shape == (W * H, c) and gl[name].dtype == np.float32

    flagged = np.abs(margin_pixels(cpu["mesh_margin"], camera, H)) < FLAG_PIXELS
    differ = (cpu["mesh_hit"][:, 1:3] != gl["mesh_hit"][:, 1:3]).any(axis=1)
    assert not (differ & ~flagged).any(), np.nonzero(differ & ~flagged)[0]
    assert flagged.mean() < 0.05  # the flags stay near edges

    hit = (cpu["mesh_hit"][:, 3] > 0) & ~differ
    both = hit & ~flagged
    assert both.sum() >= min_hits * W * H
    miss = (cpu["mesh_hit"][:, 3] == 0) & ~differ
    for name in keys(tangents=True):
        np.testing.assert_array_equal(gl[name][miss], cpu[name][miss])
    for name in ("mesh_face_normal", "mesh_grad_u", "mesh_grad_v"):
        np.testing.assert_array_equal(gl[name][hit], cpu[name][hit])
    np.testing.assert_array_equal(gl["mesh_hit"][hit, 1:], cpu["mesh_hit"][hit, 1:])

    sel = np.nonzero(both)[0]
    bound = _bounds(placed, o, d, cpu, sel)
    checks = {"t": (gl["mesh_hit"][sel, :1], cpu["mesh_hit"][sel, :1])}
    checks.update({name: (gl[name][sel], cpu[name][sel]) for name in bound if name != "t"})
    for name, (a, b) in checks.items():
        err = np.abs(a.astype(np.float64) - b).max(axis=1)
        limit = bound[name] + U * np.abs(b).max(axis=1)
        assert (err <= limit).all(), (name, float((err / limit).max()))


@pytest.mark.parametrize("view", list(CAMERAS))
def test_gl_matches_cpu(gl_context, view):
    camera, W, H, seed = CAMERAS[view]
    _compare(camera, _scene(seed), W, H, 0.2)


def _hard(case: str):
    sphere = load_obj(str(MODELS / "sphere.obj"))
    crate = load_obj(str(MODELS / "crate.obj"))
    if case == "inside a sphere":  # every ray hits the inside; nothing is clipped by the near plane
        return Camera("perspective", (0.1, 0.2, 0.3), (1, 0, 0), (0, 1, 0), fov=90), \
            [PlacedMesh(sphere, np.diag([3.0, 3.0, 3.0, 1.0]), 0)], 0.95
    if case == "far from the origin":  # world coordinates near 2000, a rotated placement
        q, _ = np.linalg.qr(np.random.default_rng(5).normal(size=(3, 3)))
        m = np.eye(4)
        m[:3, :3], m[:3, 3] = q * 0.7, (1000, 2000, -500)
        return Camera("perspective", (1000.3, 2000.2, -495.1), (1000, 2000, -500), (0, 1, 0), fov=40), \
            [PlacedMesh(sphere, m, 0)], 0.05
    if case == "grazing":  # a large floor seen from 5 cm above: t up to 50, cos θ down to 0.001
        floor = parse_obj("v -50 0 -50\nv 50 0 -50\nv 50 0 50\nv -50 0 50\n"
                          "vt 0 0\nvt 10 0\nvt 10 10\nvt 0 10\nf 1/1 2/2 3/3 4/4\n")
        return Camera("perspective", (0, 0.05, 0), (0, 0, -10), (0, 1, 0), fov=60), \
            [PlacedMesh(floor, np.eye(4), 0)], 0.4
    # an orthographic camera whose eye plane cuts the crate: only t > T_MIN is seen
    return Camera("orthographic", (0, 0, 0), (0, 0, -1), (0, 1, 0), height=1.5), \
        [PlacedMesh(crate, np.eye(4), 0)], 0.3


@pytest.mark.parametrize("case", ["inside a sphere", "far from the origin", "grazing", "eye plane inside"])
def test_gl_matches_cpu_hard_cases(gl_context, case):
    camera, placed, min_hits = _hard(case)
    _compare(camera, placed, 64, 48, min_hits)


def test_gl_empty_and_textures(gl_context):
    camera = Camera("perspective", (0, 0, 3), (0, 0, 0), (0, 1, 0))
    g = meshgl.gbuffer([], camera, 8, 4)
    np.testing.assert_array_equal(g["mesh_hit"], np.tile([0, -1, -1, 0], (32, 1)))
    assert not any(g[name].any() for name in keys() if name != "mesh_hit")
    placed = [PlacedMesh(load_obj(str(MODELS / "crate.obj")), np.eye(4), 4)]
    textures = meshgl.gbuffer_textures(placed, camera, 16, 12)
    try:
        assert set(textures) == set(keys())
        for tex in textures.values():
            assert tex.size == (16, 12) and tex.components == 4 and tex.dtype == "f4"
        # Rows from the bottom, as GL stores them: texel (8, 6) is the ray through screen point
        # (8.5/16, 6.5/12), which meets the crate's front face z = 0.5 at t = 2.5 / -D.z.
        hit = np.frombuffer(textures["mesh_hit"].read(), np.float32).reshape(12, 16, 4)
        _, d = rays(camera, np.array([[8.5 / 16, 6.5 / 12]]), 16 / 12)
        np.testing.assert_allclose(hit[6, 8, [0, 1, 3]], [2.5 / -d[0, 2], 4, 1], rtol=1e-6)
        assert hit[0, 0, 1] == -1
    finally:
        for tex in textures.values():
            tex.release()


def test_gl_single_pass_matches_two_passes(gl_context):
    """Without tangents the eight keys fit one pass; with them, two passes over the same triangles
    must choose the same fragments: every shared key is bit-identical.  Repeated renders too."""
    camera, W, H, seed = CAMERAS["perspective"]
    placed = _scene(seed)
    one = meshgl.gbuffer(placed, camera, W, H)
    two = meshgl.gbuffer(placed, camera, W, H, tangents=True)
    again = meshgl.gbuffer(placed, camera, W, H)
    for name in keys():
        np.testing.assert_array_equal(one[name], two[name])
        np.testing.assert_array_equal(one[name], again[name])


@pytest.mark.parametrize("tangents", [False, True])
def test_shaders_validate(tangents, tmp_path):
    """Every pass's shaders are ASCII and pass glslangValidator (GLSL 3.30)."""
    validator = shutil.which("glslangValidator")
    assert validator, "glslangValidator is needed (Debian: glslang-tools)"
    names = list(keys(tangents))
    for i in range(0, len(names), 8):
        for stage, code in (("vert", meshgl.VERTEX), ("frag", meshgl._shader(names[i:i + 8]))):
            code.encode("ascii")
            path = tmp_path / f"mesh_{i}.{stage}"
            path.write_text(code)
            result = subprocess.run([validator, str(path)], capture_output=True, text=True)
            assert result.returncode == 0, result.stdout + result.stderr


def test_gl_matches_cpu_on_a_displaced_mesh(gl_context):
    """The torus tessellated 2 × 2 and displaced by its GL vertex stage (texgraph/scene/displace.py)
    is an ordinary mesh to both passes: the same coverage and bounds as the example meshes."""
    from texgraph.pipeline import compile_text
    from texgraph.scene import displace

    g = compile_text('camera c = perspective(eye: (0.7, 2.0, 4.5))\nlight l = directional(direction: (0, -1, 0))\n'
                     'material m = surface()\nobject t = mesh("models/torus.obj", material: m, '
                     'displacement: 0.5 + 0.5 * sin(uv.x * 60), displacement_scale: 0.08, tessellation: 2)\n',
                     str(MODELS.parent / "scene.tg")).graph
    o = g.scene.objects[0]
    mesh = displace.displaced_mesh(g.scene, o, 80, 60, "gl", meshgl.displace_vertices)
    assert mesh.count == 4 * o.mesh.count - mesh.dropped
    camera = CAMERAS["perspective"][0]
    _compare(camera, [PlacedMesh(mesh, np.diag([1.2, 1.2, 1.2, 1.0]), 0)], 80, 60, 0.1)
