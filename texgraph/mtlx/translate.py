"""MaterialX node graphs → a ``.tg`` file (``texgraph import-mtlx``; docs/materialx.md).

A node graph's interface inputs become params (their values the defaults, ``uimin``/``uimax`` the
ranges), each node a ``let`` named after it, each output an ``output``.  Nodes come in two kinds,
as MaterialX's own shader generator sees them:

- a node implemented by GLSL source in MaterialX (``add``, ``image``, ``noise3d``, ...) is
  translated by the table :data:`LEAVES`, to the texgraph expression that computes the same
  operations (MaterialX's noise by the ``mx_*`` ops of texgraph/ops/mtlx_noise.py);
- a node implemented by a node graph in MaterialX's standard library (``checkerboard``,
  ``place2d``, ``tiledimage``, ``distance``, ...) is translated by translating that graph, its
  interface bound to the node's inputs, its nodes as lets prefixed with the node's name.

Anything else (a node without a translation, an input that cannot be expressed) is a diagnostic
naming the node, its category, its type and its place in the file: nothing is dropped silently.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from .. import textures
from ..diagnostics import CompileError, Diagnostic, Span
from ..fmt import format_text
from ..inputs import BAKE_CONSTANTS, INPUTS
from ..lang.parse import CONTEXTUAL_KEYWORDS, keywords
from ..ops.registry import all_ops
from . import materialx
from .reader import Document, stdlib

# MaterialX type → texgraph type
TYPES = {"float": "float", "integer": "int", "boolean": "bool", "vector2": "vec2", "vector3": "vec3",
         "vector4": "vec4", "color3": "color", "color4": "rgba"}
WIDTH = {"float": 1, "integer": 1, "boolean": 1, "vector2": 2, "vector3": 3, "vector4": 4, "color3": 3, "color4": 4}
# MaterialX's default geometric properties (defaultgeomprop) → texgraph's built-in inputs
GEOMPROPS = {"UV0": "uv", "Pobject": "position", "Pworld": "world_position", "Nobject": "normal",
             "Nworld": "world_normal", "Tworld": "tangent", "Bworld": "bitangent"}
# MaterialX colour spaces → OpenColorIO names of texgraph's built-in config (None: no conversion)
COLORSPACES = {"": None, "lin_rec709": None, "lin_srgb": None, "srgb_texture": "sRGB - Texture",
               "acescg": "ACEScg", "lin_ap1": "ACEScg", "g22_rec709": "Gamma 2.2 Rec.709 - Texture",
               "srgb_displayp3": "sRGB Encoded P3-D65 - Texture", "lin_displayp3": "Linear P3-D65"}
ADDRESS = {"periodic": "repeat", "clamp": "clamp", "mirror": "mirror", "constant": "border"}
FILTERS = {"closest": "nearest", "linear": "bilinear", "cubic": "bicubic"}
# standard_surface and UsdPreviewSurface inputs → texgraph surface channels (docs/scenes.md)
SURFACES = {
    "standard_surface": {"albedo": ("base_color", "base"), "metallic": ("metalness",),
                         "roughness": ("specular_roughness",), "emission": ("emission_color", "emission"),
                         "opacity": ("opacity",)},
    "UsdPreviewSurface": {"albedo": ("diffuseColor",), "metallic": ("metallic",), "roughness": ("roughness",),
                          "emission": ("emissiveColor",), "opacity": ("opacity",)},
}
SURFACE_TYPES = {"albedo": "color", "metallic": "float", "roughness": "float", "emission": "color",
                 "opacity": "float"}


def _own(element) -> bool:
    """Whether ``element`` is the document's own, not one of the imported standard libraries'."""
    return not element.hasSourceUri()


def _is_impl(graph) -> bool:
    """Whether ``graph`` is a standard-library node graph that implements a node definition."""
    return bool(getattr(graph, "hasNodeDefString", lambda: False)())


class Untranslatable(Exception):
    """Raised by a translation rule: the node (or one input) has no texgraph counterpart."""


@dataclass
class Scope:
    """Where names resolve: a node graph (or the document), its interface inputs' expressions,
    the prefix of its lets, and the user's element a diagnostic points at."""

    graph: object
    interface: dict[str, str]
    prefix: str
    anchor: object
    memo: dict = field(default_factory=dict)


def _number(text: str) -> str:
    v = float(text)
    if not math.isfinite(v):
        raise Untranslatable(f"the value {text!r} is not a finite number")
    r = repr(v)
    return r if "e" not in r else f"{v:.9e}"


def literal(value: str, mtype: str) -> str:
    """A MaterialX value string of type ``mtype`` as a texgraph constant expression."""
    value = value.strip()
    if mtype == "boolean":
        return "true" if value == "true" else "false"
    if mtype == "integer":
        return str(int(value))
    if mtype == "float":
        return _number(value)
    if mtype in WIDTH:
        parts = [_number(p) for p in value.split(",")]
        if len(parts) != WIDTH[mtype]:
            raise Untranslatable(f"the value {value!r} has {len(parts)} components, {mtype} has {WIDTH[mtype]}")
        body = ", ".join(parts)
        if mtype == "color3":
            return f"color({body})"
        if mtype == "color4":
            return f"rgba({body})"
        return f"({body})"
    raise Untranslatable(f"values of type {mtype} have no texgraph counterpart")


