"""A texgraph graph → a MaterialX document (``texgraph export-mtlx``; docs/materialx.md).

The optimised graph (composites expanded, constants folded) is written node by node as one
``<nodegraph>`` of standard-library nodes: params become interface inputs (default, ``uimin`` and
``uimax``), constants become input values, each output an ``<output>``.  An op without a MaterialX
counterpart is refused with a diagnostic naming the op and saying why.  MaterialX's validator
checks the document before it is written.
"""
from __future__ import annotations

import os
from pathlib import Path

from ..diagnostics import CompileError, Diagnostic
from ..io import color
from ..ir import Graph, Node
from ..pipeline import compile_file
from . import materialx
from .reader import stdlib
from .translate import COLORSPACES, IMAGE_READS, image_swizzle

MTYPES = {"float": "float", "vec2": "vector2", "vec3": "vector3", "vec4": "vector4", "color": "color3",
          "rgba": "color4", "int": "integer", "bool": "boolean"}
# texgraph op → (MaterialX category, its input names in the op's argument order)
NODES = {
    "add": ("add", ("in1", "in2")), "sub": ("subtract", ("in1", "in2")), "mul": ("multiply", ("in1", "in2")),
    "div": ("divide", ("in1", "in2")), "mod": ("modulo", ("in1", "in2")), "pow": ("power", ("in1", "in2")),
    "min": ("min", ("in1", "in2")), "max": ("max", ("in1", "in2")), "clamp": ("clamp", ("in", "low", "high")),
    "mix": ("mix", ("bg", "fg", "mix")), "smoothstep": ("smoothstep", ("low", "high", "in")),
    "abs": ("absval", ("in",)), "floor": ("floor", ("in",)), "ceil": ("ceil", ("in",)), "fract": ("fract", ("in",)),
    "sign": ("sign", ("in",)), "sqrt": ("sqrt", ("in",)), "exp": ("exp", ("in",)), "log": ("ln", ("in",)),
    "sin": ("sin", ("in",)), "cos": ("cos", ("in",)), "tan": ("tan", ("in",)), "atan2": ("atan2", ("iny", "inx")),
    "dot": ("dotproduct", ("in1", "in2")), "cross": ("crossproduct", ("in1", "in2")),
    "normalize": ("normalize", ("in",)), "length": ("magnitude", ("in",)), "distance": ("distance", ("in1", "in2")),
    "mx_cellnoise2d": ("cellnoise2d", ("texcoord",)), "mx_cellnoise3d": ("cellnoise3d", ("position",)),
}
NOISES = {"mx_noise2d": ("noise2d", "texcoord", "float"), "mx_noise3d": ("noise3d", "position", "float"),
          "mx_noise2d_vec3": ("noise2d", "texcoord", "vector3"), "mx_noise3d_vec3": ("noise3d", "position", "vector3")}
# texgraph's worley ops → (MaterialX node, its coordinate input, its type)
WORLEY = {f"mx_worley{d}d{suffix}": (f"worleynoise{d}d", "texcoord" if d == 2 else "position", mtype)
          for d in (2, 3) for suffix, mtype in (("", "float"), ("_vec2", "vector2"), ("_vec3", "vector3"))}
INPUTS = {"uv": ("texcoord", {}), "position": ("position", {"space": "object"}),
          "world_position": ("position", {"space": "world"}), "normal": ("normal", {"space": "object"}),
          "world_normal": ("normal", {"space": "world"}), "tangent": ("tangent", {"space": "world"}),
          "bitangent": ("bitangent", {"space": "world"})}
WHY = {
    "perlin": "texgraph's perlin is Ken Perlin's reference noise (his permutation table); MaterialX's noise3d "
              "hashes with lookup3 and scales differently: use mx_noise3d for a graph MaterialX can run",
    "value_noise": "MaterialX has no value-lattice noise",
    "cell_noise": "texgraph's cell_noise hashes with pcg3d; MaterialX's cellnoise3d is mx_cellnoise3d",
    "checker": "MaterialX's checkerboard is 2D (texcoord); write it as floor/mod arithmetic",
    "dx": "MaterialX graphs have no derivatives", "dy": "MaterialX graphs have no derivatives",
}
COMPARE = {"lt": "ifgreater", "gt": "ifgreater", "le": "ifgreatereq", "ge": "ifgreatereq", "eq": "ifequal"}
WIDTHS = {"float": 1, "vector2": 2, "vector3": 3, "color3": 3, "vector4": 4, "color4": 4}


def _indices(letters: str) -> tuple[int, ...]:
    """A swizzle's letters (xyzw or rgba) as component indices."""
    return tuple("xyzw".index(c) for c in letters.translate(str.maketrans("rgba", "xyzw")))


