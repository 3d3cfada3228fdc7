"""MaterialX interchange (texgraph/mtlx/, docs/materialx.md): the corpus of tests/mtlx_corpus
imported, rendered and cross-checked against MaterialX's own generated GLSL on the same GL
context; round trips import → export → import; the refusals; MaterialX's noise bit for bit."""
from __future__ import annotations

import json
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
# 64x64 on llvmpipe (docs/materialx.md): texgraph filters explicitly (its analytic footprint's mip
# level, float weights) where MaterialX's render uses the GPU's sampler (llvmpipe's level and
# weight precision); both convert colour after filtering.
APPROXIMATED = {"image_minified": 0.005, "tiledimage": 0.01}
# Bit for bit: MaterialX's noise and the nodes built on it are the same float32 operations.
EXACT = {"noise2d", "noise3d", "noise3d_vector3", "noise2d_vector2", "fractal2d", "fractal3d", "fractal3d_vector3",
         "cellnoise2d", "cellnoise3d"}
# MaterialX's worley noise is the same float32 operations too, but a GL compiler may fuse a multiply
# and an add where numpy rounds twice (llvmpipe does, in the squared distance's dot product and the
# jitter's scale): within 4 ulps of max(1, |value|), measured 2 (docs/materialx.md).
FUSED = {"worleynoise2d": 4 * 2.0**-23, "worleynoise3d": 4 * 2.0**-23}


def test_the_corpus_covers_the_node_list():
    assert len(DOCS) >= 15
    text = "".join(p.read_text() for p in DOCS)
    for node in ("add", "subtract", "multiply", "divide", "modulo", "power", "clamp", "mix", "smoothstep", "remap",
                 "dotproduct", "normalize", "image", "tiledimage", "texcoord", "position", "normal", "place2d",
                 "checkerboard", "ramplr", "ramptb", "noise2d", "noise3d", "fractal2d", "fractal3d", "cellnoise2d",
                 "cellnoise3d", "worleynoise2d", "worleynoise3d",
                 "standard_surface", "UsdPreviewSurface"):
        assert f"<{node} " in text, node


@pytest.mark.parametrize("path", DOCS, ids=lambda p: p.stem)
def test_import_compiles_and_matches_materialx_glsl(path, gl_context):
    bound = APPROXIMATED.get(path.stem, FUSED.get(path.stem, check.TOLERANCE))
    report = check.check_file(str(path), 64, 64, tolerance=bound)
    assert report["outputs"]
    for name, r in report["outputs"].items():
        assert r["pass"], (name, r)
        if path.stem in EXACT:
            assert r["pairs"]["materialx-glsl"]["max"] == 0, name
            assert r["pairs"]["materialx-interpreter"]["max"] == 0, name


def _ir(tg: str, name: str) -> str:
    """The optimised IR of ``tg`` numbered canonically (depth first from the outputs, arguments in
    order), with the params and textures it reads: node ids follow the order of a file's lets, which
    an exported document's reading need not keep, while every op, argument, attribute, type, output,
    param default and range and texture setting must be the same."""
    g = compile_text(tg, name).graph
    number = {nid: k for k, nid in enumerate(g.depth_first(g.outputs.values()))}
    lines = []
    for nid in number:  # (in depth-first order)
        n = g.nodes[nid]
        attrs = " ".join(f"{k}={v}" for k, v in n.attrs)
        lines.append(f"%{number[nid]} = {n.op}({', '.join(f'%{number[a]}' for a in n.args)}) {{{attrs}}} : {n.type}")
    lines += [f"output {k} = %{number[v]}" for k, v in g.outputs.items()]
    lines += [f"param {p} = {g.params[p].type} {g.params[p].default} in {g.params[p].range}" for p in g.used_params()]
    lines += [f"texture {t} = {g.textures[t].ref.path} {g.textures[t].texture.colorspace} {g.textures[t].defaults}"
              for t in g.used_textures()]
    return "\n".join(lines)


# Every corpus document round-trips; one that cannot would be listed here with its reason (and in
# docs/materialx.md).
NO_ROUND_TRIP: dict[str, str] = {}


@pytest.mark.parametrize("path", [p for p in DOCS if p.stem not in NO_ROUND_TRIP], ids=lambda p: p.stem)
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
    ("time", "'clock' (time, type float)", 5),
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


def test_crosscheck_against_materialx_reports_three_evaluators(gl_context, capsys):
    code = cli.main(["crosscheck", "--against", "materialx", str(CORPUS / "noise3d.mtlx"), "--size", "32x32",
                     "--json"], standalone_mode=False)
    assert code == 0
    report = json.loads(capsys.readouterr().out)
    assert report["pass"]
    assert set(report["outputs"]["out"]["pairs"]) == {"materialx-interpreter", "materialx-glsl", "interpreter-glsl"}


def test_crosscheck_against_materialx_says_when_the_extra_is_missing(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "MaterialX", None)
    code = cli.main(["crosscheck", "--against", "materialx", str(CORPUS / "noise3d.mtlx")], standalone_mode=False)
    assert code == 1
    err = capsys.readouterr().err
    assert "'materialx' package, which is not installed" in err and "texgraph[mtlx]" in err


