"""Built-in inputs: the per-pixel values a graph may read, and how a 2D bake defines them.

In a scene (docs/scenes.md) every surface input is the value at the visible hit of the pixel's
camera ray, computed by the scene graph itself; in a 2D bake the unit square is the surface, seen
straight on: world and eye space are object space, the normal is +z.
"""
from __future__ import annotations

from .types import FLOAT, VEC2, VEC3, VEC4, Type

# Canonical order: generated GLSL functions take the inputs they need in this order.
INPUTS: dict[str, tuple[Type, str]] = {
    "uv": (VEC2, "Texture coordinates. In a 2D bake of W×H pixels, pixel (i, j) (j counted from the "
                 "bottom row) has uv = ((i + ½)/W, (j + ½)/H): texel centres, v pointing up. On a scene "
                 "object: its surface parametrisation (docs/scenes.md), or a mesh's own."),
    "position": (VEC3, "Object-space position. In a 2D bake it is the point (u, v, 0) of the unit "
                       "square, so `position * 4` tiles four noise cells across the image."),
    "normal": (VEC3, "Object-space unit surface normal (the geometric one: a material's `normal` "
                     "channel bends only the shading normal). In a 2D bake (0, 0, 1)."),
    "world_position": (VEC3, "World-space position. In a 2D bake it equals `position`."),
    "world_normal": (VEC3, "World-space unit normal. In a 2D bake (0, 0, 1)."),
    "eye_position": (VEC3, "Eye-space position: x right, y up, looking down −z from the camera. In a "
                           "2D bake it equals `position`."),
    "eye_normal": (VEC3, "Eye-space unit normal. In a 2D bake (0, 0, 1)."),
    "tangent": (VEC3, "World-space unit tangent: the direction of increasing u on the surface (zero "
                      "where uv does not vary). In a 2D bake (1, 0, 0)."),
    "bitangent": (VEC3, "World-space unit bitangent: the direction of increasing v. In a 2D bake "
                        "(0, 1, 0)."),
    "view": (VEC3, "World-space unit vector from the surface toward the eye. In a 2D bake (0, 0, 1)."),
    "to_light": (VEC3, "World-space unit vector from the surface toward the scene's first light "
                       "((0, 0, 0) in a scene without lights). In a 2D bake (0, 0, 1), straight above."),
}

# The values of the surface inputs that do not vary over a 2D bake.
BAKE_CONSTANTS: dict[str, tuple[float, ...]] = {
    "normal": (0.0, 0.0, 1.0), "world_normal": (0.0, 0.0, 1.0), "eye_normal": (0.0, 0.0, 1.0),
    "tangent": (1.0, 0.0, 0.0), "bitangent": (0.0, 1.0, 0.0), "view": (0.0, 0.0, 1.0),
    "to_light": (0.0, 0.0, 1.0),
}
# Inputs that equal ``position`` in a 2D bake.
BAKE_ALIASES: dict[str, str] = {"world_position": "position", "eye_position": "position"}

# Derivative seeds: how each input changes from one pixel to the next along the pixel grid's x
# (to the right) and y (up: increasing v and gl_FragCoord.y).  A source file cannot name them;
# the derive pass reads them where a graph asks for a derivative (dx, dy, filterwidth), and only
# then does a generated function take them (after the inputs above, in this order).  A 2D bake
# defines them from its size; a scene computes them from the camera (ray differentials).
SEEDS: dict[str, tuple[Type, str]] = {
    "uv_dx": (VEC2, "∂uv/∂x, the change of uv from a pixel to the next on its right. In a 2D bake "
                    "of W×H pixels it is (1/W, 0)."),
    "uv_dy": (VEC2, "∂uv/∂y, the change of uv from a pixel to the next above it (increasing v). In a "
                    "2D bake of W×H pixels it is (0, 1/H)."),
    "position_dx": (VEC3, "∂position/∂x. In a 2D bake it is (1/W, 0, 0)."),
    "position_dy": (VEC3, "∂position/∂y (up). In a 2D bake it is (0, 1/H, 0)."),
}

# The seeds of each input that has them: (along x, along y).  An input mapped to None is constant
# over a bake (its derivative is zero).
DERIVATIVES: dict[str, tuple[str, str] | None] = {
    "uv": ("uv_dx", "uv_dy"), "position": ("position_dx", "position_dy"),
    "world_position": ("position_dx", "position_dy"), "eye_position": ("position_dx", "position_dy"),
    **{name: None for name in BAKE_CONSTANTS},
}

# Inputs a renderer supplies and no source file can name: the image's aspect ratio W/H (constant),
# and the mesh pass's per-pixel hit record (texgraph/scene/meshcast.py).  The hit record is held
# constant across a pixel: the scene graph differentiates the ray against the hit triangle's plane.
RENDERER_INPUTS: dict[str, tuple[Type, str]] = {
    "aspect": (FLOAT, "The image's width over its height."),
    "mesh_hit": (VEC4, "Nearest mesh hit: (t, object index, triangle index, 1), or (0, −1, −1, 0)."),
    "mesh_position": (VEC3, "World-space point of the mesh hit."),
    "mesh_object_position": (VEC3, "Object-space point of the mesh hit."),
    "mesh_normal": (VEC3, "Object-space interpolated normal at the mesh hit."),
    "mesh_face_normal": (VEC3, "Object-space normal of the hit triangle's plane."),
    "mesh_uv": (VEC2, "Interpolated texture coordinates at the mesh hit."),
    "mesh_grad_u": (VEC3, "Object-space gradient of u within the hit triangle's plane."),
    "mesh_grad_v": (VEC3, "Object-space gradient of v within the hit triangle's plane."),
    "mesh_tangent": (VEC4, "Object-space interpolated unit tangent at the mesh hit (increasing u), "
                           "and the bitangent's handedness in w."),
}
HELD: frozenset[str] = frozenset(RENDERER_INPUTS)
MESH_INPUTS: tuple[str, ...] = tuple(n for n in RENDERER_INPUTS if n.startswith("mesh_"))

# Every input a generated function may take, in canonical order.
ALL_INPUTS: dict[str, tuple[Type, str]] = {**INPUTS, **SEEDS, **RENDERER_INPUTS}
