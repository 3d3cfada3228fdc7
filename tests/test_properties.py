"""Property tests: random well-typed graphs, written as source text from the op registry's
signatures (so new op families are covered without touching this file), with random finite params.

For every graph: it compiles; neither backend crashes; no output is NaN or infinite for finite
inputs unless the float64 evaluation itself leaves the float32 range somewhere on the way to that
pixel; and the GL runner agrees with the float32 interpreter within crosscheck's derived
tolerance.  Mangled versions of the same programs give diagnostics, never another exception.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, note, settings
from hypothesis import strategies as st

from texgraph import crosscheck
from texgraph.backends import gl, interp
from texgraph.backends import glsl as glsl_backend
from texgraph.diagnostics import CompileError, render
from texgraph.ops.registry import OpDef, public_ops
from texgraph.pipeline import compile_text

# Deterministic under CI (the same examples every run); exploring new ones elsewhere.
settings.register_profile("texgraph", max_examples=30, deadline=None, derandomize=bool(os.environ.get("CI")),
                          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
PROFILE = settings.get_profile("texgraph")

SIZE = 16
FLT_MAX = float(np.finfo(np.float32).max)
# A pixel is excused from the finiteness check when some float64 intermediate on its way exceeds
# this: float32 then overflows (as IEEE says) and inf − inf or 0·inf give NaN downstream.
OVERFLOW = FLT_MAX / 2**8

CONCRETE = {"float": 1, "vec2": 2, "vec3": 3, "vec4": 4, "color": 3, "rgba": 4}
VEC = {1: "float", 2: "vec2", 3: "vec3", 4: "vec4"}
PARAMS = {"p_f": 1, "p_v2": 2, "p_v3": 3, "p_v4": 4}
KNOWN_KINDS = {"value", "const", "enum", "stops", "texture"}
# A texture argument is this 2d image, so the op's coordinate type variable is a vec2.
IMAGE = Path(__file__).resolve().parents[1] / "examples" / "textures" / "checker.png"
TEXTURE = "tex2d"


def _supported(o: OpDef) -> bool:
    """Ops whose every parameter kind and type this generator knows how to fill."""
    ok_types = set(CONCRETE) | {"T", "V", "N", "A", "P"}
    return all(p.kind in KNOWN_KINDS and (p.kind != "value" or p.type in ok_types or p.has_default)
               for p in o.params) and (o.result in CONCRETE or o.result in {"T", "N", "V", "A"})


OPS = {name: o for name, o in sorted(public_ops().items()) if _supported(o)}


def test_the_generator_covers_every_op():
    # Texture parameters are filled with a declared 2d image (IMAGE), so samplers are covered too.
    assert set(OPS) == set(public_ops())


# ---------------------------------------------------------------- the generator

@dataclass
class Program:
    lets: list[tuple[str, int, str]] = field(default_factory=list)  # name, width, expression
    outputs: list[tuple[str, str, str]] = field(default_factory=list)  # name, type, expression

    def text(self) -> str:
        lines = [f'texture {TEXTURE}: 2d = "{IMAGE.as_posix()}"']
        lines += [f"param {n}: {VEC[w]} = {_zero(w)}" for n, w in PARAMS.items()]
        lines += [f"let {n} = {e}" for n, _, e in self.lets]
        lines += [f"output {n}: {t} = {e}" for n, t, e in self.outputs]
        return "\n".join(lines) + "\n"


def _zero(w: int) -> str:
    return "0.0" if w == 1 else "(" + ", ".join(["0.0"] * w) + ")"


numbers = st.one_of(st.integers(-4, 4).map(str),
                    st.floats(-4, 4, allow_nan=False).map(lambda x: f"{x:.3f}"),
                    st.sampled_from(["0", "0.5", "1", "1e-3", "100.0", "pi"]))


@st.composite
def leaf(draw, width: int, lets: list[tuple[str, int, str]]) -> str:
    options = ["literal", "input", "param"] + (["let"] if any(w == width for _, w, _ in lets) else [])
    kind = draw(st.sampled_from(options))
    if kind == "let":
        return draw(st.sampled_from([n for n, w, _ in lets if w == width]))
    if kind == "param":
        return draw(st.sampled_from([n for n, w in PARAMS.items() if w == width]))
    if kind == "input":
        source = draw(st.sampled_from(["uv", "position"]))
        n = 2 if source == "uv" else 3
        if width == n:
            return source
        comps = "".join(draw(st.lists(st.sampled_from("xyz"[:n]), min_size=width, max_size=width)))
        return f"{source}.{comps}"
    if width == 3 and draw(st.booleans()):
        return "#" + "".join(draw(st.lists(st.sampled_from("0123456789abcdef"), min_size=6, max_size=6)))
    parts = [draw(numbers) for _ in range(width)]
    return parts[0] if width == 1 else "(" + ", ".join(parts) + ")"


def _width_of(kind: str, widths: dict[str, int]) -> int:
    return widths[kind] if kind in widths else CONCRETE[kind]


def _fits(o: OpDef, width: int) -> bool:
    """Whether ``o`` can give a result of ``width`` components."""
    if any(p.kind == "texture" for p in o.params) and o.result == "T":
        return width == 2
    return (CONCRETE.get(o.result) == width or o.result in ("T", "N", "A")
            or (o.result == "V" and width > 1))


@st.composite
def call(draw, width: int, depth: int, lets, only: OpDef | None = None) -> str:
    """A call of a random registered op (or of ``only``) whose result has ``width`` components."""
    o = only or draw(st.sampled_from([o for o in OPS.values() if _fits(o, width)]))
    widths: dict[str, int] = {}
    if any(p.kind == "texture" for p in o.params):
        widths["T"] = 2
    if o.result not in CONCRETE:
        widths[o.result] = width
    for var, lo in (("T", 1), ("N", 1), ("A", 1), ("V", 2)):
        widths.setdefault(var, draw(st.integers(lo, 4)))
    widths["P"] = draw(st.integers(1, 3))
    args = []
    first_of: set[str] = set()
    for p in o.params:
        if p.kind == "texture":
            args.append(f"{p.name}: {TEXTURE}")
        elif p.kind == "enum":
            if draw(st.booleans()):
                args.append(f"{p.name}: {draw(st.sampled_from(p.choices))}")
        elif p.kind == "const":
            if not p.has_default:
                args.append(f"{p.name}: 2")
        elif p.kind == "stops":
            n = draw(st.integers(1, 4))
            positions = sorted(draw(st.lists(st.floats(0, 1, allow_nan=False), min_size=n, max_size=n)))
            values = [draw(expression(width, depth - 1, lets)) for _ in range(n)]
            args.append(f"{p.name}: [" + ", ".join(f"({x:.3f}, {v})" for x, v in zip(positions, values)) + "]")
        elif not p.has_default or (p.type in widths or p.type in CONCRETE) and draw(st.booleans()):
            w = _width_of(p.type, widths)
            # A scalar splats into a T parameter, but the first V argument sets the vector width.
            if p.type in ("T", "N") and w > 1 and p.type in first_of and draw(st.booleans()):
                w = 1
            first_of.add(p.type)
            args.append(f"{p.name}: {draw(expression(w, depth - 1, lets))}")
    return f"{o.name}({', '.join(args)})"


@st.composite
def expression(draw, width: int, depth: int, lets) -> str:
    if depth <= 0:
        return draw(leaf(width, lets))
    kind = draw(st.sampled_from(["leaf", "call", "call", "call", "binary", "neg", "select", "swizzle",
                                 "construct"]))
    sub = lambda w: draw(expression(w, depth - 1, lets))  # noqa: E731
    if kind == "call":
        return draw(call(width, depth, lets))
    if kind == "binary":
        op = draw(st.sampled_from(["+", "-", "*", "/", "%"]))
        a, b = (width, width) if width == 1 else draw(st.sampled_from([(width, width), (1, width), (width, 1)]))
        return f"({sub(a)} {op} {sub(b)})"
    if kind == "neg":
        return f"(-{sub(width)})"
    if kind == "select":
        cmp = draw(st.sampled_from(["<", "<=", ">", ">=", "==", "!="]))
        cond = f"{sub(1)} {cmp} {sub(1)}"
        if draw(st.booleans()):
            cond = f"{cond} {draw(st.sampled_from(['and', 'or']))} not {sub(1)} > 0"
        return f"(if {cond} then {sub(width)} else {sub(width)})"
    if kind == "swizzle":
        n = draw(st.integers(2, 4))
        comps = "".join(draw(st.lists(st.sampled_from("xyzw"[:n]), min_size=width, max_size=width)))
        return f"({sub(n)}).{comps}"
    if kind == "construct" and width > 1:
        cut = draw(st.integers(1, width - 1))
        return f"{VEC[width]}({sub(cut)}, {sub(width - cut)})"
    return draw(leaf(width, lets))


@st.composite
def programs(draw) -> Program:
    prog = Program()
    for i in range(draw(st.integers(0, 2))):
        w = draw(st.integers(1, 4))
        prog.lets.append((f"b{i}", w, draw(expression(w, 2, prog.lets))))
    for i in range(draw(st.integers(1, 3))):
        t = draw(st.sampled_from(list(CONCRETE)))
        prog.outputs.append((f"o{i}", t, draw(expression(CONCRETE[t], 3, prog.lets))))
    return prog


# No subnormals: GLSL may flush them to zero (llvmpipe does), so the backends need not agree on
# them; crosscheck flags such pixels, and a subnormal param flags the whole image.
# width=32: the values params become, so that "no subnormal" means no float32 subnormal (1e-39 is
# a normal float64).
finite = st.one_of(st.floats(-8, 8, allow_subnormal=False, width=32),
                   st.floats(-1e4, 1e4, allow_subnormal=False, width=32))


@st.composite
def param_values(draw) -> dict[str, tuple]:
    return {n: tuple(draw(st.lists(finite, min_size=w, max_size=w))) for n, w in PARAMS.items()}


# ---------------------------------------------------------------- the properties

def excused(graph, params) -> dict[str, np.ndarray]:
    """Per output, the pixels where a float64 intermediate leaves the float32 range (or is not
    finite): there float32 may overflow to inf and propagate NaN, as IEEE arithmetic does."""
    # The interpreter's expansion, so a native composite's own intermediates (noise_octaves'
    # amplitude growing by gain each octave) are nodes of the probe too.
    graph = interp.expand_native(graph)
    probe = graph.rebuild(list(graph.nodes), {n.id: n.id for n in graph.nodes})
    probe.outputs = {f"n{n.id}": n.id for n in graph.nodes if n.type.is_float}
    values = interp.evaluate(probe, SIZE, SIZE, precision="f64", params=params)
    with np.errstate(invalid="ignore"):
        bad = {int(k[1:]): ~(np.abs(v) <= OVERFLOW).all(axis=-1) for k, v in values.items()}
    out = {}
    for name, root in graph.outputs.items():
        mask = np.zeros((SIZE, SIZE), dtype=bool)
        for nid in graph.reachable([root]):
            if nid in bad:
                mask |= bad[nid]
        out[name] = mask
    return out


@PROFILE
@given(prog=programs(), params=param_values())
def test_random_graphs_are_finite_and_agree(prog, params, gl_context):
    check_program(prog.text(), params)


@settings(PROFILE, max_examples=max(10, PROFILE.max_examples // 4))  # the main property test covers the ops
@given(prog=programs(), params=param_values())
def test_random_graphs_agree_with_variables_reused(prog, params, gl_context):
    """The GLSL of large functions reuses dead variables (glsl.REUSE_AFTER): every random graph
    through that path too."""
    with pytest.MonkeyPatch.context() as m:
        m.setattr(glsl_backend, "REUSE_AFTER", 0)
        check_program(prog.text(), params)


@pytest.mark.parametrize("name", sorted(OPS))
def test_each_op_with_random_arguments(name, gl_context):
    """Every registered op at the top of a random graph, so none is left to chance."""
    o = OPS[name]

    @settings(PROFILE, max_examples=3)
    @given(data=st.data(), params=param_values())
    def run(data, params):
        width = data.draw(st.sampled_from([w for w in range(1, 5) if _fits(o, w)]))
        prog = Program(outputs=[("o", VEC[width], data.draw(call(width, 2, [], only=o)))])
        check_program(prog.text(), params)

    run()


def check_program(src: str, params: dict[str, tuple]) -> None:
    """Compile ``src``; its outputs are finite where float64 stays in range, and GL agrees with the
    float32 interpreter within crosscheck's tolerance (unless some pixel left the range)."""
    note(src)
    note(repr(params))
    graph = compile_text(src, "random.tg").graph
    f32 = interp.evaluate(graph, SIZE, SIZE, params=params)
    f64 = interp.evaluate(graph, SIZE, SIZE, precision="f64", params=params)
    gpu = gl.render(graph, SIZE, SIZE, params=params)
    skip = excused(graph, params)
    for name in graph.outputs:
        ok = ~skip[name]
        for backend, img in (("f32", f32), ("f64", f64), ("gl", gpu)):
            assert np.isfinite(img[name][ok]).all(), f"{name}: not finite on {backend} where float64 stays in range"
    if any(m.any() for m in skip.values()):
        event("float64 leaves the float32 range: agreement not checked")
        return
    report = crosscheck.crosscheck(graph, SIZE, SIZE, params=params)
    for o in report.outputs:
        assert o.passed, (o.name, o.max_abs, o.tolerance, o.over_fraction, o.max_ratio)


def _mutations(text: str):
    """Small edits of a valid program: a character dropped, doubled or swapped for another."""
    return st.tuples(st.integers(0, max(0, len(text) - 1)), st.sampled_from(["drop", "double", "swap"]),
                     st.sampled_from(list("()[]{},:=+-*/%<.#\"x1 \n") + ["let ", "output ", "if ", "fn "]))


@PROFILE
@given(data=st.data())
def test_mangled_programs_give_diagnostics(data):
    text = data.draw(programs()).text()
    for _ in range(5):
        i, how, ch = data.draw(_mutations(text))
        text = {"drop": text[:i] + text[i + 1:], "double": text[:i + 1] + text[i:],
                "swap": text[:i] + ch + text[i + 1:]}[how]
    note(text)
    try:
        compile_text(text, "mangled.tg")
    except CompileError as e:
        for d in e.diagnostics:
            assert d.span is None or d.span.line >= 1 and d.span.col >= 1
            assert render(d).startswith("mangled.tg:" if d.span else "texgraph: ")
