"""UDIM tiles: the numbering MaterialX, OpenImageIO and every paint tool share.

Tile ``1001 + u + 10·v`` holds the texture coordinates ``[u, u+1] × [v, v+1]``, for ``u`` in 0..9
and ``v`` in 0..99 (tiles 1001 to 1999).  A file name spells its tile with the ``<UDIM>`` token
(``rock_albedo.<UDIM>.png`` names ``rock_albedo.1001.png``, ``rock_albedo.1002.png``, ...).

``texgraph render --udim`` bakes one image per tile: the tiles are given as numbers and ranges
(``1001-1004,1011``) or found from a mesh's uv range (every tile a triangle's uv bounds reach), and
each image is the bake over its tile's uv square (:func:`offset`), written to :func:`tile_path`.

A texture declared with ``<UDIM>`` in its file name (``texture rock: 2d = "rock.<UDIM>.png"``)
reads every tile that exists (:func:`expand`) as one layer of a UDIM set, in tile order; a sample
at uv reads tile ``floor(uv)`` at ``fract(uv)``, the layer :func:`locate` finds through the set's
:func:`layer_table` (the GLSL's is :func:`glsl_table`, a constant array).  A uv in no tile of the
set reads transparent black.
"""
from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from ..diagnostics import CompileError, Diagnostic
from ..io import inputs

TOKEN = "<UDIM>"
FIRST, LAST = 1001, 1999
_RANGE = re.compile(r"^\s*(\d{4})\s*(?:-\s*(\d{4})\s*)?$")


def number(u: int, v: int) -> int:
    """The tile holding uv square ``[u, u+1] × [v, v+1]``."""
    return FIRST + u + 10 * v


def offset(tile: int) -> tuple[int, int]:
    """The uv of tile ``tile``'s lower-left corner (``(u, v)``: 1001 is (0, 0), 1012 is (1, 1))."""
    k = tile - FIRST
    return k % 10, k // 10


def parse_tiles(text: str) -> list[int]:
    """``1001-1004,1011`` (numbers and inclusive ranges, comma-separated), or the path of an OBJ
    mesh, to the sorted tile numbers; a diagnostic for anything else."""
    if text.lower().endswith(".obj"):
        return tiles_of_mesh(text)
    tiles: set[int] = set()
    for part in text.split(","):
        m = _RANGE.match(part)
        if not m:
            raise CompileError(Diagnostic(f"--udim '{text[:60]}': '{part.strip()[:20]}' is not a tile or a range",
                                          None, hint="write e.g. --udim 1001-1004,1011, or --udim MESH.obj"))
        a = int(m.group(1))
        b = int(m.group(2) or a)
        for t in (a, b):
            if not FIRST <= t <= LAST:
                raise CompileError(Diagnostic(f"--udim: tile {t} is outside {FIRST}..{LAST}", None))
        if b < a:
            raise CompileError(Diagnostic(f"--udim: range {a}-{b} runs backwards", None, hint=f"write {b}-{a}"))
        tiles.update(range(a, b + 1))
    return sorted(tiles)


def tiles_of_uvs(uvs: np.ndarray) -> list[int]:
    """The tiles that triangles with corner uvs ``(T, 3, 2)`` reach: each triangle's uv bounds,
    an upper bound on a tile edge not reaching the next tile (a [0, 1] mesh is tile 1001 alone)."""
    lo = np.floor(uvs.min(axis=1))
    hi = np.maximum(lo, np.ceil(uvs.max(axis=1)) - 1)
    tiles: set[int] = set()
    for (u0, v0), (u1, v1) in zip(lo.astype(np.int64), hi.astype(np.int64)):
        if u0 < 0 or v0 < 0 or u1 > 9 or v1 > 99:
            raise CompileError(Diagnostic(f"the mesh's uvs reach ({u0}, {v0})..({u1 + 1}, {v1 + 1}), outside the "
                                          "UDIM range [0, 10] x [0, 100]", None))
        tiles.update(number(u, v) for u in range(u0, u1 + 1) for v in range(v0, v1 + 1))
    return sorted(tiles)


def tiles_of_mesh(path: str) -> list[int]:
    """The tiles of the OBJ mesh at ``path`` (:func:`tiles_of_uvs`); read here with the scene's
    OBJ reader's limits, but only its ``vt`` and ``f`` lines."""
    try:
        inputs.check_file(path)
        text = Path(path).read_text(encoding="utf-8", errors="replace")
    except (inputs.InputError, OSError) as e:
        raise CompileError(Diagnostic(f"--udim: cannot read mesh '{path}': {getattr(e, 'strerror', None) or e}",
                                      None)) from None
    vt: list[tuple[float, float]] = []
    faces: list[list[int]] = []
    for line in text.splitlines():
        parts = line.split()
        if not parts:
            continue
        try:
            if parts[0] == "vt":
                vt.append((float(parts[1]), float(parts[2]) if len(parts) > 2 else 0.0))
            elif parts[0] == "f":
                corners = [c.split("/") for c in parts[1:]]
                if all(len(c) > 1 and c[1] for c in corners):
                    idx = [int(c[1]) for c in corners]
                    faces.append([i - 1 if i > 0 else len(vt) + i for i in idx])
        except (ValueError, IndexError):
            raise CompileError(Diagnostic(f"--udim: mesh '{path}' has a malformed line: {line[:60]}", None)) from None
    if not faces:
        raise CompileError(Diagnostic(f"--udim: mesh '{path}' has no faces with uvs", None,
                                      hint="give the tiles instead: --udim 1001-1004"))
    uv = np.asarray(vt, dtype=np.float64)
    try:
        tris = np.array([[uv[f[0]], uv[f[k]], uv[f[k + 1]]] for f in faces for k in range(1, len(f) - 1)])
    except IndexError:
        raise CompileError(Diagnostic(f"--udim: mesh '{path}' has a face with a uv index out of range", None)) from None
    if not np.isfinite(tris).all():
        raise CompileError(Diagnostic(f"--udim: mesh '{path}' has uvs that are not finite", None))
    return tiles_of_uvs(tris)


