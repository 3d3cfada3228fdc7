"""Forward-mode derivatives (texgraph/passes/derive.py, docs/derivatives.md): every op's rule
against central finite differences of the float64 interpreter, the float32 interpreter and GL
against it, the seeds and their directions, the hard points, demand-driven lowering, and errors."""
from __future__ import annotations

import re
import shutil
import subprocess
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from texgraph import manifest
from texgraph.backends import gl, interp
from texgraph.backends.glsl import generate
from texgraph.crosscheck import EPS, INPUT_ERROR, crosscheck, tolerance
from texgraph.diagnostics import CompileError
from texgraph.diagnostics import render as render_diagnostic
from texgraph.inputs import DERIVATIVES, SEEDS
from texgraph.ir import Graph, Node
from texgraph.ops.registry import PIECEWISE_CONSTANT, all_ops, get
from texgraph.passes import derive
from texgraph.pipeline import PASSES, compile_text

W, H = 24, 20  # not square, so that a mix-up of x and y or of W and H shows
# Offsets (ox, oy) move every point of a case by the same amount in uv, so the finite difference
# of a case's value along u (v) is its derivative per unit of u (v): dx·W (dy·H).
HEAD = """param ox: float = 0
param oy: float = 0
param n: int = 3
let q = uv + vec2(ox, oy)
let p = position + vec3(ox, oy, 0)
"""

# (name, expression, its type).  Points are chosen away from each op's kinks and jumps: no pixel
# centre ((i + ½)/24, (j + ½)/20) lies within the step of one.  Offsets keep noise off its lattice
# planes, where value noise is only C¹, and (different per axis) off the cells' diagonals, where
# Perlin's cube-edge gradients cancel and |noise| has creases through pixel centres.
CASES = [
    ("operators", "q.x * q.y * 3 + q.y / (q.x + 0.3) - q.x - -q.y + q.x * n", "float"),
    ("mix", "mix(q.x, q.y * q.y, q.x * 3)", "float"),
    ("clamp", "clamp(q.x * 3 - 1, 0.2, q.y + 0.5)", "float"),
    ("step, smoothstep", "smoothstep(0.2, 0.8 + q.y * 0.13, q.x) + step(0.4, q.x)", "float"),
    ("fract, floor, ceil", "fract(q.x * 5.3 + q.y * 2.1) + floor(q.x * 5.3) + ceil(q.y * 3.3)", "float"),
    ("mod", "mod(q.x * 7.1, q.y + 0.3) + q.x * 5.7 % 0.9", "float"),
    ("abs, sign", "abs(q.x - 0.51) * q.y + sign(q.y - 0.5)", "float"),
    ("min, max", "min(q.x, q.y) + max(q.x * q.x, q.y * 0.5)", "float"),
    ("pow", "pow(q.x + 0.1, q.y * 3 + 0.5) + pow(q.x - 0.5, 3) + pow(q.y - 0.5, 2.5)", "float"),
    ("sqrt, exp, log", "sqrt(q.x * q.y) + exp(q.x * 3) + log(q.x * q.y + 0.01)", "float"),
    ("sin, cos, tan", "sin(q.x * 20) + cos(q.y * 13) + tan(q.x * 2 - 1)", "float"),
    ("atan2", "atan2(q.y - 0.47, q.x - 0.53) + atan2(q * 2, q.yx - 0.4).y", "float"),
    ("length, distance", "length(q - 0.5) + length(q.x - 0.5) + distance(p, vec3(0.3, 0.6, 0.2))"
                         " + distance(q.y, 0.3)", "float"),
    ("dot, cross", "cross(p + 1, p * p) + dot(q, q.yx * 3)", "vec3"),
    ("normalize", "normalize(vec3(q - 0.5, 0.3))", "vec3"),
    ("remap", "remap(q.x, q.y * 0.2, 0.9, -1, q.y * 3)", "float"),
    ("select, comparisons", "if q.x < 0.5 and not (q.y >= 0.8) or q.x == 0.3 or q.y > 0.9 and q.x <= 0.2"
                            " or q.x != q.x then q.y * q.y else sin(q.x)", "float"),
    ("swizzle, construct, splat", "vec3(q.yx, q.x * q.y).zyx + q.x", "vec3"),
    ("perlin", "perlin(p * 5)", "float"),
    ("value_noise", "value_noise(p * 4 + 0.37)", "float"),
    ("cell_noise", "cell_noise(p * 3) + q.x", "float"),
    ("turbulence", "turbulence(p * 3, octaves: 3)", "float"),
    ("turbulence abs, varying frequency", "turbulence(p * 3, octaves: 3, kind: abs, basis: value,"
                                          " frequency: 1.5 + q.x)", "float"),
    ("fbm, varying lacunarity and gain", "fbm(p * 4, octaves: 3, lacunarity: 2.1 + q.y * 0.1,"
                                         " gain: 0.4 + q.x * 0.2)", "float"),
    ("checker", "checker(p * 4) + q.y", "float"),
    ("gradient", "gradient(p * 3.3, axis: (1, 0.7 + q.x, 0.2))", "float"),
    ("wood", "wood(p * 3, amount: 0.2 + q.y)", "float"),
    ("marble", "marble(p * 2 + vec3(0.37, 0.21, 0.53))", "float"),
    ("ramp", "ramp(q.x, [(0.1, #ff0000), (0.6, color(q.y, 1, 0)), (0.9, #0000ff)])", "color"),
    ("ramp constant", "ramp(q.x, [(0.1, #ff0000), (0.6, color(q.y, 1, 0))], interp: constant)", "color"),
    ("over", "over(rgba(p, q.x), rgba(1 - p, 0.5 + q.y * 0.3))", "rgba"),
    ("blend overlay", "blend(color(p), color(q.y, 0.3, q.x), mode: overlay, opacity: 0.3 + q.x * 0.5)", "color"),
    ("blend screen", "blend(color(p), color(q.y, 0.3, q.x), mode: screen, opacity: 0.7)", "color"),
    ("blend multiply, add, normal", "blend(color(p), color(q.y, 0.3, q.x), mode: multiply)"
                                    " + blend(color(p), color(q.x), mode: add)"
                                    " + blend(color(p), color(q.y), mode: normal, opacity: q.x)", "color"),
]
IDS = [c[0] for c in CASES]


