"""Writing rendered outputs to image files, all through OpenImageIO.

How values reach a file:

* **EXR** keeps values as computed: scene-linear float (32-bit, or half with ``half=True``), no
  clamping.  Channels are ``Y`` for a float output, ``R G`` for vec2, ``R G B`` for vec3/color and
  ``R G B A`` for vec4/rgba.  Colour outputs are tagged with the working space
  (``lin_rec709_scene``), data outputs as ``data``.
* **PNG and TIFF** hold 8 (default) or 16 bits per channel.  Colour outputs (``color``, ``rgba``) are
  encoded to sRGB through OpenColorIO (alpha untouched) and tagged ``srgb_rec709_scene``; data
  outputs (``float``, ``vec2``, ``vec3``, ``vec4``) are written raw and tagged ``data``.  Both are
  then clamped to [0, 1] and quantised by OpenImageIO (round to nearest); write EXR to keep values
  outside [0, 1].  A vec2 output gets a third channel B = 0, because two-channel PNG and TIFF mean
  grey + alpha to every viewer.
* **JPEG** (``.jpg``, ``.jpeg``) is encoded as PNG at 8 bits (colour through OpenColorIO to sRGB,
  data raw, clamped and quantised), then compressed lossily by OpenImageIO's libjpeg writer at its
  default quality.  It has no alpha: an output of four channels (``rgba``, ``vec4``) is refused,
  as are ``--bits 16`` and ``--half``.  It is written by scanlines as PNG is, so a strip-written
  file has the bytes of a whole-image write.
* Alpha (the fourth channel) is written straight, never premultiplied or divided.
* Files are written to a temporary name beside the target and renamed over it
  (:mod:`texgraph.io.atomic`), and carry no timestamp, so the same pixels give the same bytes.

OpenImageIO is imported by the functions that write, not when this module is imported, so the
commands that write no image (``texgraph check``, ``compile``, ``--help``) start without it.
"""
from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..diagnostics import CompileError, Diagnostic
from ..types import Type
from . import color
from .atomic import atomic_path

if TYPE_CHECKING:
    import OpenImageIO as oiio

# File extension -> OpenImageIO format name.
FORMATS = {".png": "png", ".exr": "openexr", ".tif": "tiff", ".tiff": "tiff", ".jpg": "jpeg", ".jpeg": "jpeg"}
EXTENSIONS = ("png", "exr", "tif", "jpg")
SCANLINE_ONLY = ("png", "jpeg")  # formats that have no tiled layout
DATA_COLORSPACE = "data"  # the Color Interop Forum's name for non-colour data; OpenImageIO knows it


def file_format(path: str | Path) -> str:
    """The OpenImageIO format for ``path``'s extension, or a diagnostic for an unsupported one."""
    ext = Path(path).suffix.lower()
    if ext not in FORMATS:
        raise CompileError(Diagnostic(f"cannot write '{path}': unsupported image format '{ext or '(none)'}'",
                                      None, hint="write .png, .exr, .tif or .jpg"))
    return FORMATS[ext]


def _interop_id(name: str) -> str:
    """The interop id OpenImageIO understands for OCIO colour space ``name`` (else the name)."""
    cs = color.config().getColorSpace(name)
    return (cs.getInteropID() if cs is not None else "") or name


