"""Pieces every ``texgraph`` command shares: exit statuses, diagnostics on stderr, the
``--size`` and ``--set`` options and the diagnostics-catching wrapper.  Kept apart from :mod:`texgraph.cli`
so a command defined in another module (``texgraph crosscheck``) can use them without an import
cycle."""
from __future__ import annotations

import contextlib
import functools
import os
import re
import sys
from typing import TYPE_CHECKING, Any, Callable, Iterable, Iterator

import click

from .backends.glcontext import MAX_SIZE, GLUnavailable  # not .gl: --help imports this module
from .diagnostics import CompileError, Diagnostic, Span, render

if TYPE_CHECKING:  # only an annotation: the command line's start-up imports no IR
    from .ir import Graph

EXIT_OK = 0
EXIT_USER = 1  # a user mistake: diagnostics on stderr
EXIT_UNAVAILABLE = 2  # this machine cannot do what was asked (no OpenGL context for --backend gl)

# ASCII digits only ('\d' and int() would take '٣' or '８' too).
_SIZE = re.compile(r"^\s*([0-9]+)\s*(?:[xX]\s*([0-9]+))?\s*$", re.ASCII)


class StdoutFailed(Exception):
    """Standard output could not be written (closed, a broken pipe, a full disk)."""


def emit(text: str, nl: bool = True) -> None:
    """Write data (GLSL, JSON, a file list) to standard output; a closed or failing stdout raises
    :class:`StdoutFailed`, which the command line reports in one line with exit status 1."""
    stream = sys.stdout
    if stream is None:
        raise StdoutFailed("standard output is closed")
    try:
        stream.write(text + "\n" if nl else text)
    except OSError as e:
        raise StdoutFailed(e.strerror or str(e)) from None
    except ValueError:  # the stream was closed by the program that holds it
        raise StdoutFailed("standard output is closed") from None


def finish_stdout() -> None:
    """Flush standard output at the end of a command (raising :class:`StdoutFailed` as :func:`emit`)."""
    stream = sys.stdout
    if stream is None:
        return
    try:
        stream.flush()
    except OSError as e:
        raise StdoutFailed(e.strerror or str(e)) from None
    except ValueError:
        pass


def abandon_stdout() -> None:
    """Point file descriptor 1 at the null device so the interpreter's own flush at exit does not
    fail again on the stdout that just failed (the recipe of Python's ``signal`` docs for SIGPIPE)."""
    try:
        fd = sys.stdout.fileno() if sys.stdout is not None else 1
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, fd)
        os.close(devnull)
    except (OSError, ValueError, AttributeError):
        sys.stdout = None  # type: ignore[assignment]


def report(diags: Iterable[Diagnostic]) -> None:
    """Print diagnostics to stderr, in the ``path:line:col: error: message`` form."""
    for d in diags:
        click.echo(render(d), err=True)


def parse_size(text: str) -> tuple[int, int]:
    """``WxH`` (or ``N`` for a square) to ``(W, H)``, each in 1..16384; else a diagnostic."""
    m = _SIZE.match(text)
    if not m:
        raise CompileError(Diagnostic(f"--size '{text}' is not WxH", None, hint="write e.g. --size 512x256"))
    digits = (m.group(1), m.group(2) if m.group(2) is not None else m.group(1))
    if any(len(d.lstrip("0")) > 6 for d in digits):  # far out of range (and int() refuses > 4300 digits)
        raise CompileError(Diagnostic(f"--size '{text[:40]}' is outside 1..{MAX_SIZE} pixels per side", None))
    w, h = int(digits[0]), int(digits[1])
    if not (1 <= w <= MAX_SIZE and 1 <= h <= MAX_SIZE):
        raise CompileError(Diagnostic(f"--size {w}x{h} is outside 1..{MAX_SIZE} pixels per side", None))
    return w, h


def size_option(default: str = "512x512") -> Callable:
    """``--size WxH``, given to the command as text (checked by :func:`parse_size` in the command,
    so a bad size is reported like any other mistake)."""
    return click.option("--size", default=default, show_default=True, metavar="WxH",
                        help="Image size in pixels (N alone means NxN); 1 to 16384 per side.")


def set_option() -> Callable:
    """``--set NAME=VALUE``, repeatable (see :mod:`texgraph.params`)."""
    return click.option("--set", "sets", multiple=True, metavar="NAME=VALUE",
                        help="Override a param: a number, x,y[,z[,w]] for vectors, #rrggbb for colours; "
                             "checked against the param's type and range. Repeatable.")


def diagnosing(fn: Callable[..., int | None]) -> Callable[..., int]:
    """Wrap a command body: a CompileError becomes diagnostics and exit 1; no OpenGL context
    becomes its message (what to install) and exit 2.  Other exceptions are bugs and surface."""

    @functools.wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> int:
        try:
            return fn(*args, **kwargs) or EXIT_OK
        except CompileError as e:
            report(e.diagnostics)
            return EXIT_USER
        except GLUnavailable as e:
            report([Diagnostic(str(e), None)])
            return EXIT_UNAVAILABLE

    return wrapper



@contextlib.contextmanager
def progress_bar(label: str, force: bool = False) -> Iterator[Callable[[int, int], None]]:
    """A ``progress(done, total)`` callback drawing a bar on stderr, only when stderr is a
    terminal (or ``force``) and there is more than one step; stdout is never touched."""
    state: dict = {}

    def update(done: int, total: int) -> None:
        if "bar" not in state:
            if total <= 1 or not (force or sys.stderr.isatty()):
                state["bar"] = None
            else:
                state["bar"] = click.progressbar(length=total, label=label, file=sys.stderr)
                state["bar"].__enter__()
        if state["bar"] is not None:
            state["bar"].update(done - state["bar"].pos)

    try:
        yield update
    finally:
        if state.get("bar") is not None:
            state["bar"].__exit__(None, None, None)


def nothing_to_render(graph: Graph, file: str) -> list[Diagnostic]:
    """The warning of the commands that render or compile a file with no output and no scene (a
    library of fns, which checks clean), else nothing."""
    if graph.outputs or graph.scene is not None:
        return []
    return [Diagnostic("nothing to render: the file declares no output (a library of fns, for other files to "
                       "import)", Span.point(file), severity="warning")]
