"""Calls bound to what they call: positional and keyword arguments matched to parameters, then,
for an op, each parameter given its value by its kind (an enum's choice, a constant, a texture, a
ramp's stops, a sample's footprint, a value or its default) and the node built; for a fn, each
argument converted to its parameter's type, or its default taken.

The functions that build take ``r``, the :class:`~texgraph.lang.resolve.Resolver`, for the values
of argument expressions (as the layer calls of :mod:`.layers` do).
"""
from __future__ import annotations

from typing import Any

from ..diagnostics import CompileError, Diagnostic, Span, did_you_mean
from ..ir import TextureInfo
from ..ops.image import COORD_WIDTH, wrap_modes
from ..ops.registry import OpDef, OpParam
from ..passes.fold import constant_value
from ..types import BY_NAME, FLOAT, INT, float_type
from . import ast
from .coerce import apply, as_declared, coerce


def signature_text(opdef: OpDef) -> str:
    """The signature as users read it: ``mix(a: T, b: T, t: T) -> T``."""
    return f"{opdef.name}(" + ", ".join(p.describe() for p in opdef.params) + f") -> {opdef.result}"


def fn_signature(f: ast.Fn) -> str:
    """A fn's signature as a call's hint shows it: ``shade(q: vec2, k: float) -> float``."""
    return f"{f.name}(" + ", ".join(f"{p.name}: {p.type.name}" for p in f.params) + f") -> {f.result.name}"


def bind(e: ast.Call, names: list[str], required: set[str], sig: str) -> dict[str, ast.Expr]:
    """Match positional and keyword arguments of call ``e`` to parameter ``names``; ``sig`` is the
    signature a mistake's hint shows."""
    bound: dict[str, ast.Expr] = {}
    if len(e.args) > len(names):
        extra = e.args[len(names)]
        raise CompileError(Diagnostic(f"too many arguments: '{e.callee}' takes {len(names)}", extra.span,
                                      hint=f"{sig}"))
    for n, a in zip(names, e.args):
        bound[n] = a
    for kw in e.kwargs:
        if kw.name not in names:
            hint = did_you_mean(kw.name, names) or sig
            raise CompileError(Diagnostic(f"'{e.callee}' has no parameter '{kw.name}'", kw.span, hint=hint))
        if kw.name in bound:
            raise CompileError(Diagnostic(f"argument '{kw.name}' of '{e.callee}' is given twice", kw.span))
        bound[kw.name] = kw.value
    missing = [n for n in names if n in required and n not in bound]
    if missing:
        raise CompileError(Diagnostic(f"missing argument '{missing[0]}' of '{e.callee}'", e.span, hint=sig))
    return bound


def fn_arguments(r: Any, f: ast.Fn, e: ast.Call, scope: Any) -> list[int]:
    """The values of fn ``f``'s parameters in call ``e`` (written in ``scope``), each of its
    declared type; a default is evaluated at the top level."""
    bound = bind(e, [p.name for p in f.params], {p.name for p in f.params if p.default is None}, fn_signature(f))
    args = []
    for p in f.params:
        t = BY_NAME[p.type.name]
        if p.name in bound:
            a = bound[p.name]
            args.append(as_declared(r.graph, r.expr(a, scope), t, a.span, f"parameter '{p.name}' of '{f.name}' is {t}"))
        else:
            args.append(as_declared(r.graph, r.expr(p.default, None), t, p.default.span,
                                    f"the default of '{p.name}' must be {t}"))
    return args


