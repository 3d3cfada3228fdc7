"""Start-up of the command line: the CPU time of whole ``texgraph`` processes against the CPU time
of ``python -c "import numpy"`` (the floor: every command imports numpy, as the ops are defined
with it), and which heavy third-party modules each command imports.

Each command is run as a fresh process, ``REPEATS`` times, the commands interleaved (one of each
in turn), so that other load on the machine falls on all of them alike.  The CPU time of a process
is its user + system time as the kernel reports it when it ends (``os.wait4``), which other
processes do not inflate the way they inflate wall time; wall times are shown beside it.

Python's own bytecode caches are warm (the first, untimed round writes them).  The heavy modules
are found by running each command under ``python -X importtime``.

:func:`gl_run` measures GL start-up: ``texgraph render --backend gl`` of one example as whole
processes, with texgraph's program-binary cache (texgraph/backends/programcache.py) and Mesa's own
on-disk shader cache each cold, warm or off, and where one render's time goes.
"""
from __future__ import annotations

import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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
# For comparison (when MaterialX is installed): a MaterialX script that loads its standard library
# and generates the GLSL of one fractal3d node, as benchmarks/materialx.py builds it.
_MATERIALX_SCRIPT = """
import MaterialX as mx
from MaterialX import PyMaterialXGenGlsl as mxgl, PyMaterialXGenShader as mxgs
lib = mx.createDocument()
search = mx.getDefaultDataSearchPath()
mx.loadLibraries(mx.getDefaultDataLibraryFolders(), search, lib)
doc = mx.createDocument(); doc.importLibrary(lib)
ng = doc.addNodeGraph("NG_fbm")
pos = ng.addNode("position", "pos", "vector3")
mul = ng.addNode("multiply", "scaled", "vector3"); mul.setConnectedNode("in1", pos); mul.setInputValue("in2", 8.0)
f = ng.addNode("fractal3d", "fbm", "float"); f.setConnectedNode("position", mul); f.setInputValue("octaves", 6)
out = ng.addOutput("out", "float"); out.setConnectedNode(f)
gen = mxgl.GlslShaderGenerator.create(); ctx = mxgs.GenContext(gen); ctx.registerSourceCodeSearchPath(search)
print(gen.generate("fbm", out, ctx).getSourceCode(mxgs.PIXEL_STAGE))
"""
try:
    import importlib.util as _util

    if _util.find_spec("MaterialX") is not None:
        COMMANDS.append(("a MaterialX script: load its library, generate `fractal3d`'s GLSL",
                         [PYTHON, "-c", _MATERIALX_SCRIPT]))
except (ImportError, ValueError):
    pass
_COUNTED = 4  # the aim covers COMMANDS[1:4]: --help, check and compile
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


# Where `texgraph check EXAMPLE`'s CPU time goes, stage by stage in one process (CPU time).
_STAGES = r"""
import json, sys, time
t = time.process_time
s0 = t(); import numpy
s1 = t(); import click
s2 = t(); import lark
s3 = t(); import texgraph.cli, texgraph.commands.build
s4 = t(); from texgraph.lang.parse import parser; parser()
s5 = t(); from texgraph.pipeline import compile_file; compile_file(sys.argv[1])
s6 = t()
print(json.dumps({"interpreter start-up": s0, "numpy": s1 - s0, "click": s2 - s1, "lark": s3 - s2,
                  "texgraph's modules": s4 - s3, "parser tables (from the cache)": s5 - s4,
                  "compiling the example (first compile: the op registry loads)": s6 - s5}))
"""


def stages(repeats: int = REPEATS) -> dict[str, float]:
    runs = []
    for _ in range(repeats):
        p = subprocess.run([PYTHON, "-c", _STAGES, EXAMPLE], cwd=ROOT, env=_ENV, capture_output=True, text=True)
        if p.returncode != 0:
            raise SystemExit(p.stderr[-2000:])
        runs.append(json.loads(p.stdout))
    return {k: statistics.median(r[k] for r in runs) for k in runs[0]}


