"""Textures in the language: declarations and their diagnostics, `sample` on both backends in every
wrap × interpolation × level mode, colour conversion of texels, and what reaches the GLSL."""
from __future__ import annotations

import itertools
import json
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from texgraph import manifest, textures
from texgraph.backends import gl, glsl, interp
from texgraph.crosscheck import crosscheck
from texgraph.diagnostics import CompileError
from texgraph.io import color
from texgraph.pipeline import compile_text

from sampling import validate_glsl

TEXTURES = Path(__file__).resolve().parents[1] / "examples" / "textures"
NPOT = TEXTURES / "npot_37x23.png"  # RGBA, every channel varies: NPOT levels 37x23 .. 1x1


def compile_here(src: str, tmp_path: Path, name: str = "t.tg"):
    """Compile ``src`` as the file ``tmp_path/name`` (texture paths are relative to it)."""
    return compile_text(src, str(tmp_path / name))


def diagnostics(src: str, tmp_path: Path):
    with pytest.raises(CompileError) as e:
        compile_here(src, tmp_path)
    return e.value.diagnostics


# ------------------------------------------------------------------------------ declarations

def test_missing_file_is_reported_at_its_declaration(tmp_path):
    (d,) = diagnostics('output o: rgba = sample(t, uv)\n\n  texture t: 2d = "nope.png"\n', tmp_path)
    assert (d.span.line, d.span.col) == (3, 3)
    assert "nope.png" in d.message


def test_corrupt_file_is_reported_at_its_declaration(tmp_path):
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"garbage" * 10)
    (d,) = diagnostics('texture t: 2d = "bad.png"\noutput o: rgba = sample(t, uv)\n', tmp_path)
    assert (d.span.line, d.span.col) == (1, 1)
    assert "bad.png" in d.message


def test_a_bad_kind_is_a_syntax_error_at_the_kind(tmp_path):
    (d,) = diagnostics(f'texture t: 4d = "{NPOT}"\noutput o: rgba = sample(t, uv)\n', tmp_path)
    assert (d.span.line, d.span.col) == (1, 12)
    assert d.message == "unexpected '4', expected a texture kind (1d, 2d, 3d, 2darray or cube)"


def test_a_kind_the_file_cannot_be_is_reported(tmp_path):
    (d,) = diagnostics(f'output o: float = sample(t, uv.x).r\ntexture t: 1d = "{NPOT}"\n', tmp_path)
    assert (d.span.line, d.span.col) == (2, 1)
    assert "one texel high" in d.message


def test_unknown_setting_and_bad_default(tmp_path):
    (d,) = diagnostics(f'texture t: 2d = "{NPOT}" (wrapp: clamp)\noutput o: rgba = sample(t, uv)\n', tmp_path)
    assert (d.span.line, d.span.col, d.message) == (1, len(f'texture t: 2d = "{NPOT}" (') + 1,
                                                     "unknown texture setting 'wrapp'")
    assert "wrap" in d.hint
    (d,) = diagnostics(f'texture t: 2d = "{NPOT}" (filter: cubic)\noutput o: rgba = sample(t, uv)\n', tmp_path)
    assert d.message.startswith("'filter' of a texture is one of nearest, bilinear")


def test_a_texture_is_not_a_value(tmp_path):
    (d,) = diagnostics(f'texture t: 2d = "{NPOT}"\noutput o: rgba = t\n', tmp_path)
    assert (d.span.line, d.span.col, d.message) == (2, 18, "'t' is a texture, not a value")
    assert d.hint == "sample it, e.g. 'sample(t, uv)'"
    (d,) = diagnostics('output o: rgba = sample(uv, uv)\n', tmp_path)
    assert (d.span.line, d.span.col) == (1, 25)
    assert d.message == "'tex' of 'sample' is the name of a texture; got 'uv'"


def test_the_coordinate_has_the_kind_s_width(tmp_path):
    (d,) = diagnostics(f'texture t: 2d = "{NPOT}"\noutput o: rgba = sample(t, position)\n', tmp_path)
    assert d.message.startswith("the coordinate of the 2d texture 't' is vec2")