def encode(pixels: np.ndarray, type: Type, fmt: str,
           view: tuple[str, str | None] | None = None) -> tuple[np.ndarray, list[str], str]:
    """The float pixels, channel names and colour space to hand to OpenImageIO for an output of
    ``type`` in format ``fmt`` (before quantisation, which OpenImageIO does).  ``view`` (display,
    view): a colour output of a rendered scene goes through that view transform instead of the
    plain sRGB encoding."""
    px = np.asarray(pixels, dtype=np.float32)
    if px.ndim == 2:
        px = px[:, :, None]
    if px.shape[2] != type.width:
        raise ValueError(f"{type} output has {type.width} channels, the pixels have {px.shape[2]}")
    if fmt == "openexr":
        names = ["Y"] if type.width == 1 else list("RGBA"[:type.width])
        space = _interop_id(color.WORKING_SPACE) if type.is_color else DATA_COLORSPACE
        return np.ascontiguousarray(px), names, space
    if type.is_color and view is not None:
        px = px.copy()
        px[:, :, :3] = color.display_view(px[:, :, :3], view[0], view[1])
        space = _interop_id(color.SRGB_ENCODED)
    elif type.is_color:
        px = px.copy()
        px[:, :, :3] = color.encode_srgb(px[:, :, :3])
        space = _interop_id(color.SRGB_ENCODED)
    else:
        space = DATA_COLORSPACE
    if type.width == 2:
        px = np.concatenate([px, np.zeros_like(px[:, :, :1])], axis=2)
    names = ["Y"] if px.shape[2] == 1 else list("RGBA"[:px.shape[2]])
    return np.ascontiguousarray(np.clip(px, 0.0, 1.0)), names, space


def _pixel_type(fmt: str, bits: int | None, half: bool) -> str:
    """OpenImageIO's pixel type for the file, or a diagnostic for a depth the format lacks."""
    if fmt == "openexr":
        if bits is not None:
            raise CompileError(Diagnostic("--bits applies to PNG and TIFF; EXR is float", None,
                                          hint="use --half for 16-bit float EXR"))
        return "half" if half else "float"
    if half:
        raise CompileError(Diagnostic("--half applies to EXR files", None,
                                      hint="JPEG is 8 bits" if fmt == "jpeg" else "use --bits 16"))
    if fmt == "jpeg" and bits == 16:
        raise CompileError(Diagnostic("JPEG holds 8 bits per channel, not 16", None,
                                      hint="write .png or .tif for 16 bits, .exr for float"))
    if bits not in (None, 8, 16):
        raise CompileError(Diagnostic(f"{bits} bits per channel is not supported", None, hint="use 8 or 16"))
    return "uint16" if bits == 16 else "uint8"


def _encode_file(path: Path, fmt: str, pixels: np.ndarray, spec: oiio.ImageSpec) -> None:
    import OpenImageIO as oiio  # here, not at the top: see the module's docstring

    out = oiio.ImageOutput.create(fmt)
    if out is None:
        raise OSError(oiio.geterror() or f"OpenImageIO has no {fmt} writer")
    try:
        if not out.open(str(path), spec) or not out.write_image(pixels):
            raise OSError(out.geterror() or "the image writer failed")
    finally:
        out.close()


def check_depth(path: str | Path, bits: int | None, half: bool, type: Type | None = None) -> None:
    """Raise a diagnostic now (before rendering) if ``path``'s format or the depth is unsupported,
    or (given the output's ``type``) the format cannot hold its channels."""
    fmt = file_format(path)
    _pixel_type(fmt, bits, half)
    if type is not None:
        check_channels(path, fmt, type)


def check_channels(path: str | Path, fmt: str, type: Type) -> None:
    """A diagnostic for an output the format cannot hold: JPEG has no alpha channel (OpenImageIO's
    writer would drop the fourth channel without a word)."""
    if fmt == "jpeg" and type.width == 4:
        raise CompileError(Diagnostic(f"cannot write '{path}': JPEG has no alpha channel, and this output is "
                                      f"{type.name} (four channels)", None,
                                      hint="write .png, .tif or .exr, or output the .rgb as a color"))


def write_image(path: str | Path, pixels: np.ndarray, type: Type, *, bits: int | None = None,
                half: bool = False, view: tuple[str, str | None] | None = None) -> None:
    """Write one output's ``(height, width, channels)`` pixels to ``path`` (format by extension);
    ``bits`` (8 or 16, default 8) is for PNG and TIFF, ``half`` for EXR; ``view`` see :func:`encode`."""
    import OpenImageIO as oiio  # here, not at the top: see the module's docstring

    fmt = file_format(path)
    pixel_type = _pixel_type(fmt, bits, half)
    check_channels(path, fmt, type)
    data, names, space = encode(pixels, type, fmt, view)
    h, w, c = data.shape
    spec = oiio.ImageSpec(w, h, c, pixel_type)
    spec.channelnames = tuple(names)
    spec.alpha_channel = 3 if c == 4 else -1
    spec.attribute("oiio:ColorSpace", space)
    spec.attribute("oiio:UnassociatedAlpha", 1)  # straight alpha: OIIO must not divide by it
    spec.attribute("DateTime", "")  # an empty DateTime stops TIFF and EXR writers stamping the time
    try:
        with atomic_path(path) as tmp:
            _encode_file(tmp, fmt, data, spec)
    except OSError as e:
        raise CompileError(Diagnostic(f"cannot write '{path}': {e.strerror or e}", None)) from None



