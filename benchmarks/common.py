"""Shared pieces of the benchmark scripts: timing, machine facts, Markdown tables and a fragment
shader drawn over a float target."""
from __future__ import annotations

import os
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Callable, Sequence

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.tg"))


def median_time(fn: Callable[[], object], runs: int, warmup: int = 1,
                clock: Callable[[], float] = time.perf_counter) -> float:
    """Median time of ``fn()`` in seconds over ``runs`` calls, after ``warmup`` untimed ones.

    ``clock`` is wall time by default; ``time.process_time`` (this process's CPU time) suits
    single-threaded work on a shared machine, where other processes inflate wall time."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(runs):
        t0 = clock()
        fn()
        times.append(clock() - t0)
    return statistics.median(times)


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def machine_facts() -> list[tuple[str, str]]:
    """What the numbers were measured on (run_all.py adds the GL renderer and the date)."""
    import numpy

    from texgraph import __version__

    return [
        ("CPU", f"{cpu_model()}, {os.cpu_count()} logical cores"),
        ("OS", platform.platform()),
        ("Python", f"{platform.python_implementation()} {platform.python_version()}"),
        ("numpy", numpy.__version__),
        ("texgraph", __version__),
        ("load average when started", f"{os.getloadavg()[0]:.2f} (1-minute average; other work on the "
                                       "machine slows the GL wall times, not the CPU times)"),
    ]


def table(header: Sequence[str], rows: Sequence[Sequence[object]]) -> str:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def ms(seconds: float) -> str:
    return f"{seconds * 1e3:.2f} ms" if seconds < 0.1 else f"{seconds * 1e3:.0f} ms"


def emit(section: str) -> None:
    """Print a section when a benchmark runs on its own."""
    sys.stdout.write(section.rstrip() + "\n")


class ShaderFrame:
    """A fragment shader (texgraph's full-screen vertex shader before it) drawn over a size² RGBA
    float target of its own, with ``textures`` bound to units in order (each name's sampler
    uniform set to its unit) and ``uniforms`` set where the program has them; ``tg_resolution`` is
    the target's size.  ``link`` and ``first_draw`` are the seconds the driver took to link the
    program and for the first draw (where llvmpipe generates the machine code)."""

    def __init__(self, ctx, code: str, size: int, textures: dict | None = None, uniforms: dict | None = None):
        from texgraph.backends.glcontext import VERTEX

        self.ctx, self.size = ctx, size
        t0 = time.perf_counter()
        self.program = ctx.program(vertex_shader=VERTEX, fragment_shader=code)
        self.link = time.perf_counter() - t0
        for name, value in {"tg_resolution": (float(size), float(size)), **(uniforms or {})}.items():
            if name in self.program:
                self.program[name].value = value
        self.textures = list(enumerate((textures or {}).values()))
        for unit, name in enumerate(textures or {}):
            if name in self.program:
                self.program[name].value = unit
        self.vao = ctx.vertex_array(self.program, [])
        self.target = ctx.texture((size, size), 4, dtype="f4")
        self.fbo = ctx.framebuffer(color_attachments=[self.target])
        t0 = time.perf_counter()
        self.draw()
        self.first_draw = time.perf_counter() - t0

    def draw(self) -> None:
        """One frame, waited for."""
        for unit, tex in self.textures:
            tex.use(unit)
        self.fbo.use()
        self.ctx.viewport = (0, 0, self.size, self.size)
        self.vao.render(mode=self.ctx.TRIANGLES, vertices=3)
        self.ctx.finish()

    def rgba(self) -> np.ndarray:
        """A frame's pixels as GL reads them: (size, size, 4) float32, the bottom row first."""
        self.draw()
        return np.frombuffer(self.fbo.read(components=4, dtype="f4"), dtype=np.float32).reshape(self.size, self.size, 4)

    def release(self) -> None:
        """The program, target and framebuffer (the textures stay the caller's)."""
        for obj in (self.fbo, self.target, self.vao, self.program):
            obj.release()


def interleaved(frames: Sequence, runs: int) -> list[float]:
    """Median time of each frame's ``draw()``, the frames drawn in turn ``runs`` times so that
    drift on a shared machine slows all of them alike."""
    times: list[list[float]] = [[] for _ in frames]
    for _ in range(runs):
        for f, out in zip(frames, times):
            t0 = time.perf_counter()
            f.draw()
            out.append(time.perf_counter() - t0)
    return [statistics.median(t) for t in times]
