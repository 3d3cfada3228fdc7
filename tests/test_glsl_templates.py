"""The anisotropic tap loop is written once, on both sides: every texture kind's GLSL sampling
helpers are instantiations of one template over the kinds' cases (texgraph/glsl/__init__.py,
``//! case``), no .glsl file spells a kind's copy, and the numpy samplers share one loop.  Also the
helper library's case mechanism itself, on small sources."""
from __future__ import annotations

import re
from importlib import resources
from pathlib import Path

import pytest

from texgraph import glsl as helper_library
from texgraph.glsl import library, parse
from texgraph.textures import glsl as texglsl

KINDS = ("2d", "2darray", "3d", "cube")
SOURCES = {f.name: f.read_text(encoding="utf-8") for f in resources.files(helper_library).iterdir()
           if f.name.endswith(".glsl")}
ALL_GLSL = "\n".join(SOURCES.values())
TEXTURES = Path(helper_library.__file__).resolve().parents[1] / "textures"

# template -> the kinds it covers (3d filters a level over three axes: texture_level_3d is its own)
TEMPLATES = {"texture_sample": KINDS, "texture_level": ("2d", "2darray", "cube"), "texture_texel": ("2d", "2darray")}


@pytest.mark.parametrize("template", sorted(TEMPLATES))
def test_each_kind_s_helper_is_an_instantiation_of_one_template(template):
    lib = library()
    for kind in TEMPLATES[template]:
        h = lib[(f"{template}_{kind}", None)]
        assert h.template == template, f"{template}_{kind} is not generated from the {template} template"
        assert f"tg_{template}_{kind}(" in h.text and "$" not in h.text


@pytest.mark.parametrize("template", sorted(TEMPLATES))
def test_no_glsl_file_spells_out_a_kind_s_copy(template):
    # A kind-specific definition written literally (a second copy of the loop) fails here.
    for name, text in SOURCES.items():
        for kind in TEMPLATES[template]:
            assert not re.search(rf"^\w+ tg_{template}_{kind}\(", text, re.M), \
                f"{name} defines tg_{template}_{kind} literally; make it a case of the {template} template"
    assert len(re.findall(rf"^vec4 tg_{template}_\$F\(", ALL_GLSL, re.M)) == 1


def test_the_anisotropic_loop_is_written_once_in_glsl():
    calls = {"tg_texture_taps(": 1, "tg_texture_lod(": 1, "for (int k = 1; k <= n; ++k)": 1,
             "acc / float(n)": 1}
    for text, count in calls.items():
        found = ALL_GLSL.count(text) - len(re.findall(rf"^\w+ {re.escape(text)}", ALL_GLSL, re.M))
        assert found == count, f"{text!r} appears {found} times in the GLSL sources"
    assert not any(key[0].startswith("texture_mip") for key in library())


def test_the_anisotropic_loop_is_written_once_in_numpy():
    sampling = (TEXTURES / "sampling.py").read_text(encoding="utf-8")
    cube = (TEXTURES / "cube.py").read_text(encoding="utf-8")
    both = sampling + cube
    # the loop's pieces once each; its one function called by each sampler (2D and the others, cube)
    for call, count in (("anisotropic_taps(", 1), ("select_levels(", 1), ("range(1, sampler.anisotropy + 1)", 1),
                        ("filter_taps(", 2)):
        uses = both.count(call) - len(re.findall(rf"^def {re.escape(call)}", both, re.M))
        assert uses == count, f"{call!r} is used {uses} times in textures/sampling.py and cube.py"
    assert "select_levels" not in cube and "anisotropic_taps" not in cube and "def _mip" not in both


@pytest.mark.parametrize("kind", ["1d", "2d", "2darray", "3d", "cube"])
def test_a_kind_emits_only_its_own_helpers(kind):
    code = texglsl.source(texglsl.helper(kind))
    suffix = {"1d": "2d"}.get(kind, kind)
    defined = set(re.findall(r"^\w+ tg_(texture_(?:sample|level|texel|mip)_\w+)\(", code, re.M))
    assert defined <= {f"texture_sample_{suffix}", f"texture_level_{suffix}", f"texture_texel_{suffix}"}
    assert f"texture_sample_{suffix}" in defined and f"texture_level_{suffix}" in defined
    assert "$" not in code and ("tg_cube_face" in code) == (kind == "cube")


def test_every_instantiation_is_complete():
    for (name, _variant), h in library().items():
        if h.template is not None:
            assert not re.search(r"\$[a-zF]", h.text), name
            for dep, t in h.needs:
                assert "$" not in dep and "$" not in (t or ""), (name, dep)


# ---- the mechanism

CASES = """\
//! case one needs h_a
// documentation, not text
//! $ty vec2
//! $body
    x = tg_h_a(x);
    x *= 2.0;
//! $empty
//! case two
//! $ty float
//! $body
    x += 1.0;
//! $empty
"""


def _lib(template: str) -> dict:
    return parse([CASES, "//! helper h_a\nfloat tg_h_a(float x) { return x; }\n//! helper h_b\n" + template])


def test_a_template_over_cases_substitutes_each_case_s_parameters():
    lib = _lib("//! helper t over one two needs h_b\n$ty tg_t_$F($ty x) {\n    $empty\n    $body\n    return x;\n}\n")
    one, two = lib[("t_one", None)], lib[("t_two", None)]
    assert one.text == "vec2 tg_t_one(vec2 x) {\n    x = tg_h_a(x);\n    x *= 2.0;\n    return x;\n}\n"
    assert two.text == "float tg_t_two(float x) {\n    x += 1.0;\n    return x;\n}\n"
    # a case's needs go with the instantiations whose text calls them; no case is a helper
    assert one.needs == (("h_b", None), ("h_a", None)) and two.needs == (("h_b", None),)
    assert one.template == two.template == "t" and ("one", None) not in lib


def test_parameters_reach_the_needs():
    lib = _lib("//! helper t over one needs dep:$ty\n$ty tg_t_$F($ty x) { return x; }\n")
    assert lib[("t_one", None)].needs == (("dep", "vec2"),)


def test_a_parameter_the_case_lacks_is_refused():
    with pytest.raises(ValueError, match=r"t over one: the case gives no \$extra"):
        _lib("//! helper t over one two\n$ty tg_t_$F($ty x) { $extra return x; }\n")


def test_a_block_parameter_inline_is_refused():
    with pytest.raises(ValueError, match="several lines"):
        _lib("//! helper t over one\nvoid tg_t_$F() { $body }\n")


def test_a_parameter_outside_a_case_is_refused():
    with pytest.raises(ValueError, match="outside an instantiation"):
        _lib("//! helper t\nvoid tg_t() { $body }\n")


def test_members_that_are_helpers_keep_their_meaning():
    lib = parse(["//! helper n\nfloat tg_n(vec3 p) { return p.x; }\n"
                 "//! helper loop over n\nfloat tg_loop_$F(vec3 p) { return tg_$F(p); }\n"])
    assert lib[("loop_n", None)].needs == (("n", None),)
    assert lib[("loop_n", None)].text == "float tg_loop_n(vec3 p) { return tg_n(p); }\n"


def test_a_case_defined_twice_is_refused():
    with pytest.raises(ValueError, match="case one defined twice"):
        parse([CASES, "//! case one\n//! $ty int\n"])
