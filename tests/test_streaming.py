"""Streaming output (texgraph/io/streaming.py): images written strip by strip are byte for byte
the whole-image writes of the interpreter's whole images; tiled files hold the same pixels; memory
holds a strip, not the image; and what cannot be written is refused with a message and no file."""
from __future__ import annotations

import os
import shutil
import tracemalloc
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from click.testing import CliRunner

from texgraph.backends import interp
from texgraph.cli import cli
from texgraph.distributed import local_strips
from texgraph.io import images, streaming
from texgraph.pipeline import compile_file

ROOT = Path(__file__).resolve().parents[1]
ROCK = ROOT / "examples" / "rock.tg"
SOURCE = """param k: float = 3
output albedo: color = vec3(uv.x, uv.y * 0.5, fract(uv.x * k)) * 1.3
output mask: rgba = vec4(uv, 0.25, uv.x)
output flow: vec2 = uv * 2 - 0.5
output height: float = sin(uv.x * 20) * 0.5 + 0.5
"""


def run(*args):
    return CliRunner().invoke(cli, [str(a) for a in args])


def read(path: Path) -> np.ndarray:
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), config)
    assert inp is not None, oiio.geterror()
    px = inp.read_image("float")
    inp.close()
    return px


@pytest.fixture
def graph_file(tmp_path) -> Path:
    p = tmp_path / "g.tg"
    p.write_text(SOURCE)
    return p


def _whole(path: Path, file: Path, size: tuple[int, int], tile: int, **kw) -> dict[str, Path]:
    """Today's way: the whole images from evaluate, each written at once by write_image."""
    graph = compile_file(str(file)).graph
    pixels = interp.evaluate(graph, *size, tile_pixels=tile * tile)
    out = {}
    for name, px in pixels.items():
        out[name] = path / f"{file.stem}_{name}{path.suffix}"
    path.mkdir()
    for name, px in pixels.items():
        target = path / f"{file.stem}_{name}.{kw.get('ext', 'png')}"
        images.write_image(target, px, graph.output_type(name), bits=kw.get("bits"), half=kw.get("half", False))
        out[name] = target
    return out


@pytest.mark.parametrize("ext,opts", [("png", {}), ("png", {"bits": 16}), ("exr", {}), ("exr", {"half": True}),
                                      ("tif", {}), ("tif", {"bits": 16})])
def test_streamed_files_are_the_whole_image_writes_byte_for_byte(graph_file, tmp_path, ext, opts):
    size, tile = (77, 53), 16  # tiles that do not divide the image: partial strips and edge tiles
    whole = _whole(tmp_path / "whole", graph_file, size, tile, ext=ext, **opts)
    args = ["--bits", str(opts["bits"])] if "bits" in opts else ["--half"] if opts.get("half") else []
    r = run("render", graph_file, "--out-dir", tmp_path / "streamed", "--ext", ext, "--size", "77x53",
            "--tile", tile, *args)
    assert r.exit_code == 0, r.stderr
    for name, path in whole.items():
        streamed = tmp_path / "streamed" / path.name
        assert streamed.read_bytes() == path.read_bytes(), name


JPEG_SOURCE = """output albedo: color = vec3(uv.x, uv.y * 0.5, fract(uv.x * 3)) * 1.3
output flow: vec2 = uv * 2 - 0.5
output height: float = sin(uv.x * 20) * 0.5 + 0.5
"""


@pytest.mark.parametrize("size,tile", [("77x53", 16), ("300x260", 32)])
def test_jpeg_strips_are_the_whole_image_write_byte_for_byte(tmp_path, size, tile):
    # Tiles that do not divide the image, and strips that do not fall on JPEG's 8- or 16-row MCUs:
    # OpenImageIO hands each scanline to libjpeg as it comes, which buffers one MCU row itself.
    file = tmp_path / "j.tg"
    file.write_text(JPEG_SOURCE)
    w, h = map(int, size.split("x"))
    whole = _whole(tmp_path / "whole", file, (w, h), tile, ext="jpg")
    r = run("render", file, "--out-dir", tmp_path / "streamed", "--ext", "jpg", "--size", size, "--tile", tile)
    assert r.exit_code == 0, r.stderr
    for name, path in whole.items():
        streamed = tmp_path / "streamed" / path.name
        assert streamed.read_bytes() == path.read_bytes(), name
        spec = oiio.ImageInput.open(str(streamed)).spec()
        assert (spec.width, spec.height, spec.nchannels, str(spec.format)) == (w, h, 1 if name == "height" else 3,
                                                                                "uint8")
    assert not [p for p in (tmp_path / "streamed").iterdir() if p.name.startswith(".")]  # no temporary left


