"""Compile time against the size of the input: nodes, outputs, fn depth and ramp stops; with
``--gl``, also graphs of 10,000 and 50,000 nodes (tests/test_large_graphs.py's chain, wide sum and
deep nesting) compiled by texgraph, then linked and drawn by the GL driver.

Each family of generated sources grows one dimension (a chain of N ``let``s, N outputs, a chain of
N fns each calling the previous, a ramp of N stops); the whole compile (parse, resolve, passes,
GLSL for glsl330) is timed in CPU time at each N, and the growth exponent is the slope of log time
against log N between the two largest sizes (1 is linear, 2 quadratic).
"""
from __future__ import annotations

import math
import time
from functools import partial

from common import emit, median_time, table

from texgraph.backends.glsl import generate
from texgraph.pipeline import compile_text

cpu_time = partial(median_time, clock=time.process_time)
SIZES = (250, 500, 1000, 2000)


def let_chain(n: int) -> str:
    return "let a0 = position.x\n" + "".join(f"let a{i} = a{i - 1} * 1.0001 + {i}\n" for i in range(1, n)) + \
        f"output o: float = a{n - 1}\n"


def outputs(n: int) -> str:
    return "let p = position * 3\n" + "".join(f"output o{i}: float = fract(p.x * {i + 1}) + {i}\n" for i in range(n))


def fn_chain(n: int) -> str:
    return "fn f0(x: float) -> float {\n    return x * 1.5\n}\n" + \
        "".join(f"fn f{i}(x: float) -> float {{\n    return f{i - 1}(x) + {i}\n}}\n" for i in range(1, n)) + \
        f"output o: float = f{n - 1}(position.x)\n"


def ramp_stops(n: int) -> str:
    stops = ", ".join(f"({i / (n - 1)!r}, {(i * 7919 % n) / n!r})" for i in range(n))
    return f"output o: float = ramp(position.x, [{stops}])\n"


# (fn depth stops below the resolver's limit of 1000 nested definitions)
FAMILIES = [("nodes (a chain of lets)", let_chain, SIZES), ("outputs", outputs, SIZES),
            ("fn depth (each calls the previous)", fn_chain, (100, 200, 400, 800)), ("ramp stops", ramp_stops, SIZES)]


def compile_once(src: str) -> None:
    generate(compile_text(src, "scaling.tg").graph, "glsl330")


def run() -> str:
    rows = []
    for label, make, sizes in FAMILIES:
        times = [cpu_time(partial(compile_once, make(n)), runs=3 if n <= 500 else 1) for n in sizes]
        slope = math.log(times[-1] / times[-2]) / math.log(sizes[-1] / sizes[-2])
        rows.append([label, *[f"{t:.2f} s (N = {n})" for n, t in zip(sizes, times)], f"{slope:.2f}"])
    header = ["grows with", "smallest", "", "", "largest", "exponent"]
    return "\n".join([
        "## Compile time against input size", "",
        "`benchmarks/scaling.py`: a whole compile (parse, resolve, passes, glsl330) of generated sources "
        "that grow one dimension, CPU time; the exponent is the slope of log time against log N over the "
        "last doubling (1: linear).", "",
        table(header, rows), ""])


def run_gl(sizes=(10_000, 50_000)) -> str:
    """texgraph's compile, the driver's link (``program()``) and the first 64x64 draw (where
    llvmpipe generates its code) of the large graphs, each once, wall clock."""
    import os
    import sys
    from pathlib import Path

    import moderngl

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
    from test_large_graphs import SHAPES, node_count

    from texgraph.backends import glcontext

    os.environ["MESA_SHADER_CACHE_DISABLE"] = "true"  # every link a real one (read when the context starts)
    ctx = glcontext.context()
    fbo = ctx.simple_framebuffer((64, 64))
    fbo.use()
    rows = []
    for n in sizes:
        for shape, make in SHAPES.items():
            start = time.perf_counter()
            graph = compile_text(make(n), f"{shape}.tg").graph
            code = generate(graph, "glsl330", standalone=True).code
            compiled = time.perf_counter() - start
            start = time.perf_counter()
            program = ctx.program(vertex_shader=glcontext.VERTEX, fragment_shader=code)
            linked = time.perf_counter() - start
            start = time.perf_counter()
            ctx.vertex_array(program, []).render(moderngl.TRIANGLES, vertices=3)
            ctx.finish()
            drawn = time.perf_counter() - start
            rows.append([shape, f"{node_count(graph):,}", f"{compiled:.1f}", f"{linked:.1f}", f"{drawn:.1f}"])
    return "\n".join([
        "## Large graphs on GL", "",
        f"`benchmarks/scaling.py --gl` on {glcontext.renderer()}: seconds for texgraph's compile (source to "
        "standalone GLSL), the driver's link and the first draw (llvmpipe generates its machine code "
        "there).", "",
        table(["graph", "nodes", "texgraph compile (s)", "link (s)", "first draw (s)"], rows), ""])


if __name__ == "__main__":
    import sys

    emit(run() + ("\n" + run_gl() if "--gl" in sys.argv else ""))
