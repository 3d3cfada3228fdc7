"""The mapping ops (uv transforms, planar, cylindrical, spherical, lat-long, projective, cube map,
reflection, box/triplanar, Tarini's seam choice) against values worked by hand from their formulas,
on the interpreter (float32, float64) and GL; their hard cases (seams, poles, the zero vector,
projective as q_z → 0, cube-map ties, grazing directions); cube-face selection against llvmpipe's
own cube-map lookups; the derivative rules against finite differences; and the GLSL they emit.

Bounds (ε = 2⁻²³; docs/mapping.md derives them): arithmetic ops are compared within a few ulps
(GL may fuse or regroup), exactly where every step is exact. The angle-based ops inherit GLSL's
atan bound, 4096 ulp (Vulkan; llvmpipe is far better, but no tighter bound is promised): for
u = ½ + a/2π with |a| ≤ π that is 4100ε·π/2π, for v = ½ + b/π with |b| ≤ π/2 the same; rotations
GLSL's sin/cos bound, 2⁻¹¹ absolute, times |Δu| + |Δv|.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pytest

from sampling import sample, validate_glsl
from texgraph.backends import gl, glsl, interp
from texgraph.crosscheck import crosscheck
from texgraph.ops.registry import public_ops
from texgraph.pipeline import compile_text

EPS = 2.0**-23
PI = math.pi
ANGLE = 2100 * EPS  # ½·4100ε: a u or v from an atan2, see the module docstring
SINCOS = 2.0**-11
BACKENDS = ("f32", "f64", "gl")
FACES = ["+X", "-X", "+Y", "-Y", "+Z", "-Z"]


def check(expr: str, cases, out_type: str, tol: float = 0.0, rel: float = 0.0) -> None:
    """``expr`` of q at each (point, want) on every backend: float32 ones within
    ``tol + rel·ε·|want|`` (exactly when both are 0), float64 within 1e-13 (a few roundings)."""
    s = sample(expr, [p for p, _ in cases], out_type)
    want = np.array([w for _, w in cases], dtype=np.float64).reshape(len(cases), -1)
    for backend in BACKENDS:
        got = np.asarray(getattr(s, backend), dtype=np.float64).reshape(want.shape)
        assert np.isfinite(got).all(), f"{expr}: not finite on {backend}: {got}"
        bound = 1e-13 * (1 + np.abs(want)) if backend == "f64" else tol + rel * EPS * np.abs(want)
        bad = np.abs(got - want) > bound
        assert not bad.any(), f"{expr} on {backend}:\n{got[bad.any(axis=1)]}\nwant\n{want[bad.any(axis=1)]}"


# ================================================================ texture-coordinate transforms
def test_translate_uv_worked_by_hand(gl_context):
    check("translate_uv(q.xy, (0.5, -1))", [((0.25, 0.5, 0), (0.75, -0.5)), ((-2, 3.5, 0), (-1.5, 2.5))], "vec2")


def test_scale_uv_worked_by_hand(gl_context):
    # (uv − pivot)·scale + pivot: every step exact for these values.
    check("scale_uv(q.xy, (2, 4))", [((0.75, 0.25, 0), (1.0, -0.5)), ((0.5, 0.5, 0), (0.5, 0.5))], "vec2")
    check("scale_uv(q.xy, 3, pivot: (0, 0))", [((0.75, 0.25, 0), (2.25, 0.75))], "vec2", rel=1)
    check("scale_uv(q.xy, q.z, pivot: (1, 1))", [((0.5, 2.0, 4.0), (-1.0, 5.0))], "vec2")


def test_rotate_uv_worked_by_hand(gl_context):
    cases = [((1.0, 0.5, PI / 2), (0.5, 1.0)),  # d = (½, 0) turned a quarter counter-clockwise
             ((0.5, 0.5, 1.234), (0.5, 0.5)),  # the pivot stays
             ((0.5, 1.0, PI), (0.5, 0.0)),
             ((1.5, 0.5, -PI / 2), (0.5, -0.5)),
             ((0.5 + math.sqrt(0.5), 0.5 + math.sqrt(0.5), PI / 4), (0.5, 1.5))]
    check("rotate_uv(q.xy, q.z)", cases, "vec2", tol=2 * SINCOS + 8 * EPS)
    check("rotate_uv(q.xy, q.z, pivot: (0, 0))", [((2.0, 0.0, PI), (-2.0, 0.0))], "vec2", tol=2 * SINCOS + 8 * EPS)


def test_transform_uv_worked_by_hand(gl_context):
    # d = ((0.75, 0.5) − ½)·2 = (½, 0); turned a quarter: (0, ½); + pivot + translate.
    check("transform_uv(q.xy, translate: (0.1, 0.2), rotate: q.z, scale: (2, 2))",
          [((0.75, 0.5, PI / 2), (0.6, 1.2))], "vec2", tol=2 * SINCOS + 8 * EPS)
    check("transform_uv(q.xy)", [((0.3, -0.7, 0), (0.3, -0.7))], "vec2", tol=4 * EPS)


def test_transform_uv_is_scale_then_rotate_then_translate(gl_context):
    src = """
