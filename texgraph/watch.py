"""Watch mode: render a file, then render it again each time it, a file it imports or an image it
reads changes.

The files to watch come from the last compile: the root file, every file it imports, every
image its textures read and every mesh its scene loads (so an import or texture added or removed changes what is watched).  A compile that fails prints its diagnostics
and renders nothing, so the last good image stays; the files named in its diagnostics are
watched too, so fixing a broken import re-renders.  Events come from watchfiles (inotify and its
equivalents); on each wake-up, including a periodic one, the files' modification times and sizes
are compared with those seen at the last render too, so a change made while rendering, before
the watcher started, is not missed.

watchfiles is imported by :func:`run`, not when this module is imported, so that the other
commands, which import the CLI and with it this module, start without it.
"""
from __future__ import annotations

import threading
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import click

from .commandline import report
from .diagnostics import CompileError, Diagnostic
from .ir import Graph
from .pipeline import input_files

if TYPE_CHECKING:
    import watchfiles

WAKE_MS = 500  # the periodic wake-up, to compare the files' stamps


def _stamps(paths: set[Path]) -> dict[Path, tuple[int, int] | None]:
    """Modification time and size of each path (None for a missing one)."""
    out: dict[Path, tuple[int, int] | None] = {}
    for p in paths:
        try:
            st = p.stat()
            out[p] = (st.st_mtime_ns, st.st_size)
        except OSError:
            out[p] = None
    return out


class _Session:
    """The watched files and the stamps they had at the last attempt."""

    def __init__(self, file: str, build: Callable[[], Graph], render: Callable[[Graph], None]):
        self.root = Path(file).resolve()
        self.build = build
        self.render = render
        self.watched = {self.root}
        self.stamps = _stamps(self.watched)

    def attempt(self) -> None:
        """Compile and render once; a mistake is reported, never raised."""
        before = _stamps(self.watched)  # taken first: a change while compiling shows at the next wake-up
        try:
            graph = self.build()
        except CompileError as e:
            report(e.diagnostics)
            named = {Path(d.span.file).resolve() for d in e.diagnostics if d.span is not None}
            self._watch(self.watched | {p for p in named if p.is_file()}, before)
            return
        self._watch({self.root, *(Path(p) for p in input_files(graph))}, before)
        try:
            self.render(graph)
        except CompileError as e:  # a --set that does not fit the file, an image that cannot be written
            report(e.diagnostics)

    def _watch(self, paths: set[Path], stamps: dict[Path, tuple[int, int] | None]) -> None:
        if paths != self.watched:
            others = len(paths) - 1
            click.echo(f"watching {self.root.name}" + (f" and {others} file{'s' * (others > 1)} it reads"
                                                       if others else ""), err=True)
        self.watched = paths
        self.stamps = {p: stamps[p] if p in stamps else _stamps({p})[p] for p in paths}

    def folders(self) -> set[Path]:
        """The folders to watch (a folder deleted since it was imported from cannot be)."""
        return {p.parent for p in self.watched if p.parent.is_dir()}

    def changed(self) -> bool:
        return _stamps(self.watched) != self.stamps

    def wants(self, _change: watchfiles.Change, path: str) -> bool:
        return Path(path) in self.watched


def run(file: str, build: Callable[[], Graph], render: Callable[[Graph], None],
        stop: threading.Event | None = None) -> None:
    """Render ``file`` (``build`` compiles it, ``render`` writes the images), then again on every
    change of a watched file, until ``stop`` is set or Ctrl-C (raised as KeyboardInterrupt).
    Raises CompileError only when there is nothing to watch: the file's folder does not exist."""
    import watchfiles  # here, not at the top: see the module's docstring

    session = _Session(file, build, render)
    click.echo(f"watching {session.root.name}; Ctrl-C to stop", err=True)
    session.attempt()
    while stop is None or not stop.is_set():
        folders = session.folders()
        if not folders:
            missing = session.root.parent
            raise CompileError(Diagnostic(f"cannot watch '{file}': the folder '{missing}' does not exist", None))
        for changes in watchfiles.watch(*sorted(folders), watch_filter=session.wants, stop_event=stop,
                                        rust_timeout=WAKE_MS, yield_on_timeout=True, recursive=False):
            if changes or session.changed():
                session.attempt()
                if session.folders() != folders:
                    break  # watch the new set of folders
        else:
            return  # stopped
