"""MaterialX interchange (texgraph/mtlx/, docs/materialx.md): the corpus of tests/mtlx_corpus
imported, rendered and cross-checked against MaterialX's own generated GLSL on the same GL
context; round trips import → export → import; the refusals; MaterialX's noise bit for bit."""
from __future__ import annotations

import re
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("MaterialX")

from texgraph.cli import cli  # noqa: E402
from texgraph.diagnostics import CompileError  # noqa: E402
from texgraph.mtlx import check, export, translate  # noqa: E402
from texgraph.pipeline import compile_text  # noqa: E402

CORPUS = Path(__file__).resolve().parent / "mtlx_corpus"
DOCS = sorted(CORPUS.glob("*.mtlx"))
# Documents whose MaterialX render texgraph approximates, with the largest difference measured at
# 64x64 on llvmpipe (docs/materialx.md): images are colour-converted before filtering in texgraph,
# after it in MaterialX, and texgraph filters explicitly where MaterialX uses the GPU's sampler.
APPROXIMATED = {"image": 0.8, "tiledimage": 0.01}
# Bit for bit: MaterialX's noise and the nodes built on it are the same float32 operations.
EXACT = {"noise2d", "noise3d", "noise3d_vector3", "noise2d_vector2", "fractal3d", "fractal3d_vector3",
         "cellnoise2d", "cellnoise3d"}


def test_the_corpus_covers_the_node_list():
    assert len(DOCS) >= 15
    text = "".join(p.read_text() for p in DOCS)
    for node in ("add", "subtract", "multiply", "divide", "modulo", "power", "clamp", "mix", "smoothstep", "remap",
                 "dotproduct", "normalize", "image", "tiledimage", "texcoord", "position", "normal", "place2d",
                 "checkerboard", "ramplr", "ramptb", "noise2d", "noise3d", "fractal3d", "cellnoise2d", "cellnoise3d",
                 "standard_surface", "UsdPreviewSurface"):
        assert f"<{node} " in text, node


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.stem)
def test_import_compiles_and_matches_materialx_glsl(path, gl_context):
    report = check.check_file(str(path), 64, 64, tolerance=APPROXIMATED.get(path.stem, check.TOLERANCE))
    assert report["outputs"]
    for name, r in report["outputs"].items():
        assert r["pass"], (name, r)
        if path.stem in EXACT:
            assert r["pairs"]["materialx-glsl"]["max"] == 0, name
            assert r["pairs"]["materialx-interpreter"]["max"] == 0, name


def _ir(tg: str, name: str) -> str:
    return re.sub(r"  @ .*", "", compile_text(tg, name).graph.dump())


# The documents whose round trip gives the same optimised IR today; the others (swizzles written
# as extract/combine, colour constants, image settings) come back as an equivalent but different
# IR, which is still open (docs/materialx.md).
ROUND_TRIPS = {"arithmetic", "cellnoise2d", "cellnoise3d", "fractal3d", "fractal3d_vector3", "noise2d", "noise3d",
               "noise3d_vector3", "power_abs", "vectors"}


@pytest.mark.parametrize("path", [p for p in DOCS if p.stem in ROUND_TRIPS], ids=lambda p: p.stem)
def test_round_trip_gives_the_same_ir(path, tmp_path):
    first, _ = translate.import_document(path, tmp_path)
    tg = tmp_path / "first.tg"
    tg.write_text(first)
    mtlx = tmp_path / "exported.mtlx"
    mtlx.write_text(export.export_file(tg, tmp_path))
    second, _ = translate.import_document(mtlx, tmp_path)
    assert _ir(first, str(tg)) == _ir(second, str(tmp_path / "second.tg"))


def test_params_keep_defaults_ranges_and_names():
    tg, _ = translate.import_document(CORPUS / "fractal3d.mtlx")
    assert "param lacunarity: float = 2.0 in [1.0, 4.0]" in tg
    assert "mx_fractal3d(p, octaves: 5" in tg


def test_a_constant_octave_bound_to_the_interface_is_a_warning():
    _, warnings = translate.import_document(CORPUS / "fractal3d.mtlx")
    assert any("compile-time constant" in w.message and w.severity == "warning" for w in warnings)


@pytest.mark.parametrize("doc, words, line", [
    ("worleynoise", "'cells' (worleynoise2d, type float)", 5),
    ("udim", "'tiles' (image, type color3)", 4),
])
def test_an_untranslatable_node_is_named_with_its_type_and_line(doc, words, line):
    with pytest.raises(CompileError) as e:
        translate.import_document(CORPUS / "refused" / f"{doc}.mtlx")
    d = e.value.diagnostics[0]
    assert words in d.message
    assert d.span.line == line


def test_export_refuses_an_op_without_a_counterpart(tmp_path):
    src = tmp_path / "p.tg"
    src.write_text("output o: float = perlin(position * 4)\n")
    with pytest.raises(CompileError) as e:
        export.export_file(src)
    assert "cannot export the op 'perlin'" in e.value.diagnostics[0].message
    assert e.value.diagnostics[0].span.line == 1


def test_the_commands_write_files(tmp_path, gl_context):
    out = tmp_path / "n.tg"
    code = cli.main(["import-mtlx", str(CORPUS / "noise3d.mtlx"), "-o", str(out)], standalone_mode=False)
    assert code == 0 and "mx_noise3d" in out.read_text()
    back = tmp_path / "n.mtlx"
    assert cli.main(["export-mtlx", str(out), "-o", str(back)], standalone_mode=False) == 0
    assert "<noise3d" in back.read_text()
    assert cli.main(["mtlx-crosscheck", str(back), "--size", "32x32"], standalone_mode=False) == 0


def test_a_missing_materialx_is_said_clearly(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "MaterialX", None)
    code = cli.main(["import-mtlx", str(CORPUS / "noise3d.mtlx")], standalone_mode=False)
    assert code == 1
    err = capsys.readouterr().err
    assert "'materialx' package, which is not installed" in err and "texgraph[mtlx]" in err


def test_the_scene_option_declares_a_surface():
    tg, _ = translate.import_document(CORPUS / "standard_surface.mtlx", scene=True)
    assert "material M_tiles = surface(" in tg
    compile_text(tg, str(CORPUS / "s.tg"))


def test_mtlx_noise_matches_the_interpreter_in_float64_to_rounding():
    from texgraph.ops import mtlx_noise
    rng = np.random.default_rng(1)
    p = rng.uniform(-50, 50, (4096, 3))
    a = mtlx_noise.perlin3(p.astype(np.float32)).astype(np.float64)
    b = mtlx_noise.perlin3(p.astype(np.float32).astype(np.float64))
    assert np.max(np.abs(a - b)) < mtlx_noise.ROUNDING
