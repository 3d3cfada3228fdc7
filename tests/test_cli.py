"""The command line, driven for real: click's CliRunner for most cases, a subprocess where exit
statuses, the separation of stdout and stderr, or a terminal matter."""
from __future__ import annotations

import json
import os
import pty
import shutil
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from click.testing import CliRunner

from texgraph import cli as cli_module
from texgraph import opsdoc
from texgraph.backends import gl, interp
from texgraph.backends.glsl import TARGETS
from texgraph.cli import cli
from texgraph.io import color
from texgraph.lang.resolve import signature_text
from texgraph.ops.registry import public_ops
from texgraph.pipeline import compile_file

GRAPH = """\
// four outputs, one of each kind of encoding
param scale: float = 4.0 in [0.5, 32]
param tint: color = #4a4540
param off: vec2 = (0.1, 0.2)
param n: int = 2 in [1, 8]
param opaque: bool = false
output height: float = 0.5 + 0.5 * sin(position.x * scale * n)
output albedo: color = mix(tint, #ece8e0, height)
output flow: vec2 = fract(uv * 3 + off)
output over: rgba = rgba(albedo, if opaque then 1.0 else 0.5)
"""
BAD = """\
param scale: float = 4.0
output height: float = sine(position.x * scale)
"""
W, H = 32, 24  # not square, so a transposed image would show
# The GL spec leaves sin's precision to the driver: on llvmpipe the GL values are within 1 ulp
# (6e-8, measured) of the interpreter's float32 here. The bound leaves room for a GPU's less exact
# sin (arguments up to 8); what this test guards against (a flipped row order, a wrong channel,
# a missed encoding) shows as errors of 1e-2 and more. The cross-check tolerances live with
# `texgraph crosscheck`.
GL_TOLERANCE = 1e-5


@pytest.fixture
def graph_file(tmp_path) -> Path:
    p = tmp_path / "mat.tg"
    p.write_text(GRAPH)
    return p


@pytest.fixture
def bad_file(tmp_path) -> Path:
    p = tmp_path / "bad.tg"
    p.write_text(BAD)
    return p


def run(*args):
    """Invoke the CLI in process; stdout and stderr are kept apart."""
    return CliRunner().invoke(cli, [str(a) for a in args])


def run_process(*args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "texgraph", *map(str, args)], capture_output=True, text=True, **kw)


def read(path: Path) -> tuple[np.ndarray, oiio.ImageSpec]:
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), config)
    assert inp is not None, oiio.geterror()
    spec, px = inp.spec(), inp.read_image("float")
    inp.close()
    return px, spec


def expected_8bit(values: np.ndarray, is_color: bool) -> np.ndarray:
    """What a PNG should hold for interpreter values: sRGB-encoded colour (alpha untouched) or raw
    data, clamped and rounded to 8 bits."""
    v = np.array(values, dtype=np.float32)
    if is_color:
        v[..., :3] = color.encode_srgb(v[..., :3])
    if v.shape[-1] == 2:
        v = np.concatenate([v, np.zeros_like(v[..., :1])], axis=-1)
    return np.round(np.clip(v, 0, 1) * 255) / 255


# ------------------------------------------------------------------------------------------ check
def test_check_clean_file(graph_file):
    r = run("check", graph_file)
    assert r.exit_code == 0
    assert r.stdout == "" and r.stderr == "checked 1 file: no errors, 0 warnings\n"


def test_check_and_compile_read_standard_input(tmp_path, monkeypatch):
    (tmp_path / "lib.tg").write_text("fn twice(x: float) -> float {\n    return 2 * x\n}\n")
    monkeypatch.chdir(tmp_path)  # imports from stdin resolve from the working directory
    src = 'import "lib.tg"\noutput o: float = twice(uv.x)\n'
    r = CliRunner().invoke(cli, ["check", "-"], input=src)
    assert r.exit_code == 0 and r.stderr == "checked 1 file: no errors, 0 warnings\n"
    r = CliRunner().invoke(cli, ["compile", "-"], input=src)
    assert r.exit_code == 0 and "tg_out_o" in r.stdout
    r = CliRunner().invoke(cli, ["check", "-"], input="output o: float = sine(1)\n")
    assert r.exit_code == 1 and r.stderr.startswith("<stdin>:1:19: error: unknown op 'sine'")
    assert "checked" not in r.stderr  # the summary is for success


