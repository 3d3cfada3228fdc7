"""A small builder of IR for the scene pass: arithmetic on node ids with the resolver's promotion
rules (a scalar operand is splatted), so that the scene's maths reads like the formulas in
docs/scenes.md and both backends evaluate it as ordinary graph nodes."""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..diagnostics import Span
from ..ir import Graph
from ..types import BOOL, FLOAT, VEC2, VEC3, Type, float_type, join


class IR:
    """Appends nodes to ``graph``; every node gets ``span`` (the declaration being built)."""

    def __init__(self, graph: Graph):
        self.g = graph
        self.span: Span | None = None
        self._consts: dict[tuple, int] = {}

    def t(self, n: int) -> Type:
        return self.g.nodes[n].type

    def op(self, op_name: str, args: Sequence[int], type: Type, **attrs: Any) -> int:
        return self.g.add(op_name, tuple(args), type, self.span, **attrs)

    def c(self, value: float | Sequence[float], type: Type | None = None) -> int:
        v = tuple(float(x) for x in np.atleast_1d(np.asarray(value, dtype=np.float64)))
        type = type or float_type(len(v))
        if len(v) == 1 and type.width > 1:
            v = v * type.width
        key = (v, type)
        if key not in self._consts:
            self._consts[key] = self.op("const", (), type, value=v)
        return self._consts[key]

    def inp(self, name: str, type: Type) -> int:
        return self.op("input", (), type, name=name)

    def effect(self, x: int, name: str) -> int:
        """``x`` marked as what effect ``name`` computes (``compile --explain``)."""
        return self.op("effect", (x,), self.t(x), name=name)

    # ---------------------------------------------------------------- arithmetic
    def _pair(self, a: int, b: int) -> tuple[int, int, Type]:
        ta, tb = self.t(a), self.t(b)
        if ta.width == 1 and tb.width > 1:
            a = self.op("splat", (a,), tb)
        elif tb.width == 1 and ta.width > 1:
            b = self.op("splat", (b,), ta)
        t = join(ta, tb)
        assert t is not None, (ta, tb)
        return a, b, t

    def _bin(self, op_name: str, a: int, b: int) -> int:
        a, b, t = self._pair(a, b)
        return self.op(op_name, (a, b), t)

    def add(self, a: int, b: int) -> int:
        return self._bin("add", a, b)

    def sub(self, a: int, b: int) -> int:
        return self._bin("sub", a, b)

    def mul(self, a: int, b: int) -> int:
        return self._bin("mul", a, b)

    def div(self, a: int, b: int) -> int:
        """texgraph's division: x / 0 = 0."""
        return self._bin("div", a, b)

    def sum(self, *xs: int) -> int:
        out = xs[0]
        for x in xs[1:]:
            out = self.add(out, x)
        return out

    def neg(self, a: int) -> int:
        return self.op("neg", (a,), self.t(a))

    def fn(self, op_name: str, *args: int) -> int:
        """A math op whose arguments share one type (min, max, sqrt, abs, clamp, mix, pow, ...)."""
        t = self.t(args[0])
        for a in args[1:]:
            t = join(t, self.t(a)) or t
        args = tuple(self.op("splat", (a,), t) if self.t(a).width == 1 and t.width > 1 else a for a in args)
        return self.op(op_name, args, t)

    def dot(self, a: int, b: int) -> int:
        return self.op("dot", (a, b), FLOAT)

    def cross(self, a: int, b: int) -> int:
        return self.op("cross", (a, b), VEC3)

    def normalize(self, a: int) -> int:
        return self.op("normalize", (a,), self.t(a))

    def length(self, a: int) -> int:
        return self.op("length", (a,), FLOAT)

    # ---------------------------------------------------------------- comparisons and choice
    def cmp(self, op_name: str, a: int, b: int) -> int:
        return self.op(op_name, (a, b), BOOL)

    def both(self, a: int, b: int) -> int:
        return self.op("and", (a, b), BOOL)

    def select(self, cond: int, a: int, b: int) -> int:
        a, b, t = self._pair(a, b)
        return self.op("select", (cond, a, b), t)

    # ---------------------------------------------------------------- vectors
    def comp(self, v: int, *index: int) -> int:
        return self.op("swizzle", (v,), FLOAT if len(index) == 1 else float_type(len(index)), index=index)

    def vec(self, *parts: int) -> int:
        width = sum(self.t(p).width for p in parts)
        return self.op("construct", parts, float_type(width))

    def matvec(self, m: np.ndarray, v: int, offset: Sequence[float] | None = None) -> int:
        """``m·v (+ offset)`` for a constant 3×3 matrix, as a sum of scaled columns (zero columns
        and unit scales add no node)."""
        terms = []
        for j in range(3):
            col = np.asarray(m[:, j], dtype=np.float64)
            if not np.any(col):
                continue
            terms.append(self.mul(self.comp(v, j), self.c(col, VEC3)))
        if offset is not None and np.any(offset):
            terms.append(self.c(offset, VEC3))
        return self.sum(*terms) if terms else self.c(0.0, VEC3)

    def vec2(self, x: int, y: int) -> int:
        return self.op("construct", (x, y), VEC2)
