"""Reading texture images with OpenImageIO, into the working colour space with OpenColorIO.

What a loaded image is:

* **Texels** are float32, shaped ``(slices, height, width, channels)`` with 1 to 4 channels, and
  **row 0 is the bottom row** of the picture, so texel ``(i, j)`` has its centre at
  ``((i + ½)/w, (j + ½)/h)`` in texgraph's texture coordinates (v up, as uv is).  8- and 16-bit
  integers are normalised to [0, 1] by OpenImageIO; half, float and HDR values are read as they are.
* **Slices** are the file's subimages (a multi-part EXR, a multi-page TIFF), all of one size and
  channel count; a 3D texture or a 2D array reads them all, any other texture reads the first.
* **Colour.**  Every image has a source colour space, decided in this order:

  1. an explicit ``colorspace`` (an OpenColorIO name, alias or role; ``data`` or ``raw`` for no
     conversion) wins;
  2. a data map (``data=True``: normals, heights, roughness, masks) is raw.  The file's own colour
     metadata is not consulted for data maps, because OpenImageIO reports ``srgb_rec709_scene``
     for every PNG and JPEG whether or not the file says so, which would decode every PNG normal
     map;
  3. otherwise the file's ``oiio:ColorSpace`` metadata, when present (EXR and HDR files carry
     real tags; texgraph's own writer tags what it writes);
  4. otherwise 8/16-bit integer images are sRGB-encoded and half/float images are scene-linear in
     the working space.

  Colour images are converted into :data:`texgraph.io.color.WORKING_SPACE` here, once, on the CPU
  through OpenColorIO's CPU processor, before the mip chain is built: filtering then happens in
  linear light, and both backends sample the same working-space texels (the GPU receives those
  float32 texels; no shader-side conversion).  The colour channels are RGB in a 3–4 channel image
  and the grey channel of a 1 channel one (converted as the neutral ``(g, g, g)``, of which the
  first channel is kept).  A grey + alpha image (two channels, the second the file's alpha) is
  read as RGBA ``(g, g, g, a)``, so ``.rgb`` is the grey and ``.a`` the alpha, as with any RGBA
  image.  Alpha passes through unchanged and is kept as the file stores it (PNG and TIFF
  straight, EXR premultiplied, by those formats' conventions).
* **NaN and Inf.**  In the file's values, NaN becomes 0 and ±Inf becomes ± the largest finite value
  of the file's pixel type (65504 for half, :data:`TEXEL_LIMIT` otherwise).  After conversion every
  texel is clamped to ±:data:`TEXEL_LIMIT` (NaN again to 0), so every texel is finite and no
  weighted sum of texels in any filter can overflow float32.  The count of replaced values (one per
  channel) is kept in :attr:`Image.nonfinite`.
* **Limits.**  At most :data:`MAX_SIDE` texels per side and :data:`MAX_TEXELS` texels in all
  slices together, checked from the header before any pixel is read.

Every failure raises :class:`~texgraph.textures.errors.TextureError`.
"""
from __future__ import annotations

import os
import sys
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Iterator

import numpy as np

from ..diagnostics import did_you_mean
from ..io import color, inputs
from .errors import TextureError

if TYPE_CHECKING:
    import OpenImageIO as oiio

MAX_SIDE = 16384
MAX_TEXELS = 1 << 24  # 16 Mi texels: 256 MiB as float32 RGBA, before the pyramid's third more
TEXEL_LIMIT = 2.0**64  # far above any real radiance, far below float32's 2^128
HALF_MAX = 65504.0
FLOAT_TYPES = ("half", "float", "double")
# Names older OpenImageIO versions (and files they wrote) use, for the interop ids of today.
_LEGACY_NAMES = {"srgb": "srgb_rec709_scene", "linear": "lin_rec709_scene"}


