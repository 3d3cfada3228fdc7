"""Hostile and careless input (issue 15): files that are not regular files or are too large,
names the system refuses, control characters in what is printed, a poisoned name in a scene,
and the smaller defects of images and the command line.  Each test failed before its fix."""
from __future__ import annotations

import json
import os
import stat
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from click.testing import CliRunner
from hypothesis import given, settings
from hypothesis import strategies as st

from texgraph import manifest
from texgraph.cli import cli
from texgraph.diagnostics import SOURCES, CompileError, Diagnostic, Span, escape, render
from texgraph.io import inputs
from texgraph.lang.parse import parse_file, parse_text
from texgraph.lang.resolve import resolve
from texgraph.lsp.analysis import Document
from texgraph.pipeline import compile_file, compile_text
from texgraph.scene import mesh as meshes
from texgraph.textures import TextureError, load

LONG = "a" * 300  # longer than any file name the system accepts (NAME_MAX is 255)
SCENE = """\
camera c = perspective(eye: (0, 1, 3))
light l = directional(direction: (0, -1, 0))
material m = surface(albedo: #808080)
object a = mesh(file: "{}", material: m)
"""


def run(*args, **kw):
    return CliRunner().invoke(cli, [str(a) for a in args], **kw)


def diagnostics_of(path: Path) -> list[Diagnostic]:
    with pytest.raises(CompileError) as e:
        compile_file(path)
    return e.value.diagnostics


def one(path: Path) -> Diagnostic:
    diags = [d for d in diagnostics_of(path) if d.severity == "error"]
    assert len(diags) == 1, [d.message for d in diags]
    return diags[0]


def no_control(text: str) -> bool:
    """Nothing below U+0020 but '\\n', no DEL and no C1 control in ``text``."""
    return not any((ord(c) < 0x20 and c != "\n") or 0x7f <= ord(c) <= 0x9f for c in text)


@pytest.fixture
def fifo(tmp_path) -> Path:
    p = tmp_path / "pipe.tg"
    os.mkfifo(p)
    return p


# ---------------------------------------------------------------------------------------------
# Input limits: regular files only, within a size limit checked before reading


@pytest.mark.parametrize("target, words", [
    ("/dev/zero", "it is a character device, not a regular file"),
    ("DIR", "it is a directory, not a regular file"),
    ("FIFO", "it is a pipe, not a regular file"),
])
def test_a_source_that_is_not_a_regular_file_is_refused_unread(tmp_path, fifo, target, words):
    path = {"DIR": tmp_path, "FIFO": fifo}.get(target, target)
    r = run("check", path)
    assert r.exit_code == 1
    assert r.exception is None or isinstance(r.exception, SystemExit)
    assert r.stderr.strip() == f"texgraph: error: cannot read '{path}': {words}"


@pytest.mark.parametrize("target, words", [
    ("/dev/zero", "cannot import '/dev/zero': it is a character device, not a regular file"),
    ("/dev/urandom", "cannot import '/dev/urandom': it is a character device, not a regular file"),
    ("/proc/self/mem", "cannot import '/proc/self/mem': cannot read the file (Input/output error)"),
    ("lib", "cannot import 'lib': it is a directory, not a regular file"),
    (LONG + ".tg", f"cannot import '{LONG}.tg': the file name is too long for the system"),
    ("nope.tg", "cannot find imported file 'nope.tg'"),
])
def test_an_import_that_cannot_be_read_is_a_diagnostic_at_the_import(tmp_path, target, words):
    if target == "/proc/self/mem" and not Path(target).exists():
        pytest.skip("no /proc")
    (tmp_path / "lib").mkdir()
    src = tmp_path / "main.tg"
    src.write_text(f'import "{target}"\noutput o: float = 1\n')
    d = one(src)
    assert (d.message, d.span.line, d.span.col) == (words, 1, 8)


