"""Graphs of any size on every backend (docs/scale.md, "Graphs of any size").

Generated graphs of 10,000 nodes (a chain of lets, a wide sum of independent terms, expressions
nested to the parser's limit) render on the interpreter and on GL and cross-check; a chain of
50,000 nodes (written as fns calling fns, which the parser reads in a moment) compiles to GLSL
that glslangValidator accepts on every target and renders on the interpreter.  (All three shapes
at 50,000 nodes written out, on GL too: benchmarks/scaling.py --gl, which takes minutes: parsing
each is 5-10 s, and llvmpipe's code generator takes from half a minute to ten on one
straight-line block of that size.)  Past the
nesting limits the parser gives a diagnostic (tests/test_errors.py).
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np
import pytest
from sampling import validate_glsl

from texgraph.backends import glsl, interp
from texgraph.crosscheck import crosscheck
from texgraph.lang.parse import MAX_NESTING
from texgraph.pipeline import compile_text


def chain(nodes: int) -> str:
    """A chain of lets, each two nodes (a multiply and an add) on the previous one."""
    lets = nodes // 2
    return "let a0 = uv.x\n" + "".join(f"let a{i} = a{i - 1} * 0.9999 + 0.0001 * uv.y\n" for i in range(1, lets)) + \
        f"output o: float = a{lets - 1}\n"


def wide(nodes: int) -> str:
    """Distinct terms (four nodes each: two multiplies, an add, a sine), summed ten at a time."""
    terms = nodes // 5
    lines = [f"let x{i} = sin(uv.x * {1 + i / terms!r} + uv.y * {i})" for i in range(terms)]
    level, k = [f"x{i}" for i in range(terms)], 0
    while len(level) > 1:
        sums = []
        for j in range(0, len(level), 10):
            lines.append(f"let s{k} = " + " + ".join(level[j:j + 10]))
            sums.append(f"s{k}")
            k += 1
        level = sums
    return "\n".join(lines) + f"\noutput o: float = {level[0]} / {terms}\n"


def deep(nodes: int) -> str:
    """Expressions nested as deep as the parser allows (two levels a step: ``(e * k + c)``),
    chained by lets until ``nodes``."""
    depth = MAX_NESTING // 2 - 1
    lets = max(1, nodes // (2 * depth))
    lines = ["let d0 = uv.x"]
    for i in range(1, lets + 1):
        e = f"d{i - 1}"
        for j in range(depth):
            e = f"({e} * 0.999 + {(i * depth + j) / 1e7!r})"
        lines.append(f"let d{i} = {e}")
    return "\n".join(lines) + f"\noutput o: float = d{lets}\n"


def fn_chain(nodes: int) -> str:
    """A chain as long as ``chain(nodes)`` from a short source: fns each calling the one below ten
    times (s0 is two nodes, s_k 2·10^k), so the parser's share of the compile is small."""
    src = "fn s0(x: float) -> float {\n    return x * 0.9999 + 0.0001\n}\n"
    top = 0
    while 2 * 10 ** (top + 1) <= nodes:
        top += 1
        src += f"fn s{top}(x: float) -> float {{\n    return {'s%d(' % (top - 1) * 10}x{')' * 10}\n}}\n"
    calls, left = [], nodes
    for k in range(top, -1, -1):
        calls += [f"s{k}"] * (left // (2 * 10 ** k))
        left %= 2 * 10 ** k
    return src + f"output o: float = {'('.join(calls)}(uv.x{')' * len(calls)}\n"


SHAPES = {"chain": chain, "wide": wide, "deep": deep, "fn chain": fn_chain}


@lru_cache(maxsize=None)
def compiled(shape: str, nodes: int):
    return compile_text(SHAPES[shape](nodes), f"{shape}.tg").graph


def node_count(graph) -> int:
    return sum(n.op not in ("const", "input", "param") for n in graph.nodes)


@pytest.mark.parametrize("shape", ["chain", "wide", "deep"])
def test_ten_thousand_nodes_render_and_cross_check_on_both_backends(gl_context, shape):
    graph = compiled(shape, 10_000)
    assert node_count(graph) >= 9_000
    report = crosscheck(graph, 16, 16)
    assert report.passed, [o.to_json() for o in report.outputs]
    validate_glsl(graph)


@pytest.mark.parametrize("shape", ["fn chain"])  # the other shapes at 50,000: benchmarks/scaling.py --gl
def test_fifty_thousand_nodes_compile_to_valid_glsl_and_render_on_the_interpreter(shape):
    graph = compiled(shape, 50_000)
    assert node_count(graph) >= 45_000
    validate_glsl(graph)
    image = interp.evaluate(graph, 8, 8)["o"]
    assert np.isfinite(image).all()


def test_a_large_function_keeps_as_many_variables_as_values_live_at_once():
    # The chain keeps two values live at a time: one variable for the running value, one for
    # the shared 0.0001 * uv.y, whatever the length.
    code = glsl.generate(compiled("chain", 10_000), "glsl330").code
    declared = [line for line in code.splitlines() if line.lstrip().startswith("float t")]
    assert len(declared) <= 3, declared
    small = glsl.generate(compile_text(chain(200), "c.tg").graph, "glsl330").code
    assert sum(line.lstrip().startswith("float t") for line in small.splitlines()) >= 190  # one name per node
