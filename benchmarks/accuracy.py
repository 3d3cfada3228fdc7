"""Accuracy against time of every texture filter setting, on the classic minification case:
python benchmarks/accuracy.py   (writes docs/accuracy.md and docs/accuracy.png)

A checkerboard and a brick image (``examples/textures/``) lie on a plane receding to a horizon
just above the top of a SIZE×SIZE bake.  Pixel (u, v) in [0, 1]² sees the plane point
``x = K·(u − ½)/(V_H − v)``, ``z = 1/(V_H − v)``, used as the texture coordinate ``(x, z·K)``
with repeat wrap; its screen derivatives are the exact ones of that mapping.  Towards the horizon a
pixel covers hundreds of texels along v and tens along u, so the footprint is large and strongly
anisotropic.

Each setting is rendered on the interpreter (``textures.sample``, float32) and on GL (the explicit
GLSL path, and the GL sampler for the hardware rows: ``backends.gltextures.upload``/``apply_sampler`` with
the ``tg_texture_hw_2d`` helper).  The GL frame computes the mapping and its derivatives in the
fragment shader, as a compiled graph would, so a GL frame is one draw plus ``glFinish``.

The reference is the pixel's box filter of the texture: the mean of n×n stratified, jittered
samples of the bilinear level-0 lookup in float64, for n = 4, 8, 16, … until the RMSE between
successive n is below CONVERGED (or n reaches MAX_N; the page says which).

Errors are RMSE over all pixels and channels of the working-space (linear) values, and the mean
CIELAB ΔE*ab (CIE 1976) after OpenColorIO converts both images to CIE XYZ D65.
"""
from __future__ import annotations

import datetime
import os
import time
from dataclasses import dataclass

import numpy as np
from common import ROOT, ShaderFrame, machine_facts, median_time, table

from texgraph.backends import gl as gl_backend
from texgraph.io import color
from texgraph.textures import Sampler, Texture, glsl, load, sample
from texgraph.backends import gltextures as texgl

SIZE = 256
K = 4.0          # texture repeats across the near edge of the plane (≈ 1 texel per pixel there)
V_H = 1.05       # the horizon, just above the top row
TEXTURES = {"checker": "checker.png", "bricks": "brick_albedo.png"}
TIMED = "bricks"  # timing does not depend on texel values; one texture is timed
CONVERGED = 1e-3  # RMSE change between successive reference sizes that counts as converged
MAX_N = 64
CPU_RUNS = 3
GL_RUNS = 10
ROWS = 8  # reference rows per batch (bounds memory: ROWS·SIZE·n² samples)
OUT_MD = ROOT / "docs" / "accuracy.md"
OUT_PNG = ROOT / "docs" / "accuracy.png"
os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")


@dataclass(frozen=True)
class Setting:
    name: str
    sampler: Sampler
    hardware: bool = False


SETTINGS = [
    Setting("nearest", Sampler(filter="nearest", mip="none")),
    Setting("bilinear", Sampler(filter="bilinear", mip="none")),
    Setting("nearest-mip", Sampler(filter="bilinear", mip="nearest")),
    Setting("trilinear", Sampler(filter="bilinear", mip="linear")),
    *[Setting(f"aniso {a}", Sampler(filter="bilinear", mip="linear", anisotropy=a)) for a in (2, 4, 8, 16)],
    Setting("GL sampler trilinear", Sampler(filter="bilinear", mip="linear"), hardware=True),
    *[Setting(f"GL sampler aniso {a}", Sampler(filter="bilinear", mip="linear", anisotropy=a), hardware=True)
      for a in (4, 16)],
]


# ---- the mapping