def test_jpeg_is_written_atomically_and_refuses_what_it_cannot_hold(graph_file, tmp_path, monkeypatch):
    target = tmp_path / "a.jpg"
    target.write_bytes(b"old")
    r = run("render", graph_file, "--output", "height", "-o", target, "--size", "16")
    assert r.exit_code == 0, r.stderr
    assert read(target).shape == (16, 16, 1)
    # A failure half-way (the renderer raises after the first strip): the old file stays, no temporary.
    target.write_bytes(b"old")
    real = streaming.images.StripWriter.write

    def fail_second(self, y0, pixels):
        if y0 > 0:
            raise RuntimeError("renderer failed")
        real(self, y0, pixels)
    monkeypatch.setattr(streaming.images.StripWriter, "write", fail_second)
    graph = compile_file(str(graph_file), ["height"]).graph
    with pytest.raises(RuntimeError):
        streaming.write_strips({"height": (target, graph.output_type("height"))}, 16, 64,
                               local_strips(graph, 16, 64, tile_pixels=16 * 16))
    assert target.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["a.jpg", "g.tg"]
    monkeypatch.undo()
    # rgba and vec4 have no place in JPEG; 16 bits and tiles neither: refused before rendering.
    for args, message in [(["--out-dir", tmp_path / "d", "--ext", "jpg"], "JPEG has no alpha channel"),
                          (["--output", "height", "-o", tmp_path / "b.jpg", "--bits", "16"], "JPEG holds 8 bits"),
                          (["--output", "height", "-o", tmp_path / "b.jpg", "--tiled"], "JPEG is written by scanlines")]:
        r = run("render", graph_file, "--size", "8", *args)
        assert r.exit_code == 1 and message in r.stderr, r.stderr
        assert "Traceback" not in r.stderr
    assert not (tmp_path / "d").exists() and not (tmp_path / "b.jpg").exists()


def test_rock_streamed_is_byte_for_byte_the_whole_write(tmp_path):
    whole = _whole(tmp_path / "whole", ROCK, (200, 150), 128)
    r = run("render", ROCK, "--out-dir", tmp_path / "streamed", "--size", "200x150")
    assert r.exit_code == 0, r.stderr
    for path in whole.values():
        assert (tmp_path / "streamed" / path.name).read_bytes() == path.read_bytes()


@pytest.mark.parametrize("ext", ["exr", "tif"])
def test_tiled_files_hold_the_scanline_files_pixels(graph_file, tmp_path, ext):
    common = ["--ext", ext, "--size", "70x45", "--tile", "16"]
    assert run("render", graph_file, "--out-dir", tmp_path / "lines", *common).exit_code == 0
    r = run("render", graph_file, "--out-dir", tmp_path / "tiles", "--tiled", *common)
    assert r.exit_code == 0, r.stderr
    for p in (tmp_path / "lines").iterdir():
        t = tmp_path / "tiles" / p.name
        spec = oiio.ImageInput.open(str(t)).spec()
        assert (spec.tile_width, spec.tile_height) == (16, 16)
        np.testing.assert_array_equal(read(t), read(p))


def test_tiled_png_is_refused(graph_file, tmp_path):
    r = run("render", graph_file, "-o", tmp_path / "x.png", "--tiled", "--size", "8")
    assert r.exit_code == 1 and "--tiled is for EXR and TIFF" in r.stderr
    assert not list(tmp_path.glob("*.png"))


