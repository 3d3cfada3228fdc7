"""Rendering a scene graph on either backend: the mesh pass first (when the scene has meshes),
then the graph, which does the rest (texgraph/scene/assemble.py)."""
from __future__ import annotations

import numpy as np

from ..ir import Graph
from .camera import rays, screen_uv


def placed_meshes(graph: Graph) -> list:
    """The scene's meshes with their placement, for the mesh pass."""
    from .meshcast import PlacedMesh

    return [PlacedMesh(o.mesh, o.matrix, o.index) for o in graph.scene.meshes]


def mesh_records(graph: Graph, width: int, height: int, backend: str) -> dict[str, np.ndarray] | None:
    """The mesh pass's per-pixel records ``(H·W, C)`` (texgraph/inputs.py ``RENDERER_INPUTS``),
    cast on the CPU or rasterised by GL; None when the graph reads none."""
    from ..inputs import MESH_INPUTS

    read = [i for i in graph.used_inputs() if i in MESH_INPUTS]
    if graph.scene is None or not read:
        return None
    placed = placed_meshes(graph)
    camera = graph.scene.camera
    if backend == "gl":
        from . import meshgl

        records = meshgl.gbuffer(placed, camera, width, height)
    else:
        from . import meshcast

        origins, dirs = rays(camera, screen_uv(width, height), width / height)
        records = meshcast.cast(placed, origins, dirs)
    return {k: np.asarray(records[k], dtype=np.float32).reshape(width * height, -1) for k in read}