def test_a_library_of_fns_checks_clean_and_renders_nothing_with_a_warning(tmp_path):
    lib = Path(__file__).resolve().parents[1] / "examples" / "lib" / "shapes.tg"
    r = run("check", lib)
    assert r.exit_code == 0 and r.stderr == "checked 1 file: no errors, 0 warnings\n"
    warning = f"{lib}:1:1: warning: nothing to render: the file declares no output"
    for args in (["compile", lib], ["render", lib, "--out-dir", tmp_path, "--size", "8"]):
        r = run(*args)
        assert r.exit_code == 0 and r.stderr.startswith(warning), (args[0], r.stderr)
    assert list(tmp_path.iterdir()) == []
    empty = tmp_path / "empty.tg"
    empty.write_text("// nothing here\n")
    assert run("check", empty).exit_code == 1  # a file that declares nothing at all is still a mistake


def test_check_bad_file_text(bad_file):
    r = run("check", bad_file)
    assert r.exit_code == 1
    assert r.stdout == ""
    lines = r.stderr.splitlines()
    assert lines[0] == f"{bad_file}:2:24: error: unknown op 'sine'"
    assert lines[1] == "    output height: float = sine(position.x * scale)"
    assert lines[2] == "    " + " " * 23 + "^~~~"
    assert lines[3] == "  hint: did you mean 'sin'?"
    assert lines[4:] == []  # no summary line after an error


def test_check_json(graph_file, bad_file):
    r = run("check", graph_file, bad_file, "--format", "json")
    assert r.exit_code == 1
    assert r.stderr == ""
    out = json.loads(r.stdout)
    assert out == {"diagnostics": [{"severity": "error", "message": "unknown op 'sine'", "file": str(bad_file),
                                    "line": 2, "column": 24, "end_line": 2, "end_column": 28,
                                    "hint": "did you mean 'sin'?"}]}
    clean = run("check", graph_file, "--format", "json")
    assert clean.exit_code == 0 and json.loads(clean.stdout) == {"diagnostics": []}


def test_check_reports_every_file(tmp_path, bad_file):
    other = tmp_path / "other.tg"
    other.write_text("output o: float = uv.q\n")
    r = run("check", bad_file, other)
    assert r.exit_code == 1
    assert "bad.tg:2:24: error" in r.stderr and "other.tg:1:22: error: '.q' is not a swizzle" in r.stderr


