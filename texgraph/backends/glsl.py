"""The GLSL backend: one function per output, the uniforms and helpers they reach, and a manifest.

One emitter writes every target; a target is a small :class:`Dialect` subclass that says only
what differs: ``glsl330`` (desktop GL 3.3), ``glsl450`` (Vulkan GLSL: a std140 uniform block, sets
and bindings) and ``essl300`` (WebGL 2 / GLES 3.0: ``#version 300 es`` and default precisions).
Every identifier comes from :mod:`texgraph.glsl.names` (source names mangled into ``tg_<kind>_``,
helpers ``tg_<helper>``, locals ``t<N>``), so no name can collide with GLSL or another generated
name, or inject code.  Output is deterministic.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__, glsl as helpers_lib
from ..diagnostics import CompileError, Diagnostic
from ..glsl import names
from ..inputs import ALL_INPUTS, BAKE_ALIASES, BAKE_CONSTANTS, MESH_INPUTS
from ..ir import Graph, Node, TextureRef
from ..ops.image import hardware_sampler
from ..ops.registry import get
from ..textures import glsl as texglsl
from ..textures.sampling import Sampler
from ..types import BY_NAME, Type

function_name = names.function  # (the manifest and hosts call it by this name)


def float_literal(v: float) -> str:
    """A GLSL literal that parses to the float32 nearest ``v`` (beyond float32's range: ±inf,
    as the cast rounds)."""
    with np.errstate(over="ignore"):
        f = np.float32(v)
    if not np.isfinite(f):
        bits = struct.unpack("<I", struct.pack("<f", f))[0]
        return f"uintBitsToFloat({bits:#010x}u)"
    s = str(f)
    if "e" in s:
        mant, exp = s.split("e")
        if "." not in mant:
            mant += ".0"
        s = f"{mant}e{exp}"
    elif "." not in s:
        s += ".0"
    return s


@dataclass(frozen=True)
class SamplerSlot:
    """One sampler uniform: the texture it reads, its GLSL name and type, its glsl450 binding, and
    for the hardware path the GL sampler state an engine binds with it (None: explicit path, whose
    texelFetch taps ignore sampler state)."""

    texture: str
    glsl_name: str
    glsl_type: str
    binding: int
    hardware: Sampler | None


# Values written into the expressions that use them, never into a variable.
_INLINE = ("const", "input", "param")
# A function of more temporaries than this assigns each result to a variable of the same type
# whose value is dead (so a graph of any size needs as many variables as are live at once) instead
# of one new variable per node.  Mesa's GLSL compiler grafts every variable assigned and read once
# into its reader, so a chain of them becomes one expression as deep as the chain: linking
# took 0.4 / 2.6 / 14 s for chains of 1,250 / 2,500 / 5,000 steps on llvmpipe, and a 10,000-node
# graph 45 s and more than the 8 MiB default stack (a crash).  Reassigned variables are not
# grafted: 0.6 s for the 10,000 nodes.  Small functions keep one name per node, easier to read.
REUSE_AFTER = 512


@dataclass
class _FunctionBody:
    lines: list[str] = field(default_factory=list)
    exprs: dict[int, str] = field(default_factory=dict)


class Emitter:
    """Emits GLSL for a graph; ops' GLSL callables receive it as ``g``."""

    def __init__(self, graph: Graph, target: str = "glsl330"):
        if target not in TARGETS:
            raise ValueError(f"unknown GLSL target {target!r}")
        self.graph = graph
        self.target = target
        self.dialect = DIALECTS[target]
        self._helpers: dict[tuple[str, str | None], str] = {}  # (name, type) -> text, in order
        self.included_by: dict[str, list[str]] = {}  # helper name -> ops that pulled it in
        self._states: dict[str, list[Sampler]] | None = None  # texture -> its hardware states

    # ---- services for op implementations
    def literal(self, value: tuple, t: Type) -> str:
        if t.base == "b":
            return "true" if value[0] else "false"
        if t.base == "i":
            return str(int(value[0]))
        parts = [float_literal(x) for x in value]
        if t.width == 1:
            return parts[0]
        if len(set(parts)) == 1:
            return f"{t.glsl}({parts[0]})"
        return f"{t.glsl}({', '.join(parts)})"

    def input_name(self, name: str) -> str:
        return names.input(name)

    def param_name(self, name: str) -> str:
        return names.param(name)

    def texture_name(self, name: str) -> str:
        """The sampler uniform of texture ``name``."""
        return names.texture(name)

    def udim_table_name(self, name: str) -> str:
        """The constant array of the UDIM set ``name``'s tile table (declared by :meth:`uniforms`
        with its sampler)."""
        return names.udim_table(name)

    def hardware_texture_name(self, name: str, sampler: Sampler) -> str:
        """The sampler uniform through which texture ``name`` is read with the GL sampler state
        ``sampler``: one per distinct state of a texture, numbered in the order the graph's nodes
        first use them."""
        return names.hardware_texture(name, self._hardware_states(name).index(sampler))

    def _hardware_states(self, name: str) -> list[Sampler]:
        if self._states is None:  # once per emitter: the graph does not change while it emits
            self._states = {}
            for n in self.graph.nodes:
                hw = hardware_sampler(n) if n.op == "sample" and isinstance(n.attr("tex"), TextureRef) else None
                states = self._states.setdefault(n.attr("tex").name, []) if hw is not None else None
                if states is not None and hw not in states:
                    states.append(hw)
        return self._states.get(name, [])

    def slots(self) -> list[SamplerSlot]:
        """The sampler uniforms: per texture a node reads (in declaration order), the explicit
        path's ``tg_tex_<name>`` if a node samples it explicitly, then one per distinct hardware
        state; glsl450 bindings follow the params and bake blocks of set 0, in this order."""
        out: list[SamplerSlot] = []
        for t in self.graph.used_textures():
            kind = self.graph.textures[t].texture.kind
            readers = [n for n in self.graph.nodes if isinstance(n.attr("tex"), TextureRef) and n.attr("tex").name == t]
            if any(n.op != "sample" or hardware_sampler(n) is None for n in readers):
                out.append(SamplerSlot(t, self.texture_name(t), texglsl.SAMPLER_TYPE[kind],
                                       names.FIRST_SAMPLER_BINDING + len(out), None))
            for hw in self._hardware_states(t):
                out.append(SamplerSlot(t, self.hardware_texture_name(t, hw), texglsl.HARDWARE_SAMPLER_TYPE[kind],
                                       names.FIRST_SAMPLER_BINDING + len(out), hw))
        return out

    def samplers(self) -> list[tuple[str, str, int]]:
        """(texture, GLSL sampler type, binding) of each sampler uniform (:meth:`slots`)."""
        return [(s.texture, s.glsl_type, s.binding) for s in self.slots()]

    def arg_type(self, node: Node, i: int) -> Type:
        return self.graph.nodes[node.args[i]].type

    def helper(self, name: str, t: Type | None = None, user: str = "") -> str:
        """Include helper ``name`` instantiated for type ``t`` (and what it needs); return its name."""
        h = helpers_lib.lookup(name, t)
        inst_t = t if h.variant is not None else None
        key = (name, inst_t.glsl if inst_t else None)
        if key not in self._helpers:
            for dep, dep_type in h.needs:
                self.helper(dep, BY_NAME[dep_type] if dep_type else inst_t, user=name)
            self._helpers[key] = helpers_lib.instantiate(h, inst_t)
        users = self.included_by.setdefault(name, [])
        if user and user not in users:
            users.append(user)
        return f"tg_{name}"

    # ---- emission
    def _expr(self, node: Node, args: list[str]) -> str:
        opdef = get(node.op)
        for name in opdef.helpers:  # each instantiated for the node's type
            self.helper(name, node.type, user=node.op)
        named = {p.name: a for p, a in zip(opdef.value_params, args)}
        named["*"] = args
        if callable(opdef.glsl):
            return opdef.glsl(self, node, named)
        attrs = {k: v for k, v in node.attrs}
        return opdef.glsl.format(**{k: v for k, v in named.items() if k != "*"}, **attrs, T=node.type.glsl)

    def function(self, output: str) -> tuple[str, list[str]]:
        """The GLSL function computing ``output``, and the inputs it takes."""
        g = self.graph
        root = g.outputs[output]
        # Only the nodes this output reaches, in id (topological) order: the work per output is
        # what it computes, not the size of the graph.
        live = sorted(g.reachable([root]))
        body = _FunctionBody()
        read = {g.nodes[i].attr("name") for i in live if g.nodes[i].op == "input"}
        inputs = [i for i in ALL_INPUTS if i in read]
        nodes = [g.nodes[i] for i in live]
        reuse = sum(n.op not in _INLINE for n in nodes) > REUSE_AFTER
        if reuse:  # each value computed just before its first user needs it: few live at once
            nodes = [g.nodes[i] for i in g.depth_first([root])]
        last_use = {a: pos for pos, n in enumerate(nodes) for a in n.args} if reuse else {}
        free: dict[str, list[str]] = {}  # per GLSL type, variables whose values are dead
        for pos, n in enumerate(nodes):
            e = self._expr(n, [body.exprs[a] for a in n.args])
            if n.op in _INLINE:
                body.exprs[n.id] = e
                continue
            for a in dict.fromkeys(n.args):  # dead after this node: its variable may take the result
                if last_use.get(a) == pos and g.nodes[a].op not in _INLINE:
                    free.setdefault(g.nodes[a].type.glsl, []).append(body.exprs[a])
            spare = free.get(n.type.glsl)
            if spare:
                var = spare.pop()
                body.lines.append(f"    {var} = {e};")
            else:
                var = f"t{n.id}"
                body.lines.append(f"    {n.type.glsl} {var} = {e};")
            body.exprs[n.id] = var
        params = ", ".join(f"{ALL_INPUTS[i][0].glsl} {self.input_name(i)}" for i in inputs)
        rtype = g.nodes[root].type.glsl
        text = f"{rtype} {function_name(output)}({params}) {{\n" + "\n".join(body.lines) + \
            f"\n    return {body.exprs[root]};\n}}\n"
        return text, inputs

    def uniforms(self) -> str:
        """The declarations of the params the graph reads and of its sampler uniforms, each UDIM
        set's sampler followed by its tile table (a constant: the same in every dialect)."""
        params = [(p.type.glsl, self.param_name(p.name)) for p in map(self.graph.params.get, self.graph.used_params())]
        out = [self.dialect.declare_params(params)]
        for s in self.slots():
            out.append(self.dialect.declare_sampler(s.glsl_type, s.glsl_name, s.binding))
            tex = self.graph.textures[s.texture].texture
            if tex.kind == "udim":
                out.append(texglsl.table(self.udim_table_name(s.texture), tex.tiles))
        return "".join(out)


