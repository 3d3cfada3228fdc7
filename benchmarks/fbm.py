"""fBm of 6 octaves of Perlin noise at 1024×1024: the interpreter in float32 and float64, the GL
backend on this machine's renderer (llvmpipe without a GPU), and the generated shader's frame time
against a hand-written GLSL shader of the same fBm; and the frame time of fbm's default basis (the
hashed gradient noise, which the hand-written Perlin shader does not compute) beside them.

The hand-written shader below is what a graphics programmer would write for this fBm: Ken Perlin's
improved noise with GLSL's ``mix``, ``mod`` and vector arithmetic, and a constant octave loop.  It
computes the same function as texgraph's ``fbm`` (same permutation table, gradients and fade), so
the two images agree to float rounding; the script checks that before it reports a ratio.

GL times are of the draw plus ``glFinish`` into a 1024×1024 RGBA float32 target, the median of
several repetitions, the two shaders interleaved; program linking and the first draw (where
llvmpipe compiles the shader to machine code) are reported on their own.
"""
from __future__ import annotations

import os
import time

import numpy as np
from common import ShaderFrame, emit, interleaved, median_time, ms, table

from texgraph.backends import gl, interp
from texgraph.backends.glsl import generate
from texgraph.ops.noise import PERMUTATION
from texgraph.pipeline import compile_text

SIZE = 1024
SCALE = 8.0
SOURCE = f"output h: float = fbm(position * {SCALE}, octaves: 6, basis: perlin)"
DEFAULT_SOURCE = f"output h: float = fbm(position * {SCALE}, octaves: 6)"  # the gradient basis
INTERP_RUNS = 3
GL_RUNS = 15
SAME_IMAGE = 1e-5  # max abs difference allowed between the two shaders: float rounding of a sum ≤ 2
AIM = 1.1
# Mesa's on-disk shader cache would make link and first-draw times depend on earlier runs.
os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")

_TABLE = ",".join(str(int(v)) for v in PERMUTATION)
HAND_WRITTEN = f"""#version 330 core
uniform vec2 tg_resolution;
layout(location = 0) out vec4 frag;

const int P[256] = int[256]({_TABLE});

int perm(int i) {{ return P[i & 255]; }}

float grad(int h, vec3 p) {{
    h &= 15;
    float u = h < 8 ? p.x : p.y;
    float v = h < 4 ? p.y : (h == 12 || h == 14 ? p.x : p.z);
    return ((h & 1) == 0 ? u : -u) + ((h & 2) == 0 ? v : -v);
}}

vec3 fade(vec3 t) {{ return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }}

float noise(vec3 p) {{
    vec3 cell = floor(p);
    vec3 f = p - cell;
    ivec3 c = ivec3(mod(cell, 256.0));
    vec3 u = fade(f);
    int A = perm(c.x) + c.y, AA = perm(A) + c.z, AB = perm(A + 1) + c.z;
    int B = perm(c.x + 1) + c.y, BA = perm(B) + c.z, BB = perm(B + 1) + c.z;
    return mix(mix(mix(grad(perm(AA), f), grad(perm(BA), f - vec3(1, 0, 0)), u.x),
                   mix(grad(perm(AB), f - vec3(0, 1, 0)), grad(perm(BB), f - vec3(1, 1, 0)), u.x), u.y),
               mix(mix(grad(perm(AA + 1), f - vec3(0, 0, 1)), grad(perm(BA + 1), f - vec3(1, 0, 1)), u.x),
                   mix(grad(perm(AB + 1), f - vec3(0, 1, 1)), grad(perm(BB + 1), f - vec3(1, 1, 1)), u.x),
                   u.y),
               u.z);
}}

float fbm(vec3 p) {{
    float sum = 0.0, amp = 1.0, freq = 1.0;
    for (int i = 0; i < 6; ++i) {{
        sum += amp * noise(freq * p);
        freq *= 2.0;
        amp *= 0.5;
    }}
    return sum;
}}

void main() {{
    vec3 p = vec3(gl_FragCoord.xy / tg_resolution, 0.0) * {SCALE};
    frag = vec4(fbm(p), 0.0, 0.0, 1.0);
}}
"""
# The same fBm doubling the point in place instead of scaling it by a frequency: the same values
# (doubling is exact), and it shows how much the form of the loop alone costs on this renderer.
HAND_WRITTEN_IN_PLACE = HAND_WRITTEN.replace(
    "sum += amp * noise(freq * p);\n        freq *= 2.0;", "sum += amp * noise(p);\n        p *= 2.0;")
assert HAND_WRITTEN_IN_PLACE != HAND_WRITTEN


def _loop_remark(slowdown: float) -> str:
    if slowdown > 1.1:
        return ", so on this renderer the ratio depends on how the hand-written loop is written"
    return ""


