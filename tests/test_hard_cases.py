"""Hard cases: deep graphs, tiled against untiled evaluation, identifiers that are GLSL keywords and
built-ins, large coordinates, and params of every type set from outside."""
from __future__ import annotations

import math
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from texgraph import crosscheck
from texgraph.backends import gl, interp
from texgraph.backends.glsl import TARGETS, generate
from texgraph.ops.registry import public_ops
from texgraph.pipeline import compile_text

STAGE_FLAGS = {"glsl330": [], "glsl450": ["-V"], "essl300": []}


def validate(code: str, target: str, tmp_path) -> None:
    validator = shutil.which("glslangValidator")
    assert validator, "glslangValidator is needed (Debian: glslang-tools)"
    path = tmp_path / f"{target}.frag"
    path.write_text(code)
    spirv = ["-o", str(tmp_path / "out.spv")] if target == "glsl450" else []
    r = subprocess.run([validator, *STAGE_FLAGS[target], *spirv, str(path)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def agree(graph, size=(24, 16), params=None) -> None:
    """The GL runner and the float32 interpreter agree within crosscheck's derived tolerance, and
    both are free of NaN."""
    report = crosscheck.crosscheck(graph, *size, params=params)
    for o in report.outputs:
        assert o.passed, (o.name, o.max_abs, o.tolerance, o.over_fraction)


# ---------------------------------------------------------------- 500 nested ops

# Each step maps [0, 1] into [0, 1] with slope at most 1, so rounding differences between the
# backends stay a few ulps however deep the chain (a chain of expanding maps, fract(1.7x) say,
# is chaotic: its float32 result means nothing after a few dozen steps on any backend).
STEPS = ["sin({x})", "({x} * 0.5 + 0.25)", "mix({x}, uv.y, 0.3)", "abs({x} - 0.3)", "clamp({x}, 0, 1)",
         "sqrt(pow({x}, 2) + 0.25) - 0.25", "max({x}, uv.x * 0.5)", "remap({x}, 0, 2, 0.25, 0.75)",
         "min({x}, 1 - uv.y * 0.1)", "({x} + (if uv.x < 0.5 then 0.1 else -0.1)) * 0.8"]


def nested(depth: int) -> str:
    e = "uv.x"
    for i in range(depth):
        e = STEPS[i % len(STEPS)].format(x=e)
    return e


def test_500_nested_ops_compile_evaluate_and_agree(gl_context, tmp_path):
    c = compile_text(f"output o: float = {nested(500)}\n", "deep.tg")
    assert len(c.graph.nodes) > 500
    f32 = interp.evaluate(c.graph, 24, 16)["o"]
    f64 = interp.evaluate(c.graph, 24, 16, precision="f64")["o"]
    assert np.isfinite(f32).all() and np.abs(f32 - f64).max() < 1e-5
    agree(c.graph)
    for target in TARGETS:
        validate(generate(c.graph, target, standalone=True).code, target, tmp_path)


def test_500_bindings_deep():
    """A chain of 500 bindings builds the very graph that the 500-deep expression does."""
    src = "".join(f"let a{i} = {STEPS[(i - 1) % len(STEPS)].format(x=f'a{i - 1}')}\n" for i in range(1, 501))
    c = compile_text("let a0 = uv.x\n" + src + "output o: float = a500\n", "deep.tg")
    direct = compile_text(f"output o: float = {nested(500)}\n", "deep.tg")
    assert [n.key() for n in c.graph.nodes] == [n.key() for n in direct.graph.nodes]
    assert np.array_equal(interp.evaluate(c.graph, 8, 8)["o"], interp.evaluate(direct.graph, 8, 8)["o"])


def test_wide_graph_of_many_outputs(gl_context):
    """Many outputs sharing subexpressions: each output's function is complete on its own."""
    src = "let base = sin(uv.x * 6) * 0.5 + 0.5\n" + "".join(
        f"output o{i}: float = {nested(i % 7 + 1).replace('uv.x', 'base')}\n" for i in range(8))
    graph = compile_text(src, "wide.tg").graph
    agree(graph)


# ---------------------------------------------------------------- tiled equals untiled

def _arg(kind: str) -> str:
    return {"P": "p", "T": "p.x", "N": "p.x", "V": "p.xy", "A": "p.x", "S": "p.x", "float": "p.y",
            "vec2": "p.xy", "vec3": "p", "vec4": "(p, 1)", "color": "p", "rgba": "(p, 0.5)",
            "int": "1", "bool": "true"}[kind]


# The texture that ops sampling one read (an NPOT RGBA image: every channel varies).
TEXTURE = Path(__file__).resolve().parents[1] / "examples" / "textures" / "npot_37x23.png"
HEIGHT = TEXTURE.parent / "height_16bit.tif"  # a one-channel height map, for the relief ops


def every_op_graph() -> str:
    """One output per public op, each called with its required arguments (from the registry, so
    new op families are covered without touching this file)."""
    lines = ["param s: float = 3", "let p = position * s + (0.1, -0.2, 0.3)",
             f'texture tex: 2d = "{TEXTURE}"', f'texture height: 2d = "{HEIGHT}" (data)']
    for name, opdef in sorted(public_ops().items()):
        args = []
        for q in opdef.params:
            if q.kind == "texture":  # relief ops read a height map (a colour image is refused there)
                args.append(f"{q.name}: {'height' if opdef.family == 'relief' else 'tex'}")
            elif q.kind == "stops":
                args.append(f"{q.name}: [(0, 0.0), (0.5, 1.0), (1, 0.25)]")
            elif q.kind == "value" and not q.has_default:
                args.append(f"{q.name}: {_arg(q.type)}")
        value = f"{name}({', '.join(args)})"
        # The result type: type variables resolve to the arguments' (scalars here, vec2 for V).
        t = {"T": "float", "N": "float", "A": "float", "S": "float", "V": "vec2"}.get(opdef.result, opdef.result)
        if t == "bool":
            t, value = "float", f"if {value} then 1 else 0"
        lines.append(f"output op_{name}: {'float' if t == 'int' else t} = {value}")
    return "\n".join(lines) + "\n"


GRAPHS = {
    "math": "param k: float = 2.5\nlet q = (uv * 7 - 3) * k\n"
            "output a: vec4 = (fract(q), mod(q.x, q.y), atan2(q.y, q.x))\n"
            "output b: color = normalize((q, 1))\noutput c: float = smoothstep(0, 1, length(q) / 9)\n",
    "every op": None,
}


@pytest.mark.parametrize("precision", ["f32", "f64"])
@pytest.mark.parametrize("graph_name", list(GRAPHS))
def test_tiled_equals_untiled_bitwise(graph_name, precision):
    src = GRAPHS[graph_name] or every_op_graph()
    graph = compile_text(src, "tiles.tg").graph
    w, h = 37, 23  # odd sizes: partial tiles on both edges
    whole = interp.evaluate(graph, w, h, precision=precision, tile_pixels=w * h)
    # One-pixel tiles for the small graph; the every-op graph is costly per tile (its ~80 ops).
    sizes = (1, 7, 64, 300) if GRAPHS[graph_name] else (97, 300)
    for tile_pixels in sizes:
        # tiles on three threads (--jobs), more tiles than threads: the same bytes, in order (at
        # the largest size: a thread per tiny tile costs more than the tile)
        for jobs in (1, 3) if tile_pixels == sizes[-1] else (1,):
            tiled = interp.evaluate(graph, w, h, precision=precision, tile_pixels=tile_pixels, jobs=jobs)
            for name in graph.outputs:
                assert np.array_equal(whole[name], tiled[name], equal_nan=True), (name, tile_pixels, jobs)
                assert whole[name].tobytes() == tiled[name].tobytes(), (name, tile_pixels, jobs)


def test_tiles_cover_the_image_once():
    for w, h, t in [(37, 23, 7), (1, 1, 1), (5, 100, 16), (128, 3, 1000)]:
        covered = np.zeros((h, w), dtype=int)
        for x0, y0, tw, th in interp.tiles(w, h, t):
            assert tw * th <= max(t, 1)
            covered[y0:y0 + th, x0:x0 + tw] += 1
        assert (covered == 1).all()


def test_every_op_graph_calls_every_op():
    src = every_op_graph()
    for name in public_ops():
        assert f"{name}(" in src


# ---------------------------------------------------------------- GLSL keywords and built-ins as names

GLSL_NAMES = ["main", "texture", "discard", "gl_FragColor", "gl_Position", "gl_FragCoord", "float2", "sample",
              "input", "uniform", "layout", "precision", "highp", "struct", "switch", "default", "while",
              "break", "sampler2D", "mat4", "dvec3", "inversesqrt", "atan", "void", "out", "inout", "const",
              "attribute", "varying", "centroid", "smooth", "flat", "patch", "subroutine", "buffer", "shared",
              "tg_resolution", "tg_uv", "tg_p_main", "tg_out_main", "t0", "t1", "mod", "fract", "pow"]


def keyword_graph() -> str:
    """Params, bindings and outputs named like GLSL keywords, built-ins and texgraph's own
    mangled names, which must not collide with anything once mangled."""
    lines = []
    for i, name in enumerate(GLSL_NAMES):
        if i % 3 == 0:
            lines.append(f"param {name}: float = {i / 10}")
        elif i % 3 == 1:
            lines.append(f"let {name} = uv.x * {i}")
        else:
            lines.append(f"output {name}: float = {GLSL_NAMES[i - 2]} + {GLSL_NAMES[i - 1]} + uv.y")
    return "\n".join(lines) + "\n"


def standalone_parts(graph, target: str) -> list[str]:
    """The standalone shaders of ``graph`` for ``target``, at most 8 outputs each (as the GL runner
    draws them): every output's fragment output and function, in some shader."""
    from texgraph.pipeline import select_outputs

    names = list(graph.outputs)
    return [generate(select_outputs(graph, names[i:i + 8]), target, standalone=True).code
            for i in range(0, len(names), 8)]


def test_glsl_keywords_as_names_compile_validate_and_agree(gl_context, tmp_path):
    graph = compile_text(keyword_graph(), "keywords.tg").graph
    assert len(graph.outputs) == len(GLSL_NAMES) // 3
    for target in TARGETS:
        codes = standalone_parts(graph, target)
        for code in codes:
            validate(code, target, tmp_path)
        assert standalone_parts(graph, target) == codes
    w, h = 8, 4
    cpu = interp.evaluate(graph, w, h, precision="f64")
    gpu = gl.render(graph, w, h)
    u = (np.arange(w) + 0.5) / w
    v = ((h - 1 - np.arange(h)) + 0.5) / h
    for i, name in enumerate(GLSL_NAMES):
        if i % 3 != 2:
            continue
        want = (i - 2) / 10 + u[None, :] * (i - 1) + v[:, None]  # param + let + uv.y
        assert np.allclose(cpu[name][..., 0], want, rtol=0, atol=1e-12), name
        assert np.allclose(gpu[name][..., 0], want, rtol=4e-7, atol=1e-6), name
    agree(graph, (w, h))


def test_glsl_keywords_never_reach_the_code_unmangled():
    codes = standalone_parts(compile_text(keyword_graph(), "keywords.tg").graph, "glsl330")
    declared = {line.split()[2].rstrip(";") for code in codes for line in code.splitlines()
                if line.startswith("uniform ")}
    assert declared == {f"tg_p_{n}" for i, n in enumerate(GLSL_NAMES) if i % 3 == 0} | {"tg_resolution"}
    assert all(code.count("void main(") == 1 for code in codes)


# ---------------------------------------------------------------- large coordinates

@pytest.mark.parametrize("scale", [1e3, 1e5])
@pytest.mark.parametrize("expr", [
    "sin(q.x) + cos(q.y)", "fract(q.x) + floor(q.y) * 1e-6", "mod(q.x, 7)", "mod(q.x, q.y)",
    "atan2(q.y, -q.x)", "length(q) * 1e-6", "normalize(q).y", "dot(q, q) * 1e-12", "distance(q, -q) * 1e-6",
    "smoothstep(q.x, q.x + 1, q.y)", "exp(-abs(q.x) * 1e-5)", "log(abs(q.x) + 1)", "pow(abs(q.y), 0.5)",
    "remap(q.x, -q.y, q.y, 0, 1)", "tan(q.x * 1e-9)", "sqrt(abs(q.x - q.y))",
])
def test_math_at_large_coordinates(expr, scale, gl_context):
    """At |p| up to 1e5 (and products up to 1e10) every op stays finite on every backend and the
    two float32 backends agree within crosscheck's tolerance (which grows with the argument where
    GLSL's precision does, e.g. sin's range reduction)."""
    graph = compile_text(f"param big: float = 1\nlet q = (position.xy * 2 - 1) * big + (0.37, -0.61)\n"
                         f"output o: float = {expr}\n", "big.tg").graph
    params = {"big": (scale,)}
    for precision in ("f32", "f64"):
        assert np.isfinite(interp.evaluate(graph, 24, 16, precision=precision, params=params)["o"]).all()
    assert np.isfinite(gl.render(graph, 24, 16, params=params)["o"]).all()
    agree(graph, params=params)


def test_huge_and_tiny_vectors_stay_finite(gl_context):
    """length and normalize of vectors near the float32 range limits (no overflow in |v|² and no
    underflow to zero for tiny ones)."""
    src = ("param m: float = 1\nlet v = (uv * 2 - 1, 0.5) * m\n"
           "output n: vec3 = normalize(v)\noutput l: float = length(v) / m\n")
    graph = compile_text(src, "v.tg").graph
    for m in (1e36, 1e-36):
        params = {"m": (m,)}
        for out in (interp.evaluate(graph, 16, 16, params=params), gl.render(graph, 16, 16, params=params)):
            assert np.isfinite(out["n"]).all() and np.isfinite(out["l"]).all()
            assert np.allclose(np.linalg.norm(out["n"], axis=-1), 1, atol=1e-6)
            assert out["l"].min() >= 0.5 - 1e-6 and out["l"].max() <= math.sqrt(1 + 1 + 0.25) + 1e-6


def test_fract_of_a_tiny_negative_rounds_to_one():
    """GLSL's x − ⌊x⌋ in float32: −1e-9 + 1 rounds to 1 (documented on fract); float64 does not."""
    graph = compile_text("param x: float = 0\noutput o: float = fract(x * (1 + 0 * uv.x))\n", "f.tg").graph
    params = {"x": (-1e-9,)}
    assert interp.evaluate(graph, 1, 1, params=params)["o"][0, 0, 0] == 1.0
    assert interp.evaluate(graph, 1, 1, precision="f64", params=params)["o"][0, 0, 0] == 1 - 1e-9


# ---------------------------------------------------------------- params of every type

PARAM_SRC = """
param f: float = 0.5 in [0, 10]
param i: int = 2
param b: bool = false
param v2: vec2 = (1, 2)
param v3: vec3 = (1, 2, 3)
param v4: vec4 = (1, 2, 3, 4)
param c: color = #ff0000
param c4: rgba = #00ff0080
output scalars: vec3 = (f, i, if b then 1 else 0)
output vectors: vec4 = (v2, v3.z, v4.w)
output colour: color = c
output colour_alpha: rgba = c4
output mixed: float = f * i + v4.x * (if b then -1 else 1)
"""

OVERRIDES = {"f": (7.25,), "i": (-3,), "b": (True,), "v2": (0.5, -1.5), "v3": (4.0, 5.0, -6.0),
             "v4": (-1.0, 0.0, 2.0, 8.0), "c": (0.1, 0.2, 0.3), "c4": (0.4, 0.5, 0.6, 0.25)}


def _expected(p: dict) -> dict:
    return {"scalars": (p["f"][0], p["i"][0], 1.0 if p["b"][0] else 0.0),
            "vectors": (*p["v2"], p["v3"][2], p["v4"][3]),
            "colour": p["c"], "colour_alpha": p["c4"],
            "mixed": (p["f"][0] * p["i"][0] + p["v4"][0] * (-1 if p["b"][0] else 1),)}


@pytest.mark.parametrize("backend", ["f32", "f64", "gl"])
def test_params_of_every_type(backend, request):
    graph = compile_text(PARAM_SRC, "params.tg").graph
    defaults = {name: p.default for name, p in graph.params.items()}
    for params in (None, OVERRIDES, {"b": (True,), "i": (5,)}):
        if backend == "gl":
            request.getfixturevalue("gl_context")
            out = gl.render(graph, 3, 2, params=params)
        else:
            out = interp.evaluate(graph, 3, 2, precision=backend, params=params)
        want = _expected({**defaults, **(params or {})})
        for name, value in want.items():
            got = out[name]
            expected = np.broadcast_to(np.array(value, dtype=got.dtype), got.shape)
            assert np.array_equal(got, expected), (name, params, got[0, 0], value)
