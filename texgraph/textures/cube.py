"""Cube-map sampling with seamless filtering: the numpy definition, which
``texgraph/glsl/texture_cube.glsl`` mirrors tap for tap (docs/textures.md, "Cube maps").

* **Face and face coordinates** of a direction are ``cube_face``'s (:func:`texgraph.ops.mapping.
  cube_face_coords`: GL 4.6 table 8.19 with the llvmpipe/D3D10 tie rule, z over y over x).  The
  direction is made finite first: NaN → 0, clamped to ±:data:`DIR_LIMIT`; the zero vector is +Z
  at its centre, as ``cube_face`` gives.
* **Frames.**  :data:`FRAMES` inverts that table: face ``f`` at face coordinates ``(sc, tc)``
  (``2s − 1``, ``2t − 1``) and distance ``m`` is the direction ``m·N + sc·S + tc·T``.  Its
  vectors are signed unit axes, so both directions of the change of frame are exact in floats.
* **Footprint** (the quotient rule on the major axis): with ``(sc', tc', m')`` the frame's
  components of a screen derivative of the direction, ``s' = ½(sc' − q_s·m')/m`` and
  ``t' = ½(tc' − q_t·m')/m`` (``q = 2·(s, t) − 1``; 0 where m = 0), made finite like any
  derivative; then the 2D sampler's rules on a face of ``n × n`` texels (level, anisotropic count).
* **Anisotropic taps** move the *direction*: tap k looks up ``r + (k/(N + 1) − ½)·D``, D the
  major screen derivative of r, each through its own face, so no tap lands off a face (the 2D
  sampler's loop, :func:`texgraph.textures.sampling.filter_taps`, with the face as the tap's locator).
* **Seamless taps.**  A filter tap ``(i, j)`` of face f at a level of n texels is first clamped
  to ``[−n, 2n − 1]`` (at most a face beyond).  Inside the face it is that texel.  Outside in one
  axis it is the texel of the adjacent face reached by folding the face's plane over the edge:
  the tap's centre on the plane, scaled by n, ``P = n·N + SC·S + TC·T`` with ``SC = 2i + 1 − n``,
  ``TC = 2j + 1 − n``, is folded (the coordinate beyond the edge, ``|SC| = n + e``, becomes
  ``±n``, the normal's ``n`` becomes ``n − e``), and the texel under the folded direction in the
  face ``cube_face`` gives it (``⌊s·n⌋``, ``⌊t·n⌋``).  That is the texel at the same depth beyond
  the edge, in the same row, for every n.  Outside in both axes (a corner, where no texel is) it
  is the mean ``(a + b + c)·⅓`` of the three texels meeting at that corner: this face's corner
  texel and the two across its edges, as seamless GL implementations do.
* **Nearest** interpolation reads the texel ``⌊s·n⌋, ⌊t·n⌋`` clamped into the face (the tie
  rule has chosen the face; no tap crosses an edge).

Cube maps ignore ``wrap`` and the border colour: their filtering is seamless.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from . import sampling
from .faces import cube_face_coords
from ..types import PRECISIONS
from .sampling import Sampler, axis_taps, finite_derivative, radial_weight
from .texture import Texture

DIR_LIMIT = 2.0**126  # finite directions: every quotient and sum stays below float32's 2^128
# Per face (+X −X +Y −Y +Z −Z): the unit axes S, T, N with direction = m·N + sc·S + tc·T, the
# inverse of cube_face's table: +X (sc, tc, ma) = (−z, −y, x) gives S = −z, T = −y, N = +x, etc.
FRAMES = np.array([
    [(0, 0, -1), (0, -1, 0), (1, 0, 0)],
    [(0, 0, 1), (0, -1, 0), (-1, 0, 0)],
    [(1, 0, 0), (0, 0, 1), (0, 1, 0)],
    [(1, 0, 0), (0, 0, -1), (0, -1, 0)],
    [(1, 0, 0), (0, -1, 0), (0, 0, 1)],
    [(-1, 0, 0), (0, -1, 0), (0, 0, -1)],
], dtype=np.float64)


def direction(r: np.ndarray) -> np.ndarray:
    """A direction made finite: NaN → 0, clamped to ±DIR_LIMIT (same dtype)."""
    return np.where(np.isnan(r), 0, np.clip(r, -DIR_LIMIT, DIR_LIMIT)).astype(r.dtype)


def in_frame(v: np.ndarray, face: np.ndarray) -> np.ndarray:
    """``(v·S, v·T, v·N)`` of face ``face`` for each vector of ``v`` (``(P, 3)``), exactly."""
    fr = FRAMES.astype(v.dtype)[face]  # (P, 3 axes, 3 components)
    return np.einsum("pac,pc->pa", fr, v)


def fold(face: np.ndarray, i: np.ndarray, j: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(face, i, j) of the texel a tap ``(i, j)`` of ``face`` outside the face in one axis reads
    (the module docstring's fold).  Integer arrays; ``i, j`` within ``[−n, 2n − 1]``."""
    sc, tc = 2 * i + 1 - n, 2 * j + 1 - n
    across_s = np.abs(sc) > n
    a = np.where(across_s, np.where(sc < 0, -n, n), sc)
    b = np.where(across_s, tc, np.where(tc < 0, -n, n))
    c = 2 * n - np.where(across_s, np.abs(sc), np.abs(tc))
    fr = FRAMES[face]  # float64: the integers are exact, and the result's dtype does not matter
    p = fr[:, 0] * a[:, None] + fr[:, 1] * b[:, None] + fr[:, 2] * c[:, None]
    st = cube_face_coords(p)
    return (st[:, 2].astype(np.int64), np.clip(np.floor(st[:, 0] * n).astype(np.int64), 0, n - 1),
            np.clip(np.floor(st[:, 1] * n).astype(np.int64), 0, n - 1))