def mapping(u: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Texture coordinates of the plane point that screen point (u, v) sees."""
    d = V_H - v
    return K * (u - 0.5) / d, K / d


def frame_inputs() -> tuple[tuple, tuple, tuple]:
    """Coordinates and exact screen derivatives (per pixel) at the pixel centres, float64."""
    c = (np.arange(SIZE) + 0.5) / SIZE
    u, v = np.meshgrid(c, c)  # row 0 is the bottom row, v up, as GL's frame
    d = V_H - v
    s, t = mapping(u, v)
    dx = (K / d / SIZE, np.zeros_like(d))
    dy = (K * (u - 0.5) / (d * d) / SIZE, K / (d * d) / SIZE)
    return (s, t), dx, dy


FRAGMENT = """#version 330 core
uniform sampler2D tg_tex;
uniform int tg_levels;
out vec4 tg_result;
{helpers}
void main() {{
    vec2 q = gl_FragCoord.xy / {size:.1f};
    float d = {vh} - q.y;
    vec2 uv = vec2({k} * (q.x - 0.5) / d, {k} / d);
    vec2 ddx = vec2({k} / d / {size:.1f}, 0.0);
    vec2 ddy = vec2({k} * (q.x - 0.5) / (d * d), {k} / (d * d)) / {size:.1f};
    tg_result = {call};
}}
"""


def fragment(setting: Setting) -> str:
    modes = glsl.literals(setting.sampler, "2d")
    call = glsl.call("2d", "tg_tex", "uv", "ddx", "ddy", modes, "tg_levels", setting.hardware)
    return FRAGMENT.format(helpers=glsl.source(glsl.helper("2d", setting.hardware)), size=SIZE,
                           vh=repr(V_H), k=repr(K), call=call)


class GlFrame(ShaderFrame):
    """One setting's frame on GL: the program, the uploaded texture (released with it), the target."""

    def __init__(self, tex: Texture, setting: Setting) -> None:
        ctx = gl_backend.context()
        self.channels = tex.channels
        self.tex = texgl.upload(ctx, tex)
        if setting.hardware:
            texgl.apply_sampler(self.tex, "2d", setting.sampler)
        super().__init__(ctx, fragment(setting), SIZE, {"tg_tex": self.tex}, {"tg_levels": tex.level_count})

    def image(self) -> np.ndarray:
        return self.rgba()[..., :self.channels].astype(np.float64)

    def release(self) -> None:
        super().release()
        self.tex.release()


# ---- the reference

def supersampled(tex: Texture, n: int, rng: np.random.Generator) -> np.ndarray:
    """The mean of n×n stratified jittered float64 bilinear level-0 samples in every pixel."""
    level0 = Sampler(filter="bilinear", mip="none")
    out = np.empty((SIZE, SIZE, tex.channels))
    strata = np.arange(n)
    for r0 in range(0, SIZE, ROWS):
        rows = np.arange(r0, min(r0 + ROWS, SIZE))
        # (rows, cols, n, n) sub-sample positions, jittered inside each stratum
        shape = (len(rows), SIZE, n, n)
        ju, jv = rng.random(shape), rng.random(shape)
        u = (np.arange(SIZE)[None, :, None, None] + (strata[None, None, None, :] + ju) / n) / SIZE
        v = (rows[:, None, None, None] + (strata[None, None, :, None] + jv) / n) / SIZE
        s, t = mapping(u, v)
        out[rows] = sample(tex, level0, (s, t), precision="f64").mean(axis=(2, 3))
    return out


def reference(tex: Texture) -> tuple[np.ndarray, int, float]:
    """The converged reference, the n reached, and the RMSE change at the last doubling."""
    rng = np.random.default_rng(1)
    n, prev = 4, supersampled(tex, 4, rng)
    while True:
        n *= 2
        cur = supersampled(tex, n, rng)
        change = rmse(cur, prev)
        if change < CONVERGED or n >= MAX_N:
            return cur, n, change
        prev = cur


# ---- error measures

def rmse(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.sqrt(np.mean((np.asarray(a, np.float64) - b) ** 2)))


_WHITE = np.array([0.95047, 1.0, 1.08883])  # D65, Y = 1


def lab(linear: np.ndarray) -> np.ndarray:
    """CIELAB (D65) of working-space values (a grey texture's channel as a neutral)."""
    rgb = np.repeat(linear, 3, axis=-1) if linear.shape[-1] == 1 else linear[..., :3]
    xyz = color.convert(rgb, color.WORKING_SPACE, "CIE XYZ-D65 - Scene-referred").astype(np.float64)
    r = xyz / _WHITE
    f = np.where(r > (6 / 29) ** 3, np.cbrt(r), r / (3 * (6 / 29) ** 2) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], -1)


