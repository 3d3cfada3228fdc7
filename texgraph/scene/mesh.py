"""Triangle meshes from Wavefront OBJ files: loading, per-triangle constants and tangents.

A :class:`Mesh` is a soup of triangles stored per corner (float64): positions ``(T, 3, 3)``,
texture coordinates ``(T, 3, 2)`` or None, normals ``(T, 3, 3)``.  Polygons are fanned from their
first corner.  A face without ``vn`` at every corner gets its face normal at all three corners
(flat shading; no smoothing is invented), as does any corner whose ``vn`` has zero length.
Triangles of zero area (collinear corners, by the relative test in :func:`_degenerate`) are
dropped and counted in ``Mesh.dropped``.  The arrays are read-only: meshes are cached and shared.

Both G-buffer paths (:mod:`.meshcast` on the CPU, :mod:`.meshgl` on GL) read the per-triangle
constants of :func:`constants`, computed once in float64, so the values that do not vary across a
triangle (face normal, uv gradients) are the same float32 numbers on both.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from ..io import inputs

MAX_TRIANGLES = 2_000_000
MAX_VERTICES = 6_000_000  # of each kind (v, vt, vn)
# Corners whose cross product is this small relative to the edge lengths are collinear.
COLLINEAR = 1e-12


class MeshError(Exception):
    """A problem with an OBJ file; ``line`` is the 1-based line it was found on, or None."""

    def __init__(self, message: str, line: int | None = None):
        super().__init__(message)
        self.message = message
        self.line = line


@dataclass(eq=False)
class Mesh:
    """Triangles stored per corner in float64 (see the module docstring)."""

    positions: np.ndarray  # (T, 3, 3)
    uvs: np.ndarray | None  # (T, 3, 2)
    normals: np.ndarray  # (T, 3, 3), unit length
    # Identity of each corner's OBJ vertex (its (v, vt, vn) triple), for per-vertex averaging.
    corner_ids: np.ndarray  # (T, 3) int64
    has_normals: bool = False  # every face gave vn
    dropped: int = 0  # degenerate triangles removed
    path: str = ""
    _cache: dict = field(default_factory=dict, repr=False)

    @property
    def has_uv(self) -> bool:
        return self.uvs is not None

    @property
    def count(self) -> int:
        return len(self.positions)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """The object-space bounding box (min corner, max corner)."""
        p = self.positions.reshape(-1, 3)
        return p.min(axis=0), p.max(axis=0)


@dataclass(frozen=True)
class Constants:
    """Per-triangle float64 values shared by both G-buffer paths."""

    p0: np.ndarray  # (T, 3) first corner
    e1: np.ndarray  # (T, 3) p1 - p0
    e2: np.ndarray  # (T, 3) p2 - p0
    face_normal: np.ndarray  # (T, 3) normalize(cross(e1, e2))
    grad_u: np.ndarray  # (T, 3) in-plane gradient of u (zero without uvs or for degenerate uvs)
    grad_v: np.ndarray  # (T, 3)


def constants(mesh: Mesh) -> Constants:
    """The per-triangle constants of ``mesh`` (computed once, then kept on the mesh)."""
    if "constants" not in mesh._cache:
        p = mesh.positions
        p0, e1, e2 = p[:, 0], p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        n = np.cross(e1, e2)
        nn = np.einsum("ij,ij->i", n, n)
        fn = n / np.sqrt(nn)[:, None]
        gu = np.zeros_like(p0)
        gv = np.zeros_like(p0)
        if mesh.uvs is not None:
            d1 = mesh.uvs[:, 1] - mesh.uvs[:, 0]
            d2 = mesh.uvs[:, 2] - mesh.uvs[:, 0]
            ok = ~_degenerate_uv(d1, d2)
            # g = (Δ1 (e2 × n) + Δ2 (n × e1)) / |n|² lies in the plane with g·e1 = Δ1, g·e2 = Δ2.
            a, b = np.cross(e2, n), np.cross(n, e1)
            inv = np.where(ok, 1.0 / nn, 0.0)[:, None]
            gu = (d1[:, :1] * a + d2[:, :1] * b) * inv
            gv = (d1[:, 1:] * a + d2[:, 1:] * b) * inv
        mesh._cache["constants"] = Constants(p0, e1, e2, fn, gu, gv)
    return mesh._cache["constants"]


def _degenerate_uv(d1: np.ndarray, d2: np.ndarray) -> np.ndarray:
    """Triangles whose uv corners are collinear or coincident (no invertible uv map)."""
    det = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    scale = np.linalg.norm(d1, axis=1) * np.linalg.norm(d2, axis=1)
    return ~(np.abs(det) > COLLINEAR * scale) | (scale == 0)


def _degenerate(p: np.ndarray) -> np.ndarray:
    """Triangles of zero area: |cross(e1, e2)| at most ``COLLINEAR`` times |e1|·|e2|."""
    e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
    c = np.linalg.norm(np.cross(e1, e2), axis=1)
    return ~(c > COLLINEAR * np.linalg.norm(e1, axis=1) * np.linalg.norm(e2, axis=1))


# ---------------------------------------------------------------------------------------------
# Loading


def load_obj(path: str) -> Mesh:
    """The mesh in the OBJ file at ``path`` (cached by path, modification time and size).  Only a
    regular file within the input limit is read (:mod:`texgraph.io.inputs`, checked before
    reading).  Raises :class:`MeshError` with the offending line for anything it cannot use."""
    try:
        st = inputs.check_file(path)
    except inputs.InputError as e:
        raise MeshError(_input_message(e)) from None
    return _load_cached(os.path.abspath(path), st.st_mtime_ns, st.st_size)


def _input_message(e: inputs.InputError) -> str:
    return f"{e.message}; {e.hint}" if e.hint else e.message


@lru_cache(maxsize=32)
def _load_cached(path: str, mtime_ns: int, size: int) -> Mesh:
    try:
        text = inputs.read_file(path).decode("utf-8", errors="replace")
    except inputs.InputError as e:
        raise MeshError(_input_message(e)) from None
    return parse_obj(text, path)


def _floats(parts: list[str], count: int, optional: int, line: int, what: str) -> list[float]:
    """The ``count`` to ``count + optional`` finite numbers of a statement."""
    if not count <= len(parts) <= count + optional:
        raise MeshError(f"'{what}' needs {count}{f' to {count + optional}' if optional else ''} numbers, "
                        f"got {len(parts)}", line)
    out = []
    for s in parts:
        try:
            x = float(s)
        except ValueError:
            raise MeshError(f"malformed number '{s}' in '{what}'", line) from None
        if x != x or x in (float("inf"), float("-inf")):
            raise MeshError(f"non-finite number '{s}' in '{what}'", line)
        out.append(x)
    return out


def _index(s: str, n: int, line: int, kind: str) -> int:
    """A 0-based index from an OBJ reference (1-based, or negative: relative to the end so far)."""
    try:
        i = int(s)
    except ValueError:
        raise MeshError(f"malformed {kind} index '{s}'", line) from None
    if i == 0:
        raise MeshError(f"{kind} index 0 (OBJ indices start at 1)", line)
    j = i - 1 if i > 0 else n + i
    if not 0 <= j < n:
        raise MeshError(f"{kind} index {i} is out of range ({n} defined so far)", line)
    return j


def parse_obj(text: str, path: str = "") -> Mesh:
    """Parse OBJ ``text`` (see :func:`load_obj`)."""
    v: list[list[float]] = []
    vt: list[list[float]] = []
    vn: list[list[float]] = []
    tris: list[tuple[int, int, int, int, int, int, int, int, int]] = []  # (v, vt, vn) x 3, -1 = none
    tri_lines: list[int] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = line.split()
        key, args = parts[0], parts[1:]
        if key == "v":
            v.append(_floats(args, 3, 4, number, "v")[:3])  # x y z, then w or a vertex colour: not read
            if len(v) > MAX_VERTICES:
                raise MeshError(f"more than {MAX_VERTICES} vertices", number)
        elif key == "vt":
            vt.append((_floats(args, 1, 2, number, "vt") + [0.0])[:2])  # u [v [w]]
            if len(vt) > MAX_VERTICES:
                raise MeshError(f"more than {MAX_VERTICES} texture coordinates", number)
        elif key == "vn":
            vn.append(_floats(args, 3, 0, number, "vn"))
            if len(vn) > MAX_VERTICES:
                raise MeshError(f"more than {MAX_VERTICES} normals", number)
        elif key == "f":
            corners = [_corner(c, len(v), len(vt), len(vn), number) for c in args]
            if len(corners) < 3:
                raise MeshError(f"a face needs at least 3 vertices, got {len(corners)}", number)
            for i in range(1, len(corners) - 1):
                a, b, c = corners[0], corners[i], corners[i + 1]
                tris.append(a + b + c)
                tri_lines.append(number)
            if len(tris) > MAX_TRIANGLES:
                raise MeshError(f"more than {MAX_TRIANGLES} triangles", number)
        # Anything else (o, g, s, usemtl, mtllib, l, p, curves, vendor extensions) is skipped.
    if not tris:
        raise MeshError("the file has no faces", None)
    return _build(np.asarray(tris, dtype=np.int64).reshape(-1, 3, 3), np.asarray(tri_lines),
                  np.asarray(v, np.float64).reshape(-1, 3), np.asarray(vt, np.float64).reshape(-1, 2),
                  np.asarray(vn, np.float64).reshape(-1, 3), path)


def _corner(s: str, nv: int, nvt: int, nvn: int, line: int) -> tuple[int, int, int]:
    fields = s.split("/")
    if len(fields) > 3 or not fields[0]:
        raise MeshError(f"malformed face vertex '{s}' (use v, v/vt, v//vn or v/vt/vn)", line)
    iv = _index(fields[0], nv, line, "vertex")
    it = _index(fields[1], nvt, line, "texture coordinate") if len(fields) > 1 and fields[1] else -1
    inn = _index(fields[2], nvn, line, "normal") if len(fields) > 2 and fields[2] else -1
    if len(fields) == 3 and not fields[2]:
        raise MeshError(f"malformed face vertex '{s}' (empty normal index)", line)
    return iv, it, inn


def _build(idx: np.ndarray, lines: np.ndarray, v: np.ndarray, vt: np.ndarray, vn: np.ndarray,
           path: str) -> Mesh:
    """Per-corner arrays from the ``(T, 3, [v, vt, vn])`` index triples."""
    positions = v[idx[:, :, 0]]
    keep = ~_degenerate(positions)
    dropped = int((~keep).sum())
    if not keep.any():
        raise MeshError(f"every face has zero area ({dropped} degenerate triangles)", None)
    idx, lines, positions = idx[keep], lines[keep], positions[keep]

    has_t = idx[:, :, 1] >= 0
    uvs = None
    if has_t.any():
        if not has_t.all():
            bad = int(lines[np.argmax(~has_t.all(axis=1))])
            raise MeshError("some faces have texture coordinates (vt) and this one does not", bad)
        uvs = vt[idx[:, :, 1]]

    p0, p1, p2 = positions[:, 0], positions[:, 1], positions[:, 2]
    fn = np.cross(p1 - p0, p2 - p0)
    fn /= np.linalg.norm(fn, axis=1, keepdims=True)
    has_n = idx[:, :, 2] >= 0
    normals = np.repeat(fn[:, None, :], 3, axis=1)
    full = has_n.all(axis=1)
    if has_n.any():
        given = vn[np.where(has_n, idx[:, :, 2], 0)]
        length = np.linalg.norm(given, axis=2, keepdims=True)
        usable = (length[..., 0] > 0) & full[:, None]  # a zero vn, or a partly normalled face: flat
        normals = np.where(usable[..., None], given / np.where(length > 0, length, 1.0), normals)
    _, ids = np.unique(idx.reshape(-1, 3), axis=0, return_inverse=True)
    ids = ids.reshape(-1, 3).astype(np.int64)
    for a in (positions, uvs, normals, ids):
        if a is not None:
            a.setflags(write=False)  # meshes are cached and shared
    return Mesh(positions, uvs, normals, ids, bool(full.all()), dropped, path)


# ---------------------------------------------------------------------------------------------
# Tangents


def orthonormal_basis(n: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to each unit ``n`` (Duff et al. 2017, branchless; the same
    formula as the GLSL ``tg_mesh_perp`` so both paths fall back alike)."""
    sign = np.where(n[..., 2] >= 0, 1.0, -1.0)
    a = -1.0 / (sign + n[..., 2])
    b = n[..., 0] * n[..., 1] * a
    return np.stack([1.0 + sign * n[..., 0] ** 2 * a, sign * b, -sign * n[..., 0]], axis=-1)


