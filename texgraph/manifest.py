"""The interface manifest of generated GLSL (``texgraph compile --reflect out.json``).

It tells an engine what to bind: the uniforms (texgraph and GLSL names and types, defaults, ranges;
for glsl450 their set, binding and std140 offset in the ``TgParams`` block), the samplers, each
output's function and the built-in inputs it takes, and the inputs the whole program needs.  Only
what the emitted code reads is listed (the program is generated from the pruned graph).

std140 rules used for ``TgParams`` (members in declaration order): float, int and bool take 4
bytes aligned to 4; vec2 8 aligned to 8; vec3 12 aligned to 16; vec4 16 aligned to 16.  The block's
``size`` is the end of its last member (what glslang reflects).
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from . import __version__
from .backends.glsl import DIALECTS, Emitter, GlslProgram, function_name
from .glsl import names
from .inputs import ALL_INPUTS
from .ir import Graph
from .types import Type


def _block(b: names.Block) -> dict[str, Any]:
    return {"name": b.name, "set": b.set, "binding": b.binding}


def std140_layout(types: list[Type]) -> tuple[list[int], int]:
    """Byte offsets of ``types`` as consecutive members of a std140 block, and where the last ends."""
    return names.std140_layout([t.width for t in types])


def _json_value(values: tuple, t: Type) -> Any:
    values = [bool(v) if t.base == "b" else int(v) if t.base == "i" else float(v) for v in values]
    return values[0] if t.width == 1 else values


def build(graph: Graph, program: GlslProgram, standalone: bool = False) -> dict[str, Any]:
    """The manifest of ``program``, generated from ``graph`` (both for the same outputs)."""
    target = program.target
    bindings = DIALECTS[target].uses_bindings()
    emitter = Emitter(graph, target)
    params = [graph.params[p] for p in graph.used_params()]
    uniforms = []
    for p in params:
        u = {"name": p.name, "glsl_name": emitter.param_name(p.name), "type": p.type.name,
             "glsl_type": p.type.glsl, "default": _json_value(p.default, p.type),
             "range": list(p.range) if p.range else None}
        uniforms.append(u)
    manifest: dict[str, Any] = {"texgraph": __version__, "target": target,
                                "source": Path(graph.source).name if graph.source else "<input>"}
    if bindings and params:
        offsets, size = std140_layout([p.type for p in params])
        for u, off in zip(uniforms, offsets):
            u.update(set=names.PARAMS_BLOCK.set, binding=names.PARAMS_BLOCK.binding, offset=off)
        manifest["uniform_block"] = {**_block(names.PARAMS_BLOCK), "layout": "std140", "size": size}
    manifest["uniforms"] = uniforms
    samplers = []
    for slot in emitter.slots():
        info = graph.textures[slot.texture]
        tex = info.texture
        sampler = {"name": slot.texture, "glsl_name": slot.glsl_name, "glsl_type": slot.glsl_type,
                   "kind": tex.kind, "file": info.file, "colorspace": tex.colorspace,
                   "size": list(tex.size(0)), "levels": tex.level_count, "channels": tex.channels}
        if tex.kind == "2darray":
            sampler["layers"] = tex.layers
        if slot.hardware is not None:  # the GL sampler state to bind with it (docs/textures.md)
            hw = slot.hardware
            sampler["hardware"] = {"filter": hw.filter, "mip": hw.mip, "wrap": list(hw.wrap),
                                   "anisotropy": hw.anisotropy, "border": list(hw.border)}
        if bindings:
            sampler.update(set=0, binding=slot.binding)
        samplers.append(sampler)
    manifest["samplers"] = samplers
    manifest["outputs"] = [
        {"name": name, "type": graph.output_type(name).name, "glsl_type": graph.output_type(name).glsl,
         "function": function_name(name), "inputs": inputs}
        for name, inputs in program.outputs.items()]
    needed = {i for inputs in program.outputs.values() for i in inputs}
    manifest["inputs"] = [{"name": i, "type": t.name, "glsl_type": t.glsl, "description": doc}
                          for i, (t, doc) in ALL_INPUTS.items() if i in needed]
    if program.helpers:
        manifest["helpers"] = {h: list(users) for h, users in program.helpers.items()}
    if standalone:
        resolution = {"glsl_name": names.RESOLUTION, "glsl_type": "vec2"}
        if bindings:
            b = names.BAKE_BLOCK
            resolution.update(set=b.set, binding=b.binding, block=b.name, offset=0)
        manifest["standalone"] = {
            "resolution": resolution,
            "fragment_outputs": [{"output": name, "glsl_name": names.fragment(name), "location": i,
                                  "glsl_type": "vec4"} for i, name in enumerate(program.outputs)]}
    return manifest


def dumps(manifest: dict[str, Any]) -> str:
    """The manifest as JSON text (stable key order and formatting: same input, same bytes).
    Characters that do not print (from file names: C1 controls, bidi overrides) are written as
    JSON's ``\\uXXXX`` escapes, which read back as the same strings; json.dumps itself escapes
    those below U+0020, and writes only printable characters and line breaks outside strings."""
    text = json.dumps(manifest, indent=2, ensure_ascii=False) + "\n"
    if text.replace("\n", "").isprintable():
        return text
    return "".join(c if c.isprintable() or c == "\n" else _json_escape(c) for c in text)


def _json_escape(c: str) -> str:
    """``c`` as JSON escapes (a surrogate pair above U+FFFF)."""
    n = ord(c)
    if n < 0x10000:
        return f"\\u{n:04x}"
    n -= 0x10000
    return f"\\u{0xD800 + (n >> 10):04x}\\u{0xDC00 + (n & 0x3FF):04x}"