class Translator:
    """One document's translation: the declarations it has written so far and its diagnostics."""

    def __init__(self, document: Document, out_dir: str | Path | None = None):
        self.d = document
        self.doc = document.doc
        self.out_dir = Path(out_dir) if out_dir is not None else Path(document.path).parent
        self.params: list[str] = []
        self.textures: list[str] = []
        self.declared: dict[str, str] = {}  # a texture's declaration after its name → that name
        self.lets: list[str] = []
        self.outputs: list[str] = []
        self.diagnostics: list[Diagnostic] = []
        self.taken: set[str] = set(keywords()) | set(CONTEXTUAL_KEYWORDS) | set(INPUTS) | set(BAKE_CONSTANTS) \
            | {"pi", "tau", "float", "vec2", "vec3", "vec4", "color", "rgba", "int", "bool"} | set(all_ops())

    # ------------------------------------------------------------ names
    def name(self, wanted: str) -> str:
        """A readable texgraph name for ``wanted``, unique in the file."""
        n = re.sub(r"[^A-Za-z0-9_]", "_", wanted)
        n = re.sub(r"_+", "_", n).strip("_") or "node"
        if n[0].isdigit():
            n = "n" + n
        base, k = n, 2
        while n in self.taken:
            n = f"{base}_{k}"
            k += 1
        self.taken.add(n)
        return n

    def error(self, message: str, element, hint: str | None = None, severity: str = "error") -> None:
        self.diagnostics.append(Diagnostic(message, self.d.span(element), severity=severity, hint=hint))

    # ------------------------------------------------------------ values
    def input_value(self, node, name: str, scope: Scope, mtype: str | None = None) -> str:
        """The expression of input ``name`` of ``node``: its connection, interface or value, or
        else the node definition's default (value or default geometric property)."""
        inp = node.getInput(name)
        if inp is not None and (inp.hasValueString() or inp.getNodeName() or inp.getInterfaceName()
                                or inp.getNodeGraphString() or inp.getOutputString()):
            return self.resolve(inp, scope)
        nd = node.getNodeDef()
        ndi = nd.getActiveInput(name) if nd is not None else None
        if ndi is None:
            raise Untranslatable(f"it has no input '{name}'")
        if ndi.hasDefaultGeomPropString():
            prop = ndi.getDefaultGeomPropString()
            if prop not in GEOMPROPS:
                raise Untranslatable(f"the default geometric property '{prop}' of input '{name}' has no texgraph input")
            return GEOMPROPS[prop]
        if ndi.hasValueString():
            return literal(ndi.getValueString(), mtype or ndi.getType())
        raise Untranslatable(f"input '{name}' has no value")

    def string_input(self, node, name: str, scope: Scope):
        """A string or filename input's (value, element it came from), through interface inputs;
        None when neither the node nor its definition gives one."""
        inp = node.getInput(name)
        if inp is not None and inp.getInterfaceName():
            got = scope.interface.get(inp.getInterfaceName())
            if isinstance(got, tuple):
                return got
            iface = scope.graph.getInput(inp.getInterfaceName()) if hasattr(scope.graph, "getInput") else None
            if iface is not None and iface.hasValueString():
                return (iface.getValueString(), iface)
            raise Untranslatable(f"input '{name}' is bound to an interface input texgraph cannot read as text")
        if inp is not None and inp.hasValueString():
            return (inp.getValueString(), inp)
        nd = node.getNodeDef()
        ndi = nd.getActiveInput(name) if nd is not None else None
        if ndi is not None and ndi.hasValueString():
            return (ndi.getValueString(), ndi)
        return None

    def resolve(self, inp, scope: Scope) -> str:
        """The expression an input (or an output) element stands for in ``scope``."""
        expr: str
        if inp.getNodeName():
            graph = scope.graph
            node = graph.getNode(inp.getNodeName())
            if node is None:
                raise Untranslatable(f"input '{inp.getName()}' names the node '{inp.getNodeName()}', which does not exist")
            expr = self.node_value(node, scope, inp.getOutputString())
        elif inp.getNodeGraphString():
            ng = self.doc.getNodeGraph(inp.getNodeGraphString())
            if ng is None:
                raise Untranslatable(f"input '{inp.getName()}' names the node graph '{inp.getNodeGraphString()}', "
                                     "which does not exist")
            out = ng.getOutput(inp.getOutputString()) if inp.getOutputString() else ng.getOutputs()[0]
            expr = self.graph_output(ng, out)
        elif inp.getInterfaceName():
            if inp.getInterfaceName() not in scope.interface:
                raise Untranslatable(f"input '{inp.getName()}' names the interface input '{inp.getInterfaceName()}', "
                                     "which its graph does not declare")
            expr = scope.interface[inp.getInterfaceName()]
        elif inp.hasValueString():
            expr = literal(inp.getValueString(), inp.getType())
            cs = inp.getColorSpace()
            if cs and inp.getType() in ("color3", "color4") and COLORSPACES.get(cs, "x") is not None:
                raise Untranslatable(f"input '{inp.getName()}' is a colour in the colour space '{cs}'; texgraph "
                                     "takes colour values in its linear working space (lin_rec709)")
        else:
            raise Untranslatable(f"'{inp.getName()}' has neither a value nor a connection")
        channels = inp.getAttribute("channels") if inp.hasAttribute("channels") else ""
        if channels:
            if not re.fullmatch(r"[xyzw]{1,4}|[rgba]{1,4}", channels):
                raise Untranslatable(f"input '{inp.getName()}' swizzles channels '{channels}' (constants 0/1 "
                                     "in a swizzle have no texgraph counterpart)")
            expr = f"({expr}).{channels}"
        return expr

    def graph_output(self, ng, out) -> str:
        """The value of output ``out`` of the document-level node graph ``ng``."""
        scope = self.graph_scope(ng)
        return self.resolve(out, scope)

    _graph_scopes: dict

    def graph_scope(self, ng) -> Scope:
        if not hasattr(self, "_graph_scopes"):
            self._graph_scopes = {}
        key = ng.getName()
        if key not in self._graph_scopes:
            interface = {}
            for inp in ng.getInputs():
                interface[inp.getName()] = self.param(inp, ng)
            single = len([g for g in self.doc.getNodeGraphs() if _own(g) and not g.hasNodeDefString()]) <= 1
            self._graph_scopes[key] = Scope(ng, interface, "" if single else ng.getName() + "_", ng)
        return self._graph_scopes[key]

    def param(self, inp, ng) -> str:
        """A node graph's interface input as a param (a connected one as the value it is connected to)."""
        root = Scope(self.doc, {}, "", inp)
        if inp.getNodeName() or inp.getNodeGraphString():
            return self.resolve(inp, root)
        mtype = inp.getType()
        if mtype not in TYPES:
            raise Untranslatable(f"interface input '{inp.getName()}' has the type {mtype}, which texgraph has not")
        if inp.hasValueString():
            default = literal(inp.getValueString(), mtype)
        else:
            default = literal(",".join(["0"] * WIDTH[mtype]), mtype) if mtype in WIDTH and mtype != "boolean" else "false"
        name = self.name(inp.getName())
        rng = ""
        lo = inp.getAttribute("uimin") or inp.getAttribute("uisoftmin")
        hi = inp.getAttribute("uimax") or inp.getAttribute("uisoftmax")
        if lo and hi and mtype not in ("boolean",):
            try:
                los = [float(x) for x in lo.split(",")]
                his = [float(x) for x in hi.split(",")]
                vals = [float(x) for x in inp.getValueString().split(",")] if inp.hasValueString() else [0.0]
                if min(los) <= min(vals) and max(vals) <= max(his):
                    fmt = (lambda v: str(int(v))) if mtype == "integer" else _number
                    rng = f" in [{fmt(str(min(los)))}, {fmt(str(max(his)))}]"
                else:
                    self.error(f"the ui range of interface input '{inp.getName()}' does not hold its value; "
                               "the param has no range", inp, severity="warning")
            except ValueError:
                pass
        doc = inp.getAttribute("uiname") or inp.getAttribute("doc")
        comment = f"  // {doc}" if doc else ""
        self.params.append(f"param {name}: {TYPES[mtype]} = {default}{rng}{comment}")
        return name

    def node_value(self, node, scope: Scope, output: str = "") -> str:
        """The let holding ``node``'s value (its output ``output``), translated once per scope."""
        key = (node.getName(), output)
        if key in scope.memo:
            return scope.memo[key]
        anchor = scope.anchor if scope.anchor is not None and _is_impl(scope.graph) else node
        mtype = node.getType()
        if mtype == "multioutput" or output:
            nd = node.getNodeDef()
            outs = nd.getActiveOutputs() if nd is not None else []
            chosen = [o for o in outs if o.getName() == output] if output else outs[:1]
            mtype = chosen[0].getType() if chosen else mtype
        scope.memo[key] = placeholder = "0"
        try:
            expr = self.node_expr(node, scope, output)
        except Untranslatable as e:
            where = anchor if anchor is not node else node
            inner = "" if where is node else f" (inside the standard library's graph of '{where.getName()}')"
            self.error(f"cannot translate MaterialX node '{node.getName()}' ({node.getCategory()}, type {mtype})"
                       f"{inner}: {e}", where, hint="docs/materialx.md lists the nodes texgraph translates")
            return placeholder
        if mtype not in TYPES:
            self.error(f"cannot translate MaterialX node '{node.getName()}' ({node.getCategory()}): its type "
                       f"{mtype} has no texgraph counterpart", anchor)
            return placeholder
        name = self.name(scope.prefix + node.getName())
        self.lets.append(f"let {name}: {TYPES[mtype]} = {expr}")
        scope.memo[key] = name
        return name

    def node_expr(self, node, scope: Scope, output: str) -> str:
        category = node.getCategory()
        nd = node.getNodeDef()
        if nd is None:
            raise Untranslatable("MaterialX's libraries have no definition of it for these input types")
        rule = LEAVES.get(category)
        if rule is not None:
            return rule(self, node, scope)
        impl = nd.getImplementation("genglsl")
        if impl is not None and impl.isA(self._mx().NodeGraph):
            interface = {}
            for ndi in nd.getActiveInputs():
                if ndi.getType() in ("string", "filename"):  # read by the rule that uses it (image)
                    interface[ndi.getName()] = self.string_input(node, ndi.getName(), scope)
                    continue
                interface[ndi.getName()] = self.input_value(node, ndi.getName(), scope)
            inner = Scope(impl, interface, scope.prefix + node.getName() + "_",
                          scope.anchor if _is_impl(scope.graph) else node)
            out = impl.getOutput(output) if output else impl.getOutputs()[0]
            if out is None:
                raise Untranslatable(f"its graph has no output '{output}'")
            return self.resolve(out, inner)
        raise Untranslatable("texgraph has no translation of this node")

    @staticmethod
    def _mx():
        return materialx()

    # ------------------------------------------------------------ documents
    def translate(self, scene: bool = False) -> str:
        """The whole document as ``.tg`` text (formatted); raises :class:`CompileError` with every
        diagnostic when something could not be translated."""
        graphs = [g for g in self.doc.getNodeGraphs() if _own(g) and not g.hasNodeDefString()]
        single = len(graphs) <= 1
        for ng in graphs:
            for out in ng.getOutputs():
                self.output(out, out.getName() if single else f"{ng.getName()}_{out.getName()}",
                            lambda o=out, g=ng: self.graph_output(g, o))
        root = Scope(self.doc, {}, "", None)
        for out in filter(_own, self.doc.getOutputs()):
            self.output(out, out.getName(), lambda o=out: self.resolve(o, root))
        surfaces = []
        for material in filter(_own, self.doc.getMaterialNodes()):
            surfaces.append(self.material(material, root))
        if not self.outputs:
            self.diagnostics.append(Diagnostic("the document has no node graph output or material to translate",
                                               Span.point(self.d.path)))
        errors = [d for d in self.diagnostics if d.severity == "error"]
        if errors:
            raise CompileError(self.diagnostics)
        lines = [f"// Translated from {Path(self.d.path).name} by texgraph import-mtlx (docs/materialx.md)."]
        lines += self.params + self.textures + self.lets + self.outputs
        if scene and surfaces:
            lines += scene_lines(surfaces)
        return format_text("\n".join(lines) + "\n", file=self.d.path)

    def output(self, out, wanted: str, value: Callable[[], str]) -> None:
        mtype = out.getType()
        try:
            expr = value()
        except Untranslatable as e:
            self.error(f"cannot translate MaterialX output '{out.getName()}' (type {mtype}): {e}", out)
            return
        if mtype not in TYPES or mtype in ("integer", "boolean"):
            self.error(f"cannot translate MaterialX output '{out.getName()}': texgraph outputs are float types, "
                       f"not {mtype}", out)
            return
        self.outputs.append(f"output {self.name(wanted)}: {TYPES[mtype]} = {expr}")

    def material(self, material, root: Scope) -> tuple[str, dict[str, str]]:
        """A surfacematerial's shader inputs as outputs ``<material>_<channel>``; returns the
        material's name and its channels' output names (for ``--scene``)."""
        shaders = [i for i in material.getInputs() if i.getType() == "surfaceshader"]
        channels: dict[str, str] = {}
        for inp in shaders:
            shader = inp.getConnectedNode()
            if shader is None:
                continue
            table = SURFACES.get(shader.getCategory())
            if table is None:
                self.error(f"cannot translate MaterialX shader '{shader.getName()}' ({shader.getCategory()}): "
                           "texgraph maps standard_surface and UsdPreviewSurface to its surface", shader)
                continue
            for channel, (name, *weight) in table.items():
                try:
                    expr = self.input_value(shader, name, root, None)
                    if weight:
                        expr = f"({expr}) * ({self.input_value(shader, weight[0], root)})"
                    if channel == "opacity" and shader.getCategory() == "standard_surface":
                        expr = f"({expr}).r"
                except Untranslatable as e:
                    self.error(f"cannot translate input '{name}' of MaterialX shader '{shader.getName()}' "
                               f"({shader.getCategory()}): {e}", shader)
                    continue
                out = self.name(f"{material.getName()}_{channel}")
                self.outputs.append(f"output {out}: {SURFACE_TYPES[channel]} = {expr}")
                channels[channel] = out
            for inp2 in shader.getInputs():
                used = {n for names in table.values() for n in names}
                if inp2.getName() not in used and (inp2.getNodeName() or inp2.getNodeGraphString()):
                    self.error(f"input '{inp2.getName()}' of MaterialX shader '{shader.getName()}' "
                               f"({shader.getCategory()}) is connected, and texgraph's surface has no such channel",
                               shader, severity="warning")
        return self.name(material.getName()), channels