def test_the_size_limit_is_checked_before_reading_and_is_settable(tmp_path, monkeypatch):
    big = tmp_path / "big.tg"
    big.write_text("output o: float = 1\n" + "// padding\n" * 20)
    monkeypatch.setenv(inputs.INPUT_LIMIT_VAR, "100")
    with pytest.raises(CompileError) as e:
        parse_file(big)
    d = e.value.diagnostics[0]
    assert d.message == f"cannot read '{big}': the file is {big.stat().st_size} bytes, over the limit of 100 bytes"
    assert d.hint == "set TEXGRAPH_MAX_INPUT_BYTES to a larger number of bytes to read it"
    src = tmp_path / "main.tg"
    src.write_text('import "big.tg"\noutput p: float = 1\n')
    assert one(src).message.startswith("cannot import 'big.tg': the file is")
    # Standard input ('fmt -') has the same limit, counted while reading.
    r = run("fmt", "-", input=b"output o: float = 1\n" * 10)
    assert r.exit_code == 1
    assert "cannot read '<stdin>': standard input is larger than the limit of 100 bytes" in r.stderr
    monkeypatch.setenv(inputs.INPUT_LIMIT_VAR, "1000")
    assert parse_file(big).decls  # under the raised limit it reads
    for bad in ("12ab", "0", "-5", "٣"):
        monkeypatch.setenv(inputs.INPUT_LIMIT_VAR, bad)
        with pytest.raises(CompileError) as e:
            parse_file(big)
        assert f"TEXGRAPH_MAX_INPUT_BYTES={bad!r} is not a positive whole number of bytes" in e.value.diagnostics[0].message


def test_read_file_never_reads_past_the_limit_even_if_fstat_says_less(tmp_path):
    # /proc files say they are 0 bytes long; reading one stops at the limit all the same.
    if not Path("/proc/self/status").exists():
        pytest.skip("no /proc")
    with pytest.raises(inputs.InputError, match="larger than the limit of 10 bytes"):
        inputs.read_file("/proc/self/status", limit=10)
    assert inputs.read_file("/proc/self/status", limit=1 << 20).startswith(b"Name:")


def test_a_source_named_by_a_path_with_a_nul_is_a_diagnostic():
    with pytest.raises(inputs.InputError, match="contains a NUL"):
        inputs.read_file("a\x00b.tg")


def test_a_failed_import_is_read_once(tmp_path, monkeypatch):
    """The error path of an import that does not parse reuses the bytes it read: reading it again
    unguarded was the traceback of '/proc/self/mem'."""
    lib = tmp_path / "lib.tg"
    lib.write_text("fn f(x: float) -> float { return x +  }\n")
    src = tmp_path / "main.tg"
    src.write_text('import "lib.tg"\noutput o: float = f(1)\n')
    reads = []
    real = inputs.read_file
    monkeypatch.setattr("texgraph.lang.resolve.read_file", lambda p, **kw: reads.append(p) or real(p, **kw))
    diags = diagnostics_of(src)
    assert [d.message for d in diags] == ["expected an expression, found '}'"]  # no cascade from f(1)
    assert reads == [lib]


@pytest.mark.parametrize("file, words", [
    ("/dev/urandom", "it is a character device, not a regular file"),
    ("/dev/zero", "it is a character device, not a regular file"),
    ("models", "it is a directory, not a regular file"),
    (LONG + ".obj", "the file name is too long for the system"),
])
def test_a_mesh_that_is_not_a_regular_file_is_refused_unread(tmp_path, file, words):
    (tmp_path / "models").mkdir()
    src = tmp_path / "scene.tg"
    src.write_text(SCENE.format(file))
    d = one(src)
    assert (d.message, d.span.line, d.span.col) == (f"cannot use mesh '{file}': {words}", 4, 23)


def test_a_mesh_over_the_input_limit_is_refused(tmp_path, monkeypatch):
    obj = tmp_path / "tri.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n" + "# padding\n" * 20)
    monkeypatch.setenv(inputs.INPUT_LIMIT_VAR, "64")
    with pytest.raises(meshes.MeshError, match="over the limit of 64 bytes; set TEXGRAPH_MAX_INPUT_BYTES"):
        meshes.load_obj(str(obj))


