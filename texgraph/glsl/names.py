"""Every identifier generated GLSL declares, and the bindings of its resources: the one scheme the
emitter, its dialects, the manifest and the GL runner all read.

A name from a source file is mangled as ``tg_<kind>_<name>``: ``p`` params, ``in`` built-in
inputs, ``out`` the output functions, ``frag`` the standalone shader's fragment outputs, ``tex``
and ``texhw<k>`` sampler uniforms, ``gbuf`` renderer-input textures, ``udim`` the tile tables of
UDIM sets (constant arrays).  Source names start with a
letter and never contain ``__`` (the resolver's rule), so a mangled name never has GLSL's
reserved double underscore.  Kinds differ in their text up to the first underscore, so two
mangled names of different kinds never meet, and no helper is named after a kind
(:func:`check_helper_name`, applied as the library loads), so a mangled name never equals a
helper's ``tg_<helper>``.  Generated locals are ``t<N>``, without the prefix.
"""
from __future__ import annotations

from dataclasses import dataclass

PREFIX = "tg_"
KINDS = {"param": "p", "input": "in", "output": "out", "fragment": "frag", "texture": "tex",
         "hardware_texture": "texhw", "gbuffer": "gbuf", "udim_table": "udim"}
RESOLUTION = "tg_resolution"  # the standalone shader's viewport size uniform
RESERVED_HELPER_NAMES = {"resolution"}


def mangled(kind: str, name: str) -> str:
    """The GLSL identifier of source name ``name`` of ``kind`` (a key of :data:`KINDS`)."""
    return f"{PREFIX}{KINDS[kind]}_{name}"


def param(name: str) -> str:
    return mangled("param", name)


def input(name: str) -> str:
    return mangled("input", name)


def function(output: str) -> str:
    """The GLSL function that computes ``output``."""
    return mangled("output", output)


def fragment(output: str) -> str:
    """The standalone shader's fragment output of ``output``."""
    return mangled("fragment", output)


def texture(name: str) -> str:
    """The explicit path's sampler uniform of texture ``name``."""
    return mangled("texture", name)


def hardware_texture(name: str, state: int) -> str:
    """The sampler uniform through which texture ``name`` is read with its ``state``-th GL sampler
    state (``tg_texhw`` differs from ``tg_tex_`` before any name begins)."""
    return f"{PREFIX}{KINDS['hardware_texture']}{state}_{name}"


def udim_table(name: str) -> str:
    """The constant array holding the tile table of the UDIM set ``name``."""
    return mangled("udim_table", name)


def gbuffer(name: str) -> str:
    """The sampler uniform a standalone shader reads renderer input ``name`` from."""
    return mangled("gbuffer", name)


def check_helper_name(helper: str) -> None:
    """Refuse a GLSL helper name that a mangled source name could equal."""
    for kind in KINDS.values():
        if helper == kind or helper.startswith(kind + "_") or (kind == "texhw" and helper.startswith(kind)):
            raise ValueError(f"GLSL helper '{helper}' would share the '{PREFIX}{kind}' names of source names")
    if helper in RESERVED_HELPER_NAMES or "__" in helper:
        raise ValueError(f"GLSL helper '{helper}' is a reserved name")


@dataclass(frozen=True)
class Block:
    """A uniform block of the glsl450 target: its name, descriptor set and binding."""

    name: str
    set: int
    binding: int


# glsl450's descriptor layout: set 0 holds the params' block, the bake's block and then the
# samplers, in the emitter's order; set 1 the standalone shader's renderer-input textures.
PARAMS_BLOCK = Block("TgParams", 0, 0)
BAKE_BLOCK = Block("TgBake", 0, 1)
FIRST_SAMPLER_BINDING = 2
GBUFFER_SET = 1


def std140_layout(widths: list[int]) -> tuple[list[int], int]:
    """Byte offsets of 32-bit scalars and vectors of ``widths`` as consecutive members of a std140
    block, and where the last ends (what glslang reflects as the block's size): width 1 takes 4
    bytes aligned to 4, 2 takes 8 aligned to 8, 3 takes 12 aligned to 16, 4 takes 16 aligned to 16."""
    offsets, end = [], 0
    for w in widths:
        align = 4 if w == 1 else 8 if w == 2 else 16
        offset = -(-end // align) * align
        offsets.append(offset)
        end = offset + 4 * w
    return offsets, end
