"""Relief ops: bump mapping from a height graph, normal maps (decode, encode, blend), as composites.

Every op here is written once, as IR over existing primitives (texgraph/passes/expand.py), so
its numpy, GLSL and derivative follow from theirs.  ``bump`` reads the surface through the
built-in inputs (``world_position``, ``world_normal``, ``uv``, ``tangent``, ``bitangent``) and
the compiler's exact derivatives of them and of the height (``dx``/``dy``, lowered by the derive
pass): in a 2D bake those are the bake grid's, in a scene the camera's ray differentials (the
scene pass replaces the inputs by the hit's values, texgraph/scene/assemble.py).

Conventions (docs/relief.md has every formula):

* tangent space is right-handed (T, B, N): x along the tangent (increasing u), y along the
  bitangent (increasing v), z along the surface's own normal; (0, 0, 1) is the unperturbed normal;
* normal maps store a unit vector n as rgb = n·½ + ½; the green channel points along +v
  (``convention: opengl``) or along −v (``convention: directx``);
* a height displaces the surface along its normal by ``scale·height`` in the surface's units (the
  unit square of a bake; world units in a scene).
"""
from __future__ import annotations

import math

import numpy as np

from .. import textures
from ..diagnostics import CompileError, Diagnostic
from ..ir import Node, NodeBuilder
from ..textures import glsl as texglsl
from ..types import BOOL, FLOAT, RGBA, VEC2, VEC3
from .evaluate import Eval, eval_node
from .registry import PIECEWISE_CONSTANT, composite, get, op

F = "relief"
BUMP = "bump mapping"  # the effect classes compile --explain reports
NORMAL_MAP = "normal map"
UP = (0.0, 0.0, 1.0)  # the unperturbed tangent-space normal


# ---------------------------------------------------------------- IR building blocks
def _as(b: NodeBuilder, v: int, t) -> int:
    """``v`` as type ``t`` of the same width (a colour read as a vector: the same components)."""
    return v if b.type(v) == t else b.op("construct", (v,), t)


def _cmp(b: NodeBuilder, name: str, x: int, y: int) -> int:
    return b.op(name, (x, y), BOOL)


def _select(b: NodeBuilder, cond: int, x: int, y: int) -> int:
    return b.op("select", (cond, x, y), b.type(x))


def _cross(b: NodeBuilder, x: int, y: int) -> int:
    return b.op("cross", (x, y), VEC3)


def _normalize(b: NodeBuilder, v: int) -> int:
    return b.op("normalize", (v,), b.type(v))


def _unit_or(b: NodeBuilder, v: int, fallback: int) -> int:
    """``normalize(v)``, and ``fallback`` where ``v`` is the zero vector (normalize gives exactly
    0 there and a unit vector everywhere else, so its squared length tells them apart)."""
    n = _normalize(b, v)
    return _select(b, _cmp(b, "gt", b.dot(n, n), b.const(0.5)), n, fallback)


def _flip_green(b: NodeBuilder, v: int, convention: str) -> int:
    """``v`` with its y negated for DirectX-convention maps (green along −v)."""
    if convention == "opengl":
        return v
    return b.mul(v, b.const((1.0, -1.0, 1.0), b.type(v)))


def _constant(b: NodeBuilder, nid: int) -> tuple | None:
    """The value of node ``nid`` of the graph being built if it depends on constants only (in
    float64, by the ops' own numpy implementations, as constant folding computes it)."""
    g = b.graph
    values: dict[int, np.ndarray] = {}
    for k in sorted(g.reachable([nid])):
        n = g.nodes[k]
        if not get(n.op).pure or n.op in ("input", "param"):
            return None
        ev = Eval(np.float64)
        args = [values[a][0] if g.nodes[a].type.width == 1 else values[a] for a in n.args]
        with np.errstate(all="ignore"):
            values[k] = np.asarray(eval_node(ev, g, n, args), dtype=np.float64).reshape(-1)
    return tuple(float(x) for x in values[nid])


def _check_finite(b: NodeBuilder, node: Node, nid: int, what: str) -> None:
    """A constant argument that is NaN or infinite is a mistake, reported where it is written."""
    value = _constant(b, nid)
    if value is not None and not all(math.isfinite(x) for x in value):
        bad = "NaN" if any(math.isnan(x) for x in value) else "infinite"
        span = b.graph.nodes[nid].span or node.span
        raise CompileError(Diagnostic(f"the {what} of '{node.op}' is {bad}", span,
                                      hint=f"give '{node.op}' a finite {what}, e.g. {what}: 0.05"))