@dataclass(frozen=True, eq=False)
class Image:
    """A loaded image, in the working space (see the module docstring)."""

    path: str
    texels: np.ndarray  # (slices, height, width, channels) float32, row 0 at the bottom, read-only
    colorspace: str  # the OpenColorIO colour space the values were converted from
    pixel_type: str  # the file's pixel type as OpenImageIO names it: uint8, uint16, half, float...
    nonfinite: int  # NaN and Inf channel values replaced


def resolve_colorspace(name: str) -> str | None:
    """The OpenColorIO colour space ``name`` (a name, alias, role or interop id) stands for."""
    cfg = color.config()
    for candidate in (name, _LEGACY_NAMES.get(name.lower())):
        cs = cfg.getColorSpace(candidate) if candidate else None
        if cs is not None:
            return cs.getName()
    return None


def is_data(colorspace: str) -> bool:
    """Whether OpenColorIO colour space ``colorspace`` holds non-colour data (no conversion)."""
    cs = color.config().getColorSpace(colorspace)
    return cs is not None and cs.isData()


def data_colorspace() -> str:
    """The config's colour space for raw data."""
    return color.config().getColorSpace("data").getName()


def source_colorspace(path: str, file_space: str, pixel_type: str, data: bool,
                      override: str | None) -> str:
    """The colour space an image's values are in, by the precedence of the module docstring."""
    if override is not None:
        name = resolve_colorspace(override)
        if name is None:
            names = [cs.getName() for cs in color.config().getColorSpaces()]
            raise TextureError(f"unknown colour space '{override}' for texture '{path}'",
                               hint=did_you_mean(override, names) or
                               f"use a colour space of {color.config_name()}, or 'data' for none")
        return name
    if data:
        return data_colorspace()
    if file_space:
        name = resolve_colorspace(file_space)
        if name is None:
            raise TextureError(f"texture '{path}' says its colour space is '{file_space}', which "
                               f"{color.config_name()} does not know",
                               hint="give the texture's colour space explicitly")
        return name
    return color.WORKING_SPACE if pixel_type in FLOAT_TYPES else color.SRGB_ENCODED


def _oiio_message(text: str) -> str:
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[0] if lines else "unknown error"


def _check_header(path: str, specs: list[oiio.ImageSpec]) -> None:
    first = specs[0]
    for k, spec in enumerate(specs):
        if spec.deep:
            raise TextureError(f"texture '{path}' is a deep image, which textures cannot be")
        if spec.depth > 1:
            raise TextureError(f"texture '{path}' is a volume image ({spec.depth} deep)",
                               hint="store the slices of a 3D texture as subimages")
        if not 1 <= spec.nchannels <= 4:
            raise TextureError(f"texture '{path}' has {spec.nchannels} channels; textures have 1 to 4")
        if max(spec.width, spec.height) > MAX_SIDE:
            raise TextureError(f"texture '{path}' is {spec.width}x{spec.height} texels; the limit "
                               f"is {MAX_SIDE} per side", hint="use a smaller image")
        if (spec.width, spec.height, spec.nchannels) != (first.width, first.height, first.nchannels):
            raise TextureError(f"subimage {k} of texture '{path}' is {spec.width}x{spec.height} with "
                               f"{spec.nchannels} channels, subimage 0 is {first.width}x{first.height} "
                               f"with {first.nchannels}",
                               hint="every slice of a 3D texture or layer of an array matches the first")
    total = first.width * first.height * len(specs)
    if total > MAX_TEXELS:
        raise TextureError(f"texture '{path}' has {total} texels; the limit is {MAX_TEXELS}",
                           hint="use a smaller image")


def _read(path: str, all_subimages: bool) -> tuple[list[oiio.ImageSpec], np.ndarray]:
    """Every wanted subimage's spec, then their pixels as ``(slices, h, w, c)`` float32, rows top down."""
    try:  # a regular file within the image limit, before OpenImageIO opens it
        inputs.check_file(path, limit=inputs.image_limit(), var=inputs.IMAGE_LIMIT_VAR)
    except inputs.InputError as e:
        if e.missing:
            raise TextureError(f"texture file '{path}' does not exist") from None
        raise TextureError(f"cannot read texture '{path}': {e.message}", hint=e.hint) from None
    with _c_stderr_silenced():  # libpng prints its own 'libpng error:' line; OIIO's error says it too
        return _read_checked(path, all_subimages)


