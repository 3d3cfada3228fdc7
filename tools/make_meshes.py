#!/usr/bin/env python3
"""Make the small OBJ meshes of examples/models/ (the scene examples and the mesh tests read them).

    python tools/make_meshes.py [OUTDIR]      (default: examples/models)

Every mesh is computed here from closed formulas, with 4 significant digits, so the same command
gives the same bytes everywhere.  The files, and what each is for:

crate.obj    a unit cube (-0.5..0.5), 6 quads, each face with its own full [0, 1]² uvs, upright
             seen from outside, and flat normals (per-face uvs, shared positions: the crate)
sphere.obj   a UV sphere of radius 1, 16 segments x 8 rings, smooth normals, lat-long uvs with a
             seam column and pole fans (the spherical globe)
torus.obj    a torus (radii 1 and 0.35) in the xz plane, 20 x 10 quads, smooth normals, uvs
             wrapping both ways (curved mesh, self-occluding)
column.obj   a column of radius 0.3 and height 2 (y from 0), 16 sides with smooth normals and
             cylindrical uvs, flat 16-gon caps (fanned by the loader) with planar uvs
"""
from __future__ import annotations

import math
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _num(x: float) -> str:
    s = f"{x:.4g}"
    return "0" if s in ("-0", "0") else s


def _write(lines: list[str], v, vt, vn, faces) -> str:
    out = list(lines)
    out += ["v " + " ".join(map(_num, p)) for p in v]
    out += ["vt " + " ".join(map(_num, t)) for t in vt]
    out += ["vn " + " ".join(map(_num, n)) for n in vn]
    for f in faces:
        out.append("f " + " ".join("/".join("" if i is None else str(i + 1) for i in c) for c in f))
    return "\n".join(out) + "\n"


def crate() -> str:
    """A unit cube with a full uv square and a flat normal on each face."""
    v = [(x - 0.5, y - 0.5, z - 0.5) for x in (0, 1) for y in (0, 1) for z in (0, 1)]
    vt = [(0, 0), (1, 0), (1, 1), (0, 1)]
    vn = [(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)]
    # Vertex index 4x + 2y + z.  Each face counter-clockwise seen from outside, from its bottom-left
    # corner, so the image stands upright (u right, v up; on the top, v points to -z, on the
    # bottom to +z).
    quads = [(5, 4, 6, 7), (0, 1, 3, 2), (3, 7, 6, 2), (0, 4, 5, 1), (1, 5, 7, 3), (4, 0, 2, 6)]
    faces = [[(q[k], k, n) for k in range(4)] for n, q in enumerate(quads)]
    return _write(["# crate: unit cube, per-face uvs, flat normals", "o crate"], v, vt, vn, faces)


def sphere(segments: int = 16, rings: int = 8) -> str:
    """A UV sphere: u = longitude / 2π from +z towards +x, v = latitude from the south pole."""
    v, vt, vn, faces = [], [], [], []
    for r in range(rings + 1):
        theta = math.pi * r / rings
        for s in range(segments + 1):
            phi = 2 * math.pi * s / segments
            n = (math.sin(theta) * math.sin(phi), -math.cos(theta), math.sin(theta) * math.cos(phi))
            v.append(n)
            vn.append(n)
            vt.append((s / segments, r / rings))
    at = lambda r, s: r * (segments + 1) + s  # noqa: E731
    for r in range(rings):
        for s in range(segments):
            a, b, c, d = at(r, s), at(r, s + 1), at(r + 1, s + 1), at(r + 1, s)
            if r == 0:
                faces.append([(a, a, a), (c, c, c), (d, d, d)])
            elif r == rings - 1:
                faces.append([(a, a, a), (b, b, b), (d, d, d)])
            else:
                faces.append([(a, a, a), (b, b, b), (c, c, c), (d, d, d)])
    return _write(["# sphere: radius 1, lat-long uvs, smooth normals", "o sphere", "s 1"], v, vt, vn, faces)


def torus(major: int = 20, minor: int = 10, radius: float = 1.0, tube: float = 0.35) -> str:
    """A torus around the y axis; u along the ring, v around the tube."""
    v, vt, vn, faces = [], [], [], []
    for i in range(major + 1):
        a = 2 * math.pi * i / major
        for j in range(minor + 1):
            b = 2 * math.pi * j / minor
            n = (math.cos(b) * math.cos(a), math.sin(b), math.cos(b) * math.sin(a))
            v.append((radius * math.cos(a) + tube * n[0], tube * n[1], radius * math.sin(a) + tube * n[2]))
            vn.append(n)
            vt.append((i / major, j / minor))
    at = lambda i, j: i * (minor + 1) + j  # noqa: E731
    for i in range(major):
        for j in range(minor):
            q = [at(i, j), at(i, j + 1), at(i + 1, j + 1), at(i + 1, j)]
            faces.append([(k, k, k) for k in q])
    return _write([f"# torus: radii {radius} and {tube}, smooth normals", "o torus", "s 1"], v, vt, vn, faces)


def column(sides: int = 16, radius: float = 0.3, height: float = 2.0) -> str:
    """A capped cylinder standing on y = 0: smooth sides with cylindrical uvs, flat polygon caps
    with planar uvs (the caps are single polygons, fanned by the loader)."""
    v, vt, vn, faces = [], [], [], []
    for k in range(sides + 1):
        a = 2 * math.pi * k / sides
        x, z = math.sin(a), math.cos(a)
        for y in (0.0, height):
            v.append((radius * x, y, radius * z))
            vn.append((x, 0.0, z))
            vt.append((k / sides, y / height))
    for k in range(sides):
        a, b = 2 * k, 2 * k + 2
        faces.append([(a, a, a), (b, b, b), (b + 1, b + 1, b + 1), (a + 1, a + 1, a + 1)])
    base = len(vt)
    for k in range(sides):
        a = 2 * math.pi * k / sides
        vt.append((0.5 + 0.5 * math.sin(a), 0.5 + 0.5 * math.cos(a)))
    up, down = len(vn), len(vn) + 1
    vn += [(0.0, 1.0, 0.0), (0.0, -1.0, 0.0)]
    faces.append([(2 * k + 1, base + k, up) for k in range(sides)])
    faces.append([(2 * k, base + k, down) for k in reversed(range(sides))])
    return _write([f"# column: radius {radius}, height {height}, {sides} sides", "o column"], v, vt, vn, faces)


MESHES = {"crate.obj": crate, "sphere.obj": sphere, "torus.obj": torus, "column.obj": column}


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else ROOT / "examples" / "models"
    out.mkdir(parents=True, exist_ok=True)
    for name, make in MESHES.items():
        (out / name).write_text(make())
        print(f"wrote {out / name}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
