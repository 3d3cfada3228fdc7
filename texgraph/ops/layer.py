"""Layering ops: alpha compositing (`over`) and the usual blend modes, as composites (each written
once, as IR; texgraph/passes/expand.py).  "Mix by a mask" is the math family's `mix`.  Colours are
taken as linear light, as everywhere in a graph."""
from __future__ import annotations

from ..ir import Node, NodeBuilder
from .registry import composite

F = "layer"


def _over(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    """Straight-alpha over; texgraph's division (x / 0 = 0) makes no coverage at all (0, 0, 0, 0)."""
    top, bottom = args
    ta, ba = b.swizzle(top, 3), b.swizzle(bottom, 3)
    kb = b.mul(ba, b.sub(b.const(1.0), ta))
    a = b.add(ta, kb)
    rgb = b.div(b.add(b.mul(b.swizzle(top, 0, 1, 2), ta), b.mul(b.swizzle(bottom, 0, 1, 2), kb)), a)
    return b.op("construct", (rgb, a), node.type)


composite("over", "over(top: rgba, bottom: rgba) -> rgba",
          """Porter–Duff *over* with straight (unpremultiplied) alpha: `top` composited onto `bottom`.

`αₒ = αₜ + α_b(1 − αₜ)` and `Cₒ = (Cₜαₜ + C_bα_b(1 − αₜ)) / αₒ`, in linear light. Where both are
fully transparent (αₒ = 0) the result is (0, 0, 0, 0). A `color` bottom (or top) is promoted to
rgba with alpha 1, so `over(decal, base_colour)` gives an opaque result.""",
          build=_over, family=F)


def _blend(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    base, top, opacity = args
    t = node.type
    one, two = b.const(1.0, t), b.const(2.0, t)
    mode = node.attr("mode")
    if mode == "normal":
        blended = top
    elif mode == "multiply":
        blended = b.mul(base, top)
    elif mode == "add":
        blended = b.add(base, top)
    elif mode == "screen":
        blended = b.sub(one, b.mul(b.sub(one, base), b.sub(one, top)))
    else:  # overlay, per component: 2bt below ½, else 1 − 2(1 − b)(1 − t)
        dark = b.mul(two, b.mul(base, top))
        light = b.sub(one, b.mul(two, b.mul(b.sub(one, base), b.sub(one, top))))
        blended = b.op("select_lt", (base, b.const(0.5, t), dark, light), t)
    return b.add(b.mul(base, b.sub(b.const(1.0), opacity)), b.mul(blended, opacity))


composite("blend", "blend(base: T, top: T, mode: enum(normal|multiply|screen|add|overlay) = normal, "
          "opacity: float = 1.0) -> T",
          """Blends `top` onto `base` by a mode, per component, then mixes by `opacity`.

With b = base and t = top: `normal` t; `multiply` b·t; `screen` 1 − (1 − b)(1 − t); `add` b + t
(not clamped); `overlay` 2bt where b < ½, else 1 − 2(1 − b)(1 − t) (per component). The result
is `b·(1 − opacity) + mode(b, t)·opacity`; opacity 1 is the mode's result, 0 is the base. On rgba
every component, alpha included, follows the formula; for alpha compositing use `over`.""",
          build=_blend, family=F)
