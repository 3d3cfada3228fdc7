"""The camera: how a pixel becomes a ray, defined once (numpy here; the scene graph builds the same
maths as IR, and the GL mesh pass projects with the matrix that inverts it).

Screen coordinates are the bake's ``uv``: pixel (i, j), j counted from the bottom row, has
s = ((i + ½)/W, (j + ½)/H).  With n = 2s − 1 (normalised device coordinates) and the camera's
orthonormal frame (right r, up u, forward f; f = normalize(target − eye), r = normalize(f × up),
u = r × f):

* perspective (vertical field of view φ): origin = eye,
  direction = normalize(f + n.x·tan(φ/2)·aspect·r + n.y·tan(φ/2)·u);
* orthographic (view height h): origin = eye + (n.x·aspect·r + n.y·u)·h/2, direction = f.

``aspect`` is W/H.  Ray parameters t are distances along the unit direction.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..diagnostics import Span


@dataclass(frozen=True)
class Camera:
    """A camera placed by eye, target and up; ``fov`` (degrees, vertical) for perspective,
    ``height`` (world units) for orthographic."""

    kind: str  # "perspective" | "orthographic"
    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    up: tuple[float, float, float]
    fov: float = 45.0
    height: float = 2.0
    span: Span | None = None

    def frame(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(right, up, forward), orthonormal, in float64 (validated cameras only)."""
        f = np.subtract(self.target, self.eye, dtype=np.float64)
        f /= np.linalg.norm(f)
        r = np.cross(f, np.asarray(self.up, dtype=np.float64))
        r /= np.linalg.norm(r)
        return r, np.cross(r, f), f

    def problem(self) -> str | None:
        """Why this camera cannot be used, or None."""
        f = np.subtract(self.target, self.eye, dtype=np.float64)
        if not np.all(np.isfinite(f)) or np.linalg.norm(f) < 1e-9:
            return "the camera's eye and target are the same point"
        if np.linalg.norm(self.up) < 1e-9:
            return "the camera's up vector has zero length"
        c = np.cross(f / np.linalg.norm(f), np.asarray(self.up, dtype=np.float64) / np.linalg.norm(self.up))
        if np.linalg.norm(c) < 1e-6:
            return "the camera's up vector is parallel to its view direction"
        if self.kind == "perspective" and not 0.0 < self.fov < 180.0:
            return f"the field of view must lie strictly between 0 and 180 degrees (got {self.fov:g})"
        if self.kind == "orthographic" and not self.height > 0.0:
            return f"the orthographic view height must be positive (got {self.height:g})"
        return None

    @property
    def tan_half(self) -> float:
        return math.tan(math.radians(self.fov) / 2)


def rays(camera: Camera, uv: np.ndarray, aspect: float, dtype=np.float64) -> tuple[np.ndarray, np.ndarray]:
    """Origins and unit directions ``(P, 3)`` of the rays through screen points ``uv`` ``(P, 2)``."""
    r, u, f = (np.asarray(v, dtype=dtype) for v in camera.frame())
    n = np.asarray(uv, dtype=dtype) * dtype(2) - dtype(1)
    nx, ny = n[:, :1], n[:, 1:2]
    if camera.kind == "perspective":
        k = dtype(camera.tan_half)
        d = f + (nx * (k * dtype(aspect))) * r + (ny * k) * u
        d = d / np.linalg.norm(d, axis=-1, keepdims=True)
        o = np.broadcast_to(np.asarray(camera.eye, dtype=dtype), d.shape)
        return o, d
    half = dtype(camera.height / 2)
    o = np.asarray(camera.eye, dtype=dtype) + (nx * (half * dtype(aspect))) * r + (ny * half) * u
    return o, np.broadcast_to(f, o.shape)


def screen_uv(width: int, height: int, dtype=np.float64) -> np.ndarray:
    """The screen point of every pixel, row 0 at the top (as images are stored), ``(H·W, 2)``."""
    u = (np.arange(width, dtype=dtype) + dtype(0.5)) / dtype(width)
    v = (np.arange(height - 1, -1, -1, dtype=dtype) + dtype(0.5)) / dtype(height)
    uu, vv = np.meshgrid(u, v)
    return np.stack([uu.ravel(), vv.ravel()], axis=-1)


def view_projection(camera: Camera, aspect: float, near: float, far: float) -> np.ndarray:
    """The 4×4 (row-major, column vectors) matrix that maps world points to GL clip space so
    that the pixel whose ray is :func:`rays` sees them: rasterisation and ray casting agree."""
    r, u, f = camera.frame()
    eye = np.asarray(camera.eye, dtype=np.float64)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = r, u, -f
    view[:3, 3] = -view[:3, :3] @ eye
    if camera.kind == "perspective":
        k = camera.tan_half
        proj = np.zeros((4, 4))
        proj[0, 0] = 1 / (k * aspect)
        proj[1, 1] = 1 / k
        proj[2, 2] = -(far + near) / (far - near)
        proj[2, 3] = -2 * far * near / (far - near)
        proj[3, 2] = -1
    else:
        half = camera.height / 2
        proj = np.eye(4)
        proj[0, 0] = 1 / (half * aspect)
        proj[1, 1] = 1 / half
        proj[2, 2] = -2 / (far - near)
        proj[2, 3] = -(far + near) / (far - near)
    return proj @ view
