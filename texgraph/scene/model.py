"""What a scene declares: camera, lights, environment, materials and objects (docs/scenes.md).

The resolver builds these from the scene declarations; material channels stay graph values (node
ids of the file's graph, kept as outputs named ``<material>.<channel>``) until the scene pass
(:mod:`texgraph.scene.assemble`) turns the whole scene into one graph.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..diagnostics import Span
from ..types import COLOR, FLOAT, VEC3, Type
from .camera import Camera

# Material channels: type and default.  Roughness is perceptual (α = roughness², docs/scenes.md);
# `normal` is a unit vector in the material's `normal_space`: by default tangent space (+z: the
# surface's own normal), or object or world space (docs/relief.md); `shadow` scales the first
# light's direct light (1 lit, 0 shadowed: `parallax_shadow`, docs/relief.md).
CHANNELS: dict[str, tuple[Type, tuple[float, ...]]] = {
    "albedo": (COLOR, (0.8, 0.8, 0.8)),
    "metallic": (FLOAT, (0.0,)),
    "roughness": (FLOAT, (0.5,)),
    "specular": (FLOAT, (0.5,)),
    "normal": (VEC3, (0.0, 0.0, 1.0)),
    "emission": (COLOR, (0.0, 0.0, 0.0)),
    "opacity": (FLOAT, (1.0,)),
    "shadow": (FLOAT, (1.0,)),
}

# The spaces a material's `normal` channel may be given in (`surface(normal_space: ...)`).
NORMAL_SPACES = ("tangent", "object", "world")


def channel_output(material: str, channel: str) -> str:
    """The graph output that carries a material channel until the scene pass (no source name
    contains a dot, so these never collide with a file's own outputs)."""
    return f"{material}.{channel}"


@dataclass(frozen=True)
class Light:
    name: str
    kind: str  # "directional" | "point"
    vector: tuple[float, float, float]  # direction the light travels (directional) or position
    color: tuple[float, float, float]
    intensity: float
    span: Span | None = None


@dataclass(frozen=True)
class Environment:
    name: str
    kind: str  # "color" | "latlong" | "cube"
    color: tuple[float, float, float] = (0.0, 0.0, 0.0)
    texture: Any = None  # a TextureInfo for latlong and cube
    intensity: float = 1.0
    ambient: tuple[float, float, float] | None = None  # None: the environment's mean
    span: Span | None = None


@dataclass(frozen=True)
class Material:
    name: str
    channels: tuple[str, ...]  # the channels the declaration sets (the rest take CHANNELS' defaults)
    span: Span | None = None
    normal_space: str = "tangent"  # one of NORMAL_SPACES: the space the `normal` channel is in


@dataclass(frozen=True)
class SceneObject:
    name: str
    shape: str  # plane | box | sphere | cylinder | mesh
    material: str
    index: int
    matrix: np.ndarray = field(compare=False)  # 4×4 object to world (column vectors, affine)
    size: tuple[float, ...] = ()  # plane (w, d) or () for infinite; box (x, y, z); sphere (r,); cylinder (r, h)
    mesh: Any = None  # a texgraph.scene.mesh.Mesh
    span: Span | None = None
    # A texgraph.scene.displace.Displacement: the object is tessellated and displaced, and drawn
    # by the mesh pass whatever its shape (docs/relief.md, "Displacement").
    displacement: Any = None

    @property
    def by_mesh_pass(self) -> bool:
        """Whether the mesh pass draws this object (a mesh, or a displaced primitive)."""
        return self.shape == "mesh" or self.displacement is not None


@dataclass
class Scene:
    camera: Camera | None = None
    lights: list[Light] = field(default_factory=list)
    environment: Environment | None = None
    materials: dict[str, Material] = field(default_factory=dict)
    objects: list[SceneObject] = field(default_factory=list)
    # The compiled height graph of each displaced object (by object index), made by the scene pass.
    heights: dict[int, Any] = field(default_factory=dict, compare=False, repr=False)

    @property
    def meshes(self) -> list[SceneObject]:
        return [o for o in self.objects if o.shape == "mesh"]

    @property
    def drawn_by_mesh_pass(self) -> list[SceneObject]:
        """Meshes and displaced primitives: every object the mesh pass draws."""
        return [o for o in self.objects if o.by_mesh_pass]


def object_matrix(translate: tuple[float, ...], rotate: tuple[float, ...], scale: tuple[float, ...]) -> np.ndarray:
    """T · Rz · Ry · Rx · S: scale first, then rotate about x, y, z (degrees), then translate."""
    ax, ay, az = (math.radians(a) for a in rotate)
    cx, sx, cy, sy, cz, sz = math.cos(ax), math.sin(ax), math.cos(ay), math.sin(ay), math.cos(az), math.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    m = np.eye(4)
    m[:3, :3] = rz @ ry @ rx @ np.diag(scale)
    m[:3, 3] = translate
    return m
