"""Streaming a render into its image files: every output of a file written strip by strip, as the
strips are rendered, so memory holds one strip of each output, not the whole images.

A *strip* is a row of the interpreter's tiles (:func:`texgraph.backends.interp.strips`), so
rendering by strips changes no pixel; each strip is encoded (OpenColorIO, per pixel) and handed to
OpenImageIO's scanline (or tile) writes (:class:`texgraph.io.images.StripWriter`), which give the
bytes a whole-image write gives.  Every output is written to a temporary name and renamed when all
of the file's outputs are complete; a failure anywhere (the renderer, a full disk, a signal) leaves
none of them, and the old files as they were.

Before anything renders, :func:`check_destinations` refuses what cannot work: a folder that cannot
be written, and images that need more than the disk's free space (their uncompressed size: the
most a file can take, counted per file system for all outputs of the run together).
"""
from __future__ import annotations

import contextlib
import errno
import os
import shutil
from pathlib import Path
from typing import Callable, Iterable, Iterator

import numpy as np

from ..diagnostics import CompileError, Diagnostic
from ..types import Type
from . import images

Strip = tuple[int, dict[str, np.ndarray]]  # (first row, {output: (rows, width, channels) pixels})
HEADER_BYTES = 1 << 16  # room for a file's header and tables, on top of its pixels


def _existing_parent(path: Path) -> Path:
    """The nearest folder of ``path`` that exists (``--out-dir`` may still be created)."""
    p = path.absolute().parent
    while not p.exists() and p != p.parent:
        p = p.parent
    return p


def _human(n: float) -> str:
    for unit in ("bytes", "KiB", "MiB", "GiB", "TiB"):
        if n < 1024 or unit == "TiB":
            return f"{n:.0f} {unit}" if unit == "bytes" else f"{n:.1f} {unit}"
        n /= 1024
    return f"{n:.1f} TiB"


def _is_device(path: Path) -> bool:
    try:
        return not os.path.isdir(path) and os.path.exists(path) and not os.path.isfile(path)
    except OSError:
        return False


def check_destinations(outputs: Iterable[tuple[Path, Type]], width: int, height: int, bits: int | None,
                       half: bool, free: Callable[[str], int] | None = None) -> None:
    """Raise a diagnostic, before any pixel is rendered, for an output folder that cannot be
    written or images that cannot fit their disk.  ``outputs``: each image's path and the type of
    its output; ``free``: free bytes of the file system holding a folder (for tests)."""
    free = free or (lambda d: shutil.disk_usage(d).free)
    need: dict[int, tuple[Path, int, list[Path]]] = {}  # device -> (a folder on it, bytes, images)
    for path, type in outputs:
        if _is_device(path):  # /dev/null, a pipe: no space to check
            continue
        folder = _existing_parent(path)
        if not folder.is_dir():
            raise CompileError(Diagnostic(f"cannot write '{path}': '{folder}' is not a folder", None))
        if not os.access(folder, os.W_OK | os.X_OK):
            raise CompileError(Diagnostic(f"cannot write '{path}': '{folder}' is not writable "
                                          f"({os.strerror(errno.EACCES)})", None,
                                          hint="choose another -o or --out-dir"))
        size = width * height * images.bytes_per_pixel(path, type, bits, half) + HEADER_BYTES
        dev = os.stat(folder).st_dev
        where, total, paths = need.get(dev, (folder, 0, []))
        need[dev] = (where, total + size, paths + [path])
    for folder, total, paths in need.values():
        try:
            available = free(str(folder))
        except OSError:
            continue
        if total > available:
            what = f"'{paths[0]}'" if len(paths) == 1 else f"{len(paths)} images ('{paths[0]}', ...)"
            raise CompileError(Diagnostic(
                f"{what} at {width}x{height} may need up to {_human(total)} (uncompressed), but the disk "
                f"holding '{folder}' has {_human(available)} free", None,
                hint="free some space, write elsewhere, or render a smaller --size"))


def write_strips(dests: dict[str, tuple[Path, Type]], width: int, height: int, strips: Iterator[Strip], *,
                 bits: int | None = None, half: bool = False,
                 views: dict[str, tuple[str, str | None] | None] | None = None,
                 tile: int | None = None) -> None:
    """Write every output of ``dests`` (output -> (path, type)) from ``strips``, given top to
    bottom, each holding rows of every output; all files appear together at the end, or none."""
    views = views or {}
    with contextlib.ExitStack() as stack:
        writers = {name: stack.enter_context(images.StripWriter(path, type, width, height, bits=bits, half=half,
                                                                 view=views.get(name), tile=tile))
                   for name, (path, type) in dests.items()}
        for y0, rows in strips:
            for name, writer in writers.items():
                writer.write(y0, rows[name])
                rows[name] = None  # drop each output's strip once written
        # Closing in order: each writer checks it got every row, then is renamed into place.


__all__ = ["Strip", "check_destinations", "write_strips"]
