"""Texture loading (texgraph/textures/images.py, texture.py): formats, bit depths, channels, kinds,
colour spaces and their precedence, NaN/Inf treatment, errors with places, and the cache."""
from __future__ import annotations

import importlib.util
import os
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from texgraph.diagnostics import Span, render
from texgraph.io import color
from texgraph.textures import TextureError, load
from texgraph.textures import images, texture

ROOT = Path(__file__).resolve().parents[1]
TEXTURES = ROOT / "examples" / "textures"
SRGB, LINEAR = color.SRGB_ENCODED, color.WORKING_SPACE
SRGB_TOL = 1e-6


def raw(path: Path, subimage: int = 0) -> np.ndarray:
    """The file's values as OpenImageIO reads them (top row first, straight alpha)."""
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), config)
    assert inp is not None, oiio.geterror()
    spec = inp.spec()
    px = inp.read_image(subimage, 0, 0, spec.nchannels, "float")
    inp.close()
    return np.asarray(px, dtype=np.float32).reshape(spec.height, spec.width, spec.nchannels)


def srgb_decode(v: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1, worked in float64.  OpenColorIO's built-in sRGB curve is its C1-continuous
    form (the linear segment's slope is 12.923..., not 12.92), which stays within SRGB_TOL of it."""
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def write(path: Path, px: np.ndarray, pixel_type: str, colorspace: str | None = None) -> Path:
    h, w, c = px.shape
    spec = oiio.ImageSpec(w, h, c, pixel_type)
    if colorspace:
        spec.attribute("oiio:ColorSpace", colorspace)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec) and out.write_image(np.ascontiguousarray(px, dtype=np.float32))
    out.close()
    return path


@pytest.fixture(autouse=True)
def fresh_cache():
    texture.cache_clear()
    yield
    texture.cache_clear()


# ---- the example textures

def test_example_textures_are_what_the_script_makes(tmp_path):
    spec = importlib.util.spec_from_file_location("make_textures", ROOT / "tools" / "make_textures.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.main(["make_textures", str(tmp_path)]) == 0
    made = sorted(p.name for p in tmp_path.iterdir())
    assert made == sorted(p.name for p in TEXTURES.iterdir())
    for name in made:
        a, b = raw(tmp_path / name), raw(TEXTURES / name)
        assert a.shape == b.shape, name
        # JPEG leaves room for another libjpeg's rounding; every other format is lossless.
        tol = 2 / 255 if name.endswith(".jpg") else 0.0
        both = np.isfinite(a) & np.isfinite(b)
        assert np.array_equal(np.isfinite(a), np.isfinite(b)), name
        assert np.abs(a[both] - b[both]).max() <= tol, name


@pytest.mark.parametrize("name, kind, shape, space, levels", [
    ("brick_albedo.png", "2d", (1, 64, 64, 3), SRGB, 7),
    ("brick_albedo.jpg", "2d", (1, 32, 32, 3), SRGB, 6),
    ("detail.png", "2d", (1, 32, 32, 1), SRGB, 6),
    ("npot_37x23.png", "2d", (1, 23, 37, 4), SRGB, 6),
    ("one_texel.png", "2d", (1, 1, 1, 3), SRGB, 1),
    ("column_1x16.png", "2d", (1, 16, 1, 1), SRGB, 5),
    ("ramp_16x1.png", "1d", (1, 1, 16, 3), SRGB, 5),
    ("height_16bit.tif", "2d", (1, 32, 32, 1), SRGB, 6),
    ("nan_inf.exr", "2d", (1, 16, 16, 3), LINEAR, 5),
    ("sky.hdr", "2d", (1, 16, 32, 3), LINEAR, 6),
    ("slices3.exr", "3d", (3, 8, 8, 3), LINEAR, 4),
    ("slices3.exr", "2darray", (3, 8, 8, 3), LINEAR, 4),
])
def test_formats_kinds_and_default_colour_spaces(name, kind, shape, space, levels):
    tex = load(TEXTURES / name, kind)
    assert tex.kind == kind and tex.levels[0].shape == shape
    assert tex.colorspace == space and tex.level_count == levels
    assert tex.levels[0].dtype == np.float32 and not tex.levels[0].flags.writeable


def test_8bit_srgb_is_decoded_by_the_srgb_curve_and_rows_run_bottom_up():
    tex = load(TEXTURES / "brick_albedo.png")
    file = raw(TEXTURES / "brick_albedo.png")
    # The file's top row is texel row h-1; values are the IEC sRGB decode of the 8-bit codes.
    assert np.abs(tex.levels[0][0] - srgb_decode(file[::-1])).max() < SRGB_TOL
    assert np.array_equal(tex.levels[0][0], color.convert(file[::-1], SRGB, LINEAR))


def test_grey_and_alpha_channels():
    grey = load(TEXTURES / "checker.png").levels[0][0, ..., 0]
    codes = np.unique(np.round(raw(TEXTURES / "checker.png") * 255))
    assert len(codes) == 2  # converted as the neutral (g, g, g), of which one channel is kept
    assert np.abs(np.unique(grey) - srgb_decode(codes / 255)).max() < SRGB_TOL
    rgba = load(TEXTURES / "npot_37x23.png").levels[0][0]
    file = raw(TEXTURES / "npot_37x23.png")[::-1]
    assert np.array_equal(rgba[..., 3], file[..., 3])  # alpha passes through, straight
    assert np.abs(rgba[..., :3] - srgb_decode(file[..., :3])).max() < SRGB_TOL  # not premultiplied


def test_16bit_tiff_as_data_keeps_its_codes():
    tex = load(TEXTURES / "height_16bit.tif", data=True)
    file = raw(TEXTURES / "height_16bit.tif")[::-1]
    assert tex.colorspace == images.data_colorspace()
    assert np.array_equal(tex.levels[0][0], file)
    codes = tex.levels[0][0] * 65535
    assert np.abs(codes - np.round(codes)).max() < 2e-3  # 16-bit steps survive


def test_hdr_keeps_values_above_one():
    tex = load(TEXTURES / "sky.hdr")
    assert tex.levels[0].max() == pytest.approx(50.0, rel=1e-2) and tex.nonfinite == 0


def test_nan_becomes_zero_and_inf_the_largest_half():
    tex = load(TEXTURES / "nan_inf.exr")
    level0 = tex.levels[0][0][::-1]  # back to file rows
    assert tex.nonfinite == 4  # a NaN in three channels, an Inf in one
    assert list(level0[5, 3]) == [0.0, 0.0, 0.0]
    assert level0[2, 10, 1] == 65504.0
    assert all(np.isfinite(lv).all() for lv in tex.levels)
    file = raw(TEXTURES / "nan_inf.exr")
    ok = np.isfinite(file)
    assert np.array_equal(level0[ok], file[ok])  # tagged linear: no conversion


def test_float_inf_becomes_the_texel_limit(tmp_path):
    px = np.full((2, 2, 3), 0.5, dtype=np.float32)
    px[0, 0] = [np.inf, -np.inf, np.nan]
    tex = load(write(tmp_path / "f.exr", px, "float"))
    assert list(tex.levels[0][0, 1, 0]) == [images.TEXEL_LIMIT, -images.TEXEL_LIMIT, 0.0]


def test_slices_are_subimages_in_order():
    tex = load(TEXTURES / "slices3.exr", "3d")
    for k in range(3):
        assert np.array_equal(tex.levels[0][k], raw(TEXTURES / "slices3.exr", k)[::-1])
    assert [lv.shape[:3] for lv in tex.levels] == [(3, 8, 8), (1, 4, 4), (1, 2, 2), (1, 1, 1)]
    array = load(TEXTURES / "slices3.exr", "2darray")
    assert [lv.shape[:3] for lv in array.levels] == [(3, 8, 8), (3, 4, 4), (3, 2, 2), (3, 1, 1)]


# ---- colour space precedence: explicit > data > file metadata > bit depth

def test_explicit_colour_space_wins_over_everything(tmp_path):
    file = raw(TEXTURES / "brick_albedo.png")[::-1]
    assert np.array_equal(load(TEXTURES / "brick_albedo.png", colorspace="data").levels[0][0], file)
    exr = write(tmp_path / "acescg.exr", np.full((2, 2, 3), [0.2, 0.4, 0.6], np.float32), "float",
                "lin_rec709_scene")
    tex = load(exr, colorspace="ACEScg")
    assert tex.colorspace == "ACEScg"
    expected = color.convert(np.array([0.2, 0.4, 0.6], np.float32), "ACEScg", LINEAR)
    assert np.array_equal(tex.levels[0][0, 0, 0], expected)
    assert not np.allclose(expected, [0.2, 0.4, 0.6], atol=1e-3)  # the conversion really happened


def test_data_maps_are_raw_even_where_the_reader_says_srgb():
    normal = load(TEXTURES / "normal.png", data=True)
    assert np.array_equal(normal.levels[0][0], raw(TEXTURES / "normal.png")[::-1])


def test_file_metadata_beats_the_bit_depth_default(tmp_path):
    px = np.full((2, 2, 3), 0.5, dtype=np.float32)
    tagged = load(write(tmp_path / "srgb.exr", px, "float", "srgb_rec709_scene"))
    assert tagged.colorspace == SRGB
    assert tagged.levels[0][0, 0, 0, 0] == pytest.approx(srgb_decode(0.5), abs=SRGB_TOL)
    untagged = load(write(tmp_path / "plain.exr", px, "float"))
    assert untagged.colorspace == LINEAR and untagged.levels[0][0, 0, 0, 0] == 0.5
    sixteen = load(write(tmp_path / "plain.tif", px, "uint16"))
    assert sixteen.colorspace == SRGB


def test_unknown_colour_spaces_are_errors():
    with pytest.raises(TextureError, match="unknown colour space 'ACEScgg'") as e:
        load(TEXTURES / "brick_albedo.png", colorspace="ACEScgg")
    assert e.value.hint == "did you mean 'ACEScg'?"
    # OpenImageIO's writers drop names they do not know, so the decision is tested directly.
    with pytest.raises(TextureError, match="says its colour space is 'my_studio_log'"):
        images.source_colorspace("odd.exr", "my_studio_log", "float", False, None)
    assert images.source_colorspace("old.tif", "sRGB", "uint8", False, None) == SRGB  # legacy names
    assert images.source_colorspace("old.exr", "linear", "half", False, None) == LINEAR


# ---- errors become diagnostics at the declaration

def truncated_png(tmp_path: Path) -> Path:
    data = (TEXTURES / "brick_albedo.png").read_bytes()
    path = tmp_path / "truncated.png"
    path.write_bytes(data[: len(data) // 2])
    return path


@pytest.mark.parametrize("make, message", [
    (lambda d: d / "missing.png", "texture file '.*missing.png' does not exist"),
    (lambda d: d, "it is a directory, not a regular file"),
    (lambda d: (d / "junk.png").write_bytes(b"not an image") and d / "junk.png", "cannot read texture"),
    (truncated_png, "the file is damaged or truncated"),
    (lambda d: write(d / "five.exr", np.zeros((2, 2, 5), np.float32), "float"), "has 5 channels"),
])
def test_bad_files_give_a_clear_error(tmp_path, make, message):
    with pytest.raises(TextureError, match=message):
        load(make(tmp_path))


def test_oversized_images_are_refused_before_reading(tmp_path, monkeypatch):
    path = write(tmp_path / "big.png", np.zeros((8, 20, 3), np.float32), "uint8")
    monkeypatch.setattr(images, "MAX_SIDE", 16)
    with pytest.raises(TextureError, match=r"is 20x8 texels; the limit is 16 per side"):
        load(path)
    monkeypatch.setattr(images, "MAX_SIDE", 16384)
    monkeypatch.setattr(images, "MAX_TEXELS", 100)
    with pytest.raises(TextureError, match="has 160 texels; the limit is 100"):
        load(path)


def test_kind_mismatches(tmp_path):
    with pytest.raises(TextureError, match="a 1D texture is one texel high; .* is 1x16"):
        load(TEXTURES / "column_1x16.png", "1d")
    path = tmp_path / "uneven.tif"  # a multi-page TIFF: EXR parts must share a display window
    specs = [oiio.ImageSpec(4, 4, 3, "float"), oiio.ImageSpec(2, 2, 3, "float")]
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), specs)
    out.write_image(np.zeros((4, 4, 3), np.float32))
    out.open(str(path), specs[1], "AppendSubimage")
    out.write_image(np.zeros((2, 2, 3), np.float32))
    out.close()
    with pytest.raises(TextureError, match="subimage 1 .* is 2x2 with 3 channels, subimage 0 is 4x4"):
        load(path, "3d")
    assert load(path, "2d").levels[0].shape == (1, 4, 4, 3)  # a 2D texture reads the first only


def test_the_error_renders_at_the_declaration(tmp_path):
    src = tmp_path / "wall.tg"
    src.write_text('texture wall = "missing.png"\n')
    with pytest.raises(TextureError) as e:
        load(tmp_path / "missing.png")
    diag = e.value.at(Span(str(src), 1, 16, 1, 29)).diagnostics[0]
    text = render(diag)
    missing = tmp_path / "missing.png"
    assert text.splitlines()[0] == f"{src}:1:16: error: texture file '{missing}' does not exist"
    assert text.splitlines()[2] == "    " + " " * 15 + "^" + "~" * 12
    assert "Traceback" not in text


# ---- the cache

def test_loaded_once_and_reloaded_when_the_file_changes(tmp_path):
    path = write(tmp_path / "a.png", np.full((4, 4, 3), 0.5, np.float32), "uint8")
    first = load(path)
    assert load(path) is first and load(str(path)) is first
    assert load(path, colorspace="data") is not first
    assert load(path).levels is first.levels  # the pyramid is built once (on first use) and kept
    write(path, np.full((4, 4, 3), 0.25, np.float32), "uint8")
    st = os.stat(path)
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns + 10**9))
    second = load(path)
    assert second is not first and second.levels[0][0, 0, 0, 0] < first.levels[0][0, 0, 0, 0]


@pytest.mark.parametrize("name, kind", [("npot_37x23.png", "2d"), ("slices3.exr", "3d"),
                                         ("slices3.exr", "2darray"), ("ramp_16x1.png", "1d")])
def test_the_chain_is_built_on_first_use_with_the_sizes_announced(name, kind):
    from texgraph.textures import Texture

    loaded = load(TEXTURES / name, kind)
    tex = Texture.from_array(loaded.level(0), kind)  # a fresh texture: nothing built yet
    assert not tex.pyramid_built
    announced = [tex.size(level) for level in range(tex.level_count)]
    assert not tex.pyramid_built
    built = [Texture.from_array(lv if kind not in ("1d", "2d") else lv[0], kind).size(0) for lv in tex.levels]
    assert tex.pyramid_built and announced == built and len(tex.levels) == tex.level_count
