"""Displacement: an object's surface tessellated, its vertices moved along the normal by a height
graph, and its normals recomputed from the moved surface (docs/relief.md, "Displacement").

    base surface ──tessellate──▶ triangle soup with uv and normals (primitives: their own grid;
        meshes: each triangle cut into N² by a barycentric grid) ──refine──▶ edges longer than
        `edge_pixels` on screen split at their midpoints (red–green, up to ADAPTIVE_LEVELS passes)
        ──heights──▶ h at every distinct vertex: the interpreter (float32) on the CPU, the height's
        GLSL in a vertex stage (transform feedback) on GL ──displace──▶ p' = p + s·h·n
        ──normals──▶ area-weighted face normals summed per vertex ──▶ a :class:`Mesh` both mesh
        passes treat like any other

Only an object with a ``displacement`` gets any of this: the scene graph of a scene without one
holds no displacement node and the GL mesh pass compiles no vertex stage (``--explain`` names the
effect and the declaration that needs it).
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from ..ir import Graph
from ..passes import cse, derive, expand, fold, prune
from .camera import Camera
from .mesh import Mesh, _degenerate

MAX_TESSELLATION = 64  # segments per edge of a uniform tessellation
MAX_TRIANGLES = 1_000_000  # triangles of one displaced object (uniform: a diagnostic; adaptive: refinement stops)
ADAPTIVE_LEVELS = 8  # passes of edge splitting at most
PRIMITIVE_TESSELLATION = 16  # a displaced primitive's segments per unit grid edge when none is given
HEIGHT = "height"  # the output of a compiled height graph
# The inputs a height graph may read at a vertex (the others are a pixel's: view, eye space, tangents).
VERTEX_INPUTS = ("uv", "position", "normal", "world_position", "world_normal")


@dataclass(frozen=True)
class Displacement:
    """An object's ``displacement:`` arguments (texgraph/lang/scene.py checks them)."""

    output: str  # the file graph's output holding the height (``<object>.displacement``)
    scale: float
    tessellation: int  # segments per edge (uniform)
    edge_pixels: float | None  # adaptive bound on an edge's projected length; None: uniform only
    span: object = None  # the height expression's place (``--explain``)


def output_name(obj: str) -> str:
    """The graph output carrying object ``obj``'s height until the scene pass (dotted: no source
    output can take it)."""
    return f"{obj}.displacement"


def compile_height(src: Graph, output: str) -> Graph:
    """The optimised graph of one height output (``HEIGHT``), as the pipeline's passes make it."""
    g = src.rebuild(list(src.nodes), {n.id: n.id for n in src.nodes})
    g.outputs = {HEIGHT: src.outputs[output]}
    g.output_spans = {HEIGHT: src.output_spans.get(output)}
    g.scene = None
    for run in (expand.run, derive.run, fold.run, cse.run, prune.run):
        g = run(g)
    return g


# ---------------------------------------------------------------------------------------------
# Soups: (T, 3, 3) positions, (T, 3, 2) uvs, (T, 3, 3) normals, in float64


@dataclass
class Soup:
    p: np.ndarray
    uv: np.ndarray | None
    n: np.ndarray
    # The primitive's curved surface, onto which refinement puts its midpoints: ("sphere", r) or
    # ("cylinder", r); None where every edge lies on the surface (a plane, a box, a mesh).
    curved: tuple[str, float] | None = None

    @property
    def count(self) -> int:
        return len(self.p)


def _grid(fn, nu: int, nv: int, periodic_u: bool = False) -> Soup:
    """Triangles of the (nu × nv)-cell grid of ``fn(u, v) -> (p, uv, n)`` over the unit square,
    two per cell, wound so that cross(e1, e2) points along the normal.  With ``periodic_u`` the
    last column's points are the first's (bit for bit: a closed seam)."""
    us = np.arange(nu + 1) / nu
    vs = np.arange(nv + 1) / nv
    uu, vv = np.meshgrid(us, vs, indexing="ij")
    p, uv, n = fn(uu, vv)
    if periodic_u:
        p[-1], n[-1] = p[0], n[0]
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    i, j = i.ravel(), j.ravel()
    quads = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
    tris = [(quads[0], quads[1], quads[2]), (quads[0], quads[2], quads[3])]
    idx = [np.stack([np.stack(c) for c in t], axis=0) for t in tris]  # (3 corners, 2, cells)
    cells = np.concatenate(idx, axis=2)  # (3, 2, T)
    a, b = cells[:, 0].T, cells[:, 1].T  # (T, 3)
    return _oriented(Soup(p[a, b], uv[a, b], n[a, b]))