def tile_path(path: str | Path, tile: int) -> Path:
    """Where tile ``tile`` of the image ``path`` goes: ``<stem>.<tile><suffix>`` (``m_albedo.png``
    -> ``m_albedo.1001.png``), or ``path`` with its ``<UDIM>`` replaced."""
    p = Path(path)
    if TOKEN in p.name:
        return p.with_name(p.name.replace(TOKEN, str(tile)))
    return p.with_name(f"{p.stem}.{tile}{p.suffix}")


def is_pattern(path: str | Path) -> bool:
    """Whether ``path`` names a UDIM set: ``<UDIM>`` in it (in a folder's name too, which
    :func:`check_pattern` then refuses)."""
    return TOKEN in str(path)


def check_pattern(path: str | Path) -> None:
    """A :class:`ValueError` saying what is wrong with a UDIM pattern whose token is misplaced."""
    p = Path(path)
    if TOKEN in str(p.parent):
        raise ValueError(f"'{path}': the {TOKEN} token belongs in the file name, not in a folder")
    if p.name.count(TOKEN) > 1:
        raise ValueError(f"'{path}' has {p.name.count(TOKEN)} {TOKEN} tokens; a tile's file name has one")


def layer_table(tiles: tuple[int, ...]) -> np.ndarray:
    """The layer of each of the 1000 tiles (index ``tile − 1001``) in a set of ``tiles`` (its
    layers' tile numbers, ascending), −1 for a tile the set lacks."""
    table = np.full(LAST - FIRST + 1, -1, dtype=np.int64)
    table[np.asarray(tiles, dtype=np.int64) - FIRST] = np.arange(len(tiles))
    return table


def locate(tiles: tuple[int, ...], u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The layer (−1: no tile of the set) and the tile's coordinates ``fract(uv)`` of each point
    (``u``, ``v`` of one float type; NaN reads as 0, an infinite coordinate is in no tile).  The
    GLSL's ``tg_texture_udim_cell`` and ``tg_texture_sample_udim`` do the same float operations."""
    F = u.dtype.type
    u = np.where(np.isnan(u), F(0), u).astype(u.dtype)
    v = np.where(np.isnan(v), F(0), v).astype(v.dtype)
    fu, fv = np.floor(u), np.floor(v)
    inside = (fu >= 0) & (fu <= 9) & (fv >= 0) & (fv <= 99)
    index = np.where(inside, fu + F(10) * fv, F(0)).astype(np.int64)
    layer = np.where(inside, layer_table(tiles)[index], -1)
    found = layer >= 0
    # u − floor(u) is exact; points in no tile get 0 (their value is transparent black anyway)
    s = np.where(found, u, F(0)) - np.where(found, fu, F(0))
    t = np.where(found, v, F(0)) - np.where(found, fv, F(0))
    return layer, s.astype(u.dtype), t.astype(v.dtype)


def glsl_table(tiles: tuple[int, ...]) -> tuple[tuple[int, int, int, int], list[int]]:
    """The GLSL's form of a set's table: the box ``(u0, v0, columns, rows)`` of its tiles and the
    layer of each tile in it, row by row (−1 where the set has no tile), then one −1 more, the
    entry ``tg_texture_udim_cell`` gives a uv outside the box."""
    corners = [offset(t) for t in tiles]
    u0, v0 = min(c[0] for c in corners), min(c[1] for c in corners)
    cols = max(c[0] for c in corners) - u0 + 1
    rows = max(c[1] for c in corners) - v0 + 1
    table = layer_table(tiles)
    entries = [int(table[number(u0 + i, v0 + j) - FIRST]) for j in range(rows) for i in range(cols)]
    return (u0, v0, cols, rows), entries + [-1]


def expand(pattern: str | Path) -> dict[int, Path]:
    """The files a ``<UDIM>`` pattern names that exist, by tile number."""
    p = Path(pattern)
    head, _, tail = p.name.partition(TOKEN)
    rx = re.compile(re.escape(head) + r"(1\d{3})" + re.escape(tail) + "$")
    found = {}
    if p.parent.is_dir():
        for entry in p.parent.iterdir():
            m = rx.match(entry.name)
            if m and FIRST <= int(m.group(1)) <= LAST:
                found[int(m.group(1))] = entry
    return dict(sorted(found.items()))


__all__ = ["TOKEN", "check_pattern", "expand", "glsl_table", "is_pattern", "layer_table", "locate", "number", "offset",
           "parse_tiles", "tile_path", "tiles_of_mesh", "tiles_of_uvs"]