def _texture(sample: Node):
    """The texture a ``sample`` node reads (its TextureRef)."""
    ref = sample.attr("tex")
    return ref if ref is not None else next((v for _, v in sample.attrs if hasattr(v, "path")), None)


def _colorspace(space: str) -> str | None:
    """The MaterialX colour space of a texture loaded from OpenColorIO space ``space``: '' for data
    or the working space (no conversion), None when texgraph's table has no name for it."""
    if space in ("Raw", color.WORKING_SPACE):
        return ""
    canonical = color.config().getCanonicalName(space)
    for mx_name, ocio_name in COLORSPACES.items():
        if ocio_name and color.config().getCanonicalName(ocio_name) == canonical:
            return mx_name
    return None



def _bind(inp, kind: str, v: str) -> None:
    """Give a MaterialX input its source: a value, an interface name or another node's output."""
    if kind == "value":
        inp.setValueString(v)
    elif kind == "interface":
        inp.setInterfaceName(v)
    else:
        inp.setNodeName(v)

class Exporter:
    def __init__(self, graph: Graph, out_dir: Path | None):
        mx = self.mx = materialx()
        self.graph = graph
        self.out_dir = out_dir
        self.doc = mx.createDocument()
        self.ng = self.doc.addNodeGraph("NG_texgraph")
        self.done: dict[int, tuple] = {}  # node id → ("value", str) | ("node", name) | ("interface", name)
        self.diagnostics: list[Diagnostic] = []
        self.count = 0
        self.images: dict[tuple[int, str], tuple] = {}  # (sample node, MaterialX type) → its image node
        self.reserved: set[str] = set()

    def refuse(self, node: Node, why: str) -> tuple:
        """A diagnostic that ``node`` cannot be exported (once, however many nodes read it)."""
        message = f"cannot export the op '{node.op}' to MaterialX: {why}"
        if not any(d.message == message and d.span == node.span for d in self.diagnostics):
            self.diagnostics.append(Diagnostic(message, node.span))
        return ("value", "0")

    def new(self, category: str, mtype: str, base: str = ""):
        self.count += 1
        return self.ng.addNode(category, self.unique(f"{base or category}{self.count}"), mtype)

    def connect(self, node, name: str, nid: int, mtype: str | None = None) -> None:
        kind, v = self.value(nid)
        t = mtype or MTYPES[self.graph.nodes[nid].type.name]
        _bind(node.addInput(name, t), kind, v)

    def value(self, nid: int) -> tuple:
        if nid not in self.done:
            self.done[nid] = self.translate(self.graph.nodes[nid])
        return self.done[nid]

    def translate(self, node: Node) -> tuple:
        t = node.type.name
        mtype = MTYPES.get(t)
        if node.op == "const":
            v = node.attr("value")
            vals = v if isinstance(v, tuple) else (v,)
            if node.type.base == "b":
                return ("value", "true" if vals[0] else "false")
            if node.type.base == "i":
                return ("value", str(int(vals[0])))
            return ("value", ", ".join(repr(float(x)) for x in vals))
        if node.op == "param":
            return ("interface", node.attr("name"))
        if node.op == "input":
            name = node.attr("name")
            if name not in INPUTS:
                return self.refuse(node, f"the built-in input '{name}' has no MaterialX geometric node")
            category, attrs = INPUTS[name]
            n = self.new(category, mtype, category)
            for k, v in attrs.items():
                n.setInputValue(k, v, "string")
            return ("node", n.getName())
        if node.op in NODES:
            category, names = NODES[node.op]
            n = self.new(category, mtype)
            for name, a in zip(names, node.args):
                self.connect(n, name, a)
            return ("node", n.getName())
        if node.op == "neg":
            n = self.new("multiply", mtype)
            self.connect(n, "in1", node.args[0])
            n.setInputValue("in2", -1.0)
            return ("node", n.getName())
        if node.op in NOISES:
            category, coord, vtype = NOISES[node.op]
            n = self.new(category, vtype)
            self.connect(n, coord, node.args[0])
            if vtype == "float":
                n.setInputValue("amplitude", 1.0)
            else:
                n.setInputValue("amplitude", self.mx.Vector3(1.0, 1.0, 1.0))
            n.setInputValue("pivot", 0.0)
            return ("node", n.getName())
        if node.op in WORLEY:
            category, coord, vtype = WORLEY[node.op]
            n = self.new(category, vtype)
            self.connect(n, coord, node.args[0])
            self.connect(n, "jitter", node.args[1])
            n.setInputValue("style", 1 if node.attr("style") == "solid" else 0)
            return ("node", n.getName())
        if node.op == "swizzle" and self.graph.nodes[node.args[0]].op == "sample":
            return self.sample_swizzle(node, mtype)
        if node.op == "swizzle":
            src = node.args[0]
            comps = node.attr("index")
            width = self.graph.nodes[src].type.width
            parts = []
            for c in comps:
                if width == 1:
                    parts.append(self.value(src))
                    continue
                e = self.new("extract", "float")
                self.connect(e, "in", src)
                e.setInputValue("index", int(c))
                parts.append(("node", e.getName()))
            if len(parts) == 1:
                return parts[0]
            return self.combine(parts, mtype)
        if node.op == "construct":
            parts = []
            for a in node.args:
                w = self.graph.nodes[a].type.width
                if w == 1:
                    parts.append(self.value(a))
                else:
                    for c in range(w):
                        e = self.new("extract", "float")
                        self.connect(e, "in", a)
                        e.setInputValue("index", c)
                        parts.append(("node", e.getName()))
            return self.combine(parts, mtype)
        if node.op == "splat":
            n = self.new("convert", mtype)
            self.connect(n, "in", node.args[0], "float")
            return ("node", n.getName())
        if node.op == "to_float":
            n = self.new("convert", "float")
            self.connect(n, "in", node.args[0], "integer")
            return ("node", n.getName())
        if node.op == "select":
            cond = self.graph.nodes[node.args[0]]
            if cond.op not in COMPARE:
                return self.refuse(node, "a choice is exported only on one comparison of two scalars")
            x, y = cond.args
            first, second = (y, x) if cond.op in ("lt", "le") else (x, y)
            n = self.new(COMPARE[cond.op], mtype)
            self.connect(n, "value1", first)
            self.connect(n, "value2", second)
            self.connect(n, "in1", node.args[1])
            self.connect(n, "in2", node.args[2])
            return ("node", n.getName())
        if node.op == "sample":
            return self.whole_sample(node)
        return self.refuse(node, WHY.get(node.op, "MaterialX's standard library has no node that computes it"))

    def combine(self, parts: list[tuple], mtype: str) -> tuple:
        n = self.new(f"combine{len(parts)}", mtype)
        for i, (kind, v) in enumerate(parts, 1):
            _bind(n.addInput(f"in{i}", "float"), kind, v)
        return ("node", n.getName())

    def sample_swizzle(self, node: Node, mtype: str) -> tuple:
        """A swizzle of a ``sample``: the image node of the swizzle's type when it reads what that
        node reads (import-mtlx's reading, texgraph/mtlx/translate.py), else per component."""
        sample = self.graph.nodes[node.args[0]]
        ref = _texture(sample)
        channels = ref.texture.channels if ref is not None else 4
        index = tuple(node.attr("index"))
        if mtype in IMAGE_READS and index == _indices(image_swizzle(mtype, channels)):
            return self.image(sample, mtype)
        parts = [self.component(sample, c, channels) for c in index]
        return parts[0] if len(parts) == 1 else self.combine(parts, mtype)

    def whole_sample(self, node: Node) -> tuple:
        """A ``sample`` used whole (RGBA): MaterialX's color4 image, or for a one-channel image
        (which MaterialX reads as grey, grey, grey, 1) texgraph's (grey, 0, 0, 1) built from it."""
        tex = _texture(node)
        if tex is None or tex.texture.channels != 1:
            return self.image(node, "color4")
        return self.combine([self.component(node, c, 1) for c in range(4)], "color4")

    def component(self, sample: Node, c: int, channels: int) -> tuple:
        """Component ``c`` of a ``sample`` as a MaterialX source."""
        if channels == 1:
            return self.image(sample, "float") if c == 0 else ("value", "1.0" if c == 3 else "0.0")
        e = self.new("extract", "float")
        _bind(e.addInput("in", "color4"), *self.image(sample, "color4"))
        e.setInputValue("index", c)
        return ("node", e.getName())

    def image(self, node: Node, mtype: str) -> tuple:
        """The image node of type ``mtype`` reading the ``sample`` ``node``: one per sample and type
        (a refusal too is said once)."""
        key = (node.id, mtype)
        if key not in self.images:
            self.images[key] = self.new_image(node, mtype)
        return self.images[key]

    def new_image(self, node: Node, mtype: str) -> tuple:
        """An image node of type ``mtype`` for the ``sample`` ``node``, named after its texture so
        that import-mtlx names the texture as it was."""
        ref = _texture(node)
        if ref is None or getattr(ref.texture, "kind", "2d") != "2d":
            return self.refuse(node, "only 2d textures have a MaterialX image node")
        for setting, default, why in (("mip", "linear", "MaterialX's image is filtered with trilinear mipmaps"),
                                      ("aniso", 1, "MaterialX's image has no anisotropy input")):
            if node.attr(setting, default) != default:
                return self.refuse(node, f"{setting}: {node.attr(setting)} cannot be written: {why}")
        space = _colorspace(ref.texture.colorspace)
        if space is None:
            return self.refuse(node, f"the colour space '{ref.texture.colorspace}' of texture '{ref.name}' has no "
                                     "MaterialX name in texgraph's table (docs/materialx.md)")
        name = self.unique(ref.name[:-len("_file")] if ref.name.endswith("_file") else ref.name)
        n = self.ng.addNode("image", name, mtype)
        path = Path(ref.path)
        rel = os.path.relpath(path, self.out_dir) if self.out_dir is not None else str(path)
        f = n.addInput("file", "filename")
        f.setValueString(Path(rel).as_posix())
        if space:
            f.setColorSpace(space)
        self.connect(n, "texcoord", node.args[0])
        wrap = node.attr("wrap", "repeat")
        modes = wrap if isinstance(wrap, tuple) else (wrap, wrap)
        back = {"repeat": "periodic", "clamp": "clamp", "mirror": "mirror", "border": "constant"}
        n.setInputValue("uaddressmode", back[modes[0]], "string")
        n.setInputValue("vaddressmode", back[modes[1]], "string")
        filt = {"nearest": "closest", "bilinear": "linear", "bicubic": "cubic"}.get(node.attr("filter", "bilinear"))
        if filt is None:
            return self.refuse(node, f"MaterialX's image has no '{node.attr('filter')}' filter")
        n.setInputValue("filtertype", filt, "string")
        if "border" in modes:
            n.setInputValue("default", self.mx.Color4(*node.attr("border")) if mtype == "color4" else
                            ", ".join(repr(float(c)) for c in node.attr("border")[:WIDTHS[mtype]]), mtype)
        return ("node", n.getName())

    def unique(self, wanted: str) -> str:
        """``wanted``, or with a number after it, not yet a node of the graph."""
        name, k = wanted, 2
        while self.ng.getNode(name) is not None or name in self.reserved:
            name, k = f"{wanted}_{k}", k + 1
        self.reserved.add(name)
        return name

    def run(self) -> str:
        mx = self.mx
        for name, p in self.graph.params.items():
            if name not in self.graph.used_params():
                continue
            inp = self.ng.addInput(name, MTYPES[p.type.name])
            vals = p.default
            if p.type.base == "b":
                inp.setValueString("true" if vals[0] else "false")
            elif p.type.base == "i":
                inp.setValueString(str(int(vals[0])))
            else:
                inp.setValueString(", ".join(repr(float(v)) for v in vals))
            if p.range is not None:
                fmt = (lambda v: str(int(v))) if p.type.base == "i" else (lambda v: repr(float(v)))
                inp.setAttribute("uimin", ", ".join([fmt(p.range[0])] * p.type.width))
                inp.setAttribute("uimax", ", ".join([fmt(p.range[1])] * p.type.width))
        for name, nid in self.graph.outputs.items():
            mtype = MTYPES[self.graph.nodes[nid].type.name]
            out = self.ng.addOutput(name, mtype)
            kind, v = self.value(nid)
            if kind != "node":  # an output of a constant or a param: through a dot node
                d = self.ng.addNode("dot", f"{name}_value", mtype)
                inp = d.addInput("in", mtype)
                inp.setValueString(v) if kind == "value" else inp.setInterfaceName(v)
                v = d.getName()
            out.setNodeName(v)
        if self.diagnostics:
            raise CompileError(self.diagnostics)
        check = mx.createDocument()
        check.copyContentFrom(self.doc)
        check.importLibrary(stdlib())
        ok, message = check.validate()
        if not ok:
            raise CompileError([Diagnostic(f"the exported document does not validate (a texgraph bug): {line}", None)
                                for line in message.splitlines() if line.strip()])
        return mx.writeToXmlString(self.doc)


def export_graph(graph: Graph, out_dir: Path | None = None) -> str:
    """The MaterialX document (XML text) of an optimised graph."""
    if graph.scene is not None:
        raise CompileError(Diagnostic("a scene file cannot be exported: MaterialX node graphs hold the texture "
                                      "graph, not the camera and objects", None))
    return Exporter(graph, out_dir).run()


def export_file(path: str | Path, out_dir: Path | None = None) -> str:
    return export_graph(compile_file(path).graph, out_dir or Path(path).parent)