def delta_e(a: np.ndarray, b: np.ndarray) -> float:
    """Mean CIE 1976 ΔE*ab."""
    return float(np.mean(np.linalg.norm(lab(a) - lab(b), axis=-1)))


# ---- the run

@dataclass
class Row:
    setting: Setting
    errors: dict[str, tuple[float, float]]  # texture -> (rmse, ΔE)
    gl_errors: dict[str, tuple[float, float]]
    cpu_s: float | None
    gl_s: float
    gl_vs_cpu: float | None  # max |GL − interpreter| on the explicit path


def measure(textures: dict[str, Texture], refs: dict[str, np.ndarray]) -> list[Row]:
    coords, dx, dy = frame_inputs()
    rows = []
    for setting in SETTINGS:
        errors, gl_errors, diff = {}, {}, 0.0
        cpu_s = None
        for name, tex in textures.items():
            frame = GlFrame(tex, setting)
            try:
                gl_img = frame.image()
                gl_errors[name] = (rmse(gl_img, refs[name]), delta_e(gl_img, refs[name]))
                if name == TIMED:
                    gl_s = median_time(frame.draw, GL_RUNS)
            finally:
                frame.release()
            if setting.hardware:
                continue
            img = sample(tex, setting.sampler, coords, dx, dy)
            errors[name] = (rmse(img, refs[name]), delta_e(img, refs[name]))
            diff = max(diff, float(np.max(np.abs(img - gl_img))))
            if name == TIMED:
                cpu_s = median_time(lambda: sample(tex, setting.sampler, coords, dx, dy), CPU_RUNS,
                                    clock=time.process_time)
        rows.append(Row(setting, errors, gl_errors, cpu_s, gl_s, None if setting.hardware else diff))
        print(f"  {setting.name}: done", flush=True)
    return rows


def describe(s: Setting) -> str:
    path = "GL sampler (`textureGrad`)" if s.hardware else "explicit"
    return f"{s.sampler.filter} / {s.sampler.mip} / {s.sampler.anisotropy} / {path}"


def results_table(rows: list[Row]) -> str:
    base_cpu, base_gl = rows[0].cpu_s, rows[0].gl_s
    header = ["setting", "filter / mip / aniso / path"]
    for name in TEXTURES:
        header += [f"{name} RMSE", f"{name} ΔE"]
    header += ["cpu ms", "gl ms", "cpu × nearest", "gl × nearest"]
    body = []
    for r in rows:
        # the interpreter's errors; the hardware rows have only GL's
        errs = r.gl_errors if r.setting.hardware else r.errors
        cells = [r.setting.name, describe(r.setting)]
        for name in TEXTURES:
            e, de = errs[name]
            cells += [f"{e:.4f}", f"{de:.2f}"]
        cells += ["—" if r.cpu_s is None else f"{r.cpu_s * 1e3:.0f}", f"{r.gl_s * 1e3:.2f}",
                  "—" if r.cpu_s is None else f"{r.cpu_s / base_cpu:.1f}", f"{r.gl_s / base_gl:.1f}"]
        body.append(cells)
    return table(header, body)


def plot(rows: list[Row]) -> str:
    """Write the error-against-time plot; returns a line for the page."""
    try:
        import matplotlib
    except ImportError:
        return "matplotlib is not installed (`pip install -e .[bench]`), so no plot was written."
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(TEXTURES), figsize=(6 * len(TEXTURES), 5))
    for ax, name in zip(axes, TEXTURES):
        cpu = [(r.cpu_s * 1e3, r.errors[name][0], r.setting.name) for r in rows if r.cpu_s is not None]
        glp = [(r.gl_s * 1e3, r.gl_errors[name][0], r.setting.name) for r in rows]
        for points, marker, label in ((cpu, "o", "interpreter (numpy, f32)"), (glp, "s", "GL (llvmpipe)")):
            ax.scatter([p[0] for p in points], [p[1] for p in points], marker=marker, label=label)
            for x, y, text in points:
                ax.annotate(text, (x, y), fontsize=7, xytext=(3, 3), textcoords="offset points",
                            rotation=30)
        ax.set_xscale("log")
        ax.set_xlabel("time per frame (ms, log)")
        ax.set_ylabel("RMSE against the supersampled reference")
        ax.set_title(f"{name}, {SIZE}×{SIZE}")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(OUT_PNG, dpi=110)
    plt.close(fig)
    return f"![error against time]({OUT_PNG.name})"


