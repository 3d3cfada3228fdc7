"""Image texturing in the language: one wrap mode per axis (in `sample` and in texture
declarations), the derivative of `sample`, and the warning for NaN/Inf texels.  Values worked by
hand on small float data textures whose texels are their own indices, on the interpreter (float32,
float64) and on GL; diagnostics with their places; the CLI's warning output and exit status."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from click.testing import CliRunner

from texgraph.backends import gl, interp
from texgraph.cli import cli
from texgraph.crosscheck import crosscheck
from texgraph.diagnostics import CompileError
from texgraph.fmt import format_text
from texgraph.pipeline import compile_text

TEXTURES = Path(__file__).resolve().parents[1] / "examples" / "textures"
W, H = 16, 12  # the bake: not square, so that a mix-up of the axes shows


def index_texture(path: Path, w: int, h: int) -> Path:
    """A float EXR whose texel (i, j) (j counted from the bottom row) is (i, j, i + 10·j)."""
    i, j = np.meshgrid(np.arange(w), np.arange(h))
    px = np.stack([i, j, i + 10 * j], axis=-1).astype(np.float32)[::-1]  # the file's rows run down
    buf = oiio.ImageBuf(oiio.ImageSpec(w, h, 3, oiio.FLOAT))
    buf.set_pixels(oiio.ROI(0, w, 0, h, 0, 1, 0, 3), np.ascontiguousarray(px))
    assert buf.write(str(path)), buf.geterror()
    return path


@pytest.fixture
def grid(tmp_path) -> Path:
    return index_texture(tmp_path / "grid.exr", 4, 2)


def graph_of(src: str, where: Path):
    return compile_text(src, str(where / "t.tg")).graph


def renders(graph):
    return {"f32": interp.evaluate(graph, W, H), "f64": interp.evaluate(graph, W, H, precision="f64"),
            "gl": gl.render(graph, W, H)}


def bake_uv() -> tuple[np.ndarray, np.ndarray]:
    """uv of each pixel of the W×H bake, row 0 at the top (as rendered arrays are)."""
    u = (np.arange(W) + 0.5) / W
    v = (np.arange(H)[::-1] + 0.5) / H
    return np.meshgrid(u, v)


def diagnostic(src: str, where: Path):
    with pytest.raises(CompileError) as e:
        graph_of(src, where)
    (d,) = e.value.diagnostics
    return d


# ------------------------------------------------------------------------------ per-axis wrap

# GL's wrap of a texel index i on an axis of n texels (GL 4.6, table 8.20), -1 for the border.
INDEX_WRAP = {
    "repeat": lambda i, n: i % n,
    "mirror": lambda i, n: (n - 1) - np.where((i % (2 * n)) - n >= 0, (i % (2 * n)) - n, -1 - ((i % (2 * n)) - n)),
    "clamp": lambda i, n: np.clip(i, 0, n - 1),
    "border": lambda i, n: np.where((i >= 0) & (i < n), i, -1),
}


@pytest.mark.parametrize("wu, wv", [("repeat", "clamp"), ("mirror", "border"), ("clamp", "repeat")])
def test_one_wrap_per_axis_picks_each_axis_s_texel(gl_context, grid, wu, wv):
    """Nearest texels of the 4x2 index texture over uv·3 − 1 (every wrap's outside), the u and v
    axes each wrapped by its own mode: texel (i, j) reads back i + 10·j, the border -1."""
    src = (f'texture t: 2d = "{grid}" (data, filter: nearest, mip: none)\n'
           f"output o: float = sample(t, uv * 3.0 - 1.0, wrap: ({wu}, {wv}), border: (-1, -1, -1, 1)).b\n")
    graph = graph_of(src, grid.parent)
    u, v = bake_uv()
    i = INDEX_WRAP[wu](np.floor((u * 3 - 1) * 4).astype(int), 4)
    j = INDEX_WRAP[wv](np.floor((v * 3 - 1) * 2).astype(int), 2)
    want = np.where((i < 0) | (j < 0), -1.0, i + 10.0 * j)
    for backend, images in renders(graph).items():
        assert np.array_equal(images["o"][..., 0], want), backend


def test_a_declaration_s_wrap_per_axis_is_the_default_of_its_samples(grid):
    src = (f'texture t: 2d = "{grid}" (data, filter: nearest, mip: none, wrap: (repeat, clamp))\n'
           "output a: float = sample(t, uv * 3.0 - 1.0).b\n"
           "output b: float = sample(t, uv * 3.0 - 1.0, wrap: (repeat, clamp)).b\n"
           "output c: float = sample(t, uv * 3.0 - 1.0, wrap: clamp).b\n")
    graph = graph_of(src, grid.parent)
    (node,) = {graph.nodes[graph.outputs[o]].args[0] for o in ("a", "b")}  # one node for both
    assert graph.nodes[node].attr("wrap") == ("repeat", "clamp")
    out = interp.evaluate(graph, W, H)
    assert np.array_equal(out["a"], out["b"]) and not np.array_equal(out["a"], out["c"])


def test_equal_modes_per_axis_are_the_single_mode(grid):
    src = (f'texture t: 2d = "{grid}"\noutput a: rgba = sample(t, uv, wrap: (clamp, clamp))\n'
           "output b: rgba = sample(t, uv, wrap: clamp)\n")
    graph = graph_of(src, grid.parent)
    assert graph.outputs["a"] == graph.outputs["b"]
    assert graph.nodes[graph.outputs["a"]].attr("wrap") == "clamp"


def test_per_axis_wrap_cross_checks_with_every_kind_and_filter(gl_context):
    """Bilinear and bicubic, trilinear with anisotropy, on a 2D, a 3D and a 2D array texture."""
    src = (f'texture a: 2d = "{TEXTURES / "npot_37x23.png"}" (wrap: (mirror, clamp))\n'
           f'texture b: 3d = "{TEXTURES / "slices3.exr"}"\n'
           f'texture c: 2darray = "{TEXTURES / "slices3.exr"}"\n'
           "let q = rotate_uv(uv * 3.0 - 1.0, 0.3)\n"
           "output a1: rgba = sample(a, q, aniso: 4)\n"
           "output a2: rgba = sample(a, q, wrap: (border, repeat), filter: bicubic, border: #ff000080)\n"
           "output b1: rgba = sample(b, (q, uv.x * 2.0 - 0.5), wrap: (repeat, clamp, mirror))\n"
           "output c1: rgba = sample(c, (q, 1.0), wrap: (clamp, repeat), filter: sharp)\n")
    graph = compile_text(src, str(TEXTURES.parent / "wraps.tg")).graph
    report = crosscheck(graph, 24, 20)
    assert report.passed, [o.to_json() for o in report.outputs if not o.passed]


@pytest.mark.parametrize("setting, at, message", [
    ("sample(t, uv, wrap: (repeat, clmap))", (2, 47),
     "'wrap' of 'sample' is one of repeat, mirror, clamp, border per axis; got clmap"),
    ("sample(t, uv, wrap: (repeat, clamp, mirror))", (2, 38),
     "'wrap' of 'sample' on a 2d texture takes 2 (u, v); got 3 modes"),
    ("sample(t, uv, wrap: (repeat, 0.5))", (2, 47),
     "'wrap' of 'sample' is one of repeat, mirror, clamp, border per axis; got an expression"),
    ("sample(t, uv, wrap: 2)", (2, 38), "'wrap' of 'sample' is one of repeat, mirror, clamp, border; got an expression"),
])
def test_a_bad_wrap_per_axis_is_reported_where_it_is(grid, setting, at, message):
    d = diagnostic(f'texture t: 2d = "{grid}"\noutput o: rgba = {setting}\n', grid.parent)
    assert ((d.span.line, d.span.col), d.message) == (at, message)
    if "clmap" in message:
        assert d.hint == "did you mean 'clamp'?"


def test_a_bad_wrap_per_axis_in_a_declaration_is_reported_where_it_is(grid):
    head = f'texture t: 2d = "{grid}" ('
    d = diagnostic(head + "wrap: (repeat, mirorr))\noutput o: rgba = sample(t, uv)\n", grid.parent)
    assert (d.span.line, d.span.col) == (1, len(head) + len("wrap: (repeat, ") + 1)
    assert d.message == "'wrap' of a texture is one of repeat, mirror, clamp, border per axis; got mirorr"
    d = diagnostic(head + "wrap: (repeat, clamp, clamp))\noutput o: rgba = sample(t, uv)\n", grid.parent)
    assert (d.span.line, d.span.col) == (1, len(head) + len("wrap: ") + 1)
    assert d.message == "'wrap' of a texture on a 2d texture takes 2 (u, v); got 3 modes"
    d = diagnostic(head + "filter: (nearest, bilinear))\noutput o: rgba = sample(t, uv)\n", grid.parent)
    assert (d.span.line, d.span.col) == (1, len(head) + len("filter: ") + 1)
    assert d.message == "'filter' of a texture is one value, not one per axis"
    ramp = TEXTURES / "ramp_16x1.png"
    d = diagnostic(f'texture r: 1d = "{ramp}" (wrap: (repeat, clamp))\noutput o: rgba = sample(r, uv.x)\n',
                   grid.parent)
    assert d.message == "'wrap' of a texture on a 1d texture takes 1 (u); got 2 modes"


def test_the_formatter_keeps_a_wrap_per_axis():
    src = 'texture t: 2d = "a.png" (data,wrap:( repeat ,clamp ), filter: nearest)\noutput o: rgba = sample(t, uv)\n'
    want = 'texture t: 2d = "a.png" (data, wrap: (repeat, clamp), filter: nearest)\noutput o: rgba = sample(t, uv)\n'
    assert format_text(src, "t.tg") == want
    assert format_text(want, "t.tg") == want


# ------------------------------------------------------------------------------ d/dx sample

@pytest.fixture
def ramp(tmp_path) -> Path:
    return index_texture(tmp_path / "ramp.exr", 8, 4)


def test_the_derivative_of_a_sampled_ramp_is_its_slope(gl_context, ramp):
    """On the 8x4 ramp (red = i, green = j at texel centres) bilinear lookups are linear between
    texel centres: red(u) = 8u − ½, green(v) = 4v − ½.  So the central difference across the pixel
    is the slope times the coordinate's step: at c = 0.5·uv + 0.25, dx(red) = 8·0.5/W, dy(green) =
    4·0.5/H, the cross terms 0; under c = (u²/2 + ¼, v) the step is dx(c.x) = u/W, so dx(red) = 8u/W."""
    src = (f'texture t: 2d = "{ramp}" (data, mip: none, wrap: clamp)\n'
           "let s = sample(t, uv * 0.5 + 0.25)\n"
           "output dx_s: vec2 = dx(s).rg\noutput dy_s: vec2 = dy(s).rg\n"
           "output curved: float = dx(sample(t, (uv.x * uv.x * 0.5 + 0.25, uv.y))).r\n")
    graph = graph_of(src, ramp.parent)
    u, _ = bake_uv()
    want = {"dx_s": (8 * 0.5 / W, 0.0), "dy_s": (0.0, 4 * 0.5 / H)}
    for backend, images in renders(graph).items():
        # Float32: each lookup of values up to 8 rounds within a few ulp of 8 (2^-20 each).
        tol = 1e-12 if backend == "f64" else 8 * 2.0**-20
        for name, (r, g) in want.items():
            assert np.abs(images[name] - np.array([r, g])).max() <= tol, (backend, name)
        assert np.abs(images["curved"][..., 0] - 8 * u / W).max() <= tol, backend
    report = crosscheck(graph, W, H)
    assert report.passed, [o.to_json() for o in report.outputs if not o.passed]


def test_the_derivative_is_the_difference_across_the_pixel(ramp):
    """Where the lookup is not linear (nearest: a step at each texel edge) the rule is still the
    difference of the lookups half a pixel either side, not the limit (which is 0 almost
    everywhere): at 1.5 texels per pixel every pixel whose half-pixel neighbours straddle a texel
    edge sees the step of 1, the others 0."""
    src = (f'texture t: 2d = "{ramp}" (data, filter: nearest, mip: none, wrap: clamp)\n'
           "output o: float = dx(sample(t, (uv.x * 1.5, 0.5))).r\n")
    graph = graph_of(src, ramp.parent)
    u, _ = bake_uv()
    c = u * 1.5
    want = np.clip(np.floor((c + 0.75 / W) * 8), 0, 7) - np.clip(np.floor((c - 0.75 / W) * 8), 0, 7)
    out = interp.evaluate(graph, W, H, precision="f64")["o"][..., 0]
    assert np.array_equal(out, want) and set(np.unique(want)) == {0.0, 1.0}


def test_the_footprint_of_the_differenced_lookups_is_the_sample_s_own(ramp):
    """Both lookups keep the footprint of the sample they differentiate (as hardware keeps one
    level of detail over a pixel quad): the same ddx and ddy nodes, and no second derivative."""
    src = f'texture t: 2d = "{ramp}" (data)\noutput o: rgba = dx(sample(t, uv * uv))\n'
    graph = graph_of(src, ramp.parent)
    samples = [n for n in graph.nodes if n.op == "sample"]
    assert len(samples) == 2
    assert samples[0].args[1:] == samples[1].args[1:]
    assert samples[0].args[0] != samples[1].args[0]


def test_bump_mapping_from_a_height_map_cross_checks(gl_context):
    """A height map's slopes, the use the rule exists for, on both backends, through a layer too."""
    src = (f'texture h: 2d = "{TEXTURES / "height_16bit.tif"}" (data)\n'
           f'texture tiles: 2darray = "{TEXTURES / "atlas_tiles.tif"}"\n'
           f'texture ids: 2d = "{TEXTURES / "atlas_ids.png"}" (data)\n'
           "let height = sample(h, uv * 2.0, filter: bicubic).r\n"
           "output bumped: vec3 = normalize(vec3(-dx(height) * 8.0, -dy(height) * 8.0, 1.0))\n"
           "output edges: float = filterwidth(indexed(tiles, ids, uv, repeat: 8.0).g)\n")
    graph = compile_text(src, str(TEXTURES.parent / "bump.tg")).graph
    report = crosscheck(graph, 32, 32)
    assert report.passed, [o.to_json() for o in report.outputs if not o.passed]
    normal = interp.evaluate(graph, 32, 32)["bumped"]
    assert np.isfinite(normal).all() and np.abs(normal[..., :2]).max() > 0.1  # the bump tilts it


# ------------------------------------------------------------------------------ NaN/Inf warning

NAN_INF = TEXTURES / "nan_inf.exr"  # one NaN texel (3 channels) and one +Inf channel


def nan_inf_source(tmp_path: Path) -> Path:
    path = tmp_path / "w.tg"
    path.write_text(f'// sky\ntexture sky: 2d = "{NAN_INF}"\noutput o: rgba = sample(sky, uv)\n')
    return path


WARNING = (f"warning: texture file '{NAN_INF}' has 4 NaN or infinite channel values; NaN reads as 0 "
           "and ±Inf as ± the largest finite value of the file's pixel type")


def test_nan_and_inf_texels_are_a_warning_at_the_declaration(tmp_path):
    path = nan_inf_source(tmp_path)
    graph = compile_text(path.read_text(), str(path)).graph  # it compiles
    (w,) = graph.warnings
    assert w.severity == "warning" and (w.span.line, w.span.col) == (2, 19)
    assert f"{path}:2:19: {WARNING}" == f"{w.span}: {w.severity}: {w.message}"
    assert np.isfinite(interp.evaluate(graph, 8, 8)["o"]).all()


def test_warnings_reach_stderr_of_check_compile_and_render_with_exit_0(tmp_path):
    path = nan_inf_source(tmp_path)
    for args in (["check", path], ["compile", path], ["render", path, "-o", tmp_path / "o.png", "--size", "8"]):
        r = CliRunner().invoke(cli, [str(a) for a in args])
        assert r.exit_code == 0, (args[0], r.output)
        lines = r.stderr.splitlines()
        assert lines[0] == f"{path}:2:19: {WARNING}", args[0]
        assert lines[2].strip().startswith("^") and lines[3].startswith("  hint: docs/textures.md")
        assert ": error:" not in r.stderr
    assert (tmp_path / "o.png").is_file()
    r = CliRunner().invoke(cli, ["check", "--format", "json", str(path)])
    assert r.exit_code == 0
    assert '"severity": "warning"' in r.stdout and '"line": 2' in r.stdout


def test_a_warning_rides_along_with_errors_and_does_not_fail_alone(tmp_path):
    path = tmp_path / "e.tg"
    path.write_text(f'texture sky: 2d = "{NAN_INF}"\noutput o: rgba = sample(sky, uv) + nope\n')
    r = CliRunner().invoke(cli, ["check", str(path)])
    assert r.exit_code == 1
    assert ": warning: texture file" in r.stderr and ": error: unknown name 'nope'" in r.stderr