def texel(level: np.ndarray, face: np.ndarray, i: np.ndarray, j: np.ndarray, F) -> np.ndarray:
    """The value tap ``(i, j)`` of ``face`` reads from ``level`` (``(6, n, n, c)``), seamlessly:
    ``(P, c)`` in float type F."""
    n = level.shape[1]
    i, j = np.clip(i, -n, 2 * n - 1), np.clip(j, -n, 2 * n - 1)
    in_i, in_j = (i >= 0) & (i < n), (j >= 0) & (j < n)
    ci, cj = np.clip(i, 0, n - 1), np.clip(j, 0, n - 1)
    texels = level.astype(F, copy=False)
    out = texels[face, cj, ci]
    edge = in_i ^ in_j
    if edge.any():
        k = np.nonzero(edge)[0]
        g, fi, fj = fold(face[k], i[k], j[k], n)
        out[k] = texels[g, fj, fi]
    corner = ~(in_i | in_j)
    if corner.any():
        k = np.nonzero(corner)[0]
        a = out[k]  # this face's corner texel (ci, cj)
        g, fi, fj = fold(face[k], np.where(i[k] < 0, -1, n), cj[k], n)
        b = texels[g, fj, fi]
        g, fi, fj = fold(face[k], ci[k], np.where(j[k] < 0, -1, n), n)
        c = texels[g, fj, fi]
        out[k] = (a + b + c) * F(1 / 3)
    return out


def filter_level(level: np.ndarray, s: np.ndarray, t: np.ndarray, face: np.ndarray, filt: str) -> np.ndarray:
    """Interpolate one level of a cube map at face coordinates ``(s, t)`` of ``face``, with
    seamless taps; the same taps, weights and order as the 2D sampler's
    :func:`~texgraph.textures.sampling.filter_level`.  Returns ``(P, c)``."""
    F = s.dtype.type
    n = level.shape[1]
    ax, ay = axis_taps(s, n, "clamp", filt), axis_taps(t, n, "clamp", filt)
    if filt == "nearest":
        return level.astype(F, copy=False)[face, np.clip(ay.first, 0, n - 1), np.clip(ax.first, 0, n - 1)]
    count = s.shape[0]
    acc = np.zeros((count, level.shape[3]), dtype=F)
    wsum = np.zeros(count, dtype=F)
    for j in range(ay.taps):
        for i in range(ax.taps):
            fetched = texel(level, face, ax.first + i, ay.first + j, F)
            if filt == "smooth":
                w = radial_weight(ax.offsets[i] * ax.offsets[i] + ay.offsets[j] * ay.offsets[j])
            else:
                w = ax.weights[i] * ay.weights[j]
            wsum = wsum + w
            acc = acc + w[:, None] * fetched
    return acc / wsum[:, None] if filt == "smooth" else acc