def main() -> None:
    started = time.perf_counter()
    textures = {name: load(ROOT / "examples" / "textures" / f) for name, f in TEXTURES.items()}
    refs, convergence = {}, []
    for name, tex in textures.items():
        t0 = time.perf_counter()
        refs[name], n, change = reference(tex)
        status = "converged" if change < CONVERGED else f"not converged (stopped at MAX_N = {MAX_N})"
        convergence.append([name, f"{tex.size(0)[0]}×{tex.size(0)[1]}, {tex.channels} ch",
                            f"{n}×{n}", f"{change:.2e}", status, f"{time.perf_counter() - t0:.0f} s"])
        print(f"reference {name}: n = {n}, change {change:.2e}", flush=True)
    rows = measure(textures, refs)
    plot_line = plot(rows)
    gl_err = table(["setting"] + [f"{n} RMSE (GL)" for n in TEXTURES] + ["max abs GL − interpreter"],
                   [[r.setting.name] + [f"{r.gl_errors[n][0]:.4f}" for n in TEXTURES]
                    + ["—" if r.gl_vs_cpu is None else f"{r.gl_vs_cpu:.1e}"] for r in rows])
    facts = machine_facts() + [("GL renderer", gl_backend.renderer()),
                               ("measured", datetime.date.today().isoformat()),
                               ("script run time", f"{time.perf_counter() - started:.0f} s")]
    page = PAGE.format(
        size=SIZE, k=K, vh=V_H, conv=CONVERGED, max_n=MAX_N, cpu_runs=CPU_RUNS, gl_runs=GL_RUNS,
        timed=TIMED, table=results_table(rows), plot=plot_line,
        convergence=table(["texture", "size", "n reached", "last RMSE change", "", "time"], convergence),
        gl_table=gl_err, machine=table(["machine", ""], facts))
    OUT_MD.write_text(page + "\n" + READING, encoding="utf-8")
    print(f"wrote {OUT_MD.relative_to(ROOT)}")


