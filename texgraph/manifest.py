"""The interface manifest of generated GLSL (``texgraph compile --reflect out.json``).

It tells an engine what to bind: the uniforms (texgraph and GLSL names and types, defaults, ranges;
for glsl450 their set, binding and std140 offset in the ``TgParams`` block), the samplers, each
output's function and the built-in inputs it takes, and the inputs the whole program needs.  Only
what the emitted code reads is listed (the program is generated from the pruned graph).

std140 rules used for ``TgParams`` (members in declaration order): float, int and bool take 4
bytes aligned to 4; vec2 8 aligned to 8; vec3 12 aligned to 16; vec4 16 aligned to 16.  The block's
``size`` is the end of its last member (what glslang reflects).

The manifest is a **host contract** (docs/embedding.md; the JSON Schema is
``texgraph/schema/manifest-v1.json``, :data:`SCHEMA`): besides names and bindings it says, per
sampler, how its texture must be stored and bound so that the shader reads the right texels (the
``texture`` object: GL target, texel format, channel meaning, colour space of the stored values,
row order, alpha convention, every level and its size, and the sampler state), and per target
what must precede the GLSL (``glsl.prelude``).  Paths in it (``source``, a sampler's ``file``, a
bundle's level files) are relative to the folder the manifest is written to, when that is given.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from . import __version__
from .backends.glsl import DIALECTS, Emitter, GlslProgram, SamplerSlot, function_name
from .glsl import names
from .inputs import ALL_INPUTS, MESH_INPUTS
from .io import color
from .ir import Graph
from .passes import effects
from .textures.images import is_data
from .textures import udim
from .textures.sampling import Sampler
from .types import Type

MANIFEST_VERSION = 1
SCHEMA = "texgraph/schema/manifest-v1.json"  # the JSON Schema of this version, in the package
SCHEMA_ID = "https://texgraph.dev/schema/manifest-v1.json"

# Every texture is stored as float32 RGBA (missing channels 0, alpha 1): what the GL runner uploads.
TEXEL_FORMAT = {"internal_format": "RGBA32F", "format": "RGBA", "type": "FLOAT"}
GL_TARGET = {"1d": "TEXTURE_2D", "2d": "TEXTURE_2D", "3d": "TEXTURE_3D", "2darray": "TEXTURE_2D_ARRAY",
             "cube": "TEXTURE_2D_ARRAY", "udim": "TEXTURE_2D_ARRAY"}  # the explicit path's; a hardware cube map is TEXTURE_CUBE_MAP
_GL_WRAP = {"repeat": "REPEAT", "mirror": "MIRRORED_REPEAT", "clamp": "CLAMP_TO_EDGE", "border": "CLAMP_TO_BORDER"}
_GL_MIN = {("nearest", "none"): "NEAREST", ("bilinear", "none"): "LINEAR",
           ("nearest", "nearest"): "NEAREST_MIPMAP_NEAREST", ("bilinear", "nearest"): "LINEAR_MIPMAP_NEAREST",
           ("nearest", "linear"): "NEAREST_MIPMAP_LINEAR", ("bilinear", "linear"): "LINEAR_MIPMAP_LINEAR"}
# The first stored row of each level (of each layer, slice or face) is t = 0, GL's first row: rows
# upload in the order stored.  For 1d, 2d, 3d and 2darray textures that is the bottom row of the
# picture (v up); for a cube face, the top row of the face's file (GL's cube-face convention).
ROW_ORDER = "t0_first"
ALPHA = "straight"


def _block(b: names.Block) -> dict[str, Any]:
    return {"name": b.name, "set": b.set, "binding": b.binding}


def std140_layout(types: list[Type]) -> tuple[list[int], int]:
    """Byte offsets of ``types`` as consecutive members of a std140 block, and where the last ends."""
    return names.std140_layout([t.width for t in types])


def _json_value(values: tuple, t: Type) -> Any:
    values = [bool(v) if t.base == "b" else int(v) if t.base == "i" else float(v) for v in values]
    return values[0] if t.width == 1 else values


def _relative(path: str, base: str | Path | None) -> str:
    """``path`` relative to the folder ``base`` (forward slashes), or as it is without a base."""
    if base is None:
        return path
    return Path(os.path.relpath(os.path.abspath(path), os.path.abspath(base))).as_posix()


def _channels(source: int, data: bool) -> dict[str, Any]:
    """What each stored channel means, for a texture whose file has ``source`` channels."""
    what = "data" if data else "colour"
    meaning = {1: ["the image's single channel (grey, or a data value)", "0", "0", "1"],
               2: [f"the image's first channel ({what})", f"the image's second channel ({what})", "0", "1"],
               3: [f"red ({what})", f"green ({what})", f"blue ({what})", "1"],
               4: [f"red ({what})", f"green ({what})", f"blue ({what})", "alpha (straight)"]}[source]
    return {"source_channels": source, "meaning": dict(zip("RGBA", meaning)),
            "fill": {c: float(v) for c, v in zip("RGBA", meaning) if v in ("0", "1")}}


def _requires(hw: Sampler, kind: str) -> list[str]:
    """What a host's GL must have for a hardware sampler state (none for the explicit path)."""
    need = []
    if hw.filter != "nearest" or hw.mip == "linear":
        need.append("OES_texture_float_linear (ES/WebGL: linear filtering of float32 textures)")
    if hw.anisotropy > 1:
        need.append("EXT_texture_filter_anisotropic (or GL 4.6)")
    if kind != "cube" and "border" in (hw.wrap if isinstance(hw.wrap, tuple) else (hw.wrap,)):
        need.append("CLAMP_TO_BORDER (desktop GL, or ES 3.2)")
    return need


