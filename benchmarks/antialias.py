"""Antialiased procedurals: error against a supersampled float64 reference, and time per frame, for
point sampling, point sampling with 2×2, 4×4 and 8×8 supersampling, and the box-filtered ops.
Writes docs/antialiasing.md and docs/antialiasing.png:  python benchmarks/antialias.py

A few minutes on two cores; needs an OpenGL context (a GPU, or Mesa's llvmpipe) and matplotlib.
"""
from __future__ import annotations

import datetime
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from common import ROOT, machine_facts, median_time, table  # noqa: E402

from texgraph.backends import gl, interp  # noqa: E402
from texgraph.pipeline import compile_text  # noqa: E402

SIZE = 96          # the frame, SIZE×SIZE pixels
REF_N = (32, 64)   # the reference's n×n stratified samples per pixel: the last is the reference
SS = (1, 2, 4, 8)  # point sampling with n×n samples
OUT = ROOT / "docs" / "antialiasing.md"
PLOT = ROOT / "docs" / "antialiasing.png"

# A plane receding to a horizon just above the top edge (examples/filtered.tg): rows from v0 up.
PLANE = """param v0: float = 0.0
let v = v0 + uv.y * (1 - v0)
let d = 1.05 - v
let plane = (4 * (uv.x - 0.5) / d, 4 / d)
let ground = (plane.x, plane.y, 0.5)
let grain = (plane.y * 0.5, plane.x * 0.3, plane.y * 0.2)
"""
PATTERNS = {
    "checker": ("checker(plane)", "checker_box(plane)"),
    "wood": ("wood(grain)", "wood(grain, filter: box)"),
    "fbm": ("0.5 + 0.5 * fbm(ground, octaves: 8)", "0.5 + 0.5 * fbm(ground, octaves: 8, filter: box)"),
}


def graph(expr: str):
    return compile_text(PLANE + f"output o: float = {expr}\n", "antialias.tg").graph


def downsample(img: np.ndarray, n: int) -> np.ndarray:
    h, w = img.shape[0] // n, img.shape[1] // n
    return img[:, :, 0].reshape(h, n, w, n).mean(axis=(1, 3))


def cpu_frame(g, n: int, precision: str = "f32", params=None) -> np.ndarray:
    return downsample(interp.evaluate(g, SIZE * n, SIZE * n, precision=precision, params=params)["o"], n)


def gl_frame(g, n: int, params=None) -> np.ndarray:
    return downsample(gl.render(g, SIZE * n, SIZE * n, params=params)["o"], n)


def gl_frame_time(g, n: int, runs: int, params=None) -> float:
    """GL's time per frame: the median of ``runs`` draws of the linked program at n² times the
    pixels (``gl.Prepared.draw``, which waits for the frame), as docs/performance.md times frames;
    the link and the read-back, which every setting pays once alike, are outside it."""
    with gl.Prepared(g, SIZE * n, SIZE * n, params=params) as frame:
        return median_time(frame.draw, runs, warmup=2)


def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((a - b) ** 2)))


def reference(point: str) -> tuple[np.ndarray, float, float]:
    t = time.perf_counter()
    imgs = [cpu_frame(graph(point), n, "f64") for n in REF_N]
    return imgs[-1], rmse(imgs[-1], imgs[-2]), time.perf_counter() - t


def run() -> str:
    rows, plot, refs = [], {}, []
    for name, (point, box) in PATTERNS.items():
        ref, change, seconds = reference(point)
        refs.append([name, f"{REF_N[-1]}×{REF_N[-1]}", f"{change:.2e}", f"{seconds:.0f} s"])
        gp, gb = graph(point), graph(box)
        settings = [(f"point {n}×{n}" if n > 1 else "point", gp, n) for n in SS] + [("filtered", gb, 1)]
        base_cpu = base_gl = None
        for label, g, n in settings:
            img = cpu_frame(g, n)
            img_gl = gl_frame(g, n)
            cpu_t = median_time(lambda g=g, n=n: cpu_frame(g, n), 3, warmup=0, clock=time.process_time)
            gl_t = gl_frame_time(g, n, 9)
            base_cpu, base_gl = base_cpu or cpu_t, base_gl or gl_t
            err = rmse(img, ref)
            rows.append([name, label, f"{err:.4f}", f"{rmse(img_gl, ref):.4f}", f"{cpu_t * 1e3:.0f}",
                         f"{gl_t * 1e3:.1f}", f"{cpu_t / base_cpu:.2f}", f"{gl_t / base_gl:.2f}"])
            plot.setdefault(name, []).append((label, err, cpu_t, gl_t))
    # fBm at the horizon: the top quarter of the rows, fixed octaves against faded ones
    band = {"v0": (0.75,)}
    gp, gb = graph(PATTERNS["fbm"][0]), graph(PATTERNS["fbm"][1])
    ref_band = cpu_frame(gp, REF_N[-1], "f64", band)
    horizon = []
    for label, g in (("fixed 8 octaves", gp), ("octaves faded (filter: box)", gb)):
        cpu_t = median_time(lambda g=g: cpu_frame(g, 1, params=band), 5, warmup=1, clock=time.process_time)
        gl_t = gl_frame_time(g, 1, 21, params=band)
        horizon.append([label, f"{rmse(cpu_frame(g, 1, params=band), ref_band):.4f}", f"{cpu_t * 1e3:.1f}",
                        f"{gl_t * 1e3:.1f}"])
    cpu_ratio = float(horizon[0][2]) / float(horizon[1][2])
    gl_ratio = float(horizon[0][3]) / float(horizon[1][3])
    _plot(plot)
    return _doc(rows, refs, horizon, cpu_ratio, gl_ratio, plot)


