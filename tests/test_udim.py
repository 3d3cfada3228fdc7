"""UDIM bakes (texgraph/textures/udim.py, render --udim): one image per tile, each the bake over its
tile's uv square; the tiles given as numbers and ranges or found from a mesh's uv range.  UDIM
textures (``texture t: 2d = "t.<UDIM>.png"``): every tile read as a layer, a sample reading tile
floor(uv) at fract(uv), filtered within it, on both backends alike; transparent black in no tile;
bad sets as diagnostics with places; the manifest and the bundle."""
from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from click.testing import CliRunner

from texgraph import manifest, textures
from texgraph.backends import gl, interp
from texgraph.backends.glsl import TARGETS, generate
from texgraph.cli import cli
from texgraph.crosscheck import crosscheck
from texgraph.diagnostics import CompileError
from texgraph.pipeline import compile_file, input_files
from texgraph.textures import udim
from texgraph.textures.sampling import Sampler

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = json.loads((ROOT / manifest.SCHEMA).read_text())


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def read(path: Path) -> np.ndarray:
    inp = oiio.ImageInput.open(str(path))
    px = inp.read_image("float")
    inp.close()
    return px


def test_tile_numbers():
    assert udim.number(0, 0) == 1001 and udim.number(9, 0) == 1010 and udim.number(0, 1) == 1011
    assert udim.offset(1001) == (0, 0) and udim.offset(1012) == (1, 1) and udim.offset(1010) == (9, 0)
    assert udim.parse_tiles("1001-1003, 1011,1002") == [1001, 1002, 1003, 1011]
    assert udim.tile_path("out/m_albedo.png", 1002) == Path("out/m_albedo.1002.png")
    assert udim.tile_path("out/m.<UDIM>.exr", 1013) == Path("out/m.1013.exr")
    for bad in ("100", "1001-", "1003-1001", "2000", "x"):
        with pytest.raises(CompileError):
            udim.parse_tiles(bad)


def test_the_tiles_of_a_mesh(tmp_path):
    # A [0,1] mesh is tile 1001 alone (edges at 1 do not reach 1002); a triangle over (1.2..2.5, 0.1..1.4)
    # reaches 1002, 1003, 1012, 1013.
    assert udim.tiles_of_uvs(np.array([[[0, 0], [1, 0], [1, 1]]], float)) == [1001]
    assert udim.tiles_of_uvs(np.array([[[1.2, 0.1], [2.5, 0.1], [1.2, 1.4]]])) == [1002, 1003, 1012, 1013]
    obj = tmp_path / "m.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.5 0.5\nvt 1.5 0.5\nvt 0.5 1.5\nf 1/1 2/2 3/3\n")
    assert udim.parse_tiles(str(obj)) == [1001, 1002, 1011, 1012]
    (tmp_path / "nouv.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with pytest.raises(CompileError, match="no faces with uvs"):
        udim.parse_tiles(str(tmp_path / "nouv.obj"))


def test_a_udim_bake_writes_each_tile_over_its_uv_square(tmp_path):
    src = tmp_path / "g.tg"
    src.write_text("output h: float = fract(uv.x * 0.25 + uv.y * 0.125)\n")
    r = run("render", src, "--out-dir", tmp_path / "out", "--ext", "exr", "--size", "16x8", "--udim", "1001-1002,1011")
    assert r.exit_code == 0, r.stderr
    names = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert names == ["g_h.1001.exr", "g_h.1002.exr", "g_h.1011.exr"]
    graph = compile_file(str(src)).graph
    for t in (1001, 1002, 1011):
        du, dv = udim.offset(t)
        u = (np.arange(16) + 0.5) / 16 + du
        v = (7 - np.arange(8) + 0.5) / 8 + dv
        want = np.mod(u[None, :] * 0.25 + v[:, None] * 0.125, 1.0)
        np.testing.assert_allclose(read(tmp_path / "out" / f"g_h.{t}.exr")[:, :, 0], want, atol=1e-6)
        strips = dict(interp.evaluate_tiles(graph, 16, 8, uv_offset=(du, dv)).__next__()[4])
        assert strips["h"].shape == (8, 16, 1)


def test_udim_with_a_mesh_and_bad_input(tmp_path):
    src = tmp_path / "g.tg"
    src.write_text("output h: float = uv.x\n")
    obj = tmp_path / "m.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0.1 0.1\nvt 1.9 0.1\nvt 0.1 0.9\nf 1/1 2/2 3/3\n")
    r = run("render", src, "-o", tmp_path / "h.png", "--size", "4", "--udim", obj)
    assert r.exit_code == 0, r.stderr
    assert sorted(p.name for p in tmp_path.glob("*.png")) == ["h.1001.png", "h.1002.png"]
    r = run("render", src, "-o", tmp_path / "x.png", "--size", "4", "--udim", "99")
    assert r.exit_code == 1 and "not a tile or a range" in r.stderr
    r = run("render", src, "-o", tmp_path / "x.png", "--size", "4", "--udim", tmp_path / "missing.obj")
    assert r.exit_code == 1 and "cannot read mesh" in r.stderr and "Traceback" not in r.stderr