# ---------------------------------------------------------------- bump
def _bump(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    height, scale = args
    _check_finite(b, node, scale, "scale")
    form, space = node.attr("form"), node.attr("space")
    if _constant(b, height) is not None or _constant(b, scale) == (0.0,):
        # Nothing to bend: the unperturbed normal, with no derivative and no tangent frame.
        return b.const(UP, VEC3) if space == "tangent" else b.input("world_normal", VEC3)
    hx, hy = b.op("dx", (height,), FLOAT), b.op("dy", (height,), FLOAT)
    p = b.input("world_position", VEC3)
    n = b.input("world_normal", VEC3)
    px, py = b.op("dx", (p,), VEC3), b.op("dy", (p,), VEC3)
    zero = b.const(0.0)
    if form == "gradient":
        # Mikkelsen 2010: the surface gradient of the height from the screen derivatives of the
        # position and of the height, no parametrisation and no tangent frame needed.
        r1, r2 = _cross(b, py, n), _cross(b, n, px)
        det = b.dot(px, r1)
        grad = b.div(b.add(b.mul(r1, hx), b.mul(r2, hy)), det)  # 0 where det is (edge-on)
        if space == "world":
            flat = _cmp(b, "eq", b.op("length", (grad,), FLOAT), zero)
            return _select(b, flat, n, _normalize(b, b.sub(n, b.mul(grad, scale))))
        # Its components along the tangent frame: the tangent-space normal.
        gt = b.dot(grad, b.input("tangent", VEC3))
        gb = b.dot(grad, b.input("bitangent", VEC3))
    else:
        # Blinn 1978 with the parametrisation's derivatives: ∂h/∂u, ∂h/∂v and ∂p/∂u, ∂p/∂v from the
        # screen derivatives (the 2×2 system of uv's Jacobian J, solved by Cramer's rule; det J's
        # magnitude cancels), each slope per unit length along the frame's axes.
        uv = b.input("uv", VEC2)
        du, dv = b.op("dx", (uv,), VEC2), b.op("dy", (uv,), VEC2)
        ux, vx, uy, vy = b.swizzle(du, 0), b.swizzle(du, 1), b.swizzle(dv, 0), b.swizzle(dv, 1)
        sign = b.op("sign", (b.sub(b.mul(ux, vy), b.mul(vx, uy)),), FLOAT)
        along_u = b.op("length", (b.sub(b.mul(px, vy), b.mul(py, vx)),), FLOAT)  # |∂p/∂u|·|det J|
        along_v = b.op("length", (b.sub(b.mul(py, ux), b.mul(px, uy)),), FLOAT)  # |∂p/∂v|·|det J|
        gt = b.div(b.mul(sign, b.sub(b.mul(hx, vy), b.mul(hy, vx))), along_u)
        gb = b.div(b.mul(sign, b.sub(b.mul(hy, ux), b.mul(hx, uy))), along_v)
        if space == "world":
            g = b.add(b.mul(b.input("tangent", VEC3), gt), b.mul(b.input("bitangent", VEC3), gb))
            flat = _cmp(b, "eq", b.op("length", (g,), FLOAT), zero)
            return _select(b, flat, n, _normalize(b, b.sub(n, b.mul(g, scale))))
    flat = b.op("and", (_cmp(b, "eq", gt, zero), _cmp(b, "eq", gb, zero)), BOOL)
    bent = _normalize(b, b.op("construct", (b.neg(b.mul(gt, scale)), b.neg(b.mul(gb, scale)), b.const(1.0)), VEC3))
    return _select(b, flat, b.const(UP, VEC3), bent)


composite("bump", "bump(height: float, scale: float = 1.0, form: enum(gradient|blinn) = gradient, "
          "space: enum(tangent|world) = tangent) -> vec3",
          """The shading normal of the surface displaced along its normal by `scale·height` (bump mapping).

`height` is any float graph, procedural or sampled; its slope comes from the compiler's exact
derivatives (`dx`, `dy`: the bake grid's, or a scene's ray differentials), so nothing is
sampled twice and nothing depends on the pixel's neighbours. `scale` is in the surface's units:
the unit square of a 2D bake, world units in a scene.

`form: gradient` (the default) is Mikkelsen's surface gradient (2010): with σx = dx(p),
σy = dy(p) the screen derivatives of the world position and N the normal,
`∇h = (dx(h)·(σy × N) + dy(h)·(N × σx)) / (σx·(σy × N))` and `n′ = normalize(N − scale·∇h)`;
it needs no uv and no tangent frame, so it works under any mapping. `form: blinn` is Blinn's
(1978) `n′ = normalize(N − T·scale·∂h/∂t − B·scale·∂h/∂b)`, the slopes per unit length along the
tangent frame, from uv's derivatives. The two agree wherever the parametrisation is orthogonal
(planes, spheres, cylinders, a bake).

`space: tangent` (the default) gives the normal in the tangent frame (x along T, y along B, z
along N): in a 2D bake it is the tangent-space normal map of `height` (`encode_normal` writes it
as rgb), in a scene what a material's `normal` channel takes. `space: world` gives the world-space
normal, for `surface(normal: ..., normal_space: world)`; with `form: gradient` it builds no tangent
frame at all.

Where the height does not change (a constant, a step's flat sides) the result is exactly (0, 0, 1)
(or N); where the derivatives are degenerate (a surface seen edge-on, a uv that does not vary) the
slope is 0; a height's jump gives the finite slope its derivative rule gives. A constant `scale`
that is NaN or infinite is a diagnostic.""",
          build=_bump, family=F, effect=BUMP)


# ---------------------------------------------------------------- normal maps
def _normal_from_map(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    rgb = _as(b, args[0], VEC3)
    m = _flip_green(b, b.sub(b.mul(rgb, b.const(2.0)), b.const(1.0, VEC3)), node.attr("convention"))
    fallback = b.const(UP, VEC3) if node.attr("space") == "tangent" else b.input("normal", VEC3)
    return _unit_or(b, m, fallback)


composite("normal_from_map", "normal_from_map(rgb: vec3, convention: enum(opengl|directx) = opengl, "
          "space: enum(tangent|object) = tangent) -> vec3",
          """A unit normal from a normal-map texel: `normalize(2·rgb − 1)`, the unperturbed normal where that is zero.

Normal maps store x, y, z in [−1, 1] as colours in [0, 1] (read them as data: `texture n: 2d =
"..." (data)`). `convention: opengl` (the default) takes green along +v (the bitangent); `directx`
takes it along −v and negates y. A texel that is not unit length is normalised; one that decodes
to the zero vector (rgb exactly ½) gives the unperturbed normal: (0, 0, 1) for `space: tangent`
(the default, what a material's `normal` channel takes), the object's own `normal` for
`space: object` (an object-space map, for `surface(normal: ..., normal_space: object)`).""",
          build=_normal_from_map, family=F, effect=NORMAL_MAP)


def _encode_normal(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    n = _flip_green(b, _as(b, args[0], VEC3), node.attr("convention"))
    return b.add(b.mul(n, b.const(0.5)), b.const(0.5, VEC3))


composite("encode_normal", "encode_normal(n: vec3, convention: enum(opengl|directx) = opengl) -> vec3",
          """A unit normal as a normal-map texel: `rgb = n·½ + ½` (y negated first for `convention: directx`).

The inverse of `normal_from_map`: `output normals: vec3 = encode_normal(bump(height, 0.05))`
bakes a tangent-space normal map from a height. The result is data, a `vec3`, so an output of
it is written to PNG and TIFF as it is (a `color` output would be sRGB-encoded), ready to be read
back with `texture n: 2d = "..." (data)`.""",
          build=_encode_normal, family=F)


def _blend_normals(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    up = b.const(UP, VEC3)
    base, detail = (_unit_or(b, _as(b, a, VEC3), up) for a in args)
    if node.attr("mode") == "whiteout":
        xy = b.add(b.swizzle(base, 0, 1), b.swizzle(detail, 0, 1))
        z = b.mul(b.swizzle(base, 2), b.swizzle(detail, 2))
        return _unit_or(b, b.op("construct", (xy, z), VEC3), up)
    # Reoriented normal mapping: the detail rotated by the rotation that takes +z to the base.
    t = b.add(base, up)
    u = b.mul(detail, b.const((-1.0, -1.0, 1.0), VEC3))
    r = b.sub(b.mul(t, b.div(b.dot(t, u), b.swizzle(t, 2))), u)
    return _unit_or(b, r, up)


composite("blend_normals", "blend_normals(base: vec3, detail: vec3, mode: enum(rnm|whiteout) = rnm) -> vec3",
          """A detail normal map laid onto a base one, both tangent-space normals (from `normal_from_map`).

`mode: rnm` (the default) is reoriented normal mapping (Barré-Brisebois & Hill 2012): the detail
rotated by the rotation that takes +z to the base, `t = base + (0, 0, 1)`, `u = detail·(−1, −1, 1)`,
`r = t·(t·u)/t.z − u`; a flat detail gives the base and a flat base the detail. `mode: whiteout`
is `normalize((base.xy + detail.xy, base.z·detail.z))`, cheaper and flatter on strong details.
Both inputs are normalised first (the zero vector counts as flat), and so is the result; a base
pointing straight down (t.z = 0) gives −u normalised, finite.""",
          build=_blend_normals, family=F, effect=NORMAL_MAP)


# ---------------------------------------------------------------- parallax
# Parallax (docs/relief.md has every formula): the height map h in [0, 1] describes the surface
# z = scale·h of bump mapping, seen through the polygon at its top, z = scale: at a point of the
# polygon the surface lies at depth s = 1 − h below it, in units of `scale`.  The view ray that
# meets the polygon at uv, seen from the tangent-space direction V toward the eye, is at
# uv + shift·d at depth d, with shift = −scale·V.xy/V.z (uv per unit depth).
PARALLAX_LOOP = "parallax loop"
# Each mode's effect (marked by the builder, not around every call: a scale of 0 builds nothing).
PARALLAX_KIND = {"pom": "parallax occlusion mapping", "steep": "steep parallax",
                 "simple": "parallax with offset limiting"}
MAX_PARALLAX_STEPS = 128  # the GLSL loop's constant bound (glsl/relief.glsl), and the steps' limit
VIEW_Z_MIN = 1.0 / 64  # |V.z| is taken as at least this: a grazing view shifts by at most 64·scale
AUTO = (0.0, 0.0, 0.0)  # the `view` (and `light`) that means the surface's own


def hold(b: NodeBuilder, x: int) -> int:
    return b.op("hold", (x,), b.type(x))


op("hold", "hold(x: T) -> T",
   """`x`, with a derivative of zero: the value is held across the pixel.

`dx(hold(x))` and `dy(hold(x))` are 0, so nothing that `x` depends on is differentiated. `parallax`
returns `uv + hold(offset)`: later lookups at the shifted uv take the original uv's footprint
(as Tatarchuk's `tex2Dgrad` with the original derivatives does), and the march's many height
lookups are never differentiated.""",
   numpy=lambda ev, x: x, glsl="{x}", family=F, accuracy="exact",
   derivative_doc=("`hold(x)`", "0", ""), derivative=PIECEWISE_CONSTANT)


def _height_texture(attrs: dict, pname: str = "tex") -> tuple[str, str] | None:
    """A diagnostic for a texture that cannot be a height map, or None."""
    ref = attrs[pname]
    tex = ref.texture
    if tex.kind != "2d":
        return pname, f"the height map of parallax is a 2d texture; '{ref.name}' is {tex.kind}"
    if tex.channels >= 3 and tex.colorspace != "Raw":
        return pname, (f"'{ref.name}' is a colour image ({tex.channels} channels, {tex.colorspace}); a height map "
                       f"is data with the height in its first channel (declare it: texture {ref.name}: 2d = "
                       f"\"...\" (data), from a one-channel image)")
    return None


def _steps_check(op_name: str):
    """The attribute check of a march called ``op_name`` in its messages: a height map, and step
    counts from 1 to the GLSL loop's bound with min ≤ max."""
    def check(attrs: dict) -> tuple[str, str] | None:
        problem = _height_texture(attrs)
        if problem:
            return problem
        for name in ("min_steps", "max_steps"):
            if name in attrs and not 1 <= attrs[name] <= MAX_PARALLAX_STEPS:
                return name, f"'{name}' of {op_name} is 1 to {MAX_PARALLAX_STEPS}, not {attrs[name]}"
        if attrs.get("min_steps", 1) > attrs.get("max_steps", MAX_PARALLAX_STEPS):
            return "min_steps", (f"'min_steps' ({attrs['min_steps']}) is more than 'max_steps' ({attrs['max_steps']}); "
                                 "give min_steps ≤ max_steps (equal for a fixed count)")
        return None
    return check


_check_steps = _steps_check("parallax")


def _sample_height(b: NodeBuilder, node: Node, c: int, ddx: int, ddy: int) -> int:
    """``clamp(sample(height, c, ddx, ddy).r, 0, 1)``: one explicitly filtered lookup at the
    original uv's footprint."""
    texel = b.op("sample", (c, ddx, ddy), RGBA, tex=node.attr("tex"), wrap=node.attr("wrap"),
                 filter=node.attr("filter"), mip=node.attr("mip"), aniso=1, border=(0.0, 0.0, 0.0, 0.0),
                 hardware=False)
    return b.op("clamp", (b.swizzle(texel, 0), b.const(0.0), b.const(1.0)), FLOAT)


def _only2(b: NodeBuilder, v: int, when: int) -> int:
    """``v`` (a vec2) where ``when`` holds, 0 elsewhere, needed nowhere else (``only`` per component)."""
    return b.op("construct", tuple(b.op("only", (b.swizzle(v, k), when), FLOAT) for k in range(2)), VEC2)


def _march(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    """The linear search, step by step, and its result assembled from the last step back:
    ``r_i = hit_i ? offset_i : r_{i+1}``, with ``r_{i+1}`` needed only where step i did not hit
    (``only``), so the interpreter evaluates step i + 1, lookup and all, on those pixels alone."""
    uv, shift, steps, ddx, ddy = args
    limit = node.attr("max_steps")
    pom = node.attr("mode") == "pom"
    zero, one = b.const(0.0), b.const(1.0)
    n = b.op("clamp", (steps, one, b.const(float(limit))), FLOAT)
    step = b.div(one, n)
    found: list[tuple[int, int]] = []
    f_prev = d_prev = None
    for i in range(limit + 1):
        k = b.const(float(i))
        last = _cmp(b, "ge", k, n)
        d = _select(b, last, one, b.mul(k, step))  # the last depth is exactly 1
        h = _sample_height(b, node, b.add(uv, b.mul(shift, d)), ddx, ddy)
        f = b.sub(d, b.sub(one, h))  # ray depth − surface depth: ≥ 0 at or below the surface
        hit = b.op("or", (_cmp(b, "ge", f, zero), last), BOOL)
        at = d
        if pom and i > 0:  # the secant between the last depth above the surface and this one
            t = b.div(b.neg(f_prev), b.sub(f, f_prev))
            at = b.add(d_prev, b.mul(t, b.sub(d, d_prev)))
        found.append((hit, b.mul(shift, at)))
        f_prev, d_prev = f, d
    result = found[-1][1]  # the last step always hits (its depth is 1)
    for hit, offset in reversed(found[:-1]):
        # `only` takes a float condition (> 0 holds): 1 where step i did not hit
        result = _select(b, hit, offset, _only2(b, result, _select(b, hit, zero, one)))
    return result


def _march_call(g, node, args, helper: str, rest: str) -> str:
    """A call of a march's GLSL loop ``helper``: the height map, its level count, the uv and its
    footprint, the sampler's literals (as ``_sample_height`` reads), then ``rest``."""
    ref = node.attr("tex")
    tex = ref.texture
    fn = g.helper(helper, user=node.op)
    channels = tex.channels
    border = (0.0, 0.0, 0.0, 0.0)[:channels] + (0.0, 0.0, 0.0, 1.0)[channels:]
    lit = texglsl.literals(textures.Sampler(node.attr("filter"), node.attr("mip"), node.attr("wrap"), 1, border), "2d")
    return (f"{fn}({g.texture_name(ref.name)}, {tex.level_count}, {args['uv']}, {args['ddx']}, {args['ddy']}, "
            f"{lit['wrap']}, {lit['filter']}, {lit['mip']}, {lit['border']}, {rest})")


def _march_glsl(g, node, args):
    """The native lowering: one loop of constant bound (``glsl/relief.glsl``) that returns at the
    first step at or below the surface, the expansion's operations in its order."""
    return _march_call(g, node, args, "parallax_march", f"{args['shift']}, {args['steps']}, {node.attr('max_steps')}, "
                                                        f"{'true' if node.attr('mode') == 'pom' else 'false'}")


_SAMPLING = ("wrap: enum(repeat|mirror|clamp|border) = repeat, "
             "filter: enum(nearest|bilinear|bicubic|sharp|smooth) = bilinear, mip: enum(none|nearest|linear) = linear")

composite("parallax_march",
          "parallax_march(tex: texture, uv: vec2, shift: vec2, steps: float = 16.0, ddx: vec2 = 0, ddy: vec2 = 0, "
          f"mode: enum(pom|steep) = pom, max_steps: const int = 32, {_SAMPLING}) -> vec2",
          """The linear search of `parallax` along a shift of your own: the uv offset where the ray `uv + shift·d` (d the depth, 0 to 1) first meets the height map `tex`.

The ray is tested at depths d_i = i/n, i = 0, 1, …, n (n = `steps` clamped to [1, `max_steps`]; the
last depth is exactly 1), against the surface depth `1 − clamp(height(uv + shift·d_i).r, 0, 1)`;
the first d_i at or below the surface ends the search. `mode: steep` returns `shift·d_i` there;
`mode: pom` (the default) the secant between the two last depths, `shift·d*` with
`d* = d_{i−1} + t·(d_i − d_{i−1})`, `t = −f_{i−1}/(f_i − f_{i−1})`, `f = d − (1 − h)`. Every lookup
is filtered explicitly at the footprint `ddx`, `ddy` (by default that of `uv`). The GLSL loop
(constant bound 128) returns at the first hit; the interpreter evaluates each step only on the
pixels that have not hit yet (docs/relief.md).""",
          build=_march, glsl=_march_glsl, family=F, accuracy="arith", check_attrs=_check_steps,
          effect=None)


def _adaptive_steps(b: NodeBuilder, node: Node, run: int, ddx: int, ddy: int) -> int:
    """One step per texel of the level the lookups read (the texel of level 0, or the footprint's
    length if larger) along a march's run ``run`` in uv, between min_steps and max_steps."""
    w, h = node.attr("tex").texture.size(0)
    texel = b.const(1.0 / max(w, h))
    if node.attr("mip") != "none":
        foot = b.op("max", (b.op("length", (ddx,), FLOAT), b.op("length", (ddy,), FLOAT)), FLOAT)
        foot = _select(b, _cmp(b, "lt", foot, b.const(1e30)), foot, b.const(1e30))  # NaN, ∞: huge
        texel = b.op("max", (texel, foot), FLOAT)
    count = b.op("ceil", (b.div(b.op("length", (run,), FLOAT), texel),), FLOAT)
    return b.op("clamp", (count, b.const(float(node.attr("min_steps"))), b.const(float(node.attr("max_steps")))), FLOAT)


def _tangent_view(b: NodeBuilder, view: int, surface: str = "view") -> int:
    """The unit tangent-space direction toward the eye (or, with ``surface="to_light"``, toward
    the first light): the surface's own (that input in the tangent frame) for the default
    argument, else the argument normalised ((0, 0, 1) where it is 0)."""
    if _constant(b, view) == AUTO:
        v = b.input(surface, VEC3)
        comps = [b.dot(v, b.input(name, VEC3)) for name in ("tangent", "bitangent", "world_normal")]
        return b.op("construct", tuple(comps), VEC3)
    return _unit_or(b, view, b.const(UP, VEC3))


def _marked(b: NodeBuilder, node: Node, value: int, name: str) -> int:
    """``value`` inside an effect marker that ``compile --explain`` reports as needed by ``node``."""
    return b.op("effect", (value,), b.type(value), name=name, by=node.op)


def _parallax(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    uv, scale, view, ddx, ddy = args
    _check_finite(b, node, scale, "scale")
    if _constant(b, scale) == (0.0,):
        return uv  # no depth: no shift, no lookup, no loop
    vt = _tangent_view(b, view)
    xy = b.swizzle(vt, 0, 1)
    mode = node.attr("mode")
    if mode == "simple":
        # Welsh 2004, offset limiting: the shift at the depth read at uv itself, not divided by V.z.
        h0 = _sample_height(b, node, uv, ddx, ddy)
        offset = b.mul(b.neg(b.mul(xy, scale)), b.sub(b.const(1.0), h0))
        return b.add(uv, hold(b, _marked(b, node, offset, f"{PARALLAX_KIND[mode]} '{node.op}'")))
    vz = b.op("max", (b.op("abs", (b.swizzle(vt, 2),), FLOAT), b.const(VIEW_Z_MIN)), FLOAT)
    shift = b.neg(b.mul(xy, b.div(scale, vz)))
    steps = _adaptive_steps(b, node, shift, ddx, ddy)
    offset = b.op("parallax_march", (uv, shift, steps, ddx, ddy), VEC2, tex=node.attr("tex"),
                  mode="pom" if mode == "pom" else "steep", max_steps=node.attr("max_steps"),
                  wrap=node.attr("wrap"), filter=node.attr("filter"), mip=node.attr("mip"))
    offset = _marked(b, node, offset, f"{PARALLAX_LOOP} of '{node.op}'")
    return b.add(uv, hold(b, _marked(b, node, offset, f"{PARALLAX_KIND[mode]} '{node.op}'")))


composite("parallax",
          "parallax(tex: texture, uv: vec2, scale: float = 0.05, mode: enum(pom|steep|simple) = pom, "
          "min_steps: const int = 4, max_steps: const int = 32, view: vec3 = (0, 0, 0), ddx: vec2 = 0, ddy: vec2 = 0, "
          f"{_SAMPLING}) -> vec2",
          """The uv shifted by parallax: where the view ray through `uv` meets the height map's surface, for every later lookup of the material.

`tex` is the height map, a 2d data texture whose first channel is the height h in [0, 1] (1 at the polygon, 0
`scale` below it, in uv units: the surface `bump(h, scale)` shades). With V the unit direction
toward the eye in the tangent frame (the scene's own by default; `view:` gives one, for a 2D bake,
whose default view is straight on and shifts nothing) and `shift = −scale·V.xy/max(|V.z|, 1/64)`:

- `mode: simple` (Welsh 2004, offset limiting): `uv − scale·V.xy·(1 − h(uv))`, one lookup;
- `mode: steep`: the first of n + 1 depths d_i = i/n along `uv + shift·d` at or below the
  surface (McGuire & McGuire 2005);
- `mode: pom` (the default; Tatarchuk 2006): the same linear search, then the secant between its
  last two depths.

The step count n is one per texel of the level the lookups read along the ray's run `|shift|`,
`clamp(ceil(|shift| / max(texel, footprint)), min_steps, max_steps)`: few facing the surface, many
at grazing angles (1 ≤ min_steps ≤ max_steps ≤ 128; equal for a fixed count). Every lookup is
filtered explicitly at the footprint of the original uv (`ddx`, `ddy`, by default `dx(uv)`,
`dy(uv)`), and the result is `uv + hold(offset)`: its derivatives are the original uv's. In GLSL
the search is a loop of constant bound that ends at the first hit; the interpreter evaluates
each step only on the pixels still searching. Self-shadowing is `parallax_shadow`. A constant
`scale` of NaN or infinity, a colour image or a step count out of range is a diagnostic.""",
          build=_parallax, family=F, check_attrs=_check_steps)


# ---------------------------------------------------------------- parallax self-shadowing
# Toward the first light (docs/relief.md, "Self-shadowing"): from the point the view ray found,
# at uv and height h0 = h(uv), the ray toward the tangent-space light direction L (L.z > 0) rises
# through the height field, over uv + run·t at height z = h0 + (1 − h0)·t, t ∈ [0, 1] (the polygon
# at t = 1), with run = lshift·(1 − h0) and lshift = scale·L.xy/max(L.z, 1/64) (uv per unit height).
SHADOW = "parallax self-shadowing"
SHADOW_LOOP = "parallax shadow loop"


def _shadow_march(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    """The occlusion along the light's ray, step by step: s_j at t_j = j/n, j = 1 … n − 1, their
    running maximum, assembled from the last step back as ``_march`` does, with step j + 1
    needed only where the maximum is below 1 and steps remain (``only``)."""
    uv, run, h0, steps, penumbra, ddx, ddy = args
    limit = node.attr("max_steps")
    hard = node.attr("mode") == "hard"
    zero, one = b.const(0.0), b.const(1.0)
    n = b.op("clamp", (steps, one, b.const(float(limit))), FLOAT)
    step = b.div(one, n)
    rise = b.sub(one, h0)
    acc = zero
    found: list[tuple[int, int]] = [(_cmp(b, "ge", one, n), zero)]  # n = 1: no step at all
    for j in range(1, limit):
        k = b.const(float(j))
        t = b.mul(k, step)
        h = _sample_height(b, node, b.add(uv, b.mul(run, t)), ddx, ddy)
        z = b.add(h0, b.mul(rise, t))  # the ray's height
        if hard:
            s = _select(b, _cmp(b, "gt", h, z), one, zero)
        else:  # the height above the ray, fading with the distance from the point (Tatarchuk)
            s = b.op("clamp", (b.div(b.mul(b.sub(h, z), b.sub(one, t)), penumbra), zero, one), FLOAT)
        acc = b.op("max", (acc, s), FLOAT)
        done = b.op("or", (_cmp(b, "ge", acc, one), _cmp(b, "ge", b.add(k, one), n)), BOOL)
        found.append((done, acc))
    result = found[-1][1]  # the last step ends every march (j + 1 = max_steps ≥ n)
    for done, value in reversed(found[:-1]):
        result = _select(b, done, value, b.op("only", (result, _select(b, done, zero, one)), FLOAT))
    return result


def _shadow_march_glsl(g, node, args):
    """The native lowering: one loop of constant bound (``glsl/relief.glsl``) that ends once the
    occlusion reaches 1 or the steps run out, the expansion's operations in its order."""
    return _march_call(g, node, args, "parallax_shadow_march",
                       f"{args['run']}, {args['height']}, {args['steps']}, {args['penumbra']}, "
                       f"{node.attr('max_steps')}, {'true' if node.attr('mode') == 'hard' else 'false'}")


composite("parallax_shadow_march",
          "parallax_shadow_march(tex: texture, uv: vec2, run: vec2, height: float, steps: float = 16.0, "
          "penumbra: float = 0.25, ddx: vec2 = 0, ddy: vec2 = 0, mode: enum(soft|hard) = soft, "
          f"max_steps: const int = 32, {_SAMPLING}) -> float",
          """The march of `parallax_shadow` along a run of your own: the occlusion (0 lit, 1 in shadow) of the point at `uv` and `height` by the height map `tex`, toward the light whose ray rises over `uv + run·t`.

At t_j = j/n, j = 1 … n − 1 (n = `steps` clamped to [1, `max_steps`]), the ray is at height
`z_j = height + (1 − height)·t_j` over `uv + run·t_j`, where the map's height is
`h_j = clamp(tex(uv + run·t_j).r, 0, 1)`. `mode: hard` gives 1 if any h_j > z_j, else 0;
`mode: soft` (the default; Tatarchuk 2006) the largest `clamp((h_j − z_j)·(1 − t_j)/penumbra, 0, 1)`.
Every lookup is filtered explicitly at the footprint `ddx`, `ddy` (by default that of `uv`). The
GLSL loop (constant bound 128) ends once the occlusion is 1 or the steps run out; the interpreter
evaluates each step only on the pixels still marching (docs/relief.md).""",
          build=_shadow_march, glsl=_shadow_march_glsl, family=F, accuracy="arith",
          check_attrs=_steps_check("parallax_shadow_march"), effect=None)


def _check_penumbra(b: NodeBuilder, node: Node, penumbra: int) -> None:
    """A constant penumbra of a soft shadow must be finite and above 0 (it divides the occlusion)."""
    _check_finite(b, node, penumbra, "penumbra")
    value = _constant(b, penumbra)
    if node.attr("mode") == "soft" and value is not None and value[0] <= 0.0:
        span = b.graph.nodes[penumbra].span or node.span
        raise CompileError(Diagnostic(f"the penumbra of '{node.op}' is {value[0]:g}; a soft shadow's is above 0",
                                      span, hint="give a penumbra above 0 (0.25 is the default), or mode: hard"))


def _parallax_shadow(b: NodeBuilder, node: Node, args: tuple[int, ...]) -> int:
    uv, scale, light, penumbra, ddx, ddy = args
    _check_finite(b, node, scale, "scale")
    _check_penumbra(b, node, penumbra)
    zero, one = b.const(0.0), b.const(1.0)
    if _constant(b, scale) == (0.0,):
        return one  # no depth: nothing casts a shadow (no lookup, no loop, no frame)
    lt = _tangent_view(b, light, "to_light")
    lz = b.swizzle(lt, 2)
    above = _cmp(b, "gt", lz, zero)  # a light at or below the surface's plane: fully shadowed
    lshift = b.mul(b.swizzle(lt, 0, 1), b.div(scale, b.op("max", (lz, b.const(VIEW_Z_MIN)), FLOAT)))
    h0 = _sample_height(b, node, uv, ddx, ddy)
    run = b.mul(lshift, b.sub(one, h0))
    # Nothing to march where the light is below, or the run is empty (the point at the polygon, a
    # light straight above): one step, which the march takes as none.
    marching = b.op("and", (above, _cmp(b, "gt", b.op("length", (run,), FLOAT), zero)), BOOL)
    steps = _select(b, marching, _adaptive_steps(b, node, run, ddx, ddy), one)
    occlusion = b.op("parallax_shadow_march", (uv, run, h0, steps, penumbra, ddx, ddy), FLOAT,
                     tex=node.attr("tex"), mode=node.attr("mode"), max_steps=node.attr("max_steps"),
                     wrap=node.attr("wrap"), filter=node.attr("filter"), mip=node.attr("mip"))
    occlusion = _marked(b, node, occlusion, f"{SHADOW_LOOP} of '{node.op}'")
    factor = _select(b, above, b.sub(one, occlusion), zero)
    return _marked(b, node, factor, f"{SHADOW} ({node.attr('mode')}) '{node.op}'")


composite("parallax_shadow",
          "parallax_shadow(tex: texture, uv: vec2, scale: float = 0.05, light: vec3 = (0, 0, 0), "
          "mode: enum(soft|hard) = soft, penumbra: float = 0.25, min_steps: const int = 4, max_steps: const int = 32, "
          f"ddx: vec2 = 0, ddy: vec2 = 0, {_SAMPLING}) -> float",
          """The self-shadowing of a parallax-mapped surface toward the first light: 1 lit, 0 in shadow, for a material's `shadow` channel.

`uv` is the point `parallax` found (its result, read at height h0 = h(uv) of the height map
`tex`, a 2d data texture as for `parallax`, with the same `scale`). With L the unit direction
toward the light in the tangent frame (the scene's first light, `to_light`, by default; `light:`
gives one, for a 2D bake, whose default light is straight above and casts no shadow), the ray
from the point toward the light rises over `uv + run·t` at height `h0 + (1 − h0)·t`, t from 0 to
1 (the polygon), with `run = scale·L.xy/max(L.z, 1/64)·(1 − h0)`, and is tested at n steps,
`n = clamp(ceil(|run| / max(texel, footprint)), min_steps, max_steps)`:

- `mode: soft` (the default; Tatarchuk 2006): `1 − clamp(max_j (h_j − z_j)·(1 − t_j)/penumbra, 0, 1)`,
  the height of the highest blocker over the ray (in units of `scale`), fading with its distance;
  a blocker `penumbra` above the ray at the point shadows it fully;
- `mode: hard`: 0 where any h_j is above the ray, else 1.

A light at or below the surface (L.z ≤ 0) gives 0 with no march, and so does no light; a light
straight above or a point at the polygon give 1 with no march, an all-zero or all-one map 1. In
GLSL the march is a loop of constant bound that ends once the point is fully shadowed; the
interpreter evaluates each step only on the pixels still marching. A constant `scale` or `penumbra` of NaN or infinity, a soft `penumbra` ≤ 0, a
colour image or a step count out of range is a diagnostic.""",
          build=_parallax_shadow, family=F, check_attrs=_steps_check("parallax_shadow"))