def test_paths_are_relative_to_the_declaring_file(tmp_path):
    (tmp_path / "img").mkdir()
    (tmp_path / "img" / "a.png").write_bytes(NPOT.read_bytes())
    g = compile_here('texture t: 2d = "img/a.png"\noutput o: rgba = sample(t, uv)\n', tmp_path).graph
    assert g.textures["t"].ref.path == str((tmp_path / "img" / "a.png").resolve())
    assert g.textures["t"].texture.size(0) == (37, 23)


# ------------------------------------------------------------------------------ both backends

WRAPS, FILTERS, MIPS = textures.WRAPS, textures.FILTERS, textures.MIPS


@pytest.mark.parametrize("filt", FILTERS)
def test_every_wrap_and_mip_mode_agrees_across_backends(gl_context, filt):
    """One graph per interpolation, one output per wrap × level mode.  Coordinates run from −1 to
    2 (every wrap's outside) at 4.6 texels per pixel (levels 2 to 3 of 6), rotated so that the
    footprint is not axis-aligned; anisotropy 4 on the trilinear outputs."""
    lines = [f'texture t: 2d = "{NPOT}"', "let q = rotate_uv(uv * 3.0 - 1.0, 0.3)"]
    for wrap, mip in itertools.product(WRAPS, MIPS):
        aniso = 4 if mip == "linear" else 1
        lines.append(f"output {wrap}_{mip}: rgba = sample(t, q, wrap: {wrap}, filter: {filt}, mip: {mip}, "
                     f"aniso: {aniso}, border: #ff000080)")
    graph = compile_text("\n".join(lines) + "\n", str(TEXTURES.parent / "modes.tg")).graph
    report = crosscheck(graph, 20, 20)
    assert report.passed, [o.to_json() for o in report.outputs if not o.passed]
    cpu = interp.evaluate(graph, 20, 20)
    for name, img in cpu.items():
        assert np.isfinite(img).all(), name
    # Each mode matters here: no two wrap modes (or level modes) give the same image.
    for mip in MIPS:
        for a, b in itertools.combinations(WRAPS, 2):
            assert np.abs(cpu[f"{a}_{mip}"] - cpu[f"{b}_{mip}"]).max() > 1e-3, (a, b, mip)
    for wrap in WRAPS:
        for a, b in itertools.combinations(MIPS, 2):
            assert np.abs(cpu[f"{wrap}_{a}"] - cpu[f"{wrap}_{b}"]).max() > 1e-3, (wrap, a, b)


def test_sample_is_textures_sample_at_the_compiler_s_derivatives():
    """The interpreter's `sample` is the engine's definition, at uv with dx(uv) = (1/W, 0) and
    dy(uv) = (0, 1/H) scaled by the coordinate transform: bit for bit."""
    src = f'texture t: 2d = "{NPOT}"\noutput o: rgba = sample(t, uv * 5.0, filter: bicubic, aniso: 2)\n'
    graph = compile_text(src, str(TEXTURES.parent / "d.tg")).graph
    w, h = 16, 12
    got = interp.evaluate(graph, w, h)["o"]
    u = (np.arange(w, dtype=np.float32) + np.float32(0.5)) / np.float32(w)
    v = (np.arange(h, dtype=np.float32)[::-1] + np.float32(0.5)) / np.float32(h)
    uu, vv = np.meshgrid(u, v)
    tex = graph.textures["t"].texture
    s = textures.Sampler("bicubic", "linear", "repeat", 2)
    five = np.float32(5)
    want = textures.sample(tex, s, (uu * five, vv * five), (five / np.float32(w), 0.0),
                           (0.0, five / np.float32(h)))
    assert np.array_equal(got, want)


def test_every_kind_samples_on_both_backends(gl_context):
    src = (f'texture ramp: 1d = "{TEXTURES / "ramp_16x1.png"}" (wrap: mirror)\n'
           f'texture vol: 3d = "{TEXTURES / "slices3.exr"}"\n'
           f'texture layers: 2darray = "{TEXTURES / "slices3.exr"}" (filter: nearest)\n'
           "output a: rgba = sample(ramp, uv.x * 2.5 - 0.7)\n"
           "output b: rgba = sample(vol, (uv * 1.5, uv.x), mip: nearest, wrap: clamp)\n"
           "output c: rgba = sample(layers, (uv * 2.0, uv.y * 3.0 - 0.5), mip: none)\n")
    graph = compile_text(src, str(TEXTURES.parent / "kinds.tg")).graph
    report = crosscheck(graph, 24, 16)
    assert report.passed, [o.to_json() for o in report.outputs if not o.passed]
    validate_glsl(graph)


