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

from common import ROOT, emit, interleaved, median_time, ms, table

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
    return gl_times_at(graphs, W, H)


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


def write(section: str, begin: str = BEGIN, end_marker: str = END) -> None:
    doc = OUT.read_text(encoding="utf-8")
    start, end = doc.index(begin), doc.index(end_marker) + len(end_marker)
    OUT.write_text(doc[:start] + section + doc[end:], encoding="utf-8")


# ================================================================ parallax
# The brick wall of examples/scene_relief.tg's POM wall (textures/brick_height.png, 3 cm deep in
# uv units), seen from near-normal to grazing.  The error is that of the point of the surface
# each pixel shows: |q − q*| in texels of the height map, q the technique's uv and q* the exact
# intersection of the pixel's ray with the height field (the map's level 0, bilinear), found in
# float64 by a march of REF_STEPS steps and REF_BISECT bisections.  Bump and normal mapping do not
# move the uv: their error is that of q = uv.
PW, PH = 160, 120
P_BEGIN, P_END = "<!-- benchmarks/relief.py parallax: begin -->", "<!-- benchmarks/relief.py parallax: end -->"
PLOT = ROOT / "docs" / "relief.png"
P_VIEWS = {"0°": 0.0, "45°": 45.0, "70°": 70.0, "80°": 80.0}
P_SCALE = 0.03
P_TILE = 2.0  # uv·2 on the wall: 2 × 2 repeats of the map
REF_STEPS, REF_BISECT = 2048, 24
HEIGHT_MAP = ROOT / "examples" / "textures" / "brick_height.png"
P_VARIANTS = {"bump / normal map": None, "simple": "mode: simple"}
for _n in (4, 8, 16, 32, 64):
    P_VARIANTS[f"steep {_n}"] = f"mode: steep, min_steps: {_n}, max_steps: {_n}"
for _n in (4, 8, 16, 32, 64):
    P_VARIANTS[f"pom {_n}"] = f"min_steps: {_n}, max_steps: {_n}"
for _n in (8, 16, 32, 64):
    P_VARIANTS[f"pom adaptive 4–{_n}"] = f"min_steps: 4, max_steps: {_n}"


def parallax_source(view_deg: float, settings: str | None) -> str:
    a = np.radians(view_deg)
    eye = (0.0, 0.75 + 2.2 * np.sin(a), 2.2 * np.cos(a))
    base = f"uv * {P_TILE}"
    q = base if settings is None else f"parallax(hm, {base}, {P_SCALE}, {settings})"
    normal = f"bump(sample(hm, {base}).r, {P_SCALE})" if settings is None else f"bump(sample(hm, q).r, {P_SCALE})"
    return (f'texture hm: 2d = "{HEIGHT_MAP}" (data)\n'
            f"camera cam = perspective(eye: ({eye[0]:.6f}, {eye[1]:.6f}, {eye[2]:.6f}), target: (0, 0.75, 0), fov: 40)\n"
            "light l = directional(direction: (-0.7, -0.5, -0.5), intensity: 2.5)\n"
            "environment sky = uniform(#40485a)\n"
            f"let q = {q}\n"
            "output shown: vec2 = q\n"
            f"output start: vec2 = {base}\n"
            "output vt: vec3 = (dot(view, tangent), dot(view, bitangent), dot(view, world_normal))\n"
            f"material m = surface(albedo: (0.6, 0.3, 0.2), roughness: 0.6, normal: {normal})\n"
            "object wall = plane(size: (4, 4), material: m, rotate: (90, 0, 0), translate: (0, 0.75, 0))\n")


