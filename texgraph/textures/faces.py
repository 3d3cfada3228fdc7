"""Which cube-map face a direction falls on, and where on it: the numpy definition that the
``cube_face`` op and cube-map sampling (:mod:`texgraph.textures.cube`) share (GL 4.6 table 8.19,
with the tie rule of Mesa's llvmpipe and Direct3D 10: z over y over x)."""
from __future__ import annotations

import numpy as np


def dominant_axis(v: np.ndarray) -> np.ndarray:
    """0, 1 or 2: the axis of v's largest |component|, ties going to z over y over x."""
    a = np.abs(v)
    ax, ay, az = a[..., 0], a[..., 1], a[..., 2]
    return np.where(az >= np.maximum(ax, ay), 2, np.where(ay >= ax, 1, 0))


def cube_face_coords(r: np.ndarray) -> np.ndarray:
    """``(s, t, face)`` of directions ``r`` (``(..., 3)``), in r's float type: the numpy definition
    of ``cube_face``, which cube-map sampling (:mod:`texgraph.textures.cube`) shares."""
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    axis = dominant_axis(r)
    major = np.where(axis == 2, z, np.where(axis == 1, y, x))
    neg = major < 0
    face = (2 * axis + neg).astype(r.dtype)
    # The sc and tc columns of GL 4.6 table 8.19, per face: +X −X +Y −Y +Z −Z.
    sc = np.where(axis == 2, np.where(neg, -x, x), np.where(axis == 1, x, np.where(neg, z, -z)))
    tc = np.where(axis == 1, np.where(neg, -z, z), -y)
    m = np.abs(major)
    zero = m == 0
    safe = np.where(zero, 1, m)
    s = np.where(zero, 0.5, 0.5 * (sc / safe + 1))
    t = np.where(zero, 0.5, 0.5 * (tc / safe + 1))
    return np.stack(np.broadcast_arrays(s, t, face), axis=-1)