def _read_checked(path: str, all_subimages: bool) -> tuple[list[oiio.ImageSpec], np.ndarray]:
    """:func:`_read` after its checks: OpenImageIO opens and decodes the file."""
    # OpenImageIO is imported here, where a texture is read, not at the top, so that compiling a
    # graph (texgraph check, compile) starts without it.
    import OpenImageIO as oiio

    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)  # keep straight alpha straight
    inp = oiio.ImageInput.open(path, config)
    if inp is None:
        raise TextureError(f"cannot read texture '{path}': {_oiio_message(oiio.geterror())}")
    try:
        specs = [inp.spec()]
        while all_subimages and inp.seek_subimage(len(specs), 0):
            specs.append(inp.spec())
        _check_header(path, specs)
        slices = []
        for k, spec in enumerate(specs):
            px = inp.read_image(k, 0, 0, spec.nchannels, "float")
            if px is None:
                raise TextureError(f"cannot read texture '{path}': the file is damaged or truncated "
                                   f"({_oiio_message(inp.geterror())})")
            slices.append(np.asarray(px, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels))
        return specs, np.stack(slices)
    finally:
        inp.close()


@contextmanager
def _c_stderr_silenced() -> Iterator[None]:
    """Point file descriptor 2 at the null device while OpenImageIO reads: the C libraries under it
    (libpng) print their errors straight to it, before the located diagnostic that says the same.
    Python's own ``sys.stderr`` is flushed first, so nothing of ours is lost."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):  # no stderr to protect
        yield
        return
    try:
        null = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(null, 2)
        finally:
            os.close(null)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def _finite(px: np.ndarray, inf_value: float) -> tuple[np.ndarray, int]:
    bad = int(np.count_nonzero(~np.isfinite(px)))
    out = np.nan_to_num(px, nan=0.0, posinf=inf_value, neginf=-inf_value)
    return np.clip(out, -TEXEL_LIMIT, TEXEL_LIMIT).astype(np.float32), bad


def to_working_space(px: np.ndarray, colorspace: str) -> np.ndarray:
    """``(..., channels)`` values in ``colorspace`` converted into the working space (colour
    channels only, see the module docstring); data passes through."""
    if is_data(colorspace) or colorspace == color.WORKING_SPACE:
        return px
    out = px.copy()
    if px.shape[-1] >= 3:
        out[..., :3] = color.convert(px[..., :3], colorspace, color.WORKING_SPACE)
    else:
        grey = np.repeat(px[..., :1], 3, axis=-1)
        out[..., 0] = color.convert(grey, colorspace, color.WORKING_SPACE)[..., 0]
    return out


def read_image(path: str | Path, *, all_subimages: bool = False, colorspace: str | None = None,
               data: bool = False) -> Image:
    """Read ``path`` into working-space texels (the module docstring says how)."""
    path = str(path)
    specs, px = _read(path, all_subimages)
    spec = specs[0]
    if px.shape[-1] == 2 and spec.alpha_channel == 1:
        # Grey + alpha (PNG, TIFF): the grey is the colour of every channel, so it reads as
        # (Y, Y, Y, A) like an RGBA image: '.rgb' is the grey, '.a' the alpha.
        px = px[..., [0, 0, 0, 1]]
    pixel_type = str(spec.format)
    space = source_colorspace(path, spec.get_string_attribute("oiio:ColorSpace"), pixel_type, data,
                              colorspace)
    px, bad = _finite(px, HALF_MAX if pixel_type == "half" else TEXEL_LIMIT)
    px, _ = _finite(to_working_space(px, space), TEXEL_LIMIT)
    texels = np.ascontiguousarray(px[:, ::-1])  # row 0 at the bottom
    texels.flags.writeable = False
    return Image(path, texels, space, pixel_type, bad)
