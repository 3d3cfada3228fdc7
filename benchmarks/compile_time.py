"""Compile time of every example, in process: parse, resolve, passes, GLSL generation.

Each stage is timed on its own (median of RUNS runs after a warm-up); the total is the median of
whole compiles.  Compiling is single-threaded, so the times are this process's CPU time, which other
work on the machine does not inflate (on an idle machine it equals wall time).  Building the LALR
parser and loading the op registry happen once per process and are reported separately.
"""
from __future__ import annotations

import time
from functools import partial

from common import EXAMPLES, ROOT, emit, median_time, ms, table

from texgraph.backends.glsl import generate
from texgraph.lang import parse
from texgraph.lang.resolve import resolve
from texgraph.ops import registry
from texgraph.pipeline import optimise

RUNS = 25
AIM = 0.020
cpu_time = partial(median_time, clock=time.process_time)


def one_time_costs() -> list[tuple[str, float]]:
    parse.parser.cache_clear()
    t0 = time.process_time()
    parse.parser()
    t1 = time.process_time()
    registry.all_ops()
    t2 = time.process_time()
    return [("building the LALR parser from grammar/texgraph.lark", t1 - t0),
            ("loading the op registry", t2 - t1)]


def measure(path) -> dict[str, float]:
    module = parse.parse_file(path)
    graph = resolve(module)
    optimised = optimise(graph).graph

    def whole():
        generate(optimise(resolve(parse.parse_file(path))).graph, "glsl330")

    return {
        "parse": cpu_time(lambda: parse.parse_file(path), RUNS),
        "resolve": cpu_time(lambda: resolve(module), RUNS),
        "passes": cpu_time(lambda: optimise(graph), RUNS),
        "glsl": cpu_time(lambda: generate(optimised, "glsl330"), RUNS),
        "total": cpu_time(whole, RUNS),
        "nodes": len(graph.nodes),
        "after passes": len(optimised.nodes),
    }


def run() -> str:
    once = one_time_costs()
    rows, worst, worst_scene = [], 0.0, 0.0
    for path in EXAMPLES:
        m = measure(path)
        if path.stem.startswith("scene_"):
            worst_scene = max(worst_scene, m["total"])
        else:
            worst = max(worst, m["total"])
        rows.append([f"`{path.relative_to(ROOT).as_posix()}`", f"{m['nodes']} → {m['after passes']}",
                     ms(m["parse"]), ms(m["resolve"]), ms(m["passes"]), ms(m["glsl"]), f"**{ms(m['total'])}**"])
    verdict = "meets" if worst < AIM else "misses"
    return "\n".join([
        "## Compile time",
        "",
        f"Each example compiled in process to glsl330 (every output), median of {RUNS} runs after a warm-up, "
        "in CPU time of the process (single-threaded work; other load on the machine does not count). "
        "Nodes: IR nodes after resolve → after the passes. The stage columns are timed separately, "
        "so they need not add up to the total exactly.",
        "",
        table(["example", "nodes", "parse", "resolve", "passes", "GLSL", "total"], rows),
        "",
        f"Slowest texture graph: {ms(worst)}; the aim is under {ms(AIM)} per example, which this {verdict}. "
        f"A scene (`scene_*.tg`) compiles a whole renderer, camera rays, every object's intersection, "
        f"selection and shading, into 300 to 800 nodes, and the aim does not cover it: the slowest "
        f"takes {ms(worst_scene)}, most of it in the passes over the derivative of the intersections.",
        "",
        "Once per process, before the first compile: " +
        "; ".join(f"{what} {ms(t)}" for what, t in once) + ".",
    ])


if __name__ == "__main__":
    emit(run())