def bytes_per_pixel(path: str | Path, type: Type, bits: int | None = None, half: bool = False) -> int:
    """Bytes one pixel of an output of ``type`` takes in ``path``'s format before compression
    (a vec2 gets a third channel in PNG and TIFF, see :func:`encode`): with the pixel count, the
    most a written image can need, short of its header."""
    fmt = file_format(path)
    channels = 3 if type.width == 2 and fmt != "openexr" else type.width
    per_channel = {"half": 2, "float": 4, "uint16": 2, "uint8": 1}[_pixel_type(fmt, bits, half)]
    return channels * per_channel


class StripWriter:
    """One output's image file, written strip by strip as the strips are rendered: the same
    encoding as :func:`write_image` (colour per strip through OpenColorIO, which is per pixel),
    through OpenImageIO's scanline writes, so the file has the bytes :func:`write_image` gives the
    whole image.  With ``tile`` (EXR and TIFF only) the file is tiled instead, ``tile`` pixels
    square, and each strip (whole tiles high) is written as tiles.  Atomic as every write
    (:mod:`texgraph.io.atomic`): use it as a context manager; the file appears, complete, when the
    block ends without an exception, and nothing is left otherwise.  Failures raise
    :class:`CompileError` saying which file."""

    def __init__(self, path: str | Path, type: Type, width: int, height: int, *, bits: int | None = None,
                 half: bool = False, view: tuple[str, str | None] | None = None, tile: int | None = None):
        self.path, self.type, self.width, self.height = Path(path), type, width, height
        self.fmt = file_format(path)
        self.pixel_type = _pixel_type(self.fmt, bits, half)
        self.view, self.tile = view, tile
        check_channels(path, self.fmt, type)
        if tile is not None and self.fmt in SCANLINE_ONLY:
            raise CompileError(Diagnostic(f"cannot write '{path}' tiled: {self.fmt.upper()} is written by scanlines",
                                          None, hint="tiles are for .exr and .tif"))
        self.rows_written = 0
        self._atomic = None
        self._out = None

    def _fail(self, why: str) -> CompileError:
        return CompileError(Diagnostic(f"cannot write '{self.path}': {why}", None))

    def __enter__(self) -> "StripWriter":
        import OpenImageIO as oiio  # here, not at the top: see the module's docstring

        channels = 3 if self.type.width == 2 and self.fmt != "openexr" else self.type.width
        _, names, space = encode(np.zeros((1, 1, self.type.width), np.float32), self.type, self.fmt, None)
        if self.type.is_color and self.fmt != "openexr":
            space = _interop_id(color.SRGB_ENCODED)
        spec = oiio.ImageSpec(self.width, self.height, channels, self.pixel_type)
        spec.channelnames = tuple(names)
        spec.alpha_channel = 3 if channels == 4 else -1
        spec.attribute("oiio:ColorSpace", space)
        spec.attribute("oiio:UnassociatedAlpha", 1)
        spec.attribute("DateTime", "")
        if self.tile is not None:
            spec.tile_width = spec.tile_height = self.tile
            spec.tile_depth = 1
        self._atomic = atomic_path(self.path)
        try:
            tmp = self._atomic.__enter__()
        except OSError as e:
            self._atomic = None
            raise self._fail(e.strerror or str(e)) from None
        import os
        import tempfile

        self._device = self._spool = None
        if not os.path.isfile(tmp):  # a device or a pipe: OpenImageIO's PNG writer would not see a
            # failed write (/dev/full), so the file is made beside the system's temporary files and
            # copied in with checked writes
            fd, spool = tempfile.mkstemp(prefix=".texgraph-", suffix=self.path.suffix)
            os.close(fd)
            self._device, self._spool, tmp = tmp, Path(spool), Path(spool)
        self._tmp = Path(tmp)
        out = oiio.ImageOutput.create(self.fmt)
        if out is None or not out.open(str(tmp), spec):
            why = (out.geterror() if out is not None else oiio.geterror()) or "the image writer failed"
            self._abandon()
            raise self._fail(why)
        self._out = out
        return self

    def write(self, y0: int, pixels: np.ndarray) -> None:
        """Write rows ``y0 .. y0 + len(pixels)`` (the next ones, top down) of ``(h, width, channels)``
        float pixels."""
        if y0 != self.rows_written:
            raise ValueError(f"rows {y0}.. written out of order (next is {self.rows_written})")
        data, _, _ = encode(pixels, self.type, self.fmt, self.view)
        if memoryview(data).format != "f":  # a strip unpickled from a Dask worker says '=f', which
            data = data.copy()  # OpenImageIO refuses; a copy has numpy's own dtype again
        h = data.shape[0]
        if self.tile is None:
            ok = self._out.write_scanlines(y0, y0 + h, 0, data)
        else:
            ok = True
            t = self.tile
            for x0 in range(0, self.width, t):
                block = np.zeros((t, t, data.shape[2]), np.float32)  # an edge tile is padded
                part = data[:, x0:x0 + t]
                for ty in range(0, h, t):
                    piece = part[ty:ty + t]
                    block[:] = 0
                    block[:piece.shape[0], :piece.shape[1]] = piece
                    ok = ok and self._out.write_tile(x0, y0 + ty, 0, block)
        if not ok:
            raise self._fail(self._out.geterror() or "the image writer failed")
        self.rows_written += h

    def _abandon(self) -> None:
        if self._out is not None:
            self._out.close()
            self._out = None
        if getattr(self, "_spool", None) is not None:
            self._spool.unlink(missing_ok=True)
            self._spool = None
        if self._atomic is not None:
            atomic, self._atomic = self._atomic, None
            try:
                raise _Abandoned()
            except _Abandoned as e:
                try:
                    atomic.__exit__(type(e), e, e.__traceback__)
                except _Abandoned:
                    pass

    def __exit__(self, kind, exc, tb) -> None:
        if kind is not None:
            self._abandon()
            return
        out, self._out = self._out, None
        ok = out.close() if out is not None else True
        if self.rows_written != self.height:
            self._abandon()
            raise self._fail(f"only {self.rows_written} of {self.height} rows were rendered")
        if ok is False:
            why = out.geterror() or "the image writer failed"
            self._abandon()
            raise self._fail(why)
        import errno

        try:
            if self._spool is not None:
                _copy_checked(self._spool, self._device)
            elif _disk_full(self._tmp):  # OpenImageIO's PNG writer does not report a failed write
                raise OSError(errno.ENOSPC, "the disk filled up while it was written")
        except OSError as e:
            self._abandon()
            raise self._fail(e.strerror or str(e)) from None
        if self._spool is not None:
            self._spool.unlink(missing_ok=True)
            self._spool = None
        atomic, self._atomic = self._atomic, None
        try:
            atomic.__exit__(None, None, None)
        except OSError as e:
            raise self._fail(e.strerror or str(e)) from None


def _disk_full(path: Path) -> bool:
    """Whether the file system holding ``path`` has no block left (for anyone, or for users): a
    write that just ended there has very likely been cut short."""
    import os

    try:
        st = os.statvfs(path)
    except OSError:
        return False
    return st.f_blocks > 0 and (st.f_bfree == 0 or st.f_bavail == 0)


def _copy_checked(src: Path, device: Path) -> None:
    """Copy ``src``'s bytes into the device or pipe ``device``, every write checked."""
    with open(src, "rb") as f, open(device, "wb", buffering=0) as out:
        while chunk := f.read(1 << 20):
            view = memoryview(chunk)
            while view:
                view = view[out.write(view):]


class _Abandoned(Exception):
    """Thrown into the atomic write to make it remove its temporary file."""
