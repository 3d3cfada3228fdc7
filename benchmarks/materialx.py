"""texgraph against MaterialX on the GPU (llvmpipe without one): frame time, shader size and
generation time, for MaterialX's ``fractal3d`` node and two examples rebuilt as MaterialX graphs.

MaterialX (the ``materialx`` package, ``pip install -e '.[bench]'``) generates GLSL with its GLSL
shader generator (``GlslShaderGenerator``, GLSL 4.00).  Each comparison draws both shaders at
1024×1024 into an RGBA float32 target in one moderngl context, interleaved (one draw of each in
turn), and reports the median draw + ``glFinish`` time of each; the ratio is texgraph's over
MaterialX's.

* **fBm, one main.**  texgraph's ``fbm(position * 8, octaves: 6)`` (its function form,
  ``tg_out_h(position)``) and MaterialX's ``fractal3d`` (octaves 6, lacunarity 2, diminish 0.5,
  amplitude 1) of ``position × 8`` (MaterialX's ``mx_fractal3d_float`` and the library code it
  includes), each called from the same fragment ``main()`` with position ``(uv, 0)``; the
  parameters are constants in both.
* **fBm, MaterialX's uniforms.**  The same, MaterialX's ``main()`` as generated: its node
  parameters are uniforms, its position the vertex data (here ``(uv, 0)`` from the fragment).
* **Each generator's own main.**  The fBm, ``examples/smoke.tg`` (domain-warped turbulence and
  fBm: noise-heavy) and ``examples/brick.tg`` (two filtered textures: texture-heavy) as
  texgraph's standalone shader (``texgraph.backends.gl.Prepared``: its own main, its uniforms and
  textures as ``texgraph render --backend gl`` binds them) against the closest MaterialX graph,
  generated with its main (node parameters as uniforms).  MaterialX has no turbulence node, so the
  smoke graph's turbulences are ``fractal3d`` nodes (the same octaves; fBm of signed noise instead
  of absolute values: the same lattice work); the brick graph's textures are MaterialX ``image``
  nodes of the same files (hardware filtering with trilinear mipmaps; the detail map's bicubic
  filter is MaterialX's ``cubic`` filtertype), and texgraph filters in the shader (``texelFetch``
  taps, its default: exact against the interpreter).

Generation time is in process: texgraph from source text to GLSL (parse, resolve, passes,
emit), MaterialX from a built document to GLSL (``generate``), both after a warm-up, median of
runs; MaterialX's one-off library loading is shown apart.
"""
from __future__ import annotations

import os
import re
import statistics
import time
from pathlib import Path

import numpy as np
from common import ROOT, ShaderFrame, emit, interleaved, ms, table

from texgraph.backends import gl
from texgraph.backends.glsl import generate
from texgraph.pipeline import compile_file, compile_text

SIZE = 1024
GL_RUNS = 15
GEN_RUNS = 25
FBM_SOURCE = "output h: float = fbm(position * 8.0, octaves: 6)"
# Mesa's on-disk shader cache would make compile times depend on earlier runs (frame times do not).
os.environ.setdefault("MESA_SHADER_CACHE_DISABLE", "true")


# ------------------------------------------------------------------------------- MaterialX side
def _mx():
    import MaterialX as mx
    from MaterialX import PyMaterialXGenGlsl as mxgl, PyMaterialXGenShader as mxgs

    return mx, mxgl, mxgs


class MaterialX:
    """The standard library, loaded once, and a GLSL generator."""

    def __init__(self):
        mx, mxgl, mxgs = _mx()
        t0 = time.perf_counter()
        self.lib = mx.createDocument()
        self.search = mx.getDefaultDataSearchPath()
        mx.loadLibraries(mx.getDefaultDataLibraryFolders(), self.search, self.lib)
        self.load_time = time.perf_counter() - t0
        self.version = mx.getVersionString()
        self.gen = mxgl.GlslShaderGenerator.create()

    def document(self):
        mx, _, _ = _mx()
        doc = mx.createDocument()
        doc.importLibrary(self.lib)
        return doc

    def generate(self, output) -> tuple[str, float]:
        """(pixel shader, median generation time) of an output element."""
        _, _, mxgs = _mx()

        def once():
            ctx = mxgs.GenContext(self.gen)
            ctx.registerSourceCodeSearchPath(self.search)
            return self.gen.generate("shader", output, ctx).getSourceCode(mxgs.PIXEL_STAGE)

        once()
        times = []
        for _ in range(GEN_RUNS):
            t0 = time.perf_counter()
            code = once()
            times.append(time.perf_counter() - t0)
        return code, statistics.median(times)


