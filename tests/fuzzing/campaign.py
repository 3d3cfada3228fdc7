"""A campaign: inputs drawn from :func:`fuzzing.mutators.fuzz_inputs`, each run in a sandbox
(some also through the language server), counted by outcome, and each distinct failure minimised.
"""
from __future__ import annotations

import hashlib
import random
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from hypothesis import HealthCheck, Phase, given, seed, settings

from .lsp_driver import LspServer, session
from .mutators import fuzz_inputs
from .oracle import KINDS, Finding, Outcome
from .reduce import minimise
from .sandbox import Sandbox


@dataclass
class Failure:
    """A distinct failure (by :meth:`Finding.signature`): how many inputs showed it, the first one
    and, once minimised, its smallest reproducer."""

    finding: Finding
    count: int
    example: bytes
    minimal: bytes | None = None


@dataclass
class Figures:
    """What a campaign did: inputs per outcome, inputs per kind of failure, distinct failures."""

    inputs: int = 0
    rejected: int = 0
    compiled: int = 0
    lsp_sessions: int = 0
    failing: dict[str, int] = field(default_factory=lambda: dict.fromkeys(KINDS, 0))
    failures: dict[tuple[str, str, str], Failure] = field(default_factory=dict)
    seconds: float = 0.0

    def add(self, data: bytes, outcome: Outcome, lsp: list[Finding] | None = None) -> None:
        self.inputs += 1
        self.rejected += outcome.status == "rejected"
        self.compiled += outcome.status == "compiled"
        self.lsp_sessions += lsp is not None
        findings = outcome.findings + (lsp or [])
        for kind in {f.kind for f in findings}:
            self.failing[kind] += 1
        for f in findings:
            key = f.signature()
            if key in self.failures:
                self.failures[key].count += 1
            else:
                self.failures[key] = Failure(f, 1, data)


def generate(count: int, seed_value: int) -> list[bytes]:
    """``count`` inputs from the strategies, the same ones for the same seed."""
    out: list[bytes] = []

    @seed(seed_value)
    @settings(max_examples=count, database=None, deadline=None, phases=[Phase.generate],
              suppress_health_check=list(HealthCheck))
    @given(fuzz_inputs())
    def draw(data: bytes) -> None:
        out.append(data)

    draw()
    return out[:count]


def run(inputs: list[bytes], jobs: int = 1, lsp_every: int = 0, seed_value: int = 0,
        progress: Callable[[Figures], None] | None = None) -> Figures:
    """Run every input in ``jobs`` sandboxes side by side; every ``lsp_every``-th input (0: none)
    also goes through a language-server session of random edits and requests."""
    figures = Figures()
    lock = threading.Lock()
    start = time.monotonic()
    queue = list(enumerate(inputs))

    def work(job: int) -> None:
        rng = random.Random(seed_value * 1000 + job)
        with Sandbox() as box:
            server = LspServer(box.folder) if lsp_every else None
            try:
                while True:
                    with lock:
                        if not queue:
                            return
                        i, data = queue.pop(0)
                    outcome = box.run(data)
                    lsp = None
                    if server is not None and i % lsp_every == 0:
                        lsp = session(server, data.decode("utf-8", "replace"), rng)
                    with lock:
                        figures.add(data, outcome, lsp)
                        figures.seconds = time.monotonic() - start
                        if progress is not None:
                            progress(figures)
            finally:
                if server is not None:
                    server.stop()

    threads = [threading.Thread(target=work, args=(j,)) for j in range(jobs)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    figures.seconds = time.monotonic() - start
    return figures


def minimise_failures(figures: Figures, max_seconds: float = 120.0) -> None:
    """Give each distinct failure (but the language server's, which depend on a random session)
    its smallest reproducer."""
    with Sandbox() as box:
        for key, failure in figures.failures.items():
            if key[1].startswith("lsp") or key[0] == "lsp":
                continue

            def fails(data: bytes, key=key) -> bool:
                return key in {f.signature() for f in box.run(data).findings}

            budget = max_seconds / 4 if key[0] == "hang" else max_seconds
            failure.minimal = minimise(failure.example, fails, max_seconds=budget)


def save(figures: Figures, folder: Path) -> list[Path]:
    """Write each failure's reproducer (minimal when known) to ``folder``; the paths."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for failure in figures.failures.values():
        data = failure.minimal if failure.minimal is not None else failure.example
        path = folder / f"{failure.finding.kind}-{hashlib.sha256(data).hexdigest()[:10]}.tg"
        path.write_bytes(data)
        paths.append(path)
    return paths