def face_derivative(st: np.ndarray, m: np.ndarray, d: np.ndarray) -> np.ndarray:
    """``(s', t')`` from a direction derivative's frame components ``d`` = (sc', tc', m') at face
    coordinates ``st`` and distance ``m`` (the quotient rule; 0 where m = 0), made finite."""
    F = st.dtype.type
    q = F(2.0) * st - F(1.0)
    num = F(0.5) * (d[:, :2] - q * d[:, 2:3])
    safe = np.where(m == 0, F(1.0), m)[:, None]
    return finite_derivative(np.where(m[:, None] == 0, F(0.0), num / safe).astype(st.dtype))


class Footprint(sampling.Footprint):
    """Where a cube-map lookup's taps go (:class:`texgraph.textures.sampling.Footprint`): the taps
    move the finite direction ``r`` along its major screen derivative, and each is located by its
    own face (``tap(k)`` gives ``(s, t, face)``)."""

    @property
    def r(self) -> np.ndarray:
        return self.origin


def footprint(tex: Texture, anisotropy: int, r: np.ndarray, ddx: np.ndarray, ddy: np.ndarray) -> Footprint:
    """The :class:`Footprint` of directions ``r`` with screen derivatives ``ddx``, ``ddy`` (each
    ``(P, 3)`` of one float type, as given: they are made finite here)."""
    F = r.dtype.type
    r, ddx, ddy = direction(r), finite_derivative(ddx), finite_derivative(ddy)
    c = cube_face_coords(r)
    face = c[:, 2].astype(np.int64)
    m = in_frame(r, face)[:, 2]
    n = F(tex.size(0)[0])
    ex = face_derivative(c[:, :2], m, in_frame(ddx, face)) * n
    ey = face_derivative(c[:, :2], m, in_frame(ddy, face)) * n
    px = ex[:, 0] * ex[:, 0] + ex[:, 1] * ex[:, 1]
    py = ey[:, 0] * ey[:, 0] + ey[:, 1] * ey[:, 1]
    return Footprint.of(r, ddx, ddy, px, py, anisotropy, cube_face_coords)


def sample(tex: Texture, sampler: Sampler, coords: Sequence, dx: Sequence | None = None,
           dy: Sequence | None = None, precision: str = "f32") -> np.ndarray:
    """Sample the cube map ``tex`` in directions ``coords`` = (x, y, z) with screen derivatives
    ``dx`` = (∂x/∂x_screen, ∂y/∂x_screen, ∂z/∂x_screen) and ``dy`` likewise (None: zero).  Returns
    ``shape + (channels,)`` in the precision's float type, as
    :func:`texgraph.textures.sampling.sample` does for the other kinds."""
    F = PRECISIONS[precision]
    if tex.kind != "cube":
        raise ValueError(f"not a cube map: a {tex.kind} texture")
    if len(coords) != 3:
        raise ValueError(f"a cube map takes 3 coordinates (a direction), not {len(coords)}")
    zeros = [0.0] * 3
    dx, dy = list(dx if dx is not None else zeros), list(dy if dy is not None else zeros)
    if len(dx) != 3 or len(dy) != 3:
        raise ValueError("a cube map takes 3 derivatives per screen axis")
    arrays = np.broadcast_arrays(*[np.asarray(a, dtype=F) for a in list(coords) + dx + dy])
    shape = arrays[0].shape
    flat = np.stack([a.reshape(-1) for a in arrays], axis=-1)  # (P, 9)
    fp = footprint(tex, sampler.anisotropy, flat[:, 0:3], flat[:, 3:6], flat[:, 6:9])

    def at_level(level: np.ndarray, idx: np.ndarray, c: np.ndarray) -> np.ndarray:
        return filter_level(level, c[:, 0], c[:, 1], c[:, 2].astype(np.int64), sampler.filter)

    return sampling.filter_taps(tex, sampler, fp, at_level).reshape(shape + (tex.channels,))