def _fractal(ng, name, position, octaves):
    node = ng.addNode("fractal3d", name, "float")
    node.setConnectedNode("position", position)
    node.setInputValue("octaves", octaves)
    node.setInputValue("lacunarity", 2.0)
    node.setInputValue("diminish", 0.5)
    node.setInputValue("amplitude", 1.0)
    return node


def _binary(ng, op, name, type_, a, b):
    node = ng.addNode(op, name, type_)
    for port, v in (("in1", a), ("in2", b)):
        if isinstance(v, (int, float, tuple)):
            if isinstance(v, tuple):
                mx, _, _ = _mx()
                v = mx.Vector3(*v)
            node.setInputValue(port, v)
        else:
            node.setConnectedNode(port, v)
    return node


def mx_fbm(m: MaterialX):
    doc = m.document()
    ng = doc.addNodeGraph("NG_fbm")
    pos = ng.addNode("position", "pos", "vector3")
    pos.setInputValue("space", "object")
    scaled = _binary(ng, "multiply", "scaled", "vector3", pos, 8.0)
    out = ng.addOutput("out", "float")
    out.setConnectedNode(_fractal(ng, "fbm", scaled, 6))
    return doc, out


def mx_smoke(m: MaterialX):
    """examples/smoke.tg's alpha: p = 3·position; q = p + 1.4·(f(p), f(p + (5.2, 1.3, 0)), 0);
    r = q + 1.4·(f(q + (1.7, 9.2, 0)), f(q + (8.3, 2.8, 0)), 0) with 4-octave fractals f;
    t = 0.5 + 0.5·fractal(r, 5); d = clamp(1.4·t^1.6, 0, 1); alpha = smoothstep(0.15, 0.85, d)."""
    doc = m.document()
    ng = doc.addNodeGraph("NG_smoke")
    pos = ng.addNode("position", "pos", "vector3")
    pos.setInputValue("space", "object")
    p = _binary(ng, "multiply", "p", "vector3", pos, 3.0)

    def warp(base, offsets, tag):
        fs = []
        for k, off in enumerate(offsets):
            at = base if off == (0, 0, 0) else _binary(ng, "add", f"{tag}_at{k}", "vector3", base, off)
            fs.append(_fractal(ng, f"{tag}_f{k}", at, 4))
        comb = ng.addNode("combine3", f"{tag}_c", "vector3")
        comb.setConnectedNode("in1", fs[0])
        comb.setConnectedNode("in2", fs[1])
        comb.setInputValue("in3", 0.0)
        return _binary(ng, "add", tag, "vector3", base, _binary(ng, "multiply", f"{tag}_w", "vector3", comb, 1.4))

    q = warp(p, [(0, 0, 0), (5.2, 1.3, 0.0)], "q")
    r = warp(q, [(1.7, 9.2, 0.0), (8.3, 2.8, 0.0)], "r")
    f = _fractal(ng, "t_f", r, 5)
    t = _binary(ng, "add", "t", "float", _binary(ng, "multiply", "t_h", "float", f, 0.5), 0.5)
    powed = _binary(ng, "power", "t_p", "float", t, 1.6)
    d = ng.addNode("clamp", "d", "float")
    d.setConnectedNode("in", _binary(ng, "multiply", "d_s", "float", powed, 1.4))
    alpha = ng.addNode("smoothstep", "alpha", "float")
    alpha.setConnectedNode("in", d)
    alpha.setInputValue("low", 0.15)
    alpha.setInputValue("high", 0.85)
    out = ng.addOutput("out", "float")
    out.setConnectedNode(alpha)
    return doc, out