@pytest.mark.parametrize("file, words", [
    ("/dev/zero", "cannot read texture '/dev/zero': it is a character device, not a regular file"),
    ("DIR", "cannot read texture '{dir}': it is a directory, not a regular file"),
    (LONG + ".png", f"cannot read texture '{LONG}.png': the file name is too long for the system"),
])
def test_a_texture_that_is_not_a_regular_file_is_a_diagnostic(tmp_path, monkeypatch, file, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "DIR").mkdir()
    src = tmp_path / "t.tg"
    src.write_text(f'texture t: 2d = "{file}"\noutput o: float = sample(t, uv).r\n')
    d = one(src)
    assert (d.message, d.span.line) == (words.format(dir="DIR"), 1)


def test_a_texture_over_the_image_limit_is_refused_before_opening(tmp_path, monkeypatch):
    png = tmp_path / "ga.png"
    _write_grey_alpha(png)
    monkeypatch.setenv(inputs.IMAGE_LIMIT_VAR, "10")
    with pytest.raises(TextureError, match="over the limit of 10 bytes") as e:
        load(png)
    assert e.value.hint == "set TEXGRAPH_MAX_IMAGE_BYTES to a larger number of bytes to read it"


# ---------------------------------------------------------------------------------------------
# Escaping what is printed

# Text with everything a terminal could act on: C0 and C1 controls, DEL, ESC sequences, bidi.
HOSTILE = st.lists(st.sampled_from(["\x1b", "\x07", "\x1b]0;x\x07", "\x1b[31m", "\r", "\x00", "\x7f",
                                    "\x85", "\x9b", "\u202e", "\u2028", "\t", "\x0c", "\n", "a", "é",
                                    "\U0001f600"]) | st.characters(), max_size=12).map("".join)


@settings(max_examples=200, deadline=None)
@given(message=HOSTILE, hint=HOSTILE, file=HOSTILE, note=HOSTILE, line_text=HOSTILE)
def test_rendered_diagnostics_never_hold_control_characters(message, hint, file, note, line_text):
    name = "src" + file
    SOURCES.add(name, f"let {line_text} = 1\n")
    span = Span(name, 1, 2, 1, 9)
    text = render(Diagnostic(message, span, hint=hint or None, notes=[(note, span), (note, None)]))
    assert no_control(text), repr(text)
    assert "\u202e" not in text and "\u2028" not in text
    # Its own line breaks (message, quoted line, caret, hint, two notes) and the message's own.
    assert text.count("\n") == 4 + bool(hint) + message.count("\n") + hint.count("\n") + 2 * note.count("\n")


def test_escape_writes_what_does_not_print_as_escapes():
    assert escape("a\x1b[31mb\u202e\x85") == "a\\x1b[31mb\\u202e\\x85"
    assert escape("two\nlines") == "two\\x0alines"
    assert escape("two\nlines", newlines=True) == "two\nlines"
    assert escape("plain é ü 😀") == "plain é ü 😀"


def test_a_path_with_escape_sequences_is_shown_escaped(tmp_path):
    src = tmp_path / "evil\x1b]0;owned\x07\x1b[31m.tg"
    src.write_text("output o: float = nosuch\n")
    r = run("check", src)
    assert r.exit_code == 1
    assert no_control(r.stderr) and "\\x1b]0;owned\\x07\\x1b[31m.tg:1:19: error: unknown name 'nosuch'" in r.stderr


def test_names_from_the_source_are_shown_escaped(tmp_path):
    src = tmp_path / "s.tg"
    src.write_text('import "\x1b[2J\x1b[31mlib.tg"\noutput o: float = 1\n')
    r = run("check", src)
    assert r.exit_code == 1 and no_control(r.stderr)
    # refused where it stands (strings are file names), and the quoted line shown escaped
    assert "s.tg:1:9: error: a string cannot hold the control character '\\x1b'" in r.stderr


