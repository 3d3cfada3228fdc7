"""The --reflect manifest (texgraph/manifest.py): content, pruning, and std140 offsets checked by
hand and against glslang's own reflection of the generated Vulkan GLSL."""
from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import jsonschema
import pytest

from texgraph import __version__, manifest
from texgraph.backends.glsl import generate
from texgraph.pipeline import compile_text
from texgraph.types import BOOL, FLOAT, INT, VEC2, VEC3, VEC4

SOURCE = """
param scale: float = 4.0 in [0.5, 32]
param tint: color = #ff0000
param off: vec2 = (0.1, 0.2)
param unused: float = 1.0
param n: int = 3 in [1, 8]
output h: float = smoothstep(0.2, 0.8, 0.5 + 0.5 * sin(position.x * scale * n))
output alb: color = mix(tint, #ffffff, h)
output v: vec2 = fract(uv + off)
"""


def build(source: str = SOURCE, target: str = "glsl330", outputs=None, standalone: bool = False) -> dict:
    graph = compile_text(source, "dir/m.tg", outputs=outputs).graph
    return manifest.build(graph, generate(graph, target, standalone), standalone)


@pytest.mark.parametrize("types, offsets, size", [
    # float at 0; vec3 aligns to 16 and ends at 28; vec2 aligns to 8 -> 32, ends 40; vec4 -> 48; int -> 64.
    ([FLOAT, VEC3, VEC2, VEC4, INT], [0, 16, 32, 48, 64], 68),
    # A scalar packs into the last 4 bytes of a vec3's 16.
    ([VEC3, FLOAT], [0, 12], 16),
    ([VEC2, VEC3, FLOAT, VEC2], [0, 16, 28, 32], 40),
    ([BOOL, INT, FLOAT, VEC4], [0, 4, 8, 16], 32),
    ([FLOAT, VEC2], [0, 8], 16),
    ([INT, VEC3, VEC3], [0, 16, 32], 44),
])
def test_std140_offsets_by_hand(types, offsets, size):
    assert manifest.std140_layout(types) == (offsets, size)