def source(expr: str, t: str) -> str:
    return HEAD + f"let e = {expr}\noutput f: {t} = e\noutput fx: {t} = dx(e)\noutput fy: {t} = dy(e)\n"


@lru_cache(maxsize=None)
def graph_of(expr: str, t: str) -> Graph:
    return compile_text(source(expr, t), "case.tg").graph


def f64(graph: Graph, ox: float = 0.0, oy: float = 0.0) -> dict[str, np.ndarray]:
    return interp.evaluate(graph, W, H, precision="f64", params={"ox": (ox,), "oy": (oy,)})


# ----------------------------------------------------------------------------- every op's rule
# The step: in float64 a central difference's truncation error is h²·f‴/6 ≤ 1e-12·f‴ (these cases'
# frequencies in uv stay under 100, so f‴ ≤ 1e4·|f′|) and its rounding error 2⁻⁵²·|f|/h ≈ 2e-10·|f|;
# both stay under 1e-6 of the derivative's scale, the bound checked, wherever f is smooth within
# ±h of the pixel (see CASES).  Measured, the largest error is 4e-9 of the scale.
STEP = 1e-6
RTOL = 1e-6


@pytest.mark.parametrize("name, expr, t", CASES, ids=IDS)
def test_rule_matches_central_differences(name, expr, t):
    g = graph_of(expr, t)
    base = f64(g)
    fd_u = (f64(g, STEP)["f"] - f64(g, -STEP)["f"]) / (2 * STEP)
    fd_v = (f64(g, 0, STEP)["f"] - f64(g, 0, -STEP)["f"]) / (2 * STEP)
    scale = max(1.0, np.abs(fd_u).max(), np.abs(fd_v).max())
    np.testing.assert_allclose(base["fx"] * W, fd_u, rtol=0, atol=RTOL * scale)
    np.testing.assert_allclose(base["fy"] * H, fd_v, rtol=0, atol=RTOL * scale)