def test_a_binary_file_imported_as_source_is_not_echoed(tmp_path):
    (tmp_path / "blob.tg").write_bytes(b"\x1b]0;owned\x07 visible text \xff\xfe\x1b[31m")
    src = tmp_path / "main.tg"
    src.write_text('import "blob.tg"\noutput o: float = 1\n')
    r = run("check", src)
    assert r.exit_code == 1 and no_control(r.stderr)
    assert "blob.tg:1:25: error: file is not UTF-8 text" in r.stderr
    assert "visible text" not in r.stderr and "owned" not in r.stderr


def test_a_very_long_line_is_quoted_around_the_span():
    text = "".join(f"let a{i} = {i} " for i in range(500)) + "output o: float = nosuch\n"
    try:
        resolve(parse_text(text, "long.tg"))
    except CompileError as e:
        shown = render(e.diagnostics[0]).splitlines()
    assert shown[0] == f"long.tg:1:{len(text) - 6}: error: unknown name 'nosuch'"
    assert len(shown[1]) < 200 and shown[1].endswith("float = nosuch") and shown[1].startswith("    …")
    assert shown[2].index("^") == shown[1].index("nosuch") and shown[2].endswith("^~~~~~")


def test_the_manifest_escapes_what_does_not_print_and_reads_back_the_same():
    m = {"file": "a\x1b[31m\u202e\x85\U000e0001b.png", "ok": "é😀"}
    text = manifest.dumps(m)
    assert json.loads(text) == m
    assert text.replace("\n", "").isprintable() and "é😀" in text


# ---------------------------------------------------------------------------------------------
# A name that failed inside a scene's material


POISONED = """\
let a = nosuch
material m = surface(albedo: color(a))
object b = sphere(radius: 1, material: m)
camera c = perspective(eye: (0, 1, 3))
light l = directional(direction: (0, -1, 0))
"""


def test_an_unresolved_name_inside_a_material_gives_its_diagnostic(tmp_path):
    src = tmp_path / "scene.tg"
    src.write_text(POISONED)
    messages = [(d.message, d.span.line, d.span.col) for d in diagnostics_of(src)]
    # only that: the object naming the failed material does not add "unknown material 'm'"
    assert messages == [("unknown name 'nosuch'", 1, 9)]
    r = run("check", src)
    assert r.exit_code == 1 and "Traceback" not in r.stderr and "_Poisoned" not in r.stderr


def test_the_language_server_keeps_working_on_a_poisoned_scene(tmp_path):
    doc = Document(POISONED, str(tmp_path / "scene.tg"))
    assert doc.diagnostics[0].message == "unknown name 'nosuch'"
    h = doc.hover(2, 37)  # the 'a' in color(a)
    assert h is not None and "let a" in h.text


# ---------------------------------------------------------------------------------------------
# Line endings


def test_lone_carriage_returns_end_lines_as_editors_show_them():
    text = "let a = 1\r// a comment\rlet b = nosuch\routput o: float = a + b\r"
    with pytest.raises(CompileError) as e:
        resolve(parse_text(text, "cr.tg"))
    d = e.value.diagnostics[0]
    assert (d.message, d.span.line, d.span.col) == ("unknown name 'nosuch'", 3, 9)
    assert render(d).splitlines()[1] == "    let b = nosuch"


# ---------------------------------------------------------------------------------------------
# Images


def _write_grey_alpha(path: Path) -> None:
    px = np.zeros((2, 2, 2), np.float32)
    px[..., 0], px[..., 1] = 0.5, 0.25
    out = oiio.ImageOutput.create("png")
    spec = oiio.ImageSpec(2, 2, 2, "uint8")
    spec.channelnames = ("Y", "A")
    spec.alpha_channel = 1
    spec.attribute("oiio:UnassociatedAlpha", 1)
    assert out.open(str(path), spec) and out.write_image(px)
    out.close()