PAGE = """# Texture filtering: accuracy against time

The classic minification case, measured by `benchmarks/accuracy.py`; regenerate this page and
its plot with

```sh
.venv/bin/python benchmarks/accuracy.py
```

(a few minutes on two cores; needs an OpenGL context, and matplotlib for the plot:
`pip install -e .[bench]`).

**Scene.** A {size}×{size} bake of a plane receding to a horizon at v = {vh}: pixel (u, v) samples
the texture at `(K·(u − ½)/(V_H − v), K/(V_H − v))` with K = {k}, wrap repeat, and the exact screen
derivatives of that mapping. At the bottom row a pixel covers about one texel; at the top one it
covers about 19 texels across and 370 along v: the footprint's anisotropy is 1/(V_H − v), from
about 1:1 at the bottom to 19:1 at the top.
Textures: `examples/textures/checker.png` (64×64, 8-texel squares of 0.1 and 0.9, sRGB decoded)
and `examples/textures/brick_albedo.png` (64×64 RGB, the high-detail image).

**Reference.** The box filter of each pixel's footprint on the screen: the mean of n×n stratified
jittered samples per pixel of the bilinear level-0 lookup (`textures.sample`, float64), for n = 4,
8, 16, … until the RMSE between the images at n and n/2 falls below {conv} (at most n = {max_n}):

{convergence}

Stratified sampling of a box filter has an error that falls at least as fast as 1/n, so the
reference's remaining error is at most about the last change. Even where n = {max_n} stops short
of {conv}, that residual is far below every filter's error here (the smallest RMSE is about 0.02)
and adds to it in quadrature, so it moves no RMSE in the table by more than about 1%.

**Errors.** RMSE over every pixel and channel of the linear working-space values; ΔE is the mean
CIELAB ΔE*ab (CIE 1976), both images converted to CIE XYZ D65 by OpenColorIO (a grey texture as a
neutral), then to L*a*b* with the D65 white. The mip and anisotropic filters approximate the same
box footprint, so they converge to the reference where their footprint model is right.

**Time.** One frame at {size}×{size}, measured on the `{timed}` texture: on the interpreter,
`textures.sample` in float32 with the frame's coordinates and derivatives (CPU time, median of
{cpu_runs}); on GL, one draw of a fragment shader that computes the mapping and its derivatives
and samples through the explicit GLSL helper (`tg_texture_sample_2d`) or, for the GL sampler rows,
`textureGrad` with `backends.gltextures.apply_sampler`'s state (`tg_texture_hw_2d`), plus `glFinish` (wall
time, median of {gl_runs}, after a warm-up draw that compiles the shader). Ratios divide by the
`nearest` row of the same run. The hardware sampler has no interpreter path (the language does
not reach it either), so those rows have GL numbers only.

{table}

{plot}

GL's own errors (the table above gives the interpreter's for the explicit rows). The explicit
path on GL reads the same taps with the same weights as the interpreter; what differs is the
mapping, computed in float32 in the shader and in float64 (then rounded) on the CPU. Where the
coordinate is large (up to K/(V_H − v) ≈ 80 texture widths at the top) that rounding moves a
sample across a texel edge now and then, which for level-0 nearest is a whole checker step; the
filtered rows differ by rounding only. The last column is the largest difference over both
textures:

{gl_table}

{machine}
"""

READING = """## Reading the table

- **nearest and bilinear** read level 0 only, so towards the horizon each pixel takes one point of
  a footprint of hundreds of texels: aliasing noise, the largest errors by far. Bilinear costs
  about twice nearest and removes only the magnification error near the bottom edge.
- **nearest-mip and trilinear** cut the error four- to fivefold on the checker and about threefold
  on the bricks, for about the cost of bilinear (nearest-mip) or twice it (trilinear: two levels).
  Their footprint is isotropic and sized by its longer axis, so where the footprint is anisotropic
  they blur along u: that overblur is what anisotropic filtering then removes.
- **anisotropic** filtering spends N taps along the major axis at a finer level. a_max = 2 and 4
  bring the bricks' RMSE from 0.031 (trilinear) to 0.022 and 0.020; beyond 4 nothing measurable
  changes, because only the rows near the horizon are more than 4:1 anisotropic and there every filter
  already returns nearly the texture's mean. On the checker the RMSE gain is smaller and the mean
  ΔE does not improve (ΔE weighs the dark squares' errors more than linear RMSE does). The cost
  grows with a_max on both backends: at a_max = 16 about 4× trilinear on the interpreter and 2–5×
  on GL (the GL wall times move most when other work shares the machine).
- **the GL sampler** (`textureGrad` with the texture's sampler state) gives trilinear's accuracy at
  about a third of the explicit helper's GL time: llvmpipe's filtering runs in its own code
  rather than as shader arithmetic. Its anisotropic mode (GL_TEXTURE_MAX_ANISOTROPY 4 and 16,
  Mesa 22.3 llvmpipe) costs about as much as the explicit a_max = 16, gives identical images for
  4 and 16, is less accurate than the explicit anisotropic rows on the bricks and worse than plain
  trilinear on the checker. On llvmpipe the explicit path is therefore the one to use for anisotropy; on a
  GPU the hardware's own anisotropic filter is a different implementation and would need its own
  measurement.
- **the interpreter** is about an order of magnitude slower than GL (llvmpipe on the same two
  cores) at every setting; the settings' relative costs are similar on both.
"""

if __name__ == "__main__":
    main()
