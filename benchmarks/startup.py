"""Start-up of the command line: the CPU time of whole ``texgraph`` processes against the CPU time
of ``python -c "import numpy"`` (the floor: every command imports numpy, as the ops are defined
with it), and which heavy third-party modules each command imports.

Each command is run as a fresh process, ``REPEATS`` times, the commands interleaved (one of each
in turn), so that other load on the machine falls on all of them alike.  The CPU time of a process
is its user + system time as the kernel reports it when it ends (``os.wait4``), which other
processes do not inflate the way they inflate wall time; wall times are shown beside it.

Python's own bytecode caches are warm (the first, untimed round writes them).  The heavy modules
are found by running each command under ``python -X importtime``.
"""
from __future__ import annotations

import os
import statistics
import subprocess
import sys
import time

from common import ROOT, emit, ms, table

PYTHON = sys.executable
REPEATS = 15
AIM = 1.5
EXAMPLE = "examples/marble.tg"
HEAVY = ("OpenImageIO", "PyOpenColorIO", "moderngl", "watchfiles", "glcontext", "pygls")
# (label, argv).  The console script is what a user runs; ``-m texgraph`` is the same code.
COMMANDS = [
    ('`python -c "import numpy"`', [PYTHON, "-c", "import numpy"]),
    ("`texgraph --help`", [PYTHON, "-m", "texgraph", "--help"]),
    (f"`texgraph check {EXAMPLE}`", [PYTHON, "-m", "texgraph", "check", EXAMPLE]),
    (f"`texgraph compile {EXAMPLE}`", [PYTHON, "-m", "texgraph", "compile", EXAMPLE]),
    ("`texgraph ops fbm`", [PYTHON, "-m", "texgraph", "ops", "fbm"]),
]
_ENV = {**os.environ, "PYTHONDONTWRITEBYTECODE": ""}


def run_once(argv: list[str]) -> tuple[float, float]:
    """(CPU seconds, wall seconds) of one whole process."""
    t0 = time.perf_counter()
    proc = subprocess.Popen(argv, cwd=ROOT, env=_ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(argv)} exited with {proc.returncode}")
    return usage.ru_utime + usage.ru_stime, wall


def heavy_imports(argv: list[str]) -> list[str]:
    """The HEAVY modules that ``python -X importtime`` shows the command importing."""
    out = subprocess.run([argv[0], "-X", "importtime", *argv[1:]], cwd=ROOT, env=_ENV, capture_output=True,
                         text=True).stderr
    seen = {line.rsplit("|", 1)[1].strip() for line in out.splitlines() if line.startswith("import time:")}
    return [m for m in HEAVY if m in seen]


def measure(repeats: int = REPEATS) -> dict[str, tuple[float, float]]:
    for _, argv in COMMANDS:  # warm the bytecode caches and the page cache
        run_once(argv)
    cpu: dict[str, list[float]] = {label: [] for label, _ in COMMANDS}
    wall: dict[str, list[float]] = {label: [] for label, _ in COMMANDS}
    for _ in range(repeats):
        for label, argv in COMMANDS:
            c, w = run_once(argv)
            cpu[label].append(c)
            wall[label].append(w)
    return {label: (statistics.median(cpu[label]), statistics.median(wall[label])) for label, _ in COMMANDS}


def run() -> str:
    load = os.getloadavg()[0]
    times = measure()
    base_cpu, base_wall = times[COMMANDS[0][0]]
    rows = []
    worst = 0.0
    for label, argv in COMMANDS:
        c, w = times[label]
        ratio = c / base_cpu
        if label != COMMANDS[0][0] and "ops" not in label:
            worst = max(worst, ratio)
        heavy = ", ".join(heavy_imports(argv)) or "none"
        rows.append([label, ms(c), f"**{ratio:.2f}**", ms(w), heavy])
    verdict = "meets" if worst <= AIM else "misses"
    return "\n".join([
        "## Start-up",
        "",
        f"`benchmarks/startup.py`: whole processes, each command run {REPEATS} times, the commands "
        "interleaved; CPU time (user + system, from `os.wait4`) and wall time, medians, warm bytecode "
        f"caches; the 1-minute load average was {load:.2f} when it started, which inflates the wall "
        "times, not the CPU times. The ratio is the CPU time over that of `python -c \"import numpy\"`. "
        "Heavy imports: which of " + ", ".join(f"`{m}`" for m in HEAVY)
        + " `python -X importtime` shows the command importing.",
        "",
        table(["command", "CPU time", "× numpy", "wall time", "heavy imports"], rows),
        "",
        f"The slowest of `--help`, `check` and `compile`: **{worst:.2f}×** the CPU time of importing numpy "
        f"(aim ≤ {AIM}×, which this {verdict}).",
        "",
        "How: `texgraph/cli.py` registers each command by the module that defines it and imports that "
        "module only when the command runs (`texgraph --help` reads the commands' one-line summaries "
        "from the registry, importing nothing); OpenImageIO, OpenColorIO, moderngl and watchfiles are "
        "imported inside the functions that use them (a comment at each says why); and hex colours in "
        "the built-in OpenColorIO config are decoded through a 256-entry table of OpenColorIO's own "
        "results (`texgraph.io.color`, held equal to OpenColorIO by a test), so compiling a graph "
        "does not load OpenColorIO. `tests/test_startup.py` checks the imports.",
    ])


if __name__ == "__main__":
    emit(run())
