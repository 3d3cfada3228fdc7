"""Colour conversion, all of it through OpenColorIO.

The config is OpenColorIO's built-in CG config unless ``$OCIO`` (or :func:`use_config`) names a
studio config.  Graphs compute in a scene-linear working space, ``Linear Rec.709 (sRGB)`` by default;
hex colour literals (``#ece8e0``, as artists pick them) are sRGB-encoded and decoded into it, and
colour outputs written to 8/16-bit files are encoded to sRGB.
"""
from __future__ import annotations

import os
from functools import lru_cache

import numpy as np
import PyOpenColorIO as ocio

BUILTIN_CONFIG = "cg-config-latest"
WORKING_SPACE = "Linear Rec.709 (sRGB)"
SRGB_ENCODED = "sRGB Encoded Rec.709 (sRGB)"

_config_path: str | None = None


def use_config(path: str | None) -> None:
    """Use the OCIO config at ``path`` (None: ``$OCIO``, else the built-in config)."""
    global _config_path
    _config_path = path
    config.cache_clear()
    _processor.cache_clear()
    _view_processor.cache_clear()


@lru_cache(maxsize=1)
def config() -> ocio.Config:
    path = _config_path or os.environ.get("OCIO")
    if path:
        return ocio.Config.CreateFromFile(path)
    return ocio.Config.CreateFromBuiltinConfig(BUILTIN_CONFIG)


def config_name() -> str:
    return _config_path or os.environ.get("OCIO") or f"ocio://{BUILTIN_CONFIG}"


@lru_cache(maxsize=32)
def _processor(src: str, dst: str):
    # Lossless: the default optimisation approximates the sRGB curve (#ffffff decodes to 1.00002).
    return config().getProcessor(src, dst).getOptimizedCPUProcessor(ocio.OPTIMIZATION_LOSSLESS)


def convert(rgb: np.ndarray, src: str, dst: str) -> np.ndarray:
    """Convert an ``(..., 3)`` array of RGB values from colour space ``src`` to ``dst``."""
    if src == dst:
        return np.asarray(rgb)
    a = np.ascontiguousarray(rgb, dtype=np.float32).reshape(-1, 3).copy()
    _processor(src, dst).applyRGB(a)
    return a.reshape(np.shape(rgb))


def decode_hex(text: str) -> tuple[float, ...]:
    """``#rgb``, ``#rgba``, ``#rrggbb`` or ``#rrggbbaa`` (sRGB-encoded) to working-space values.
    Alpha is linear and passes through."""
    digits = text.lstrip("#")
    if len(digits) in (3, 4):
        digits = "".join(c * 2 for c in digits)
    if len(digits) not in (6, 8):
        raise ValueError(f"malformed colour '{text}'")
    values = [int(digits[i:i + 2], 16) / 255.0 for i in range(0, len(digits), 2)]
    rgb = convert(np.array(values[:3]), SRGB_ENCODED, WORKING_SPACE)
    return tuple(float(x) for x in rgb) + tuple(values[3:])


def encode_srgb(rgb: np.ndarray) -> np.ndarray:
    """Working-space RGB to sRGB-encoded values, for display-referred 8/16-bit files."""
    return convert(rgb, WORKING_SPACE, SRGB_ENCODED)


DISPLAY = "sRGB - Display"


def default_view(display: str = DISPLAY) -> str:
    """The config's default view of ``display`` (the built-in config: ACES 2.0 SDR)."""
    return config().getDefaultView(display)


@lru_cache(maxsize=8)
def _view_processor(display: str, view: str):
    t = ocio.DisplayViewTransform(src=WORKING_SPACE, display=display, view=view)
    return config().getProcessor(t).getOptimizedCPUProcessor(ocio.OPTIMIZATION_LOSSLESS)


def check_view(display: str, view: str) -> str | None:
    """Why ``display``/``view`` cannot be used with the current config, or None."""
    displays = list(config().getDisplays())
    if display not in displays:
        return f"unknown display '{display}'; the config has: {', '.join(displays)}"
    views = list(config().getViews(display))
    if view not in views:
        return f"unknown view '{view}' of '{display}'; it has: {', '.join(views)}"
    return None


def display_view(rgb: np.ndarray, display: str = DISPLAY, view: str | None = None) -> np.ndarray:
    """Scene-linear working-space RGB through the config's view transform to display-referred
    values (for 8/16-bit files of a rendered scene)."""
    a = np.ascontiguousarray(rgb, dtype=np.float32).reshape(-1, 3).copy()
    _view_processor(display, view or default_view(display)).applyRGB(a)
    return a.reshape(np.shape(rgb))
