"""The noise bases of fbm against MaterialX's ``fractal3d`` on the GL backend's renderer, and on
the interpreter: a 6-octave fBm (lacunarity 2, gain 0.5) of each texgraph basis (``perlin``,
``value``, ``gradient``) and of MaterialX 1.39's library (``mx_fractal3d_noise_float`` and the
``mx_noise.glsl`` it includes, what MaterialX's generator emits for the node), all called from
the same fragment ``main()`` with the same point, drawn interleaved in one moderngl context at
1024×1024 (median of the draw + ``glFinish`` times; ratios against MaterialX's draw in the same
round of the same case).

Three points:

* **2D bake**: ``p = (uv, 0) × 8``, the z written as the constant 0 in ``main`` (as texgraph's
  standalone shader and ``benchmarks/materialx.py``'s shared main write it): the shader compiler
  sees z = 0 and may drop what it weighs.
* **2D, z from a uniform**: the same points with z = 0 read from a uniform, so that only the
  noise itself can notice (``gradient_noise`` skips the upper corners where its z fade is 0).
* **3D**: ``p = (u, v, (u + v)/2 + 0.123) × 8``, a slanted plane: every octave needs all 8 corners.

Interpreter: CPU time of the float32 interpreter at 512×512 for the same fBm of ``position * 8``
(a 2D bake) and of a slanted plane (3D), median of runs.
"""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
from common import ShaderFrame, emit, median_time, ms, table  # (a shader's uniform tg_zero stays GL's 0)

from texgraph.backends import gl, interp
from texgraph.backends.glsl import generate
from texgraph.pipeline import compile_text

SIZE = 1024
GL_RUNS = 15
INTERP_SIZE = 512
INTERP_RUNS = 3
BASES = ("perlin", "value", "gradient")
os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")

POINTS = {
    "2D bake": ("vec3(uv, 0.0) * 8.0", "position * 8"),
    "2D, z from a uniform": ("vec3(uv, tg_zero) * 8.0", None),
    "3D": ("vec3(uv, 0.5 * (uv.x + uv.y) + 0.123) * 8.0", "(position + vec3(0, 0, 0.5 * (uv.x + uv.y) + 0.123)) * 8"),
}
HEAD = "#version 330 core\nuniform vec2 tg_resolution;\nuniform float tg_zero;\nlayout(location = 0) out vec4 frag;\n"


def _materialx_library() -> str:
    import MaterialX

    path = Path(MaterialX.__file__).parent / "libraries" / "stdlib" / "genglsl" / "lib" / "mx_noise.glsl"
    return path.read_text(encoding="utf-8")


def _texgraph_fbm(basis: str) -> str:
    graph = compile_text(f"output h: float = fbm(position, octaves: 6, basis: {basis})", "fbm.tg").graph
    return generate(graph, "glsl330").code


def _shader(body: str, call: str, point: str) -> str:
    return (HEAD + body + "\nvoid main() {\n    vec2 uv = gl_FragCoord.xy / tg_resolution;\n"
            f"    vec3 p = {point};\n    frag = vec4({call}, 0.0, 0.0, 1.0);\n}}\n")


def gl_times() -> tuple[dict, dict, str]:
    """Median frame time per (point, shader), and per point the largest difference between the
    2D-bake forms (constant z and uniform z) of each texgraph basis."""
    ctx = gl.context()
    bodies = {"MaterialX fractal3d": (_materialx_library(), "mx_fractal3d_noise_float(p, 6, 2.0, 0.5)")}
    bodies.update({f"texgraph fbm, basis: {b}": (_texgraph_fbm(b), "tg_out_h(p)") for b in BASES})
    draws = {(pt, name): ShaderFrame(ctx, _shader(body, call, expr), SIZE)
             for pt, (expr, _) in POINTS.items() for name, (body, call) in bodies.items()}
    try:
        same = {name: float(np.max(np.abs(draws[("2D bake", name)].rgba() - draws[("2D, z from a uniform", name)].rgba())))
                for name in bodies}
        times: dict = {k: [] for k in draws}
        ratios: dict = {k: [] for k in draws}
        for _ in range(GL_RUNS):
            for pt in POINTS:  # one round: every shader of this point once, MaterialX first
                base = None
                for name in bodies:
                    d = draws[(pt, name)]
                    t0 = time.perf_counter()
                    d.draw()
                    t = time.perf_counter() - t0
                    base = t if base is None else base
                    times[(pt, name)].append(t)
                    ratios[(pt, name)].append(t / base)
    finally:
        for d in draws.values():
            d.release()
    return ({k: float(np.median(v)) for k, v in times.items()}, {k: float(np.median(v)) for k, v in ratios.items()},
            same)


def interp_times() -> dict:
    out = {}
    for pt, (_, expr) in POINTS.items():
        if expr is None:
            continue
        for b in BASES:
            g = compile_text(f"output h: float = fbm({expr}, octaves: 6, basis: {b})", "fbm.tg").graph
            out[(pt, b)] = median_time(lambda g=g: interp.evaluate(g, INTERP_SIZE, INTERP_SIZE, precision="f32"),
                                       INTERP_RUNS, clock=time.process_time)
    return out


