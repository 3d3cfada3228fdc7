"""Texture-coordinate mappings and projections: uv transforms, planar, cylindrical, spherical,
projective, cube-map, reflection, lat-long and box ("triplanar") mappings, and Tarini's seam choice.

Every op is a pure function of points and directions.  Most are composites, written once as IR
(texgraph/passes/expand.py), so both backends run the same float operations in the same order by
construction; ``cube_face`` is a primitive (its GLSL helper and numpy function are also the cube-map
sampler's, ``glsl/mapping.glsl`` and ``textures/faces.py``).  The space a
point or direction lives in (object, world, eye) is the caller's: it is whatever vector is passed.
Conventions, shared by the family (docs/mapping.md has the formulas and the reasons):

* right-handed axes with y up; u grows to the right and v upwards, as texgraph's ``uv`` does;
* angles come from texgraph's ``atan2`` (one-sided seam, ``atan2(0, 0) = 0``), so seams, poles and
  the zero vector have defined, finite results;
* where a choice between axes ties (cube-map edges and corners, box mapping, hard triplanar
  weights), z wins over y and y over x: the rule of Mesa's llvmpipe and of Direct3D 10, which the
  tests check against real cube-map lookups on llvmpipe.

A composite's derivative is that of its IR, so it inherits the math family's finite rules at the
origin; a primitive's rule sits beside it.  On a seam the derivative is the one-sided slope,
continuous across the jump, so a texture footprint computed from it stays small there.
"""
from __future__ import annotations

import math

import numpy as np

from ..ir import Node, NodeBuilder
from ..types import BOOL, FLOAT, VEC2, VEC3
from ..textures.faces import cube_face_coords
from . import precision as P
from .registry import composite, op

F = "mapping"
PROJECTION = "projection"  # the effect class compile --explain reports for these ops
INV_2PI = 1 / (2 * math.pi)
INV_PI = 1 / math.pi
# projective: the largest |q_x/q_z| it gives (a power of two, so scaling by it is exact).
PROJECTIVE_LIMIT = 2.0**24


# ---------------------------------------------------------------- IR building blocks
def _k(d, value: float) -> int:
    return d.const(value, FLOAT)


def _turn_ir(d, v: int, angle: int) -> int:
    """The vec2 v rotated counter-clockwise by ``angle``, as IR."""
    c, s = d.op("cos", (angle,), FLOAT), d.op("sin", (angle,), FLOAT)
    x, y = d.swizzle(v, 0), d.swizzle(v, 1)
    return d.op("construct", (d.sub(d.mul(c, x), d.mul(s, y)), d.add(d.mul(s, x), d.mul(c, y))), VEC2)


def _angle_ir(d, y: int, x: int, scale: float) -> int:
    """½ + atan2(y, x)·scale, as IR."""
    return d.add(_k(d, 0.5), d.mul(d.op("atan2", (y, x), FLOAT), _k(d, scale)))


def _latitude_ir(d, q: int) -> int:
    """½ + atan2(y, |(x, z)|)/π of the vec3 q, as IR."""
    return _angle_ir(d, d.swizzle(q, 1), d.op("length", (d.swizzle(q, 0, 2),), FLOAT), INV_PI)