def test_a_grey_alpha_png_reads_grey_into_rgb_and_alpha_into_a(tmp_path):
    png = tmp_path / "ga.png"
    _write_grey_alpha(png)
    tex = load(png, colorspace="data")
    assert tex.channels == 4
    np.testing.assert_array_equal(tex.base[0, 0, 0], np.float32([128 / 255] * 3 + [64 / 255]))
    srgb = load(png)  # the grey is decoded as colour; alpha passes through
    r, g, b, a = srgb.base[0, 0, 0]
    assert r == g == b and 0.2 < r < 0.23 and a == np.float32(64 / 255)


def test_a_truncated_png_prints_only_the_located_diagnostic(tmp_path, capfd):
    png = tmp_path / "full.png"
    oiio.ImageBuf(np.random.default_rng(1).random((64, 64, 3)).astype(np.float32)).write(str(png))
    data = png.read_bytes()
    (tmp_path / "cut.png").write_bytes(data[: len(data) // 2])
    src = tmp_path / "t.tg"
    src.write_text('texture t: 2d = "cut.png"\noutput o: rgba = sample(t, uv)\n')
    capfd.readouterr()
    d = one(src)
    assert d.message.startswith(f"cannot read texture '{tmp_path / 'cut.png'}': the file is damaged or truncated")
    captured = capfd.readouterr()
    assert "libpng" not in captured.err and captured.err == ""


# ---------------------------------------------------------------------------------------------
# The command line's numbers


@pytest.fixture
def params_file(tmp_path) -> Path:
    p = tmp_path / "p.tg"
    p.write_text("param c: color = #808080\nparam f: float = 1\nparam i: int = 1\noutput o: color = c * f\n")
    return p


@pytest.mark.parametrize("args, first", [
    (["--set", "c=#zzzzzz"], "texgraph: error: bad value for --set c: malformed colour '#zzzzzz': hex digits are 0-9 and a-f"),
    (["--set", "c=#+f+f+f"], "texgraph: error: bad value for --set c: malformed colour '#+f+f+f': hex digits are 0-9 and a-f"),
    (["--set", "f=８"], "texgraph: error: bad value for --set f: '８' is not a number"),
    (["--set", "f=1_0"], "texgraph: error: bad value for --set f: '1_0' is not a number"),
    (["--set", "i=٣"], "texgraph: error: bad value for --set i: '٣' is not a whole number"),
    (["--set", "i=" + "9" * 5000], "texgraph: error: bad value for --set i: " + "9" * 40 + "... does not fit in 32 bits"),
    (["--size", "٣x٣"], "texgraph: error: --size '٣x٣' is not WxH"),
    (["--size", "８"], "texgraph: error: --size '８' is not WxH"),
    (["--size", "9" * 5000], f"texgraph: error: --size '{'9' * 40}' is outside 1..16384 pixels per side"),
])
def test_command_line_numbers_are_ascii_and_malformed_ones_are_diagnostics(tmp_path, params_file, args, first):
    opts = args if "--size" in args else ["--size", "4", *args]
    r = run("render", params_file, "-o", tmp_path / "o.png", *opts)
    assert r.exit_code == 1
    assert r.exception is None or isinstance(r.exception, SystemExit)
    assert r.stderr.splitlines()[0] == first
    assert not (tmp_path / "o.png").exists()


def test_ascii_numbers_still_work(tmp_path, params_file):
    r = run("render", params_file, "-o", tmp_path / "o.png", "--size", " 4 x 3 ", "--set", "f=+1.5e-1",
            "--set", "c=#FfF", "--set", "i=-2")
    assert r.exit_code == 0, r.stderr
    assert stat.S_ISREG((tmp_path / "o.png").stat().st_mode)


# ---------------------------------------------------------------------------------------------
# Nesting depth and graph size


def test_a_chain_of_fns_past_the_limit_is_one_located_diagnostic(monkeypatch):
    from texgraph.lang import resolve as resolver

    monkeypatch.setattr(resolver, "MAX_CHAIN", 50)
    src = "".join(f"fn f{i}(x: float) -> float {{ return f{i + 1}(x) + 1 }}\n" for i in range(60))
    src += "fn f60(x: float) -> float { return x }\noutput o: float = f0(uv.x)\n"
    with pytest.raises(CompileError) as e:
        resolve(parse_text(src, "fns.tg"))
    [d] = e.value.diagnostics
    assert d.message == "definitions nest more than 50 deep here" and d.span.line == 51


def test_a_chain_of_lets_inside_a_fn_past_the_limit_is_a_diagnostic(monkeypatch):
    from texgraph.lang import resolve as resolver

    monkeypatch.setattr(resolver, "MAX_CHAIN", 20)
    lets = "".join(f"    let a{i} = a{i + 1} + 1\n" for i in range(30))
    src = f"fn f(x: float) -> float {{\n{lets}    let a30 = x\n    return a0\n}}\noutput o: float = f(uv.x)\n"
    with pytest.raises(CompileError) as e:
        resolve(parse_text(src, "lets.tg"))
    assert {d.message for d in e.value.diagnostics} == {"definitions nest more than 20 deep here"}


def test_fns_that_multiply_stop_at_the_graph_size_limit(monkeypatch):
    from texgraph.lang import resolve as resolver

    monkeypatch.setattr(resolver, "NODES_PER_CHAR", 0)
    monkeypatch.setattr(resolver, "MAX_NODES", 5000)
    src = "fn f0(x: float) -> float { return sin(x) }\n"
    src += "".join(f"fn f{i}(x: float) -> float {{ return f{i - 1}(x) + f{i - 1}(x * 2) }}\n" for i in range(1, 40))
    src += "output o: float = f39(uv.x)\n"
    with pytest.raises(CompileError) as e:
        resolve(parse_text(src, "exp.tg"))
    [d] = e.value.diagnostics
    assert d.message == "the graph grows past 5,000 nodes here"
    assert "fns are inlined at every call" in d.hint


def test_the_graph_size_limit_grows_with_the_input(monkeypatch):
    # A long file of plain bindings goes far past MAX_NODES and compiles: the limit is linear in it.
    from texgraph.lang import resolve as resolver

    monkeypatch.setattr(resolver, "MAX_NODES", 500)
    src = "fn f(x: float) -> float { return sin(x) }\n"
    src += "".join(f"let a{i} = f(uv.x * {i}.5) + {i}\n" for i in range(500)) + "output o: float = a0\n"
    graph = resolve(parse_text(src, "big.tg"))
    assert len(graph.nodes) > 4 * resolver.MAX_NODES


@pytest.mark.parametrize("code", [*range(0x20), 0x7f])
@pytest.mark.parametrize("template", ['import "a{c}b.tg"\noutput o: float = uv.x\n',
                                      'texture t: 2d = "a{c}b.png"\noutput o: float = sample(t, uv).r\n',
                                      'camera c = perspective(eye: (0, 0, 3))\nmaterial m = surface()\n'
                                      'object o = mesh("a{c}.obj", material: m)\n'])
def test_a_control_character_in_a_file_name_is_a_located_diagnostic_everywhere(code, template):
    # The class: any control character in a string (strings are file names) is refused where it
    # stands, by check and by the language server, which resolves before it decodes the bytes.
    from texgraph.lsp.analysis import Document

    text = template.format(c=chr(code))
    if code == 0x0A:  # a newline ends the string: the unterminated-string diagnostic
        text = template.format(c="\n")
    doc = Document(text, "/tmp/control.tg")
    assert doc.diagnostics and all(d.span is not None for d in doc.diagnostics)
    with pytest.raises(CompileError):
        compile_text(text, "/tmp/control.tg")