def _agreement(shader_diff: float, interp_diff: float) -> str:
    def how(d: float) -> str:
        return "are identical" if d == 0 else f"differ by at most {d:.2g}"

    return (f"The hand-written images and the generated one {how(shader_diff)}; the generated "
            f"shader's image and the float32 interpreter's {how(interp_diff)}.")


def run() -> str:
    graph = compile_text(SOURCE, "fbm.tg").graph
    cpu = {p: median_time(lambda p=p: interp.evaluate(graph, SIZE, SIZE, precision=p), INTERP_RUNS, warmup=0,
                          clock=time.process_time)
           for p in ("f32", "f64")}
    reference = interp.evaluate(graph, SIZE, SIZE, precision="f32")["h"][..., 0]

    ctx = gl.context()
    renderer = gl.renderer()
    generated = ShaderFrame(ctx, generate(graph, "glsl330", standalone=True).code, SIZE)
    hand = ShaderFrame(ctx, HAND_WRITTEN, SIZE)
    in_place = ShaderFrame(ctx, HAND_WRITTEN_IN_PLACE, SIZE)
    default = ShaderFrame(ctx, generate(compile_text(DEFAULT_SOURCE, "fbm.tg").graph, "glsl330", standalone=True).code, SIZE)
    shaders = [generated, hand, in_place, default]

    def image(s: ShaderFrame) -> np.ndarray:
        return s.rgba()[::-1, :, 0]  # top row first, as the interpreter's
    try:
        gen_img = image(generated)
        shader_diff = max(float(np.max(np.abs(gen_img - image(s)))) for s in shaders[1:3])
        if not shader_diff <= SAME_IMAGE:
            raise SystemExit(f"a hand-written shader computes another image (max diff {shader_diff:g})")
        interp_diff = float(np.max(np.abs(gen_img - reference)))
        gen_t, hand_t, in_place_t, default_t = interleaved(shaders, GL_RUNS)
        whole = median_time(lambda: gl.render(graph, SIZE, SIZE), 3)
    finally:
        for s in shaders:
            s.release()

    ratio = gen_t / hand_t
    mpix = SIZE * SIZE / 1e6
    rows = [
        ["interpreter, float32 (CPU time)", ms(cpu["f32"]), f"{mpix / cpu['f32']:.2f}"],
        ["interpreter, float64 (CPU time)", ms(cpu["f64"]), f"{mpix / cpu['f64']:.2f}"],
        ["GL, generated shader: draw + finish (wall)", ms(gen_t), f"{mpix / gen_t:.1f}"],
        ["GL, hand-written shader: draw + finish (wall)", ms(hand_t), f"{mpix / hand_t:.1f}"],
        ["GL, hand-written, `p *= 2.0` in the loop: draw + finish (wall)", ms(in_place_t), f"{mpix / in_place_t:.1f}"],
        ["GL, `gl.render` end to end: link, draw, read back (wall)", ms(whole), f"{mpix / whole:.1f}"],
        ["GL, generated shader of fbm's default basis (`gradient`): draw + finish (wall)", ms(default_t),
         f"{mpix / default_t:.1f}"],
    ]
    verdict = "meets" if ratio <= AIM else "misses"
    return "\n".join([
        "## fBm render time",
        "",
        f"`{SOURCE}` at {SIZE}×{SIZE}: Perlin noise (his permutation table), lacunarity 2, gain 0.5. Interpreter: median of "
        f"{INTERP_RUNS} runs, default tiles, in CPU time of the process (it runs on one thread; other "
        f"load on the machine does not count). GL on **{renderer}**: wall time, median of {GL_RUNS} "
        "draws of each shader, interleaved (the renderer's threads share the machine, so other load "
        "slows both shaders alike and the ratio stands).",
        "",
        table(["what", "time", "Mpixel/s"], rows),
        "",
        f"**Generated / hand-written frame time: {ratio:.3f}** (aim ≤ {AIM}, which this {verdict}).",
        "",
        "The hand-written shader is in `benchmarks/fbm.py`: the same noise written the usual way "
        "(`mix`, `mod`, vector arithmetic), scaling the point by a frequency each octave. The ratio is "
        "taken against it. Written with the point doubled in place instead (`p *= 2.0`, same values), "
        f"it takes {in_place_t / hand_t:.2f}× as long here{_loop_remark(in_place_t / hand_t)}. "
        + _agreement(shader_diff, interp_diff)
        + f" fbm's default basis, the hashed gradient noise (`{DEFAULT_SOURCE}`), takes "
        f"{default_t / gen_t:.2f}× the Perlin shader's frame (docs/performance.md, noise bases).",
        "",
        "One-time GL costs, before the timed draws:",
        "",
        table(["shader", "link (`ctx.program`)", "first draw (the driver compiles the shader)"],
              [["generated", ms(generated.link), ms(generated.first_draw)],
               ["hand-written", ms(hand.link), ms(hand.first_draw)],
               ["hand-written, `p *= 2.0`", ms(in_place.link), ms(in_place.first_draw)]]),
    ])


if __name__ == "__main__":
    emit(run())
