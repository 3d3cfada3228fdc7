"""Layers built on images: 'decal', 'detail' and 'indexed', calls that the resolver expands into
the registered ops 'transform_uv', 'sample', 'over' and 'blend' (one definition per piece, so the
backends agree as the pieces do, and the footprint is the derive pass's, as for any 'sample').

They are expanded from the call's syntax, not from IR, because their arguments are checked and
defaulted per texture declaration (a texture's own wrap, filter and mip settings) and name the
texture itself; that is the resolver's work, so they live beside it.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from ..diagnostics import CompileError, Diagnostic, Span, did_you_mean
from ..ops.registry import get
from ..types import COLOR, FLOAT, RGBA, VEC2, VEC3, VEC4
from . import ast


@dataclass(frozen=True)
class LayerCall:
    """A call the resolver expands into registered ops.  ``expand(r, bound, call, scope)`` gets the
    resolver, the bound argument expressions and the call, and returns the result node."""
    name: str
    signature: str
    doc: str
    params: tuple[str, ...]
    required: frozenset[str]
    expand: Callable[..., int]


# Settings of the layer's 'sample' that a call may give (the wrap is the declaration's; a decal's
# is its transparent border).
_SAMPLE_SETTINGS = ("filter", "mip", "aniso")


def _kw(name: str, value: ast.Expr) -> ast.KeywordArg:
    return ast.KeywordArg(name, value, value.span)


def _vec2(x: float, y: float, span: Span) -> ast.Vector:
    return ast.Vector(span, [ast.Number(span, repr(x)), ast.Number(span, repr(y))])


def _sample_call(bound: dict[str, ast.Expr], uv: ast.Expr, call: ast.Call, extra: list[ast.KeywordArg]):
    """The layer's ``sample(tex, uv, ...)``, with the call's own sampler settings passed on."""
    kwargs = extra + [_kw(n, bound[n]) for n in _SAMPLE_SETTINGS if n in bound]
    return ast.Call(call.span, "sample", call.callee_span, [bound["tex"], uv], kwargs)


def _expect(r, nid: int, types, span: Span, what: str) -> None:
    t = r.t(nid)
    if t not in types:
        raise CompileError(Diagnostic(f"{what}; got {t}", span))


def _check_args(r, name: str, bound: dict[str, ast.Expr], types: dict[str, object], scope) -> None:
    """Each argument checked against the layer's own signature first, so that a mistake is named
    by the call the user wrote rather than by the op it expands into."""
    r.check_texture_arg(name, "tex", bound["tex"])
    for pname, t in types.items():
        if pname in bound:
            r.coerce(r.expr(bound[pname], scope), t, bound[pname].span, f"argument '{pname}' of '{name}' must be {t}")


def _decal(r, bound: dict[str, ast.Expr], call: ast.Call, scope) -> int:
    s = call.span
    _check_args(r, "decal", bound, {"uv": VEC2, "center": VEC2, "size": VEC2, "rotation": FLOAT}, scope)
    center = bound.get("center") or _vec2(0.5, 0.5, s)
    size = bound.get("size") or _vec2(1.0, 1.0, s)
    # The decal's own coordinates, (0, 0) to (1, 1) across it: R·((uv − center)/size) + ½.
    local = ast.Call(s, "transform_uv", call.callee_span, [bound["uv"]], [
        _kw("translate", ast.Binary(center.span, "-", _vec2(0.5, 0.5, center.span), center, center.span)),
        _kw("scale", ast.Binary(size.span, "/", ast.Number(size.span, "1.0"), size, size.span)),
        _kw("pivot", center)] + ([_kw("rotate", bound["rotation"])] if "rotation" in bound else []))
    transparent = ast.Vector(s, [ast.Number(s, "0.0")] * 4)
    top = r.expr(_sample_call(bound, local, call, [_kw("wrap", ast.Name(s, "border")),
                                                   _kw("border", transparent)]), scope)
    base = r.expr(bound["base"], scope)
    _expect(r, base, (COLOR, RGBA), bound["base"].span, "the base of 'decal' is a color or an rgba")
    out = r.apply("over", [top, base], [s, bound["base"].span], s, "'decal'")
    return out if r.t(base) == RGBA else r.graph.add("swizzle", (out,), COLOR, s, index=(0, 1, 2))


def _detail(r, bound: dict[str, ast.Expr], call: ast.Call, scope) -> int:
    s = call.span
    mode = bound.get("mode")
    modes = next(p.choices for p in get("blend").params if p.name == "mode")  # blend's own modes
    if mode is not None and not (isinstance(mode, ast.Name) and mode.name in modes):
        got = mode.name if isinstance(mode, ast.Name) else "an expression"
        raise CompileError(Diagnostic(f"'mode' of 'detail' is one of {', '.join(modes)}; got {got}",
                                      mode.span, hint=did_you_mean(got, modes)))
    _check_args(r, "detail", bound, {"uv": VEC2, "repeat": VEC2}, scope)
    base = r.expr(bound["base"], scope)
    _expect(r, base, (FLOAT, VEC2, VEC3, VEC4, COLOR, RGBA), bound["base"].span,
            "the base of 'detail' is a float, a vector or a colour")
    uv = ast.Binary(bound["repeat"].span, "*", bound["uv"], bound["repeat"], bound["repeat"].span)
    texel = r.expr(_sample_call(bound, uv, call, []), scope)
    width = r.t(base).width
    top = texel if width == 4 else r.graph.add("swizzle", (texel,), r.t(base), s, index=tuple(range(width)))
    amount = bound.get("amount")
    opacity = r.coerce(r.expr(amount, scope), FLOAT, amount.span, "argument 'amount' of 'detail' must be float") \
        if amount is not None else r.graph.add("const", (), FLOAT, s, value=(1.0,))
    return r.apply("blend", [base, top, opacity], [bound["base"].span, s, s], s, "'detail'",
                   attrs={"mode": mode.name if mode is not None else "multiply"})


def _indexed(r, bound: dict[str, ast.Expr], call: ast.Call, scope) -> int:
    s = call.span
    r.check_texture_arg("indexed", "ids", bound["ids"])
    _check_args(r, "indexed", bound, {"uv": VEC2, "repeat": VEC2, "scale": FLOAT}, scope)
    if r.texture_kind(bound["tex"]) != "2darray":
        raise CompileError(Diagnostic(f"'tex' of 'indexed' is a 2darray texture; "
                                      f"'{bound['tex'].name}' is {r.texture_kind(bound['tex'])}", bound["tex"].span))
    if r.texture_kind(bound["ids"]) != "2d":
        raise CompileError(Diagnostic(f"'ids' of 'indexed' is a 2d texture; "
                                      f"'{bound['ids'].name}' is {r.texture_kind(bound['ids'])}", bound["ids"].span))
    # The id of the map's texel under uv, exactly: nearest, level 0, scaled to the layer number.
    texel = ast.Call(s, "sample", call.callee_span, [bound["ids"], bound["uv"]],
                     [_kw("filter", ast.Name(s, "nearest")), _kw("mip", ast.Name(s, "none"))])
    layer = ast.Binary(s, "*", ast.Swizzle(s, texel, "r", s), bound.get("scale") or ast.Number(s, "255.0"), s)
    coord = bound["uv"] if "repeat" not in bound else \
        ast.Binary(bound["repeat"].span, "*", bound["uv"], bound["repeat"], bound["repeat"].span)
    # The footprint is that of the coordinate within a layer: the layer has none.
    zero = ast.Number(s, "0.0")
    feet = [_kw(n, ast.Vector(s, [ast.Call(s, d, s, [coord], []), zero])) for n, d in (("ddx", "dx"), ("ddy", "dy"))]
    return r.expr(_sample_call(bound, ast.Vector(s, [coord, layer]), call, feet), scope)


LAYER_CALLS = {c.name: c for c in (
    LayerCall(
        "decal",
        "decal(base: color|rgba, tex: texture, uv: vec2, center: vec2 = (0.5, 0.5), size: vec2 = (1, 1), "
        "rotation: float = 0.0, filter: enum = <texture's>, mip: enum = <texture's>, aniso: const int = 1) "
        "-> base's type",
        """A texture placed by its own transform and composited with its alpha over `base`.