def _plot(plot: dict) -> None:
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib is missing: no plot (pip install -e .[bench])", file=sys.stderr)
        return
    fig, axes = plt.subplots(1, 2, figsize=(10, 4))
    for ax, k, title in ((axes[0], 2, "interpreter (float32)"), (axes[1], 3, "GL")):
        for name, pts in plot.items():
            ax.plot([p[k] * 1e3 for p in pts[:-1]], [p[1] for p in pts[:-1]], "o-", label=f"{name}: point n×n")
            ax.plot([pts[-1][k] * 1e3], [pts[-1][1]], "*", markersize=14, label=f"{name}: filtered")
        ax.set_xscale("log"), ax.set_yscale("log"), ax.set_xlabel("ms per frame"), ax.set_ylabel("RMSE")
        ax.set_title(title)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(PLOT, dpi=100)


def _bracket(plot: dict) -> list[str]:
    out = []
    for name, pts in plot.items():
        label, err, cpu_t, gl_t = pts[-1]
        better = [p for p in pts[:-1] if p[1] >= err]
        worse = [p for p in pts[:-1] if p[1] < err]
        place = (f"between {better[-1][0]} (RMSE {better[-1][1]:.4f}) and {worse[0][0]} (RMSE {worse[0][1]:.4f})"
                 if better and worse else "below every supersampled row" if not worse else "above point sampling")
        out.append(f"{name}: RMSE {err:.4f}, {place}, at {cpu_t / pts[0][2]:.2f}× point sampling's CPU time "
                   f"and {gl_t / pts[0][3]:.2f}× its GL time.")
    return out