def _glslang_reflection(code: str, tmp_path) -> tuple[dict[str, int], int]:
    validator = shutil.which("glslangValidator")
    assert validator, "glslangValidator is needed (Debian: glslang-tools)"
    shader = tmp_path / "m.frag"
    shader.write_text(code)
    r = subprocess.run([validator, "-V", "-q", "-S", "frag", str(shader), "-o", str(tmp_path / "m.spv")],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr
    offsets = {m[0]: int(m[1]) for m in re.findall(r"^(tg_p_\w+): offset (\d+),", r.stdout, re.M)}
    size = int(re.search(r"^TgParams: offset -1, type \w+, size (\d+),", r.stdout, re.M).group(1))
    return offsets, size


@pytest.mark.parametrize("decls", [
    ["a: float = 1", "b: vec3 = (1, 2, 3)", "c: vec2 = (1, 2)", "d: vec4 = (1, 2, 3, 4)", "e: int = 1"],
    ["a: vec3 = (1, 2, 3)", "b: float = 1", "c: int = 2", "d: vec2 = (1, 2)", "e: color = #808080"],
    ["a: vec2 = (1, 2)", "b: float = 1", "c: vec3 = (1, 2, 3)", "d: float = 2", "e: rgba = #80808080"],
])
def test_std140_offsets_agree_with_glslang(decls, tmp_path):
    # Read every param, so each one is a member of the block.
    reads = {"float": "{}", "int": "float({})"}
    terms = [reads.get(d.split(":")[1].split("=")[0].strip(), "{}.x").format(d.split(":")[0]) for d in decls]
    source = "".join(f"param {d}\n" for d in decls) + f"output o: float = {' + '.join(terms)}\n"
    m = build(source, "glsl450", standalone=True)
    graph = compile_text(source, "m.tg").graph
    code = generate(graph, "glsl450", standalone=True).code
    offsets, size = _glslang_reflection(code, tmp_path)
    assert {u["glsl_name"]: u["offset"] for u in m["uniforms"]} == offsets
    assert m["uniform_block"]["size"] == size
    assert all(u["set"] == 0 and u["binding"] == 0 for u in m["uniforms"])


def test_manifest_content():
    m = build()
    assert m["texgraph"] == __version__
    assert m["manifest_version"] == 1 and m["$schema"] == manifest.SCHEMA_ID
    assert m["target"] == "glsl330"
    assert m["source"] == "m.tg"
    assert m["glsl"] == {"form": "function", "version": "#version 330 core", "prelude": ["#version 330 core"]}
    assert m["samplers"] == []
    by_name = {u["name"]: u for u in m["uniforms"]}
    assert list(by_name) == ["scale", "tint", "off", "n"]  # declaration order; 'unused' is not read
    assert by_name["scale"] == {"name": "scale", "glsl_name": "tg_p_scale", "type": "float",
                                "glsl_type": "float", "default": 4.0, "range": [0.5, 32.0]}
    assert by_name["tint"]["type"] == "color" and by_name["tint"]["glsl_type"] == "vec3"
    assert by_name["tint"]["default"] == [1.0, 0.0, 0.0]  # #ff0000 in the linear working space
    assert by_name["tint"]["colorspace"] == "Linear Rec.709 (sRGB)"
    assert by_name["n"]["default"] == 3 and by_name["n"]["glsl_type"] == "int"
    assert by_name["off"]["range"] is None
    assert "set" not in by_name["scale"] and "uniform_block" not in m  # glsl330: plain uniforms
    assert m["outputs"] == [
        {"name": "h", "type": "float", "glsl_type": "float", "function": "tg_out_h", "inputs": ["position"]},
        {"name": "alb", "type": "color", "glsl_type": "vec3", "function": "tg_out_alb", "inputs": ["position"]},
        {"name": "v", "type": "vec2", "glsl_type": "vec2", "function": "tg_out_v", "inputs": ["uv"]},
    ]
    assert [i["name"] for i in m["inputs"]] == ["uv", "position"]
    assert all(i["description"] for i in m["inputs"])
    assert m["helpers"] == {"smoothstep": ["smoothstep"]}
    assert "standalone" not in m


def test_manifest_names_are_those_in_the_code():
    graph = compile_text(SOURCE, "m.tg").graph
    for target in ("glsl330", "glsl450", "essl300"):
        program = generate(graph, target, standalone=True)
        m = manifest.build(graph, program, standalone=True)
        for u in m["uniforms"]:
            assert re.search(rf"\b{u['glsl_type']} {u['glsl_name']};", program.code)
        for o in m["outputs"]:
            assert f"{o['glsl_type']} {o['function']}(" in program.code
        for f in m["standalone"]["fragment_outputs"]:
            assert f"layout(location = {f['location']}) out vec4 {f['glsl_name']};" in program.code
        assert "vec2 tg_resolution;" in program.code


def test_only_requested_outputs_and_what_they_read():
    m = build(outputs=["v"])
    assert [o["name"] for o in m["outputs"]] == ["v"]
    assert [u["name"] for u in m["uniforms"]] == ["off"]
    assert [i["name"] for i in m["inputs"]] == ["uv"]
    assert "helpers" not in m


def test_glsl450_block_and_standalone_bindings():
    m = build(target="glsl450", standalone=True)
    assert m["uniform_block"] == {"name": "TgParams", "set": 0, "binding": 0, "layout": "std140", "size": 44}
    assert [(u["name"], u["offset"]) for u in m["uniforms"]] == [("scale", 0), ("tint", 16), ("off", 32), ("n", 40)]
    assert m["standalone"]["resolution"] == {"glsl_name": "tg_resolution", "glsl_type": "vec2", "set": 0,
                                             "binding": 1, "block": "TgBake", "offset": 0}
    assert [f["output"] for f in m["standalone"]["fragment_outputs"]] == ["h", "alb", "v"]


def test_no_params_no_block():
    m = build("output o: float = uv.x\n", "glsl450")
    assert m["uniforms"] == [] and "uniform_block" not in m


def test_dumps_is_stable_json():
    text = manifest.dumps(build())
    assert text == manifest.dumps(build())
    assert json.loads(text) == build()
    assert text.endswith("\n")


# ---- the host contract (docs/embedding.md) and its JSON Schema

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"


@pytest.fixture(scope="module")
def schema() -> dict:
    s = json.loads((ROOT / "texgraph" / "schema" / "manifest-v1.json").read_text())
    jsonschema.Draft202012Validator.check_schema(s)
    return s


TEXTURED = f"""
texture label: 2d = "{EXAMPLES / 'textures' / 'npot_37x23.png'}"
texture grain: 2d = "{EXAMPLES / 'textures' / 'detail.png'}" (data)
texture room: cube = "{EXAMPLES / 'textures' / 'room_'}{{face}}.png"
texture layers: 2darray = "{EXAMPLES / 'textures' / 'atlas_tiles.tif'}"
output a: rgba = sample(label, uv * 2.0, aniso: 4)
output b: float = sample(grain, uv, mip: none).r
output c: color = sample(room, vec3(uv * 2.0 - 1.0, 1.0)).rgb + sample(room, vec3(1.0, uv), hardware: true, filter: bilinear, mip: linear).rgb
output d: color = sample(layers, vec3(uv, 1.0)).rgb + sample(label, uv, hardware: true, filter: bilinear, wrap: (repeat, mirror), aniso: 8).rgb
"""


@pytest.mark.parametrize("target", ["glsl330", "glsl450", "essl300"])
@pytest.mark.parametrize("standalone", [False, True])
@pytest.mark.parametrize("example", ["decal.tg", "marble.tg", "scene_globe.tg", "scene_room.tg", "minification.tg"])
def test_example_manifests_follow_the_schema(example, target, standalone, schema):
    from texgraph.pipeline import compile_file

    graph = compile_file(EXAMPLES / example).graph
    m = json.loads(manifest.dumps(manifest.build(graph, generate(graph, target, standalone), standalone)))
    jsonschema.validate(m, schema)


def _textured(target="glsl330", standalone=False) -> dict:
    graph = compile_text(TEXTURED, "t.tg").graph
    return manifest.build(graph, generate(graph, target, standalone), standalone)


def test_textured_manifest_follows_the_schema(schema):
    for target in ("glsl330", "glsl450", "essl300"):
        jsonschema.validate(json.loads(manifest.dumps(_textured(target, True))), schema)


def test_schema_refuses_a_broken_manifest(schema):
    m = json.loads(manifest.dumps(_textured()))
    for damage in (lambda m: m.pop("glsl"),
                   lambda m: m["samplers"][0]["texture"].update(alpha="premultiplied"),
                   lambda m: m["samplers"][0]["texture"]["sampler_state"].update(min_filter="LINEAR_MIPMAP"),
                   lambda m: m["uniforms"].append({"name": "x"})):
        broken = json.loads(json.dumps(m))
        damage(broken)
        with pytest.raises(jsonschema.ValidationError):
            jsonschema.validate(broken, schema)


def test_texture_contract_explicit_path():
    by = {s["glsl_name"]: s for s in _textured()["samplers"]}
    label = by["tg_tex_label"]["texture"]
    assert label["target"] == "TEXTURE_2D"
    assert (label["internal_format"], label["format"], label["type"]) == ("RGBA32F", "RGBA", "FLOAT")
    assert label["colorspace"] == "Linear Rec.709 (sRGB)" and label["interop_id"] == "lin_rec709_scene"
    assert label["alpha"] == "straight" and label["row_order"] == "t0_first"
    assert label["channels"]["source_channels"] == 4 and label["channels"]["fill"] == {}
    # texgraph's pyramid: floor halving to 1x1, every level shipped because a lookup mip-maps.
    assert [lv["size"] for lv in label["levels"]] == [[37, 23], [18, 11], [9, 5], [4, 2], [2, 1], [1, 1]]
    assert label["sampler_state"] == {"base_level": 0, "max_level": 5, "generate_mipmaps": False,
                                      "min_filter": "NEAREST_MIPMAP_NEAREST", "mag_filter": "NEAREST",
                                      "max_anisotropy": 1.0, "wrap_s": "CLAMP_TO_EDGE", "wrap_t": "CLAMP_TO_EDGE"}
    assert label["requires"] == []
    # A data map that no lookup mip-maps: one level, raw values, a single channel filled out.
    grain = by["tg_tex_grain"]["texture"]
    assert [lv["level"] for lv in grain["levels"]] == [0] and grain["sampler_state"]["max_level"] == 0
    assert grain["colorspace"] == "data" and grain["interop_id"] == "data"
    room = by["tg_tex_room"]["texture"]
    assert room["target"] == "TEXTURE_2D_ARRAY" and room["layers"] == 6
    assert room["faces"] == ["+X", "-X", "+Y", "-Y", "+Z", "-Z"]
    layers = by["tg_tex_layers"]["texture"]
    assert layers["target"] == "TEXTURE_2D_ARRAY" and layers["layers"] == by["tg_tex_layers"]["layers"]


def test_texture_contract_hardware_path():
    samplers = _textured()["samplers"]
    cube = next(s for s in samplers if s["name"] == "room" and "hardware" in s)["texture"]
    assert cube["target"] == "TEXTURE_CUBE_MAP"
    assert cube["sampler_state"]["min_filter"] == "LINEAR_MIPMAP_LINEAR"
    assert cube["sampler_state"]["cube_map_seamless"] is True and "wrap_s" not in cube["sampler_state"]
    label = next(s for s in samplers if s["name"] == "label" and "hardware" in s)["texture"]
    state = label["sampler_state"]
    assert (state["wrap_s"], state["wrap_t"], state["max_anisotropy"]) == ("REPEAT", "MIRRORED_REPEAT", 8.0)
    assert state["min_filter"] == "LINEAR_MIPMAP_LINEAR" and state["mag_filter"] == "LINEAR"
    assert any("OES_texture_float_linear" in r for r in label["requires"])
    assert any("anisotropic" in r for r in label["requires"])


def test_grey_texture_channels_are_filled():
    graph = compile_text(f'texture g: 2d = "{EXAMPLES / "textures" / "height_16bit.tif"}" (data)\n'
                         'output o: float = sample(g, uv).r\n', "g.tg").graph
    (s,) = manifest.build(graph, generate(graph))["samplers"]
    assert s["texture"]["channels"]["source_channels"] == 1
    assert s["texture"]["channels"]["fill"] == {"G": 0.0, "B": 0.0, "A": 1.0}


@pytest.mark.parametrize("target, lines", [
    ("glsl330", ["#version 330 core"]),
    ("glsl450", ["#version 450"]),
    ("essl300", ["#version 300 es", "precision highp float;", "precision highp int;"]),
])
def test_prelude_makes_the_function_form_compile(target, lines, tmp_path):
    """The prelude, the function form and a main() of the host's own make a shader glslang accepts."""
    graph = compile_text(SOURCE, "m.tg").graph
    program = generate(graph, target)
    m = manifest.build(graph, program)
    assert m["glsl"]["prelude"] == lines
    out = "layout(location = 0) out vec4 o;" if target != "glsl330" else "out vec4 o;"
    main = f"{out}\nvoid main() {{ o = vec4(tg_out_alb(vec3(gl_FragCoord.xy, 0.0)), 1.0); }}\n"
    shader = tmp_path / "s.frag"
    shader.write_text("\n".join(m["glsl"]["prelude"]) + "\n" + program.code + main)
    validator = shutil.which("glslangValidator")
    assert validator, "glslangValidator is needed (Debian: glslang-tools)"
    flags = ["-V", "-o", str(tmp_path / "s.spv")] if target == "glsl450" else []
    r = subprocess.run([validator, *flags, "-S", "frag", str(shader)], capture_output=True, text=True)
    assert r.returncode == 0, r.stdout + r.stderr


def test_reflect_paths_are_relative_to_the_manifest(tmp_path):
    """compile --reflect: source and texture files relative to the manifest's folder, so the
    manifest still finds them when it is moved with them."""
    from click.testing import CliRunner

    from texgraph.cli import cli

    out = tmp_path / "deep" / "m.json"
    out.parent.mkdir()
    r = CliRunner().invoke(cli, ["compile", str(EXAMPLES / "decal.tg"), "-o", str(tmp_path / "m.glsl"),
                                 "--reflect", str(out)])
    assert r.exit_code == 0, r.output
    m = json.loads(out.read_text())
    assert (out.parent / m["source"]).resolve() == (EXAMPLES / "decal.tg").resolve()
    assert (out.parent / m["samplers"][0]["file"]).resolve() == (EXAMPLES / "textures" / "npot_37x23.png").resolve()