def _float32_constants(graph: Graph) -> Graph:
    """``graph`` with every float constant rounded to float32, as the float32 interpreter has it."""
    def rounded(n: Node) -> Node:
        if n.op != "const" or n.type.base != "f":
            return n
        value = tuple(float(np.float32(x)) for x in n.attr("value"))
        return Node(n.id, n.op, n.args, (("value", value),), n.type, n.span)
    return graph.rebuild([rounded(n) for n in graph.nodes], {n.id: n.id for n in graph.nodes})


@pytest.mark.parametrize("name, expr, t", CASES, ids=IDS)
def test_float32_interpreter_matches_float64(name, expr, t):
    # crosscheck.tolerance bounds how far two float32 evaluations may be apart (each op's
    # rounding, propagated); float64 arithmetic on the same float32 constants is closer to exact
    # than either, so the float32 interpreter is within that bound of it, except where flagged.
    g = graph_of(expr, t)
    bounds = tolerance(g, W, H)
    single = interp.evaluate(g, W, H, precision="f32")
    double = interp.evaluate(_float32_constants(g), W, H, precision="f64")
    for out in ("f", "fx", "fy"):
        ok = (np.abs(single[out] - double[out]) <= bounds.tolerance[out]) | bounds.flagged[out][..., None]
        assert ok.all(), (out, np.abs(single[out] - double[out]).max())


@pytest.mark.parametrize("name, expr, t", CASES, ids=IDS)
def test_gl_matches_interpreter(gl_context, name, expr, t):
    report = crosscheck(graph_of(expr, t), W, H)
    assert report.passed, [o.to_json() for o in report.outputs if not o.passed]


# ----------------------------------------------------------------------------- every public op
# A case generated from each public op's signature, so that an op is checked the moment it is
# declared: every required value argument varies over the image (offsets kept off lattices and
# diagonals, as above), and the result is reduced to a float.
SAMPLE = {
    "float": "(q.x * 2.3 - 0.7)", "T": "(q.x * 2.3 - 0.7)", "N": "(q.x * 2.3 - 0.7)",
    "S": "(q.x * 2.3 - 0.7)", "A": "(q.x * 2.3 - 0.7)", "int": "n", "bool": "(q.x > 0.5)",
    "vec2": "(q * 2.3 - vec2(0.7, 0.4))", "vec3": "(p * 2.3 - vec3(0.7, 0.4, -0.2))",
    "V": "(p * 2.3 - vec3(0.7, 0.4, -0.2))", "P": "(p * 3 + vec3(0.25, 0.61, 0.83))",
    "vec4": "vec4(q, 0.5, q.y)", "color": "color(q.x, q.y, 0.5)", "rgba": "rgba(q.x, q.y, 0.5, q.x)",
    "texture": "tex",
}
TEXTURE = Path(__file__).resolve().parents[1] / "examples" / "textures" / "npot_37x23.png"
# A height map, for the ops that read one (parallax: a colour image there is a diagnostic).
HEIGHT_TEXTURE = f'"{TEXTURE.parent / "height_16bit.tif"}" (data)'
REDUCE = {"float": "{}", "vec2": "dot({}, vec2(1, 2))", "vec3": "dot({}, vec3(1, 2, 3))",
          "vec4": "dot({}, vec4(1, 2, 3, 4))"}


@lru_cache(maxsize=None)
def public_case(name: str) -> tuple[str, str]:
    """The declarations an op ``name`` needs and a float expression applying it to varying arguments."""
    op = all_ops()[name]
    texture = HEIGHT_TEXTURE if op.family == "relief" else f'"{TEXTURE}"'
    head = HEAD + (f"texture tex: 2d = {texture}\n" if any(p.kind == "texture" for p in op.params) else "")
    args = [f"{p.name}: {'[(0, 0.25), (0.5, 1.0), (1, 0.5)]' if p.kind == 'stops' else SAMPLE[p.type]}"
            for p in op.params if not p.has_default]
    call = f"{name}({', '.join(args)})"
    for reduce in REDUCE.values():
        expr = reduce.format(call)
        try:
            compile_text(head + f"output f: float = {expr}\n", "t.tg")
            return head, expr
        except CompileError:
            pass
    raise AssertionError(f"no float reduction of {call}")