def scene_lines(surfaces: list[tuple[str, dict[str, str]]]) -> list[str]:
    """A preview scene: each material on a sphere, in a row, under one light."""
    lines = ["camera preview = perspective(eye: (0, 0, 4), target: (0, 0, 0), fov: 40)",
             "light key = directional(direction: (-1, -1, -1), intensity: 3)",
             "environment sky = uniform(#303030)"]
    n = len(surfaces)
    for k, (name, channels) in enumerate(surfaces):
        args = ", ".join(f"{c}: {o}" for c, o in channels.items())
        lines.append(f"material {name} = surface({args})")
        x = (k - (n - 1) / 2) * 1.1
        lines.append(f"object {name}_ball = sphere(radius: 0.5, material: {name}, translate: ({x!r}, 0, 0))")
    return lines


# ---------------------------------------------------------------- the node table
Rule = Callable[[Translator, object, Scope], str]


def _inputs(*names: str) -> Callable[[Callable[..., str]], Rule]:
    def wrap(fn: Callable[..., str]) -> Rule:
        def rule(t: Translator, node, scope: Scope) -> str:
            return fn(*(t.input_value(node, n, scope) for n in names))
        return rule
    return wrap


def _binary(op: str) -> Rule:
    return _inputs("in1", "in2")(lambda a, b: f"({a} {op} {b})")


