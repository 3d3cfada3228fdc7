"""Heights of a displaced object at its vertices, by the interpreter: the CPU mesh pass's vertex
stage (texgraph/scene/displace.py tessellates and moves; texgraph/scene/meshgl.py is the GL one)."""
from __future__ import annotations

import math

import numpy as np

from ..backends import interp
from ..inputs import SEEDS
from ..ir import Graph, NodeBuilder
from ..types import BOOL, FLOAT, VEC3
from .displace import HEIGHT, Vertices

POSITION = "displaced_position"  # the output of :func:`position_graph`
FLT_MAX = float(np.finfo(np.float32).max)


def vertex_layout(v: Vertices) -> tuple[int, int, dict[str, np.ndarray]]:
    """The vertices laid out as the pixels of a small bake, row by row from the top: its width,
    its height and its renderer inputs (the vertices' own, padded with zeros; derivative seeds
    zero: a vertex has no footprint).  Vertex k is pixel k of an output reshaped to (W·H, C)."""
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
    return w, rows, extra


def heights_cpu(height: Graph, v: Vertices, precision: str = "f32") -> np.ndarray:
    """h at every vertex by the interpreter, over the bake of :func:`vertex_layout`."""
    w, rows, extra = vertex_layout(v)
    out = interp.evaluate(height, w, rows, outputs=[HEIGHT], precision=precision, extra=extra)[HEIGHT]
    h = out.reshape(-1)[:len(v.position)].astype(np.float64)
    return np.where(np.isfinite(h), h, 0.0)  # a non-finite height moves nothing


def position_graph(height: Graph, scale: float) -> Graph:
    """The height graph with one output more, :data:`POSITION`: the displaced position as the GL
    vertex stage computes it (texgraph/scene/meshgl.py), ``position + (scale·h)·normal`` with a
    non-finite h taken as 0, in the graph's own operations, so that the cross-check's error model
    bounds the two vertex stages' difference as it bounds any output."""
    g = height.rebuild(list(height.nodes), {n.id: n.id for n in height.nodes})
    g.outputs, g.output_spans = dict(height.outputs), dict(height.output_spans)
    b = NodeBuilder(g)
    h = g.outputs[HEIGHT]
    finite = b.op("le", (b.op("abs", (h,), FLOAT), b.const(FLT_MAX)), BOOL)  # false for NaN and ±∞
    h = b.op("select", (finite, h, b.const(0.0)), FLOAT)
    moved = b.add(b.input("position", VEC3), b.mul(b.mul(b.const(float(np.float32(scale))), h), b.input("normal", VEC3)))
    g.outputs = {POSITION: moved}
    g.output_spans = {POSITION: height.output_spans.get(HEIGHT)}
    return g



def cpu_vertex_stage(height: Graph, v: Vertices, scale: float) -> tuple[None, np.ndarray]:
    """The heights at the vertices by the interpreter (the positions are moved in float64 by
    :func:`texgraph.scene.displace.displaced`)."""
    return None, heights_cpu(height, v)


def cpu_positions(hgraph: Graph, v: Vertices, scale: float) -> tuple[np.ndarray, np.ndarray]:
    """The displaced vertex positions (float64) and heights by the interpreter: what
    :func:`texgraph.scene.meshgl.displace_vertices` computes in the vertex stage."""
    h = heights_cpu(hgraph, v)
    return v.position.astype(np.float64) + (scale * h)[:, None] * v.normal.astype(np.float64), h