# ================================================================ texture-coordinate transforms
def _translate_uv(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    uv, offset = args
    return b.add(uv, offset)


composite("translate_uv", "translate_uv(uv: vec2, offset: vec2) -> vec2",
          """Moves texture coordinates: `uv + offset`.

The coordinates move, so the image appears moved by −offset; in a repeating texture an offset of
a whole number changes nothing.""",
          build=_translate_uv, family=F)


def _scale_uv(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    uv, scale, pivot = args
    return b.add(b.mul(b.sub(uv, pivot), scale), pivot)


composite("scale_uv", "scale_uv(uv: vec2, scale: vec2, pivot: vec2 = (0.5, 0.5)) -> vec2",
          """Scales texture coordinates about a pivot: `(uv − pivot)·scale + pivot`, per component.

The coordinates are scaled, so `scale: 2` repeats the image twice as often (it appears half as
large); to show it s times larger, scale by 1/s. A scalar scale is used for both axes. The default
pivot is the centre of the unit square, which stays where it is.""",
          build=_scale_uv, family=F)


def _rotate_uv(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    uv, angle, pivot = args
    return b.add(_turn_ir(b, b.sub(uv, pivot), angle), pivot)


composite("rotate_uv", "rotate_uv(uv: vec2, angle: float, pivot: vec2 = (0.5, 0.5)) -> vec2",
          """Rotates texture coordinates counter-clockwise by `angle` radians about a pivot.

`R(angle)·(uv − pivot) + pivot` with `R(a) = [[cos a, −sin a], [sin a, cos a]]` (u to the right,
v up). The coordinates turn, so the image appears turned the other way (clockwise). The default
pivot is the centre of the unit square.

Accuracy: GLSL's sin and cos are allowed an absolute error of 2⁻¹¹ (Vulkan), which moves the
result by up to 2⁻¹¹·(|Δu| + |Δv|) from the pivot; llvmpipe is far closer.""",
          build=_rotate_uv, family=F)


def _transform_uv(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    uv, translate, rotate, scale, pivot = args
    turned = _turn_ir(b, b.mul(b.sub(uv, pivot), scale), rotate)
    return b.add(b.add(turned, pivot), translate)


composite("transform_uv",
          "transform_uv(uv: vec2, translate: vec2 = (0, 0), rotate: float = 0.0, scale: vec2 = (1, 1), "
          "pivot: vec2 = (0.5, 0.5)) -> vec2",
          """Scales, then rotates, then translates texture coordinates; scale and rotation are about `pivot`.

`R(rotate)·((uv − pivot)·scale) + pivot + translate`: the same as
`translate_uv(rotate_uv(scale_uv(uv, scale, pivot), rotate, pivot), translate)`, computed in one
step (one rounding fewer). `rotate` is in radians, counter-clockwise; as with the separate ops,
the coordinates are transformed, so the image appears scaled by 1/scale, turned clockwise and
moved by −translate.""",
          build=_transform_uv, family=F)


# ================================================================ planar, cylindrical, spherical
def _planar(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    p, s, t, offset = args
    return b.add(b.op("construct", (b.dot(p, s), b.dot(p, t)), VEC2), offset)


composite("planar", "planar(p: P, s: vec3 = (1, 0, 0), t: vec3 = (0, 1, 0), offset: vec2 = (0, 0)) -> vec2",
          """Planar (linear) mapping: `(u, v) = (p·s, p·t) + offset`.

The linear mapping `(u, v) = T·p` for any pair of direction vectors `s` and `t` (rows of T): with
the defaults, the xy plane seen from +z, u along x and v along y. Their lengths set the repeat rate
(`s: (4, 0, 0)` repeats four times per unit). Which space p is in (object, world, eye) is
whatever point is passed.""",
          build=_planar, family=F, effect=PROJECTION)


def _cylindrical(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    q = b.sub(*args)
    u = _angle_ir(b, b.swizzle(q, 0), b.swizzle(q, 2), INV_2PI)
    return b.op("construct", (u, b.swizzle(q, 1)), VEC2)


_SEAM = """The seam (u jumping from 1 to 0) is the half-plane x = 0, z < 0 behind the axis; on it
u = 1, just past it (x < 0) u is just above 0. On the axis itself (x = z = 0, as at p = center)
u = ½, from atan2(0, 0) = 0. The derivative of u is atan2's, continuous across the seam, so a
texture footprint computed from it stays small there (see `tarini` for footprints measured
between pixels)."""

composite("cylindrical", "cylindrical(p: P, center: vec3 = (0, 0, 0)) -> vec2",
          f"""Cylindrical mapping around the y axis through `center`: `u = ½ + atan2(x, z)/2π`, `v = y`.

With q = p − center, the classic `u = ½ + atan(x/z)/2π` with the full-range atan2: u = ½ facing
+z, ¾ at +x, ¼ at −x, so seen from outside u grows to the right; v is the height along the axis,
unscaled (the cylinder's unit is one repeat per unit of height; `scale_uv` changes it).

{_SEAM}""",
          build=_cylindrical, family=F, effect=PROJECTION)


def _spherical(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    q = b.sub(*args)
    u = _angle_ir(b, b.swizzle(q, 0), b.swizzle(q, 2), INV_2PI)
    return b.op("construct", (u, _latitude_ir(b, q)), VEC2)


_LATITUDE = """v is the latitude as `½ + atan2(y, √(x² + z²))/π` (the polar form's `1 − φ/π` with φ the
angle from the +y pole): v = 1 at +y, 0 at −y, ½ on the equator. It is computed with atan2 rather than
as `asin(y/|p|)` or `acos(y/|p|)`: those are ill-conditioned near the poles (their slope is
infinite at ±1, so one rounding of y/|p| moves v by about √ε ≈ 3·10⁻⁴ there) and need a
division by |p|; atan2 of the unnormalised point is accurate everywhere and needs no
normalisation. √(x² + z²) is computed scaled by its larger term, so it neither overflows nor
underflows. At a pole (x = z = 0) v is exactly 1 or 0 and u = ½; at the zero vector
(u, v) = (½, ½)."""

composite("spherical", "spherical(p: P, center: vec3 = (0, 0, 0)) -> vec2",
          f"""Spherical (longitude, latitude) mapping about `center`, y up: the θ, φ mapping.

With q = p − center: `u = ½ + atan2(x, z)/2π` (the longitude, as `cylindrical`'s u: ½ facing +z,
growing to the right seen from outside) and `v = ½ + atan2(y, √(x² + z²))/π`. The result depends
only on the direction of q, not its length.

{_LATITUDE}

{_SEAM}""",
          build=_spherical, family=F, effect=PROJECTION)


def _latlong(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    (q,) = args
    u = _angle_ir(b, b.swizzle(q, 0), b.neg(b.swizzle(q, 2)), INV_2PI)
    return b.op("construct", (u, _latitude_ir(b, q)), VEC2)


composite("latlong", "latlong(dir: vec3) -> vec2",
          f"""Lat-long (equirectangular) environment-map coordinates of a direction, y up.

`u = ½ + atan2(x, −z)/2π`, `v = ½ + atan2(y, √(x² + z²))/π`: the image's centre (u = ½) is the
−z direction, the one a camera with the default orientation looks along, and u grows towards +x,
so turning right pans right across the image (u = ¾ at +x, ¼ at −x). `spherical` uses the same
latitude but puts u = ½ at +z, the side of a globe that faces such a camera. Only the direction
matters, not the length.

{_LATITUDE}

The seam is behind: the half-plane x = 0, z > 0, where u = 1 (just past it, at x < 0, u is just
above 0). The derivative of u is continuous across it.""",
          build=_latlong, family=F, effect=PROJECTION)


# ================================================================ projective
def _projective(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    """Near q_z = 0 the quotient is limited (see the docs); texgraph's division (x / 0 = 0) makes
    a zero q give (½, ½)."""
    (q,) = args
    a = b.op("abs", (q,), VEC3)
    mx = b.op("max", (b.swizzle(a, 0), b.swizzle(a, 1)), FLOAT)
    xy, z = b.swizzle(q, 0, 1), b.swizzle(q, 2)
    sign = b.op("select_lt", (z, _k(b, 0.0), _k(b, -PROJECTIVE_LIMIT), _k(b, PROJECTIVE_LIMIT)), FLOAT)
    limited = b.mul(b.div(xy, mx), sign)
    inside = b.op("lt", (b.mul(b.swizzle(a, 2), _k(b, PROJECTIVE_LIMIT)), mx), BOOL)
    c = b.op("select", (inside, limited, b.div(xy, z)), VEC2)
    return b.add(b.mul(_k(b, 0.5), c), _k(b, 0.5))


composite("projective", "projective(q: vec3) -> vec2",
          """Projective mapping: `(u, v) = ½(q_x/q_z + 1, q_y/q_z + 1)`, a slide projector's texture coordinates.

`q` is the point in the projector's space, looking along +z (in front: q_z > 0). The perspective
divide `(u, v) = (q_x/q_z, q_y/q_z)` maps the frustum of 45° half-angle onto [−1, 1]², and the
max-axis normalisation `½(u_c/m_a + 1)` with `m_a = q_z` onto [0, 1]²: scale q's x and y to change
the field of view. Behind the projector (q_z < 0) the image appears again, mirrored through the
centre, as in any projective texturing; mask it with `q.z > 0` where that matters.

As q_z → 0 (points on the projector's own plane) the quotient grows without bound. It is kept
finite: where `|q_z|·2²⁴ < max(|q_x|, |q_y|)` the quotient is `(q_x, q_y)/max(|q_x|, |q_y|)·2²⁴`
with q_z's sign (+0 and −0 count as positive), which is q_z raised to 2⁻²⁴·max(|q_x|, |q_y|): so
|q_x/q_z| ≤ 2²⁴, continuously, without an underflow for tiny q. That changes only points within
about 6·10⁻⁸ rad of that plane, where a float32 coordinate has no fractional digits left anyway.
A zero q gives (½, ½).""",
          build=_projective, family=F, effect=PROJECTION)


# ================================================================ cube maps
def _cube_face(ev, r):
    return cube_face_coords(np.asarray(r, dtype=ev.dtype))


def _cube_face_d(d, node, dargs):
    """s' = ½(sc' − (sc/m)·m')/m with m = |ma|, and t' likewise, where (sc, tc, m) is the face's
    signed permutation of the direction, so (sc', tc', m') is the same permutation of its
    derivative; the face index is piecewise constant.  0 at the zero vector (a division by 0)."""
    (r,), (dr,) = node.args, dargs
    st = d.swizzle(node.id, 0, 1)
    face = d.swizzle(node.id, 2)
    x, y, z = (d.swizzle(dr, i) for i in range(3))
    nx, ny, nz = d.neg(x), d.neg(y), d.neg(z)
    rows = [(nz, ny, x), (z, ny, nx), (x, z, y), (x, nz, ny), (x, ny, z), (nx, ny, nz)]  # +X −X +Y −Y +Z −Z
    pick = d.op("construct", rows[5], VEC3)
    for k in range(4, -1, -1):
        pick = d.select_lt(face, _k(d, k + 0.5), d.op("construct", rows[k], VEC3), pick)
    a = d.op("abs", (r,), VEC3)
    m = d.op("max", (d.op("max", (d.swizzle(a, 0), d.swizzle(a, 1)), FLOAT), d.swizzle(a, 2)), FLOAT)
    q = d.sub(d.mul(_k(d, 2.0), st), _k(d, 1.0))  # (sc, tc)/m, from the result
    dst = d.div(d.mul(_k(d, 0.5), d.sub(d.swizzle(pick, 0, 1), d.mul(q, d.swizzle(pick, 2)))), m)
    return d.op("construct", (dst, _k(d, 0.0)), VEC3)


op("cube_face", "cube_face(dir: vec3) -> vec3",
   """Cube-map face and face coordinates of a direction, in GL's convention: `(s, t, face)`.

The major axis is the component of largest magnitude; `face` is 0…5 for +X −X +Y −Y +Z −Z (GL's
face order). From GL 4.6 table 8.19: +X: (sc, tc, ma) = (−z, −y, x); −X: (z, −y, x);
+Y: (x, z, y); −Y: (x, −z, y); +Z: (x, −y, z); −Z: (−x, −y, z); then
`s = ½(sc/|ma| + 1)`, `t = ½(tc/|ma| + 1)`, in [0, 1]. As in GL, t = 0 is the first row of the
face image as GL stores it, and the faces are seen from inside the cube.

Ties (edges |x| = |y|, corners |x| = |y| = |z|), which GL leaves to the implementation: z wins
over y and y over x (z when |z| ≥ max(|x|, |y|), else y when |y| ≥ |x|, else x), the rule of
Mesa's llvmpipe and of Direct3D 10; the face's sign is the major component's (a tie between +x
and −x is not possible). At a tie the two faces' coordinates meet, at s or t of 0 or 1. The zero
vector, a three-way tie, gives +Z at its centre: (½, ½, 4).""",
   numpy=_cube_face, glsl="tg_cube_face({dir})", helpers=("cube_face",), family=F,
   error=P.cube_face_error,
   derivative_doc=('`cube_face(r)`',
                   "`½(sc′ − (sc/m)·m′)/m` for s and t, with (sc, tc, m) the face's signed permutation of "
                   'r; the face index 0',
                   'the zero vector: 0; a change of face is a jump of the value only'),
   effect=PROJECTION,
   derivative=_cube_face_d)


# ================================================================ reflection
def _reflection(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    v, n = args
    m = b.op("normalize", (n,), VEC3)
    return b.op("sub", (b.mul(b.mul(_k(b, 2.0), b.dot(m, v)), m), v), VEC3)  # a vec3 whatever v's type


composite("reflection", "reflection(v: vec3, n: vec3) -> vec3",
          """The mirror direction `r = 2n(n·v) − v` of `v` about the normal `n` (v points away from the surface, towards the viewer).

`v` points from the surface towards the eye (the view direction); r points from the surface
towards what it reflects, the direction to look up with `latlong(r)` or `cube_face(r)`. This is
not GLSL's `reflect(I, N)`, which takes the incident direction I = −v:
`reflection(v, n) = reflect(−v, n)`. `n` is normalised first (the stable form), so it need not
have unit length; r has v's length. At grazing incidence (v ⟂ n) r = −v; a zero normal gives
r = −v too (no surface to mirror in).""",
          build=_reflection, family=F, effect=PROJECTION)


# ================================================================ box ("triplanar") mapping
def _dominant(b: NodeBuilder, n: int) -> tuple[int, int]:
    """Flags of the dominant axis of n (ties: z over y over x, as `cube_face`): (is z, y over x)."""
    a = b.op("abs", (n,), VEC3)
    ax, ay, az = (b.swizzle(a, i) for i in range(3))
    is_z = b.op("ge", (az, b.op("max", (ax, ay), FLOAT)), BOOL)
    return is_z, b.op("ge", (ay, ax), BOOL)


def _by_axis(b: NodeBuilder, n: int, x: int, y: int, z: int, t) -> int:
    """The value of n's dominant axis among ``x``, ``y``, ``z``."""
    is_z, y_over_x = _dominant(b, n)
    return b.op("select", (is_z, z, b.op("select", (y_over_x, y, x), t)), t)


def _triplanar_weights(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    """The deficit of a zero normal is 0 by texgraph's division (x / 0 = 0)."""
    n, blend = args
    hard = _by_axis(b, n, *(b.const(tuple(float(i == k) for i in range(3)), VEC3) for k in range(3)), VEC3)
    a = b.op("abs", (n,), VEC3)
    m = b.op("max", (b.op("max", (b.swizzle(a, 0), b.swizzle(a, 1)), FLOAT), b.swizzle(a, 2)), FLOAT)
    width = b.op("min", (blend, _k(b, 1.0)), FLOAT)
    t = b.op("clamp", (b.sub(_k(b, 1.0), b.div(b.div(b.sub(m, a), m), width)),
                       b.const(0.0, VEC3), b.const(1.0, VEC3)), VEC3)
    w = b.mul(b.mul(t, t), b.sub(_k(b, 3.0), b.mul(_k(b, 2.0), t)))
    soft = b.div(w, b.add(b.add(b.swizzle(w, 0), b.swizzle(w, 1)), b.swizzle(w, 2)))
    # `width > 0` is false for a NaN blend too: the hard choice.
    return b.op("select", (b.op("gt", (width, _k(b, 0.0)), BOOL), soft, hard), VEC3)


composite("triplanar_weights", "triplanar_weights(n: vec3, blend: float = 0.0) -> vec3",
          """Box-mapping weights of the x, y and z planes for a surface normal `n`: they sum to 1.

With `blend` ≤ 0 (the default) one weight is 1: the plane the surface is most parallel to, i.e.
the axis of n's largest |component|, ties going to z over y over x (as `cube_face` and `box_uv`).
With a blend width b in (0, 1] (larger values act as 1), every axis whose |nᵢ| is within the
fraction b of the largest joins in: with the deficit `dᵢ = (m − |nᵢ|)/m` (m = max|nⱼ|),
`wᵢ = h(clamp(1 − dᵢ/b, 0, 1))`, `h(t) = t²(3 − 2t)` (smooth), divided by their sum. The dominant
axis has dᵢ = 0 exactly, so the sum is at least 1 and the division is safe; at a tie the tied
planes share equally. The weights depend only on n's direction. A zero normal gives
(0, 0, 1) without a blend and (⅓, ⅓, ⅓) with one.

Sample a texture on each plane with `box_uv(p, n, plane: x)` (and y, z) and sum the three
results times these weights.""",
          build=_triplanar_weights, family=F, effect=PROJECTION)


def _box_uv(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    p, n = args
    x, y, z = (b.swizzle(p, i) for i in range(3))

    def face(axis: int, below: tuple[int, int], above: tuple[int, int]) -> int:
        # n's sign on the axis picks the side; +0 and −0 count as +.
        negative = b.op("lt", (b.swizzle(n, axis), _k(b, 0.0)), BOOL)
        return b.op("select", (negative, b.op("construct", below, VEC2), b.op("construct", above, VEC2)), VEC2)

    faces = {"x": lambda: face(0, (z, y), (b.neg(z), y)),
             "y": lambda: face(1, (x, z), (x, b.neg(z))),
             "z": lambda: face(2, (b.neg(x), y), (x, y))}
    plane = node.attr("plane")
    if plane != "dominant":
        return faces[plane]()
    return _by_axis(b, n, faces["x"](), faces["y"](), faces["z"](), VEC2)


composite("box_uv", "box_uv(p: P, n: vec3, plane: enum(dominant|x|y|z) = dominant) -> vec2",
          """Box ("triplanar") mapping: the planar uv of `p` on one of the three axis planes, chosen by the normal `n`.

Each face of an axis-aligned box gets p's two other coordinates, oriented so that the texture
reads unmirrored seen from outside (looking along −n), v up on the side faces:
+X: (−z, y); −X: (z, y); +Y: (x, −z); −Y: (x, z); +Z: (x, y); −Z: (−x, y). With
`plane: dominant` (the default) the face is the one the surface is most parallel to, the axis of
n's largest |component| with ties going to z over y over x (as `cube_face`), a hard choice. With
`plane: x`, `y` or `z` the plane is fixed and n's sign on that axis picks the side (+0 and −0
count as +): the three uv's that `triplanar_weights` blends. One unit of p is one repeat.""",
          build=_box_uv, family=F, effect=PROJECTION)


# ================================================================ seams
def _tarini(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    u, w0, w1 = args
    shifted = b.sub(b.op("fract", (b.add(u, _k(b, 0.5)),), FLOAT), _k(b, 0.5))
    return b.op("select", (b.op("le", (w0, w1), BOOL), b.op("fract", (u,), FLOAT), shifted), FLOAT)


composite("tarini", "tarini(u: float, w0: float, w1: float) -> float",
          """Tarini's seam fix: `fract(u)` where `w0 ≤ w1`, else `fract(u + ½) − ½`, per pixel.

The two candidates are the same coordinate modulo 1, so a repeating texture shows the same
texel; but `fract(u)` jumps by 1 at u ≡ 0 (the seam of `cylindrical`, `spherical` and `latlong`)
and `fract(u + ½) − ½` at u ≡ ½. Given `w0` and `w1`, the footprints of the two candidates
(|Δu| between neighbouring pixels, as hardware `fwidth` measures them), the one that does not
jump within the pixel has the smaller footprint; taking it keeps the mip level from jumping to
the coarsest level along the seam (M. Tarini, "Cylindrical and toroidal parameterizations
without vertex seams", JGT 2012). On a tie the plain `fract(u)` is taken.

texgraph's own derivatives (`dx`, `dy`, `filterwidth`) are analytic: they do not see the jump,
so the footprint of `spherical(p).x` is already small along the seam and needs no fix. This op
is for footprints measured between pixels. Its derivative is u's.""",
          build=_tarini, family=F, effect=PROJECTION)