def _bilinear(img: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Level 0 of the map at uv ``q`` (..., 2), bilinear, wrapping (the definition's texel centres)."""
    h, w = img.shape
    x, y = q[..., 0] * w - 0.5, q[..., 1] * h - 0.5  # row 0 of the texels is v = 0
    x0, y0 = np.floor(x), np.floor(y)
    fx, fy = x - x0, y - y0
    i0, j0 = x0.astype(np.int64) % w, y0.astype(np.int64) % h
    i1, j1 = (i0 + 1) % w, (j0 + 1) % h
    return ((img[j0, i0] * (1 - fx) + img[j0, i1] * fx) * (1 - fy) + (img[j1, i0] * (1 - fx) + img[j1, i1] * fx) * fy)


def reference(start: np.ndarray, vt: np.ndarray) -> np.ndarray:
    """The exact intersection: the first depth d in [0, 1] with d ≥ 1 − h(start + shift·d)."""
    from texgraph import textures

    img = textures.load(str(HEIGHT_MAP), "2d", data=True).base[0, :, :, 0].astype(np.float64)
    v = vt / np.maximum(np.linalg.norm(vt, axis=-1, keepdims=True), 1e-300)
    sh = -P_SCALE * v[..., :2] / np.maximum(np.abs(v[..., 2:3]), 1 / 64)
    lo = np.zeros(start.shape[:-1])
    hi = np.ones(start.shape[:-1])
    todo = np.ones(start.shape[:-1], dtype=bool)
    prev = np.zeros(start.shape[:-1])
    for i in range(REF_STEPS + 1):
        idx = np.nonzero(todo)
        if not idx[0].size:
            break
        d = i / REF_STEPS
        f = d - (1 - np.clip(_bilinear(img, start[idx] + sh[idx] * d), 0, 1))
        hit = f >= 0
        lo[idx] = np.where(hit, prev[idx], d)
        hi[idx] = np.where(hit, d, hi[idx])
        prev[idx] = d
        todo[tuple(a[hit] for a in idx)] = False
    for _ in range(REF_BISECT):
        mid = 0.5 * (lo + hi)
        f = mid - (1 - np.clip(_bilinear(img, start + sh * mid[..., None]), 0, 1))
        hi, lo = np.where(f >= 0, mid, hi), np.where(f >= 0, lo, mid)
    return start + sh * hi[..., None]


def measure_parallax() -> tuple[list[list[str]], dict]:
    from texgraph import textures

    texels = textures.load(str(HEIGHT_MAP), "2d", data=True).size(0)[0]
    rows, points = [], {}
    for view, deg in P_VIEWS.items():
        graphs = {k: compile_text(parallax_source(deg, s), "parallax_bench.tg").graph for k, s in P_VARIANTS.items()}
        base = interp.evaluate(graphs["bump / normal map"], PW, PH, precision="f64")
        wall = np.linalg.norm(base["vt"], axis=-1) > 0
        ref = reference(base["start"][wall], base["vt"][wall])
        cpu_t = {k: median_time(lambda g=g: interp.evaluate(g, PW, PH, outputs=["color"]), CPU_RUNS,
                                clock=time.process_time) for k, g in graphs.items()}
        gl_t = dict(zip(graphs, gl_times_at(list(graphs.values()), PW, PH)))
        for k, g in graphs.items():
            errs = []
            for q in (interp.evaluate(g, PW, PH, outputs=["shown"])["shown"], gl.render(g, PW, PH)["shown"]):
                d = np.linalg.norm(q[wall] - ref, axis=-1) * texels  # uv units to texels of the map
                errs += [f"{np.sqrt(np.mean(d * d)):.3f}", f"{d.max():.2f}"]
            points.setdefault(view, {})[k] = (float(errs[0]), cpu_t[k], gl_t[k])
            rows.append([view, k, *errs, ms(cpu_t[k]), ms(gl_t[k])])
    return rows, points


def gl_times_at(graphs: list, w: int, h: int) -> list[float]:
    """Median GL frame time of each graph at w×h, drawn interleaved."""
    frames = [gl.Prepared(g, w, h) for g in graphs]
    try:
        for f in frames:
            f.draw()  # llvmpipe compiles the shader on the first draw
        return interleaved(frames, GL_RUNS)
    finally:
        for f in frames:
            f.release()


def plot(points: dict) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(points), figsize=(4 * len(points), 3.6), sharey=True)
    for ax, (view, pts) in zip(axes, points.items()):
        for prefix, style in (("steep ", "s-"), ("pom ", "o-"), ("pom adaptive", "^-")):
            ks = [k for k in pts if k.startswith(prefix) and (prefix == "pom adaptive" or "adaptive" not in k)]
            if ks:
                ax.plot([pts[k][1] * 1e3 for k in ks], [max(pts[k][0], 1e-3) for k in ks], style, label=prefix.strip())
        for k, m in (("simple", "D"), ("bump / normal map", "x")):
            ax.plot([pts[k][1] * 1e3], [max(pts[k][0], 1e-3)], m, label=k)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(f"view {view}")
        ax.set_xlabel("cpu frame (ms)")
    axes[0].set_ylabel("uv error, rmse (texels)")
    axes[-1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(PLOT, dpi=110)


def run_parallax(with_plot: bool) -> str:
    rows, points = measure_parallax()
    if with_plot:
        plot(points)
    header = ["view", "technique", "cpu f32 rmse", "cpu f32 max", "gl rmse", "gl max", "cpu frame", "gl frame"]
    return "\n".join([
        P_BEGIN,
        f"`benchmarks/relief.py`, {PW}×{PH}, the wall filling the view, depth {P_SCALE} in uv units, the map "
        f"{P_TILE:g}×{P_TILE:g} over the wall; error in texels of the map against the float64 intersection "
        f"({REF_STEPS} steps, {REF_BISECT} bisections); frames are the shaded image (POM's uv read by a bump).",
        "",
        table(header, rows),
        "",
        f"GL: {gl.renderer()}.",
        P_END,
    ])


# ================================================================ self-shadowing
# The POM wall above (adaptive 4–32 steps) with parallax_shadow toward its light, hard and soft,
# at fixed step counts and adaptive.  The error is that of the shadow factor over the wall's
# pixels against the same formula marched in float64 from the exact intersection q* on the map's
# level 0 (SHADOW_REF steps), so it holds both the march's and the view's error, and the blur of
# the level the lookups read.
S_BEGIN, S_END = "<!-- benchmarks/relief.py shadow: begin -->", "<!-- benchmarks/relief.py shadow: end -->"
S_VIEWS = {"45°": 45.0, "70°": 70.0}
S_LIGHT = np.array([0.7, 0.5, 0.5])  # toward the light (the scenes' directional (-0.7, -0.5, -0.5))
S_PENUMBRA = 0.25
SHADOW_REF = 2048
S_VARIANTS = {"no shadow": None}
for _mode in ("hard", "soft"):
    for _n in (4, 16, 64):
        S_VARIANTS[f"{_mode} {_n}"] = f"mode: {_mode}, min_steps: {_n}, max_steps: {_n}"
    S_VARIANTS[f"{_mode} adaptive 4–32"] = f"mode: {_mode}"


def shadow_source(view_deg: float, settings: str | None) -> str:
    """The POM wall of :func:`parallax_source`, its shadow factor an output and, unless
    ``settings`` is None, its material's ``shadow`` channel."""
    src = parallax_source(view_deg, "min_steps: 4, max_steps: 32")
    if settings is None:
        return src + "output sh: float = 1\n"
    shadow = f"parallax_shadow(hm, q, {P_SCALE}, {settings})"
    return (src.replace("roughness: 0.6,", f"roughness: 0.6, shadow: {shadow},")
            + f"output sh: float = {shadow}\n")


def shadow_reference(start: np.ndarray, mode: str) -> np.ndarray:
    """The shadow factor at the points ``start`` (uv) by the docs' formula, in float64 on level 0."""
    from texgraph import textures

    img = textures.load(str(HEIGHT_MAP), "2d", data=True).base[0, :, :, 0].astype(np.float64)
    lt = S_LIGHT / np.linalg.norm(S_LIGHT)  # the wall's frame is the world's: T = x, B = y, N = z
    h0 = np.clip(_bilinear(img, start), 0, 1)
    run = (P_SCALE * lt[:2] / max(lt[2], 1 / 64))[None, :] * (1 - h0)[:, None]
    occ = np.zeros(len(start))
    for j in range(1, SHADOW_REF):
        t = j / SHADOW_REF
        h = np.clip(_bilinear(img, start + run * t), 0, 1)
        z = h0 + (1 - h0) * t
        s = (h > z).astype(float) if mode == "hard" else np.clip((h - z) * (1 - t) / S_PENUMBRA, 0, 1)
        occ = np.maximum(occ, s)
    return 1 - occ


def measure_shadow() -> list[list[str]]:
    rows = []
    for view, deg in S_VIEWS.items():
        graphs = {k: compile_text(shadow_source(deg, s), "shadow_bench.tg").graph for k, s in S_VARIANTS.items()}
        base = interp.evaluate(graphs["no shadow"], PW, PH, precision="f64")
        wall = np.linalg.norm(base["vt"], axis=-1) > 0
        q_star = reference(base["start"][wall], base["vt"][wall])
        refs = {m: shadow_reference(q_star, m) for m in ("hard", "soft")}
        cpu_t = {k: median_time(lambda g=g: interp.evaluate(g, PW, PH, outputs=["color"]), CPU_RUNS,
                                clock=time.process_time) for k, g in graphs.items()}
        gl_t = dict(zip(graphs, gl_times_at(list(graphs.values()), PW, PH)))
        for k, g in graphs.items():
            errs = []
            if S_VARIANTS[k] is None:
                errs = ["—"] * 4
            else:
                for out in (interp.evaluate(g, PW, PH, outputs=["sh"])["sh"], gl.render(g, PW, PH)["sh"]):
                    d = out[..., 0][wall] - refs[k.split()[0]]
                    errs += [f"{np.sqrt(np.mean(d * d)):.3f}", f"{np.abs(d).max():.2f}"]
            rows.append([view, k, *errs, ms(cpu_t[k]), ms(gl_t[k])])
    return rows


def run_shadow() -> str:
    header = ["view", "shadow", "cpu f32 rmse", "cpu f32 max", "gl rmse", "gl max", "cpu frame", "gl frame"]
    lt = S_LIGHT / np.linalg.norm(S_LIGHT)
    return "\n".join([
        S_BEGIN,
        f"`benchmarks/relief.py --shadow`, {PW}×{PH}, the POM wall above (4–32 steps) lit at "
        f"{np.degrees(np.arccos(lt[2])):.0f}° from its normal; error of the shadow factor (0 to 1) over the wall "
        f"against the same formula marched in float64 from the exact intersection on level 0 ({SHADOW_REF} steps, "
        f"penumbra {S_PENUMBRA}); frames are the shaded image.",
        "",
        table(header, measure_shadow()),
        "",
        f"GL: {gl.renderer()}.",
        S_END,
    ])


if __name__ == "__main__":
    args = sys.argv[1:]
    if "--shadow" in args:
        s = run_shadow()
        if "--write" in args:
            write(s, S_BEGIN, S_END)
            print(f"wrote {OUT.relative_to(ROOT)}")
        else:
            emit(s)
    elif "--parallax" in args:
        s = run_parallax("--write" in args)
        if "--write" in args:
            write(s, P_BEGIN, P_END)
            print(f"wrote {OUT.relative_to(ROOT)} and {PLOT.relative_to(ROOT)}")
        else:
            emit(s)
    else:
        s = run()
        if "--write" in args:
            write(s)
            print(f"wrote {OUT.relative_to(ROOT)}")
        else:
            emit(s)