@dataclass
class GlslProgram:
    """Generated code and what an engine needs to bind it."""

    code: str
    target: str
    outputs: dict[str, list[str]]  # output -> inputs its function takes
    helpers: dict[str, list[str]]  # helper -> ops that need it


class Dialect:
    """What one GLSL target writes differently; the base is desktop GLSL 3.30.  A new GLSL-like
    target overrides these and nothing else (docs/architecture.md)."""

    name = "glsl330"
    version = "#version 330 core"
    # The fragment outputs a standalone shader may write: the 8 draw buffers every GL 3.3
    # implementation has (ES 3.0 and Vulkan guarantee only 4; common devices have 8).
    max_fragment_outputs = 8

    def standalone_prelude(self) -> list[str]:
        """Lines a complete shader needs after its #version (default precisions)."""
        return []

    def function_prelude(self, sampler_types: list[str]) -> list[str]:
        """Declarations the functions need before the uniforms, given the sampler types used."""
        return []

    def declare_params(self, params: list[tuple[str, str]]) -> str:
        """The declarations of the params, ``(GLSL type, GLSL name)`` each, in order."""
        return "".join(f"uniform {t} {n};\n" for t, n in params)

    def declare_sampler(self, glsl_type: str, name: str, binding: int) -> str:
        return f"uniform {glsl_type} {name};\n"

    def declare_resolution(self) -> str:
        return f"uniform vec2 {names.RESOLUTION};"

    def declare_gbuffer(self, name: str, index: int) -> str:
        """The sampler of the renderer input ``name``, the ``index``-th of the mesh pass's."""
        return f"uniform sampler2D {names.gbuffer(name)};"

    def uses_bindings(self) -> bool:
        """Whether resources carry descriptor sets and bindings (the manifest lists them)."""
        return False