@lru_cache(maxsize=None)
def public_graph(name: str) -> Graph:
    head, expr = public_case(name)
    return compile_text(source(expr, "float").replace(HEAD, head, 1), f"{name}.tg").graph


PUBLIC = sorted(n for n, o in all_ops().items() if not o.hidden and n not in derive.LOWERED)
REFUSING = [n for n in PUBLIC if hasattr(all_ops()[n].derivative, "reason")]
DIFFERENTIABLE = [n for n in PUBLIC if n not in REFUSING]


@pytest.mark.parametrize("name", REFUSING or ["perlin"])
def test_an_op_that_refuses_says_why_at_its_call(name, monkeypatch):
    if not REFUSING:  # every public op has a rule now: check the refusal with one made to refuse
        from texgraph.ops.registry import not_differentiable

        monkeypatch.setattr(all_ops()[name], "derivative", not_differentiable("a reason for the test"))
    head, expr = public_case(name)
    with pytest.raises(CompileError) as e:
        compile_text(head + f"output f: float = dx({expr})\n", "r.tg")
    (d,) = e.value.diagnostics
    assert d.message == f"cannot differentiate '{name}': {all_ops()[name].derivative.reason}"
    assert d.span.line == head.count("\n") + 1 and d.notes


# Ops whose rule is a difference across the pixel rather than the limit (docs/derivatives.md,
# 'sample'): their central difference is taken with the rule's own step, half a pixel either side,
# at which it is the rule itself, at every pixel.
PIXEL_DIFFERENCE = {"sample"}
# Ops whose derivative is 0 by definition, whatever the value does: `hold` keeps the footprint of
# what it holds out of every derivative (parallax's shifted uv keeps the original uv's).
ZERO_BY_DEFINITION = {"hold"}
# Composites whose value goes through a `sample` nonlinearly (parallax's march: the secant of two
# lookups; its shadow's: the largest of many, clamped): the chain rule carries sample's difference across the pixel, which no difference of
# the whole reproduces; their derivative is checked finite here and against GL below.
THROUGH_SAMPLE = {"parallax_march", "parallax_shadow_march"}


@pytest.mark.parametrize("name", DIFFERENTIABLE)
def test_every_public_op_matches_central_differences(name):
    # Only pixels where the difference is stable are compared: with steps h and 2h it agrees to
    # the bound at a smooth point and differs by far more within 2h of a kink or jump; and the
    # one-sided differences tell a kink centred on the pixel (as |x| at 0: both central
    # differences are the same mean of the two slopes, which the rule, taking one side, is not).  At least half of the pixels must qualify, so that the check
    # cannot pass by excluding them.
    g = public_graph(name)
    base = f64(g)
    if name in ZERO_BY_DEFINITION:
        assert not base["fx"].any() and not base["fy"].any(), name
        return
    if name in THROUGH_SAMPLE:
        assert np.isfinite(base["fx"]).all() and np.isfinite(base["fy"]).all(), name
        assert base["fx"].any() or base["fy"].any(), name  # it does vary with the pixel
        return
    if name in PIXEL_DIFFERENCE:
        for axis, (ox, oy), size in (("x", (1, 0), W), ("y", (0, 1), H)):
            h = 0.5 / size
            fd = (f64(g, h * ox, h * oy)["f"] - f64(g, -h * ox, -h * oy)["f"]) / (2 * h)
            scale = max(1.0, np.abs(fd).max())
            assert (np.abs(base[f"f{axis}"] * size - fd) <= RTOL * scale).all(), (name, axis)
        return
    for axis, (ox, oy), size in (("x", (1, 0), W), ("y", (0, 1), H)):
        fd = [(f64(g, s * ox, s * oy)["f"] - f64(g, -s * ox, -s * oy)["f"]) / (2 * s) for s in (STEP, 2 * STEP)]
        # forward − backward difference, (f(x+s) − 2f(x) + f(x−s))/s: s·f″ where smooth (halves
        # with the step), the change of slope at a kink (does not)
        bend = [(f64(g, s * ox, s * oy)["f"] - 2 * base["f"] + f64(g, -s * ox, -s * oy)["f"]) / s
                for s in (STEP, 2 * STEP)]
        scale = max(1.0, np.abs(fd[0]).max())
        kink = np.abs(bend[0] - bend[1] / 2) > RTOL * scale + 0.25 * np.abs(bend[0])
        smooth = (np.abs(fd[0] - fd[1]) <= RTOL * scale) & ~kink
        assert smooth.mean() >= 0.5, (name, axis, smooth.mean())
        analytic = base[f"f{axis}"] * size
        assert (np.abs(analytic - fd[0])[smooth] <= RTOL * scale).all(), (name, axis)