# ------------------------------------------------------------------------------ UDIM textures
SET = (1001, 1002, 1011, 1013)  # a gap at 1012: its uv reads transparent black


def write_tile(path: Path, px: np.ndarray, pixel_type: str = "uint8") -> None:
    """``(h, w, c)`` floats, top row first, as an image file."""
    h, w, c = px.shape
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), oiio.ImageSpec(w, h, c, pixel_type)), out.geterror()
    assert out.write_image(np.ascontiguousarray(px, dtype=np.float32))
    out.close()


def tile_texels(tile: int, n: int = 8, channels: int = 3) -> np.ndarray:
    """Tile ``tile``'s texels, distinct per tile: a ramp in its own colour, a light frame."""
    x, y = np.meshgrid(np.arange(n), np.arange(n))
    k = SET.index(tile) if tile in SET else 0
    ramp = (x + 2 * y + 1) / (3 * n)
    px = np.stack([ramp * (0.3 + 0.2 * k), 1 - ramp, np.full(x.shape, 0.1 + 0.2 * k), ramp][:channels], axis=-1)
    px[0, :] = px[-1, :] = px[:, 0] = px[:, -1] = 0.95
    return px


@pytest.fixture
def udim_set(tmp_path) -> Path:
    """tmp/tex/paint.<UDIM>.png with the tiles of SET (8x8 RGB), and a graph file reading them."""
    (tmp_path / "tex").mkdir()
    for t in SET:
        write_tile(tmp_path / "tex" / f"paint.{t}.png", tile_texels(t))
    (tmp_path / "tex" / "paint.2000.png").write_bytes(b"not a tile")  # outside 1001..1999: not listed
    (tmp_path / "tex" / "paint.txt").write_text("nor this")
    return tmp_path / "tex" / "paint.<UDIM>.png"


def test_a_udim_texture_reads_every_tile_as_a_layer(udim_set):
    tex = textures.load(udim_set, "2d", data=True)
    assert tex.kind == "udim" and tex.tiles == SET and tex.layers == 4 and tex.size(0) == (8, 8)
    assert tex.level_count == 4 and tex.channels == 3
    for k, t in enumerate(SET):  # layer k is tile SET[k], rows bottom first as every texture's
        np.testing.assert_allclose(tex.level(0)[k], tile_texels(t)[::-1], atol=0.5 / 255)
        np.testing.assert_allclose(tex.level(3)[k, 0, 0], tex.level(0)[k].mean(axis=(0, 1)), atol=1e-6)
    assert textures.texture.files(str(udim_set), "udim") == [str(udim_set).replace("<UDIM>", str(t)) for t in SET]
    assert udim.layer_table(SET)[[0, 1, 10, 11, 12]].tolist() == [0, 1, 2, -1, 3]
    assert udim.glsl_table(SET) == ((0, 0, 3, 2), [0, 1, -1, 2, -1, 3, -1])


def test_a_tile_added_or_removed_reloads_the_set(udim_set):
    assert textures.load(udim_set, "2d").tiles == SET
    extra = Path(str(udim_set).replace("<UDIM>", "1012"))
    write_tile(extra, tile_texels(1012))
    assert textures.load(udim_set, "2d").tiles == (1001, 1002, 1011, 1012, 1013)  # the stamps changed
    extra.unlink()
    assert textures.load(udim_set, "2d").tiles == SET


