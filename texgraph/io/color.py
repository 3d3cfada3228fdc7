"""Colour conversion, all of it through OpenColorIO.

The config is OpenColorIO's built-in CG config unless ``$OCIO`` (or :func:`use_config`) names a
studio config.  Graphs compute in a scene-linear working space, ``Linear Rec.709 (sRGB)`` by default;
hex colour literals (``#ece8e0``, as artists pick them) are sRGB-encoded and decoded into it, and
colour outputs written to 8/16-bit files are encoded to sRGB.

OpenColorIO is imported by the functions that use it, not when this module is imported: compiling
and checking a graph (``texgraph check``, ``compile``) must start fast, and a hex colour of the
built-in config is decoded through :data:`_SRGB_DECODE`, a table of OpenColorIO's own results for
the 256 8-bit codes (``tests/test_startup.py`` holds it equal to OpenColorIO's conversion), so they
never load it.  Any other config (``$OCIO``, :func:`use_config`) decodes through OpenColorIO.
"""
from __future__ import annotations

import os
from functools import lru_cache
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import PyOpenColorIO as ocio

BUILTIN_CONFIG = "cg-config-latest"
WORKING_SPACE = "Linear Rec.709 (sRGB)"
SRGB_ENCODED = "sRGB Encoded Rec.709 (sRGB)"

_config_path: str | None = None

# OpenColorIO's SRGB_ENCODED -> WORKING_SPACE conversion of the built-in config (a per-channel
# curve), as float32 bit patterns, for the codes k/255, k = 0..255: what :func:`convert` returns for
# an ``(k/255, k/255, k/255)`` input, bit for bit.  Regenerate with ``_decode_table_from_ocio()``.
_SRGB_DECODE = (
    "00000000 399f1896 3a1f1896 3a6ea4e1 3a9f1896 3ac6debb 3aeea4e1 3b0b3583 "
    "3b1f1896 3b32fba9 3b46debb 3b5b518a 3b70f18a 3b83e1c3 3b8fe613 3b9c87fb "
    "3ba9c9b5 3bb7ad6d 3bc63547 3bd5635d 3be539bd 3bf5ba6b 3c0373b5 3c0c6152 "
    "3c15a703 3c1f45bc 3c293e68 3c3391f4 3c3e4146 3c494d40 3c54b6c7 3c607eb1 "
    "3c6ca5dc 3c792d1f 3c830aa7 3c89af9d 3c9085d9 3c978dc5 3c9ec7c0 3ca63431 "
    "3cadd37b 3cb5a5ff 3cbdac1e 3cc5e637 3cce54ab 3cd6f7d3 3cdfd00e 3ce8ddb7 "
    "3cf22129 3cfb9abf 3d02a568 3d0798db 3d0ca7e4 3d11d2ae 3d171963 3d1c7c2e "
    "3d21fb39 3d2796af 3d2d4eb8 3d33237d 3d39152b 3d3f23e3 3d454fd1 3d4b991c "
    "3d51ffeb 3d588466 3d5f26b4 3d65e6fb 3d6cc561 3d73c20c 3d7add21 3d810b64 "
    "3d84b791 3d88732e 3d8c3e48 3d9018f4 3d940343 3d97fd48 3d9c0714 3da020b9 "
    "3da44a49 3da883d5 3daccd6e 3db12726 3db5910d 3dba0b36 3dbe95b0 3dc3308d "
    "3dc7dbe0 3dcc97b4 3dd1641c 3dd6412a 3ddb2eed 3de02d75 3de53cd3 3dea5d16 "
    "3def8e4f 3df4d08e 3dfa23e2 3dff885b 3e027f04 3e05427d 3e080ea0 3e0ae375 "
    "3e0dc104 3e10a752 3e139669 3e168e50 3e198f0e 3e1c98ab 3e1fab2f 3e22c6a0 "
    "3e25eb06 3e291868 3e2c4ece 3e2f8e40 3e32d6c3 3e36285f 3e39831c 3e3ce701 "
    "3e405416 3e43ca5f 3e4749e4 3e4ad2ae 3e4e64c2 3e520027 3e55a4e6 3e595303 "
    "3e5d0a8b 3e60cb7c 3e6495e0 3e6869bf 3e6c4720 3e702e08 3e741e7f 3e78188c "
    "3e7c1c34 3e8014bf 3e822039 3e84308b 3e8645b8 3e885fc3 3e8a7eb0 3e8ca281 "
    "3e8ecb3a 3e90f8e1 3e932b74 3e9562f8 3e979f71 3e99e0e2 3e9c274e 3e9e72b7 "
    "3ea0c322 3ea31892 3ea57308 3ea7d289 3eaa3718 3eaca0b7 3eaf0f69 3eb18333 "
    "3eb3fc16 3eb67a15 3eb8fd34 3ebb8576 3ebe12de 3ec0a56e 3ec33d2a 3ec5da14 "
    "3ec87c30 3ecb2380 3ecdd008 3ed081ca 3ed338c9 3ed5f508 3ed8b68a 3edb7d51 "
    "3ede4965 3ee11ac1 3ee3f16b 3ee6cd67 3ee9aeb6 3eec955d 3eef815d 3ef272ba "
    "3ef56976 3ef86594 3efb6717 3efe6e02 3f00bd2b 3f02460c 3f03d1a5 3f055ff8 "
    "3f06f105 3f0884ce 3f0a1b54 3f0bb499 3f0d509f 3f0eef65 3f1090ef 3f12353d "
    "3f13dc50 3f15862a 3f1732cc 3f18e237 3f1a946d 3f1c4970 3f1e013f 3f1fbbde "
    "3f21794e 3f23398e 3f24fca0 3f26c286 3f288b41 3f2a56d3 3f2c253d 3f2df680 "
    "3f2fca9c 3f31a195 3f337b6a 3f35581e 3f3737b1 3f391a24 3f3aff7a 3f3ce7b3 "
    "3f3ed2d0 3f40c0d2 3f42b1bc 3f44a58e 3f469c49 3f4895ef 3f4a9280 3f4c91ff "
    "3f4e946c 3f5099c8 3f52a216 3f54ad55 3f56bb87 3f58ccae 3f5ae0cb 3f5cf7de "
    "3f5f11ec 3f612ef0 3f634eef 3f6571e9 3f6797e1 3f69c0d6 3f6beccb 3f6e1bbf "
    "3f704db6 3f7282af 3f74baac 3f76f5ae 3f7933b6 3f7b74c6 3f7db8de 3f800000 "
)


