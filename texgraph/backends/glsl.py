"""The GLSL backend: one function per output, the uniforms and helpers they reach, and a manifest.

Targets: ``glsl330`` (desktop GL 3.3), ``glsl450`` (Vulkan GLSL: a std140 uniform block with set and
binding) and ``essl300`` (WebGL 2 / GLES 3.0).  Every source identifier is mangled into a reserved
prefix (``tg_p_`` params, ``tg_in_`` inputs, ``tg_out_`` output functions, ``tg_`` helpers; locals
are ``t<N>``), so no name can collide with GLSL or inject code.  Output is deterministic.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__, glsl as helpers_lib
from ..inputs import ALL_INPUTS, BAKE_ALIASES, BAKE_CONSTANTS, MESH_INPUTS
from ..ir import Graph, Node, TextureRef
from ..ops.image import hardware_sampler
from ..ops.registry import get
from ..textures import glsl as texglsl
from ..textures.sampling import Sampler
from ..types import BY_NAME, Type

TARGETS = ("glsl330", "glsl450", "essl300")
SAMPLER_BINDING = 2  # glsl450: the first sampler's binding in set 0 (0 is TgParams, 1 TgBake)
_VERSION = {"glsl330": "#version 330 core", "glsl450": "#version 450", "essl300": "#version 300 es"}


def function_name(output: str) -> str:
    """The GLSL function that computes ``output``."""
    return f"tg_out_{output}"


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
        return f"tg_in_{name}"

    def param_name(self, name: str) -> str:
        return f"tg_p_{name}"

    def texture_name(self, name: str) -> str:
        """The sampler uniform of texture ``name``."""
        return f"tg_tex_{name}"

    def hardware_texture_name(self, name: str, sampler: Sampler) -> str:
        """The sampler uniform through which texture ``name`` is read with the GL sampler state
        ``sampler``: one per distinct state of a texture, numbered in the order the graph's nodes
        first use them (``tg_texhw`` cannot be the start of an explicit ``tg_tex_`` name)."""
        return f"tg_texhw{self._hardware_states(name).index(sampler)}_{name}"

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
                                       SAMPLER_BINDING + len(out), None))
            for hw in self._hardware_states(t):
                out.append(SamplerSlot(t, self.hardware_texture_name(t, hw), texglsl.HARDWARE_SAMPLER_TYPE[kind],
                                       SAMPLER_BINDING + len(out), hw))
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
        for spec in opdef.helpers:
            name, _, src = spec.partition("@")
            if src:
                idx = [p.name for p in opdef.value_params].index(src)
                t = self.arg_type(node, idx)
            else:
                t = node.type
            self.helper(name, t, user=node.op)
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
        live = g.reachable([root])
        body = _FunctionBody()
        inputs = [i for i in ALL_INPUTS if any(n.op == "input" and n.attr("name") == i
                                               for n in g.nodes if n.id in live)]
        for n in g.nodes:
            if n.id not in live:
                continue
            e = self._expr(n, [body.exprs[a] for a in n.args])
            if n.op in ("const", "input", "param"):
                body.exprs[n.id] = e
            else:
                body.lines.append(f"    {n.type.glsl} t{n.id} = {e};")
                body.exprs[n.id] = f"t{n.id}"
        params = ", ".join(f"{ALL_INPUTS[i][0].glsl} {self.input_name(i)}" for i in inputs)
        rtype = g.nodes[root].type.glsl
        text = f"{rtype} {function_name(output)}({params}) {{\n" + "\n".join(body.lines) + \
            f"\n    return {body.exprs[root]};\n}}\n"
        return text, inputs

    def uniforms(self) -> str:
        used = self.graph.used_params()
        ps = [self.graph.params[p] for p in used]
        if self.target == "glsl450":
            members = "".join(f"    {p.type.glsl} {self.param_name(p.name)};\n" for p in ps)
            block = f"layout(std140, set = 0, binding = 0) uniform TgParams {{\n{members}}};\n" if ps else ""
            return block + "".join(f"layout(set = 0, binding = {s.binding}) uniform {s.glsl_type} {s.glsl_name};\n"
                                   for s in self.slots())
        return "".join(f"uniform {p.type.glsl} {self.param_name(p.name)};\n" for p in ps) + \
            "".join(f"uniform {s.glsl_type} {s.glsl_name};\n" for s in self.slots())


@dataclass
class GlslProgram:
    """Generated code and what an engine needs to bind it."""

    code: str
    target: str
    outputs: dict[str, list[str]]  # output -> inputs its function takes
    helpers: dict[str, list[str]]  # helper -> ops that need it


def generate(graph: Graph, target: str = "glsl330", standalone: bool = False) -> GlslProgram:
    """GLSL for every output of ``graph`` (already optimised and pruned)."""
    em = Emitter(graph, target)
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
        parts.append(_VERSION[target])
        if target == "essl300":
            parts.append("precision highp float;\nprecision highp int;")
    parts.append("\n".join(head))
    if target == "essl300" and any(st != "sampler2D" for _, st, _ in em.samplers()):
        parts.append(texglsl.ESSL_PRECISION)  # ESSL gives 3D and array samplers no default precision
    uniforms = em.uniforms()
    if uniforms:
        parts.append(uniforms.rstrip("\n"))
    parts.extend(t.rstrip("\n") for t in em._helpers.values())
    parts.extend(f.rstrip("\n") for f in functions)
    if standalone:
        parts.append(_main(graph, target, outputs))
    return GlslProgram("\n\n".join(parts) + "\n", target, outputs, em.included_by)


# The derivative seeds of the bake (texgraph/inputs.py), declared only where a function takes them.
_BAKE_SEEDS = {
    "uv_dx": "vec2 tg_uv_dx = vec2(1.0 / tg_resolution.x, 0.0);",
    "uv_dy": "vec2 tg_uv_dy = vec2(0.0, 1.0 / tg_resolution.y);",
    "position_dx": "vec3 tg_position_dx = vec3(1.0 / tg_resolution.x, 0.0, 0.0);",
    "position_dy": "vec3 tg_position_dy = vec3(0.0, 1.0 / tg_resolution.y, 0.0);",
}


def _bake_surface(name: str) -> str:
    """The declaration of a surface input in the bake's main() (texgraph/inputs.py)."""
    if name in BAKE_ALIASES:
        return f"vec3 tg_{name} = tg_position;"
    v = BAKE_CONSTANTS[name]
    return f"vec3 tg_{name} = vec3({', '.join(float_literal(x) for x in v)});"