def sampler_state(slot: SamplerSlot, kind: str, level_count: int) -> dict[str, Any]:
    """The GL sampler state a host sets on the texture (or a sampler object) bound to ``slot``."""
    state: dict[str, Any] = {"base_level": 0, "max_level": level_count - 1, "generate_mipmaps": False}
    hw = slot.hardware
    if hw is None:  # texelFetch taps: the texture must be complete, nothing else matters
        state.update(min_filter="NEAREST_MIPMAP_NEAREST", mag_filter="NEAREST", max_anisotropy=1.0)
        wraps = ["CLAMP_TO_EDGE"] * (3 if kind == "3d" else 2)
    else:
        state.update(min_filter=_GL_MIN[(hw.filter, hw.mip)],
                     mag_filter="NEAREST" if hw.filter == "nearest" else "LINEAR",
                     max_anisotropy=float(hw.anisotropy))
        wraps = [] if kind == "cube" else \
            [_GL_WRAP[w] for w in (hw.wraps(1) + ("clamp",) if kind == "1d" else hw.wraps(3 if kind == "3d" else 2))]
        if "CLAMP_TO_BORDER" in wraps:
            state["border_color"] = [float(c) for c in hw.border]
        if kind == "cube":
            state["cube_map_seamless"] = True
    state.update({f"wrap_{axis}": w for axis, w in zip("str", wraps)})
    return state


def stored_interop_id(tex: Any) -> str:
    """The interop id of the colour space a texture's stored texels are in: raw data, or the
    linear working space every colour image is converted into as it loads."""
    return "data" if is_data(tex.colorspace) else "lin_rec709_scene"


def texture_contract(graph: Graph, slot: SamplerSlot, mipmapped: bool,
                     files: list[str] | None = None) -> dict[str, Any]:
    """How ``slot``'s texture must be stored and bound (docs/embedding.md): levels 0 to the last
    one a lookup reads (every level when some lookup mip-maps, else level 0), their sizes, the
    texel format, what the channels mean, the colour space of the stored values, row order, alpha,
    and the sampler state; ``files`` are a bundle's level files, one per level."""
    tex = graph.textures[slot.texture].texture
    count = tex.level_count if mipmapped else 1
    data = stored_interop_id(tex) == "data"
    hardware_cube = slot.hardware is not None and tex.kind == "cube"
    levels = []
    for level in range(count):
        size = list(tex.size(level)) + [1]  # a 1d texture is a 2d one, one texel high
        entry: dict[str, Any] = {"level": level, "size": size[:2]}
        if tex.kind == "3d":
            entry["depth"] = size[2]
        if files is not None:
            entry["file"] = files[level]
        levels.append(entry)
    contract: dict[str, Any] = {
        "target": "TEXTURE_CUBE_MAP" if hardware_cube else GL_TARGET[tex.kind], **TEXEL_FORMAT,
        "channels": _channels(tex.channels, data),
        "colorspace": "data" if data else color.WORKING_SPACE,
        "interop_id": "data" if data else "lin_rec709_scene",
        "alpha": ALPHA, "row_order": ROW_ORDER,
        "layers": 6 if tex.kind == "cube" else tex.layers,
        "levels": levels,
        "sampler_state": sampler_state(slot, tex.kind, count),
        "requires": _requires(slot.hardware, tex.kind) if slot.hardware is not None else [],
    }
    if tex.kind == "cube":
        contract["faces"] = ["+X", "-X", "+Y", "-Y", "+Z", "-Z"]  # layer (or cube face) f is GL's POSITIVE_X + f
    if tex.kind == "udim":
        contract["tiles"] = list(tex.tiles)  # layer k holds tile tiles[k]; the shader's table finds it
    return contract


