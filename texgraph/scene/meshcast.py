"""The CPU mesh pass: the G-buffer of placed triangle meshes by ray casting, in float64.

:func:`cast` finds, for every ray, the nearest triangle hit with t > ``T_MIN`` over all meshes,
then intersects the ray with that triangle once more in the mesh's object space (the inverse of
its matrix; the direction is not renormalised, so t stays the world distance) with Möller–Trumbore
and fills the G-buffer (``KEYS``, float32, ``(P, C)``).  :mod:`.meshgl` produces the same keys by
rasterising, with the same formulas in its fragment shader.

The search is culled, not brute force over every pair: rays are ordered along a Morton curve of
their origin and direction, cut into groups of ``GROUP`` rays, each group bounded by a cone (apex
ball of radius r_o, half-angle α); a triangle is tested against a group only when its world
bounding sphere meets the cone widened by ``SLACK`` radians plus an eighth of the group's own
spread (a group spans about √GROUP = 16 rays across, so that is about the spacing of two rays).

Edge margin (key ``mesh_margin``, ``(P, 2)``: signed distance, ray parameter).  Rasterisation
decides coverage from float32, fixed-point-snapped screen positions; the ray cast decides it in
float64.  The two may disagree only where the ray passes close to a triangle edge that could be
visible.  For a ray and a triangle whose plane it crosses at t_k > T_MIN, the distance between
the ray and each edge line, measured perpendicular to both (for unit D, edge direction ê, unit
plane normal n̂ and barycentric b of the opposite corner with altitude h: b·h·|D·n̂|/√(1−(D·ê)²)),
is signed positive on the triangle's side; the triangle's value is the least of its three (its
magnitude never exceeds the true distance from the ray to the triangle's boundary).  The pixel's
margin is the least magnitude over the triangles crossed no farther than the hit (all of them
for a miss), with the sign + for a hit and − for a miss, together with the t_k where it was
found.  Margins are exact while smaller than the culling's widening (about a pixel, and at least
``SLACK``·t); beyond that they may be larger than the true distance (a culled triangle
contributes nothing), and +inf or -inf when no triangle was near.  :func:`margin_pixels` turns a
margin into screen pixels for a camera; a pixel is flagged (its coverage may legitimately differ
between the paths) when that is below ``FLAG_PIXELS``.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .camera import Camera
from .mesh import Mesh, constants, orthonormal_basis, tangents as mesh_tangents

T_MIN = 1e-4
GROUP = 256  # rays per culling group
SLACK = 1e-3  # radians added to each group's cone
CHUNK = 4096  # candidate triangles per pass over a group (bounds the (GROUP, CHUNK) temporaries)
# Rasterisers snap window coordinates to 1/256 pixel (8 sub-pixel bits: llvmpipe, D3D10-class
# GPUs), so a vertex moves by at most √2/512 ≈ 0.0028 pixel and so does any point of an edge;
# flag five times that.  (Measured on llvmpipe: every disagreement lies within 0.0017 pixel.)
# A rasteriser with fewer sub-pixel bits (Vulkan allows 4) needs 2^(8 - bits) times more.
FLAG_PIXELS = 1.0 / 64

KEYS: dict[str, int] = {
    "mesh_hit": 4, "mesh_position": 3, "mesh_object_position": 3, "mesh_normal": 3,
    "mesh_face_normal": 3, "mesh_uv": 2, "mesh_grad_u": 3, "mesh_grad_v": 3,
}
TANGENT_KEY = ("mesh_tangent", 4)


@dataclass(frozen=True, eq=False)
class PlacedMesh:
    """A mesh in the scene: ``matrix`` is the 4x4 affine object-to-world matrix (column
    vectors), ``index`` the scene object index written into ``mesh_hit``."""

    mesh: Mesh
    matrix: np.ndarray
    index: int


def inverse(pm: PlacedMesh) -> np.ndarray:
    """The world-to-object matrix of ``pm``; a ValueError for a singular or non-finite matrix
    (scenes reject zero-size placements before they get here)."""
    m = np.asarray(pm.matrix, np.float64)
    if m.shape != (4, 4) or not np.isfinite(m).all() or abs(np.linalg.det(m[:3, :3])) < 1e-300:
        raise ValueError(f"the matrix of scene object {pm.index} is not an invertible affine 4x4 matrix")
    return np.linalg.inv(m)


def keys(tangents: bool = False) -> dict[str, int]:
    """The G-buffer keys and their channel counts."""
    return {**KEYS, TANGENT_KEY[0]: TANGENT_KEY[1]} if tangents else dict(KEYS)


def margin_pixels(margin: np.ndarray, camera: Camera, height: int) -> np.ndarray:
    """The edge margin ``(P, 2)`` of :func:`cast` in screen pixels (signed), for ``camera`` and an
    image ``height`` pixels high.  For a perspective camera the distance is divided by t (an angle)
    and by the angle of a pixel at the screen's centre, where pixels are widest: it never
    overstates the margin elsewhere on the screen."""
    d, t = margin[:, 0].astype(np.float64), margin[:, 1].astype(np.float64)
    if camera.kind == "perspective":
        with np.errstate(divide="ignore", invalid="ignore"):
            px = d / np.where(t > 0, t, np.inf) * (height / (2 * camera.tan_half))
        return np.where(np.isinf(d), d, px)
    return d * (height / camera.height)


# ---------------------------------------------------------------------------------------------
# The search: nearest hit and edge margin


@dataclass
class _World:
    """Every placed triangle in world space (shifted by ``shift`` for precision), with the
    products the pair tests need."""

    mesh_of: np.ndarray  # (N,) which placed mesh
    tri_of: np.ndarray  # (N,) which triangle of it
    shift: np.ndarray
    center: np.ndarray  # bounding spheres
    radius: np.ndarray
    normal: np.ndarray  # cross(e1, e2), unnormalised
    e1: np.ndarray
    e2: np.ndarray
    c1: np.ndarray  # cross(e2, p0)
    c2: np.ndarray  # cross(p0, e1)
    pn: np.ndarray  # p0 · normal
    unit_n: np.ndarray
    edges: tuple[np.ndarray, np.ndarray, np.ndarray]  # unit edge opposite corner 0, 1, 2
    heights: np.ndarray  # (N, 3) altitude from each corner


def _world(placed: list[PlacedMesh]) -> _World:
    parts = []
    for j, pm in enumerate(placed):
        c = constants(pm.mesh)
        m = np.asarray(pm.matrix, np.float64)
        a, b = m[:3, :3], m[:3, 3]
        parts.append((np.full(pm.mesh.count, j), np.arange(pm.mesh.count), c.p0 @ a.T + b, c.e1 @ a.T, c.e2 @ a.T))
    mesh_of, tri_of, p0, e1, e2 = (np.concatenate(x) for x in zip(*parts))
    lo = np.minimum(p0, np.minimum(p0 + e1, p0 + e2)).min(axis=0)
    hi = np.maximum(p0, np.maximum(p0 + e1, p0 + e2)).max(axis=0)
    shift = (lo + hi) / 2
    p0 = p0 - shift
    center = p0 + (e1 + e2) / 3
    radius = np.sqrt(np.max([np.einsum("ij,ij->i", q - center, q - center) for q in (p0, p0 + e1, p0 + e2)], axis=0))
    n = np.cross(e1, e2)
    area2 = np.linalg.norm(n, axis=1)
    edge = [e2 - e1, e2, e1]
    lengths = np.stack([np.linalg.norm(e, axis=1) for e in edge], axis=1)
    return _World(mesh_of, tri_of, shift, center, radius, n, e1, e2, np.cross(e2, p0), np.cross(p0, e1),
                  np.einsum("ij,ij->i", p0, n), n / area2[:, None],
                  tuple(e / lengths[:, k:k + 1] for k, e in enumerate(edge)), area2[:, None] / lengths)


def _morton_order(o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """An ordering of the rays along a 4D Morton curve (12 bits a coordinate) of their origin and
    direction, both projected on the plane across the mean direction (the direction gnomonically,
    which keeps a perspective camera's pixel grid straight), so that consecutive rays are
    neighbours."""
    axis = d.sum(axis=0)
    axis = axis / n if (n := np.linalg.norm(axis)) > 0 else np.array([0.0, 0.0, 1.0])
    b1 = orthonormal_basis(axis)
    b2 = np.cross(axis, b1)
    along = d @ axis
    g = np.where(np.abs(along) > 1e-3, along, 1e-3)[:, None]
    coords = [o @ b1, o @ b2, (d @ b1) / g[:, 0], (d @ b2) / g[:, 0]]
    key = np.zeros(len(o), np.uint64)
    bits = 12
    for k, c in enumerate(coords):
        lo, span = c.min(), np.ptp(c)
        q = np.zeros(len(o), np.uint64) if not span > 0 else \
            np.minimum((c - lo) / span * 2**bits, 2**bits - 1).astype(np.uint64)
        for bit in range(bits):
            key |= ((q >> np.uint64(bit)) & np.uint64(1)) << np.uint64(4 * bit + k)
    return np.argsort(key, kind="stable")


def _candidates(w: _World, o: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Indices of the triangles whose bounding sphere meets the group's widened cone."""
    oc = o.mean(axis=0)
    ro = np.sqrt(np.max(np.einsum("ij,ij->i", o - oc, o - oc)))
    a = d.sum(axis=0)
    a /= np.linalg.norm(a)
    alpha = np.arccos(np.clip(np.min(d @ a), -1.0, 1.0))
    v = w.center - oc
    dist = np.linalg.norm(v, axis=1)
    reach = w.radius + ro * 1.125
    with np.errstate(divide="ignore", invalid="ignore"):
        angle = np.arccos(np.clip(v @ a / dist, -1.0, 1.0))
        near = angle <= alpha * 1.125 + SLACK + np.arcsin(np.clip(reach / dist, 0.0, 1.0))
    return np.nonzero((dist <= reach) | near)[0]


def _pairs(w: _World, k: np.ndarray, o: np.ndarray, d: np.ndarray):
    """t, u, v (ray × triangle, Möller–Trumbore's quantities written as products of the ray's
    Plücker coordinates with per-triangle vectors, so that they are matrix products)."""
    m = np.cross(o, d)
    det = -(d @ w.normal[k].T)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        u = (m @ w.e2[k].T - d @ w.c1[k].T) * inv
        v = (-(m @ w.e1[k].T) - d @ w.c2[k].T) * inv
        t = (o @ w.normal[k].T - w.pn[k]) * inv
    ok = np.isfinite(t) & (t > T_MIN)
    return t, u, v, ok


def _margins(w: _World, k: np.ndarray, d: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Signed distance from each ray to the nearest edge line of each triangle (see the module
    docstring), ``(R, K)``."""
    cos_n = np.abs(d @ w.unit_n[k].T)
    best = np.full(u.shape, np.inf)
    with np.errstate(invalid="ignore", over="ignore"):
        for b, e, h in zip((1.0 - u - v, u, v), w.edges, w.heights[k].T):
            c = d @ e[k].T
            best = np.minimum(best, b * h * cos_n / np.sqrt(np.maximum(1.0 - c * c, 1e-300)))
    return best


def _search(w: _World, o: np.ndarray, d: np.ndarray):
    """For every ray: the nearest hit (index into ``w``, or -1) and its edge margin."""
    P = len(o)
    hit = np.full(P, -1, np.int64)
    tbest = np.full(P, np.inf)
    margin = np.full(P, np.inf)
    mt = np.zeros(P)
    order = _morton_order(o, d)
    for start in range(0, P, GROUP):
        g = order[start:start + GROUP]
        og, dg = o[g], d[g]
        cand = _candidates(w, og, dg)
        if len(cand) == 0:
            continue
        chunks = [cand[i:i + CHUNK] for i in range(0, len(cand), CHUNK)]
        kept = []
        th = np.full(len(g), np.inf)
        hi = np.full(len(g), -1, np.int64)
        for k in chunks:  # pass 1: the nearest hit
            t, u, v, ok = _pairs(w, k, og, dg)
            with np.errstate(invalid="ignore"):  # NaN u, v (rays parallel to a plane) fail the test
                inside = ok & (u >= 0) & (v >= 0) & (u + v <= 1)
            tt = np.where(inside, t, np.inf)
            j = np.argmin(tt, axis=1)
            tj = tt[np.arange(len(g)), j]
            better = tj < th
            th, hi = np.where(better, tj, th), np.where(better, k[j], hi)
            kept.append((k, t, u, v, ok) if len(chunks) == 1 else (k,))
        mg = np.full(len(g), np.inf)
        mtg = np.zeros(len(g))
        for item in kept:  # pass 2: the margin over the triangles crossed no farther than the hit
            k, t, u, v, ok = item if len(item) == 5 else (item[0], *_pairs(w, item[0], og, dg))
            near = ok & (t <= th[:, None] * (1 + 1e-9))
            cols = np.nonzero(near.any(axis=0))[0]  # most triangles lie behind every hit
            if len(cols) == 0:
                continue
            k, t, near = k[cols], t[:, cols], near[:, cols]
            s = np.where(near, np.abs(_margins(w, k, dg, u[:, cols], v[:, cols])), np.inf)
            j = np.argmin(s, axis=1)
            sj = s[np.arange(len(g)), j]
            better = sj < mg
            mg, mtg = np.where(better, sj, mg), np.where(better, t[np.arange(len(g)), j], mtg)
        hit[g], tbest[g], margin[g], mt[g] = hi, th, mg, mtg
    signed = np.where(hit >= 0, margin, -margin)
    return hit, np.stack([signed, mt], axis=1)


# ---------------------------------------------------------------------------------------------
# The G-buffer


def _unit(x: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """normalize(x), or ``fallback`` where |x| < 1e-6 (the GLSL uses the same rule)."""
    n = np.linalg.norm(x, axis=1, keepdims=True)
    return np.where(n >= 1e-6, x / np.where(n > 0, n, 1.0), fallback)


def cast(placed: list[PlacedMesh], origins: np.ndarray, dirs: np.ndarray,
         tangents: bool = False) -> dict[str, np.ndarray]:
    """The mesh G-buffer for rays ``origins`` + t·``dirs`` (unit directions, ``(P, 3)``): every
    key of :func:`keys` as float32 ``(P, C)``, plus ``mesh_margin`` (see the module docstring)."""
    o = np.ascontiguousarray(origins, np.float64).reshape(-1, 3)
    d = np.ascontiguousarray(np.broadcast_to(dirs, o.shape), np.float64)
    P = len(o)
    out = {name: np.zeros((P, c)) for name, c in keys(tangents).items()}
    out["mesh_hit"][:, 1:3] = -1
    margin = np.stack([np.full(P, -np.inf), np.zeros(P)], axis=1)
    placed = [pm for pm in placed if pm.mesh.count]
    for pm in placed:
        inverse(pm)
    if placed and P:
        w = _world(placed)
        hit, margin = _search(w, o - w.shift, d)
        for j, pm in enumerate(placed):
            sel = np.nonzero((hit >= 0) & (w.mesh_of[np.maximum(hit, 0)] == j))[0]
            if len(sel):
                _fill(out, sel, pm, w.tri_of[hit[sel]], o[sel], d[sel], tangents)
    result = {name: a.astype(np.float32) for name, a in out.items()}
    result["mesh_margin"] = margin.astype(np.float32)
    return result


def _fill(out: dict[str, np.ndarray], sel: np.ndarray, pm: PlacedMesh, tri: np.ndarray,
          o: np.ndarray, d: np.ndarray, tangents: bool) -> None:
    """Möller–Trumbore in object space for the chosen triangles, then the interpolated values."""
    inv = inverse(pm)
    oo = o @ inv[:3, :3].T + inv[:3, 3]
    do = d @ inv[:3, :3].T
    c = constants(pm.mesh)
    p0, e1, e2 = c.p0[tri], c.e1[tri], c.e2[tri]
    pvec = np.cross(do, e2)
    det = np.einsum("ij,ij->i", e1, pvec)
    r = 1.0 / det
    tvec = oo - p0
    u = np.einsum("ij,ij->i", tvec, pvec) * r
    qvec = np.cross(tvec, e1)
    v = np.einsum("ij,ij->i", do, qvec) * r
    t = np.einsum("ij,ij->i", e2, qvec) * r
    b = np.stack([1.0 - u - v, u, v], axis=1)[:, :, None]

    out["mesh_hit"][sel] = np.stack([t, np.full(len(t), float(pm.index)), tri.astype(np.float64), np.ones(len(t))], 1)
    out["mesh_position"][sel] = o + t[:, None] * d
    out["mesh_object_position"][sel] = p0 + u[:, None] * e1 + v[:, None] * e2
    fn = c.face_normal[tri]
    n = _unit((b * pm.mesh.normals[tri]).sum(axis=1), fn)
    out["mesh_normal"][sel] = n
    out["mesh_face_normal"][sel] = fn
    if pm.mesh.uvs is not None:
        out["mesh_uv"][sel] = (b * pm.mesh.uvs[tri]).sum(axis=1)
        out["mesh_grad_u"][sel] = c.grad_u[tri]
        out["mesh_grad_v"][sel] = c.grad_v[tri]
    if tangents:
        tc = (b * mesh_tangents(pm.mesh)[tri]).sum(axis=1)
        tt = tc[:, :3] - n * np.einsum("ij,ij->i", n, tc[:, :3])[:, None]
        out["mesh_tangent"][sel] = np.concatenate(
            [_unit(tt, orthonormal_basis(n)), np.where(tc[:, 3:] >= 0, 1.0, -1.0)], axis=1)