def gbuffer_sampler(name: str) -> str:
    """The sampler uniform a standalone shader reads renderer input ``name`` from (RGBA32F, one
    texel per pixel: the scene's mesh pass)."""
    return f"tg_gbuf_{name}"


def _main(graph: Graph, target: str, outputs: dict[str, list[str]]) -> str:
    """A fragment shader main() baking every output over the unit square (as the interpreter does);
    renderer inputs (a scene's mesh pass) are read from one texture each at the pixel."""
    lines = []
    taken = {i for inputs in outputs.values() for i in inputs}
    for name in MESH_INPUTS:
        if name in taken:
            lines.append(f"uniform sampler2D {gbuffer_sampler(name)};" if target != "glsl450" else
                         f"layout(set = 1, binding = {MESH_INPUTS.index(name)}) uniform sampler2D "
                         f"{gbuffer_sampler(name)};")
    if target == "glsl450":
        lines.append("layout(std140, set = 0, binding = 1) uniform TgBake {\n    vec2 tg_resolution;\n};")
    else:
        lines.append("uniform vec2 tg_resolution;")
    for i, name in enumerate(outputs):
        lines.append(f"layout(location = {i}) out vec4 tg_frag_{name};")
    lines.append("\nvoid main() {")
    lines.append("    vec2 tg_uv = gl_FragCoord.xy / tg_resolution;")
    lines.append("    vec3 tg_position = vec3(tg_uv, 0.0);")
    lines.extend(f"    {line}" for seed, line in _BAKE_SEEDS.items() if seed in taken)
    lines.extend(f"    {_bake_surface(i)}" for i in (*BAKE_CONSTANTS, *BAKE_ALIASES) if i in taken)
    if "aspect" in taken:
        lines.append("    float tg_aspect = tg_resolution.x / tg_resolution.y;")
    for name in MESH_INPUTS:
        if name in taken:
            t = ALL_INPUTS[name][0]
            fetch = f"texelFetch({gbuffer_sampler(name)}, ivec2(gl_FragCoord.xy), 0)"
            lines.append(f"    {t.glsl} tg_{name} = {fetch}{'' if t.width == 4 else '.' + 'xyzw'[:t.width]};")
    for name, inputs in outputs.items():
        call = f"{function_name(name)}({', '.join('tg_' + i for i in inputs)})"
        w = graph.output_type(name).width
        value = {1: f"vec4({call}, 0.0, 0.0, 1.0)", 2: f"vec4({call}, 0.0, 1.0)", 3: f"vec4({call}, 1.0)",
                 4: call}[w]
        lines.append(f"    tg_frag_{name} = {value};")
    lines.append("}")
    return "\n".join(lines)