def mx_brick(m: MaterialX, detail_filter: str = "cubic"):
    """examples/brick.tg's albedo: the brick texture at uv·3 times mix(1, 2·detail, 0.6), the
    detail texture at uv·11 (bicubic: MaterialX's ``cubic``)."""
    doc = m.document()
    ng = doc.addNodeGraph("NG_brick")
    uv = ng.addNode("texcoord", "uv", "vector2")
    images = []
    for name, file, repeat, type_, filt in (("bricks", "brick_albedo.png", 3.0, "color3", "linear"),
                                             ("grain", "detail.png", 11.0, "float", detail_filter)):
        at = _binary(ng, "multiply", f"{name}_uv", "vector2", uv, repeat)
        img = ng.addNode("image", name, type_)
        img.setInputValue("file", str(ROOT / "examples" / "textures" / file), "filename")
        img.setConnectedNode("texcoord", at)
        img.setInputValue("filtertype", filt)
        images.append(img)
    bricks, grain = images
    amount = ng.addNode("mix", "amount", "float")
    amount.setInputValue("bg", 1.0)
    amount.setConnectedNode("fg", _binary(ng, "multiply", "twice", "float", grain, 2.0))
    amount.setInputValue("mix", 0.6)
    albedo = _binary(ng, "multiply", "albedo", "color3", bricks, amount)
    out = ng.addOutput("out", "color3")
    out.setConnectedNode(albedo)
    return doc, out


# ------------------------------------------------------------------------------ shader wrapping
_VERTEX_IN = re.compile(r"in VertexData\s*\{[^}]*\}\s*vd;", re.S)
_MAIN = re.compile(r"\nvoid main\(\)\s*\{", re.S)


def mx_with_fragment_inputs(code: str) -> str:
    """MaterialX's pixel shader with its own main, its vertex data (object position, texcoord)
    computed from ``gl_FragCoord`` instead of read from a vertex stage."""
    code, n = _VERTEX_IN.subn("struct tg_VertexData { vec3 positionObject; vec2 texcoord_0; } vd;\n"
                              "uniform vec2 tg_resolution;", code)
    assert n == 1, "MaterialX's pixel shader has no VertexData block"
    code, n = _MAIN.subn("\nvoid main()\n{\n    vec2 tg_uv = gl_FragCoord.xy / tg_resolution;\n"
                         "    vd.positionObject = vec3(tg_uv, 0.0);\n    vd.texcoord_0 = tg_uv;", code)
    assert n == 1
    return code


def mx_fbm_same_main(code: str) -> str:
    """MaterialX's fBm library code with texgraph's benchmark main (constant parameters)."""
    head = _VERTEX_IN.sub("", code[:code.rindex("\nvoid main()")])
    head = re.sub(r"^uniform .*$", "", head, flags=re.M)
    head = head.replace("out vec4 out1;", "")
    return head + _MAIN_TEMPLATE.format(
        call="float r; mx_fractal3d_float(1.0, 6, 2.0, 0.5, p * 8.0, r); return r;")


_MAIN_TEMPLATE = """
uniform vec2 tg_resolution;
layout(location = 0) out vec4 tg_frag;
float tg_bench(vec3 p) {{ {call} }}
void main() {{
    vec3 p = vec3(gl_FragCoord.xy / tg_resolution, 0.0);
    tg_frag = vec4(tg_bench(p), 0.0, 0.0, 1.0);
}}
"""


def tg_fbm_same_main(graph) -> str:
    code = generate(graph, "glsl330").code
    return "#version 330 core\n" + code + _MAIN_TEMPLATE.format(call="return tg_out_h(p);")


# ----------------------------------------------------------------------------------- drawing
class Prepared:
    """texgraph's standalone shader as ``render --backend gl`` draws it."""

    def __init__(self, graph):
        self.frame = gl.Prepared(graph, SIZE, SIZE)
        self.frame.draw()

    def draw(self) -> None:
        self.frame.draw()

    def image(self) -> np.ndarray:
        return next(iter(self.frame.images().values()))

    def release(self) -> None:
        self.frame.release()


