"""Image writing (texgraph/io/images.py): encodings, channels, metadata, determinism, atomicity."""
from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from texgraph.diagnostics import CompileError
from texgraph.io import color, images
from texgraph.types import COLOR, FLOAT, RGBA, VEC2, VEC3, VEC4


def read(path: Path) -> tuple[np.ndarray, oiio.ImageSpec]:
    """Pixels as stored (straight alpha) and the spec, straight from OpenImageIO."""
    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), config)
    assert inp is not None, oiio.geterror()
    spec = inp.spec()
    px = inp.read_image("float")
    inp.close()
    return px, spec


def ramp(h: int, w: int, c: int) -> np.ndarray:
    """Values from below 0 to above 1, distinct per channel, so clamping and channel order show."""
    n = h * w * c
    return np.linspace(-0.25, 1.25, n, dtype=np.float32).reshape(h, w, c)


def quantised(v: np.ndarray, bits: int) -> np.ndarray:
    q = 2**bits - 1
    return np.round(np.clip(v, 0, 1) * q) / q


def png_chunks(path: Path) -> set[str]:
    data, pos, names = path.read_bytes(), 8, set()
    while pos < len(data):
        length = int.from_bytes(data[pos:pos + 4], "big")
        names.add(data[pos + 4:pos + 8].decode("ascii"))
        pos += 12 + length
    return names


def no_temp_files(directory: Path) -> bool:
    return not [p for p in directory.iterdir() if ".tmp" in p.name]


@pytest.mark.parametrize("bits", [8, 16])
@pytest.mark.parametrize("ext", ["png", "tif"])
def test_data_output_is_raw_clamped_and_quantised(tmp_path, ext, bits):
    px = ramp(5, 7, 3)
    path = tmp_path / f"d.{ext}"
    images.write_image(path, px, VEC3, bits=bits)
    back, spec = read(path)
    assert spec.format == (oiio.UINT8 if bits == 8 else oiio.UINT16)
    # Tagged as data, the file carries no colour encoding (OIIO reads any untagged PNG as sRGB, as
    # the PNG spec presumes, so look at the chunks there).
    if ext == "png":
        assert not {"sRGB", "gAMA", "iCCP", "cHRM"} & png_chunks(path)
    else:
        assert spec.get_string_attribute("oiio:ColorSpace") == ""
    np.testing.assert_allclose(back, quantised(px, bits), atol=1e-7)


@pytest.mark.parametrize("ext", ["png", "tif"])
def test_colour_output_is_srgb_encoded_through_ocio(tmp_path, ext):
    px = np.abs(ramp(4, 6, 3))
    path = tmp_path / f"c.{ext}"
    images.write_image(path, px, COLOR)
    back, spec = read(path)
    assert spec.get_string_attribute("oiio:ColorSpace") == "srgb_rec709_scene"
    if ext == "png":
        assert "sRGB" in png_chunks(path)
    np.testing.assert_allclose(back, quantised(color.encode_srgb(px), 8), atol=1e-7)
    # Spot check with the sRGB formula itself: linear 0.2 encodes to 1.055·0.2^(1/2.4) − 0.055.
    one = np.full((1, 1, 3), 0.2, np.float32)
    images.write_image(path, one, COLOR)
    assert round(read(path)[0][0, 0, 0] * 255) == round((1.055 * 0.2 ** (1 / 2.4) - 0.055) * 255)


def test_hex_colour_round_trips_to_its_own_bytes(tmp_path):
    """#4a4540 decodes into the working space; writing it to an 8-bit file gives back 4a 45 40."""
    px = np.broadcast_to(np.array(color.decode_hex("#4a4540"), np.float32), (2, 2, 3))
    images.write_image(tmp_path / "h.png", px, COLOR)
    back, _ = read(tmp_path / "h.png")
    assert [round(v * 255) for v in back[0, 0]] == [0x4A, 0x45, 0x40]


def test_rgba_alpha_is_straight_and_not_encoded(tmp_path):
    px = np.zeros((2, 3, 4), np.float32)
    px[..., :3] = 0.2
    px[..., 3] = 0.5
    images.write_image(tmp_path / "a.png", px, RGBA)
    back, spec = read(tmp_path / "a.png")
    assert spec.nchannels == 4 and spec.alpha_channel == 3
    np.testing.assert_allclose(back[..., 3], round(0.5 * 255) / 255, atol=1e-7)  # untouched, not sRGB
    # Not premultiplied: the colour is the encoded 0.2, whatever the alpha.
    np.testing.assert_allclose(back[..., :3], quantised(color.encode_srgb(px[..., :3]), 8), atol=1e-7)


def test_vec2_gets_a_zero_blue_channel_in_png_and_two_channels_in_exr(tmp_path):
    px = np.abs(ramp(3, 3, 2))
    images.write_image(tmp_path / "v.png", px, VEC2)
    back, spec = read(tmp_path / "v.png")
    assert spec.nchannels == 3
    np.testing.assert_allclose(back[..., :2], quantised(px, 8), atol=1e-7)
    assert (back[..., 2] == 0).all()
    images.write_image(tmp_path / "v.exr", px, VEC2)
    back, spec = read(tmp_path / "v.exr")
    assert list(spec.channelnames) == ["R", "G"]
    np.testing.assert_array_equal(back, px)