@pytest.mark.parametrize("name", DIFFERENTIABLE)
def test_every_public_ops_derivative_agrees_on_gl(gl_context, name):
    report = crosscheck(public_graph(name), W, H)
    assert report.passed, [o.to_json() for o in report.outputs if not o.passed]


def test_every_op_is_exercised():
    used = {n.op for _, expr, t in CASES for n in graph_of(expr, t).nodes}
    used |= {n.op for name in DIFFERENTIABLE for n in public_graph(name).nodes}
    # 'effect' and 'region' (the scene pass's markers, identities) are differentiated in every
    # scene that filters a texture: tests/test_scene.py checks those derivatives against finite
    # differences.
    used |= {"effect", "region"}
    # dx, dy, filterwidth are lowered away (tested below); the ops that refuse are checked for
    # their diagnostic instead, and none of CASES asks for second derivatives of noise.
    # Composites are expanded before the pass runs: their primitives are what it differentiates.
    composites = {name for name, o in all_ops().items() if o.is_composite}
    assert set(all_ops()) - used - set(REFUSING) - composites == set(derive.LOWERED)


# ----------------------------------------------------------------------------- the registry
def test_every_op_has_a_derivative_rule():
    missing = [name for name, o in all_ops().items()
               if o.derivative is None and not o.is_composite and name not in derive.LOWERED]
    assert not missing, f"ops without a derivative rule (add derivative=..., see docs/derivatives.md): {missing}"


def test_piecewise_constant_ops_are_the_ones_meant():
    # Declared zero almost everywhere: sources that do not vary across a pixel, ints and bools,
    # the ops that only jump, and `hold`, whose derivative is 0 by definition.
    zero = {name for name, o in all_ops().items() if o.derivative is PIECEWISE_CONSTANT}
    assert zero == {"const", "param", "to_float", "lt", "le", "gt", "ge", "eq", "ne", "and", "or", "not",
                    "step", "floor", "ceil", "sign", "cell_noise", "checker", "mx_cellnoise2d", "mx_cellnoise3d",
                    } | ZERO_BY_DEFINITION


# ----------------------------------------------------------------------------- seeds, directions
def render(src: str, w: int = W, h: int = H, precision: str = "f64") -> dict[str, np.ndarray]:
    return interp.evaluate(compile_text(src, "s.tg").graph, w, h, precision=precision)


def test_seeds_of_a_bake():
    src = ("output a: vec2 = dx(uv)\noutput b: vec2 = dy(uv)\n"
           "output c: vec3 = dx(position)\noutput d: vec3 = dy(position)\n")
    for precision, dt in (("f32", np.float32), ("f64", np.float64)):
        r = render(src, precision=precision)
        px, py = dt(1) / dt(W), dt(1) / dt(H)
        assert (r["a"] == (px, 0)).all() and (r["b"] == (0, py)).all()
        assert (r["c"] == (px, 0, 0)).all() and (r["d"] == (0, py, 0)).all()
    assert set(SEEDS) == {s for pair in DERIVATIVES.values() if pair for s in pair}