def _mx_texture(ctx, path: Path, channels: int):
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(str(path))
    px = buf.get_pixels(oiio.UINT8)[::-1]  # GL rows start at the bottom; MaterialX's v is up too
    px = np.ascontiguousarray(px[:, :, :channels] if px.shape[2] >= channels else np.repeat(px, channels, 2))
    tex = ctx.texture((px.shape[1], px.shape[0]), channels, px.tobytes())
    tex.build_mipmaps()
    tex.filter = (ctx.LINEAR_MIPMAP_LINEAR, ctx.LINEAR)
    tex.repeat_x = tex.repeat_y = True
    return tex


def _tg_generation(source: str | None, path: Path | None, outputs=None) -> float:
    def once():
        compiled = (compile_text(source, str(path) if path else "bench.tg", outputs) if source
                    else compile_file(str(path), outputs))
        return generate(compiled.graph, "glsl330", standalone=True).code

    once()
    times = []
    for _ in range(GEN_RUNS):
        t0 = time.perf_counter()
        once()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _size(code: str) -> str:
    return f"{len(code.encode('utf-8')):,} B"


def run() -> str:
    m = MaterialX()
    ctx = gl.context()
    renderer = gl.renderer()
    rows, notes = [], []

    # fBm, one main: constants in both.
    fbm_graph = compile_text(FBM_SOURCE, "fbm.tg").graph
    mx_doc, mx_out = mx_fbm(m)
    mx_code, mx_gen = m.generate(mx_out)
    tg_gen = _tg_generation(FBM_SOURCE, None)
    tg_fn = generate(fbm_graph, "glsl330").code
    same = [ShaderFrame(ctx, tg_fbm_same_main(fbm_graph), SIZE), ShaderFrame(ctx, mx_fbm_same_main(mx_code), SIZE)]
    mx_uniforms = ShaderFrame(ctx, mx_with_fragment_inputs(mx_code), SIZE)
    tg_own = Prepared(fbm_graph)
    shaders = same + [mx_uniforms, tg_own]
    try:
        a, b, c = same[0].rgba(), same[1].rgba(), mx_uniforms.rgba()
        for name, img in (("texgraph", a), ("MaterialX", b)):
            if not (np.isfinite(img).all() and float(np.std(img[:, :, 0])) > 0.01):
                raise SystemExit(f"{name}'s fBm image is flat or not finite")
        if not np.array_equal(b[:, :, 0], c[:, :, 0]):
            notes.append(f"MaterialX's fBm with uniforms differs from its constant form by at most "
                         f"{float(np.max(np.abs(b[:, :, 0] - c[:, :, 0]))):.2g}.")
        own = tg_own.image()[::-1, :, 0]
        if float(np.max(np.abs(own - a[:, :, 0]))) > 1e-6:
            raise SystemExit("texgraph's function form and its standalone shader compute different fBm images")
        t_tg, t_mx, t_mxu, t_own = interleaved(shaders, GL_RUNS)
    finally:
        for s in shaders:
            s.release()
    rows.append(["fBm, 6 octaves: one main, constant parameters", ms(t_tg), ms(t_mx), f"**{t_tg / t_mx:.2f}**",
                 f"{_size(tg_fn)} / {_size(mx_code)}", f"{ms(tg_gen)} / {ms(mx_gen)}"])
    rows.append(["fBm: MaterialX's main, its parameters uniforms", ms(t_tg), ms(t_mxu), f"**{t_tg / t_mxu:.2f}**",
                 "", ""])
    rows.append(["fBm: each generator's own main", ms(t_own), ms(t_mxu), f"**{t_own / t_mxu:.2f}**",
                 f"{_size(generate(fbm_graph, 'glsl330', standalone=True).code)} / {_size(mx_code)}", ""])
    fbm_ratio = t_tg / t_mx

    # The two examples, each generator's own main.
    brick = ROOT / "examples" / "brick.tg"
    hardware = brick.read_text(encoding="utf-8").replace('"textures/brick_albedo.png"', '"textures/brick_albedo.png" (hardware)')
    hardware = hardware.replace("(data, filter: bicubic)", "(data, hardware)")
    assert hardware.count("hardware") == 2
    for label, path, source, outputs, build in (
            ("`examples/smoke.tg` (noise: 4 turbulences, 1 fBm), alpha", ROOT / "examples" / "smoke.tg", None,
             ["alpha"], mx_smoke),
            ("`examples/brick.tg` (2 textures), albedo", brick, None, ["albedo"], mx_brick),
            ("`examples/brick.tg`, both textures `hardware` (detail bilinear on both sides)", brick, hardware,
             ["albedo"], lambda m: mx_brick(m, "linear"))):
        graph = (compile_text(source, str(path), outputs) if source else compile_file(str(path), outputs)).graph
        tg_code = generate(graph, "glsl330", standalone=True).code
        tg_gen = _tg_generation(source, path, outputs)
        doc, out = build(m)
        code, gen_time = m.generate(out)
        textures = {}
        if path == brick:
            textures = {"bricks_file": _mx_texture(ctx, ROOT / "examples" / "textures" / "brick_albedo.png", 3),
                        "grain_file": _mx_texture(ctx, ROOT / "examples" / "textures" / "detail.png", 1)}
        pair = [Prepared(graph), ShaderFrame(ctx, mx_with_fragment_inputs(code), SIZE, textures)]
        try:
            for name, img in (("texgraph", pair[0].image()), ("MaterialX", pair[1].rgba())):
                if not (np.isfinite(img).all() and float(np.std(img[..., 0])) > 0.005):
                    raise SystemExit(f"{name}'s image of {path.name} is flat or not finite")
            t_a, t_b = interleaved(pair, GL_RUNS)
        finally:
            for s in pair:
                s.release()
            for tex in textures.values():
                tex.release()
        rows.append([label, ms(t_a), ms(t_b), f"**{t_a / t_b:.2f}**", f"{_size(tg_code)} / {_size(code)}",
                     f"{ms(tg_gen)} / {ms(gen_time)}"])

    helpers = ", ".join(f"`{h}`" for h in generate(fbm_graph, "glsl330").helpers)
    perm = "tg_perlin_perm" in tg_fn
    return "\n".join([
        "## Against MaterialX",
        "",
        f"`benchmarks/materialx.py`: texgraph's GLSL against MaterialX {m.version}'s (its GLSL shader "
        f"generator) on **{renderer}**, at {SIZE}×{SIZE}, one moderngl context, the two shaders' draws "
        f"interleaved, median of {GL_RUNS} draw + `glFinish` each (wall time: other load slows both alike, "
        "the ratio stands). Generation: in process, source text (texgraph) or a built document (MaterialX) "
        f"to GLSL, median of {GEN_RUNS} after a warm-up; MaterialX loaded its standard library once "
        f"before, in {ms(m.load_time)}. The script's docstring says how each pair is built.",
        "",
        table(["graph", "texgraph frame", "MaterialX frame", "texgraph / MaterialX", "GLSL bytes (texgraph / MaterialX)",
               "generation (texgraph / MaterialX)"], rows),
        "",
        f"**fBm frame time: texgraph takes {fbm_ratio:.2f}× MaterialX `fractal3d`'s** (one main, constant "
        "parameters; the aim of issue 12 is ≤ 0.6× with a hashed noise basis). texgraph's fBm helpers here: "
        f"{helpers}."
        + (" Its Perlin noise reads Ken Perlin's 256-entry permutation table, a dynamically indexed constant "
           "array, which GPUs and llvmpipe read slowly; MaterialX hashes lattice points with integer arithmetic "
           "(Jenkins' lookup3). A hashed gradient basis meant to close this gap (pcg3d instead of the table, the "
           "first part of issue 12) is separate work, still in progress; this table shows it once it is the "
           "default basis." if perm else ""),
        "",
        *(notes and [" ".join(notes), ""]),
        "The MaterialX graphs are the closest this library can build: smoke's turbulences become `fractal3d` "
        "(fBm of signed noise; same octave count), and brick's textures are sampled by the hardware with "
        "trilinear mipmaps where texgraph filters in the shader by default (explicit `texelFetch` taps that "
        "the interpreter matches) — the last row puts both on the hardware path (texgraph's `hardware` textures: one "
        "filtered fetch, mipmaps built on the GPU) with the detail map bilinear on both sides, since the hardware has "
        "no bicubic filter. The frame times compare like work; the images are not the same.",
    ])


if __name__ == "__main__":
    emit(run())
