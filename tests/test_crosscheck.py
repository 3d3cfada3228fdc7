"""The cross-check gate: it passes where the backends agree to rounding, fails where they do not,
and its report, exit codes and heatmap are what the command line promises."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from click.testing import CliRunner
from conftest import require_gl_context

from texgraph import crosscheck as cc
from texgraph.backends import gl, interp
from texgraph.crosscheck import crosscheck, crosscheck_command, tolerance
from texgraph.ops.registry import all_ops, get
from texgraph.pipeline import compile_file, compile_text

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.tg")) + sorted((ROOT / "tests" / "golden_cases").glob("*.tg"))
C = "(position - 0.5)"  # centred coordinates: both signs, cancellation

# One graph per op family, small enough to run at 32x32.
FAMILIES = {
    "operators": f"output h: float = {C}.x * 3.7 + {C}.y / 1.3 - 0.2 * -{C}.x",
    "division near a pole": f"output h: float = {C}.x / ({C}.y + 0.013)",
    "blend ops": f"output h: vec3 = mix({C} * 3, (1.5, -2, 0.3), position.y * 3 - 1) + clamp({C}, -0.2, 0.3)",
    "steps": "output h: float = smoothstep(0.1, 0.7, position.x) + step(0.4, position.y)"
             " + remap(position.x, 0.2, 0.8, -3, 5)",
    "rounding": f"output h: float = floor(position.x * 7.3) + ceil({C}.y * 3) + fract(position.y * 3.1)"
                f" + mod({C}.x * 17.3, 0.7) + abs({C}.x) + sign({C}.y) + min(position.x, 0.3) + max(position.y, 0.6)",
    "geometry": f"output h: vec3 = cross({C} * 5, (1, 2, 3)) + normalize({C} + (0, 0, 0.001)) + dot({C}.xy, (0.3, 7))"
                f" + length({C} * 100) + distance(position.xy, (0.3, 0.7)) + sqrt(position.x * 9)",
    "trigonometry": f"output h: float = sin({C}.x * 6) + cos(position.y * 1000) + tan({C}.x * 3)"
                    f" + atan2({C}.y, {C}.x)",
    "exp, log, pow": f"output h: float = exp({C}.x * 20) + log(position.x * 10) + pow(position.x, position.y * 4)"
                     f" + pow({C}.x * 3, 3)",
    "logic": "output h: float = if position.x < 0.37 and not (position.y > 0.8)"
             " then position.y * 2 else 1 - position.y",
    "noise": "output h: float = perlin(position * 4) + value_noise(position * 5) + cell_noise(position * 7)",
    "octaves": "output h: float = fbm(position * 4, octaves: 4, lacunarity: 1.93)"
               " + turbulence(position * 3 + 1000, octaves: 3, kind: abs)",
    "patterns": "output h: float = wood(position * 4) + marble(position * 4) + checker(position * 8)"
                " + gradient(position * 5.3, axis: (1, 0.7, 0))",
    "layers": "output h: color = over(rgba(position, position.x), rgba(1 - position, 0.5)).rgb"
              " + blend(color(position), color(0.3, 0.6, 0.2), mode: overlay, opacity: 0.7)"
              " + ramp(position.x, [(0.1, #ff0000), (0.5, #00ff00)])",
}


def graph_of(src: str):
    return compile_text(src, "case.tg").graph


@pytest.mark.parametrize("src", FAMILIES.values(), ids=FAMILIES.keys())
def test_each_op_family_passes(gl_context, src):
    report = crosscheck(graph_of(src), 32, 32)
    assert report.passed, report.outputs[0].to_json()


# A deliberate disagreement: one op's numpy implementation made wrong by 1e-2, as a bug would be.
BROKEN = [
    ("sin", f"output h: float = sin({C}.x * 6)"),  # transcendental: tolerance 2^-11 from the spec
    ("mix", "output h: float = mix(position.x, position.y, 0.3)"),  # arithmetic
    ("perlin", "output h: float = perlin(position * 4)"),  # noise
    ("floor", "output h: float = floor(position.x * 7.3)"),  # exact
]


@pytest.mark.parametrize("name, src", BROKEN, ids=[b[0] for b in BROKEN])
def test_the_gate_fails_when_an_implementation_is_off(gl_context, monkeypatch, name, src):
    opdef = get(name)
    right = opdef.numpy
    monkeypatch.setattr(opdef, "numpy", lambda ev, *args, **attrs: right(ev, *args, **attrs) + 1e-2)
    report = crosscheck(graph_of(src), 32, 32)
    out = report.outputs[0]
    assert not report.passed
    assert out.over_fraction == 1.0 and out.max_abs == pytest.approx(1e-2, rel=1e-3)


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_every_example_passes(gl_context, path):
    """Every example passes; in a scene, the check on at least 98% of the pixels is the hard one
    (unflagged): flags must not excuse a scene wholesale."""
    report = crosscheck(compile_file(path).graph, 64, 64)
    assert report.passed, [o.to_json() for o in report.outputs if not o.passed]
    if path.stem.startswith("scene_"):
        assert all(o.flagged_fraction < 0.02 for o in report.outputs), [o.to_json() for o in report.outputs]


def test_the_golden_cases_are_among_the_checked_files():
    names = {p.name for p in EXAMPLES}
    assert {"math_params.tg", "user_fn.tg", "identifiers.tg", "noise.tg"} <= names


def test_params_reach_both_backends(gl_context):
    g = compile_text("param k: float = 2 in [0, 100]\noutput h: float = sin(position.x * k)", "k.tg").graph
    low, high = crosscheck(g, 16, 16), crosscheck(g, 16, 16, {"k": (60.0,)})
    assert low.passed and high.passed
    # The tolerance follows the argument's size: sin's reduction error grows with |x| past pi.
    assert high.outputs[0].tolerance > low.outputs[0].tolerance


# ----------------------------------------------------------------------------- the model itself
def test_arithmetic_tolerance_is_a_few_ulps():
    """The bound is derived, not generous: for plain arithmetic it stays within tens of ulps."""
    g = graph_of(f"output h: float = {C}.x * 3.7 + {C}.y * 1.3 - 0.2")
    b = tolerance(g, 32, 32)
    values = np.abs(interp.evaluate(g, 32, 32)["h"][..., 0])
    assert (b.tolerance["h"][..., 0] <= 40 * cc.EPS * np.maximum(values, 1.0)).all()
    assert not b.flagged["h"].any()


def test_pixels_at_a_jump_are_flagged_and_others_are_not():
    # At 64 pixels, x·128 = 2i + 1 is an integer at every pixel and x·64 = i + ½ never is.
    at_jump = tolerance(graph_of("output h: float = floor(position.x * 128)"), 64, 4)
    between = tolerance(graph_of("output h: float = floor(position.x * 64)"), 64, 4)
    assert at_jump.flagged["h"].all()
    assert (at_jump.tolerance["h"] >= 1).all()  # the bound includes the jump
    assert not between.flagged["h"].any()
    smooth = tolerance(graph_of("output h: float = sin(position.x * 3)"), 64, 4)
    assert not smooth.flagged["h"].any()


def test_a_choice_takes_the_flags_of_the_side_it_picks():
    # floor(x·128) is at a jump at every pixel (above); a select that drops it there, or an 'and'
    # whose other side is surely false, does not inherit its doubt.
    picked = tolerance(graph_of("output h: float = if position.y > 0.5 then floor(position.x * 128) "
                                "else position.x"), 64, 4)
    assert picked.flagged["h"][:2].all() and not picked.flagged["h"][2:].any()  # row 0 is the top
    dropped = tolerance(graph_of("output h: float = if position.y > 2 and floor(position.x * 128) > 3 "
                                 "then 1 else 0"), 64, 4)
    assert not dropped.flagged["h"].any()
    doubtful = tolerance(graph_of("output h: float = if position.y < 2 and floor(position.x * 128) > 3 "
                                  "then 1 else 0"), 64, 4)
    assert doubtful.flagged["h"].all()


def test_a_per_component_choice_between_uniform_vectors_broadcasts_its_flags():
    # select_lt over uniform vec4 operands (params, before folding) has a (4,)-shaped condition:
    # its components, not its pixels (this once failed to broadcast to the pixel count).
    from texgraph.ir import Node
    from texgraph.types import VEC4

    node = Node(4, "select_lt", (0, 1, 2, 3), (), VEC4)
    uniform = np.array([1.0, 2.0, 3.0, 4.0])
    clean = cc._Value(uniform, np.zeros(4), np.zeros((), dtype=bool))
    doubtful = cc._Value(uniform, np.zeros(4), np.ones((), dtype=bool))
    args64 = [uniform, uniform[::-1], uniform, uniform]
    flags = cc._inherited_flags(node, [clean, clean, doubtful, clean], args64, 256)
    assert flags.shape == (256,) and flags.all()  # components 0 and 1 pick the doubtful side
    flags = cc._inherited_flags(node, [clean, clean, clean, clean], args64, 256)
    assert not flags.any()


def test_mod_flags_quotients_that_may_round_to_an_integer():
    # Params reach both backends as the same float32 value, so only mod's own division can differ.
    def flagged(x: float) -> bool:
        g = graph_of(f"param x: float = {x}\nparam y: float = 2\noutput h: float = mod(x, y)")
        return bool(tolerance(g, 2, 2).flagged["h"].all())

    assert flagged(6.0)  # 6/2 = 3 exactly: GLSL's 2.5-ulp division may give 2.9999998
    assert not flagged(7.0)
    assert not flagged(0.0)  # 0/y is 0 in any division
    # -FLT_MIN / 2 is subnormal: GLSL may flush it to -0, whose floor is 0, not -1.
    assert flagged(-1.1754943508222875e-38)
    assert not flagged(-2.350988701644575e-38 * 2)  # a normal quotient, far from an integer


def test_mod_of_the_smallest_normal_passes_the_crosscheck(gl_context):
    # Found by the property test: mod(-FLT_MIN, 2) is 2 on the CPU and may be -FLT_MIN on a GPU
    # that flushes the quotient to zero; the pixels are flagged, so the gate passes.
    g = graph_of("param x: vec4 = (0, 0, 0, -1.1754943508222875e-38)\n"
                 "output o: vec4 = over(top: uv.xxxx, bottom: x % 2)")
    assert crosscheck(g, 8, 8).passed


def test_exact_operations_add_no_error_of_their_own():
    # Scaling by a power of two and floor are exact on both sides: no bound grows from them.
    exact = tolerance(graph_of("param k: float = 2.75\noutput h: float = floor(k * 4) * 0.5"), 2, 2)
    assert (exact.tolerance["h"] == 0).all()
    rounded = tolerance(graph_of("param k: float = 2.75\noutput h: float = k * 0.3"), 2, 2)
    assert (rounded.tolerance["h"] > 0).all()


def test_a_continuous_choice_is_not_flagged_and_a_jump_is():
    # A linear ramp's segments meet at its stops: where t may cross one, the choice does not jump.
    # At 64 pixels, uv.x * 64 + 0.5 is exactly 32 at pixel 31: on the stop.
    ramp = tolerance(graph_of("output h: float = ramp(uv.x * 64 + 0.5, [(0, 0.0), (32, 1.0), (64, 0.25)])"), 64, 2)
    assert not ramp.flagged["h"].any()
    step = tolerance(graph_of("output h: float = ramp(uv.x * 64 + 0.5, [(0, 0.0), (32, 0.0), (32, 1.0)])"), 64, 2)
    assert step.flagged["h"][:, 31].all() and step.flagged["h"].sum() == 2  # the hard edge: a jump


def test_noise_on_lattice_points_is_not_flagged():
    # At 48x48, position * 96 puts every pixel on a lattice point, where Perlin noise is 0: the
    # tile shows no values to measure a jump against, and noise has none.
    g = graph_of("output h: float = perlin(position * 96)")
    assert not tolerance(g, 48, 48).flagged["h"].any()


def test_flags_excuse_only_flagged_pixels():
    ones = np.ones((4, 4, 1))
    flagged = np.zeros((4, 4), dtype=bool)
    flagged[0, 0] = True
    wrong_at_flag = ones.copy()
    wrong_at_flag[0, 0] = 2.0
    # One flagged pixel in 16 over its tolerance: 6% > ALLOWED_FRACTION fails too; at 64x64 it passes.
    assert not cc.compare("h", wrong_at_flag, ones, ones, np.full((4, 4, 1), 0.1), flagged).passed
    big_ones, big_flags = np.ones((64, 64, 1)), np.zeros((64, 64), dtype=bool)
    big_flags[0, 0] = True
    big_wrong = big_ones.copy()
    big_wrong[0, 0] = 2.0
    assert cc.compare("h", big_wrong, big_ones, big_ones, np.full((64, 64, 1), 0.1), big_flags).passed
    big_wrong[5, 5] = 2.0  # the same error at an unflagged pixel is a failure
    assert not cc.compare("h", big_wrong, big_ones, big_ones, np.full((64, 64, 1), 0.1), big_flags).passed


def test_nan_on_one_side_fails_and_equal_infinities_agree():
    tol = np.zeros((1, 2, 1))
    none = np.zeros((1, 2), dtype=bool)
    inf = np.array([[[np.inf], [1.0]]])
    assert cc.compare("h", inf, inf.copy(), inf, tol, none).passed
    nan = np.array([[[np.nan], [1.0]]])
    report = cc.compare("h", nan, inf, inf, np.ones((1, 2, 1)), none)
    assert not report.passed and report.to_json()["max_abs"] is None


def test_every_op_has_an_error_model():
    # On its entry: an accuracy class, and for a transcendental primitive its own rule (error=).
    classes = {"exact", "arith", "transcendental", "noise"}
    for name, opdef in all_ops().items():
        assert opdef.accuracy in classes, name
        if opdef.accuracy == "transcendental" and not opdef.is_composite:
            assert callable(opdef.error), f"{name}: a transcendental primitive needs error=... on its entry"
        if opdef.is_composite and opdef.glsl is None:
            assert opdef.error is None, f"composite {name}: its primitives' rules apply"


# ----------------------------------------------------------------------------- command line
def run(args):
    return CliRunner().invoke(crosscheck_command, args, catch_exceptions=False)


def test_json_is_one_object_of_the_documented_shape(gl_context):
    result = run([str(ROOT / "tests" / "golden_cases" / "math_params.tg"), "--size", "24x16", "--json"])
    assert result.exit_code == 0, result.output
    data = json.loads(result.stdout)
    assert data["pass"] is True and data["backends"] == ["cpu", "gl"]
    assert isinstance(data["renderer"], str) and data["renderer"]
    assert [o["name"] for o in data["outputs"]] == ["albedo", "height", "bent", "flow"]
    for o in data["outputs"]:
        assert {"name", "max_abs", "rmse", "over_fraction", "tolerance"} <= set(o)
        assert all(isinstance(o[k], float) for k in ("max_abs", "rmse", "over_fraction", "tolerance"))
        assert 0 < o["tolerance"] < 1e-2


def test_exit_status_3_on_failure(gl_context, monkeypatch, tmp_path):
    f = tmp_path / "broken.tg"
    f.write_text("output h: float = sin(position.x * 6)\n")
    assert run([str(f), "--size", "16x16"]).exit_code == 0
    right = get("sin").numpy
    monkeypatch.setattr(get("sin"), "numpy", lambda ev, x: right(ev, x) + 1e-2)
    result = run([str(f), "--size", "16x16", "--json"])
    assert result.exit_code == 3
    assert json.loads(result.stdout)["pass"] is False


def test_exit_status_1_on_mistakes(tmp_path):
    f = tmp_path / "bad.tg"
    f.write_text("output h: float = sin(position.x * )\n")
    assert run([str(f)]).exit_code == 1
    ok = tmp_path / "ok.tg"
    ok.write_text("param k: float = 1 in [0, 2]\noutput h: float = k\n")
    assert run([str(ok), "--size", "0x4"]).exit_code == 1
    result = run([str(ok), "--set", "k=5"])
    assert result.exit_code == 1 and "outside the range" in result.stderr
    assert run([str(ok), "--heatmap", str(tmp_path / "diff.bmp")]).exit_code == 1


def test_json_reports_a_file_that_cannot_be_checked(tmp_path):
    f = tmp_path / "bad.tg"
    f.write_text("output h: float = sine(position.x)\n")
    result = run([str(f), "--json"])
    assert result.exit_code == 1 and "bad.tg:1:19: error: unknown op 'sine'" in result.stderr
    data = json.loads(result.stdout)
    assert data["pass"] is False and data["diagnostics"][0]["message"] == "unknown op 'sine'"
    assert data["diagnostics"][0]["line"] == 1 and data["diagnostics"][0]["column"] == 19


def test_progress_names_the_steps_on_stderr_only(gl_context, tmp_path):
    f = tmp_path / "p.tg"
    f.write_text("output h: float = sin(position.x * 6)\n")
    steps = []
    cc.crosscheck(compile_file(f).graph, 8, 8, progress=lambda done, total: steps.append((done, total)))
    assert steps == [(k, cc.STEPS) for k in range(1, cc.STEPS + 1)]
    shown = run([str(f), "--size", "8x8", "--progress"])
    assert shown.exit_code == 0 and "crosscheck p.tg" in shown.stderr and "crosscheck p.tg" not in shown.stdout
    assert "crosscheck p.tg" not in run([str(f), "--size", "8x8", "--no-progress"]).stderr


def test_a_fully_flagged_output_gives_no_worst_ratio():
    # With every pixel flagged there is no steady pixel whose ratio to report: the summary says
    # so instead of "worst 0 of it".
    zeros, tol = np.zeros((4, 4, 1)), np.full((4, 4, 1), 1e-7)
    flagged = cc.compare("h", zeros, zeros + 1e-8, zeros, tol, np.ones((4, 4), dtype=bool))
    steady = cc.compare("g", zeros, zeros, zeros, tol, np.zeros((4, 4), dtype=bool))
    text = cc._text_report(cc.Report([flagged, steady], "test renderer", 4, 4))
    assert "PASS h: " in text and "(every pixel flagged)" in text.splitlines()[1]
    assert "(worst 0 of it)" in text.splitlines()[2]


def test_set_overrides_params(gl_context, tmp_path):
    f = tmp_path / "k.tg"
    f.write_text("param k: float = 1 in [0, 2000]\noutput h: float = sin(position.x * k)\n")
    small = json.loads(run([str(f), "--size", "8x8", "--json"]).stdout)
    large = json.loads(run([str(f), "--size", "8x8", "--json", "--set", "k=1500"]).stdout)
    assert large["outputs"][0]["tolerance"] > small["outputs"][0]["tolerance"]


def test_heatmap_shows_outputs_side_by_side(gl_context, monkeypatch, tmp_path):
    f = tmp_path / "two.tg"
    f.write_text("output a: float = sin(position.x * 6)\noutput b: float = position.y\n")
    right = get("sin").numpy
    monkeypatch.setattr(get("sin"), "numpy", lambda ev, x: right(ev, x) + 1e-2)
    png = tmp_path / "diff.png"
    assert run([str(f), "--size", "12x8", "--heatmap", str(png)]).exit_code == 3
    pixels = oiio.ImageBuf(str(png)).get_pixels(oiio.FLOAT)
    assert pixels.shape == (8, 24, 3)
    assert (pixels[:, :12] == (1.0, 0.0, 0.0)).all()  # output a: every pixel over tolerance
    assert (pixels[:, 12:, 1] < 1.0).all() and (pixels[:, 12:, 0] == pixels[:, 12:, 1]).all()  # b: grey, within


# ----------------------------------------------------------------------------- the GL fixture
def test_gl_fixture_fails_under_ci_and_skips_elsewhere(monkeypatch):
    def unavailable():
        raise gl.GLUnavailable("no context here")

    monkeypatch.setattr(gl, "context", unavailable)
    monkeypatch.setenv("CI", "1")
    with pytest.raises(pytest.fail.Exception, match="no context here"):
        require_gl_context()
    monkeypatch.delenv("CI")
    with pytest.raises(pytest.skip.Exception):
        require_gl_context()


def test_normal_from_map_is_bounded_by_its_glsl_built_ins(gl_context):
    # Found by the property test: the GLSL decodes with sqrt and a division that round more than
    # numpy's (4.5 and 2.5 ulp); an 'arith' bound measured on numpy alone was 0.85 of what GL did.
    g = graph_of("param p: vec4 = (0, 0, 0, 3140.375)\noutput o: vec3 = normal_from_map(rgb: p.wxx)")
    assert crosscheck(g, 8, 8).passed
