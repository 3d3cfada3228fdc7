"""Bump mapping's accuracy and cost: a brick wall (examples/scene_relief.tg's height) seen from
near-normal to grazing, shaded flat, with the surface-gradient bump in world space (no tangent
frame) and in tangent space, and with Blinn's bump in the tangent frame; on the interpreter in
float32 and on GL, against the float64 interpreter's surface-gradient image (the reference: on a
plane the surface gradient is the displaced surface's exact normal).

Error: the RMSE and the largest difference of the shaded colour over the wall's pixels. CPU
times are this process's CPU time for one ``interp.evaluate`` (median of 3); GL times are the draw
plus ``glFinish`` of a prepared program (median of 9, the variants interleaved); neither includes
compiling.  Ratios are over the flat wall's frame in the same run.  The section is written into
docs/relief.md between its markers (``--write``), or printed.
"""
from __future__ import annotations

import os
import sys
import time

import numpy as np

from common import ROOT, emit, median_time, ms, table

from texgraph.backends import gl, interp
from texgraph.pipeline import compile_text

W, H = 256, 192
CPU_RUNS = 3
GL_RUNS = 9
os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")
OUT = ROOT / "docs" / "relief.md"
BEGIN, END = "<!-- benchmarks/relief.py: begin -->", "<!-- benchmarks/relief.py: end -->"

HEIGHT = """
let c = uv * (1, 2)
let t = (c.x * 64, (1 - c.y) * 64)
let course = sin(3.14159265 * (t.y + 0.5) / 8)
let odd = course < 0
let joint = if odd then cos(3.14159265 * (t.x + 0.5) / 16) else sin(3.14159265 * (t.x + 0.5) / 16)
let height = smoothstep(0.05, 0.3, min(abs(course), abs(joint))) + 0.15 * perlin(position * 40)
"""
VARIANTS = {
    "flat": "",
    "gradient, world": "normal: bump(height, 0.02, space: world), normal_space: world",
    "gradient, tangent": "normal: bump(height, 0.02)",
    "blinn, tangent": "normal: bump(height, 0.02, form: blinn)",
}
VIEWS = {"0°": 0.0, "60°": 60.0, "80°": 80.0}  # the angle between the view and the wall's normal


def source(view_deg: float, material: str) -> str:
    a = np.radians(view_deg)
    eye = (0.0, 0.75 + 2.2 * np.sin(a), 2.2 * np.cos(a))
    return (f"camera cam = perspective(eye: ({eye[0]:.6f}, {eye[1]:.6f}, {eye[2]:.6f}), target: (0, 0.75, 0), fov: 40)\n"
            "light l = directional(direction: (-0.7, -0.5, -0.5), intensity: 2.5)\n"
            "environment sky = uniform(#40485a)\n" + HEIGHT +
            f"material m = surface(albedo: (0.6, 0.3, 0.2), roughness: 0.6{', ' if material else ''}{material})\n"
            "object wall = plane(size: (4, 4), material: m, rotate: (90, 0, 0), translate: (0, 0.75, 0))\n")


def gl_times(graphs: list) -> list[float]:
    frames = [gl.Prepared(g, W, H) for g in graphs]
    try:
        for f in frames:
            f.draw()  # llvmpipe compiles the shader on the first draw
        times: list[list[float]] = [[] for _ in frames]
        for _ in range(GL_RUNS):
            for k, f in enumerate(frames):
                t0 = time.perf_counter()
                f.draw()
                times[k].append(time.perf_counter() - t0)
    finally:
        for f in frames:
            f.release()
    return [sorted(t)[len(t) // 2] for t in times]


def measure() -> list[list[str]]:
    rows = []
    for view, deg in VIEWS.items():
        graphs = {k: compile_text(source(deg, m), "relief_bench.tg").graph for k, m in VARIANTS.items()}
        ref = interp.evaluate(graphs["gradient, world"], W, H, precision="f64")["color"]
        wall = np.abs(ref - interp.evaluate(graphs["flat"], W, H, precision="f64")["color"]).max(axis=-1) > 0
        cpu_t = {k: median_time(lambda g=g: interp.evaluate(g, W, H), CPU_RUNS, clock=time.process_time)
                 for k, g in graphs.items()}
        gl_t = dict(zip(graphs, gl_times(list(graphs.values()))))
        for k, g in graphs.items():
            f32 = interp.evaluate(g, W, H)["color"]
            img = gl.render(g, W, H)["color"]
            errs = []
            for im in (f32, img):
                d = (im - ref)[wall]
                errs += [f"{np.sqrt(np.mean(d * d)):.1e}", f"{np.abs(d).max():.1e}"]
            rows.append([view, k, *errs, ms(cpu_t[k]), f"{cpu_t[k] / cpu_t['flat']:.2f}",
                         ms(gl_t[k]), f"{gl_t[k] / gl_t['flat']:.2f}"])
    return rows


def run() -> str:
    header = ["view", "bump", "cpu f32 rmse", "cpu f32 max", "gl rmse", "gl max", "cpu frame", "cpu ratio",
              "gl frame", "gl ratio"]
    return "\n".join([
        BEGIN,
        f"`benchmarks/relief.py`, {W}×{H}, the wall filling the view; `flat` has no normal channel "
        "(its error is what bump mapping adds to the image, not an error of the flat wall).",
        "",
        table(header, measure()),
        "",
        f"GL: {gl.renderer()}.",
        END,
    ])


def write(section: str) -> None:
    doc = OUT.read_text(encoding="utf-8")
    start, end = doc.index(BEGIN), doc.index(END) + len(END)
    OUT.write_text(doc[:start] + section + doc[end:], encoding="utf-8")


if __name__ == "__main__":
    s = run()
    if "--write" in sys.argv[1:]:
        write(s)
        print(f"wrote {OUT.relative_to(ROOT)}")
    else:
        emit(s)