# ------------------------------------------------------------------------------ colour

def test_a_texel_reaches_the_working_space_on_both_backends(gl_context):
    """The 8-bit sRGB texel (204, 102, 51) through OpenColorIO equals what `sample` returns on the
    interpreter and on GL; as data it is the raw code value over 255."""
    code = oiio.ImageBuf(str(TEXTURES / "one_texel.png")).get_pixels(oiio.UINT8).reshape(-1)[:3]
    encoded = code.astype(np.float32) / 255
    linear = color.convert(encoded[None], "sRGB Encoded Rec.709 (sRGB)", color.WORKING_SPACE)[0]
    src = (f'texture c: 2d = "{TEXTURES / "one_texel.png"}"\n'
           f'texture d: 2d = "{TEXTURES / "one_texel.png"}" (data)\n'
           "output colour: vec3 = sample(c, uv).rgb\noutput raw: vec3 = sample(d, uv).rgb\n")
    graph = compile_text(src, str(TEXTURES.parent / "colour.tg")).graph
    for name, want in (("colour", linear), ("raw", encoded)):
        for backend in (interp.evaluate(graph, 4, 4), gl.render(graph, 4, 4)):
            # float32 RGBA texels read back exactly: only OCIO's float32 rounding is left
            assert np.abs(backend[name] - want).max() <= 4 * 2.0**-24, name
    assert abs(linear[0] - ((204 / 255 + 0.055) / 1.055) ** 2.4) < 1e-6  # the sRGB curve


# ------------------------------------------------------------------------------ GLSL and manifest

def test_only_textures_a_reachable_node_reads_become_samplers(tmp_path):
    src = (f'texture used: 2d = "{NPOT}"\ntexture unused: 3d = "{TEXTURES / "slices3.exr"}"\n'
           f'texture dropped: 2d = "{TEXTURES / "detail.png"}"\n'
           "let never = sample(dropped, uv)\n"
           "output o: rgba = sample(used, uv) * 0.5\n")
    graph = compile_here(src, tmp_path).graph
    for target in glsl.TARGETS:
        prog = glsl.generate(graph, target, standalone=True)
        assert "tg_tex_used" in prog.code and "tg_tex_unused" not in prog.code
        assert "tg_tex_dropped" not in prog.code
        assert "sampler3D" not in prog.code  # no 3D sampler: no ESSL precision for one either
        m = manifest.build(graph, prog, standalone=True)
        (s,) = m["samplers"]
        assert s["name"] == "used" and s["glsl_name"] == "tg_tex_used" and s["kind"] == "2d"
        assert s["file"] == str(NPOT) and s["size"] == [37, 23] and s["levels"] == 6
        assert s["colorspace"] == "sRGB Encoded Rec.709 (sRGB)"
        assert ("binding" in s) == (target == "glsl450")
        json.dumps(m)


def test_glsl450_bindings_and_essl_precision():
    src = (f'texture a: 2d = "{NPOT}"\ntexture b: 3d = "{TEXTURES / "slices3.exr"}"\n'
           f'texture c: 2darray = "{TEXTURES / "slices3.exr"}"\n'
           "output o: rgba = sample(a, uv) + sample(b, (uv, 0.5)) + sample(c, (uv, 2.0))\n")
    graph = compile_text(src, str(TEXTURES.parent / "b.tg")).graph
    code = glsl.generate(graph, "glsl450", standalone=True).code
    assert "layout(set = 0, binding = 2) uniform sampler2D tg_tex_a;" in code
    assert "layout(set = 0, binding = 3) uniform sampler3D tg_tex_b;" in code
    assert "layout(set = 0, binding = 4) uniform sampler2DArray tg_tex_c;" in code
    essl = glsl.generate(graph, "essl300").code
    assert essl.index(textures.glsl.ESSL_PRECISION) < essl.index("uniform sampler3D tg_tex_b;")
    validate_glsl(graph)