def udim_entry(info: Any, base: str | Path | None) -> dict[str, Any]:
    """A UDIM set's tiles as the manifest lists them: each layer's tile number and source file
    (relative to ``base`` when given, else as declared), and the GLSL constant holding the tile
    table (generated into the shader: a host binds only the 2D array)."""
    tiles = info.texture.tiles
    files = [_relative(str(udim.tile_path(info.ref.path, t)), base) if base is not None
             else udim.tile_path(info.file, t).as_posix() for t in tiles]
    return {"tiles": list(tiles), "files": files, "table": names.udim_table(info.name)}


def prelude(target: str) -> list[str]:
    """The lines a shader must begin with before the function-form GLSL of ``target`` (a
    standalone shader begins with them itself)."""
    dialect = DIALECTS[target]
    return [dialect.version, *(line for block in dialect.standalone_prelude() for line in block.split("\n"))]


def build(graph: Graph, program: GlslProgram, standalone: bool = False, *, base: str | Path | None = None,
          files: dict[str, Any] | None = None) -> dict[str, Any]:
    """The manifest of ``program``, generated from ``graph`` (both for the same outputs).

    ``base``: the folder the manifest is written to; ``source`` and each sampler's ``file`` are
    then relative to it (else: the source's base name, the file as declared).  ``files``: a
    bundle's files, ``{"glsl": {...}, "textures": {name: [level files]}}``, paths relative to the
    manifest."""
    target = program.target
    bindings = DIALECTS[target].uses_bindings()
    emitter = Emitter(graph, target)
    params = [graph.params[p] for p in graph.used_params()]
    uniforms = []
    for p in params:
        u = {"name": p.name, "glsl_name": emitter.param_name(p.name), "type": p.type.name,
             "glsl_type": p.type.glsl, "default": _json_value(p.default, p.type),
             "range": list(p.range) if p.range else None}
        if p.type.is_color:
            u["colorspace"] = color.WORKING_SPACE  # a colour's components are linear working-space values
        uniforms.append(u)
    if graph.source and base is not None and Path(graph.source).exists():
        source = _relative(str(graph.source), base)
    else:
        source = Path(graph.source).name if graph.source else "<input>"
    manifest: dict[str, Any] = {"manifest_version": MANIFEST_VERSION, "$schema": SCHEMA_ID,
                                "texgraph": __version__, "target": target, "source": source,
                                "glsl": {"form": "standalone" if standalone else "function",
                                         "version": DIALECTS[target].version,
                                         "prelude": prelude(target)}}
    if files is not None and "glsl" in files:
        manifest["glsl"]["files"] = files["glsl"]
    if bindings and params:
        offsets, size = std140_layout([p.type for p in params])
        for u, off in zip(uniforms, offsets):
            u.update(set=names.PARAMS_BLOCK.set, binding=names.PARAMS_BLOCK.binding, offset=off)
        manifest["uniform_block"] = {**_block(names.PARAMS_BLOCK), "layout": "std140", "size": size}
    manifest["uniforms"] = uniforms
    samplers = []
    mipmapped = effects.textures_with_mips(graph)
    level_files = (files or {}).get("textures", {})
    for slot in emitter.slots():
        info = graph.textures[slot.texture]
        tex = info.texture
        sampler = {"name": slot.texture, "glsl_name": slot.glsl_name, "glsl_type": slot.glsl_type,
                   "kind": tex.kind, "file": _relative(info.ref.path, base) if base is not None else info.file,
                   "colorspace": tex.colorspace,
                   "size": list(tex.size(0)), "levels": tex.level_count, "channels": tex.channels,
                   "texture": texture_contract(graph, slot, slot.texture in mipmapped,
                                               level_files.get(slot.texture))}
        if tex.kind in ("2darray", "udim"):
            sampler["layers"] = tex.layers
        if tex.kind == "udim":
            sampler["udim"] = udim_entry(info, base)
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
                                  "glsl_type": "vec4"} for i, name in enumerate(program.outputs)],
            # How the complete shader bakes: what a host draws and reads back.
            "draw": {"vertex": "a triangle (or quad) covering the viewport; the shader reads no vertex inputs",
                     "uv": f"gl_FragCoord.xy / {names.RESOLUTION}: pixel (i, j), j counted from the "
                           "framebuffer's first (bottom) row, has uv ((i + 0.5)/W, (j + 0.5)/H)",
                     "framebuffer": {"internal_format": "RGBA32F",
                                     "note": "a float target keeps values outside [0, 1]; an output of "
                                             "fewer than 4 components is written as (v, 0, 0, 1), "
                                             "(x, y, 0, 1) or (r, g, b, 1)"},
                     "renderer_inputs": [{"input": i, "glsl_name": names.gbuffer(i)}
                                         for i in MESH_INPUTS if i in needed]}}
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
