"""The scene pass's node builder: the shared arithmetic on node ids (a scalar operand is
splatted), plus sums, comparisons, choices and constant matrices, so that the scene's maths reads like the formulas in
docs/scenes.md and both backends evaluate it as ordinary graph nodes."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..ir import Graph, NodeBuilder
from ..types import BOOL, FLOAT, VEC3, Type, float_type, join


class IR(NodeBuilder):
    """The shared node builder (:class:`texgraph.ir.NodeBuilder`: op, const, add, sub, mul, div,
    neg, dot, input, ...) and the few shapes the scene's maths adds."""

    def __init__(self, graph: Graph):
        super().__init__(graph)
        self._consts: dict[tuple, int] = {}

    def c(self, value: float | Sequence[float], type: Type | None = None) -> int:
        """A constant, one node per value and type (the scene asks for 0 and 1 often)."""
        v = tuple(float(x) for x in np.atleast_1d(np.asarray(value, dtype=np.float64)))
        type = type or float_type(len(v))
        if len(v) == 1 and type.width > 1:
            v = v * type.width
        key = (v, type)
        if key not in self._consts:
            self._consts[key] = self.op("const", (), type, value=v)
        return self._consts[key]

    def effect(self, x: int, name: str) -> int:
        """``x`` marked as what effect ``name`` computes (``compile --explain``)."""
        return self.op("effect", (x,), self.type(x), name=name)

    def sum(self, *xs: int) -> int:
        out = xs[0]
        for x in xs[1:]:
            out = self.add(out, x)
        return out

    def fn(self, op_name: str, *args: int) -> int:
        """A math op whose arguments share one type (min, max, sqrt, abs, clamp, mix, pow, ...)."""
        t = self.type(args[0])
        for a in args[1:]:
            t = join(t, self.type(a)) or t
        args = tuple(self.splat(a, t) if self.type(a).width == 1 and t.width > 1 else a for a in args)
        return self.op(op_name, args, t)

    def cross(self, a: int, b: int) -> int:
        return self.op("cross", (a, b), VEC3)

    def normalize(self, a: int) -> int:
        return self.op("normalize", (a,), self.type(a))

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
    def vec(self, *parts: int) -> int:
        width = sum(self.type(p).width for p in parts)
        return self.op("construct", parts, float_type(width))

    def matvec(self, m: np.ndarray, v: int, offset: Sequence[float] | None = None) -> int:
        """``m·v (+ offset)`` for a constant 3×3 matrix, as a sum of scaled columns (zero columns
        and no nodes)."""
        terms = []
        for j in range(3):
            col = np.asarray(m[:, j], dtype=np.float64)
            if not np.any(col):
                continue
            terms.append(self.mul(self.swizzle(v, j), self.c(col, VEC3)))
        if offset is not None and np.any(offset):
            terms.append(self.c(offset, VEC3))
        return self.sum(*terms) if terms else self.c(0.0, VEC3)

    def vec2(self, x: int, y: int) -> int:
        return self.vec(x, y)
