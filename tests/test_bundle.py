"""texgraph bundle (texgraph/bundle.py): the folder a host needs, movable, its texture levels
exactly what the shader reads, and its mistakes reported as diagnostics."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import jsonschema
import numpy as np
import OpenImageIO as oiio
import pytest
from click.testing import CliRunner

from texgraph import bundle
from texgraph.cli import cli
from texgraph.pipeline import compile_file
from texgraph.textures import pyramid

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
SCHEMA = json.loads((ROOT / "texgraph" / "schema" / "manifest-v1.json").read_text())
TARGETS = ("glsl330", "glsl450", "essl300")


def run(*args: str):
    return CliRunner().invoke(cli, list(args))


def read_exr(path: Path) -> np.ndarray:
    inp = oiio.ImageInput.open(str(path))
    assert inp is not None, oiio.geterror()
    assert inp.spec().get_string_attribute("compression") == "none"
    px = inp.read_image(0, 0, 0, 4, "float")
    inp.close()
    return np.asarray(px, dtype=np.float32)


def rgba(level: np.ndarray) -> np.ndarray:
    s, h, w, c = level.shape
    out = np.zeros((s, h, w, 4), np.float32)
    out[..., 3] = 1
    out[..., :c] = level
    return out.reshape(s * h, w, 4)


@pytest.fixture(scope="module")
def decal(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("b") / "decal"
    r = run("bundle", str(EXAMPLES / "decal.tg"), "-o", str(out))
    assert r.exit_code == 0, r.output
    return out


def test_bundle_files(decal):
    names = sorted(p.relative_to(decal).as_posix() for p in decal.rglob("*") if p.is_file())
    expected = [f"{t}.{e}" for t in TARGETS for e in ("frag", "glsl", "json")]
    expected += [f"textures/label.{d}.exr" for d in range(6)]
    assert names == sorted(expected)
    for target in TARGETS:
        m = json.loads((decal / f"{target}.json").read_text())
        jsonschema.validate(m, SCHEMA)
        assert m["target"] == target and m["glsl"]["files"] == {"function": f"{target}.glsl",
                                                                 "standalone": f"{target}.frag"}
        assert (decal / m["glsl"]["files"]["standalone"]).read_text().startswith(m["glsl"]["version"])
        assert not (decal / m["glsl"]["files"]["function"]).read_text().startswith("#version")
        (s,) = m["samplers"]
        assert [lv["file"] for lv in s["texture"]["levels"]] == [f"textures/label.{d}.exr" for d in range(6)]


def test_levels_are_what_the_shader_reads(decal):
    """Each level file holds texgraph's own pyramid level (its odd-size rule, not a box filter) as
    float32 RGBA, straight alpha, the first scanline t = 0."""
    tex = compile_file(EXAMPLES / "decal.tg").graph.textures["label"].texture
    m = json.loads((decal / "glsl330.json").read_text())
    levels = m["samplers"][0]["texture"]["levels"]
    for lv in levels:
        px = read_exr(decal / lv["file"])
        assert px.shape == (lv["size"][1], lv["size"][0], 4)
        np.testing.assert_array_equal(px, rgba(tex.level(lv["level"])))
    # Straight alpha: transparent texels keep their colour (premultiplying would zero it).
    base = read_exr(decal / levels[0]["file"])
    clear = base[..., 3] < 0.5
    assert clear.any() and (base[clear][:, :3] > 0.05).any()
    # Level 1 of 37x23 is the area-weighted rule of texgraph's pyramid.
    expected = pyramid.build(tex.base, (1, 2))[1]
    np.testing.assert_array_equal(read_exr(decal / levels[1]["file"]), rgba(expected))


def test_bundle_moves_and_is_deterministic(decal, tmp_path):
    moved = tmp_path / "elsewhere" / "copy"
    shutil.copytree(decal, moved)
    m = json.loads((moved / "essl300.json").read_text())
    for lv in m["samplers"][0]["texture"]["levels"]:
        assert (moved / lv["file"]).is_file()
    again = tmp_path / "again"
    assert run("bundle", str(EXAMPLES / "decal.tg"), "-o", str(again)).exit_code == 0
    for p in decal.rglob("*"):
        if p.is_file():
            assert (again / p.relative_to(decal)).read_bytes() == p.read_bytes(), p.name


def test_layers_and_faces_are_stacked(tmp_path):
    src = tmp_path / "k.tg"
    src.write_text(f'texture room: cube = "{EXAMPLES / "textures"}/room_{{face}}.png"\n'
                   f'texture tiles: 2darray = "{EXAMPLES / "textures" / "atlas_tiles.tif"}"\n'
                   'output o: color = sample(room, vec3(uv * 2.0 - 1.0, 1.0), mip: none).rgb\n'
                   '    + sample(tiles, vec3(uv, 1.0), mip: none).rgb\n')
    out = tmp_path / "k"
    r = run("bundle", str(src), "-o", str(out), "--target", "essl300")
    assert r.exit_code == 0, r.output
    m = json.loads((out / "essl300.json").read_text())
    graph = compile_file(src).graph
    assert sorted(p.name for p in out.glob("*.json")) == ["essl300.json"]
    for s in m["samplers"]:
        t = s["texture"]
        (lv,) = t["levels"]  # mip none: level 0 only
        px = read_exr(out / lv["file"])
        w, h = lv["size"]
        assert px.shape == (t["layers"] * h, w, 4)
        np.testing.assert_array_equal(px, rgba(graph.textures[s["name"]].texture.level(0)))


def test_missing_texture_is_a_diagnostic(tmp_path):
    src = tmp_path / "m.tg"
    src.write_text('texture t: 2d = "nope.png"\noutput o: color = sample(t, uv).rgb\n')
    r = run("bundle", str(src), "-o", str(tmp_path / "out"))
    assert r.exit_code == 1
    assert "m.tg:1:" in r.output and "does not exist" in r.output and "Traceback" not in r.output
    assert not (tmp_path / "out").exists()


def test_unwritable_folder_is_a_diagnostic(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    for out in (blocker, blocker / "sub"):
        r = run("bundle", str(EXAMPLES / "marble.tg"), "-o", str(out))
        assert r.exit_code == 1, r.output
        assert "cannot write the bundle" in r.output and "Traceback" not in r.output
    assert blocker.read_text() == "x"


def test_bundle_never_overwrites_an_input(tmp_path):
    (tmp_path / "textures").mkdir()
    shutil.copy2(EXAMPLES / "textures" / "checker.png", tmp_path / "textures" / "t.0.exr.png")
    # A texture whose file is where the bundle would write a level of it.
    level = tmp_path / "textures" / "t.0.exr"
    bundle.write_exr(level, np.ones((2, 2, 4), np.float32), "data")
    before = level.read_bytes()
    src = tmp_path / "s.tg"
    src.write_text('texture t: 2d = "textures/t.0.exr" (data)\noutput o: float = sample(t, uv, mip: none).r\n')
    r = run("bundle", str(src), "-o", str(tmp_path))
    assert r.exit_code == 1 and "input of this run" in r.output, r.output
    assert level.read_bytes() == before
    assert not list(tmp_path.glob("*.json"))


def test_no_temporary_files_are_left(decal):
    assert not [p for p in decal.rglob(".*")]