let a = uv.x * 7 - 3
let q = (uv * 3 - 1)
output one: vec2 = transform_uv(q, translate: (0.25, -2), rotate: a, scale: (1.5, -0.5), pivot: (0.2, 0.4))
let scaled = scale_uv(q, (1.5, -0.5), pivot: (0.2, 0.4))
output three: vec2 = translate_uv(rotate_uv(scaled, a, pivot: (0.2, 0.4)), (0.25, -2))
"""
    graph = compile_text(src, "compose.tg").graph
    for out in (interp.evaluate(graph, 16, 16, precision="f64"), interp.evaluate(graph, 16, 16),
                gl.render(graph, 16, 16)):
        assert np.abs(out["one"] - out["three"]).max() < 1e-5  # the same map, rounded in other places


# ================================================================ planar, cylindrical, spherical, lat-long
def test_planar_worked_by_hand(gl_context):
    check("planar(q)", [((1, 2, 3), (1, 2)), ((-0.5, 0.25, 9), (-0.5, 0.25))], "vec2")
    check("planar(q, s: (0, 0, 1), t: (1, 1, 0), offset: (0.5, 0))", [((1, 2, 3), (3.5, 3))], "vec2")
    check("planar(q.xy, s: (4, 0, 0))", [((0.25, 2, 3), (1.0, 2.0))], "vec2")  # a vec2 point: z = 0


CYLINDRICAL = [
    ((0, 0, 1), (0.5, 0)), ((1, 2, 0), (0.75, 2)), ((-1, -3, 0), (0.25, -3)), ((1, 0, 1), (0.625, 0)),
    ((0, 0.5, -1), (1.0, 0.5)),  # on the seam: u = 1 (atan2(0, −1) = π)
    ((-0.0, 0.5, -1), (1.0, 0.5)),  # either zero
    ((-1e-6, 0, -1), (1e-6 / (2 * PI), 0)),  # just past it: u just above 0
    ((1e-6, 0, -1), (1 - 1e-6 / (2 * PI), 0)),  # just before it: u just below 1
    ((0, 7, 0), (0.5, 7)),  # on the axis: atan2(0, 0) = 0
    ((0, 0, 0), (0.5, 0)),
    ((3e37, 1, 3e37), (0.625, 1)), ((1e-30, 0, -1e-30), (0.875, 0)),  # huge and tiny
]


def test_cylindrical_worked_by_hand(gl_context):
    check("cylindrical(q)", CYLINDRICAL, "vec2", tol=ANGLE)
    check("cylindrical(q, center: (1, 2, 0))", [((1, 5, 1), (0.5, 3)), ((0, 2, 0), (0.25, 0))], "vec2", tol=ANGLE)


SPHERICAL = [
    ((0, 0, 1), (0.5, 0.5)), ((1, 0, 0), (0.75, 0.5)), ((-2, 0, 0), (0.25, 0.5)),
    ((1, 1, 0), (0.75, 0.75)), ((0, -1, -1), (1.0, 0.25)),  # on the seam, 45° south
    ((0, 1, 0), (0.5, 1.0)), ((0, -2, 0), (0.5, 0.0)),  # the poles: atan2(0, 0) = 0 for u
    ((0, 0, 0), (0.5, 0.5)),  # the zero vector
    ((1e-30, 1e-30, 0), (0.75, 0.75)), ((3e37, -3e37, 0), (0.75, 0.25)),  # tiny and huge: r is scaled
    ((0, 1e-30, 0), (0.5, 1.0)),
    ((1, math.sqrt(2), 1), (0.625, 0.75)),
]


def test_spherical_worked_by_hand(gl_context):
    check("spherical(q)", SPHERICAL, "vec2", tol=ANGLE)
    check("spherical(q, center: (1, 0, 1))", [((1, 1, 1), (0.5, 1.0)), ((1, 0, 2), (0.5, 0.5))], "vec2", tol=ANGLE)


LATLONG = [
    ((0, 0, -1), (0.5, 0.5)),  # the image centre looks along −z
    ((1, 0, 0), (0.75, 0.5)), ((-1, 0, 0), (0.25, 0.5)),  # turning right pans right
    ((0, 0, 1), (1.0, 0.5)), ((-0.0, 0, 1), (1.0, 0.5)),  # the seam behind: u = 1
    ((-1e-6, 0, 1), (1e-6 / (2 * PI), 0.5)),
    ((0, 1, 0), (0.5, 1.0)), ((0, -5, 0), (0.5, 0.0)), ((0, 0, 0), (0.5, 0.5)),
    ((1, 1, 0), (0.75, 0.75)), ((0, -1, -1), (0.5, 0.25)),
]


def test_latlong_worked_by_hand(gl_context):
    check("latlong(q)", LATLONG, "vec2", tol=ANGLE)


def test_spherical_depends_on_direction_only(gl_context):
    dirs = [(0.3, -0.8, 0.5), (-2.0, 1.0, -0.25), (0.0, 3.0, -1e-3)]
    for expr in ("spherical(q)", "latlong(q)"):
        a = sample(expr, dirs, "vec2")
        scaled = [tuple(c * k for c in d) for k in (1e-20, 1e20) for d in dirs]
        b = sample(expr, scaled, "vec2")
        for backend in BACKENDS:
            got, scaled = getattr(a, backend), getattr(b, backend)
            assert np.abs(scaled[:3] - got).max() <= 8 * EPS and np.abs(scaled[3:] - got).max() <= 8 * EPS


def test_latitude_is_accurate_at_the_poles(gl_context):
    """1e-4 rad from a pole, v from atan2 keeps float32 accuracy (numpy's atan2 is within 4 ulp),
    where asin(y/|p|) in float32 is off by the whole distance (|p| rounds to 1): the reason the
    latitude is not an asin. GL is held to GLSL's atan bound."""
    pts = [(1e-4 * math.sin(k), 1.0, 1e-4 * math.cos(k)) for k in range(1, 6)]
    want = np.array([0.5 + math.atan2(1.0, math.hypot(x, z)) / PI for x, _, z in pts])
    s = sample("spherical(q).y", pts)
    assert np.abs(s.f32 - want).max() <= 4 * EPS
    assert np.abs(s.gl - want).max() <= ANGLE
    assert np.abs(s.f64 - want).max() <= 1e-15
    f = np.float32
    asin = np.array([0.5 + np.arcsin(f(y) / np.sqrt(f(x) * f(x) + f(y) * f(y) + f(z) * f(z))) / f(PI)
                     for x, y, z in pts])
    assert np.abs(asin - want).min() > 250 * EPS  # 1e-4/π: v = 1 exactly


# ================================================================ projective
LIMIT = 2.0**24


def test_projective_worked_by_hand(gl_context):
    cases = [((0.5, -0.25, 1), (0.75, 0.375)), ((1, 1, 2), (0.75, 0.75)), ((0, 0, 5), (0.5, 0.5)),
             ((2, 0, -1), (-0.5, 0.5)),  # behind the projector: mirrored through the centre
             ((0, 0, 0), (0.5, 0.5))]  # the zero vector
    check("projective(q)", cases, "vec2", rel=4)


def test_projective_stays_finite_as_q_z_goes_to_zero(gl_context):
    zs = [1e-3, 1e-5, 6e-8, 5.9e-8, 1e-10, 1e-30, 0.0, -0.0, -1e-10, -1e-3]
    s = sample("projective(q)", [(1.0, 0.5, z) for z in zs], "vec2")
    def want(z: float) -> tuple[float, float]:
        # |q_z| is raised to 2⁻²⁴·max(|q_x|, |q_y|) = 2⁻²⁴, its sign kept (−0 counts as +).
        w = math.copysign(max(abs(z), 1 / LIMIT), -1.0 if z < 0 else 1.0)
        return 0.5 * (1.0 / w + 1), 0.5 * (0.5 / w + 1)
    expected = np.array([want(z) for z in zs])
    for backend in BACKENDS:
        got = getattr(s, backend)
        assert np.isfinite(got).all(), backend
        bound = 1e-13 if backend == "f64" else 4 * EPS
        assert np.all(np.abs(got - expected) <= bound * np.abs(expected)), (backend, got, expected)
    assert s.f64[6, 0] == s.f64[7, 0] == 0.5 * (LIMIT + 1)  # +0 and −0 alike
    assert np.all(np.diff(s.f64[:6, 0]) >= 0)  # growing as q_z → 0+, up to the limit


def test_projective_limit_has_no_underflow_for_tiny_points(gl_context):
    s = sample("projective(q)", [(1e-35, -5e-36, 0.0), (3e-38, 0.0, 1e-45)], "vec2")
    for backend in BACKENDS:
        got = getattr(s, backend)
        np.testing.assert_allclose(got, [(0.5 * (LIMIT + 1), 0.5 * (-LIMIT / 2 + 1)), (0.5 * (LIMIT + 1), 0.5)],
                                   rtol=4 * EPS)


# ================================================================ cube maps
CUBE = [
    ((1, 0, 0), (0.5, 0.5, 0)), ((-1, 0, 0), (0.5, 0.5, 1)), ((0, 3, 0), (0.5, 0.5, 2)),
    ((0, -1, 0), (0.5, 0.5, 3)), ((0, 0, 1), (0.5, 0.5, 4)), ((0, 0, -2), (0.5, 0.5, 5)),
    # GL 4.6 table 8.19, one point off centre on each face.
    ((1, 0.5, 0.25), (0.375, 0.25, 0)),  # +X: (sc, tc) = (−z, −y)
    ((-2, 0.5, 1), (0.75, 0.375, 1)),  # −X: (z, −y)
    ((0.5, 1, -0.25), (0.75, 0.375, 2)),  # +Y: (x, z)
    ((0.5, -1, -0.25), (0.75, 0.625, 3)),  # −Y: (x, −z)
    ((0.5, 0.25, 1), (0.75, 0.375, 4)),  # +Z: (x, −y)
    ((0.5, 0.25, -1), (0.25, 0.375, 5)),  # −Z: (−x, −y)
    # Ties: z over y over x.
    ((1, 1, 0), (1.0, 0.5, 2)), ((-1, -1, 0.5), (0.0, 0.25, 3)), ((1, 0, 1), (1.0, 0.5, 4)),
    ((1, 1, 1), (1.0, 0.0, 4)), ((-1, 1, -1), (1.0, 0.0, 5)), ((0, 1, -1), (0.5, 0.0, 5)),
    ((0, 0, 0), (0.5, 0.5, 4)),  # the zero vector: +Z, centre
    ((1e-30, -1e-30, 0), (1.0, 0.5, 3)), ((3e38, 1e38, -2e38), (5 / 6, 1 / 3, 0)),
]


def test_cube_face_worked_by_hand(gl_context):
    check("cube_face(q)", CUBE, "vec3", rel=6)


def _cube_lookup(ctx, dirs: np.ndarray, n: int) -> np.ndarray:
    """llvmpipe's own cube-map lookup of each direction: (face, i, j) of the texel it reads, from
    a nearest-filtered n×n cube map whose every texel holds its face and indices."""
    import moderngl

    faces = b"".join(np.array([[(f, i, j, 1) for i in range(n)] for j in range(n)], np.float32).tobytes()
                     for f in range(6))
    cube = ctx.texture_cube((n, n), 4, faces, dtype="f4")
    cube.filter = (moderngl.NEAREST, moderngl.NEAREST)
    k = len(dirs)
    table = ctx.texture((k, 1), 4, np.concatenate([dirs, np.zeros((k, 1))], axis=1).astype(np.float32).tobytes(),
                        dtype="f4")
    table.filter = (moderngl.NEAREST, moderngl.NEAREST)
    prog = ctx.program(vertex_shader=gl.VERTEX, fragment_shader="""#version 330 core
uniform samplerCube cube; uniform sampler2D dirs; out vec4 o;
void main() { o = texture(cube, texelFetch(dirs, ivec2(gl_FragCoord.x, 0), 0).xyz); }""")
    fbo = ctx.framebuffer([ctx.renderbuffer((k, 1), 4, dtype="f4")])
    try:
        cube.use(0)
        table.use(1)
        prog["cube"], prog["dirs"] = 0, 1
        fbo.use()
        fbo.viewport = (0, 0, k, 1)
        ctx.vertex_array(prog, []).render(moderngl.TRIANGLES, vertices=3)
        return np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(k, 4)[:, :3].astype(int)
    finally:
        for obj in (fbo, prog, table, cube):
            obj.release()


def _tie_directions() -> list[tuple[float, float, float]]:
    """Every direction with components in {−1, 0, 1} (edges, corners and face centres), scaled
    ties, and ties next to a smaller third component."""
    grid = [(x, y, z) for x in (-1.0, 0.0, 1.0) for y in (-1.0, 0.0, 1.0) for z in (-1.0, 0.0, 1.0)
            if (x, y, z) != (0.0, 0.0, 0.0)]
    scaled = [(3.0, -3.0, 3.0), (2.0, 2.0, 1.0), (-0.5, 0.25, 0.5), (1e-20, -1e-20, 1e-20), (7.0, 0.0, -7.0)]
    near = [(1.0, 1.0, 0.5), (-1.0, 1.0, -0.25), (0.5, -1.0, -1.0), (1.0, 0.25, 1.0)]
    return grid + scaled + near


def test_cube_face_agrees_with_llvmpipe_cube_maps(gl_context):
    """Face selection at every edge and corner tie, and the face texel, as llvmpipe's own cube-map
    lookups read them; random directions too, away from texel boundaries (where llvmpipe's
    s = sc·(½/|ma|) + ½ may round to the other texel than ½(sc/|ma| + 1))."""
    n = 8
    rng = np.random.default_rng(7)
    random = rng.normal(size=(200, 3))
    dirs = np.array(_tie_directions() + [(0.0, 0.0, 0.0)] + [tuple(d) for d in random])
    ours = sample("cube_face(q)", [tuple(d) for d in dirs], "vec3")
    lookup = _cube_lookup(gl_context, dirs, n)
    # GL leaves ties (and the zero vector) to the implementation: another driver is held to the
    # op only where the major axis is unique.
    a = np.sort(np.abs(dirs), axis=1)
    checked = (a[:, 2] > a[:, 1]) | ("llvmpipe" in gl.renderer())
    assert checked.sum() > 150
    for backend in BACKENDS:
        got = getattr(ours, backend)
        np.testing.assert_array_equal(got[checked, 2], lookup[checked, 0], err_msg=f"faces on {backend}")
        st = got[:, :2] * n
        texel = np.minimum(np.floor(st), n - 1).astype(int)
        away = np.all(np.abs(st - np.round(st)) > 1e-3, axis=1) | np.all(np.isin(got[:, :2], (0.0, 0.5, 1.0)), axis=1)
        away &= checked
        assert away.sum() > 150
        np.testing.assert_array_equal(texel[away], lookup[away, 1:], err_msg=f"texels on {backend}")
    if "llvmpipe" in gl.renderer():
        # The zero vector: llvmpipe reads +Z's centre texel, as the op defines it.
        assert tuple(lookup[len(_tie_directions())]) == (4, n // 2, n // 2)
        assert [FACES[f] for f in lookup[:3, 0]] == ["-Z", "-Y", "+Z"]  # (−1,−1,−1), (−1,−1,0), (−1,−1,1)


def _tie_rule(d) -> int:
    """The axis of d's largest |component|, ties going to z over y over x."""
    x, y, z = (abs(c) for c in d)
    return 2 if z >= max(x, y) else 1 if y >= x else 0


def test_the_tie_rule_is_the_same_for_every_choice_of_axis(gl_context):
    """cube_face, box_uv (dominant) and triplanar_weights (hard) pick one axis by one rule."""
    dirs = _tie_directions() + [(0.0, 0.0, 0.0), (0.5, -0.5, 0.25), (2.0, 1.0, -2.0)]
    axis = np.array([_tie_rule(d) for d in dirs])
    face = sample("cube_face(q).z", dirs)
    weights = sample("triplanar_weights(q)", dirs, "vec3")
    plane = sample("box_uv((1, 2, 3), q)", dirs, "vec2")
    per_axis = {0: [(-3, 2), (3, 2)], 1: [(1, -3), (1, 3)], 2: [(1, 2), (-1, 2)]}
    for backend in BACKENDS:
        np.testing.assert_array_equal(getattr(face, backend) // 2, axis)
        np.testing.assert_array_equal(np.argmax(getattr(weights, backend), axis=1), axis)
        np.testing.assert_array_equal(getattr(weights, backend).sum(axis=1), 1.0)
        for k, d, uv in zip(axis, dirs, getattr(plane, backend)):
            assert tuple(uv) == per_axis[k][d[k] < 0], (d, uv)


# ================================================================ reflection
def test_reflection_worked_by_hand(gl_context):
    check("reflection(q, (0, 0, 2))", [
        ((0, 0, 1), (0, 0, 1)),  # normal incidence: back to the eye
        ((1, 0, 1), (-1, 0, 1)),  # 45°: n need not be a unit vector
        ((1, 0, 0), (-1, 0, 0)),  # grazing (v ⟂ n): r = −v
        ((0.6, -0.8, 0), (-0.6, 0.8, 0)),
        ((0, 0, 0), (0, 0, 0)),
    ], "vec3", rel=8)
    check("reflection((1, 2, 3), q)", [
        ((0, 1, 0), (-1, 2, -3)), ((0, 0, 0), (-1, -2, -3)),  # a zero normal: r = −v
        ((3e37, 0, 0), (1, -2, -3)), ((0, -1e-30, 0), (-1, 2, -3)),  # huge and tiny normals
    ], "vec3", rel=8)


def test_reflection_is_glsl_reflect_of_the_incident_direction(gl_context):
    src = """
let v = (uv.x * 2 - 1, 0.7, uv.y - 0.2)
let n = normalize((uv.y - 0.5, 1, 0.3))
output a: vec3 = reflection(v, n)
output b: vec3 = -v - 2 * dot(n, -v) * n
"""
    graph = compile_text(src, "reflect.tg").graph
    out = gl.render(graph, 16, 16)
    assert np.abs(out["a"] - out["b"]).max() < 1e-5


# ================================================================ box ("triplanar") mapping
def test_triplanar_weights_worked_by_hand(gl_context):
    check("triplanar_weights(q)", [
        ((0.2, -1, 0.5), (0, 1, 0)), ((1, 1, 0), (0, 1, 0)), ((1, 1, 1), (0, 0, 1)), ((-1, 0, 1), (0, 0, 1)),
        ((0, 0, 0), (0, 0, 1)), ((-3, 1, 2), (1, 0, 0)),
    ], "vec3")
    # blend ½, n = (1, 0.8, 0.2): deficits (0, 0.2, 0.8), t = (1, 0.6, 0), h = (1, 0.648, 0).
    check("triplanar_weights(q, blend: 0.5)", [
        ((1, 0.8, 0.2), (1 / 1.648, 0.648 / 1.648, 0)), ((-1, -0.8, 0.2), (1 / 1.648, 0.648 / 1.648, 0)),
        ((1e-30, 0.8e-30, 0.2e-30), (1 / 1.648, 0.648 / 1.648, 0)),  # depends on n's direction only
        ((1, 1, 0.2), (0.5, 0.5, 0)),  # a tie shares equally
        ((1, 1, 1), (1 / 3, 1 / 3, 1 / 3)), ((0, 0, 0), (1 / 3, 1 / 3, 1 / 3)),
        ((0, 0, -4), (0, 0, 1)),
    ], "vec3", tol=81 * EPS)
    # A blend over 1 acts as 1: n = (1, 0.5, 0): t = (1, 0.5, 0), h(½) = ½.
    check("triplanar_weights(q, blend: 3)", [((1, 0.5, 0), (2 / 3, 1 / 3, 0))], "vec3", tol=81 * EPS)
    check("triplanar_weights(q, blend: -1)", [((1, 0.9, 0), (1, 0, 0))], "vec3")


def test_triplanar_weights_are_smooth_in_the_normal(gl_context):
    """Rotating a normal from +x to +y, the blended weights move continuously and sum to 1."""
    angles = np.linspace(0, PI / 2, 181)
    s = sample("triplanar_weights(q, blend: 0.3)", [(math.cos(a), math.sin(a), 0.1) for a in angles], "vec3")
    for backend in BACKENDS:
        w = getattr(s, backend)
        assert np.abs(w.sum(axis=1) - 1).max() <= 6 * EPS  # three divisions by the sum, each ≤ 2.5 ulp
        assert np.abs(np.diff(w, axis=0)).max() < 0.06  # 0.5° steps: no jump anywhere
        assert w[0, 0] == 1 and w[-1, 1] == 1


def test_box_uv_worked_by_hand(gl_context):
    p = "(1, 2, 3)"
    check(f"box_uv({p}, q)", [
        ((1, 0, 0), (-3, 2)), ((-1, 0.2, 0), (3, 2)), ((0, 1, 0), (1, -3)), ((0, -1, 0), (1, 3)),
        ((0, 0, 1), (1, 2)), ((0, 0, -1), (-1, 2)), ((1, 1, 0), (1, -3)), ((0, 0, 0), (1, 2)),
    ], "vec2")
    check(f"box_uv({p}, q, plane: x)", [((0, 0, 1), (-3, 2)), ((-0.0, 5, 5), (-3, 2)), ((-2, 0, 0), (3, 2))], "vec2")
    check(f"box_uv({p}, q, plane: y)", [((9, -1, 0), (1, 3))], "vec2")
    check(f"box_uv({p}, q, plane: z)", [((0, 0, -5), (-1, 2))], "vec2")
    check("box_uv(q.xy, (0, 0, 1))", [((0.5, 0.25, 9), (0.5, 0.25))], "vec2")  # a vec2 point: z = 0


def test_box_faces_are_unmirrored_from_outside():
    """On each face, (∂p/∂u × ∂p/∂v) points out of the box along n: the texture's right and up
    form a right-handed frame with the outward normal, as a viewer outside sees it."""
    for axis in range(3):
        for sign in (1.0, -1.0):
            n = np.zeros(3)
            n[axis] = sign
            rows = []
            for e in np.eye(3):
                src = f"output o: vec2 = box_uv(({e[0]}, {e[1]}, {e[2]}), ({n[0]}, {n[1]}, {n[2]}))\n"
                rows.append(interp.evaluate(compile_text(src, "box.tg").graph, 1, 1, precision="f64")["o"][0, 0])
            jac = np.array(rows).T  # (u, v) = jac · p
            du, dv = jac[0], jac[1]  # p moves along du for a unit of u (the rows are orthonormal)
            assert np.allclose(np.cross(du, dv), n), (axis, sign, jac)


# ================================================================ seams: Tarini's choice, analytic footprints
def test_tarini_worked_by_hand(gl_context):
    check("tarini(q.x, q.y, q.z)", [
        ((0.25, 0.1, 0.2), 0.25), ((0.75, 0.9, 0.1), -0.25), ((-0.25, 0.3, 0.3), 0.75),  # a tie: fract
        ((1.5, 1.0, 0.0), -0.5), ((3.0, 0.0, 1.0), 0.0),
    ], "float")


def test_tarini_keeps_the_footprint_small_across_the_seam(gl_context):
    """Footprints measured between pixels, as hardware fwidth takes them (one value per 2×2 quad,
    here per pair of pixels): fract(u) jumps by about 1 within the pair that straddles the seam;
    the candidate Tarini picks there does not, so the mip level stays put."""
    pts = [((i - 16.5) * 0.02, 0.2, -1.0) for i in range(32)]  # behind the axis: x = 0 inside pair 8
    u = sample("cylindrical(q).x", pts).f64
    c0, c1 = u - np.floor(u), (u + 0.5) - np.floor(u + 0.5) - 0.5

    def per_pair(c: np.ndarray) -> np.ndarray:
        return np.repeat(np.abs(c[1::2] - c[0::2]), 2)

    w0, w1 = per_pair(c0), per_pair(c1)
    assert w0.max() > 0.9  # the jump the seam makes, inside one pair
    true_step = np.abs(np.diff(u[:8])).max()
    s = sample("tarini(q.x, q.y, q.z)", list(zip(u, w0, w1)))
    for backend in BACKENDS:
        picked = np.asarray(getattr(s, backend), dtype=np.float64)
        assert per_pair(picked).max() < 2 * true_step, (backend, per_pair(picked))
        assert np.all(np.abs((picked - u) - np.round(picked - u)) < 1e-6)  # the same coordinate mod 1


def test_analytic_footprint_is_small_on_the_seam(gl_context):
    """texgraph's derivatives do not see the jump: filterwidth(u) is the same on the seam as next
    to it, where the difference between neighbouring pixels is about 1."""
    src = """
let p = (uv.x * 0.6 - 0.3, 0.2, -1)
output u: float = spherical(p).x
output w: float = filterwidth(spherical(p).x)
output wl: float = filterwidth(latlong(-p).x)
output wc: float = filterwidth(cylindrical(p).x)
"""
    graph = compile_text(src, "seam.tg").graph
    for out in (interp.evaluate(graph, 32, 1), interp.evaluate(graph, 32, 1, precision="f64"), gl.render(graph, 32, 1)):
        u = out["u"][0, :, 0]
        assert np.abs(np.diff(u)).max() > 0.9  # the seam is in the row
        for name in ("w", "wl", "wc"):
            w = out[name][0, :, 0]
            assert np.isfinite(w).all() and 0 < w.min()
            assert w.max() < 0.004 and w.max() / w.min() < 1.2, (name, w)  # 0.6/32/2π per pixel, nearly flat


def test_a_texture_sampled_across_the_seam_keeps_its_mip_level(gl_context):
    """`sample` takes its footprint from the compiler's derivatives of its coordinate, so a
    trilinear sample at spherical coordinates reads level 0 on the seam as beside it (it equals
    the unfiltered level-0 sample); the footprint a difference between pixels would give there
    (a whole texture wide) blurs it to a coarse level instead."""
    tex = Path(__file__).resolve().parents[1] / "examples" / "textures" / "checker.png"
    src = f"""texture tex: 2d = "{tex.as_posix()}"
let p = (uv.x * 0.6 - 0.3, 0.2, -1)
output u: float = spherical(p).x
output mipped: rgba = sample(tex, spherical(p))
output level0: rgba = sample(tex, spherical(p), mip: none)
output jump: rgba = sample(tex, spherical(p), ddx: (1, 0), ddy: (0, 0))
"""
    graph = compile_text(src, "seam.tg").graph
    for out in (interp.evaluate(graph, 32, 1), gl.render(graph, 32, 1)):
        u = out["u"][0, :, 0]
        seam = int(np.argmax(np.abs(np.diff(u))))
        assert abs(u[seam + 1] - u[seam]) > 0.9
        np.testing.assert_array_equal(out["mipped"], out["level0"])
        assert np.abs(out["jump"][0, seam] - out["level0"][0, seam]).max() > 0.01


# ================================================================ hard cases on every op: finite everywhere
SPECIAL = [(0.0, 0.0, 0.0), (-0.0, -0.0, -0.0), (0.0, 1.0, 0.0), (0.0, -1.0, 0.0), (0.0, 0.5, -1.0),
           (-0.0, 0.5, -1.0), (0.0, 0.0, 1.0), (1.0, 1.0, 1.0), (-1.0, 1.0, 0.0), (1e-30, -1e-30, 1e-30),
           (3e18, -3e18, 3e18), (1.0, 0.0, 1e-30), (1.0, 0.0, -0.0), (1.0, 1e-8, 0.0), (-1e-7, 2.0, -1.0)]


def _every_call(x: str) -> dict[str, str]:
    """A call of each mapping op with every argument drawn from the point ``x``."""
    return {"translate_uv": f"translate_uv({x}.xy, {x}.zx)", "scale_uv": f"scale_uv({x}.xy, {x}.zy, {x}.yx)",
            "rotate_uv": f"rotate_uv({x}.xy, {x}.z)",
            "transform_uv": f"transform_uv({x}.xy, {x}.zx, {x}.y, {x}.zz, {x}.yz)",
            "planar": f"planar({x}, {x}.zxy, {x}.yzx, {x}.xy)", "cylindrical": f"cylindrical({x})",
            "spherical": f"spherical({x})", "latlong": f"latlong({x})", "projective": f"projective({x})",
            "cube_face": f"cube_face({x})", "reflection": f"reflection({x}.zxy, {x})",
            "triplanar_weights": f"triplanar_weights({x}, {x}.y)", "box_uv": f"box_uv({x}.zxy, {x})",
            "tarini": f"tarini({x}.x, {x}.y, {x}.z)"}


def test_every_mapping_op_has_cases():
    assert set(_every_call("q")) == {n for n, o in public_ops().items() if o.family == "mapping"}


@pytest.mark.parametrize("name", sorted(_every_call("q")))
def test_hard_points_are_finite(name, gl_context):
    expr = _every_call("q")[name]
    width = {"cube_face": 3, "reflection": 3, "triplanar_weights": 3, "tarini": 1}.get(name, 2)
    s = sample(expr, SPECIAL, {1: "float", 2: "vec2", 3: "vec3"}[width])
    for backend in BACKENDS:
        assert np.isfinite(getattr(s, backend)).all(), (name, backend, getattr(s, backend))


# ================================================================ derivatives against finite differences
DERIVATIVE_CASES = {
    "translate_uv": "translate_uv(s, s.yx * s.x)", "scale_uv": "scale_uv(s, s.yx + 1, pivot: s * 0.5)",
    "rotate_uv": "rotate_uv(s, s.x * 3 - s.y)", "transform_uv": "transform_uv(s, s.yx, s.x * 2, s + 0.5, s.yy)",
    "planar": "planar(p, s: p.yzx, t: (1, -2, s.x), offset: s)", "cylindrical": "cylindrical(p, center: (0.1, 0, s.y))",
    "spherical": "spherical(p, center: (0, s.x * 0.1, 0))", "latlong": "latlong(p)", "projective": "projective(p)",
    "cube_face": "cube_face(p)", "reflection": "reflection(p, p.zxy + (0, 1, 0))",
    "triplanar_weights": "triplanar_weights(p, blend: s.x)", "box_uv": "box_uv(p * 3, p.zxy)",
    "tarini": "tarini(p.x * 3, s.x, s.y)",
}
WIDTHS = {"cube_face": 3, "reflection": 3, "triplanar_weights": 3, "tarini": 1}


def test_every_op_has_a_derivative_case():
    assert set(DERIVATIVE_CASES) == set(_every_call("q"))


@pytest.mark.parametrize("axis", ["x", "y"])
@pytest.mark.parametrize("name", sorted(DERIVATIVE_CASES))
def test_derivative_matches_finite_differences(name, axis, gl_context):
    """dx/dy of each op (analytic, by the op's rule) against central differences of the op itself
    in float64, where it is smooth (a jump within ±2h shows as the two step sizes disagreeing)."""
    w = WIDTHS.get(name, 2)
    t = {1: "float", 2: "vec2", 3: "vec3"}[w]
    shift = "(e, 0)" if axis == "x" else "(0, e)"
    src = f"""param e: float = 0
let s = (uv + {shift}) * 2 - 1
let p = (s.x * 1.3, s.y - 0.2, 0.6 - s.x * s.y)
output o: {t} = {DERIVATIVE_CASES[name]}
output d: {t} = d{axis}({DERIVATIVE_CASES[name]})
"""
    graph = compile_text(src, "deriv.tg").graph
    size = 16

    def at(e: float) -> np.ndarray:
        return interp.evaluate(graph, size, size, precision="f64", params={"e": (e,)})["o"]

    h = 1e-6
    fd = (at(h) - at(-h)) / (2 * h) / size  # one pixel is 1/size in uv
    fd2 = (at(h / 2) - at(-h / 2)) / h / size
    d = interp.evaluate(graph, size, size, precision="f64")["d"]
    smooth = np.all(np.abs(fd - fd2) <= 1e-6 * (1 + np.abs(fd)), axis=-1)
    assert smooth.mean() > 0.8, f"{name}: only {smooth.mean():.0%} of pixels are smooth"
    err = np.abs(d - fd)[smooth]
    assert np.all(err <= 1e-6 * (1 + np.abs(fd[smooth]))), (name, err.max())
    for img in (d, interp.evaluate(graph, size, size)["d"], gl.render(graph, size, size)["d"]):
        assert np.isfinite(img).all()


POLE_GRAPHS = {
    # 17 pixels a side: the centre pixel has uv = (½, ½) exactly, so it sits on the hard point.
    "the pole": "spherical((uv.x * 2 - 1, 1, uv.y * 2 - 1))",
    "the axis": "cylindrical((uv.x * 2 - 1, uv.y, uv.y * 2 - 1))",
    "straight up": "latlong((uv.x * 2 - 1, 1, uv.y * 2 - 1))",
    "the zero vector": "spherical((uv.x * 2 - 1, uv.y * 2 - 1, 0))",
    "q_z = 0": "projective((1, 0.5, uv.x * 2 - 1))",
    "q = 0": "projective((uv.x * 2 - 1, uv.y * 2 - 1, 0))",
    "a cube edge": "cube_face((1, 1 + (uv.x * 2 - 1), 0.3)).xy",
    "a cube corner": "cube_face((1, 1 + (uv.x * 2 - 1), 1 + (uv.y * 2 - 1))).xy",
    "a zero normal": "reflection((0.3, 1, -0.2), (uv.x * 2 - 1, uv.y * 2 - 1, 0))",
    "a zero blend normal": "triplanar_weights((uv.x * 2 - 1, uv.y * 2 - 1, 0), blend: 0.4).xy",
}


@pytest.mark.parametrize("where", sorted(POLE_GRAPHS))
def test_derivatives_are_finite_at_hard_points(where, gl_context):
    e = POLE_GRAPHS[where]
    t = "vec3" if e.startswith("reflection") else "vec2"
    graph = compile_text(f"output a: {t} = dx({e})\noutput b: {t} = dy({e})\n", "hard.tg").graph
    for out in (interp.evaluate(graph, 17, 17), interp.evaluate(graph, 17, 17, precision="f64"),
                gl.render(graph, 17, 17)):
        assert np.isfinite(out["a"]).all() and np.isfinite(out["b"]).all(), where


def test_derivative_at_the_pole_is_defined_as_zero():
    e = "spherical((uv.x * 2 - 1, 1, uv.y * 2 - 1))"
    src = f"output o: vec4 = vec4(dx({e}), dy({e}))\n"
    img = interp.evaluate(compile_text(src, "pole.tg").graph, 17, 17, precision="f64")["o"]
    assert np.array_equal(img[8, 8], [0, 0, 0, 0])  # atan2's and length's rules at the origin
    # One pixel off the pole, at x = −2/17: u turns by dz/|x|/2π = 1/2π per pixel upwards (there
    # the texture converges).
    assert img[8, 7, 2] == pytest.approx(1 / (2 * PI), rel=1e-12)


# ================================================================ GLSL
def _helpers(src: str) -> set[str]:
    return set(glsl.generate(compile_text(src, "h.tg").graph, "glsl330").helpers)


def test_only_the_helpers_used_are_emitted():
    # The composites (every mapping op but cube_face) bring only the helpers of the primitives
    # they are built from, and a choice fixed by a constant brings nothing of the side not taken.
    assert _helpers("output o: vec2 = cylindrical(position)") == {"atan2"}
    assert _helpers("output o: vec2 = spherical(position)") == {"atan2", "length"}
    assert _helpers("output o: vec3 = cube_face(position)") == {"cube_face", "dominant_axis"}
    assert _helpers("output o: vec2 = box_uv(position, (0, 1, 0), plane: y)") == set()
    assert _helpers("output o: vec2 = box_uv(position, position)") == set()
    assert _helpers("output o: vec3 = reflection(position, (0, 1, 0))") == set()  # n̂ folds
    assert _helpers("output o: vec3 = reflection(position, position.zxy)") == {"normalize"}
    assert _helpers("output o: vec3 = triplanar_weights(position)") == set()  # the hard choice alone
    assert _helpers("output o: vec3 = triplanar_weights(position, 0.3)") == {"div"}
    assert _helpers("output o: vec2 = rotate_uv(uv, 1) + transform_uv(uv)") == set()
    assert _helpers("output o: vec2 = translate_uv(uv, (1, 0)) + scale_uv(uv, 2) + planar(position)") == set()
    assert _helpers("output o: float = tarini(uv.x, uv.y, 0.5)") == set()
    code = glsl.generate(compile_text("output o: vec2 = latlong(position)", "h.tg").graph, "glsl330").code
    assert "tg_cube_face" not in code and "tg_atan2" in code


def test_mapping_glsl_validates_on_every_target():
    calls = _every_call("q")
    src = "let q = position * 2 - 1\n" + "".join(
        f"output {name}: {({1: 'float', 2: 'vec2', 3: 'vec3'})[WIDTHS.get(name, 2)]} = {call}\n"
        for name, call in calls.items())
    src += "output dd: vec4 = vec4(dx(cube_face(q)), dy(projective(q)).x)\n"
    src += "output dp: vec3 = dx(triplanar_weights(q, blend: 0.3)) + dy(reflection(q, q.yzx))\n"
    validate_glsl(compile_text(src, "all.tg").graph)


def test_the_docs_examples_compile_and_cross_check(gl_context):
    doc = Path(__file__).resolve().parents[1] / "docs" / "mapping.md"
    blocks = re.findall(r"^```tg\n(.*?)^```", doc.read_text(encoding="utf-8"), re.S | re.M)
    assert blocks
    for src in blocks:
        report = crosscheck(compile_text(src, "mapping-doc.tg").graph, 32, 32)
        assert report.passed, [o.to_json() for o in report.outputs]