def tangents(mesh: Mesh) -> np.ndarray:
    """Per-corner tangents ``(T, 3, 4)``: xyz unit and perpendicular to the corner's normal, w the
    handedness ±1 (bitangent = w · cross(normal, tangent)).  Lengyel's method: each triangle's
    ∂P/∂u and ∂P/∂v are summed over the corners that share an OBJ vertex, then Gram-Schmidt
    against the normal.  Where that leaves nothing (no uvs, degenerate uvs, cancelling sums) the
    tangent is :func:`orthonormal_basis` of the normal and w is +1, so the result is always finite."""
    if "tangents" in mesh._cache:
        return mesh._cache["tangents"]
    T = mesh.count
    sdir = np.zeros((T, 3))
    tdir = np.zeros((T, 3))
    if mesh.uvs is not None:
        p = mesh.positions
        e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
        d1, d2 = mesh.uvs[:, 1] - mesh.uvs[:, 0], mesh.uvs[:, 2] - mesh.uvs[:, 0]
        det = d1[:, 0] * d2[:, 1] - d2[:, 0] * d1[:, 1]
        ok = ~_degenerate_uv(d1, d2)
        r = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)[:, None]
        sdir = (d2[:, 1:] * e1 - d1[:, 1:] * e2) * r
        tdir = (d1[:, :1] * e2 - d2[:, :1] * e1) * r
    ids = mesh.corner_ids.ravel()
    count = int(ids.max()) + 1
    acc_s = np.zeros((count, 3))
    acc_t = np.zeros((count, 3))
    np.add.at(acc_s, ids, np.repeat(sdir, 3, axis=0))
    np.add.at(acc_t, ids, np.repeat(tdir, 3, axis=0))
    n = mesh.normals.reshape(-1, 3)
    s = acc_s[ids]
    t = s - n * np.einsum("ij,ij->i", n, s)[:, None]
    length = np.linalg.norm(t, axis=1, keepdims=True)
    scale = np.linalg.norm(s, axis=1, keepdims=True)
    ok = length > 1e-9 * np.maximum(scale, 1e-300)
    t = np.where(ok, t / np.where(ok, length, 1.0), orthonormal_basis(n))
    w = np.where(np.einsum("ij,ij->i", np.cross(n, t), acc_t[ids]) < 0, -1.0, 1.0)
    out = np.concatenate([t, w[:, None]], axis=1).reshape(T, 3, 4)
    mesh._cache["tangents"] = out
    return out
