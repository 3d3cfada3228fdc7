"""Derivative ops: ``dx``, ``dy`` and ``filterwidth`` of any float expression, along the pixel grid.

They are computed by the compiler, not by the backends: the derive pass
(:mod:`texgraph.passes.derive`) replaces each by the IR of the derivative, built by the rules the
ops declare beside their implementations, so neither backend ever evaluates these three (their
implementations say so if one is asked to).  ``select_lt`` is the per-component choice that the
rules of piecewise ops (min, max, clamp, overlay, ...) build.  docs/derivatives.md has the rules.
"""
from __future__ import annotations

import numpy as np

from .registry import op

F = "derivatives"


def _lowered_numpy(ev, e, **attrs):
    if ev.node.attr("hardware", False):
        raise RuntimeError(f"'{ev.node.op}' is a hardware derivative (derivatives='hardware'), a difference "
                           "across a GPU's 2x2 pixel quad that the interpreter cannot compute: compile "
                           "with analytic derivatives for the cpu backend")
    raise RuntimeError(f"'{ev.node.op}' reached the interpreter: the derive pass (texgraph.passes.derive) "
                       "lowers it; evaluate graphs that texgraph.pipeline has optimised")


# The GPU's own differences, for graphs compiled with derivatives='hardware' (the derive pass then
# keeps dx, dy and filterwidth, marked 'hardware'): dFdy points up, toward increasing
# gl_FragCoord.y, as texgraph's dy does.
HARDWARE_GLSL = {"dx": "dFdx", "dy": "dFdy", "filterwidth": "fwidth"}


def _lowered_glsl(g, node, args):
    if node.attr("hardware", False):
        return f"{HARDWARE_GLSL[node.op]}({args['e']})"
    raise RuntimeError(f"'{node.op}' reached the GLSL emitter: the derive pass (texgraph.passes.derive) "
                       "lowers it; emit graphs that texgraph.pipeline has optimised")


_HOW = """Computed by the compiler by forward-mode automatic differentiation through the graph (as
OSL's `Dual2`), from the derivatives of the inputs: in a W×H bake `dx(uv) = (1/W, 0)` and
`dy(uv) = (0, 1/H)`, `position` likewise. So it is the exact derivative to rounding, the same on
both backends, and not a difference of neighbouring pixels. Vectors and colours are
differentiated per component. Piecewise-constant ops (`floor`, `step`, `checker`, `cell_noise`,
comparisons) contribute zero; where an op has a kink, its rule picks one side (`abs` at 0 gives
0, `min` and `max` at a tie take the second argument's derivative). docs/derivatives.md gives
every op's rule."""

op("dx", "dx(e: T) -> T",
   f"""The derivative of `e` along the pixel grid's x axis: its change from a pixel to the next on its right.

{_HOW}""",
   numpy=_lowered_numpy, glsl=_lowered_glsl, family=F, pure=False, accuracy="exact")

op("dy", "dy(e: T) -> T",
   f"""The derivative of `e` along the pixel grid's y axis, pointing up: its change from a pixel to the next above it.

Up is the direction of increasing `uv.y` (and of `gl_FragCoord.y`), so `dy(uv.y) = 1/H`; image
rows are stored top first, so in a rendered array it is the change from a row to the one before.

{_HOW}""",
   numpy=_lowered_numpy, glsl=_lowered_glsl, family=F, pure=False, accuracy="exact")

op("filterwidth", "filterwidth(e: T) -> T",
   """`|dx(e)| + |dy(e)|`: how much `e` changes across one pixel, per component (as in OSL and RenderMan).

The width of the pixel's footprint in `e`'s units: an antialiased pattern fades out features
narrower than it, e.g. `smoothstep(0.5 - w, 0.5 + w, fract(x))` with `w = filterwidth(x)`.""",
   numpy=_lowered_numpy, glsl=_lowered_glsl, family=F, pure=False, accuracy="exact")


def _select_lt_glsl(g, node, args):
    x, y, a, b = args["x"], args["y"], args["a"], args["b"]
    if node.type.width == 1:
        return f"({x} < {y} ? {a} : {b})"
    return f"mix({b}, {a}, lessThan({x}, {y}))"  # mix with a bool vector selects, it does not blend


op("select_lt", "select_lt(x: T, y: T, a: T, b: T) -> T",
   """Per component, `a` where `x < y`, else `b`: the choice that derivative rules of piecewise ops build.""",
   numpy=lambda ev, x, y, a, b: np.where(x < y, a, b), glsl=_select_lt_glsl, family=F, hidden=True,
   accuracy="exact", derivative=lambda d, node, dargs: d.select_lt(*node.args[:2], *dargs[2:]))