def test_tiles_and_strips_are_evaluate_exactly():
    graph = compile_file(str(ROCK)).graph
    whole = interp.evaluate(graph, 90, 70, tile_pixels=32 * 32)
    for name, rows in [(n, np.concatenate([r[n] for _, r in local_strips(graph, 90, 70, tile_pixels=32 * 32)]))
                       for n in whole]:
        np.testing.assert_array_equal(rows, whole[name])
    for y0, h in interp.strips(90, 70, 32 * 32):
        strip = interp.evaluate_strip(graph, 90, 70, y0, h, tile_pixels=32 * 32)
        for name in whole:
            np.testing.assert_array_equal(strip[name], whole[name][y0:y0 + h])
    seen = [t[:4] for t in interp.evaluate_tiles(graph, 90, 70, tile_pixels=32 * 32)]
    assert seen == list(interp.tiles(90, 70, 32 * 32))


def test_memory_holds_a_strip_not_the_image(graph_file, tmp_path):
    # 256 x 2048, four outputs: 10 MiB of float32 pixels whole; a strip of 32-pixel tiles is 160 KiB.
    graph = compile_file(str(graph_file)).graph
    w, h = 256, 2048
    dests = {n: (tmp_path / f"{n}.exr", graph.output_type(n)) for n in graph.outputs}
    tracemalloc.start()
    try:
        streaming.write_strips(dests, w, h, local_strips(graph, w, h, tile_pixels=32 * 32))
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    whole = w * h * 4 * sum(t.width for _, t in dests.values())
    assert peak < whole / 8, (peak, whole)
    assert all(p.exists() for p, _ in dests.values())


def test_a_size_that_cannot_fit_the_disk_is_refused_before_rendering(graph_file, tmp_path, monkeypatch):
    real = shutil.disk_usage
    monkeypatch.setattr(shutil, "disk_usage", lambda p: real(p)._replace(free=1 << 20))
    r = run("render", graph_file, "--out-dir", tmp_path / "out", "--size", "4096", "--ext", "exr")
    assert r.exit_code == 1
    assert "(uncompressed), but the disk holding" in r.stderr and "free" in r.stderr
    assert "Traceback" not in r.stderr + r.stdout
    assert not (tmp_path / "out").exists()  # the folder it made for the images is gone again
    r = run("render", graph_file, "--out-dir", tmp_path / "out", "--size", "64", "--ext", "exr")
    assert r.exit_code == 0, r.stderr


def test_the_uncompressed_size_counts_every_output():
    graph = compile_file(str(ROCK)).graph
    assert images.bytes_per_pixel("a.exr", graph.output_type("albedo")) == 12
    assert images.bytes_per_pixel("a.png", graph.output_type("height"), bits=16) == 2
    calls = []
    with pytest.raises(Exception) as e:
        streaming.check_destinations([(Path("/tmp/a.png"), graph.output_type("albedo")),
                                      (Path("/tmp/b.png"), graph.output_type("height"))], 1000, 1000, None, False,
                                     free=lambda d: calls.append(d) or 3_500_000)
    assert "2 images" in str(e.value.diagnostics[0].message) and len(calls) == 1


def test_a_disk_that_fills_during_the_write(graph_file, tmp_path):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    link = tmp_path / "full.png"
    link.symlink_to("/dev/full")
    r = run("render", graph_file, "-o", link, "--output", "height", "--size", "300")
    assert r.exit_code == 1, r.stderr
    assert f"cannot write '{link}'" in r.stderr and "Traceback" not in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full.png", "g.tg"]


def test_a_full_disk_leaves_no_file_and_no_other_output(graph_file, tmp_path):
    # Two outputs of one file, the second onto a full disk: neither appears (they are renamed together).
    (tmp_path / "m_height.png").symlink_to("/dev/full")
    r = run("render", graph_file, "-o", tmp_path / "m.png", "--output", "albedo", "--output", "height",
            "--size", "200")
    assert r.exit_code == 1 and "cannot write" in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["g.tg", "m_height.png"]


def test_an_unwritable_folder_is_refused_before_rendering(graph_file, tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):
            pytest.skip("root writes into read-only folders")
        r = run("render", graph_file, "--out-dir", locked, "--size", "8")
        assert r.exit_code == 1 and "is not writable" in r.stderr and "Traceback" not in r.stderr
        assert list(locked.iterdir()) == []
    finally:
        locked.chmod(0o700)


def test_an_output_under_a_file_is_refused(graph_file, tmp_path):
    blocker = tmp_path / "plain"
    blocker.write_text("")
    r = run("render", graph_file, "-o", blocker / "x.png", "--size", "8")
    assert r.exit_code == 1 and "is not a folder" in r.stderr