class Essl300(Dialect):
    """WebGL 2 / OpenGL ES 3.0: ES's version line, and the precisions ES leaves undeclared."""

    name = "essl300"
    version = "#version 300 es"

    def standalone_prelude(self) -> list[str]:
        return ["precision highp float;\nprecision highp int;"]

    def function_prelude(self, sampler_types: list[str]) -> list[str]:
        # ES gives 3D and array samplers no default precision.
        return [texglsl.ESSL_PRECISION] if any(t != "sampler2D" for t in sampler_types) else []


class Glsl450(Dialect):
    """Vulkan GLSL: params in a std140 block, every resource with a set and a binding
    (:mod:`texgraph.glsl.names` holds the layout)."""

    name = "glsl450"
    version = "#version 450"

    def declare_params(self, params: list[tuple[str, str]]) -> str:
        if not params:
            return ""
        b = names.PARAMS_BLOCK
        members = "".join(f"    {t} {n};\n" for t, n in params)
        return f"layout(std140, set = {b.set}, binding = {b.binding}) uniform {b.name} {{\n{members}}};\n"

    def declare_sampler(self, glsl_type: str, name: str, binding: int) -> str:
        return f"layout(set = 0, binding = {binding}) uniform {glsl_type} {name};\n"

    def declare_resolution(self) -> str:
        b = names.BAKE_BLOCK
        return f"layout(std140, set = {b.set}, binding = {b.binding}) uniform {b.name} {{\n    vec2 {names.RESOLUTION};\n}};"

    def declare_gbuffer(self, name: str, index: int) -> str:
        return f"layout(set = {names.GBUFFER_SET}, binding = {index}) uniform sampler2D {names.gbuffer(name)};"

    def uses_bindings(self) -> bool:
        return True


