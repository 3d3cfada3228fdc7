"""The op registry's contract: every op is declared once with its signature, documentation and both
implementations, and every public op passes a cross-check built from its own signature (so a new op
is covered the moment it is declared)."""
from __future__ import annotations

from pathlib import Path

import pytest

from texgraph.crosscheck import crosscheck
from texgraph.glsl import library
from texgraph.ops.registry import OpDef, all_ops, public_ops
from texgraph.passes.derive import LOWERED
from texgraph.pipeline import compile_text

# Arguments that vary over the image, per signature type: each op runs as numpy and as GLSL.
SAMPLE = {
    "float": "(uv.x * 4 - 2)", "T": "(uv.x * 4 - 2)", "N": "(uv.x * 4 - 2)", "S": "(uv.x * 4 - 2)",
    "A": "(uv.x * 4 - 2)", "int": "3", "bool": "(uv.x > 0.5)",
    "vec2": "(uv * 4 - 2)", "V": "(uv.x * 2 - 1, uv.y * 2 - 1, 0.5)",
    "vec3": "(uv.x * 2 - 1, uv.y * 2 - 1, 0.5)", "P": "(position * 3 + (0.25, 0.5, 0.75))",
    "vec4": "(uv.x, uv.y, 0.5, 0.75)", "color": "(uv.x, uv.y, 0.5)", "rgba": "(uv.x, uv.y, 0.5, uv.x)",
    "texture": "tex",
}
# The texture a 'texture' parameter names (an NPOT RGBA image: every channel varies).
TEXTURE = Path(__file__).resolve().parents[1] / "examples" / "textures" / "npot_37x23.png"
# A height map, for the ops that read one (parallax: a colour image there is a diagnostic).
HEIGHT_TEXTURE = f'"{TEXTURE.parent / "height_16bit.tif"}" (data)'
# Operators and internal ops are exercised through the syntax that lowers to them.
INTERNAL_SYNTAX = {
    "add": "uv.x + uv.y", "sub": "uv.x - uv.y", "mul": "uv.x * uv.y", "div": "uv.x / (uv.y - 0.5)",
    "neg": "-uv.x", "lt": "if uv.x < uv.y then 1 else 0", "le": "if uv.x <= 0.5 then 1 else 0",
    "gt": "if uv.x > uv.y then 1 else 0", "ge": "if uv.x >= 0.5 then 1 else 0",
    "eq": "if floor(uv.x * 4) == 2 then 1 else 0", "ne": "if floor(uv.x * 4) != 2 then 1 else 0",
    "and": "if uv.x > 0.3 and uv.y > 0.3 then 1 else 0", "or": "if uv.x > 0.7 or uv.y > 0.7 then 1 else 0",
    "not": "if not (uv.x > 0.5) then 1 else 0", "select": "if uv.x > 0.5 then uv.y else -uv.y",
    "swizzle": "uv.y", "construct": "length((uv.x, 1, uv.y))", "splat": "length(vec3(uv.x))",
    "to_float": "(if uv.x > 0.5 then 2 else 1) * uv.y", "const": "uv.x + 1.5", "input": "uv.x",
    "param": "uv.x * k",
    # derivative rules build these (docs/derivatives.md)
    "select_lt": "dx(min(uv.x * 3, uv.y)) * 24", "perlin_gradient": "dx(perlin(position * 3)) * 24",
    "value_noise_gradient": "dy(value_noise(position * 3 + (0.25, 0.5, 0.75))) * 24",
    "gradient_noise_gradient": "dy(gradient_noise(position * 3 + (0.25, 0.5, 0.75))) * 24",
}
# Internal ops only the scene pass builds: a whole scene file each (the scene's output is 'color').
INTERNAL_SCENES = {
    "effect": "camera c = perspective(eye: (0, 0, 3))\nlight l = directional(direction: (0, 0, -1))\n"
              "material m = surface(albedo: (uv.x, uv.y, 0.5))\nobject o = sphere(material: m)\n",
    "region": "camera c = perspective(eye: (0, 1, 3))\nlight l = directional(direction: (0, -1, -1))\n"
              "material m = surface(albedo: (uv.x, uv.y, 0.5))\n"
              "material n = surface(albedo: (position.x, 0.5, position.z))\nobject o = sphere(material: m)\n"
              "object p = plane(size: (4, 4), material: n, translate: (0, -1, 0))\n",
}