def test_seeds_on_gl_are_the_interpreters(gl_context):
    # GLSL's main computes 1 / tg_resolution: within crosscheck's 3-ulp input bound (a 2.5-ulp
    # division in GLSL; llvmpipe divides exactly).
    src = "output a: vec2 = dx(uv)\noutput b: vec2 = dy(uv)\noutput c: vec3 = dx(position) + dy(position)\n"
    g = compile_text(src, "s.tg").graph
    cpu, gpu = interp.evaluate(g, W, H), gl.render(g, W, H)
    for out in cpu:
        assert (np.abs(gpu[out] - cpu[out]) <= INPUT_ERROR["uv_dx"] * EPS * np.abs(cpu[out])).all(), out


@pytest.mark.parametrize("backend", ["cpu", "gl"])
def test_directions_are_right_and_up(backend, request):
    # For a quadratic the central difference of neighbouring pixels is exact: dx is the change
    # towards the next column, dy towards the row above (rows are stored top first).  In float64
    # that holds to rounding; in float32 (GL) each value is off by a few ulps (3 on uv, one per
    # product), so their half difference by up to 8 ulps of the largest value.
    src = "output a: float = uv.x * uv.x * 3\noutput b: float = uv.y * uv.y * 5\n" \
          "output da: float = dx(uv.x * uv.x * 3)\noutput db: float = dy(uv.y * uv.y * 5)\n"
    if backend == "gl":
        request.getfixturevalue("gl_context")
        r, rounding = gl.render(compile_text(src, "d.tg").graph, W, H), 8 * EPS
    else:
        r, rounding = render(src), 2.0**-48
    a, b = r["a"][..., 0].astype(np.float64), r["b"][..., 0].astype(np.float64)
    np.testing.assert_allclose(r["da"][:, 1:-1, 0], (a[:, 2:] - a[:, :-2]) / 2, rtol=0, atol=rounding * 3)
    np.testing.assert_allclose(r["db"][1:-1, :, 0], (b[:-2, :] - b[2:, :]) / 2, rtol=0, atol=rounding * 5)
    assert (r["db"] > 0).all() and (r["da"] > 0).all()


def test_filterwidth_is_the_sum_of_absolute_derivatives():
    e = "sin(uv.x * 7) * cos(uv.y * 5) + uv.yx * 2"
    r = render(f"output w: vec2 = filterwidth({e})\noutput x: vec2 = dx({e})\noutput y: vec2 = dy({e})\n")
    np.testing.assert_array_equal(r["w"], np.abs(r["x"]) + np.abs(r["y"]))
    const = render("param k: float = 2\noutput w: float = filterwidth(k * 3)\n")
    assert (const["w"] == 0).all()


