"""Types on the IR being built: the promotion rules (``coerce``), declared types, vector
constructors, swizzles, and an op signature's type variables unified with its arguments (``apply``).

Every function works on a :class:`Graph` and node ids alone (no names, no scopes), and reports a
mismatch as a diagnostic at the span it is given.
"""
from __future__ import annotations

from ..diagnostics import CompileError, Diagnostic, Span
from ..ir import Graph
from ..ops.registry import OpDef, OpParam
from ..types import BOOL, BY_NAME, COLOR, FLOAT, INT, RGBA, VEC3, Type, can_convert, float_type, join, same_shape
from . import ast

SWIZZLE_SETS = ("xyzw", "rgba")


def coerce(g: Graph, nid: int, target: Type, span: Span, context: str) -> int:
    """Convert node ``nid`` to ``target`` by the promotion rules, or report a type mismatch."""
    src = g.nodes[nid].type
    if src == target:
        return nid
    if not can_convert(src, target):
        hint = None
        if src.is_float and target.is_float and src.width > target.width:
            hint = f"take components with a swizzle, e.g. '.{'xyzw'[:target.width]}'"
        if src == RGBA and target == COLOR:
            hint = "take the colour with '.rgb'"
        raise CompileError(Diagnostic(f"{context}, but the value is {src}", span, hint=hint))
    node = g.nodes[nid]
    if node.op == "const":
        v = node.attr("value")
        if target.is_float:
            v = tuple(float(x) for x in v)
            if len(v) == 1 and target.width > 1:
                v = v * target.width
            elif src == COLOR and target == RGBA:
                v = v + (1.0,)
        return g.add("const", (), target, span, value=v)
    if same_shape(src, target):
        return nid  # vec3 <-> color: same GLSL type, no node needed
    if src.base == "i":
        nid = g.add("to_float", (nid,), FLOAT, span)
        if target.width == 1:
            return nid
    if g.nodes[nid].type.width == 1:
        return g.add("splat", (nid,), target, span)
    one = g.add("const", (), FLOAT, span, value=(1.0,))
    return g.add("construct", (nid, one), target, span)  # color -> rgba


def as_declared(g: Graph, nid: int, t: Type, span: Span, context: str) -> int:
    """``coerce`` to a declared type (of a binding, an output, a fn parameter or result)."""
    nid = coerce(g, nid, t, span, context)
    if g.nodes[nid].type != t:
        # vec3 and color (vec4 and rgba) share a shape, so coerce adds no node; but a declared
        # name counts (a color output is written sRGB-encoded, a vec3 one as data): retype it.
        nid = g.add("swizzle", (nid,), t, span, index=tuple(range(t.width)))
    return nid


def expect_bool(g: Graph, nid: int, span: Span, what: str) -> int:
    """``nid`` itself, if it is a bool; else a diagnostic that ``what`` needs one."""
    t = g.nodes[nid].type
    if t != BOOL:
        raise CompileError(Diagnostic(f"{what} needs a bool, got {t}", span,
                                      hint="compare values to get a bool, e.g. 'x > 0.5'"))
    return nid


def construct(g: Graph, parts: list[int], spans: list[Span], target: Type | None, span: Span) -> int:
    """A vector of ``parts`` (scalars and shorter vectors, in order): of type ``target``, or, for
    None (a bare ``(a, b, ...)``), of as many components as the parts have."""
    parts = [coerce(g, p, FLOAT, s, "a vector component must be a number") if g.nodes[p].type.base == "i" else p
             for p, s in zip(parts, spans)]
    for p, s in zip(parts, spans):
        if not g.nodes[p].type.is_float:
            raise CompileError(Diagnostic(f"a vector component must be a number, got {g.nodes[p].type}", s))
    width = sum(g.nodes[p].type.width for p in parts)
    if target is None:
        if not 2 <= width <= 4:
            raise CompileError(Diagnostic(f"a vector has 2 to 4 components, this one has {width}", span))
        target = float_type(width)
    if len(parts) == 1 and g.nodes[parts[0]].type.width == 1 and target.width > 1:
        return g.add("splat", (parts[0],), target, span)
    if width != target.width:
        raise CompileError(Diagnostic(f"{target} needs {target.width} components, got {width}", span))
    if len(parts) == 1:
        return coerce(g, parts[0], target, span, f"cannot make {target}")
    nodes = [g.nodes[p] for p in parts]
    if all(n.op == "const" for n in nodes):
        value = tuple(float(x) for n in nodes for x in n.attr("value"))
        return g.add("const", (), target, span, value=value)
    return g.add("construct", tuple(parts), target, span)


