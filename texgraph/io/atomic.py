"""Safe output files: what a write may replace, and how it replaces it.

The rules, by what the output path names:

* **Nothing yet, or a regular file**: the data is written to a temporary file beside it, then
  renamed over it (``os.replace`` is atomic within a directory), so a failure (a full disk, an
  encoder error, a signal, even SIGKILL) leaves either the old file intact or the new one complete.
  An existing file keeps its permission bits and, where the process may set them, its owner and
  group.
* **A symbolic link**: the file it points to is written (by the rule above); the link stays.
* **A file with other hard links**: the new bytes are first written completely to a temporary
  file, then copied into the file itself, so every link sees them (a rename would leave the other
  links on the old contents).  Only this copy is not atomic.
* **A device, a FIFO or a socket** (``/dev/null``, ``/dev/stdout``, a pipe): written directly,
  never renamed over; replacing ``/dev/null`` with a regular file breaks the whole machine.
* **A directory**: refused.

Temporary files are named ``.<name>.tg-<pid>-<random>.tmp<suffix>``: removed on any exception and
on SIGTERM and SIGHUP (see :func:`install_signal_cleanup`); after a SIGKILL, the next write to the
same target removes the leftovers whose process is gone.
"""
from __future__ import annotations

import contextlib
import errno
import os
import re
import secrets
import signal
import stat
from pathlib import Path
from typing import Iterable, Iterator

_TEMP_TAG = ".tg-"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


class OutputError(OSError):
    """An output path that must not be written (a directory, an input of the same run)."""


def _temp_name(target: Path) -> Path:
    return target.with_name(f".{target.name}{_TEMP_TAG}{os.getpid()}-{secrets.token_hex(4)}.tmp{target.suffix}")


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


def remove_leftovers(target: str | Path) -> list[Path]:
    """Remove the temporary files that earlier runs, killed before they could clean up, left
    beside ``target``; return them.  A temporary of a process still running is kept."""
    target = Path(target)
    pattern = re.compile(re.escape(f".{target.name}{_TEMP_TAG}") + r"(\d+)-[0-9a-f]{8}\.tmp" +
                         re.escape(target.suffix) + "$")
    removed = []
    try:
        entries = list(os.scandir(target.parent))
    except OSError:
        return removed
    for entry in entries:
        m = pattern.match(entry.name)
        if m and int(m.group(1)) != os.getpid() and not _pid_alive(int(m.group(1))):
            with contextlib.suppress(OSError):
                os.unlink(entry.path)
                removed.append(Path(entry.path))
    return removed


def _identity(path: str | Path) -> tuple[int, int] | None:
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino


def same_file(a: str | Path, b: str | Path) -> bool:
    """Whether ``a`` and ``b`` name one file: the same inode when both exist (through links),
    else the same absolute path with links resolved."""
    ia, ib = _identity(a), _identity(b)
    if ia is not None and ib is not None:
        return ia == ib
    return os.path.realpath(a) == os.path.realpath(b)


def check_outputs(outputs: Iterable[str | Path], inputs: Iterable[str | Path] = ()) -> None:
    """Raise :class:`OutputError` if an output is an input of the same run, or two outputs that
    would be written as files are one file ('-' is standard output; two writes to a device or a
    pipe, such as /dev/null, are allowed)."""
    outs = [o for o in outputs if str(o) != "-"]
    ins = list(inputs)
    for o in outs:
        for i in ins:
            if _identity(o) is not None and same_file(o, i):
                raise OutputError(errno.EEXIST, f"'{o}' is an input of this run; it would be overwritten")
    for k, a in enumerate(outs):
        for b in outs[k + 1:]:
            if _is_regular_or_missing(a) and same_file(a, b):
                raise OutputError(errno.EEXIST, f"'{a}' and '{b}' are the same file; one output would "
                                                "overwrite the other")


def _is_regular_or_missing(path: str | Path) -> bool:
    try:
        return stat.S_ISREG(os.stat(path).st_mode)
    except (OSError, ValueError):  # missing (or a name the system refuses): it would be a new file
        return True


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield the path to write ``path``'s new contents to (see the module's rules): a temporary
    beside the real file (same suffix, so writers that pick a format by extension still can),
    which becomes ``path`` when the block ends without an exception and is removed otherwise; or
    ``path`` itself for a device, FIFO or socket."""
    given = Path(path)
    try:
        st = os.stat(given)  # follows a symbolic link to what it names
    except FileNotFoundError:
        st = None
    except OSError as e:
        raise OutputError(e.errno, e.strerror) from None
    if st is not None and stat.S_ISDIR(st.st_mode):
        raise OutputError(errno.EISDIR, "it is a directory")
    if st is not None and not stat.S_ISREG(st.st_mode):
        yield given  # a device or a pipe: write straight into it
        return
    target = Path(os.path.realpath(given)) if given.is_symlink() else given
    remove_leftovers(target)
    tmp = _temp_name(target)
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    os.close(fd)
    try:
        yield tmp
        if st is not None and st.st_nlink > 1:
            _copy_into(tmp, target)
            os.unlink(tmp)
            return
        _take_metadata(tmp, st)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def _take_metadata(tmp: Path, old: os.stat_result | None) -> None:
    """Give the new file the old one's mode and owner (or, for a new file, the mode a plain
    ``open()`` would give it under the umask)."""
    if old is None:
        os.chmod(tmp, 0o666 & ~_umask())
        return
    if hasattr(os, "chown") and (old.st_uid, old.st_gid) != (os.getuid(), os.getgid()):
        with contextlib.suppress(PermissionError):  # only root may give a file away
            os.chown(tmp, old.st_uid, old.st_gid)
    os.chmod(tmp, stat.S_IMODE(old.st_mode))


def _copy_into(src: Path, target: Path) -> None:
    """Overwrite ``target``'s bytes with ``src``'s in place (its inode, links, mode and owner stay)."""
    data = src.read_bytes()
    with open(target, "r+b") as f:
        f.write(data)
        f.truncate()
        f.flush()
        os.fsync(f.fileno())


def write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` by the module's rules."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(data)


def write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` by the module's rules."""
    write_bytes(path, text.encode("utf-8"))


def install_signal_cleanup() -> None:
    """Turn SIGTERM and SIGHUP into ``SystemExit`` (status 128 + signal), so the ``finally``
    blocks that remove temporary files run; SIGINT already raises ``KeyboardInterrupt``."""
    def leave(signum: int, _frame: object) -> None:
        raise SystemExit(128 + signum)

    for name in ("SIGTERM", "SIGHUP"):
        sig = getattr(signal, name, None)
        if sig is not None and signal.getsignal(sig) in (signal.SIG_DFL, None):
            with contextlib.suppress(ValueError):  # not the main thread
                signal.signal(sig, leave)


__all__ = ["OutputError", "atomic_path", "check_outputs", "install_signal_cleanup", "remove_leftovers",
           "same_file", "write_bytes", "write_text"]