def test_second_derivatives():
    r = render("output d2: float = dx(dx(sin(uv.x * 9)))\noutput s: float = sin(uv.x * 9)\n"
               "output mixed: float = dy(dx(uv.x * uv.y))\n")
    np.testing.assert_allclose(r["d2"], -81 * r["s"] / W**2, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(r["mixed"], 1 / (W * H), rtol=1e-12)


def test_tiled_equals_untiled():
    g = graph_of("turbulence(p * 3, octaves: 3, kind: abs, basis: value, frequency: 1.5 + q.x)", "float")
    whole = interp.evaluate(g, W, H)
    tiled = interp.evaluate(g, W, H, tile_pixels=37)
    for out in whole:
        np.testing.assert_array_equal(whole[out], tiled[out])


# ----------------------------------------------------------------------------- hard points
# At 32×32 pixel (16, 16) has uv = (16.5/32, 16.5/32) = (C, C) exactly (on GL too), so each
# expression below sits on its hard point there, with a non-zero derivative of its argument.
C = "0.515625"
X, Y = f"(uv.x - {C})", f"(uv.y - {C})"
HARD = {
    "sqrt(0)": f"sqrt({X})",
    "x / 0": f"1 / {X}",
    "normalize(0)": f"normalize(vec2({X}, {Y})).x",
    "atan2(0, 0)": f"atan2({Y}, {X})",
    "pow(0, y < 1)": f"pow({X}, 0.5)",
    "pow(0, y < 0)": f"pow({X}, -1.5)",
    "pow(0, 2)": f"pow({X}, 2)",
    "length(0)": f"length(vec2({X}, {Y}))",
    "length(0) of a scalar": f"length({X})",
    "distance(a, a)": f"distance(uv, vec2({C}))",
    "log(0)": f"log({X})",
    "abs(0)": f"abs({X})",
    "mod(x, 0)": f"mod(uv.x, {Y})",
    "smoothstep with equal edges": f"smoothstep({C}, {C}, uv.x)",
    "remap of an empty range": "remap(uv.x, uv.y, uv.y, 0, 1)",
    "over with no alpha": f"over(rgba(uv, 1, {X}), rgba(uv, 0, {Y})).x",
}


def hard_graph() -> Graph:
    lines = [f"output h{i}: float = dx({e}) + dy({e})\n" for i, e in enumerate(HARD.values())]
    return compile_text("".join(lines), "hard.tg").graph


@pytest.mark.parametrize("backend", ["f32", "f64", "gl"])
def test_hard_points_are_finite_and_defined(backend, request):
    g = hard_graph()
    if backend == "gl":
        request.getfixturevalue("gl_context")
        r = gl.render(g, 32, 32)
    else:
        r = interp.evaluate(g, 32, 32, precision=backend)
    row = 32 - 1 - 16  # pixel (16, 16), counted from the bottom, is row 15 from the top
    for i, name in enumerate(HARD):
        out = r[f"h{i}"]
        assert np.isfinite(out).all(), name
        assert out[row, 16, 0] == 0, (name, out[row, 16, 0])


def test_pow_at_zero_with_y_one_is_the_identity_slope():
    r = render(f"output d: float = dx(pow({X}, 1))\n", 32, 32)
    assert (r["d"] == 1 / 32).all()


# ----------------------------------------------------------------------------- only what is needed
def test_a_graph_without_derivatives_is_left_alone():
    g = compile_text("output a: float = perlin(position * 4) + uv.x", "a.tg").graph
    from texgraph.lang.parse import parse_text
    from texgraph.lang.resolve import resolve

    resolved = resolve(parse_text("output a: float = perlin(position * 4) + uv.x", "a.tg"))
    assert derive.run(resolved) is resolved
    program = generate(g, "glsl330", standalone=True)
    assert "_dx" not in program.code and "_dy" not in program.code and "_gradient" not in program.code


def test_derivatives_are_built_only_where_asked():
    src = ("let p = position * 4\noutput a: float = perlin(p)\noutput b: float = dx(uv.x * 3)\n"
           "output c: float = dx(perlin(p))\n")
    g = compile_text(src, "n.tg", outputs=["a", "b"]).graph
    assert not any("gradient" in n.op for n in g.nodes)
    program = generate(g, "glsl330", standalone=True)
    assert program.outputs == {"a": ["position"], "b": ["uv_dx"]}  # d(uv.x * 3) = uv_dx.x * 3
    assert "tg_in_uv_dx =" in program.code and "tg_in_uv_dy" not in program.code and "tg_in_position_dx" not in program.code
    m = manifest.build(g, program, standalone=True)
    assert [i["name"] for i in m["inputs"]] == ["position", "uv_dx"]
    assert all(i["description"] for i in m["inputs"])
    full = compile_text(src, "n.tg").graph
    assert sum(n.op == "perlin_gradient" for n in full.nodes) == 1  # x and y share one gradient
    assert generate(full).outputs["c"] == ["position", "position_dx"]


def test_constant_arguments_get_no_derivative_nodes():
    g = compile_text("param k: float = 3\noutput d: float = dx(sin(k) * uv.x + cos(k * 2))", "k.tg").graph
    assert {n.op for n in g.nodes} <= {"param", "sin", "input", "swizzle", "mul"}


def test_the_pass_runs_after_expansion_and_before_fold():
    assert [name for name, _ in PASSES][:3] == ["expand", "derive", "fold"]
    stages = compile_text("output d: float = dx(uv.x * 2)", "s.tg", keep_stages=True).stages
    assert [s for s, _ in stages][:4] == ["resolve", "expand", "derive", "fold"]
    assert "dx(" in stages[1][1] and "dx(" not in stages[2][1] and "{name=uv_dx}" in stages[2][1]


@pytest.mark.parametrize("target", ["glsl330", "glsl450", "essl300"])
def test_generated_glsl_validates(target, tmp_path):
    validator = shutil.which("glslangValidator")
    assert validator, "glslangValidator is needed (Debian: glslang-tools)"
    g = compile_text("output a: float = filterwidth(fbm(position * 4, octaves: 2) + value_noise(position * 3))\n"
                     "output b: vec3 = dy(normalize(vec3(uv, 1)))", "v.tg").graph
    shader = tmp_path / "derivatives.frag"
    shader.write_text(generate(g, target, standalone=True).code, encoding="utf-8")
    vulkan = ["-V", "-o", str(tmp_path / "out.spv")] if target == "glsl450" else []
    result = subprocess.run([validator, *vulkan, "-S", "frag", str(shader)], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


# ----------------------------------------------------------------------------- errors
def diagnostics(src: str):
    with pytest.raises(CompileError) as e:
        compile_text(src, "err.tg")
    return e.value.diagnostics


def test_second_derivatives_of_noise_are_refused_where_they_are_asked_for():
    ds = diagnostics("let p = position * 4\nlet n = dx(perlin(p))\noutput a: float = dx(n)\n"
                     "output b: float = dy(dy(value_noise(p))) + uv.x\n")
    assert [(d.span.line, d.span.col) for d in ds] == [(2, 12), (4, 25)]
    assert ds[0].message == ("cannot differentiate this expression: noise has first derivatives only "
                             "(a derivative of a noise's derivative is not available)")
    assert [(s.line, s.col) for _, s in ds[0].notes] == [(3, 19)]
    assert ds[0].notes[0][0] == "the derivative is asked for here, by 'dx'"


def test_an_op_without_a_rule_is_an_error_at_the_op(monkeypatch):
    monkeypatch.setattr(get("sin"), "derivative", None)
    (d,) = diagnostics("let s = 1 + sin(uv.x)\noutput a: float = dx(s)\n")
    assert (d.span.line, d.span.col) == (1, 13)
    assert d.message == "cannot differentiate 'sin': 'sin' has no derivative rule"
    assert d.hint and "docs/derivatives.md" in d.hint


def test_lowered_ops_never_reach_a_backend():
    from texgraph.lang.parse import parse_text
    from texgraph.lang.resolve import resolve

    raw = resolve(parse_text("output a: float = dx(uv.x)", "raw.tg"))
    with pytest.raises(RuntimeError, match="derive pass"):
        interp.evaluate(raw, 2, 2)
    with pytest.raises(RuntimeError, match="derive pass"):
        generate(raw)



# ----------------------------------------------------------------------------- the documentation
DOC = Path(__file__).resolve().parents[1] / "docs" / "derivatives.md"


def test_documented_example_compiles_agrees_and_has_its_signature(gl_context):
    text = DOC.read_text(encoding="utf-8")
    (src,) = re.findall(r"^```tg\n(.*?)^```", text, re.S | re.M)
    g = compile_text(src, "doc.tg").graph
    assert crosscheck(g, 48, 40).passed
    signature = "float tg_out_mask(vec3 tg_in_position, vec3 tg_in_position_dx, vec3 tg_in_position_dy)"
    assert signature in " ".join(text.split())  # the page wraps it
    assert f"// {signature}" in generate(g).code


def test_documented_error_is_what_check_prints(tmp_path, monkeypatch):
    text = DOC.read_text(encoding="utf-8")
    shown = text.split("### Errors", 1)[1].split("```\n", 2)[1].rstrip("\n")
    monkeypatch.chdir(tmp_path)
    Path("e.tg").write_text("let p = position * 4\nlet n = dx(perlin(p))\noutput a: float = dx(n)\n")
    with pytest.raises(CompileError) as e:
        compile_text(Path("e.tg").read_text(), "e.tg")
    assert "\n".join(render_diagnostic(d) for d in e.value.diagnostics).rstrip("\n") == shown