def _call(fn: str, *names: str) -> Rule:
    return _inputs(*names)(lambda *a: f"{fn}({', '.join(a)})")


def _const_int(t: Translator, node, name: str, scope: Scope) -> int:
    """An input texgraph needs as a compile-time constant (fractal3d's octaves)."""
    inp = node.getInput(name)
    if inp is not None and inp.getInterfaceName():
        graph = scope.graph
        iface = graph.getInput(inp.getInterfaceName()) if hasattr(graph, "getInput") else None
        if iface is not None and iface.hasValueString():
            t.error(f"input '{name}' of '{node.getName()}' ({node.getCategory()}) is bound to the interface input "
                    f"'{iface.getName()}'; texgraph's {name} is a compile-time constant, so its value "
                    f"{iface.getValueString()} is used", node, severity="warning")
            return int(iface.getValueString())
        raise Untranslatable(f"input '{name}' must be a constant in texgraph")
    if inp is not None and (inp.getNodeName() or inp.getNodeGraphString()):
        raise Untranslatable(f"input '{name}' is connected; texgraph's {name} is a compile-time constant")
    text = t.input_value(node, name, scope)
    return int(text)


def _noise(dim: int) -> Rule:
    coord = "texcoord" if dim == 2 else "position"

    def rule(t: Translator, node, scope: Scope) -> str:
        p = t.input_value(node, coord, scope)
        amplitude, pivot = t.input_value(node, "amplitude", scope), t.input_value(node, "pivot", scope)
        mtype = node.getType()
        call = {"float": f"mx_noise{dim}d({p})", "vector3": f"mx_noise{dim}d_vec3({p})",
                "color3": f"mx_noise{dim}d_vec3({p})", "vector2": f"mx_noise{dim}d_vec3({p}).xy"}.get(mtype)
        if call is None:
            raise Untranslatable(f"noise{dim}d of type {mtype} is not translated (float, vector2, vector3 are)")
        return _scaled(call, amplitude, pivot)
    return rule