The decal's coordinates are `L = R(rotation)·((uv − center)/size) + ½`, (0, 0) to (1, 1) across
it, so it is centred on `center`, `size` across and turned clockwise by `rotation` radians.
The result is `over(sample(tex, L, wrap: border, border: (0, 0, 0, 0)), base)` (`.rgb` of it for a
color base): outside the decal the border is transparent and `base` shows through. It is that
composition of `transform_uv`, `sample` and `over`, so the footprint is `dx(L)`, `dy(L)` as for any
`sample`; `filter`, `mip` and `aniso` are passed on to it.""",
        ("base", "tex", "uv", "center", "size", "rotation") + _SAMPLE_SETTINGS,
        frozenset({"base", "tex", "uv"}), _decal),
    LayerCall(
        "detail",
        "detail(base: float|color|rgba, tex: texture, uv: vec2, repeat: float|vec2, "
        "mode: enum(normal|multiply|screen|add|overlay) = multiply, amount: float = 1.0, "
        "filter: enum = <texture's>, mip: enum = <texture's>, aniso: const int = 1) -> base's type",
        """A second texture at a high repeat combined with `base` by a blend mode.

`blend(base, t, mode, opacity: amount)` with `t = sample(tex, uv·repeat)` (its first channels, as
many as `base` has: `.r` for a float, `.rgb` for a color). With the default `multiply` this is
`base·mix(1, t, amount)`; `overlay` leaves `base` unchanged where `t` is ½, the usual choice for a
detail map stored around ½. `repeat` is a value (a param can drive it); the footprint is that of
`uv·repeat`.""",
        ("base", "tex", "uv", "repeat", "mode", "amount") + _SAMPLE_SETTINGS,
        frozenset({"base", "tex", "uv", "repeat"}), _detail),
    LayerCall(
        "indexed",
        "indexed(tex: texture 2darray, ids: texture 2d, uv: vec2, repeat: float|vec2 = 1.0, scale: float = 255.0, "
        "filter: enum = <texture's>, mip: enum = <texture's>, aniso: const int = 1) -> rgba",
        """The layer of the 2D array `tex` that the index map `ids` chooses, per texel of `ids`.

The layer is `k = sample(ids, uv, filter: nearest, mip: none).r · scale`, the id of the map's
texel under `uv` (with the default 255, an 8-bit data image storing the layer number as its
code; 1 for a float image of whole numbers). The result is
`sample(tex, (uv·repeat, k), ddx: (dx(uv·repeat), 0), ddy: (dy(uv·repeat), 0))`: the layer is
rounded to the nearest whole index and clamped, as `sample` does, and the footprint is that of the
coordinate within a layer, so a change of layer at a texel edge does not blur the image.""",
        ("tex", "ids", "uv", "repeat", "scale") + _SAMPLE_SETTINGS,
        frozenset({"tex", "ids", "uv"}), _indexed),
)}