def _builtin_config() -> bool:
    return not (_config_path or os.environ.get("OCIO"))


@lru_cache(maxsize=1)
def _decode_table() -> tuple[float, ...]:
    return tuple(float(v) for v in np.frombuffer(bytes.fromhex("".join(_SRGB_DECODE)), dtype=">f4"))


def _decode_table_from_ocio() -> tuple[float, ...]:
    """The table :data:`_SRGB_DECODE` holds, computed by OpenColorIO now."""
    codes = np.repeat(np.arange(256, dtype=np.float64)[:, None] / 255.0, 3, axis=1)
    return tuple(float(v) for v in convert(codes, SRGB_ENCODED, WORKING_SPACE)[:, 0])


def use_config(path: str | None) -> None:
    """Use the OCIO config at ``path`` (None: ``$OCIO``, else the built-in config)."""
    global _config_path
    _config_path = path
    config.cache_clear()
    _processor.cache_clear()
    _view_processor.cache_clear()


@lru_cache(maxsize=1)
def config() -> ocio.Config:
    import PyOpenColorIO as ocio  # here, not at the top: see the module's docstring

    path = _config_path or os.environ.get("OCIO")
    if path:
        return ocio.Config.CreateFromFile(path)
    return ocio.Config.CreateFromBuiltinConfig(BUILTIN_CONFIG)


def config_name() -> str:
    return _config_path or os.environ.get("OCIO") or f"ocio://{BUILTIN_CONFIG}"


@lru_cache(maxsize=32)
def _processor(src: str, dst: str):
    import PyOpenColorIO as ocio  # here, not at the top: see the module's docstring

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
    codes = [int(digits[i:i + 2], 16) for i in range(0, len(digits), 2)]
    values = [c / 255.0 for c in codes]
    if _builtin_config():
        table = _decode_table()
        return tuple(table[c] for c in codes[:3]) + tuple(values[3:])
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
    import PyOpenColorIO as ocio  # here, not at the top: see the module's docstring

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