def _scaled(call: str, amplitude: str, pivot: str = "0.0") -> str:
    """``call * amplitude + pivot``, leaving out an amplitude of 1 and a pivot of 0 (exact identities)."""
    ones = {"1.0", "(1.0, 1.0)", "(1.0, 1.0, 1.0)", "(1.0, 1.0, 1.0, 1.0)"}
    zeros = {"0.0", "(0.0, 0.0)", "(0.0, 0.0, 0.0)", "(0.0, 0.0, 0.0, 0.0)"}
    expr = call if amplitude in ones else f"{call} * {amplitude}"
    return expr if pivot in zeros else f"{expr} + {pivot}"


def _fractal(dim: int) -> Rule:
    """fractal2d / fractal3d of every type: MaterialX's vector2 is the float fractal at p and at
    p + (19, 193[, 17]), its vector4 the colour fractal and that second float."""
    coord = "texcoord" if dim == 2 else "position"
    shift = "(19.0, 193.0)" if dim == 2 else "(19.0, 193.0, 17.0)"

    def rule(t: Translator, node, scope: Scope) -> str:
        p = t.input_value(node, coord, scope)
        octaves = _const_int(t, node, "octaves", scope)
        if not 1 <= octaves <= 16:
            raise Untranslatable(f"octaves is {octaves}; texgraph takes 1 to 16")
        lac, dim_ = t.input_value(node, "lacunarity", scope), t.input_value(node, "diminish", scope)
        knobs = f"octaves: {octaves}, lacunarity: {lac}, diminish: {dim_}"
        one, three = f"mx_fractal{dim}d({{}}, {knobs})", f"mx_fractal{dim}d_vec3({{}}, {knobs})"
        second = one.format(f"({p}) + {shift}")
        call = {"float": one.format(p), "vector3": three.format(p), "color3": f"color({three.format(p)})",
                "vector2": f"vec2({one.format(p)}, {second})", "vector4": f"vec4({three.format(p)}, {second})",
                "color4": f"rgba({three.format(p)}, {second})"}.get(node.getType())
        if call is None:
            raise Untranslatable(f"fractal{dim}d of type {node.getType()} is not translated")
        return _scaled(call, t.input_value(node, "amplitude", scope))
    return rule


def _worley(dim: int) -> Rule:
    """worleynoise2d / worleynoise3d: MaterialX's Euclidean worley noise, its style a constant."""
    coord = "texcoord" if dim == 2 else "position"

    def rule(t: Translator, node, scope: Scope) -> str:
        p, jitter = t.input_value(node, coord, scope), t.input_value(node, "jitter", scope)
        style = _const_int(t, node, "style", scope)
        if style not in (0, 1):
            raise Untranslatable(f"style is {style}; MaterialX's styles are 0 (distance) and 1 (solid)")
        fn = {"float": "", "vector2": "_vec2", "vector3": "_vec3"}.get(node.getType())
        if fn is None:
            raise Untranslatable(f"worleynoise{dim}d of type {node.getType()} is not translated")
        return f"mx_worley{dim}d{fn}({p}, jitter: {jitter}, style: {('distance', 'solid')[style]})"
    return rule