def test_a_sample_reads_its_tile_at_fract_uv_and_never_its_neighbour(udim_set):
    tex = textures.load(udim_set, "2d", data=True)
    layers = textures.Texture.from_array(tex.level(0), "2darray")
    rng = np.random.default_rng(7)
    u, v = rng.uniform(-0.5, 3.5, 500).astype(np.float32), rng.uniform(-0.5, 2.5, 500).astype(np.float32)
    for smp in (Sampler("bilinear", "none"), Sampler("bicubic", "linear", anisotropy=4), Sampler("nearest", "nearest")):
        dx, dy = (rng.uniform(-0.2, 0.2, 500), rng.uniform(-0.05, 0.05, 500)), (0.0, rng.uniform(0, 0.3, 500))
        got = textures.sample(tex, smp, (u, v), dx, dy)
        tile = 1001 + np.floor(u) + 10 * np.floor(v)
        layer = np.array([SET.index(t) if t in SET and 0 <= a < 10 and b >= 0 else -1
                          for t, a, b in zip(tile, np.floor(u), np.floor(v))])
        clamp = Sampler(smp.filter, smp.mip, "clamp", smp.anisotropy)
        want = textures.sample(layers, clamp, (u - np.floor(u), v - np.floor(v), np.maximum(layer, 0)), dx, dy)
        want[layer < 0] = 0
        np.testing.assert_array_equal(got, want)
    # Just inside tile 1001's right edge, bilinear reads 1001's frame only: 1002 does not bleed in.
    edge = textures.sample(tex, Sampler("bilinear", "none"), (np.float32(0.9999), 0.5))
    np.testing.assert_allclose(edge, [0.95] * 3, atol=0.5 / 255)
    # The coarsest level of a tile is that tile's mean, not a mean across tiles.
    far = textures.sample(tex, Sampler("bilinear", "linear"), (1.5, 0.5), (100.0, 0.0), (0.0, 100.0))
    np.testing.assert_allclose(far, tex.levels[-1][1, 0, 0], atol=1e-6)
    # Outside every tile, NaN and infinite coordinates: finite, transparent black or tile 1001 at 0.
    odd = textures.sample(tex, Sampler("bilinear", "none"), ([2.5, 11.0, -0.1, np.inf, np.nan, 1e30], 0.5))
    np.testing.assert_array_equal(odd[[0, 1, 2, 3, 5]], 0)
    np.testing.assert_array_equal(odd[4], textures.sample(tex, Sampler("bilinear", "none"), (0.0, 0.5)))


SOURCE = """texture paint: 2d = "tex/paint.<UDIM>.png"
output lin: rgba = sample(paint, uv * vec2(4, 2) - vec2(0.3, 0.1), mip: none)
output near: rgba = sample(paint, uv * vec2(4, 2), filter: nearest, mip: nearest)
output tri: color = sample(paint, uv * vec2(3.7, 1.9), filter: bicubic, aniso: 4).rgb
output grey: float = sample(paint, uv * vec2(4, 2), filter: sharp, mip: linear, ddx: (0.3, 0.02), ddy: (0, 0.1)).a
"""


def test_both_backends_read_a_udim_set_alike(udim_set, gl_context):
    file = udim_set.parents[1] / "u.tg"
    file.write_text(SOURCE)
    graph = compile_file(file).graph
    cpu, glr = interp.evaluate(graph, 64, 48), gl.render(graph, 64, 48)
    # Bilinear at one level and nearest: the same taps, bit for bit in the image's channels.  The
    # alpha an RGB image lacks is 1 in the interpreter and GL's weighted sum of 1s (a weight sum
    # that rounds to 1 - 2^-24 there), as for every RGB texture.
    for name in ("lin", "near"):
        np.testing.assert_array_equal(cpu[name][..., :3], glr[name][..., :3])
        np.testing.assert_allclose(cpu[name][..., 3], glr[name][..., 3], rtol=0, atol=2.0**-22)
    lin = cpu["lin"]
    assert (lin[..., 3] == 0).any() and (lin[..., 3] == 1).any()  # the gap and the tiles (RGB: alpha 1)
    assert np.all(lin[lin[..., 3] == 0] == 0)  # in no tile: transparent black in all four channels
    report = crosscheck(graph, 64, 48)
    assert report.passed, [o.to_json() for o in report.outputs if not o.passed]


def test_the_udim_example_crosschecks_and_its_tiles_are_small():
    example = ROOT / "examples" / "udim.tg"
    graph = compile_file(example).graph
    tex = graph.textures["paint"].texture
    assert tex.kind == "udim" and tex.tiles == (1001, 1002, 1011)
    assert all(p.stat().st_size < 4096 for p in (ROOT / "examples" / "textures").glob("paint.*.png"))
    r = run("crosscheck", example, "--size", "48")
    assert r.exit_code == 0 and "pass" in r.stdout, r.output


def test_the_manifest_and_the_bundle_carry_the_set(udim_set, tmp_path):
    file = udim_set.parents[1] / "u.tg"
    file.write_text(SOURCE)
    graph = compile_file(file, ["lin"]).graph
    m = manifest.build(graph, generate(graph, "glsl450"), base=tmp_path)
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(m, SCHEMA)
    (entry,) = m["samplers"]
    assert (entry["kind"], entry["glsl_type"], entry["layers"]) == ("udim", "sampler2DArray", 4)
    assert entry["udim"] == {"tiles": list(SET), "files": [f"tex/paint.{t}.png" for t in SET], "table": "tg_udim_paint"}
    assert entry["texture"]["target"] == "TEXTURE_2D_ARRAY" and entry["texture"]["tiles"] == list(SET)
    code = generate(graph, "glsl330").code
    assert "const int tg_udim_paint[7] = int[7](0, 1, -1, 2, -1, 3, -1);" in code
    assert set(input_files(graph, str(file))) >= {str(udim_set).replace("<UDIM>", str(t)) for t in SET}
    r = run("bundle", file, "-o", tmp_path / "b", "--output", "lin")
    assert r.exit_code == 0, r.stderr
    level0 = oiio.ImageInput.open(str(tmp_path / "b" / "textures" / "paint.0.exr"))
    assert (level0.spec().width, level0.spec().height) == (8, 8 * 4)  # the four layers stacked
    level0.close()
    bundled = json.loads((tmp_path / "b" / "glsl330.json").read_text())
    assert bundled["samplers"][0]["udim"]["tiles"] == list(SET)