def run() -> str:
    load = os.getloadavg()[0]
    times = measure()
    parts = stages()
    base_cpu, base_wall = times[COMMANDS[0][0]]
    rows = []
    worst = 0.0
    for label, argv in COMMANDS:
        c, w = times[label]
        ratio = c / base_cpu
        if 0 < COMMANDS.index((label, argv)) < _COUNTED:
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
        "module only when the command runs (`texgraph --help` lists the commands from the registry's "
        "summaries, importing no command module, no numpy and no lark); OpenImageIO, OpenColorIO and "
        "watchfiles are imported inside the functions that use them (moderngl already was), with a "
        "comment at each saying why; hex colours in the built-in OpenColorIO config are decoded through a "
        "table of OpenColorIO's own results for the 256 8-bit codes (`texgraph/io/color.py`, held equal "
        "to OpenColorIO by a test), so compiling a graph does not load OpenColorIO; and lark's LALR "
        "tables for the grammar are kept in texgraph's cache directory instead of being built at every "
        "start (`texgraph/io/cache.py`). `tests/test_startup.py` checks the imports.",
        "",
        f"Where the CPU time of `texgraph check {EXAMPLE}` goes, stage by stage in one process (medians of "
        f"{REPEATS}):",
        "",
        table(["stage", "CPU time"], [[k, ms(v)] for k, v in parts.items()]),
        "",
        "What is left above the numpy floor is lark's import, texgraph's own modules (dozens of dataclasses "
        "and the op families, imported by the pipeline) and the first compile (the op registry); those are "
        "in the compiler's modules, not the command line's, and are not yet cut down.",
    ])


GL_EXAMPLE = "examples/smoke.tg"
GL_SIZE = 1024
GL_REPEATS = 5
# Where one render's time goes, in a process of its own: the phases of texgraph.backends.gl.render.
_PHASES = r"""
import json, sys, time
t = time.perf_counter
t0 = t()
from texgraph.backends import gl, programcache
from texgraph.pipeline import compile_file
t1 = t(); ctx = gl.context()
t2 = t(); graph = compile_file(sys.argv[1]).graph
size = int(sys.argv[2])
t3 = t()
with gl.Prepared(graph, size, size) as frame:
    t4 = t5 = t(); frame.draw()
    t6 = t(); frame.draw()
    t7 = t(); frame.images()
    t8 = t()
print(json.dumps({"cache": programcache.STATS.last, "import": t1 - t0, "context": t2 - t1, "compile": t3 - t2,
                  "program": t4 - t3, "first draw": t6 - t5, "second draw": t7 - t6, "read back": t8 - t7}))
"""


def _gl_scenarios(root: Path) -> dict[str, dict]:
    """label -> (environment, caches to empty before each run)."""
    tg, mesa = root / "texgraph", root / "mesa"
    base = {"TEXGRAPH_CACHE_DIR": str(tg), "MESA_SHADER_CACHE_DIR": str(mesa), "MESA_SHADER_CACHE_DISABLE": "false"}
    return {
        "first render: both caches empty": (base, [tg, mesa]),
        "second render: both caches warm": (base, []),
        "texgraph's cache warm, Mesa's emptied": (base, [mesa]),
        "Mesa's cache warm, texgraph's off (`TEXGRAPH_NO_CACHE=1`)": ({**base, "TEXGRAPH_NO_CACHE": "1"}, []),
        "both off (`MESA_SHADER_CACHE_DISABLE=true`: no binary formats)": (
            {**base, "MESA_SHADER_CACHE_DISABLE": "true"}, []),
    }


