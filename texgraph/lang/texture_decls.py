"""Texture declarations: ``texture name: kind = "file" settings...`` checked and its image loaded
(:mod:`texgraph.textures`), as the :class:`TextureInfo` that 'sample' and the scene read."""
from __future__ import annotations

from pathlib import Path

from .. import textures
from ..diagnostics import CompileError, Diagnostic, did_you_mean
from ..ir import TextureInfo, TextureRef
from ..ops.image import UDIM_NO_HARDWARE, UDIM_NO_WRAP, wrap_modes
from ..ops.registry import OpDef
from ..textures import udim
from . import ast
from .imports import display

# Settings of a texture declaration that are defaults of 'sample'.
TEXTURE_DEFAULTS = ("wrap", "filter", "mip")


def declare_texture(d: ast.Texture, sample: OpDef, diags: list[Diagnostic]) -> TextureInfo:
    """The texture ``d`` declares, its file loaded (a bad image is a diagnostic at the declaration;
    a warning about its pixels goes to ``diags``).  ``sample`` is the op whose settings a
    declaration may default."""
    colorspace, data, defaults = None, False, {}
    if udim.is_pattern(d.path):
        _refuse_udim_settings(d)
    for s in d.settings:
        if isinstance(s.value, tuple) and s.name in ("colorspace", "filter", "mip"):
            raise CompileError(Diagnostic(f"'{s.name}' of a texture is one value, not one per axis",
                                          s.value_span, hint="only 'wrap' takes one mode per axis"))
        if s.name in ("data", "raw") and s.value is None:
            data = True
        elif s.name == "hardware" and s.value is None:
            defaults["hardware"] = True  # sample's 'hardware' default: the GL sampler path
        elif s.name == "colorspace" and s.value is not None:
            colorspace = s.value
        elif s.name == "wrap" and isinstance(s.value, tuple):
            defaults["wrap"] = wrap_modes(list(zip(s.value, s.item_spans)), s.value_span, d.kind,
                                          "'wrap' of a texture")
        elif s.name in TEXTURE_DEFAULTS and isinstance(s.value, str):
            choices = next(p for p in sample.params if p.name == s.name).choices
            if s.value not in choices:
                raise CompileError(Diagnostic(f"'{s.name}' of a texture is one of {', '.join(choices)}; "
                                              f"got {s.value}", s.span, hint=did_you_mean(s.value, choices)))
            defaults[s.name] = s.value
        else:
            known = ["colorspace", "data", "raw", "hardware", *TEXTURE_DEFAULTS]
            raise CompileError(Diagnostic(f"unknown texture setting '{s.name}'", s.span,
                                          hint=did_you_mean(s.name, known) or
                                          "settings are colorspace: \"...\", data (or raw), "
                                          "wrap: ..., filter: ..., mip: ..., hardware"))
    if colorspace is not None and data:
        raise CompileError(Diagnostic("a data texture has no colour space", d.name_span,
                                      hint="give 'colorspace' or 'data', not both"))
    path = Path(d.span.file).resolve().parent / d.path
    try:
        tex = textures.load(display(path), d.kind, colorspace=colorspace, data=data)
    except textures.TextureError as e:
        raise e.at(d.span) from None
    if tex.nonfinite:
        diags.append(_nonfinite_warning(d, tex.nonfinite))
    return TextureInfo(d.name, TextureRef(d.name, str(path.resolve()), tex), d.path,
                       tuple(sorted(defaults.items())), d.span)


def _refuse_udim_settings(d: ast.Texture) -> None:
    """A diagnostic at a setting a UDIM set cannot have: a wrap mode (each tile clamps at its
    edges) or the hardware path."""
    for s in d.settings:
        if s.name == "wrap":
            raise CompileError(Diagnostic(f"'wrap' of a texture: {UDIM_NO_WRAP}", s.span,
                                          hint="drop the wrap setting"))
        if s.name == "hardware":
            raise CompileError(Diagnostic(UDIM_NO_HARDWARE, s.span, hint="drop the hardware flag"))


def _nonfinite_warning(d: ast.Texture, count: int) -> Diagnostic:
    """The warning that the loader replaced ``count`` NaN or infinite channel values of ``d``'s file:
    not a failure (every texel is finite after it), but the image is not what it says."""
    values = "value" if count == 1 else "values"
    return Diagnostic(f"texture file '{d.path}' has {count} NaN or infinite channel {values}; NaN reads as 0 "
                      f"and ±Inf as ± the largest finite value of the file's pixel type", d.path_span or d.span,
                      severity="warning", hint="docs/textures.md, 'NaN and Inf'; fix the image to silence this")
