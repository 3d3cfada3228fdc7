"""The typed syntax tree: what the parser builds and the resolver reads.  Every node has a span."""
from __future__ import annotations

from dataclasses import dataclass, field

from ..diagnostics import Span


@dataclass
class Expr:
    span: Span


@dataclass
class Number(Expr):
    text: str

    @property
    def is_int(self) -> bool:
        return all(c.isdigit() for c in self.text)


@dataclass
class HexColor(Expr):
    text: str  # with the leading '#'


@dataclass
class Bool(Expr):
    value: bool


@dataclass
class Name(Expr):
    name: str


@dataclass
class Vector(Expr):
    items: list[Expr]


@dataclass
class String(Expr):
    """A string literal (a file name); only scene constructors take one."""

    text: str  # without the quotes


@dataclass
class ListExpr(Expr):
    items: list[Expr]


@dataclass
class Swizzle(Expr):
    base: Expr
    members: str
    member_span: Span


@dataclass
class KeywordArg:
    name: str
    value: Expr
    span: Span  # the keyword's span


@dataclass
class Call(Expr):
    callee: str
    callee_span: Span
    args: list[Expr]
    kwargs: list[KeywordArg]


@dataclass
class Binary(Expr):
    op: str  # + - * / % == != < <= > >= and or
    left: Expr
    right: Expr
    op_span: Span


@dataclass
class Unary(Expr):
    op: str  # - not
    operand: Expr


@dataclass
class Select(Expr):
    cond: Expr
    then: Expr
    otherwise: Expr


@dataclass
class TypeRef:
    name: str
    span: Span


@dataclass
class Decl:
    name: str
    name_span: Span
    span: Span


@dataclass
class Import(Decl):
    path: str = ""


@dataclass
class Param(Decl):
    type: TypeRef | None = None
    default: Expr | None = None
    range: tuple[Expr, Expr] | None = None


@dataclass
class Let(Decl):
    type: TypeRef | None = None
    value: Expr | None = None


@dataclass
class Output(Decl):
    type: TypeRef | None = None
    value: Expr | None = None


@dataclass
class TextureSetting:
    """One setting of a texture declaration: ``name: value`` (a string, a bare name, or a tuple of
    names, one per axis: ``wrap: (repeat, clamp)``), or a bare flag (``data``, ``raw``) whose value
    is None."""

    name: str
    value: str | tuple[str, ...] | None
    span: Span  # the setting's name
    value_span: Span | None = None
    item_spans: tuple[Span, ...] = ()  # each name of a tuple value


@dataclass
class Texture(Decl):
    kind: str = "2d"
    path: str = ""
    path_span: Span | None = None
    settings: list[TextureSetting] = field(default_factory=list)


@dataclass
class SceneDecl(Decl):
    """``camera|light|environment|material|object NAME = constructor(args)``."""

    kind: str = "object"
    call: Call | None = None  # the constructor and its arguments


@dataclass
class FnParam:
    name: str
    name_span: Span
    type: TypeRef
    default: Expr | None


@dataclass
class Fn(Decl):
    params: list[FnParam] = field(default_factory=list)
    result: TypeRef | None = None
    lets: list[Let] = field(default_factory=list)
    body: Expr | None = None


@dataclass
class Comment:
    """A ``//`` or ``/* */`` comment: the grammar ignores them, the formatter keeps them."""

    text: str
    span: Span


@dataclass
class Module:
    """One parsed file."""

    path: str
    decls: list[Decl]
    comments: list[Comment] = field(default_factory=list)  # in source order