def call_op(r: Any, opdef: OpDef, e: ast.Call, scope: Any) -> int:
    """The node of the call ``e`` of ``opdef``, written in ``scope``."""
    params = opdef.params
    sig = signature_text(opdef)
    bound = bind(e, [p.name for p in params], {p.name for p in params if not p.has_default}, sig)
    g = r.graph
    attrs: dict[str, object] = {}
    values: list[int] = []
    spans: list[Span] = []
    value_params: list[OpParam] = []
    stop_values: list[int] = []
    stop_spans: list[Span] = []
    tex: TextureInfo | None = None
    for p in params:
        a = bound.get(p.name)
        if p.kind == "texture":
            r.check_texture_arg(opdef.name, p.name, a)
            tex = r.texture(a.name)
            attrs[p.name] = tex.ref
        elif p.kind == "enum":
            if a is None:
                attrs[p.name] = dict(tex.defaults).get(p.name, p.default) if tex else p.default
            elif isinstance(a, ast.Name) and a.name in p.choices:
                attrs[p.name] = a.name
            elif tex is not None and p.name == "wrap" and isinstance(a, ast.Vector):
                names = [(x.name if isinstance(x, ast.Name) else None, x.span) for x in a.items]
                attrs[p.name] = wrap_modes(names, a.span, tex.texture.kind, f"'wrap' of '{opdef.name}'")
            else:
                got = a.name if isinstance(a, ast.Name) else "an expression"
                raise CompileError(Diagnostic(f"'{p.name}' of '{opdef.name}' is one of "
                                              f"{', '.join(p.choices)}; got {got}", a.span,
                                              hint=did_you_mean(got, p.choices) if isinstance(a, ast.Name) else None))
        elif p.kind == "const":
            if a is None:
                attrs[p.name] = dict(tex.defaults).get(p.name, p.default) if tex else p.default
            else:
                t = INT if p.type == "int" else BY_NAME.get(p.type, FLOAT)
                raw = r.expr(a, scope)
                if t == INT and g.nodes[raw].type != INT:
                    raise CompileError(Diagnostic(f"'{p.name}' of '{opdef.name}' must be a whole number", a.span))
                v = constant_value(g, coerce(g, raw, t, a.span, f"'{p.name}' must be {t}"))
                if v is None:
                    raise CompileError(Diagnostic(f"'{p.name}' of '{opdef.name}' must be a constant", a.span,
                                                  hint="it shapes the generated code; params are uniforms"))
                attrs[p.name] = v[0] if t.width == 1 else v
        elif p.kind == "stops":
            positions, stop_values, stop_spans = _stops(r, a, e, scope)
            attrs[p.name] = positions
        elif tex is not None and p.name in ("ddx", "ddy"):
            # The footprint: the coordinate's derivatives unless the call gives them.
            uv = values[0]
            if a is None:
                values.append(g.add("dx" if p.name == "ddx" else "dy", (uv,), g.nodes[uv].type, e.span))
                spans.append(e.span)
            else:
                values.append(r.expr(a, scope))
                spans.append(a.span)
            value_params.append(p)
        elif tex is not None and p.name == "uv":
            t = float_type(COORD_WIDTH[tex.texture.kind])
            values.append(coerce(g, r.expr(a, scope), t, a.span,
                                 f"the coordinate of the {tex.texture.kind} texture '{tex.name}' is {t}"))
            spans.append(a.span)
            value_params.append(p)
        else:
            if a is None:
                if isinstance(p.default, tuple):  # a vector default, e.g. '= (0, 1, 0)'
                    dtype, dvalue = float_type(len(p.default)), p.default
                else:
                    dtype, dvalue = FLOAT if isinstance(p.default, float) else INT, (p.default,)
                values.append(g.add("const", (), dtype, e.span, value=dvalue))
                spans.append(e.span)
            else:
                values.append(r.expr(a, scope))
                spans.append(a.span)
            value_params.append(p)
    if opdef.check_attrs:
        problem = opdef.check_attrs(attrs)
        if problem:
            pname, msg = problem
            where = bound[pname].span if pname in bound else e.span
            raise CompileError(Diagnostic(msg, where, hint=sig))
    return apply(g, opdef, values, spans, e.span, f"'{opdef.name}'", params=value_params, attrs=attrs,
                 extra=(stop_values, stop_spans))


def _stops(r: Any, a: ast.Expr | None, e: ast.Call, scope: Any) -> tuple[tuple[float, ...], list[int], list[Span]]:
    """A ramp's stops: their constant positions, and their values with the values' spans."""
    if not isinstance(a, ast.ListExpr) or not a.items:
        raise CompileError(Diagnostic("stops are a list of (position, value) pairs",
                                      a.span if a else e.span, hint="stops: [(0, #000000), (1, #ffffff)]"))
    positions, values, spans = [], [], []
    for item in a.items:
        if not isinstance(item, ast.Vector) or len(item.items) != 2:
            raise CompileError(Diagnostic("a stop is a (position, value) pair", item.span))
        pos = r.constant(item.items[0], FLOAT, "a stop position")[0]
        if positions and pos < positions[-1]:
            raise CompileError(Diagnostic("stop positions must not decrease", item.items[0].span))
        positions.append(pos)
        values.append(r.expr(item.items[1], scope))
        spans.append(item.items[1].span)
    return tuple(positions), values, spans
