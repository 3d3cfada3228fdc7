"""The value types of the language and their promotion rules.

Types are few and closed: float, vec2, vec3, vec4, color (an rgb vec3), rgba (a vec4 with alpha),
int and bool.  ``color`` and ``vec3`` (and ``rgba`` and ``vec4``) share a shape and convert freely;
the colour names matter for how outputs are written and how hex literals are decoded.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Type:
    """One texgraph value type."""

    name: str
    base: str  # 'f' float, 'i' int, 'b' bool
    width: int

    def __str__(self) -> str:
        return self.name

    @property
    def is_float(self) -> bool:
        return self.base == "f"

    @property
    def is_color(self) -> bool:
        return self.name in ("color", "rgba")

    @property
    def glsl(self) -> str:
        if self.base == "i":
            return "int"
        if self.base == "b":
            return "bool"
        return "float" if self.width == 1 else f"vec{self.width}"


# The evaluation precisions: float32 mirrors GLSL's float, float64 is the reference.
PRECISIONS = {"f32": np.float32, "f64": np.float64}

FLOAT = Type("float", "f", 1)
VEC2 = Type("vec2", "f", 2)
VEC3 = Type("vec3", "f", 3)
VEC4 = Type("vec4", "f", 4)
COLOR = Type("color", "f", 3)
RGBA = Type("rgba", "f", 4)
INT = Type("int", "i", 1)
BOOL = Type("bool", "b", 1)

BY_NAME: dict[str, Type] = {t.name: t for t in (FLOAT, VEC2, VEC3, VEC4, COLOR, RGBA, INT, BOOL)}


def float_type(width: int) -> Type:
    """The plain float type with ``width`` components."""
    return (FLOAT, VEC2, VEC3, VEC4)[width - 1]


def same_shape(a: Type, b: Type) -> bool:
    return a.base == b.base and a.width == b.width


def can_convert(src: Type, dst: Type) -> bool:
    """Whether ``src`` converts to ``dst`` implicitly (see docs/language.md, 'Promotion')."""
    if src == dst or same_shape(src, dst):
        return True
    if dst.is_float:
        if src.base == "i" and src.width == 1:
            return True  # int -> float -> splat
        if src.is_float and src.width == 1:
            return True  # scalar splat
        if src == COLOR and dst == RGBA:
            return True  # alpha 1
    return False


def join(a: Type, b: Type) -> Type | None:
    """The common type of two operands of an arithmetic operator, or None when there is none."""
    if a == b:
        return a
    if a.base == "b" or b.base == "b":
        return None
    if a.base == "i" and b.base == "i":
        return INT
    if a.width == 1:
        return b if b.is_float else FLOAT
    if b.width == 1:
        return a
    if a.width != b.width:
        return None
    # Same width, both float: colour-ness wins.
    return a if a.is_color else b
