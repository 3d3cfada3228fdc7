"""The IR: a typed DAG of op nodes in topological order, with a source span on every node.

Nodes are immutable and refer to their arguments by id.  ``attrs`` hold compile-time constants
(octave counts, enum choices, literal values) as a sorted tuple of pairs, so nodes hash and compare
by value; that is what common-subexpression elimination keys on.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Any

from .diagnostics import Diagnostic, Span
from .inputs import ALL_INPUTS
from .types import FLOAT, Type, float_type, join


@dataclass(frozen=True)
class Node:
    id: int
    op: str
    args: tuple[int, ...]
    attrs: tuple[tuple[str, Any], ...]
    type: Type
    span: Span | None = field(default=None, compare=False, hash=False)

    def attr(self, name: str, default: Any = None) -> Any:
        for k, v in self.attrs:
            if k == name:
                return v
        return default

    @property
    def attr_dict(self) -> dict[str, Any]:
        return dict(self.attrs)

    def key(self) -> tuple:
        """What makes two nodes compute the same value (constants compared by their bits, so
        -0.0 and 0.0 stay apart, as 1/x tells them apart, and a NaN equals itself)."""
        return (self.op, self.args, exact_key(self.attrs), self.type)


def exact_key(value: Any) -> Any:
    """``value`` with every float replaced by its IEEE bits (through tuples)."""
    if isinstance(value, float):
        return ("float", struct.pack("<d", value))
    if isinstance(value, tuple):
        return tuple(exact_key(v) for v in value)
    return value


@dataclass(frozen=True)
class ParamInfo:
    """A ``param`` declaration: becomes a uniform in GLSL."""

    name: str
    type: Type
    default: tuple  # one Python number (or bool) per component
    range: tuple[float, float] | None
    span: Span | None


@dataclass(frozen=True)
class TextureRef:
    """The ``texture`` attribute of a node that samples an image: the declared name and the file's
    absolute path key it (so nodes hash and compare by value); the loaded texture rides along."""

    name: str
    path: str
    texture: Any = field(compare=False, hash=False, repr=False)  # a texgraph.textures.Texture

    def __str__(self) -> str:
        return self.name


@dataclass(frozen=True)
class TextureInfo:
    """A ``texture`` declaration: becomes a sampler uniform in GLSL where a node reads it."""

    name: str
    ref: TextureRef
    file: str  # the path as written, relative to the declaring file
    defaults: tuple[tuple[str, Any], ...]  # sample settings the declaration gives (wrap, filter, mip, hardware)
    span: Span | None

    @property
    def texture(self) -> Any:
        return self.ref.texture


@dataclass
class Graph:
    """A whole compiled file: nodes, the named outputs and the params they may read."""

    nodes: list[Node] = field(default_factory=list)
    outputs: dict[str, int] = field(default_factory=dict)
    output_spans: dict[str, Span | None] = field(default_factory=dict)
    params: dict[str, ParamInfo] = field(default_factory=dict)
    source: str = ""
    imports: list[str] = field(default_factory=list)  # every file imported, directly or not (absolute)
    textures: dict[str, TextureInfo] = field(default_factory=dict)
    # Diagnostics of severity "warning" the resolver found: the graph compiles; commands print them.
    warnings: list[Diagnostic] = field(default_factory=list)
    scene: Any = None  # a texgraph.scene.model.Scene for a scene file (its outputs: texgraph/scene/)

    def add(self, op: str, args: tuple[int, ...] | list[int], type: Type, span: Span | None = None,
            **attrs: Any) -> int:
        nid = len(self.nodes)
        self.nodes.append(Node(nid, op, tuple(args), tuple(sorted(attrs.items())), type, span))
        return nid

    def output_type(self, name: str) -> Type:
        return self.nodes[self.outputs[name]].type

    def users(self) -> dict[int, list[int]]:
        out: dict[int, list[int]] = {n.id: [] for n in self.nodes}
        for n in self.nodes:
            for a in n.args:
                out[a].append(n.id)
        return out

    def reachable(self, roots) -> set[int]:
        seen: set[int] = set()
        stack = list(roots)
        while stack:
            nid = stack.pop()
            if nid in seen:
                continue
            seen.add(nid)
            stack.extend(self.nodes[nid].args)
        return seen

    def depth_first(self, roots) -> list[int]:
        """The nodes ``roots`` reach in depth-first post-order (the roots in turn, each node's
        arguments left to right, a node after its arguments): a topological order in which each
        value comes close to its first use."""
        order: list[int] = []
        done: set[int] = set()
        for root in roots:
            stack = [(root, 0)]
            while stack:
                nid, k = stack.pop()
                args = self.nodes[nid].args
                while k < len(args) and args[k] in done:
                    k += 1
                if k < len(args):
                    stack.append((nid, k + 1))
                    stack.append((args[k], 0))
                elif nid not in done:
                    done.add(nid)
                    order.append(nid)
        return order

    def used_params(self) -> list[str]:
        """Params read by a node, in declaration order."""
        read = {n.attr("name") for n in self.nodes if n.op == "param"}
        return [p for p in self.params if p in read]

    def used_inputs(self) -> list[str]:
        """Built-in inputs (derivative seeds included) read by a node, in canonical order."""
        read = {n.attr("name") for n in self.nodes if n.op == "input"}
        return [i for i in ALL_INPUTS if i in read]

    def used_textures(self) -> list[str]:
        """Textures read by a node, in declaration order."""
        read = {v.name for n in self.nodes for _, v in n.attrs if isinstance(v, TextureRef)}
        return [t for t in self.textures if t in read]

    def rebuild(self, nodes: list[Node], remap: dict[int, int]) -> "Graph":
        """A graph with ``nodes`` (already renumbered) and outputs moved through ``remap``."""
        return Graph(nodes, {k: remap[v] for k, v in self.outputs.items()}, dict(self.output_spans),
                     dict(self.params), self.source, list(self.imports), dict(self.textures),
                     list(self.warnings), scene=self.scene)

    def dump(self) -> str:
        """One line per node: ``%id = op(args) {attrs} : type  @ file:line:col``."""
        lines = []
        for n in self.nodes:
            args = ", ".join(f"%{a}" for a in n.args)
            attrs = " ".join(f"{k}={_fmt(v)}" for k, v in n.attrs)
            where = f"  @ {n.span}" if n.span else ""
            lines.append(f"%{n.id} = {n.op}({args}){' {' + attrs + '}' if attrs else ''} : {n.type}{where}")
        for name, nid in self.outputs.items():
            lines.append(f"output {name} = %{nid} : {self.nodes[nid].type}")
        return "\n".join(lines)


def _fmt(v: Any) -> str:
    if isinstance(v, tuple):
        return "(" + ", ".join(_fmt(x) for x in v) + ")"
    if isinstance(v, float):
        return repr(v)
    return str(v)


class NodeBuilder:
    """Appends nodes to ``graph`` by op, with the resolver's promotion (a scalar operand is
    splatted to the other's width); every node gets ``span``.  The arithmetic takes node ids and
    treats ``None`` as zero, which derivative rules rely on (texgraph/passes/derive.py); the scene
    pass builds on it too (texgraph/scene/ir.py)."""

    def __init__(self, graph: Graph):
        self.graph = graph
        self.span: Span | None = None  # given to new nodes

    # ---------------------------------------------------------------- nodes
    def type(self, nid: int) -> Type:
        return self.graph.nodes[nid].type

    def op(self, op_name: str, args: tuple[int, ...] | list[int], type: Type, **attrs: Any) -> int:
        """A node of any op (its arguments already of the types the op takes)."""
        return self.graph.add(op_name, tuple(args), type, self.span, **attrs)

    def const(self, value: float | tuple[float, ...], type: Type = FLOAT) -> int:
        """A constant: one value for every component, or one per component."""
        v = tuple(float(x) for x in value) if isinstance(value, tuple) else (float(value),) * type.width
        return self.op("const", (), type, value=v)

    def splat(self, x: int, type: Type) -> int:
        return self.op("splat", (x,), type)

    def swizzle(self, v: int | None, *index: int) -> int | None:
        if v is None:
            return None
        return self.op("swizzle", (v,), FLOAT if len(index) == 1 else float_type(len(index)), index=index)

    def _pair(self, a: int, b: int) -> tuple[int, int, Type]:
        ta, tb = self.type(a), self.type(b)
        if ta.width == 1 and tb.width > 1:
            a = self.splat(a, tb)
        elif tb.width == 1 and ta.width > 1:
            b = self.splat(b, ta)
        t = join(ta, tb)
        assert t is not None and t.is_float, (ta, tb)
        return a, b, t

    def _binary(self, name: str, a: int, b: int) -> int:
        a, b, t = self._pair(a, b)
        return self.op(name, (a, b), t)

    def add(self, a: int | None, b: int | None) -> int | None:
        if a is None or b is None:
            return b if a is None else a
        return self._binary("add", a, b)

    def sub(self, a: int | None, b: int | None) -> int | None:
        if b is None:
            return a
        return self.neg(b) if a is None else self._binary("sub", a, b)

    def mul(self, a: int | None, b: int | None) -> int | None:
        return None if a is None or b is None else self._binary("mul", a, b)

    def div(self, a: int | None, b: int | None) -> int | None:
        """``a / b`` with texgraph's division: ``x / 0 = 0``, so a None ``b`` gives None too."""
        return None if a is None or b is None else self._binary("div", a, b)

    def neg(self, a: int | None) -> int | None:
        return None if a is None else self.op("neg", (a,), self.type(a))

    def dot(self, a: int | None, b: int | None) -> int | None:
        return None if a is None or b is None else self.op("dot", (a, b), FLOAT)

    def input(self, name: str, type: Type) -> int:
        return self.op("input", (), type, name=name)