def _space(kind: str) -> Rule:
    def rule(t: Translator, node, scope: Scope) -> str:
        inp = node.getInput("space")
        space = inp.getValueString() if inp is not None and inp.hasValueString() else "object"
        if kind in ("tangent", "bitangent"):
            return kind
        if space == "object":
            return kind
        if space == "world":
            return "world_" + kind
        raise Untranslatable(f"the space '{space}' has no texgraph input (object and world do)")
    return rule


def _texcoord(t: Translator, node, scope: Scope) -> str:
    inp = node.getInput("index")
    if inp is not None and inp.hasValueString() and int(inp.getValueString()) != 0:
        raise Untranslatable("texgraph has one texture coordinate set (index 0)")
    if node.getType() != "vector2":
        raise Untranslatable("texgraph's uv is a vector2")
    return "uv"


def _image(t: Translator, node, scope: Scope) -> str:
    got = t.string_input(node, "file", scope)
    if got is None or not got[0]:
        raise Untranslatable("it names no file")
    name, file = got
    if file.hasAttribute("fileprefix") or file.getActiveFilePrefix():
        name = file.getActiveFilePrefix() + name
    if re.search(r"<[A-Za-z]+>", name):
        raise Untranslatable(f"the file name '{name}' has a token ({re.findall(r'<[A-Za-z]+>', name)[0]}): "
                             "texgraph reads one image per texture (no UDIMs, no frame sequences)")
    path = Path(t.d.path).parent / name
    rel = os.path.relpath(path, t.out_dir)
    settings = []
    cs = file.getActiveColorSpace()
    if cs not in COLORSPACES:
        raise Untranslatable(f"the colour space '{cs}' has no OpenColorIO counterpart in texgraph's table")
    # MaterialX converts only colour images, and after filtering (its colour-management node on the
    # sampled value): the texels are read as data and the node's graph follows the sample.
    converts = COLORSPACES[cs] is not None and node.getType() in ("color3", "color4")
    manage = _colour_management(cs, node.getType()) if converts else None
    if converts and manage is None:
        t.error(f"MaterialX image '{node.getName()}': the standard library has no graph converting '{cs}' that "
                "texgraph translates, so the texels are converted on load, before filtering (MaterialX converts "
                "after it)", node, severity="warning")
    settings.append(f'colorspace: "{COLORSPACES[cs]}"' if converts and manage is None else "data")
    modes = []
    for axis in ("uaddressmode", "vaddressmode"):
        got = t.string_input(node, axis, scope)
        mode = got[0] if got else "periodic"
        if mode not in ADDRESS:
            raise Untranslatable(f"the address mode '{mode}' has no texgraph wrap mode")
        modes.append(ADDRESS[mode])
    settings.append(f"wrap: ({modes[0]}, {modes[1]})" if modes[0] != modes[1] else f"wrap: {modes[0]}")
    got = t.string_input(node, "filtertype", scope)
    ftype = got[0] if got else "linear"
    if ftype not in FILTERS:
        raise Untranslatable(f"the filter type '{ftype}' has no texgraph filter")
    settings.append(f"filter: {FILTERS[ftype]}")
    for unsupported in ("framerange", "layer"):
        got = t.string_input(node, unsupported, scope)
        if got and got[0]:
            raise Untranslatable(f"'{unsupported}' is set; texgraph reads a single frame, the file's first subimage")
    declaration = f'2d = "{Path(rel).as_posix()}" ({", ".join(settings)})'
    tex = t.declared.get(declaration)
    if tex is None:  # image nodes reading one file the same way share its texture
        tex = t.declared[declaration] = t.name(scope.prefix + node.getName() + "_file")
        t.textures.append(f"texture {tex}: {declaration}")
    uv = t.input_value(node, "texcoord", scope)
    border = ""
    if "border" in modes:
        d = node.getInput("default")
        value = d.getValueString() if d is not None and d.hasValueString() else None
        if value is None:
            nd = node.getNodeDef()
            ndi = nd.getActiveInput("default")
            value = ndi.getValueString() if ndi is not None and ndi.hasValueString() else "0"
        comps = [float(x) for x in value.split(",")]
        comps = (comps * 4)[:4] if len(comps) == 1 else (comps + [1.0] * 4)[:4]
        border = ", border: (" + ", ".join(_number(str(c)) for c in comps) + ")"
    s = f"sample({tex}, {uv}{border})"
    if node.getType() not in IMAGE_READS:
        raise Untranslatable(f"images of type {node.getType()} are not translated")
    letters = image_swizzle(node.getType(), _channels(path))
    value = s if letters == "rgba" else f"{s}.{letters}"
    if manage is None:
        return value
    encoded = t.name(scope.prefix + node.getName() + "_encoded")
    t.lets.append(f"let {encoded}: {TYPES[node.getType()]} = {value}")
    return t.resolve(manage.getOutputs()[0], Scope(manage, {manage.getNodeDef().getActiveInputs()[0].getName(): encoded},
                                                  scope.prefix + node.getName() + "_cm_",
                                                  scope.anchor if _is_impl(scope.graph) else node))


