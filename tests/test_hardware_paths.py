"""The hardware fast paths from the language: `sample(..., hardware: true)` (the GL sampler, one
sampler object per distinct state) and `--derivatives hardware` (GLSL dFdx/dFdy/fwidth), their
diagnostics, and their agreement with the definitions on llvmpipe within the documented bounds
(docs/textures.md, docs/crosscheck.md, docs/derivatives.md)."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from texgraph import manifest
from texgraph.backends import gl, glsl, interp
from texgraph.cli import cli
from texgraph.crosscheck import crosscheck
from texgraph.diagnostics import CompileError
from texgraph.pipeline import compile_text
from texgraph.textures import hardware

from sampling import validate_glsl

TEXTURES = Path(__file__).resolve().parents[1] / "examples" / "textures"
NPOT = TEXTURES / "npot_37x23.png"  # RGBA, every channel varies: NPOT levels 37x23 .. 1x1
ROOM = TEXTURES / "room_{face}.png"


def compile_here(src: str, tmp_path: Path, derivatives: str = "analytic"):
    return compile_text(src, str(tmp_path / "t.tg"), derivatives=derivatives).graph


def diagnostic(src: str, tmp_path: Path):
    with pytest.raises(CompileError) as e:
        compile_here(src, tmp_path)
    (d,) = e.value.diagnostics
    return d


# ------------------------------------------------------------------------------ the language
def test_hardware_sample_emits_the_gl_sampler_helper_and_its_own_uniform(tmp_path):
    g = compile_here(f'texture t: 2d = "{NPOT}"\n'
                     "output a: rgba = sample(t, uv, hardware: true)\n"
                     "output b: rgba = sample(t, uv * 2.0, hardware: true, filter: nearest)\n"
                     "output c: rgba = sample(t, uv * 3.0, hardware: true)\n"
                     "output d: rgba = sample(t, uv)\n", tmp_path)
    code = glsl.generate(g).code
    # one uniform per distinct state (a and c share one), numbered by first use; the explicit one
    assert "uniform sampler2D tg_tex_t;\nuniform sampler2D tg_texhw0_t;\nuniform sampler2D tg_texhw1_t;\n" in code
    assert "tg_texhw2_t" not in code
    assert code.count("tg_texture_hw_2d(tg_texhw0_t,") == 2 and "tg_texture_hw_2d(tg_texhw1_t," in code
    assert "tg_texture_sample_2d(tg_tex_t," in code
    slots = glsl.Emitter(g).slots()
    assert [(s.glsl_name, s.hardware.filter if s.hardware else None) for s in slots] == [
        ("tg_tex_t", None), ("tg_texhw0_t", "bilinear"), ("tg_texhw1_t", "nearest")]
    validate_glsl(g)


def test_the_manifest_lists_each_hardware_uniform_with_its_state(tmp_path):
    g = compile_here(f'texture t: 2d = "{NPOT}"\n'
                     "output a: rgba = sample(t, uv, hardware: true, wrap: (mirror, border), aniso: 4, mip: nearest)\n",
                     tmp_path)
    m = manifest.build(g, glsl.generate(g, "glsl450"), False)
    (s,) = m["samplers"]
    assert s["glsl_name"] == "tg_texhw0_t" and s["binding"] == 2
    assert s["hardware"] == {"filter": "bilinear", "mip": "nearest", "wrap": ["mirror", "border"],
                             "anisotropy": 4, "border": [0.0, 0.0, 0.0, 0.0]}


def test_a_declaration_flag_makes_hardware_the_default(tmp_path):
    g = compile_here(f'texture t: 2d = "{NPOT}" (hardware, filter: nearest)\n'
                     "output a: rgba = sample(t, uv)\noutput b: rgba = sample(t, uv, hardware: false)\n", tmp_path)
    assert [s.glsl_name for s in glsl.Emitter(g).slots()] == ["tg_tex_t", "tg_texhw0_t"]


def test_an_interpolation_the_hardware_lacks_is_reported_at_the_filter(tmp_path):
    d = diagnostic(f'texture t: 2d = "{NPOT}"\noutput a: rgba = sample(t, uv, filter: bicubic, hardware: true)\n',
                   tmp_path)
    assert (d.span.line, d.span.col) == (2, 40)  # at bicubic
    assert d.message.startswith("the hardware sampler has no 'bicubic' interpolation; it has nearest and bilinear")
    # from the declaration's default: at the call
    d = diagnostic(f'texture t: 2d = "{NPOT}" (filter: sharp)\noutput a: rgba = sample(t, uv, hardware: true)\n',
                   tmp_path)
    assert (d.span.line, d.span.col) == (2, 18) and "'sharp'" in d.message


def test_hardware_is_a_constant_bool(tmp_path):
    d = diagnostic(f'texture t: 2d = "{NPOT}"\nparam h: float = 1\noutput a: rgba = sample(t, uv, hardware: h > 0)\n',
                   tmp_path)
    assert d.message == "'hardware' of 'sample' must be a constant" and (d.span.line, d.span.col) == (3, 42)


def test_clamp_to_border_in_hardware_is_refused_under_essl300(tmp_path):
    g = compile_here(f'texture t: 2d = "{NPOT}"\noutput a: rgba = sample(t, uv, wrap: (repeat, border), hardware: true)\n',
                     tmp_path)
    glsl.generate(g, "glsl330")
    with pytest.raises(CompileError) as e:
        glsl.generate(g, "essl300")
    (d,) = e.value.diagnostics
    assert "no clamp to border under essl300" in d.message and (d.span.line, d.span.col) == (2, 18)


def test_the_interpreter_evaluates_the_explicit_definition(tmp_path):
    g = compile_here(f'texture t: 2d = "{NPOT}"\noutput a: rgba = sample(t, uv * 1.7 - 0.3, hardware: true)\n'
                     "output b: rgba = sample(t, uv * 1.7 - 0.3)\n", tmp_path)
    out = interp.evaluate(g, 19, 13)
    assert np.array_equal(out["a"], out["b"])


# ------------------------------------------------------------------------------ on llvmpipe
MODES = [f"filter: {f}, mip: {m}, wrap: {w}" for f, m, w in [
    ("nearest", "none", "repeat"), ("bilinear", "none", "mirror"), ("bilinear", "nearest", "(clamp, border)"),
    ("bilinear", "linear", "border"), ("nearest", "linear", "(mirror, repeat)")]]


def test_hardware_samples_pass_crosscheck(gl_context, tmp_path):
    lines = [f'texture t: 2d = "{NPOT}"', "let p = (uv - 0.5) * (2.3, 1.9) + 0.5",
             "let q = (uv.x * 3.0 - 1.0, 0.2 + 0.8 * uv.y) / (0.3 + uv.y)"]  # minified toward the top
    for i, mode in enumerate(MODES):
        lines.append(f"output m{i}: rgba = sample(t, p, {mode}, border: (1, 0.5, 0, 1), hardware: true)")
        lines.append(f"output q{i}: rgba = sample(t, q, {mode}, hardware: true)")
    g = compile_here("\n".join(lines) + "\n", tmp_path)
    report = crosscheck(g, 48, 40)
    assert report.passed, [o.to_json() for o in report.outputs if not o.passed]
    # the bilinear rows really are within the sub-texel bound, not merely the range of the texels
    for o in report.outputs:
        if o.name in ("m1", "q1"):
            assert o.tolerance < 0.01


def test_anisotropic_and_cube_hardware_samples_pass_crosscheck(gl_context, tmp_path):
    # llvmpipe's anisotropic filter is EWA-like, not texgraph's N taps: the bound is the texels'
    # range R, which two weighted means of the same texels (non-negative weights summing to 1)
    # cannot exceed (texgraph/textures/hardware.py); a cube map's seams cross faces.
    g = compile_here(f'texture t: 2d = "{NPOT}"\ntexture room: cube = "{ROOM}"\n'
                     "let q = (uv.x * 3.0 - 1.0, 0.2 + 0.8 * uv.y) / (0.3 + uv.y)\n"
                     "output a: rgba = sample(t, q, aniso: 8, hardware: true)\n"
                     "output c: rgba = sample(room, (uv.x * 2.0 - 1.0, 0.6, uv.y * 2.0 - 1.0), hardware: true)\n"
                     "output n: rgba = sample(room, (0.7, uv.x * 2.0 - 1.0, uv.y * 2.0 - 1.0), filter: nearest, "
                     "mip: nearest, hardware: true)\n", tmp_path)
    report = crosscheck(g, 32, 32)
    assert report.passed, [o.to_json() for o in report.outputs if not o.passed]
    assert glsl.Emitter(g).slots()[1].glsl_type == "samplerCube"


def test_one_texture_read_with_two_states_and_explicitly_at_once(gl_context, tmp_path):
    # GL 3.3 keeps sampler state on the texture unless sampler objects are bound: each state here
    # has its own, so nearest stays nearest beside bilinear on the same texture.
    g = compile_here(f'texture t: 2d = "{NPOT}"\nlet p = uv * 1.3 - 0.15\n'
                     "output n: rgba = sample(t, p, filter: nearest, mip: none, wrap: clamp, hardware: true)\n"
                     "output b: rgba = sample(t, p, filter: bilinear, mip: none, wrap: repeat, hardware: true)\n"
                     "output e: rgba = sample(t, p, filter: bicubic, mip: none)\n", tmp_path)
    out, ref = gl.render(g, 40, 30), interp.evaluate(g, 40, 30)
    assert np.array_equal(out["n"], ref["n"])  # llvmpipe's nearest picks the texel the definition does
    assert np.abs(out["b"] - ref["b"]).max() < 1e-6  # float32 sub-texel weights for float textures
    assert np.abs(out["e"] - ref["e"]).max() < 1e-5
    assert np.abs(out["n"] - out["b"]).max() > 0.1


def _shifted(monkeypatch, texels: float, width: int) -> None:
    """Move every hardware lookup by ``texels`` texels along u on GL only: a bilinear weight off by
    that much (a test of the gate, not of a driver)."""
    real = gl.generate

    def generate(graph, target="glsl330", standalone=False):
        program = real(graph, target, standalone)
        code = program.code.replace("return textureGrad(t, p,", f"return textureGrad(t, p + vec2({texels / width!r}, 0.0),")
        assert code != program.code
        return glsl.GlslProgram(code, program.target, program.outputs, program.helpers)

    monkeypatch.setattr(gl, "generate", generate)


@pytest.mark.parametrize("texels, passes", [(2.0**-10, True), (2.0**-6, False)])
def test_the_gate_fails_when_a_weight_moves_beyond_the_bound(gl_context, tmp_path, monkeypatch, texels, passes):
    # The bound is 2^-9·(1 + 2^-7)·(D_u + D_v), D the largest step between neighbouring taps: a
    # weight off by half of 2^-9 stays inside it; one off by 2^-6 (8 sub-texel steps) moves the
    # value by 2^-6·|Δ texel|, beyond it wherever a step is more than an eighth of D_u + D_v.
    src = f'texture t: 2d = "{NPOT}"\noutput b: rgba = sample(t, uv * 1.1, mip: none, hardware: true)\n'
    g = compile_here(src, tmp_path)
    _shifted(monkeypatch, texels, 37)
    report = crosscheck(g, 64, 48)
    assert report.passed == passes, [o.to_json() for o in report.outputs]


def test_the_sub_texel_bound_is_the_largest_neighbour_step(tmp_path):
    from texgraph.textures import Sampler, Texture

    a = np.zeros((2, 3, 1), dtype=np.float32)
    a[0] = [[0.0], [0.25], [1.0]]  # u steps 0.25, 0.75; last to first 1.0 (repeat)
    a[1] = [[0.5], [0.25], [0.0]]  # v steps 0.5, 0, 1.0 (and under repeat the same pairs back)
    tex = Texture.from_array(a)
    assert hardware.neighbour_steps(tex, Sampler(mip="none", wrap="clamp")) == [0.75, 1.0]
    assert hardware.neighbour_steps(tex, Sampler(mip="none", wrap="repeat")) == [1.0, 1.0]
    assert hardware.neighbour_steps(tex, Sampler(mip="none", wrap="border", border=(2.0, 0, 0, 0))) == [2.0, 2.0]


# ------------------------------------------------------------------------------ hardware derivatives
DERIV = ("output fx: float = dx(uv.x * uv.x * 3.0)\noutput fy: float = dy(uv.y * uv.y * 3.0)\n"
         "output fxy: float = dy(uv.x * uv.y * 5.0)\noutput fw: float = filterwidth(uv.x * 2.0 - uv.y * 3.0)\n")


def test_hardware_derivatives_emit_dfdx_dfdy_fwidth(tmp_path):
    g = compile_here(DERIV, tmp_path, derivatives="hardware")
    code = glsl.generate(g).code
    assert "dFdx(" in code and "dFdy(" in code and "fwidth(" in code and "tg_in_uv_dx" not in code
    validate_glsl(g)
    with pytest.raises(RuntimeError, match="hardware derivative"):
        interp.evaluate(g, 4, 4)


def test_hardware_derivatives_on_llvmpipe_differ_by_the_second_order_term(gl_context, tmp_path):
    # A difference across a 2x2 quad is forward for one pixel of a pair and backward for the
    # other: f(x ± h) − f(x) = ±(f'h + f''h²/2 ± ...), so for a quadratic the error is exactly
    # ½|f''|h², alternating in sign.  A coarse derivative (one row's difference for the quad, which
    # GLSL allows) adds |∂²f/∂x∂y|·h_x·h_y; llvmpipe differences each row (fine), so fxy is exact.
    # Same sign for dy: dFdy points up, toward increasing gl_FragCoord.y, as texgraph's dy does.
    W, H = 32, 24
    hw = gl.render(compile_here(DERIV, tmp_path, derivatives="hardware"), W, H)
    ref = interp.evaluate(compile_here(DERIV, tmp_path), W, H)
    def rounding(largest: float) -> float:
        # each value f is two or three correctly rounded operations from uv (llvmpipe divides
        # gl_FragCoord by the resolution exactly): within 3·2^-24·|f|; a difference has two
        return 6 * 2.0**-24 * largest

    for name, second in (("fx", 6.0 / W**2), ("fy", 6.0 / H**2)):
        err = (hw[name] - ref[name])[..., 0]
        assert np.abs(np.abs(err) - second / 2).max() <= rounding(3.0), name
    assert np.abs(hw["fxy"] - ref["fxy"]).max() <= 5.0 / (W * H)  # the coarse bound
    assert np.abs(hw["fxy"] - ref["fxy"]).max() <= rounding(5.0)  # llvmpipe: fine
    assert np.abs(hw["fw"] - ref["fw"]).max() <= 2 * rounding(3.0)  # linear: the differences are the derivatives


def test_a_hardware_footprint_samples_as_the_analytic_one_on_an_affine_mapping(gl_context, tmp_path):
    # For an affine coordinate the quad difference is the derivative (up to rounding), so the
    # level a lookup picks, and the lookup, agree with the analytic footprint's.
    src = f'texture t: 2d = "{NPOT}"\noutput a: rgba = sample(t, uv * 7.0 + 0.3, filter: nearest, mip: nearest)\n'
    hw = gl.render(compile_here(src, tmp_path, derivatives="hardware"), 24, 20)
    ref = gl.render(compile_here(src, tmp_path), 24, 20)
    assert np.array_equal(hw["a"], ref["a"])


def test_the_command_line_option(tmp_path):
    (tmp_path / "d.tg").write_text(DERIV)
    r = CliRunner().invoke(cli, ["compile", str(tmp_path / "d.tg"), "--derivatives", "hardware"])
    assert r.exit_code == 0 and "dFdy(" in r.stdout
    out = tmp_path / "fx.exr"
    r = CliRunner().invoke(cli, ["render", str(tmp_path / "d.tg"), "--output", "fx", "-o", str(out),
                                 "--size", "8x8", "--derivatives", "hardware"])
    assert r.exit_code == 0
    assert "warning: --derivatives hardware applies to --backend gl; the cpu backend computes" in r.stderr
    r = CliRunner().invoke(cli, ["compile", str(tmp_path / "d.tg"), "--derivatives", "quads"])
    assert r.exit_code == 1 and "'quads' is not one of 'analytic', 'hardware'" in r.stderr


def test_llvmpipes_level_of_detail_is_within_the_bound(gl_context):
    # A 64x64 texture whose level k holds the value k everywhere: a hardware trilinear lookup
    # returns llvmpipe's λ itself.  It takes log2 of ρ² as exponent + (mantissa − 1), a chord of
    # log2 on [1, 2): off by at most ½·max(log2 m − (m − 1)) = ½(1 − 1/ln 2 − log2 ln 2) = 0.04304
    # (at m = 1/ln 2), always low.  LOD_ERROR adds 2^-8 for GPUs' 8 fractional LOD bits.
    from texgraph.textures import Sampler, Texture
    from texgraph.backends import gltextures as texgl

    n = 64
    tex = Texture.with_levels("2d", tuple(np.full((1, n >> k, n >> k, 1), float(k), np.float32) for k in range(7)))
    r = np.random.default_rng(3)
    m = 4096
    rho, angle = 2.0 ** np.linspace(0, 6, m), r.uniform(0, 2 * np.pi, m)
    dx = [rho * np.cos(angle) / n, rho * np.sin(angle) / n]
    dy = [-0.5 * rho * np.sin(angle) / n, 0.5 * rho * np.cos(angle) / n]
    lam = texgl.sample_gl(tex, Sampler("bilinear", "linear"), [r.random(m), r.random(m)], dx, dy, hardware=True)[:, 0]
    err = lam - np.log2(rho)
    chord = 0.5 * (1 - 1 / np.log(2) - np.log2(np.log(2)))
    assert -chord - 1e-6 <= err.min() and err.max() <= 1e-6
    assert err.min() < -0.99 * chord  # the bound is reached: it is llvmpipe's rule, not a guess
    assert chord <= hardware.LOD_ERROR - 2.0**-8


@pytest.mark.parametrize("decl, coord", [
    ('1d = "ramp_16x1.png"', "uv.x * 1.3 - 0.1"),
    ('3d = "slices3.exr"', "(uv.x * 1.2, uv.y, 0.4 + 0.3 * uv.x)"),
    ('2darray = "atlas_tiles.tif"', "(uv * 1.5, floor(uv.x * 4.0))")])
def test_every_kind_samples_in_hardware(gl_context, tmp_path, decl, coord):
    name, _, path = decl.partition(" = ")
    src = (f'texture t: {name} = "{TEXTURES / path[1:-1]}"\n'
           f"output a: rgba = sample(t, {coord}, mip: none, wrap: mirror, hardware: true)\n"
           f"output b: rgba = sample(t, {coord}, filter: nearest, mip: linear, hardware: true)\n")
    report = crosscheck(compile_here(src, tmp_path), 24, 20)
    assert report.passed, [o.to_json() for o in report.outputs if not o.passed]
