"""A worker process that runs the oracle one input at a time, so that a hang or a crash costs one
input and not the campaign.

The worker is forked from a process that has already imported texgraph (starting costs nothing
per input).  Before each stage it sets its CPU-time limit to what it has used plus
:data:`CPU_LIMIT_S`: a stage that spins past that is killed by SIGXCPU, which the parent reports
as a hang of that stage and answers by forking a fresh worker.  A stage blocked without using CPU
is caught by a wall-clock limit.  The address space is bounded too, so a runaway allocation ends
in a MemoryError (a traceback finding) instead of taking the machine.
"""
from __future__ import annotations

import multiprocessing as mp
import resource
import signal
import tempfile
from multiprocessing.connection import Connection
from pathlib import Path
from typing import Callable

from .oracle import Finding, Outcome, examine
from .seeds import link_resources

CPU_LIMIT_S = 10
WALL_LIMIT_S = 120
MEMORY_LIMIT = 6 << 30

# examine(data, path, stage) -> Outcome: the oracle, or a stand-in in the sandbox's own tests.
Examine = Callable[[bytes, Path, Callable[[str], None]], Outcome]


def _worker(conn: Connection, folder: str, examine_fn: Examine, cpu_limit: float) -> None:
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT, MEMORY_LIMIT))
    signal.signal(signal.SIGXCPU, signal.SIG_DFL)  # over the limit: die (the parent reports it)
    path = Path(folder) / "input.tg"

    def stage(name: str) -> None:
        usage = resource.getrusage(resource.RUSAGE_SELF)
        used = usage.ru_utime + usage.ru_stime
        resource.setrlimit(resource.RLIMIT_CPU, (int(used + cpu_limit) + 1, resource.RLIM_INFINITY))
        conn.send(("stage", name))

    while True:
        try:
            data = conn.recv()
        except EOFError:
            return
        conn.send(("done", examine_fn(data, path, stage).to_dict()))


class Sandbox:
    """Runs :func:`fuzzing.oracle.examine` (or ``examine_fn``) on inputs in a forked worker, in a
    temporary folder that looks like ``examples/`` (so imports and textures of the seeds resolve)."""

    def __init__(self, examine_fn: Examine = examine, cpu_limit: float = CPU_LIMIT_S,
                 wall_limit: float = WALL_LIMIT_S) -> None:
        self._examine = examine_fn
        self._cpu_limit = cpu_limit
        self._wall_limit = wall_limit
        self._tmp = tempfile.TemporaryDirectory(prefix="texgraph-fuzz-")
        self.folder = Path(self._tmp.name)
        link_resources(self.folder)
        self._proc: mp.Process | None = None
        self._conn: Connection | None = None

    def _start(self) -> None:
        ctx = mp.get_context("fork")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_worker, args=(child, str(self.folder), self._examine, self._cpu_limit),
                                 daemon=True)
        self._proc.start()
        child.close()

    def run(self, data: bytes) -> Outcome:
        """The outcome of one input; a hang or a dead worker is a finding of the stage it was in."""
        if self._proc is None or not self._proc.is_alive():
            self._start()
        assert self._conn is not None and self._proc is not None
        self._conn.send(data)
        stage = "start"
        while True:
            if not self._conn.poll(self._wall_limit):
                self._stop()
                return Outcome("rejected", [Finding("hang", stage, f"no answer in {self._wall_limit} s (wall clock)")])
            try:
                kind, value = self._conn.recv()
            except (EOFError, ConnectionError):
                return self._died(stage)
            if kind == "stage":
                stage = value
            else:
                return Outcome.from_dict(value)

    def _died(self, stage: str) -> Outcome:
        assert self._proc is not None
        self._proc.join(5)
        code = self._proc.exitcode
        self._proc = None
        if code == -signal.SIGXCPU:
            return Outcome("rejected", [Finding("hang", stage, f"over {self._cpu_limit} s of CPU")])
        return Outcome("rejected", [Finding("traceback", stage, f"the worker died (exit status {code})")])

    def _stop(self) -> None:
        if self._proc is not None:
            self._proc.kill()
            self._proc.join(5)
        self._proc = None

    def close(self) -> None:
        """Stop the worker and remove the folder."""
        if self._conn is not None:
            self._conn.close()
        self._stop()
        self._tmp.cleanup()

    def __enter__(self) -> "Sandbox":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