def swizzle(g: Graph, nid: int, e: ast.Swizzle) -> int:
    """The swizzle ``e`` (``.xy``, ``.rgb``) of node ``nid``."""
    t = g.nodes[nid].type
    members = e.members
    if t.width == 1:
        raise CompileError(Diagnostic(f"cannot take '.{members}' of a {t}", e.member_span,
                                      hint="swizzles apply to vectors and colours"))
    for charset in SWIZZLE_SETS:
        if all(c in charset for c in members):
            break
    else:
        raise CompileError(Diagnostic(f"'.{members}' is not a swizzle", e.member_span,
                                      hint="use the components x, y, z, w or r, g, b, a"))
    if len(members) > 4:
        raise CompileError(Diagnostic(f"a swizzle takes at most 4 components, '.{members}' has {len(members)}",
                                      e.member_span))
    index = tuple(charset.index(c) for c in members)
    if max(index) >= t.width:
        bad = members[[i >= t.width for i in index].index(True)]
        raise CompileError(Diagnostic(f"{t} has no component '{bad}'", e.member_span,
                                      hint=f"a {t} has {t.width} components"))
    if len(index) == 1:
        rt = FLOAT
    elif charset == "rgba" and len(index) in (3, 4):
        rt = COLOR if len(index) == 3 else RGBA
    else:
        rt = float_type(len(index))
    return g.add("swizzle", (nid,), rt, e.span, index=index)


def apply(g: Graph, opdef: OpDef, args: list[int], spans: list[Span], span: Span, what: str, *,
          params: list[OpParam] | None = None, attrs: dict | None = None, extra=((), ())) -> int:
    """Unify argument types with the op's signature, insert conversions and add the node.
    ``extra`` is a ramp's stop values and their spans, which share the type variable T."""
    params = params if params is not None else opdef.value_params
    stop_values, stop_spans = extra
    all_args = list(args) + list(stop_values)
    all_spans = list(spans) + list(stop_spans)
    kinds = [p.type for p in params] + ["T"] * len(stop_values)
    pnames = [p.name for p in params] + ["stop value"] * len(stop_values)
    resolved: dict[str, Type] = {}
    for var in {k for k in kinds if k in ("T", "V", "N", "S", "A")}:
        members = [(a, s, n) for a, s, n, k in zip(all_args, all_spans, pnames, kinds) if k == var]
        resolved[var] = _unify(g, var, members, what)
    out_args = []
    for a, s, n, k in zip(all_args, all_spans, pnames, kinds):
        if k == "P":
            out_args.append(_point(g, a, s, n, what))
        else:
            target = resolved.get(k) or BY_NAME[k]
            ctx = f"argument '{n}' of {what} must be {target}"
            out_args.append(coerce(g, a, target, s, ctx))
    rtype = resolved.get(opdef.result) or BY_NAME[opdef.result]
    return g.add(opdef.name, tuple(out_args), rtype, span, **(attrs or {}))


def _unify(g: Graph, var: str, members: list[tuple[int, Span, str]], what: str) -> Type:
    types = [g.nodes[a].type for a, _, _ in members]
    if var == "A":
        out = types[0]
        for (a, s, n), t in zip(members[1:], types[1:]):
            j = join(out, t)
            if j is None:
                raise CompileError(Diagnostic(f"{what}: {n} is {t}, but the other side is {out}", s))
            out = j
        return out
    if var == "S":
        for (a, s, n), t in zip(members, types):
            if t.width != 1 or t.base == "b":
                raise CompileError(Diagnostic(f"{what} compares numbers; {n} is {t}", s,
                                              hint="compare components, e.g. 'v.x < 0.5'"))
        return INT if all(t == INT for t in types) else FLOAT
    for (a, s, n), t in zip(members, types):
        if t.base == "b":
            raise CompileError(Diagnostic(f"{what}: {n} must be a number, got bool", s,
                                          hint="'if b then 1 else 0' turns a bool into a number"))
    if var == "N" and all(t == INT for t in types):
        return INT
    widest = max(types, key=lambda t: t.width)
    for (a, s, n), t in zip(members, types):
        if t.width not in (1, widest.width):
            first = next(nn for (aa, ss, nn), tt in zip(members, types) if tt.width == widest.width)
            raise CompileError(Diagnostic(f"{what}: {n} is {t}, but {first} is {widest}", s,
                                          hint="vectors of different widths do not mix; use a swizzle"))
    if var == "V" and widest.width == 1:
        a, s, n = members[0]
        raise CompileError(Diagnostic(f"{what} needs vectors; {n} is {types[0]}", s))
    colours = [t for t in types if t.is_color and t.width == widest.width]
    return colours[0] if colours else float_type(widest.width)


def _point(g: Graph, a: int, span: Span, name: str, what: str) -> int:
    """A point argument (float, vec2 or vec3) as a vec3, missing components zero."""
    t = g.nodes[a].type
    if t.base == "i":
        a, t = coerce(g, a, FLOAT, span, ""), FLOAT
    if not t.is_float or t.width > 3:
        raise CompileError(Diagnostic(f"argument '{name}' of {what} is a point (float, vec2 or vec3), "
                                      f"got {t}", span, hint="take '.xyz' of a vec4"))
    if t.width == 3:
        return a if t == VEC3 else coerce(g, a, VEC3, span, "")
    zeros = g.add("const", (), float_type(3 - t.width), span, value=(0.0,) * (3 - t.width)) \
        if t.width == 1 else g.add("const", (), FLOAT, span, value=(0.0,))
    return g.add("construct", (a, zeros), VEC3, span)