def _oriented(s: Soup) -> Soup:
    """Each triangle wound so that its face normal agrees with its corners' mean normal."""
    c = np.cross(s.p[:, 1] - s.p[:, 0], s.p[:, 2] - s.p[:, 0])
    flip = np.einsum("ij,ij->i", c, s.n.sum(axis=1)) < 0
    order = np.where(flip[:, None], [0, 2, 1], [0, 1, 2])
    rows = np.arange(s.count)[:, None]
    return Soup(s.p[rows, order], None if s.uv is None else s.uv[rows, order], s.n[rows, order], s.curved)


def _concat(parts: list[Soup]) -> Soup:
    return Soup(np.concatenate([s.p for s in parts]), np.concatenate([s.uv for s in parts]),
                np.concatenate([s.n for s in parts]), parts[0].curved)


def _onto(curved: tuple[str, float], p: np.ndarray, n: np.ndarray, a: np.ndarray,
          b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The midpoint ``p`` (normal ``n``) of the edge from ``a`` to ``b`` put onto the primitive's
    curved surface: radially onto a sphere, its normal the radial one; onto a cylinder's circle
    (y kept) where both ends are on it, the side's normal radial (a cap keeps its own).  A
    function of the ends alone, so that two triangles sharing an edge move its midpoint alike."""
    kind, r = curved
    if kind == "sphere":
        q = _unit(p, n)
        return q * r, q
    ring = [np.hypot(x[:, 0], x[:, 2]) for x in (a, b, p)]
    on = (np.abs(ring[0] - r) <= 1e-9 * r) & (np.abs(ring[1] - r) <= 1e-9 * r) & (ring[2] > 0)
    scale = np.where(on, r / np.where(ring[2] > 0, ring[2], 1.0), 1.0)
    moved = p * np.stack([scale, np.ones_like(scale), scale], axis=-1)
    side = on & (np.abs(n[:, 1]) < 0.5)
    radial = moved * np.array([1.0, 0.0, 1.0]) / r
    return moved, np.where(side[:, None], radial, n)


def primitive_soup(shape: str, size: tuple[float, ...], n: int) -> Soup:
    """A primitive's surface as a triangle grid with the scene's own uv and normal at every vertex
    (docs/scenes.md's table): plane n×n cells, sphere 2n around × n pole to pole, box n×n per
    face, cylinder 2n around × n up the side and n rings × 2n on each cap."""
    if shape == "plane":
        w, d = size

        def plane(u, v):
            x, z = (u - 0.5) * w, (0.5 - v) * d
            p = np.stack([x, np.zeros_like(x), z], axis=-1)
            return p, np.stack([u, v], axis=-1), np.broadcast_to([0.0, 1.0, 0.0], p.shape).copy()
        return _grid(plane, n, n)
    if shape == "sphere":
        (r,) = size

        def sphere(u, v):
            lam, phi = 2 * np.pi * (u - 0.5), np.pi * (v - 0.5)
            cp = np.where((v == 0) | (v == 1), 0.0, np.cos(phi))  # the poles exactly on the axis
            q = np.stack([np.sin(lam) * cp, np.where(v == 0, -1.0, np.where(v == 1, 1.0, np.sin(phi))),
                          np.cos(lam) * cp], axis=-1)
            return q * r, np.stack([u, v], axis=-1), q
        return replace(_grid(sphere, 2 * n, n, periodic_u=True), curved=("sphere", r))
    if shape == "box":
        half = np.asarray(size) / 2
        parts = []
        for axis in range(3):
            for sign in (-1.0, 1.0):
                a1, a2 = [k for k in range(3) if k != axis]

                def face(u, v, axis=axis, sign=sign, a1=a1, a2=a2):
                    p = np.zeros(u.shape + (3,))
                    p[..., axis] = sign * half[axis]
                    p[..., a1] = (u - 0.5) * 2 * half[a1]
                    p[..., a2] = (v - 0.5) * 2 * half[a2]
                    nrm = np.zeros_like(p)
                    nrm[..., axis] = sign
                    return p, _box_uv(p / (2 * half) + 0.5, axis, sign), nrm
                parts.append(_grid(face, n, n))
        return _concat(parts)
    if shape == "cylinder":
        r, h = size

        def side(u, v):
            lam = 2 * np.pi * (u - 0.5)
            q = np.stack([np.sin(lam), np.zeros_like(u), np.cos(lam)], axis=-1)
            p = q * r
            p[..., 1] = (v - 0.5) * h
            return p, np.stack([u, v], axis=-1), q
        parts = [_grid(side, 2 * n, n, periodic_u=True)]
        for sign in (-1.0, 1.0):
            def cap(u, v, sign=sign):
                lam = 2 * np.pi * (u - 0.5)
                rho = np.where(v == 0, 0.0, v * r)
                p = np.stack([np.sin(lam) * rho, np.full_like(u, sign * h / 2), np.cos(lam) * rho], axis=-1)
                uv = np.stack([p[..., 0] / (2 * r) + 0.5, 0.5 - p[..., 2] / (2 * r)], axis=-1)
                return p, uv, np.broadcast_to([0.0, sign, 0.0], p.shape).copy()
            parts.append(_grid(cap, 2 * n, n, periodic_u=True))
        return replace(_concat(parts), curved=("cylinder", r))
    raise ValueError(f"no tessellation for a {shape}")


def _box_uv(local: np.ndarray, axis: int, sign: float) -> np.ndarray:
    """``box_uv``'s face uv of a local point in [0, 1]³ (texgraph/ops/mapping.py)."""
    x, y, z = local[..., 0], local[..., 1], local[..., 2]
    faces = {(0, -1.0): (z, y), (0, 1.0): (-z, y), (1, -1.0): (x, z), (1, 1.0): (x, -z),
             (2, -1.0): (-x, y), (2, 1.0): (x, y)}
    return np.stack(faces[(axis, sign)], axis=-1)


def mesh_soup(mesh: Mesh, n: int) -> Soup:
    """Every triangle of ``mesh`` cut into n² by the barycentric grid (i, j, k)/n, i + j + k = n.
    A point is (i·a + j·b + k·c)/n with the weights of the corners in order, so a point on an edge
    two triangles share is the same float64 number in both (a zero term adds nothing exactly, and
    the sum of the other two is commutative): the tessellation has no cracks."""
    p, uv, nr = mesh.positions, mesh.uvs, mesh.normals
    if n == 1:
        return Soup(np.array(p), None if uv is None else np.array(uv), np.array(nr))
    corners = []  # (i, j, k) of each sub-triangle's corners
    for i in range(n):
        for j in range(n - i):
            k = n - i - j
            corners.append(((i, j, k), (i + 1, j, k - 1), (i, j + 1, k - 1)))
            if k >= 2:
                corners.append(((i + 1, j, k - 1), (i + 1, j + 1, k - 2), (i, j + 1, k - 1)))
    w = np.asarray(corners, np.float64)  # (S, 3, 3): sub-triangle, corner, weight of a, b, c

    def interp(x: np.ndarray) -> np.ndarray:  # (T, 3, C) → (T·S, 3, C)
        out = ((w[None, :, :, 0, None] * x[:, None, None, 0] + w[None, :, :, 1, None] * x[:, None, None, 1])
               + w[None, :, :, 2, None] * x[:, None, None, 2]) / n
        return out.reshape(-1, 3, x.shape[-1])
    normals = interp(nr)
    return Soup(interp(p), None if uv is None else interp(uv), _unit(normals))


def _unit(x: np.ndarray, fallback: np.ndarray | None = None) -> np.ndarray:
    length = np.linalg.norm(x, axis=-1, keepdims=True)
    ok = length > 1e-300
    fb = fallback if fallback is not None else np.broadcast_to([0.0, 0.0, 1.0], x.shape)
    return np.where(ok, x / np.where(ok, length, 1.0), fb)


# ---------------------------------------------------------------------------------------------
# Adaptive refinement


def screen_points(points: np.ndarray, matrix: np.ndarray, camera: Camera, height: int) -> tuple[np.ndarray, np.ndarray]:
    """Object points ``(..., 3)`` in screen pixels ``(..., 2)`` for an image ``height`` pixels high,
    and whether each lies in front of the camera."""
    m = np.asarray(matrix, np.float64)
    q = points @ m[:3, :3].T + m[:3, 3] - np.asarray(camera.eye, np.float64)
    r, u, f = camera.frame()
    x, y, z = q @ r, q @ u, q @ f
    if camera.kind == "perspective":
        k = height / (2 * camera.tan_half)
        front = z > 1e-9
        zz = np.where(front, z, 1.0)
        return np.stack([x / zz * k, y / zz * k], axis=-1), front
    k = height / camera.height
    return np.stack([x * k, y * k], axis=-1), np.ones(z.shape, bool)


def edge_pixels(s: Soup, matrix: np.ndarray, camera: Camera, height: int) -> np.ndarray:
    """Each triangle's three edges' projected lengths in pixels ``(T, 3)`` (edge k from corner k to
    corner k+1), 0 for an edge with an end behind the camera; symmetric in its two ends."""
    xy, front = screen_points(s.p, matrix, camera, height)
    out = np.zeros((s.count, 3))
    for k in range(3):
        a, b = k, (k + 1) % 3
        d = np.linalg.norm(xy[:, a] - xy[:, b], axis=-1)
        out[:, k] = np.where(front[:, a] & front[:, b], d, 0.0)
    return out


def refine(s: Soup, matrix: np.ndarray, camera: Camera, height: int, bound: float,
           levels: int = ADAPTIVE_LEVELS, budget: int = MAX_TRIANGLES) -> tuple[Soup, int]:
    """Split at its midpoint every edge longer than ``bound`` pixels on screen, triangles split
    red–green (1 edge: 2 triangles, 2: 3, 3: 4), repeated until none is longer, ``levels`` passes
    are done or another pass would pass ``budget`` triangles.  The decision and the midpoint
    ((a + b)/2) depend only on an edge's two ends, so two triangles sharing an edge split it
    alike: no T-junctions.  Returns the refined soup and the passes made."""
    done = 0
    for _ in range(levels):
        split = edge_pixels(s, matrix, camera, height) > bound
        count = split.sum(axis=1)
        if not count.any() or s.count + int(count.sum()) > budget:
            break
        s = _split(s, split)
        done += 1
    return s, done


def _split(s: Soup, split: np.ndarray) -> Soup:
    # Rotate each triangle so that its split edges come first (0 → edge 0; 1 → edges 0, 1 ...), in
    # the patterns below; the corner order (and so the winding) is kept.
    T = s.count
    rot = np.zeros(T, np.int64)
    c = split.sum(axis=1)
    for r in (1, 2):
        rolled = np.roll(split, -r, axis=1)
        better = ((c == 1) & rolled[:, 0] & ~split[:, 0]) | ((c == 2) & rolled[:, 0] & rolled[:, 1] &
                                                            ~(split[:, 0] & split[:, 1]))
        rot = np.where(better & (rot == 0), r, rot)
    order = (np.arange(3)[None, :] + rot[:, None]) % 3
    rows = np.arange(T)[:, None]
    fields = [x[rows, order] if x is not None else None for x in (s.p, s.uv, s.n)]
    out: list[list[np.ndarray]] = [[], [], []]
    for kind, patterns in ((0, [(0, 1, 2)]), (1, [(0, 3, 2), (3, 1, 2)]),
                           (2, [(3, 1, 4), (0, 3, 4), (0, 4, 2)]),
                           (3, [(0, 3, 5), (3, 1, 4), (5, 4, 2), (3, 4, 5)])):
        sel = c == kind
        if not sel.any():
            continue
        v = [x[sel] if x is not None else None for x in fields]
        mids = [None if x is None else [(x[:, k] + x[:, (k + 1) % 3]) * 0.5 for k in range(3)] for x in v]
        mids[2] = [_unit(m, v[2][:, k]) for k, m in enumerate(mids[2])]
        if s.curved is not None:  # on the surface, not on the chord of the cut that came before
            for k in range(3):
                mids[0][k], mids[2][k] = _onto(s.curved, mids[0][k], mids[2][k], v[0][:, k], v[0][:, (k + 1) % 3])
        for f, x in enumerate(v):
            if x is None:
                continue
            pts = np.concatenate([x, np.stack(mids[f], axis=1)], axis=1)  # corners 0-2, midpoints 3-5
            out[f].append(np.concatenate([pts[:, list(p)] for p in patterns]))
    return Soup(np.concatenate(out[0]), np.concatenate(out[1]) if s.uv is not None else None, np.concatenate(out[2]),
                s.curved)


# ---------------------------------------------------------------------------------------------
# Heights and the displaced mesh


@dataclass
class Vertices:
    """The distinct vertices of a soup and what a height graph reads there (float32, as both
    backends receive them), and each corner's vertex."""

    position: np.ndarray  # (V, 3)
    normal: np.ndarray
    uv: np.ndarray  # (V, 2), zeros without uvs
    world_position: np.ndarray
    world_normal: np.ndarray
    corner: np.ndarray  # (T, 3) → vertex

    def inputs(self) -> dict[str, np.ndarray]:
        return {"uv": self.uv, "position": self.position, "normal": self.normal,
                "world_position": self.world_position, "world_normal": self.world_normal}


def vertices(s: Soup, matrix: np.ndarray) -> Vertices:
    uv = s.uv if s.uv is not None else np.zeros(s.p.shape[:2] + (2,))
    rows = np.concatenate([s.p, s.n, uv], axis=2).reshape(-1, 8)
    uniq, inverse = np.unique(rows, axis=0, return_inverse=True)
    m = np.asarray(matrix, np.float64)
    p, n = uniq[:, :3], uniq[:, 3:6]
    wn = _unit(n @ np.linalg.inv(m[:3, :3]))  # the inverse transpose, applied to row vectors
    f32 = [np.ascontiguousarray(x, np.float32) for x in (p, n, uniq[:, 6:8], p @ m[:3, :3].T + m[:3, 3], wn)]
    return Vertices(*f32, inverse.reshape(-1, 3))


WELD = 1e-9  # base corners this close (relative to the object's extent) share their normal


def _weld_key(s: Soup) -> np.ndarray:
    """Each corner's base position and normal, rounded to :data:`WELD` of the soup's extent (and
    −0 to 0): a mesh's seam vertex written twice, once rounded otherwise (1.35 0 0 and
    1.35 −8.573e-17 0 in examples/models/torus.obj), is one vertex of the surface, whose normal
    is summed over both sides; a one-sided sum there was a hard normal seam."""
    p = s.p.reshape(-1, 3)
    extent = float(np.max(np.abs(p))) if p.size else 1.0
    q = WELD * (extent if extent > 0 else 1.0)
    return np.concatenate([np.round(p / q), np.round(s.n.reshape(-1, 3) / WELD)], axis=1) + 0.0


def displaced(s: Soup, v: Vertices, h: np.ndarray, scale: float, moved: np.ndarray | None = None) -> Mesh:
    """The mesh of soup ``s`` with its vertices moved to p + scale·h·n (float64; or to ``moved``,
    the GL vertex stage's float32 result), normals recomputed: each vertex's normal is the sum of
    the face normals cross(e1, e2) (area-weighted, oriented by the base normals) of the triangles
    around it, vertices counted the same where they share base position and base normal; a zero
    sum keeps the base normal.  Triangles of zero area after moving are dropped (no NaN from them)."""
    h = np.where(np.isfinite(h), h, 0.0)  # a non-finite height moves nothing
    n64 = s.n  # float64 base normals per corner
    if moved is None:
        # Base points per corner in float64 (exact), moved by the float32 height of their vertex.
        moved_c = s.p + (scale * h[v.corner])[..., None] * n64
    else:
        moved_c = np.asarray(moved, np.float64)[v.corner]
    e1, e2 = moved_c[:, 1] - moved_c[:, 0], moved_c[:, 2] - moved_c[:, 0]
    face = np.cross(e1, e2)
    sign = np.where(np.einsum("ij,ij->i", face, s.n.sum(axis=1)) < 0, -1.0, 1.0)
    face = face * sign[:, None]
    _, group = np.unique(_weld_key(s), axis=0, return_inverse=True)
    group = group.reshape(-1)
    acc = np.zeros((int(group.max()) + 1, 3))
    np.add.at(acc, group, np.repeat(face, 3, axis=0))
    normals = _unit(acc[group], s.n.reshape(-1, 3)).reshape(-1, 3, 3)
    keep = ~_degenerate(moved_c) & np.isfinite(moved_c).all(axis=(1, 2))
    positions = np.ascontiguousarray(moved_c[keep])
    uvs = None if s.uv is None else np.ascontiguousarray(s.uv[keep])
    normals = np.ascontiguousarray(normals[keep])
    # Corner identity for tangents: position, uv and normal together.
    rows = np.concatenate([positions, normals] + ([uvs] if uvs is not None else []), axis=2)
    if len(rows):
        _, ids = np.unique(rows.reshape(-1, rows.shape[2]), axis=0, return_inverse=True)
        ids = ids.reshape(-1, 3).astype(np.int64)
    else:
        ids = np.zeros((0, 3), np.int64)
    for a in (positions, uvs, normals, ids):
        if a is not None:
            a.setflags(write=False)
    return Mesh(positions, uvs, normals, ids, True, int((~keep).sum()), "")


# ---------------------------------------------------------------------------------------------
# The object's displaced mesh, per backend


def base_soup(obj, disp: Displacement) -> Soup:
    if obj.shape == "mesh":
        return mesh_soup(obj.mesh, disp.tessellation)
    return primitive_soup(obj.shape, obj.size, disp.tessellation)


def tessellated(obj, disp: Displacement, camera: Camera, height: int) -> tuple[Soup, int]:
    """The object's tessellation before displacement (refined on screen when adaptive)."""
    s = base_soup(obj, disp)
    if disp.edge_pixels is None:
        return s, 0
    return refine(s, obj.matrix, camera, height, disp.edge_pixels)


_CACHE: OrderedDict = OrderedDict()


def displaced_mesh(scene, obj, width: int, height: int, mesh_pass: str,
                   vertex_stage: Callable[[Graph, Vertices, float], tuple[np.ndarray | None, np.ndarray]]) -> Mesh:
    """Object ``obj``'s displaced mesh for an image of ``width``×``height`` drawn by ``mesh_pass``
    ('cpu' or 'gl'), kept for the last few calls.  ``vertex_stage(height, vertices, scale)`` gives
    the heights at the vertices and, on GL, the moved positions (None: moved here, in float64):
    :func:`texgraph.scene.heights.cpu_vertex_stage` (the interpreter) or
    :func:`texgraph.scene.meshgl.displace_vertices` (the GL vertex stage), passed in by the caller
    so that compiling a scene needs neither backend.  Only adaptive refinement depends on the
    image, and only on its height (pixels are square)."""
    disp: Displacement = obj.displacement
    hgraph = scene.heights[obj.index]
    key = (id(hgraph), obj.index, mesh_pass, height if disp.edge_pixels is not None else None)
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key][1]
    s, _ = tessellated(obj, disp, scene.camera, height)
    v = vertices(s, obj.matrix)
    moved, h = vertex_stage(hgraph, v, disp.scale)
    mesh = displaced(s, v, h, disp.scale, moved)
    _CACHE[key] = (hgraph, mesh)  # the graph is held so that its id is not reused while cached
    while len(_CACHE) > 8:
        _CACHE.popitem(last=False)
    return mesh


def position_bound(v: Vertices, h_cpu: np.ndarray, h_gl: np.ndarray, scale: float) -> np.ndarray:
    """The per-component bound on |GL − CPU| displaced positions ``(V, 3)`` (docs/relief.md): the
    vertex stage computes fl(p + fl(fl(s·h)·n)) in float32 from float32 p, n, s, so with
    u = 2⁻²⁴ each component is off by at most u·(|p| + |p'|) + 4u·|s·h|·|n| plus |s|·|n|·δh for
    the heights' own difference δh = |h_gl − h_cpu|."""
    u = 2.0 ** -24
    p = v.position.astype(np.float64)
    n = np.abs(v.normal.astype(np.float64))
    moved = p + (scale * h_cpu)[:, None] * v.normal
    sh = np.abs(scale * h_cpu)[:, None]
    return (u * (np.abs(p) + np.abs(moved)) + 4 * u * sh * n + abs(scale) * n * np.abs(h_gl - h_cpu)[:, None]
            + 1e-30)