def test_crosscheck_against_materialx_refuses_options_of_texgraphs_own_check(capsys):
    code = cli.main(["crosscheck", "--against", "materialx", "--calibrated", str(CORPUS / "noise3d.mtlx")],
                    standalone_mode=False)
    assert code == 1
    assert "--calibrated cannot be combined with --against materialx" in capsys.readouterr().err


def test_an_image_is_colour_converted_after_filtering_as_materialx_does():
    tg, _ = translate.import_document(CORPUS / "image_minified.mtlx")
    assert '"../../examples/textures/brick_albedo.png" (\n    data,' in tg
    assert "let bricks_encoded: color = sample(bricks_file, tiled).rgb" in tg
    assert "pow(bricks_cm_scale, 2.4)" in tg  # MaterialX's srgb_texture_to_lin_rec709 graph on the sample


def test_a_grey_image_reads_grey_in_every_colour_channel():
    tg, _ = translate.import_document(CORPUS / "image.mtlx")
    assert "sample(albedo_file, tiled).rrr" in tg


def test_export_writes_the_textures_colour_space_and_name(tmp_path):
    src = tmp_path / "t.tg"
    tex = Path(__file__).resolve().parents[1] / "examples" / "textures" / "brick_albedo.png"
    src.write_text(f'texture bricks: 2d = "{tex}" (colorspace: "sRGB - Texture")\n'
                   "output o: color = sample(bricks, uv).rgb\n")
    xml = export.export_file(src, tmp_path)
    assert '<image name="bricks" type="color3">' in xml
    assert 'colorspace="srgb_texture"' in xml


@pytest.mark.parametrize("doc", ["fractal2d", "worleynoise2d", "worleynoise3d"])
def test_the_new_noises_pass_texgraphs_own_crosscheck(doc, gl_context):
    from texgraph.crosscheck import crosscheck
    tg, _ = translate.import_document(CORPUS / f"{doc}.mtlx")
    report = crosscheck(compile_text(tg, str(CORPUS / f"{doc}.tg")).graph, 48, 40)
    assert report.passed, [(o.name, o.max_abs, o.tolerance) for o in report.outputs if not o.passed]


def test_worley_by_hand_with_the_points_at_the_cell_centres():
    # jitter 0 puts every feature point at its cell's centre: at (0.25, 0.5) the nearest is (0.5, 0.5),
    # then (-0.5, 0.5), then (0.5, 1.5) or (0.5, -0.5) at sqrt(0.25² + 1).
    from texgraph.ops import mtlx_noise
    p = np.array([[0.25, 0.5], [3.5, 7.5]], np.float32)
    d = mtlx_noise.worley(p, np.float32(0.0), 3, False)
    assert d[0].tolist() == [0.25, 0.75, np.float32(np.sqrt(np.float32(1.0625)))]
    assert d[1, 0] == 0.0
    solid = mtlx_noise.worley(p, np.float32(0.0), 1, True)
    assert solid.tolist() == mtlx_noise.cell2(p).tolist()  # the nearest point is in the point's own cell


def test_worley_distance_slopes_by_hand():
    # jitter 0: at (0.25, 0.5) moving along +x approaches the nearest point (0.5, 0.5) at unit speed
    # and leaves the second, (-0.5, 0.5), at unit speed.
    from texgraph.ops import mtlx_noise
    p = np.array([[0.25, 0.5]], np.float32)
    dp = np.array([[1.0, 0.0]], np.float32)
    assert mtlx_noise.worley_d(p, dp, np.float32(0.0), 2)[0].tolist() == [-1.0, 1.0]


def test_worley_with_a_varying_jitter_has_no_derivative():
    with pytest.raises(CompileError) as e:
        compile_text("output o: float = dx(mx_worley2d(uv * 4, jitter: uv.x))\n", "w.tg")
    assert "a jitter that varies from pixel to pixel" in e.value.diagnostics[0].message


def test_a_colour_space_whose_graph_needs_a_matrix_is_converted_on_load_with_a_warning():
    text = (CORPUS / "image_minified.mtlx").read_text().replace("srgb_texture", "acescg")
    tg, warnings = translate.import_document(CORPUS / "acescg.mtlx", text=text)
    assert 'colorspace: "ACEScg"' in tg and "_cm_" not in tg
    assert any("converted on load, before filtering" in w.message and w.severity == "warning" for w in warnings)


def test_export_refuses_sample_settings_materialx_cannot_hold_once(tmp_path):
    src = tmp_path / "m.tg"
    tex = Path(__file__).resolve().parents[1] / "examples" / "textures" / "brick_albedo.png"
    src.write_text(f'texture t: 2d = "{tex}"\nlet s = sample(t, uv, mip: none)\n'
                   "output o: color = s.rgb\noutput g: float = s.g\n")
    with pytest.raises(CompileError) as e:
        export.export_file(src, tmp_path)
    (d,) = e.value.diagnostics
    assert "mip: none cannot be written" in d.message
