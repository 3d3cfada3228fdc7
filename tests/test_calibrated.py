"""The calibrated cross-check: the precision probe's profile (measured, cached, round-tripped,
rebuilt when corrupt or foreign), the bound it gives (sound on every example, tight enough to catch
a bug the specification bound misses), and bounds at large coordinates."""
from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from conftest import require_gl_context

from texgraph import crosscheck as cc
from texgraph import probe
from texgraph.backends import gl
from texgraph.ops.precision import SPEC
from texgraph.pipeline import compile_file, compile_text

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.tg"))


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A cache directory of the test's own."""
    monkeypatch.setenv("TEXGRAPH_CACHE_DIR", str(tmp_path / "cache"))
    monkeypatch.delenv("TEXGRAPH_NO_CACHE", raising=False)
    return tmp_path / "cache"


@pytest.fixture(scope="module")
def measured(gl_context_module):
    return probe.measure()


@pytest.fixture(scope="module")
def gl_context_module():
    require_gl_context()


@pytest.fixture(scope="module")
def calibrated(measured):
    return measured.precision()


def graph_of(src: str):
    return compile_text(src, "case.tg").graph


# ----------------------------------------------------------------------------- the profile
def test_the_profile_round_trips(measured, tmp_path):
    path = tmp_path / "p.json"
    probe.save(measured, path)
    back = probe.load(path)
    assert back == measured
    assert back.precision() == measured.precision()
    data = json.loads(path.read_text())
    assert data["driver"] == probe.driver() and set(data["measured"]) == set(probe.MEASURED)


def test_the_profile_measures_every_op_the_model_charges(measured):
    m = measured.measured
    assert all(np.isfinite(v) and v >= 0 for v in m.values())
    # far below the specifications' worst case on any renderer worth calibrating to
    assert 0 < m["sin_cos_abs"] <= 2.0**-11 and m["atan_ulp"] <= 4096
    assert measured.flags["texel_fetch_exact"] and measured.flags["floor_fract_exact"]
    assert {"add", "sub", "mul"} <= set(measured.correctly_rounded) or not measured.precision().exact_arith


def test_the_profile_is_cached_and_reused(cache, measured, monkeypatch):
    calls = []
    monkeypatch.setattr(probe, "measure", lambda: calls.append(1) or measured)
    first, path = probe.current()
    assert path is not None and path.is_relative_to(cache / probe.CACHE_SUBDIR) and path.exists()
    again, _ = probe.current()
    assert calls == [1] and again == first
    probe.current(refresh=True)  # --probe
    assert calls == [1, 1]


@pytest.mark.parametrize("damage", ["corrupt", "truncated", "foreign driver", "old version", "negative"])
def test_a_corrupt_or_foreign_profile_is_rebuilt(cache, measured, monkeypatch, damage):
    path = probe.default_path()
    probe.save(measured, path)
    data = json.loads(path.read_text())
    if damage == "corrupt":
        path.write_bytes(b"\x00\xffnot json")
    elif damage == "truncated":
        path.write_text(path.read_text()[:100])
    elif damage == "foreign driver":
        data["driver"]["renderer"] = "Some Other GPU"
        path.write_text(json.dumps(data))
    elif damage == "old version":
        data["version"] = probe.PROFILE_VERSION - 1
        path.write_text(json.dumps(data))
    else:
        data["measured"]["div_ulp"] = -1
        path.write_text(json.dumps(data))
    calls = []
    monkeypatch.setattr(probe, "measure", lambda: calls.append(1) or measured)
    got, at = probe.current()
    assert calls == [1] and got == measured and at == path
    assert probe.load(path) == measured  # replaced by a good one


def test_a_profile_file_that_is_not_one_is_a_diagnostic(tmp_path, gl_context_module):
    f, bad = tmp_path / "h.tg", tmp_path / "bad.json"
    f.write_text("output h: float = sin(position.x * 6)\n")
    bad.write_text("{}")
    r = CliRunner().invoke(cc.crosscheck_command, [str(f), "--size", "8x8", "--profile", str(bad)],
                           catch_exceptions=False)
    assert r.exit_code == 1 and "cannot use the precision profile" in r.stderr


