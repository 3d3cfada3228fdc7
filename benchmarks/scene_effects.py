"""What the effect economy saves: each scene example's frame time as compiled (only the effects it
uses) against the same scene with every shading effect forced on (a tangent frame and normal
mapping on every object, GGX specular and environment reflections on every material:
``texgraph.scene.assemble.run(force_effects=True)``), on both backends, at 256×192.  The forced
flat normal is a uniform, so that no GLSL compiler can fold the tangent frame away.

CPU times are this process's CPU time for one ``interp.evaluate`` (median of 3); GL times are the
draw plus ``glFinish`` of a prepared program (median of 9, the two variants interleaved), so
neither includes compiling.  The mesh pass, which does not depend on the effects, runs once
beforehand and both variants shade its records.
"""
from __future__ import annotations

import os
import time

from common import EXAMPLES, emit, median_time, ms, table

from texgraph.backends import gl, interp
from texgraph.backends.glsl import generate
from texgraph.lang.parse import parse_file
from texgraph.lang.resolve import resolve
from texgraph.passes import effects
from texgraph.pipeline import optimise
from texgraph.scene import render as scene_render

W, H = 256, 192
CPU_RUNS = 3
GL_RUNS = 9
os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")


def scenes() -> list:
    out = []
    for path in EXAMPLES:
        graph = resolve(parse_file(path))
        if graph.scene is not None:
            out.append(path)
    return out


def measure(path) -> list:
    built = optimise(resolve(parse_file(path))).graph
    forced = optimise(resolve(parse_file(path)), force_effects=True).graph
    # The forced graph reads every mesh record the built one does, and more (the tangent frame).
    extra = scene_render.mesh_records(forced, W, H, "cpu")
    row = [path.stem]
    for g in (built, forced):
        row.append(f"{len(g.nodes)} / {len(effects.analyse(g))}")
    cpu = [median_time(lambda g=g: interp.evaluate(g, W, H, extra=extra), CPU_RUNS, clock=time.process_time)
           for g in (built, forced)]
    with gl.Prepared(built, W, H, extra=extra) as a, gl.Prepared(forced, W, H, extra=extra) as b:
        for frame in (a, b):
            frame.draw()  # llvmpipe compiles the shader on the first draw
        times: dict[int, list[float]] = {0: [], 1: []}
        for _ in range(GL_RUNS):
            for k, frame in enumerate((a, b)):
                t0 = time.perf_counter()
                frame.draw()
                times[k].append(time.perf_counter() - t0)
    gpu = [sorted(t)[len(t) // 2] for t in times.values()]
    sizes = [len(generate(g).code) for g in (built, forced)]
    row += [ms(cpu[0]), ms(cpu[1]), f"{cpu[1] / cpu[0]:.2f}", ms(gpu[0]), ms(gpu[1]), f"{gpu[1] / gpu[0]:.2f}",
            f"{sizes[0]:,} / {sizes[1]:,}"]
    return row


def run() -> str:
    rows = [measure(p) for p in scenes()]
    header = ["scene", "nodes / effects, as built", "forced", "cpu as built", "cpu forced", "cpu ratio",
              "gl as built", "gl forced", "gl ratio", "GLSL bytes"]
    return "\n".join([
        "## Scenes: effects as needed against every effect forced on",
        "",
        __doc__.strip().split("\n\n")[0].replace("\n", " "),
        "",
        f"`benchmarks/scene_effects.py`, {W}×{H}; a ratio is the forced frame time over the built one.",
        "",
        table(header, rows),
        "",
        "Shading runs once per pixel, after the hit's material is picked, so forcing GGX and "
        "reflections costs little where some material already needed them; the tangent frame is "
        "the expensive effect, since it differentiates every object's intersection (scene_mirror, "
        "scene_room). The GL frames of scene_room and scene_filters are dominated by texture "
        "taps, which forcing does not add.",
        "",
    ])


if __name__ == "__main__":
    emit(run())