DIALECTS: dict[str, Dialect] = {d.name: d for d in (Dialect(), Glsl450(), Essl300())}
TARGETS = tuple(DIALECTS)


def generate(graph: Graph, target: str = "glsl330", standalone: bool = False) -> GlslProgram:
    """GLSL for every output of ``graph`` (already optimised and pruned)."""
    em = Emitter(graph, target)
    dialect = em.dialect
    if standalone and len(graph.outputs) > dialect.max_fragment_outputs:
        raise CompileError(Diagnostic(
            f"a standalone shader writes at most {dialect.max_fragment_outputs} outputs (the draw "
            f"buffers GPUs have); this file has {len(graph.outputs)}", None,
            hint="pick some with --output NAME, or embed the function form (without --standalone)"))
    functions = []
    outputs: dict[str, list[str]] = {}
    for name in graph.outputs:
        text, inputs = em.function(name)
        functions.append(text)
        outputs[name] = inputs
    src = Path(graph.source).name if graph.source else "<input>"
    src = "".join(c if c.isprintable() else "?" for c in src)  # a newline in a file name must not end the comment
    head = [f"// Generated by texgraph {__version__} from {src} for {target}; do not edit."]
    for name, inputs in outputs.items():
        args = ", ".join(f"{ALL_INPUTS[i][0].glsl} {em.input_name(i)}" for i in inputs)
        t = graph.output_type(name)
        head.append(f"// {t.glsl} {function_name(name)}({args})  // output '{name}': {t}")
    parts = []
    if standalone:
        parts.append(dialect.version)
        parts.extend(dialect.standalone_prelude())
    parts.append("\n".join(head))
    parts.extend(dialect.function_prelude([st for _, st, _ in em.samplers()]))
    uniforms = em.uniforms()
    if uniforms:
        parts.append(uniforms.rstrip("\n"))
    parts.extend(t.rstrip("\n") for t in em._helpers.values())
    parts.extend(f.rstrip("\n") for f in functions)
    if standalone:
        parts.append(_main(graph, dialect, outputs))
    return GlslProgram("\n\n".join(parts) + "\n", target, outputs, em.included_by)