@pytest.mark.parametrize("target", TARGETS)
def test_udim_glsl_validates(udim_set, target, tmp_path):
    validator = shutil.which("glslangValidator")
    if validator is None:
        pytest.skip("glslangValidator is not installed")
    file = udim_set.parents[1] / "u.tg"
    file.write_text(SOURCE)
    frag = tmp_path / "u.frag"
    frag.write_text(generate(compile_file(file).graph, target, standalone=True).code)
    vulkan = ["-V", "-o", str(tmp_path / "u.spv")] if target == "glsl450" else []
    r = subprocess.run([validator, *vulkan, "-S", "frag", str(frag)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout


def check(tmp_path: Path, source: str):
    file = tmp_path / "bad.tg"
    file.write_text(source)
    return run("check", file)


def test_bad_udim_sets_are_diagnostics_at_the_declaration(tmp_path):
    tex = tmp_path / "tex"
    tex.mkdir()
    decl = 'texture paint: 2d = "tex/paint.<UDIM>.png"\noutput o: rgba = sample(paint, uv * 2)\n'

    def refused(*messages: str) -> None:
        r = check(tmp_path, decl)
        assert r.exit_code == 1 and "bad.tg:1:1: error: " in r.stderr, r.output
        assert all(m in r.stderr for m in messages) and "Traceback" not in r.stderr, r.stderr

    refused("no file matches the UDIM pattern '", "paint.<UDIM>.png'", "hint: the first tile would be '")
    write_tile(tex / "paint.1001.png", tile_texels(1001))
    write_tile(tex / "paint.1002.png", tile_texels(1002, n=4))
    refused("tex/paint.1002.png' is 4x4 with 3 channels, tile '", "tex/paint.1001.png' is 8x8 with 3")
    write_tile(tex / "paint.1002.png", tile_texels(1002, channels=4))
    refused("tex/paint.1002.png' is 8x8 with 4 channels, tile '", "tex/paint.1001.png' is 8x8 with 3")
    (tex / "paint.1002.png").write_bytes((tex / "paint.1001.png").read_bytes()[:60])
    refused("cannot read texture '", "tex/paint.1002.png'")
    write_tile(tex / "paint.1002.png", tile_texels(1002))
    assert check(tmp_path, decl).exit_code == 0


@pytest.mark.parametrize("source, place, message", [
    ('texture t: 3d = "tex/paint.<UDIM>.png"\noutput o: rgba = sample(t, (uv, 0))\n', "1:1",
     "names the tiles of a UDIM set, which is a 2d texture, not 3d"),
    ('texture t: 2d = "<UDIM>/paint.png"\noutput o: rgba = sample(t, uv)\n', "1:1",
     "the <UDIM> token belongs in the file name, not in a folder"),
    ('texture t: 2d = "tex/p.<UDIM>.<UDIM>.png"\noutput o: rgba = sample(t, uv)\n', "1:1", "has 2 <UDIM> tokens"),
    ('texture t: 2d = "tex/paint.<UDIM>.png" (wrap: clamp)\noutput o: rgba = sample(t, uv)\n', "1:41",
     "a UDIM set has no wrap mode"),
    ('texture t: 2d = "tex/paint.<UDIM>.png" (hardware)\noutput o: rgba = sample(t, uv)\n', "1:41",
     "the hardware sampler does not read UDIM sets"),
    ('texture t: 2d = "tex/paint.<UDIM>.png"\noutput o: rgba = sample(t, uv, wrap: mirror)\n', "2:", "a UDIM set has no wrap mode"),
    ('texture t: 2d = "tex/paint.<UDIM>.png"\noutput o: rgba = sample(t, uv, hardware: true)\n', "2:",
     "the hardware sampler does not read UDIM sets"),
    ('texture t: 2d = "tex/paint.<UDIM>.png"\noutput o: rgba = sample(t, (uv, 1))\n', "2:",
     "the coordinate of the udim texture 't' is vec2"),
])
def test_udim_mistakes_are_placed(tmp_path, source, place, message):
    (tmp_path / "tex").mkdir()
    write_tile(tmp_path / "tex" / "paint.1001.png", tile_texels(1001))
    r = check(tmp_path, source)
    assert r.exit_code == 1 and f"bad.tg:{place}" in r.stderr and message in r.stderr, r.stderr
    assert "Traceback" not in r.stderr
