"""Scene ops: the marker the scene pass puts on each effect it builds, and the material-channel
conversions (docs/scenes.md).  Normal maps and bump mapping are the relief family's (texgraph/ops/relief.py)."""
from __future__ import annotations

from ..ir import Node, NodeBuilder
from .registry import composite, op

F = "scene"


def _effect_d(d, node, dargs):
    return dargs[0]


op("effect", "effect(x: A) -> A",
   "The value `x`, marked as the result of one effect of a scene (a light, an intersection, the "
   "tangent frame...): what `texgraph compile --explain` reports. Evaluates to `x`.",
   numpy=lambda ev, x, *, name, by=None: x, glsl=lambda g, node, args: args["x"], family=F, hidden=True,
   accuracy="exact", derivative=_effect_d)


def _region_d(d, node, dargs):
    if dargs[0] is None:
        return None
    return d.op("region", (dargs[0], node.args[1]), node.type, objects=node.attr("objects"))


op("region", "region(x: A, index: float) -> A",
   "The value `x`, needed only at pixels whose hit object `index` is one of `objects`: a material "
   "channel before the scene picks it per object. Evaluates to `x`; the interpreter evaluates what "
   "only a region needs on that region's pixels alone (docs/scenes.md).",
   numpy=lambda ev, x, index, *, objects: x, glsl=lambda g, node, args: args["x"], family=F, hidden=True,
   accuracy="exact", derivative=_region_d)


def _roughness_from_smoothness(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    (s,) = args
    t = b.type(s)
    return b.op("clamp", (b.sub(b.const(1.0, t), s), b.const(0.0, t), b.const(1.0, t)), t)


composite("roughness_from_smoothness", "roughness_from_smoothness(smoothness: T) -> T",
          """Perceptual roughness from a smoothness (gloss) map: `1 − smoothness`, clamped to [0, 1].

Materials take roughness (GGX's α is roughness², docs/scenes.md); a map authored as smoothness, as
Unity's and many scanned materials are, converts with this op.""",
          build=_roughness_from_smoothness, family=F)