# The derivative seeds of the bake (texgraph/inputs.py), declared only where a function takes them.
_BAKE_SEEDS = {
    "uv_dx": f"vec2 {names.input('uv_dx')} = vec2(1.0 / {names.RESOLUTION}.x, 0.0);",
    "uv_dy": f"vec2 {names.input('uv_dy')} = vec2(0.0, 1.0 / {names.RESOLUTION}.y);",
    "position_dx": f"vec3 {names.input('position_dx')} = vec3(1.0 / {names.RESOLUTION}.x, 0.0, 0.0);",
    "position_dy": f"vec3 {names.input('position_dy')} = vec3(0.0, 1.0 / {names.RESOLUTION}.y, 0.0);",
}


def _bake_surface(name: str) -> str:
    """The declaration of a surface input in the bake's main() (texgraph/inputs.py)."""
    if name in BAKE_ALIASES:
        return f"vec3 {names.input(name)} = {names.input('position')};"
    v = BAKE_CONSTANTS[name]
    return f"vec3 {names.input(name)} = vec3({', '.join(float_literal(x) for x in v)});"


gbuffer_sampler = names.gbuffer  # (the GL runner binds the mesh pass's textures by it)


def _main(graph: Graph, dialect: Dialect, outputs: dict[str, list[str]]) -> str:
    """A fragment shader main() baking every output over the unit square (as the interpreter does);
    renderer inputs (a scene's mesh pass) are read from one texture each at the pixel."""
    lines = []
    taken = {i for inputs in outputs.values() for i in inputs}
    lines.extend(dialect.declare_gbuffer(name, MESH_INPUTS.index(name)) for name in MESH_INPUTS if name in taken)
    lines.append(dialect.declare_resolution())
    for i, name in enumerate(outputs):
        lines.append(f"layout(location = {i}) out vec4 {names.fragment(name)};")
    res, uv, pos = names.RESOLUTION, names.input("uv"), names.input("position")
    lines.append("\nvoid main() {")
    lines.append(f"    vec2 {uv} = gl_FragCoord.xy / {res};")
    lines.append(f"    vec3 {pos} = vec3({uv}, 0.0);")
    lines.extend(f"    {line}" for seed, line in _BAKE_SEEDS.items() if seed in taken)
    lines.extend(f"    {_bake_surface(i)}" for i in (*BAKE_CONSTANTS, *BAKE_ALIASES) if i in taken)
    if "aspect" in taken:
        lines.append(f"    float {names.input('aspect')} = {res}.x / {res}.y;")
    for name in MESH_INPUTS:
        if name in taken:
            t = ALL_INPUTS[name][0]
            fetch = f"texelFetch({names.gbuffer(name)}, ivec2(gl_FragCoord.xy), 0)"
            lines.append(f"    {t.glsl} {names.input(name)} = {fetch}{'' if t.width == 4 else '.' + 'xyzw'[:t.width]};")
    for name, inputs in outputs.items():
        call = f"{function_name(name)}({', '.join(names.input(i) for i in inputs)})"
        w = graph.output_type(name).width
        value = {1: f"vec4({call}, 0.0, 0.0, 1.0)", 2: f"vec4({call}, 0.0, 1.0)", 3: f"vec4({call}, 1.0)",
                 4: call}[w]
        lines.append(f"    {names.fragment(name)} = {value};")
    lines.append("}")
    return "\n".join(lines)