# ----------------------------------------------------------------------------- the bound
def test_the_report_says_which_bound_was_used(cache, tmp_path, gl_context_module, measured, monkeypatch):
    monkeypatch.setattr(probe, "measure", lambda: measured)
    f = tmp_path / "h.tg"
    f.write_text("output h: float = sin(position.x * 6)\n")
    run = CliRunner().invoke
    spec = json.loads(run(cc.crosscheck_command, [str(f), "--size", "8x8", "--json"]).stdout)
    cal = json.loads(run(cc.crosscheck_command, [str(f), "--size", "8x8", "--json", "--calibrated"]).stdout)
    assert spec["bound"]["kind"] == "spec" and cal["bound"]["kind"] == "calibrated"
    assert cal["bound"]["safety"] == probe.SAFETY and cal["bound"]["profile"]
    assert cal["outputs"][0]["tolerance"] < spec["outputs"][0]["tolerance"] / 100
    text = run(cc.crosscheck_command, [str(f), "--size", "8x8", "--calibrated"]).stdout
    assert "bound: calibrated bound" in text
    saved = tmp_path / "mine.json"
    r = run(cc.crosscheck_command, [str(f), "--size", "8x8", "--probe", "--profile", str(saved)])
    assert r.exit_code == 0 and probe.load(saved).driver == probe.driver()


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_no_false_alarm_on_any_example_with_the_calibrated_bound(calibrated, path):
    report = cc.crosscheck(compile_file(path).graph, 32, 32, precision=calibrated)
    assert report.passed, [o.to_json() for o in report.outputs if not o.passed]


def test_a_reassociated_product_exact_as_written_is_still_bounded(calibrated):
    # Mesa computes (u·2π)·24 as u·(2π·24): where the product as written is an exact float32 the
    # other is an ulp away (50 of these 512 pixels), and sin's slope carries that to 8·10⁻⁶.
    graph = graph_of("output o: float = 0.5 + 0.5 * sin(uv.x * tau * 24)\n")
    for precision in (SPEC, calibrated):
        report = cc.crosscheck(graph, 512, 4, precision=precision)
        assert report.passed, report.outputs[0].to_json()
    assert report.outputs[0].max_abs > 1e-6  # the backends do differ there


def _mutated_render(graph, w, h, old: str, new: str):
    saved = gl.generate

    def generate(*args, **kwargs):
        prog = saved(*args, **kwargs)
        assert old in prog.code
        return dataclasses.replace(prog, code=prog.code.replace(old, new))
    gl.generate = generate
    try:
        return cc.CHECKED.render(graph, w, h)
    finally:
        gl.generate = saved


def test_the_calibrated_bound_catches_a_bug_the_spec_bound_misses(calibrated):
    # Perlin's fade coefficient 6 → 6.00006 (relative 1e-5) in the GLSL only: marble's veins
    # move by about 1e-5, far below the spec bound's 2^-11 for sin, well above the calibrated one.
    graph = compile_file(ROOT / "examples" / "marble.tg").graph
    gpu = _mutated_render(graph, 48, 48, "f * (f * 6.0 - 15.0)", "f * (f * 6.00006 - 15.0)")
    spec = cc.crosscheck(graph, 48, 48, gpu=gpu)
    cal = cc.crosscheck(graph, 48, 48, gpu=gpu, precision=calibrated)
    assert spec.passed and not cal.passed
    assert cc.crosscheck(graph, 48, 48, precision=calibrated).passed  # and not without the bug


def test_the_calibrated_bound_is_close_to_what_llvmpipe_does(calibrated):
    graph = compile_file(ROOT / "examples" / "marble.tg").graph
    report = cc.crosscheck(graph, 32, 32, precision=calibrated)
    for o in report.outputs:
        assert o.tolerance <= 100 * max(o.max_abs, 2.0**-24), o.to_json()


# ----------------------------------------------------------------------------- large coordinates
@pytest.mark.parametrize("src", ["perlin(position * 8 + 1000000)", "value_noise(position * 8 + 1000000)",
                                 "turbulence(position * 8 + 1000000, octaves: 4)"])
def test_noise_at_large_coordinates_is_bounded_where_the_lattice_is_exact(calibrated, src):
    graph = graph_of(f"output h: float = {src}")
    spec = cc.crosscheck(graph, 32, 32)
    cal = cc.crosscheck(graph, 32, 32, precision=calibrated)
    assert spec.passed and cal.passed
    o = cal.outputs[0]
    # the spec bound is as wide as the noise (a fused p·8 + 10⁶ may move p by an ulp, 0.06);
    # measured: no fusion, correct rounding, so p, its cell, its fraction and the fade are exact
    assert o.flagged_fraction == 0 and o.tolerance < 1e-5


def test_an_exact_point_needs_no_perturbation_even_with_the_spec_bound():
    # p near 2^20 from params: the same float32 on both sides; perlin splits it exactly
    graph = graph_of("param o: float = 1048576.25\nparam q: float = 524288.5\noutput h: float = perlin((o, q, 3.5))")
    b = cc.tolerance(graph, 8, 8)
    assert b.tolerance["h"].max() < 1e-6 and not b.flagged["h"].any()


def test_spec_is_the_default():
    graph = graph_of("output h: float = sin(position.x * 6)")
    assert np.array_equal(cc.tolerance(graph, 8, 8).tolerance["h"],
                          cc.tolerance(graph, 8, 8, precision=SPEC).tolerance["h"])