def _doc(rows, refs, horizon, cpu_ratio, gl_ratio, plot) -> str:
    verdicts = []
    for name, pts in plot.items():
        ss4, filt = pts[2], pts[-1]
        verdicts.append([name, f"{filt[1]:.4f}", f"{ss4[1]:.4f}", "yes" if filt[1] <= ss4[1] else "no",
                         f"{filt[2] / ss4[2]:.3f}", f"{filt[3] / ss4[3]:.3f}"])
    facts = machine_facts() + [("GL renderer", gl.renderer()), ("measured", datetime.date.today().isoformat())]
    return "\n".join([
        "# Antialiased procedurals: accuracy against time",
        "",
        "Measured by `benchmarks/antialias.py`; regenerate this page and its plot with",
        "",
        "```sh",
        ".venv/bin/python benchmarks/antialias.py",
        "```",
        "",
        "## The interface",
        "",
        "Point sampling stays the default and is unchanged. The filtered forms are asked for per call:",
        "",
        "* `checker_box(p)` and `gradient_box(p, axis)`: `checker` and `gradient` box-filtered over the",
        "  pixel's footprint (the primitives `checker` and `gradient` stay exact and point-sampled);",
        "* `stripes(x, duty, filter: box)` (square wave), `sawtooth(x, filter: box)` (`fract`), and",
        "  `aastep(edge, x)` (the antialiased `step`);",
        "* `filter: box` on `wood`, `marble`, `fbm` and `turbulence`; `noise_octaves` is the faded octave",
        "  sum for a footprint of one's own; `only(x, when)` is `x` where `when > 0`, else 0, computed",
        "  by the interpreter on those pixels alone.",
        "",
        "The footprint is the derive pass's `filterwidth` of the op's coordinate (docs/derivatives.md):",
        "the extent of the pixel's box along each axis, exact for the bake grid and from ray",
        "differentials in a scene.",
        "",
        "## The formulas",
        "",
        "* **Periodic waves** (stripes, sawtooth, the checker's parity, wood's rings `|cos 2πd|`): the mean",
        "  over [x − w/2, x + w/2] from the wave's integral, taken around the phase φ = x − ⌊x⌋ (exact at",
        "  every magnitude): with [a, c] = [φ − w/2, φ + w/2], n = ⌊c⌋ − ⌊a⌋ periods crossed and qa, qc",
        "  the ends' positions in their periods, the integral is the wave's own from qa to qc (n = 0) or",
        "  the tail from qa, n − 1 means and the head to qc; each wave writes these without cancellation",
        "  (products of sums for the sawtooth's squares, sin A·sin B forms and a Taylor sine below ½ for",
        "  the rings), and the integral is divided by c − a as rounded. A footprint of 0 (or one below the",
        "  rounding of φ) gives the point value exactly; one of 2²⁰ periods or more, infinite or NaN, the",
        "  wave's mean (the remainder is then below 2⁻²²).",
        "* **Checker** (pbrt's filtered checkerboard): per axis the parity of ⌊x⌋ is a square wave of",
        "  period 2 with mean Eᵢ over the footprint; the checker is the parities' sum mod 2, whose mean is",
        "  ½(1 − Π(1 − 2Eᵢ)). An axis with footprint 0 keeps its exact parity.",
        "* **aastep**: `clamp((x − edge)/w + ½, 0, 1)`, `step(edge, x)` where w is 0 or NaN.",
        "* **marble**: the mean of sin(2πt) over the footprint is sin(2πv)·sin(πw)/(πw).",
        "* **fbm, turbulence**: octave i, of frequency fᵢ, spans tᵢ = fᵢ·w lattice cells per pixel",
        "  (w the largest component of `filterwidth(p)`, NaN and infinities taken as 10³⁰). Its weight",
        "  aᵢ = clamp(2 − tᵢ/½, 0, 1) keeps it whole up to half a cell per pixel (the noise's Nyquist",
        "  limit) and fades it linearly to its mean over the next octave (tᵢ doubles per octave: no band);",
        "  the octave is aᵢ·nᵢ + (1 − aᵢ)·mean (mean 0 signed, 0.2204 for |Perlin|, 0.3030 for |value|).",
        "  GLSL: one loop, `i < octaves` with the constant octave count, that skips the noise where",
        "  aᵢ = 0 and `break`s at the first faded-out octave of a signed sum (with lacunarity ≥ 1 all",
        "  later ones are faded too). The interpreter: each octave's noise is `only(n, aᵢ)`, and the",
        "  evaluation plan (texgraph/passes/domains.py) computes it, and what only it needs, on the pixels",
        "  where aᵢ > 0 alone (compacted arrays), so pixels that stop early cost less.",
        "",
        "## Measured",
        "",
        f"**Scene.** A {SIZE}×{SIZE} bake of a plane receding to a horizon at v = 1.05 (examples/filtered.tg):",
        "pixel (u, v) sees (s, t) = (4(u − ½), 4)/(1.05 − v). Checker: `checker(plane)`; wood:",
        "`wood(grain)` of a point from (s, t); fBm: `0.5 + 0.5·fbm(ground, octaves: 8)`.",
        "",
        "**Reference.** The box filter of each pixel: the mean of n×n stratified samples (a regular",
        "sub-pixel grid: a render at n times the size, averaged in n×n blocks) of the point-sampled",
        f"pattern in float64, n = {REF_N[-1]}; the table gives the RMSE change from n = {REF_N[0]}, a bound on",
        "its remaining error (stratified sampling of a box converges at least as 1/n):",
        "",
        table(["pattern", "n", f"RMSE change from {REF_N[0]}×{REF_N[0]}", "time"], refs),
        "",
        "**Errors** are RMSE over all pixels against the reference, for the interpreter (float32) and GL.",
        "**Time** is one frame: the interpreter in float32 (CPU time, median of 3), and GL's draw of the",
        "linked program (wall, median of 9, `gl.Prepared.draw`: the link and the read-back are paid once",
        "alike by every setting and left out). Supersampled rows render n×n as many pixels and average",
        "them. Ratios divide by the point row of the same pattern and run.",
        "",
        table(["pattern", "setting", "RMSE cpu", "RMSE gl", "cpu ms", "gl ms", "cpu × point", "gl × point"], rows),
        "",
        "![error against time](antialiasing.png)",
        "",
        "**The target: the filtered ops at the error of 4×4 supersampling for at most a quarter of its",
        "time.**",
        "",
        table(["pattern", "filtered RMSE", "4×4 RMSE", "at or below 4×4's error", "cpu time / 4×4's",
               "gl time / 4×4's"], verdicts),
        "",
        "**fBm at the horizon** (the top quarter of the rows, v from 0.75 to 1, where a pixel spans",
        "many lattice cells): 8 fixed octaves against the faded ones, against the same float64",
        f"reference at {REF_N[-1]}×{REF_N[-1]}; CPU median of 5, GL draws median of 21.",
        "",
        table(["fBm", "RMSE", "cpu ms", "gl ms"], horizon),
        "",
        f"Octave clamping is **{cpu_ratio:.1f}×** faster on the interpreter and **{gl_ratio:.1f}×** on GL "
        "(llvmpipe, the draw alone).",
        "",
        "**Where the defaults sit.** Point sampling (the default, unchanged) is the cheapest point of",
        "each front and the least accurate. Where `filter: box` falls on the supersampling front:",
        "",
        *[f"* {line}" for line in _bracket(plot)],
        "",
        "The 4×4 target is met where the table above says yes; where it is not, the measured error is",
        "what the footprint model costs: wood's rings are filtered along the ring coordinate only (the",
        "box of `filterwidth(d)`), and fBm's octaves are faded to their mean rather than filtered, so",
        "the octaves just below the limit keep their full amplitude where the reference has already",
        "averaged them part way.",
        "",
        table(["machine", ""], facts),
        "",
    ])


def main() -> None:
    doc = run()
    OUT.write_text(doc, encoding="utf-8")
    print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