def gl_run() -> str:
    from texgraph.backends import gl

    renderer = gl.renderer()
    root = Path(tempfile.mkdtemp(prefix="texgraph-glstart-"))
    out = root / "out.exr"
    render = [PYTHON, "-m", "texgraph", "render", "--backend", "gl", GL_EXAMPLE, "-o", str(out), "--size",
              str(GL_SIZE), "--output", "alpha"]
    scenarios = _gl_scenarios(root)
    cpu: dict[str, list[float]] = {k: [] for k in scenarios}
    wall: dict[str, list[float]] = {k: [] for k in scenarios}
    phases: dict[str, list[dict]] = {k: [] for k in scenarios}
    global _ENV
    saved = _ENV
    try:
        for rep in range(GL_REPEATS + 1):  # the first round warms Python's caches and is not counted
            for label, (env, empty) in scenarios.items():
                for folder in empty:
                    shutil.rmtree(folder, ignore_errors=True)
                _ENV = {**os.environ, **env}
                c, w = run_once(render)
                for folder in empty:
                    shutil.rmtree(folder, ignore_errors=True)
                p = subprocess.run([PYTHON, "-c", _PHASES, GL_EXAMPLE, str(GL_SIZE)], cwd=ROOT, env=_ENV,
                                   capture_output=True, text=True)
                if p.returncode != 0:
                    raise SystemExit(p.stderr[-2000:])
                if rep:
                    cpu[label].append(c)
                    wall[label].append(w)
                    phases[label].append(json.loads(p.stdout))
    finally:
        _ENV = saved
        shutil.rmtree(root, ignore_errors=True)
    first = next(iter(scenarios))
    second = "second render: both caches warm"
    rows, gl_start = [], {}
    for label in scenarios:
        ph = phases[label]
        med = {k: statistics.median(d[k] for d in ph) for k in ph[0] if k != "cache"}
        # GL start-up: what the program and the first draw cost beyond drawing a frame.
        gl_start[label] = statistics.median(d["program"] + d["first draw"] - d["second draw"] for d in ph)
        rows.append([label, ms(statistics.median(wall[label])), ms(statistics.median(cpu[label])),
                     "/".join(sorted({d["cache"] for d in ph})), ms(med["program"]), ms(med["first draw"]),
                     ms(med["second draw"]), f"**{ms(gl_start[label])}**", ms(med["context"]),
                     ms(med["import"] + med["compile"])])
    return "\n".join([
        "## GL start-up",
        "",
        f"`benchmarks/startup.py` (`gl_run`): `texgraph render --backend gl {GL_EXAMPLE} --output alpha --size "
        f"{GL_SIZE}` to EXR as whole processes, {GL_REPEATS} of each case, interleaved, on **{renderer}**; medians. "
        "Then, in a process of its own under the same caches, where one render's time goes: the program "
        "(texgraph's cache, else compile and link), the first draw (where llvmpipe compiles the shader to machine "
        "code with LLVM) and the second, the context, and importing plus compiling the graph. texgraph keeps "
        "linked program binaries in `~/.cache/texgraph/programs` (`texgraph/backends/programcache.py`); Mesa keeps "
        "its own compiled shaders, llvmpipe's machine code included, in `~/.cache/mesa_shader_cache` unless "
        "`MESA_SHADER_CACHE_DISABLE` is set.",
        "",
        table(["case", "end to end (wall)", "CPU", "texgraph cache", "program", "first draw", "second draw",
               "GL start-up", "context", "import + compile"], rows),
        "",
        "GL start-up is the program plus the first draw less the second: what the driver's compiling costs "
        "beyond drawing the frame. "
        f"A second render of an unchanged graph takes {statistics.median(wall[second]) / statistics.median(wall[first]):.2f}× "
        f"the first end to end, and its GL start-up {ms(gl_start[second])} against {ms(gl_start[first])} "
        f"({gl_start[first] / max(gl_start[second], 1e-9):.1f}× less); the rest of a render is the frame itself, "
        "importing and compiling the graph, the context and writing the image. On llvmpipe, program binaries exist only while Mesa's shader cache is on "
        "(`GL_NUM_PROGRAM_BINARY_FORMATS` is 1 with it, 0 with `MESA_SHADER_CACHE_DISABLE=true`, when texgraph "
        "compiles from source every time). A binary skips compiling and linking the GLSL, but not llvmpipe's "
        "compilation of the shader to machine code at the first draw, which is most of a cold start: only Mesa's "
        "own cache avoids that (the row with Mesa's cache emptied). GPU drivers' binaries usually hold the "
        "compiled machine code, so there the binary should be most of the saving; not measured here (no GPU "
        "on this machine).",
    ])


if __name__ == "__main__":
    emit(run())
    emit(gl_run())
