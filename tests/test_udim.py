"""UDIM bakes (texgraph/textures/udim.py, render --udim): one image per tile, each the bake over its
tile's uv square; the tiles given as numbers and ranges or found from a mesh's uv range."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from click.testing import CliRunner

from texgraph.backends import interp
from texgraph.cli import cli
from texgraph.diagnostics import CompileError
from texgraph.pipeline import compile_file
from texgraph.textures import udim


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
