"""Generated names never collide: a source name of any kind, however it is spelt, mangles to an
identifier no helper, built-in or other generated name has (texgraph/glsl/names.py).

The class, not the instances: every GLSL helper's own name (and every word of it) is tried as a
texture, a param and an output, through every target and glslangValidator, and on GL.
"""
from __future__ import annotations

from pathlib import Path

import pytest
from sampling import validate_glsl

from texgraph.crosscheck import crosscheck
from texgraph.glsl import library, names
from texgraph.inputs import ALL_INPUTS
from texgraph.pipeline import compile_text

TEXTURE = Path(__file__).resolve().parents[1] / "examples" / "textures" / "checker.png"
# The names that once broke GLSL as textures (tg_tex_<name> was a helper), and every helper's
# name and the words in it, each a source name a user may write.
ONCE_BROKEN = ["sample_2d", "lod", "wrap", "axis", "reduce", "deriv", "taps", "radial", "level_2d", "mip_2d"]
HELPERS = sorted({key[0] for key in library()})
# (built-in inputs such as 'normal' are refused with a diagnostic of their own, not mangled)
CANDIDATES = sorted((set(ONCE_BROKEN) | set(HELPERS) |
                     {w for h in HELPERS for w in h.split("_") if w[:1].isalpha()} |
                     {h.split("_", 1)[1] for h in HELPERS if "_" in h and h.split("_", 1)[1][:1].isalpha()})
                    - set(ALL_INPUTS))


def _program(chosen: list[str]) -> str:
    lines = []
    for i, n in enumerate(chosen):
        lines.append(f'texture {n}: 2d = "{TEXTURE}"')
        lines.append(f"param {n}_k: float = {i}")
    terms = " + ".join(f"sample({n}, uv).r * {n}_k + sample({n}, uv * 2, hardware: true, filter: bilinear).g"
                       for n in chosen)
    lines.append(f"output {chosen[0]}_out: float = {terms}")
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize("start", range(0, len(CANDIDATES), 6))
def test_names_like_helpers_compile_to_valid_glsl_on_every_target(start):
    chosen = CANDIDATES[start:start + 6]  # six textures per program: twelve sampler uniforms
    validate_glsl(compile_text(_program(chosen), "names.tg").graph)


def test_a_texture_named_like_a_helper_renders_on_gl(gl_context):
    g = compile_text(_program(["sample_2d", "lod"]), "names.tg").graph
    assert crosscheck(g, 16, 16).passed


@pytest.mark.parametrize("helper", ["tex_x", "p_q", "in_a", "out_b", "frag_c", "gbuf_d", "texhw", "texhw0_e",
                                    "resolution", "a__b", "tex"])
def test_a_helper_named_like_a_mangled_kind_is_refused(helper):
    with pytest.raises(ValueError):
        names.check_helper_name(helper)


def test_helper_names_outside_the_kinds_are_accepted():
    for ok in ("texture_wrap", "perlin", "inverse", "pcg3d", "output_x"[1:]):
        names.check_helper_name(ok)


def test_mangled_kinds_differ_before_any_name_begins():
    # For two kinds, neither mangled prefix is a prefix of the other: names of two kinds never meet.
    prefixes = [names.mangled(k, "") for k in names.KINDS if k != "hardware_texture"] + [names.PREFIX + "texhw0_"]
    for a in prefixes:
        for b in prefixes:
            assert a == b or not b.startswith(a), (a, b)


@pytest.mark.parametrize("target,limit", [("glsl330", 8), ("glsl450", 8), ("essl300", 8)])
def test_a_standalone_shader_has_no_more_outputs_than_gpus_have_draw_buffers(target, limit):
    from texgraph.backends import glsl
    from texgraph.diagnostics import CompileError

    def graph(n: int):
        return compile_text("".join(f"output o{i}: float = uv.x * {i + 1}\n" for i in range(n)), "outs.tg").graph

    assert glsl.generate(graph(limit), target, standalone=True).code  # at the limit: fine
    with pytest.raises(CompileError, match=f"writes at most {limit} outputs"):
        glsl.generate(graph(limit + 1), target, standalone=True)
    assert glsl.generate(graph(limit + 1), target).code  # the function form has no such limit


def test_many_outputs_render_on_gl_in_passes(gl_context):
    from texgraph.backends import gl

    g = compile_text("".join(f"output o{i}: float = uv.x * {i + 1}\n" for i in range(19)), "outs.tg").graph
    out = gl.render(g, 4, 2)
    assert sorted(out) == sorted(g.outputs) and abs(float(out["o18"][0, 0, 0]) - 19 * 0.125) < 1e-6
