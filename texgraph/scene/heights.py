"""Heights of a displaced object at its vertices, by the interpreter: the CPU mesh pass's vertex
stage (texgraph/scene/displace.py tessellates and moves; texgraph/scene/meshgl.py is the GL one)."""
from __future__ import annotations

import math

import numpy as np

from ..backends import interp
from ..inputs import SEEDS
from ..ir import Graph
from .displace import HEIGHT, Vertices


def heights_cpu(height: Graph, v: Vertices, precision: str = "f32") -> np.ndarray:
    """h at every vertex by the interpreter: the vertices laid out as a small image whose
    renderer inputs are theirs (derivative seeds zero: a vertex has no footprint)."""
    V = len(v.position)
    w = max(1, math.ceil(math.sqrt(V)))
    rows = max(1, -(-V // w))
    extra = {}
    for name, x in v.inputs().items():
        pad = np.zeros((w * rows, x.shape[1]), np.float32)
        pad[:V] = x
        extra[name] = pad
    for name, (t, _) in SEEDS.items():
        extra[name] = np.zeros((w * rows, t.width), np.float32)
    out = interp.evaluate(height, w, rows, outputs=[HEIGHT], precision=precision, extra=extra)[HEIGHT]
    h = out.reshape(-1)[:V].astype(np.float64)
    return np.where(np.isfinite(h), h, 0.0)  # a non-finite height moves nothing



def cpu_vertex_stage(height: Graph, v: Vertices, scale: float) -> tuple[None, np.ndarray]:
    """The heights at the vertices by the interpreter (the positions are moved in float64 by
    :func:`texgraph.scene.displace.displaced`)."""
    return None, heights_cpu(height, v)


def cpu_positions(hgraph: Graph, v: Vertices, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The displaced vertex positions (float64) and heights by the interpreter: what
    :func:`texgraph.scene.meshgl.displace_vertices` computes in the vertex stage."""
    h = heights_cpu(hgraph, v)
    return v.position.astype(np.float64) + (scale * h)[:, None] * v.normal.astype(np.float64), h