# Measured once on this machine (llvmpipe, two shared cores) when the default basis changed, by
# other scripts and a prototype: kept as written, not re-measured by run().
MEASURED_ONCE = """`benchmarks/materialx.py` (MaterialX's own generator, run on the same machine after the default
changed; its table is in the section above once the page is regenerated) gave texgraph's default
fBm **0.74×** MaterialX `fractal3d`'s frame in one main with constant parameters (1.22× with
Perlin's table), 0.56× against MaterialX's main with its parameters as uniforms, 0.55× with each
generator's own main, and 0.42× for `examples/smoke.tg` (0.76× before). Issue 12's aim, ≤ 0.6× in
one main with constant parameters, is **not met** (0.74×; 0.68× when this section was first measured), and the 3D
point is at MaterialX's time (1.00×), not below it; a 2D bake is faster than 3D only where the shader
compiler sees the constant z (0.68× against 1.00×). In the interpreter, where the skip is a check
over the tile, a 2D bake of the gradient basis takes 0.66× Perlin's time and a 3D one 1.12×.

Measured in a prototype on this machine (same context, not part of the script): the gradient picked
by Perlin's compare-and-select chain costs about a third of the 2D frame (the hashes alone: 0.38×
MaterialX); eight diagonal gradients (±1, ±1, ±1) chosen by sign bits were not faster than the
selection as implemented (0.59× against 0.55× in the same run); a cubic fade 3t² − 2t³ instead of the quintic was slower, not faster (0.81×
against 0.74×), so the quintic stays. What would reach 0.6× is a cheaper corner hash than pcg3d's
two rounds of 32-bit multiplies (each corner needs only 4 bits of it).
"""


def run() -> str:
    renderer = gl.renderer()
    times, ratios, same = gl_times()
    cpu = interp_times()
    names = list(dict.fromkeys(name for _, name in times))
    rows = []
    for name in names:
        row = [name]
        for pt in POINTS:
            t, r = times[(pt, name)], ratios[(pt, name)]
            row.append(f"{ms(t)} ({r:.2f}×)")
        rows.append(row)
    cpu_rows = [[f"fbm, basis: {b}"] + [ms(cpu[(pt, b)]) + f" ({cpu[(pt, b)] / cpu[(pt, 'perlin')]:.2f}×)"
                                       for pt in POINTS if (pt, b) in cpu] for b in BASES]
    g2 = ratios[("2D bake", "texgraph fbm, basis: gradient")]
    g3 = ratios[("3D", "texgraph fbm, basis: gradient")]
    p2 = ratios[("2D bake", "texgraph fbm, basis: perlin")]
    gu = ratios[("2D, z from a uniform", "texgraph fbm, basis: gradient")]
    return "\n".join([
        "## Noise bases against MaterialX",
        "",
        f"`benchmarks/noise_basis.py`: a 6-octave fBm (lacunarity 2, gain 0.5) at {SIZE}×{SIZE} on "
        f"**{renderer}**, each texgraph basis's generated `fbm` and MaterialX's `fractal3d` "
        "(`mx_fractal3d_noise_float` and its `mx_noise.glsl`) called from the same `main()` with the "
        f"same point; draw + finish, median of {GL_RUNS} interleaved rounds; in brackets the median "
        "over rounds of the time over MaterialX's in the same round (wall time, so other load on the "
        "machine moves the times, less the ratios).",
        "",
        table(["fBm, 6 octaves"] + list(POINTS), rows),
        "",
        f"The hashed `gradient` basis (the default of `fbm` and `turbulence`) takes {g2:.2f}× MaterialX's "
        f"frame in the 2D bake (Perlin's table: {p2:.2f}×), where the shader compiler sees z = 0 and drops "
        f"the upper corners; {gu:.2f}× with that z = 0 in a uniform, which the compiler cannot see: the "
        "noise's own skip of the upper corners (a branch on its z fade) saves nothing measurable on "
        f"llvmpipe, which runs both sides of a branch under a mask; and {g3:.2f}× on a 3D point. Most of "
        "its cost is the eight pcg3d hashes per octave (32-bit integer multiplies, slow in llvmpipe's "
        "AVX2 code; MaterialX's lookup3 hash has none). Constant-z and uniform-z images of each "
        "texgraph basis differ by at most "
        f"{max(same[n] for n in names if n.startswith('texgraph')):.2g}.",
        "",
        f"The float32 interpreter at {INTERP_SIZE}×{INTERP_SIZE}, CPU time, median of {INTERP_RUNS} "
        "(in brackets: against `perlin` at the same point):",
        "",
        table(["fBm, 6 octaves", "2D bake (`position * 8`)", "3D"], cpu_rows),
        "",
        MEASURED_ONCE,
    ])


if __name__ == "__main__":
    emit(run())