def _colour_management(cs: str, mtype: str):
    """The standard library's node graph that converts an image value of type ``mtype`` from the
    colour space ``cs`` to texgraph's working space (lin_rec709), as MaterialX's default colour
    management does; None when it has none or one texgraph cannot translate (a matrix transform)."""
    nd = stdlib().getNodeDef(f"ND_{cs}_to_lin_rec709_{mtype}")
    impl = nd.getImplementation("genglsl") if nd is not None else None
    return impl if _is_graph(impl) and _translatable(impl) else None


def _is_graph(impl) -> bool:
    """Whether a node definition's implementation is a node graph (not GLSL source)."""
    return impl is not None and impl.isA(materialx().NodeGraph)


def _translatable(graph) -> bool:
    """Whether every node of the standard-library ``graph`` has a rule or a translatable graph."""
    for node in graph.getNodes():
        if node.getCategory() in LEAVES:
            continue
        nd = node.getNodeDef()
        impl = nd.getImplementation("genglsl") if nd is not None else None
        if not _is_graph(impl) or not _translatable(impl):
            return False
    return True


# What MaterialX's image of each type reads of a texel (texgraph's swizzle of 'sample'), and of a
# one-channel image, whose grey MaterialX's renderer spreads over red, green and blue (its GL
# swizzle mask RED, RED, RED, ONE) where texgraph reads (grey, 0, 0, 1).
IMAGE_READS = {"float": "r", "color3": "rgb", "color4": "rgba", "vector2": "xy", "vector3": "xyz", "vector4": "xyzw"}
GREY_READS = {"float": "r", "color3": "rrr", "color4": "rrra", "vector2": "xx", "vector3": "xxx", "vector4": "xxxw"}


def image_swizzle(mtype: str, channels: int | None) -> str:
    """The swizzle of texgraph's ``sample`` that gives MaterialX's image of type ``mtype`` on an
    image of ``channels`` channels."""
    return (GREY_READS if channels == 1 else IMAGE_READS)[mtype]


def _channels(path: Path) -> int | None:
    """The channels texgraph's loader gives the image at ``path`` (None if it cannot read it: the
    texture declaration then reports why)."""
    try:
        return textures.load(str(path), "2d", data=True).channels
    except textures.TextureError:
        return None


def _rotate2d(t: Translator, node, scope: Scope) -> str:
    v, amount = t.input_value(node, "in", scope), t.input_value(node, "amount", scope)
    a = t.name(scope.prefix + node.getName() + "_radians")
    t.lets.append(f"let {a}: float = ({amount}) * 0.017453292519943295")
    return (f"((cos({a}) * ({v}).x + sin({a}) * ({v}).y), (-sin({a}) * ({v}).x + cos({a}) * ({v}).y))")


def _extracted(t: Translator, node, name: str, scope: Scope):
    """(the node an ``extract`` reads, its index) when input ``name`` of ``node`` is connected to
    an ``extract`` of a constant index, else None: a swizzle written as MaterialX writes it."""
    inp = node.getInput(name)
    if inp is None or not inp.getNodeName() or inp.hasAttribute("channels") or inp.getOutputString():
        return None
    src = scope.graph.getNode(inp.getNodeName())
    if src is None or src.getCategory() != "extract":
        return None
    index, into = src.getInput("index"), src.getInput("in")
    if index is None or not index.hasValueString() or into is None or not into.getNodeName() \
            or into.hasAttribute("channels") or into.getOutputString():
        return None
    return into.getNodeName(), int(index.getValueString())


def _combine(t: Translator, node, scope: Scope) -> str:
    """combineN: its runs of ``extract``s of one node become swizzles of that node (texgraph's
    ``v.xyz``, which export-mtlx writes as extract and combine), so a round trip keeps the IR."""
    n = {"combine2": 2, "combine3": 3, "combine4": 4}[node.getCategory()]
    colour = node.getType() in ("color3", "color4")
    parts: list[str] = []
    run: list[tuple[str, int]] = []

    def close() -> None:
        if run:
            src = scope.graph.getNode(run[0][0])
            v = t.node_value(src, scope)
            whole = [i for _, i in run] == list(range(WIDTH.get(src.getType(), 0)))
            if whole and (len(run) < n or src.getType() == node.getType()):
                parts.append(v)  # every component in order: the node itself (a vector's part of a wider one)
            else:
                # colour letters when the run is the whole colour: the swizzle is then of its type
                letters = "rgba" if colour and len(run) == n else "xyzw"
                parts.append(f"({v}).{''.join(letters[i] for _, i in run)}")
            run.clear()
    for i in range(1, n + 1):
        got = _extracted(t, node, f"in{i}", scope)
        if got is not None and (not run or run[0][0] == got[0]):
            run.append(got)
            continue
        close()
        if got is not None:
            run.append(got)
        else:
            parts.append(t.input_value(node, f"in{i}", scope))
    close()
    if len(parts) == 1 and n > 1 and _extracted(t, node, "in1", scope) is not None:
        return parts[0]  # one swizzle of one node, already of the combine's type
    ctor = {"color3": "color", "color4": "rgba"}.get(node.getType(), f"vec{WIDTH.get(node.getType(), n)}")
    return f"{ctor}({', '.join(parts)})"