def _call(op: OpDef) -> str:
    args = []
    for p in op.params:
        if p.has_default:
            continue
        if p.kind == "stops":
            args.append(f"{p.name}: [(0, 0.25), (0.5, 1.0), (1, 0.5)]")
        else:
            args.append(f"{p.name}: {SAMPLE[p.type]}")
    return f"{op.name}({', '.join(args)})"


def _reduce(op: OpDef) -> str:
    """The op's call reduced to a float output."""
    call = _call(op)
    result = op.result
    if result in ("float", "int", "T", "N", "S", "A") and not any(
            p.type in ("vec2", "vec3", "vec4", "V", "color", "rgba") and p.type == result for p in op.value_params):
        widths = {p.type for p in op.value_params if p.type in ("V", "vec2", "vec3", "vec4", "color", "rgba")}
        if result in ("T", "N", "A") and widths:
            return f"dot({call}, {call})"
        return f"float({call})" if result == "int" else call
    if result == "bool":
        return f"if {call} then 1 else 0"
    return f"dot({call}, {call})"


def test_every_op_is_complete():
    """A primitive has its numpy, its GLSL and a derivative rule side by side; a composite has its
    IR builder and nothing that would write its maths a second time."""
    for name, op in all_ops().items():
        assert op.doc.strip(), f"{name} has no documentation"
        assert op.family, name
        if op.is_composite:
            assert callable(op.build), name
            assert op.numpy is None, f"composite {name} has its own numpy: it follows from its IR"
            assert op.glsl is not None or not op.helpers, name  # helpers only for a native lowering
            assert op.derivative is None, f"composite {name} has a hand-written derivative rule"
            continue
        assert callable(op.numpy), name
        assert callable(op.glsl) or (isinstance(op.glsl, str) and op.glsl), name
        # (dx, dy and filterwidth are what the derive pass lowers, innermost first)
        assert op.derivative is not None or name in LOWERED, f"primitive {name} has no derivative rule"
        assert op.accuracy in ("exact", "arith", "transcendental", "noise"), name
        for helper in op.helpers:  # every GLSL helper an op names exists
            assert any(key[0] == helper for key in library()), f"{name}: GLSL helper {helper} missing"


def test_every_glsl_helper_dependency_exists():
    for (name, _variant), helper in library().items():
        for dep, _t in helper.needs:
            assert any(key[0] == dep for key in library()), f"helper {name} needs missing {dep}"


def test_every_internal_op_is_reachable_from_syntax():
    hidden = {name for name, op in all_ops().items() if op.hidden}
    missing = hidden - set(INTERNAL_SYNTAX) - set(INTERNAL_SCENES)
    assert not missing, f"internal ops without a cross-check expression here: {sorted(missing)}"


@pytest.mark.parametrize("name", sorted(public_ops()))
def test_public_op_crosscheck(name, gl_context):
    op = public_ops()[name]
    src = f"output o: float = {_reduce(op)}\n"
    if any(p.kind == "texture" for p in op.params):
        texture = HEIGHT_TEXTURE if op.family == "relief" else f'"{TEXTURE}"'
        src = f"texture tex: 2d = {texture}\n" + src
    report = crosscheck(compile_text(src, f"{name}.tg").graph, 24, 24)
    assert report.passed, (src, [o.to_json() for o in report.outputs])


@pytest.mark.parametrize("name", sorted(INTERNAL_SYNTAX))
def test_internal_op_crosscheck(name, gl_context):
    src = f"param k: float = 1.5\noutput o: float = {INTERNAL_SYNTAX[name]}\n"
    graph = compile_text(src, f"{name}.tg").graph
    if name in all_ops():
        assert any(n.op == name for n in graph.nodes), f"{name} does not appear in {src!r}"
    report = crosscheck(graph, 24, 24)
    assert report.passed, (src, [o.to_json() for o in report.outputs])


@pytest.mark.parametrize("name", sorted(INTERNAL_SCENES))
def test_internal_scene_op_crosscheck(name, gl_context):
    graph = compile_text(INTERNAL_SCENES[name], f"{name}.tg").graph
    assert any(n.op == name for n in graph.nodes), f"{name} does not appear in the scene"
    report = crosscheck(graph, 24, 24)
    assert report.passed, [o.to_json() for o in report.outputs]