@pytest.mark.parametrize("t, names", [(FLOAT, ["Y"]), (VEC2, ["R", "G"]), (COLOR, ["R", "G", "B"]),
                                      (VEC4, ["R", "G", "B", "A"]), (RGBA, ["R", "G", "B", "A"])])
def test_exr_keeps_values_as_computed(tmp_path, t, names):
    px = ramp(4, 5, t.width) * 100  # far outside [0, 1]: nothing is clamped or encoded
    path = tmp_path / "x.exr"
    images.write_image(path, px, t)
    back, spec = read(path)
    assert list(spec.channelnames) == names
    assert spec.format == oiio.FLOAT
    assert spec.get_string_attribute("oiio:ColorSpace") == ("lin_rec709_scene" if t.is_color else "data")
    np.testing.assert_array_equal(back, px)


def test_exr_half(tmp_path):
    px = ramp(2, 2, 1)
    images.write_image(tmp_path / "h.exr", px, FLOAT, half=True)
    back, spec = read(tmp_path / "h.exr")
    assert spec.format == oiio.HALF
    np.testing.assert_array_equal(back, px.astype(np.float16).astype(np.float32))


def test_float_output_is_one_grey_channel(tmp_path):
    images.write_image(tmp_path / "g.png", ramp(3, 4, 1), FLOAT)
    back, spec = read(tmp_path / "g.png")
    assert spec.nchannels == 1
    np.testing.assert_allclose(back, quantised(ramp(3, 4, 1), 8), atol=1e-7)


def test_writing_is_deterministic_and_carries_no_timestamp(tmp_path):
    px = ramp(4, 4, 4)
    first = {}
    for ext in ("png", "tif", "exr"):
        images.write_image(tmp_path / f"a.{ext}", px, RGBA)
        first[ext] = (tmp_path / f"a.{ext}").read_bytes()
    time.sleep(1.1)  # TIFF and EXR writers stamp the time to the second unless told not to
    for ext in ("png", "tif", "exr"):
        images.write_image(tmp_path / f"a.{ext}", px, RGBA)
        assert (tmp_path / f"a.{ext}").read_bytes() == first[ext], ext
        assert read(tmp_path / f"a.{ext}")[1].getattribute("DateTime") is None, ext


def test_unsupported_extension_and_depths_are_diagnostics(tmp_path):
    px = ramp(2, 2, 1)
    with pytest.raises(CompileError, match="unsupported image format '.bmp'"):
        images.write_image(tmp_path / "x.bmp", px, FLOAT)
    with pytest.raises(CompileError, match="JPEG has no alpha channel"):
        images.write_image(tmp_path / "x.jpg", ramp(2, 2, 4), RGBA)
    with pytest.raises(CompileError, match="JPEG holds 8 bits per channel"):
        images.write_image(tmp_path / "x.jpg", px, FLOAT, bits=16)
    with pytest.raises(CompileError, match="--half applies to EXR"):
        images.write_image(tmp_path / "x.jpg", px, FLOAT, half=True)
    with pytest.raises(CompileError, match="--bits applies to PNG and TIFF"):
        images.write_image(tmp_path / "x.exr", px, FLOAT, bits=16)
    with pytest.raises(CompileError, match="--half applies to EXR"):
        images.write_image(tmp_path / "x.png", px, FLOAT, half=True)
    assert list(tmp_path.iterdir()) == []


def test_a_failing_encode_leaves_no_temp_file_and_keeps_the_old_image(tmp_path, monkeypatch):
    path = tmp_path / "keep.png"
    images.write_image(path, ramp(2, 2, 1), FLOAT)
    before = path.read_bytes()

    def half_written(tmp: Path, fmt, pixels, spec):
        tmp.write_bytes(b"\x89PNG partial")  # the encoder got part of the way, then failed
        raise OSError("disk full")

    monkeypatch.setattr(images, "_encode_file", half_written)
    with pytest.raises(CompileError, match=r"cannot write '.*keep.png': disk full"):
        images.write_image(path, ramp(3, 3, 1), FLOAT)
    assert path.read_bytes() == before
    assert no_temp_files(tmp_path)


def test_openimageio_refusals_raise_and_leave_nothing(tmp_path, monkeypatch):
    """A real OpenImageIO error (PNG holds at most 4 channels) is raised, not ignored, and the
    atomic writer removes its temporary file."""
    monkeypatch.setattr(images, "encode", lambda px, t, fmt, view=None: (np.zeros((2, 2, 5), np.float32),
                                                                        list("RGBAX"), "data"))
    with pytest.raises(CompileError, match="png does not support 5-channel images"):
        images.write_image(tmp_path / "x.png", ramp(2, 2, 4), VEC4)
    assert list(tmp_path.iterdir()) == []


def test_a_missing_directory_is_a_diagnostic_and_writes_nothing(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    with pytest.raises(CompileError, match=r"cannot write '.*file/x.png'"):
        images.write_image(blocker / "x.png", ramp(2, 2, 1), FLOAT)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_a_read_only_directory_is_a_diagnostic(tmp_path):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(CompileError, match="cannot write"):
            images.write_image(ro / "x.png", ramp(2, 2, 1), FLOAT)
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o755)


def test_written_files_get_ordinary_permissions(tmp_path):
    mask = os.umask(0o022)
    try:
        images.write_image(tmp_path / "p.png", ramp(2, 2, 1), FLOAT)
    finally:
        os.umask(mask)
    assert (tmp_path / "p.png").stat().st_mode & 0o777 == 0o644
