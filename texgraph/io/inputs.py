"""Reading input files safely: only regular files, only up to a size limit checked before reading.

Every reader of user-named files goes through here: sources and the files they import, OBJ meshes
and (for the check before OpenImageIO opens them) texture images.  A path that names a directory,
a device (``/dev/zero``, ``/dev/urandom``), a FIFO or a socket, a file larger than the limit, or a
name the system refuses (too long, a loop of links) becomes an :class:`InputError` with a message
that says which; callers turn it into a diagnostic at the place that named the file.

Limits (bytes; see docs/reliability.md, "Input limits"):

* ``TEXGRAPH_MAX_INPUT_BYTES`` (default 64 MiB): sources, imports, standard input, meshes;
* ``TEXGRAPH_MAX_IMAGE_BYTES`` (default 1 GiB): texture image files (their texel count is limited
  separately, from the header, by :mod:`texgraph.textures.images`).
"""
from __future__ import annotations

import errno
import os
import stat
from pathlib import Path
from typing import BinaryIO

MIB = 1 << 20
INPUT_LIMIT_VAR = "TEXGRAPH_MAX_INPUT_BYTES"
IMAGE_LIMIT_VAR = "TEXGRAPH_MAX_IMAGE_BYTES"
DEFAULT_INPUT_LIMIT = 64 * MIB
DEFAULT_IMAGE_LIMIT = 1024 * MIB
_CHUNK = 1 << 20


class InputError(Exception):
    """A file that cannot be read as an input; ``message`` says why (without a place), ``missing``
    whether the file does not exist at all."""

    def __init__(self, message: str, hint: str | None = None, missing: bool = False):
        super().__init__(message)
        self.message = message
        self.hint = hint
        self.missing = missing


def _limit(var: str, default: int) -> int:
    """The limit in environment variable ``var`` (a whole number of bytes), else ``default``."""
    raw = os.environ.get(var)
    if raw is None or raw.strip() == "":
        return default
    text = raw.strip()
    # ASCII digits only: int() would also take '٣' or '８'.
    if not (text.isascii() and text.isdigit()) or int(text) < 1:
        raise InputError(f"{var}={raw!r} is not a positive whole number of bytes",
                         hint=f"unset it for the default of {default // MIB} MiB")
    return int(text)


def input_limit() -> int:
    """The most bytes a source, an import, standard input or a mesh may have."""
    return _limit(INPUT_LIMIT_VAR, DEFAULT_INPUT_LIMIT)


def image_limit() -> int:
    """The most bytes a texture image file may have."""
    return _limit(IMAGE_LIMIT_VAR, DEFAULT_IMAGE_LIMIT)


def _size_text(n: int) -> str:
    return f"{n / MIB:g} MiB" if n >= MIB else f"{n} bytes"


def _too_large(size: int | None, limit: int, var: str) -> InputError:
    """The error for a file of ``size`` bytes (None: it grew while being read) over ``limit``."""
    message = (f"the file is {_size_text(size)}, over the limit of {_size_text(limit)}" if size is not None
               else f"the file is larger than the limit of {_size_text(limit)}")
    return InputError(message, hint=f"set {var} to a larger number of bytes to read it")


def _kind(mode: int) -> str:
    """What a file that is not regular is, in words."""
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISCHR(mode):
        return "a character device"
    if stat.S_ISBLK(mode):
        return "a block device"
    if stat.S_ISFIFO(mode):
        return "a pipe"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "a special file"


def _os_error(e: OSError | ValueError) -> InputError:
    """The InputError for a failed open or stat (ValueError: a NUL in the name)."""
    if isinstance(e, ValueError):
        return InputError("the file name contains a NUL character")
    return InputError(_os_message(e), missing=e.errno == errno.ENOENT)


def _os_message(e: OSError) -> str:
    """An OSError in words, without repeating the (possibly very long) file name."""
    if e.errno == errno.ENOENT:
        return "the file does not exist"
    if e.errno == errno.ENAMETOOLONG:
        return "the file name is too long for the system"
    if e.errno == errno.EISDIR:
        return "it is a directory, not a file"
    if e.errno == errno.ELOOP:
        return "the path has too many levels of symbolic links"
    return f"cannot read the file ({e.strerror or errno.errorcode.get(e.errno or 0, 'error')})"


def _check(st: os.stat_result, limit: int, var: str) -> None:
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"it is {_kind(st.st_mode)}, not a regular file")
    if st.st_size > limit:
        raise _too_large(st.st_size, limit, var)


def check_file(path: str | Path, *, limit: int | None = None, var: str = INPUT_LIMIT_VAR) -> os.stat_result:
    """``path``'s status if it is a regular file within ``limit`` bytes (default: the input limit);
    else :class:`InputError`.  For readers that open the file themselves (OpenImageIO)."""
    limit = input_limit() if limit is None else limit
    try:
        st = os.stat(path)
    except (OSError, ValueError) as e:  # ValueError: a NUL in the name
        raise _os_error(e) from None
    _check(st, limit, var)
    return st


def read_file(path: str | Path, *, limit: int | None = None, var: str = INPUT_LIMIT_VAR) -> bytes:
    """The bytes of regular file ``path``, refused before reading if it is not a regular file or is
    larger than ``limit`` bytes (default: the input limit), and never more than ``limit`` read
    even if the file grows meanwhile; else :class:`InputError`."""
    limit = input_limit() if limit is None else limit
    # O_NONBLOCK: opening a FIFO must not wait for a writer; O_NOCTTY: a terminal never becomes ours.
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0) | getattr(os, "O_CLOEXEC", 0)
    try:
        fd = os.open(path, flags)
    except (OSError, ValueError) as e:
        raise _os_error(e) from None
    try:
        try:
            st = os.fstat(fd)
            _check(st, limit, var)  # on the open file: no race with a rename of the path
            with os.fdopen(os.dup(fd), "rb") as f:
                data = f.read(limit + 1)
        except OSError as e:
            raise _os_error(e) from None
    finally:
        os.close(fd)
    if len(data) > limit:
        raise _too_large(None, limit, var)
    return data


def read_stream(stream: BinaryIO, *, limit: int | None = None, var: str = INPUT_LIMIT_VAR) -> bytes:
    """Up to ``limit`` bytes (default: the input limit) of ``stream`` (standard input), or
    :class:`InputError` when it holds more."""
    limit = input_limit() if limit is None else limit
    chunks: list[bytes] = []
    total = 0
    while total <= limit:
        try:
            chunk = stream.read(min(_CHUNK, limit + 1 - total))
        except OSError as e:
            raise InputError(f"cannot read standard input ({e.strerror or e})") from None
        if not chunk:
            break
        chunks.append(chunk)
        total += len(chunk)
    if total > limit:
        raise InputError(f"standard input is larger than the limit of {_size_text(limit)}",
                         hint=f"set {var} to a larger number of bytes to read it")
    return b"".join(chunks)