@pytest.mark.parametrize("content, message", [
    (None, "cannot read '{}': the file does not exist"),
    (b"", "{}:1:1: error: the file declares no output"),
    (b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe", "{}:1:1: error: file is not UTF-8 text"),
    (b"output o: float = 1\x00\n", "{}:1:20: error: file contains a NUL byte; is it a binary file?"),
])
@pytest.mark.parametrize("command", [["check"], ["compile"], ["render", "--out-dir", "OUT", "--size", "8"]])
def test_unusable_files_are_diagnostics(tmp_path, content, message, command):
    path = tmp_path / "in.tg"
    if content is not None:
        path.write_bytes(content)
    args = [a.replace("OUT", str(tmp_path / "out")) for a in command]
    r = run(*args[:1], path, *args[1:])
    assert r.exit_code == 1
    assert r.exception is None or isinstance(r.exception, SystemExit)
    assert message.format(path) in r.stderr
    assert "Traceback" not in r.stdout + r.stderr
    assert not (tmp_path / "out").exists() or list((tmp_path / "out").iterdir()) == []


def test_binary_garbage_through_a_real_process(tmp_path):
    garbage = tmp_path / "noise.tg"
    garbage.write_bytes(bytes(range(256)) * 4)
    for command in (["check"], ["compile"], ["render", "-o", tmp_path / "x.png"]):
        p = run_process(command[0], garbage, *command[1:])
        assert p.returncode == 1, p.stderr
        assert p.stdout == ""
        assert "error:" in p.stderr and "Traceback" not in p.stderr


def test_exit_status_and_streams_through_a_real_process(graph_file, bad_file):
    p = run_process("check", bad_file)
    assert p.returncode == 1
    assert p.stdout == "" and "error: unknown op 'sine'" in p.stderr
    p = run_process("compile", graph_file)
    assert p.returncode == 0 and p.stderr == ""
    assert "tg_out_height(" in p.stdout
    p = run_process("compile", graph_file, "--dump-ir")
    assert p.returncode == 0
    assert "---- IR after prune ----" in p.stderr and "---- IR" not in p.stdout
    script = shutil.which("texgraph", path=str(Path(sys.executable).parent))
    assert script, "the console script 'texgraph' is installed beside the interpreter"
    p = subprocess.run([script, "check", graph_file], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout == "" and p.stderr == "checked 1 file: no errors, 0 warnings\n"


def test_usage_mistakes_are_diagnostics_with_exit_1(graph_file):
    for args in (["render", graph_file, "--bogus"], ["compile", graph_file, "--target", "glsl100"], ["frobnicate"]):
        r = run(*args)
        assert r.exit_code == 1, args
        assert r.stderr.startswith("texgraph: error: ") and "hint: '" in r.stderr
        assert r.stdout == ""


# ---------------------------------------------------------------------------------------- compile
def test_compile_is_deterministic_and_o_matches_stdout(graph_file, tmp_path):
    first = run("compile", graph_file, "--target", "glsl450", "--standalone")
    second = run("compile", graph_file, "--target", "glsl450", "--standalone")
    assert first.exit_code == second.exit_code == 0
    assert first.stdout == second.stdout and first.stdout.startswith("#version 450")
    out = tmp_path / "m.frag"
    r = run("compile", graph_file, "--target", "glsl450", "--standalone", "-o", out)
    assert r.exit_code == 0 and r.stdout == ""
    assert out.read_bytes() == first.stdout_bytes


@pytest.mark.parametrize("target", TARGETS)
def test_compiled_glsl_validates(graph_file, tmp_path, target):
    validator = shutil.which("glslangValidator")
    assert validator, "glslangValidator is needed (Debian: glslang-tools)"
    shader = tmp_path / "m.frag"
    assert run("compile", graph_file, "--target", target, "--standalone", "-o", shader).exit_code == 0
    args = [validator, *(["-V", "-o", str(tmp_path / "m.spv")] if target == "glsl450" else []), "-S", "frag", str(shader)]
    p = subprocess.run(args, capture_output=True, text=True)
    assert p.returncode == 0, p.stdout + p.stderr


def test_compile_only_requested_outputs(graph_file):
    r = run("compile", graph_file, "--output", "flow")
    assert r.exit_code == 0
    assert "tg_out_flow(" in r.stdout
    assert "tg_out_height" not in r.stdout and "tg_p_scale" not in r.stdout and "tg_p_off" in r.stdout
    bad = run("compile", graph_file, "--output", "hieght")
    assert bad.exit_code == 1
    assert "error: no output named 'hieght'" in bad.stderr and "did you mean 'height'?" in bad.stderr


def test_dump_ir_goes_to_stderr_after_each_stage(graph_file):
    plain = run("compile", graph_file)
    r = run("compile", graph_file, "--dump-ir")
    assert r.exit_code == 0
    assert r.stdout == plain.stdout  # the GLSL is untouched
    heads = [line for line in r.stderr.splitlines() if line.startswith("---- IR after")]
    from texgraph.pipeline import PASSES

    assert heads == [f"---- IR after {s} ----" for s in ["resolve"] + [name for name, _ in PASSES]]
    assert [name for name, _ in PASSES] == ["expand", "derive", "fold", "cse", "prune"]
    assert "output height = %" in r.stderr


def test_reflect_writes_the_manifest(graph_file, tmp_path):
    out = tmp_path / "m.json"
    r = run("compile", graph_file, "--target", "glsl450", "--reflect", out, "--output", "albedo")
    assert r.exit_code == 0
    m = json.loads(out.read_text())
    assert m["target"] == "glsl450" and m["source"] == "mat.tg"
    assert [(u["name"], u["glsl_name"], u["offset"]) for u in m["uniforms"]] == [
        ("scale", "tg_p_scale", 0), ("tint", "tg_p_tint", 16), ("n", "tg_p_n", 28)]
    assert [o["function"] for o in m["outputs"]] == ["tg_out_albedo"]
    assert [i["name"] for i in m["inputs"]] == ["position"]
    again = tmp_path / "again.json"
    run("compile", graph_file, "--target", "glsl450", "--reflect", again, "--output", "albedo")
    assert again.read_bytes() == out.read_bytes()


def test_unwritable_output_path_is_a_diagnostic(graph_file, tmp_path):
    blocker = tmp_path / "plain-file"
    blocker.write_text("")
    for args in (["-o", blocker / "x.glsl"], ["--reflect", blocker / "x.json"]):
        r = run("compile", graph_file, *args)
        assert r.exit_code == 1
        assert f"texgraph: error: cannot write '{blocker / 'x'}" in r.stderr
        assert "Traceback" not in r.stderr


# ----------------------------------------------------------------------------------------- render
def _values(path: Path, precision: str = "f32", params=None) -> dict[str, np.ndarray]:
    return interp.evaluate(compile_file(path).graph, W, H, precision=precision, params=params)


def test_render_png_cpu_matches_the_interpreter_through_the_encoding(graph_file, tmp_path):
    r = run("render", graph_file, "-o", tmp_path / "m.png", "--size", f"{W}x{H}")
    assert r.exit_code == 0, r.stderr
    assert r.stdout == ""
    values = _values(graph_file)
    graph = compile_file(graph_file).graph
    for name, v in values.items():
        px, spec = read(tmp_path / f"m_{name}.png")
        assert (spec.width, spec.height) == (W, H)
        np.testing.assert_allclose(px, expected_8bit(v, graph.output_type(name).is_color), atol=1e-7, err_msg=name)
    assert sorted(p.name for p in tmp_path.glob("m_*.png")) == sorted(f"m_{n}.png" for n in values)


def test_render_exr_and_tif_cpu(graph_file, tmp_path):
    assert run("render", graph_file, "-o", tmp_path / "h.exr", "--output", "height", "--size", f"{W}x{H}").exit_code == 0
    px, spec = read(tmp_path / "h.exr")
    assert list(spec.channelnames) == ["Y"]
    np.testing.assert_array_equal(px, _values(graph_file)["height"])
    r = run("render", graph_file, "-o", tmp_path / "a.tif", "--output", "albedo", "--size", f"{W}x{H}", "--bits", "16")
    assert r.exit_code == 0, r.stderr
    px, spec = read(tmp_path / "a.tif")
    assert spec.format == oiio.UINT16
    expected = np.round(np.clip(color.encode_srgb(_values(graph_file)["albedo"]), 0, 1) * 65535) / 65535
    np.testing.assert_allclose(px, expected, atol=1e-7)


def test_render_f64(graph_file, tmp_path):
    r = run("render", graph_file, "-o", tmp_path / "h.exr", "--output", "height", "--size", f"{W}x{H}",
            "--precision", "f64")
    assert r.exit_code == 0, r.stderr
    f64 = _values(graph_file, "f64")["height"]
    np.testing.assert_array_equal(read(tmp_path / "h.exr")[0], f64.astype(np.float32))


def test_render_tiles_give_the_same_image(graph_file, tmp_path):
    run("render", graph_file, "-o", tmp_path / "a.exr", "--output", "flow", "--size", f"{W}x{H}")
    run("render", graph_file, "-o", tmp_path / "b.exr", "--output", "flow", "--size", f"{W}x{H}", "--tile", "5")
    assert read(tmp_path / "a.exr")[0].tolist() == read(tmp_path / "b.exr")[0].tolist()


@pytest.mark.parametrize("ext", ["png", "exr", "tif"])
def test_render_gl(graph_file, tmp_path, ext, gl_context):
    r = run("render", graph_file, "-o", tmp_path / f"m.{ext}", "--size", f"{W}x{H}", "--backend", "gl")
    assert r.exit_code == 0, r.stderr
    graph = compile_file(graph_file).graph
    gl_values = gl.render(graph, W, H)
    cpu_values = _values(graph_file)
    for name in graph.outputs:
        px, _ = read(tmp_path / f"m_{name}.{ext}")
        is_color = graph.output_type(name).is_color
        if ext == "exr":
            np.testing.assert_array_equal(px, gl_values[name])  # what the GL runner computed, exactly
            np.testing.assert_allclose(px, cpu_values[name], atol=GL_TOLERANCE, err_msg=name)
        else:
            np.testing.assert_allclose(px, expected_8bit(gl_values[name], is_color), atol=1e-7, err_msg=name)
            # Float differences within GL_TOLERANCE move a value across a rounding boundary at most.
            np.testing.assert_allclose(px, expected_8bit(cpu_values[name], is_color), atol=1 / 255 + 1e-7)


def test_gl_unavailable_is_exit_2_with_the_install_hint(graph_file, tmp_path, monkeypatch):
    def no_context():
        raise gl.GLUnavailable(f"cannot create a headless OpenGL 3.3 context (test); {gl.INSTALL_HINT}")

    monkeypatch.setattr(gl, "context", no_context)
    r = run("render", graph_file, "-o", tmp_path / "m.png", "--size", "8", "--backend", "gl")
    assert r.exit_code == 2
    assert "texgraph: error: cannot create a headless OpenGL 3.3 context" in r.stderr
    assert "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri" in r.stderr
    assert list(tmp_path.glob("*.png")) == []


def test_set_overrides_params(graph_file, tmp_path):
    out = tmp_path / "a.png"
    r = run("render", graph_file, "-o", out, "--output", "albedo", "--size", f"{W}x{H}",
            "--set", "scale=2", "--set", "tint=#ff0000", "--set", "n=3")
    assert r.exit_code == 0, r.stderr
    params = {"scale": (2.0,), "tint": color.decode_hex("#ff0000"), "n": (3,)}
    expected = expected_8bit(_values(graph_file, params=params)["albedo"], True)
    np.testing.assert_allclose(read(out)[0], expected, atol=1e-7)
    default = expected_8bit(_values(graph_file)["albedo"], True)
    assert not np.allclose(expected, default)  # the overrides changed the image


def test_set_vector_bool_and_hex_alpha(graph_file, tmp_path):
    out = tmp_path / "o.exr"
    r = run("render", graph_file, "-o", out, "--output", "over", "--size", "8", "--set", "opaque=true",
            "--set", "off=(0.5, 0.25)")
    assert r.exit_code == 0, r.stderr
    assert (read(out)[0][..., 3] == 1.0).all()
    flow = tmp_path / "f.exr"
    run("render", graph_file, "-o", flow, "--output", "flow", "--size", "8", "--set", "off=0.5,0.25")
    g = compile_file(graph_file).graph
    np.testing.assert_array_equal(read(flow)[0], interp.evaluate(g, 8, 8, params={"off": (0.5, 0.25)})["flow"])


@pytest.mark.parametrize("setting, lines", [
    ("scael=2", ["texgraph: error: --set scael: no param named 'scael' in {file}", "  hint: did you mean 'scale'?"]),
    ("scale=big", ["texgraph: error: bad value for --set scale: 'big' is not a number",
                   "  hint: a float is written like --set scale=2.5",
                   "  note: {file}:2:7: 'scale' is declared here as float in [0.5, 32]"]),
    ("scale=100", ["texgraph: error: --set scale=100: 100 is outside the range [0.5, 32] of 'scale'",
                   "  note: {file}:2:7: 'scale' is declared here as float in [0.5, 32]"]),
    ("n=2.5", ["texgraph: error: bad value for --set n: '2.5' is not a whole number",
               "  hint: an int is written like --set n=3"]),
    ("n=9", ["texgraph: error: --set n=9: 9 is outside the range [1, 8] of 'n'"]),
    ("off=1,2,3", ["texgraph: error: bad value for --set off: 'off' is vec2, which has 2 components, not 3"]),
    ("tint=#12345", ["texgraph: error: bad value for --set tint: malformed colour '#12345'"]),
    ("tint=#11223344", ["texgraph: error: bad value for --set tint: '#11223344' has alpha, and 'tint' is color"]),
    ("scale=#ffffff", ["texgraph: error: bad value for --set scale: a hex colour is a color or rgba, and 'scale' is float"]),
    ("opaque=1", ["texgraph: error: bad value for --set opaque: a bool is true or false"]),
    ("scale=nan", ["texgraph: error: bad value for --set scale: nan is not a finite float"]),
    ("scale", ["texgraph: error: --set 'scale' is not name=value"]),
    ("scale=", ["texgraph: error: --set scale= has no value"]),
])
def test_bad_set_is_a_diagnostic(graph_file, tmp_path, setting, lines):
    r = run("render", graph_file, "-o", tmp_path / "m.png", "--size", "8", "--set", setting)
    assert r.exit_code == 1
    got = r.stderr.splitlines()
    for line in lines:
        assert line.format(file=graph_file) in got, (line, r.stderr)
    assert list(tmp_path.glob("*.png")) == []


def test_bad_sets_are_reported_together(graph_file, tmp_path):
    r = run("render", graph_file, "-o", tmp_path / "m.png", "--size", "8", "--set", "scale=100", "--set", "n=x")
    assert r.exit_code == 1
    assert r.stderr.count("error:") == 2


@pytest.mark.parametrize("size, message", [
    ("0x10", "--size 0x10 is outside 1..16384 pixels per side"),
    ("-5x5", "--size '-5x5' is not WxH"),
    ("20000x20", "--size 20000x20 is outside 1..16384 pixels per side"),
    ("12x", "--size '12x' is not WxH"),
    ("x12", "--size 'x12' is not WxH"),
    ("big", "--size 'big' is not WxH"),
    ("1.5x2", "--size '1.5x2' is not WxH"),
])
def test_absurd_sizes_are_diagnostics(graph_file, tmp_path, size, message):
    r = run("render", graph_file, "-o", tmp_path / "m.png", f"--size={size}")
    assert r.exit_code == 1
    assert r.stderr.splitlines()[0] == f"texgraph: error: {message}"
    assert list(tmp_path.glob("*.png")) == []


def test_square_size_shorthand(graph_file, tmp_path):
    assert run("render", graph_file, "-o", tmp_path / "h.png", "--output", "height", "--size", "7").exit_code == 0
    assert read(tmp_path / "h.png")[1].width == read(tmp_path / "h.png")[1].height == 7


@pytest.mark.parametrize("args, message", [
    (["--backend", "gl", "--precision", "f64"], "--precision f64 needs --backend cpu"),
    (["--backend", "gl", "--tile", "4"], "--tile applies to --backend cpu"),
    (["--tile", "0"], "--tile 0 is outside 1..16384"),
    (["--bits", "16", "--output", "height", "-o", "{dir}/h.exr"], "--bits applies to PNG and TIFF"),
    (["--half", "-o", "{dir}/h.png"], "--half applies to EXR files"),
    (["-o", "{dir}/h.bmp"], "unsupported image format '.bmp'"),
    (["-o", "{dir}/h.png", "--out-dir", "{dir}"], "give exactly one of -o FILE and --out-dir DIR"),
    ([], "give exactly one of -o FILE and --out-dir DIR"),
    (["-o", "{dir}/h.png", "--ext", "exr"], "--ext is for --out-dir"),
])
def test_render_option_mistakes(graph_file, tmp_path, args, message):
    args = [a.replace("{dir}", str(tmp_path)) for a in args]
    if "-o" not in args and "--out-dir" not in args and args:
        args += ["-o", str(tmp_path / "m.png")]
    r = run("render", graph_file, "--size", "8", *args)
    assert r.exit_code == 1
    assert message in r.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["mat.tg"]


def test_several_files_with_o_is_refused(graph_file, bad_file, tmp_path):
    r = run("render", graph_file, bad_file, "-o", tmp_path / "x.png")
    assert r.exit_code == 1
    assert "-o names one image, but 2 files were given" in r.stderr and "--out-dir" in r.stderr


def test_out_dir_renders_every_output_of_every_file(graph_file, tmp_path):
    second = tmp_path / "stripes.tg"
    second.write_text("param k: float = 8\noutput v: float = fract(uv.x * k)\n")
    out = tmp_path / "out" / "nested"
    r = run("render", graph_file, second, "--out-dir", out, "--size", "16x8", "--set", "k=4", "--set", "scale=2")
    assert r.exit_code == 0, r.stderr
    assert r.stdout == ""
    names = sorted(p.name for p in out.iterdir())
    assert names == sorted([f"mat_{n}.png" for n in ("height", "albedo", "flow", "over")] + ["stripes_v.png"])
    g = compile_file(second).graph
    np.testing.assert_allclose(read(out / "stripes_v.png")[0],
                               expected_8bit(interp.evaluate(g, 16, 8, params={"k": (4.0,)})["v"], False), atol=1e-7)
    exr = run("render", second, "--out-dir", out, "--size", "4", "--ext", "exr")
    assert exr.exit_code == 0 and (out / "stripes_v.exr").exists()


def test_out_dir_set_must_name_a_param_of_some_file(graph_file, tmp_path):
    second = tmp_path / "stripes.tg"
    second.write_text("param k: float = 8\noutput v: float = fract(uv.x * k)\n")
    r = run("render", graph_file, second, "--out-dir", tmp_path / "out", "--size", "4", "--set", "kk=1")
    assert r.exit_code == 1
    assert "no param named 'kk' in any of the files" in r.stderr and "did you mean 'k'?" in r.stderr


def test_out_dir_renders_the_good_files_and_reports_the_bad(graph_file, bad_file, tmp_path):
    out = tmp_path / "out"
    r = run("render", bad_file, graph_file, "--out-dir", out, "--size", "4")
    assert r.exit_code == 1
    assert "bad.tg:2:24: error: unknown op 'sine'" in r.stderr
    assert len(list(out.glob("mat_*.png"))) == 4 and not list(out.glob("bad_*"))


def test_same_stem_twice_is_refused(graph_file, tmp_path):
    other = tmp_path / "sub" / "mat.tg"
    other.parent.mkdir()
    other.write_text(GRAPH)
    r = run("render", graph_file, other, "--out-dir", tmp_path / "out", "--size", "4")
    assert r.exit_code == 1
    assert "would both write" in r.stderr
    assert not (tmp_path / "out").exists()


def test_o_with_one_output_uses_the_name_as_given(graph_file, tmp_path):
    r = run("render", graph_file, "-o", tmp_path / "just.png", "--output", "flow", "--size", "4")
    assert r.exit_code == 0
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["just.png"]


def test_unwritable_image_path_is_a_diagnostic(graph_file, tmp_path):
    blocker = tmp_path / "plain-file"
    blocker.write_text("")
    r = run("render", graph_file, "-o", blocker / "m.png", "--output", "height", "--size", "4")
    assert r.exit_code == 1
    assert f"texgraph: error: cannot write '{blocker / 'm.png'}'" in r.stderr
    r = run("render", graph_file, "--out-dir", blocker / "sub", "--size", "4")
    assert r.exit_code == 1 and f"cannot create '{blocker / 'sub'}'" in r.stderr


def test_progress_is_not_shown_when_stderr_is_not_a_terminal(graph_file, tmp_path):
    r = run("render", graph_file, "-o", tmp_path / "h.png", "--output", "height", "--size", "64", "--tile", "8")
    assert r.exit_code == 0
    assert r.stdout == ""
    assert r.stderr == f"wrote {tmp_path / 'h.png'}\n"


def test_progress_bar_on_a_terminal_stderr_and_stdout_stays_clean(graph_file, tmp_path):
    main_fd, term_fd = pty.openpty()
    chunks: list[bytes] = []

    def drain():
        while True:
            try:
                data = os.read(main_fd, 4096)
            except OSError:  # EIO once the process has exited and closed its end
                return
            if not data:
                return
            chunks.append(data)

    reader = threading.Thread(target=drain)
    reader.start()
    p = subprocess.run([sys.executable, "-m", "texgraph", "render", str(graph_file), "-o", str(tmp_path / "h.png"),
                        "--output", "height", "--size", "64", "--tile", "16"],
                       stdout=subprocess.PIPE, stderr=term_fd, stdin=subprocess.DEVNULL)
    os.close(term_fd)
    reader.join(timeout=30)
    os.close(main_fd)
    terminal = b"".join(chunks).decode(errors="replace")
    assert p.returncode == 0, terminal
    assert p.stdout == b""
    assert "mat.tg" in terminal and "100%" in terminal  # the bar's label and its end
    assert "wrote" in terminal


# -------------------------------------------------------------------------------------------- ops
def test_ops_lists_every_public_op():
    r = run("ops")
    assert r.exit_code == 0 and r.stderr == ""
    for d in public_ops().values():
        assert signature_text(d) in r.stdout


def test_ops_markdown_is_the_generated_reference():
    r = run("ops", "--format", "markdown")
    assert r.exit_code == 0
    assert r.stdout == opsdoc.render_markdown()


def test_ops_one_and_unknown():
    r = run("ops", "smoothstep")
    assert r.exit_code == 0 and r.stdout.startswith("smoothstep(e0: T, e1: T, x: T) -> T")
    r = run("ops", "smoothstp")
    assert r.exit_code == 1
    assert r.stderr.splitlines() == ["texgraph: error: no op named 'smoothstp'", "  hint: did you mean 'smoothstep'?"]


def test_crosscheck_is_registered_exactly_when_its_module_exists():
    has_module = (Path(cli_module.__file__).parent / "crosscheck.py").exists()
    assert ("crosscheck" in cli.commands) == has_module


def test_a_missing_output_says_which_file(graph_file, tmp_path):
    second = tmp_path / "stripes.tg"
    second.write_text("output v: float = fract(uv.x * 8)\n")
    r = run("render", graph_file, second, "--out-dir", tmp_path / "out", "--size", "4", "--output", "v")
    assert r.exit_code == 1
    assert r.stderr.splitlines()[:3] == ["texgraph: error: no output named 'v'", "  hint: outputs: height, albedo, flow, over",
                                         f"  note: while rendering {graph_file}"]
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["stripes_v.png"]


def test_an_internal_error_is_one_line_with_the_version_and_exit_4(graph_file, monkeypatch):
    # The last resort: a bug (here a planted one) is never a traceback; TEXGRAPH_DEBUG=1 shows it.
    from texgraph import cli as cli_module
    from texgraph.commands import shared

    def broken(*args, **kwargs):
        raise RuntimeError("planted \x1b[31m bug\nsecond line")

    monkeypatch.setattr(shared, "compile_file", broken)  # what check and compile compile with
    with pytest.raises(SystemExit) as exit_info:
        cli_module.cli.main(["compile", str(graph_file)], prog_name="texgraph")
    assert exit_info.value.code == 4
    monkeypatch.setenv("TEXGRAPH_DEBUG", "1")
    with pytest.raises(RuntimeError):
        cli_module.cli.main(["compile", str(graph_file)], prog_name="texgraph")


def test_the_internal_error_line_is_escaped_and_names_the_version(graph_file, monkeypatch, capsys):
    import texgraph
    from texgraph import cli as cli_module
    from texgraph.commands import shared

    monkeypatch.setattr(shared, "compile_file", lambda *a, **k: (_ for _ in ()).throw(KeyError("\x1b]0;x\x07")))
    with pytest.raises(SystemExit):
        cli_module.cli.main(["compile", str(graph_file)], prog_name="texgraph")
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "\x1b" not in err and "Traceback" not in err
    assert f"internal error, please report it with the input: texgraph {texgraph.__version__}: KeyError" in err
