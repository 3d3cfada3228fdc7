"""Rendering a scene graph on either backend: the mesh pass first (when the scene has meshes),
then the graph, which does the rest (texgraph/scene/assemble.py)."""
from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

import numpy as np

from ..inputs import MESH_INPUTS
from ..ir import Graph
from . import displace, heights, meshcast, meshgl
from .camera import rays, screen_uv
from .meshcast import PlacedMesh


def placed_meshes(graph: Graph, width: int | None = None, height: int | None = None,
                  mesh_pass: str = "cpu") -> list:
    """The scene's meshes with their placement, for the mesh pass; a displaced object's mesh is
    tessellated and displaced for an image of ``width``×``height`` by ``mesh_pass``'s backend
    (texgraph/scene/displace.py)."""
    out = []
    for o in graph.scene.drawn_by_mesh_pass:
        if o.displacement is not None:
            if width is None or height is None:
                raise ValueError("a displaced object's mesh needs the image size")
            stage = meshgl.displace_vertices if mesh_pass == "gl" else heights.cpu_vertex_stage
            mesh = displace.displaced_mesh(graph.scene, o, width, height, mesh_pass, stage)
        else:
            mesh = o.mesh
        out.append(PlacedMesh(mesh, o.matrix, o.index))
    return out


def mesh_records(graph: Graph, width: int, height: int, mesh_pass: str) -> dict[str, np.ndarray] | None:
    """The mesh pass's per-pixel records ``(H·W, C)`` (texgraph/inputs.py ``RENDERER_INPUTS``),
    cast on the CPU or rasterised by GL; None when the graph reads none."""
    read = [i for i in graph.used_inputs() if i in MESH_INPUTS]
    if graph.scene is None or not read:
        return None
    placed = placed_meshes(graph, width, height, mesh_pass)
    camera = graph.scene.camera
    tangents = "mesh_tangent" in read  # a normal-mapped mesh: the pass interpolates them too
    if mesh_pass == "gl":
        records = meshgl.gbuffer(placed, camera, width, height, tangents)
    else:
        origins, dirs = rays(camera, screen_uv(width, height), width / height)
        records = meshcast.cast(placed, origins, dirs, tangents)
    return {k: np.asarray(records[k], dtype=np.float32).reshape(width * height, -1) for k in read}


@contextmanager
def mesh_inputs(graph: Graph, width: int, height: int, mesh_pass: str) -> Iterator[dict | None]:
    """The renderer inputs for drawing ``graph`` with the mesh pass of a backend
    (:attr:`texgraph.backends.registry.Backend.mesh_pass`): on GL, the mesh pass's own
    textures, which the scene's shader reads in place (no read-back and upload again), released
    afterwards; on the CPU, :func:`mesh_records`."""
    read = [i for i in graph.used_inputs() if i in MESH_INPUTS]
    if mesh_pass != "gl" or graph.scene is None or not read:
        yield mesh_records(graph, width, height, mesh_pass)
        return
    textures = meshgl.gbuffer_textures(placed_meshes(graph, width, height, "gl"), graph.scene.camera, width, height,
                                       "mesh_tangent" in read)
    try:
        yield {k: textures[k] for k in read}
    finally:
        for tex in textures.values():
            tex.release()