def _extract(t: Translator, node, scope: Scope) -> str:
    v = t.input_value(node, "in", scope)
    index = _const_int(t, node, "index", scope)
    return f"({v}).{'xyzw'[index]}"


def _convert(t: Translator, node, scope: Scope) -> str:
    v = t.input_value(node, "in", scope)
    inp = node.getInput("in")
    src = inp.getType() if inp is not None else "float"
    dst = node.getType()
    if src == dst or {src, dst} in ({"color3", "vector3"}, {"color4", "vector4"}):
        return f"{TYPES[dst]}({v})" if WIDTH[dst] > 1 and src != dst else v
    if src in ("float", "integer") and dst in WIDTH:
        return f"{TYPES[dst]}({v})"
    if src == "color3" and dst == "color4" or src == "vector3" and dst == "vector4":
        return f"{TYPES[dst]}({v}, 1)"
    if src in ("color4", "vector4") and dst in ("color3", "vector3"):
        return f"{TYPES[dst]}(({v}).xyz)"
    raise Untranslatable(f"conversion from {src} to {dst} is not translated")


def _multiply(t: Translator, node, scope: Scope) -> str:
    """multiply; by a constant -1 it is texgraph's negation (the same value, exactly), which is how
    export-mtlx writes ``-x``."""
    a, b = t.input_value(node, "in1", scope), t.input_value(node, "in2", scope)
    return f"(-{a})" if b == "-1.0" else f"({a} * {b})"


def _if(cmp: str) -> Rule:
    return _inputs("value1", "value2", "in1", "in2")(lambda a, b, x, y: f"(if {a} {cmp} {b} then {x} else {y})")


LEAVES: dict[str, Rule] = {
    "constant": _inputs("value")(lambda v: v),
    "dot": _inputs("in")(lambda v: v),
    "add": _binary("+"), "subtract": _binary("-"), "multiply": _multiply, "divide": _binary("/"),
    "modulo": _call("mod", "in1", "in2"), "power": _call("pow", "in1", "in2"),
    "min": _call("min", "in1", "in2"), "max": _call("max", "in1", "in2"),
    "clamp": _call("clamp", "in", "low", "high"),
    "mix": _inputs("fg", "bg", "mix")(lambda fg, bg, m: f"mix({bg}, {fg}, {m})"),
    "smoothstep": _inputs("in", "low", "high")(lambda x, lo, hi: f"smoothstep({lo}, {hi}, {x})"),
    "remap": _inputs("in", "inlow", "inhigh", "outlow", "outhigh")(
        lambda x, a, b, c, d: f"({c} + ({x} - {a}) * ({d} - {c}) / ({b} - {a}))"),
    "invert": _inputs("in", "amount")(lambda x, a: f"({a} - {x})"),
    "absval": _call("abs", "in"), "floor": _call("floor", "in"), "ceil": _call("ceil", "in"),
    "fract": _call("fract", "in"), "sign": _call("sign", "in"), "sqrt": _call("sqrt", "in"),
    "exp": _call("exp", "in"), "ln": _call("log", "in"), "sin": _call("sin", "in"), "cos": _call("cos", "in"),
    "tan": _call("tan", "in"), "atan2": _call("atan2", "iny", "inx"),
    "dotproduct": _call("dot", "in1", "in2"), "crossproduct": _call("cross", "in1", "in2"),
    "normalize": _call("normalize", "in"), "magnitude": _call("length", "in"),
    "texcoord": _texcoord, "position": _space("position"), "normal": _space("normal"),
    "tangent": _space("tangent"), "bitangent": _space("bitangent"),
    "rotate2d": _rotate2d,
    "ramplr": _inputs("valuel", "valuer", "texcoord")(lambda l, r, uv: f"mix({l}, {r}, clamp(({uv}).x, 0, 1))"),
    "ramptb": _inputs("valuet", "valueb", "texcoord")(lambda top, b, uv: f"mix({b}, {top}, clamp(({uv}).y, 0, 1))"),
    "noise2d": _noise(2), "noise3d": _noise(3), "fractal2d": _fractal(2), "fractal3d": _fractal(3),
    "worleynoise2d": _worley(2), "worleynoise3d": _worley(3),
    "cellnoise2d": _call("mx_cellnoise2d", "texcoord"), "cellnoise3d": _call("mx_cellnoise3d", "position"),
    "image": _image,
    "combine2": _combine, "combine3": _combine, "combine4": _combine, "extract": _extract,
    "convert": _convert,
    "ifgreater": _if(">"), "ifgreatereq": _if(">="), "ifequal": _if("=="),
}


def import_document(path: str | Path, out_dir: str | Path | None = None, scene: bool = False,
                    text: str | None = None) -> tuple[str, list[Diagnostic]]:
    """Read, validate and translate the MaterialX document at ``path``: the ``.tg`` text and the
    warnings (errors raise :class:`CompileError`)."""
    doc = Document(path, text)
    problems = doc.validate()
    if problems:
        raise CompileError(problems)
    t = Translator(doc, out_dir)
    tg = t.translate(scene=scene)
    return tg, t.diagnostics
