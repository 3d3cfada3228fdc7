"""Test support for op tests: sample an expression at chosen points on every backend, and validate
the GLSL a graph generates.

A K-pixel row picks the k-th point with a chain of ``if`` on ``floor(uv.x * K)``, so the point depends
on uv and nothing is folded away: the op really runs as numpy (float32 and float64) and as GLSL.  The
points are literals, so every backend sees the same float32 (or float64) values exactly.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from texgraph.backends import gl, glsl, interp
from texgraph.ir import Graph
from texgraph.pipeline import select_outputs
from texgraph.pipeline import compile_text

U = 2.0**-24  # float32 unit roundoff: |fl(x) - x| <= U|x|


def _literal(point) -> str:
    return "(" + ", ".join(repr(float(c)) for c in point) + ")"


def point_graph(expr: str, points, out_type: str = "float") -> Graph:
    """A graph whose pixel k evaluates ``expr`` with ``q`` bound to ``points[k]`` (a vec3).

    The last pixel holds one more point, a sentinel different from the others, so that even a
    single point stays a choice by uv and is not folded to a constant."""
    points = list(points) + [_sentinel(points)]
    k = len(points)
    chain = _literal(points[-1])
    for i in range(k - 2, -1, -1):
        chain = f"if i < {i + 0.5} then {_literal(points[i])} else {chain}"
    src = f"let i = floor(uv.x * {k})\nlet q = {chain}\noutput o: {out_type} = {expr}\n"
    return compile_text(src, "sample.tg").graph


def _sentinel(points) -> tuple[float, float, float]:
    taken = {tuple(float(c) for c in p) for p in points}
    return next((0.5 + n, 0.25, 0.125) for n in range(len(points) + 1) if (0.5 + n, 0.25, 0.125) not in taken)


@dataclass
class Samples:
    """One value per point from each backend."""

    f32: np.ndarray
    f64: np.ndarray
    gl: np.ndarray


def _row(img: np.ndarray) -> np.ndarray:
    row = img[0]
    return row[:, 0] if row.shape[-1] == 1 else row


def render_row(graph: Graph, k: int, params: dict | None = None) -> Samples:
    """Output ``o`` of a k×1 bake on the interpreter (f32, f64) and on GL."""
    a = _row(interp.evaluate(graph, k, 1, precision="f32", params=params)["o"])
    b = _row(interp.evaluate(graph, k, 1, precision="f64", params=params)["o"])
    c = _row(gl.render(graph, k, 1, params=params)["o"])
    return Samples(a, b, c)


def sample(expr: str, points, out_type: str = "float") -> Samples:
    """``expr`` (in terms of ``q``) at each point, on every backend."""
    s = render_row(point_graph(expr, points, out_type), len(points) + 1)
    k = len(points)
    return Samples(s.f32[:k], s.f64[:k], s.gl[:k])


def validate_glsl(graph: Graph) -> None:
    """Generate standalone GLSL for every target and check each with glslangValidator (a graph
    with more outputs than a standalone shader may write: in groups, as the GL runner draws it)."""
    validator = shutil.which("glslangValidator")
    assert validator, "glslangValidator is needed (Debian: glslang-tools)"
    names = list(graph.outputs)
    per = glsl.DIALECTS["glsl330"].max_fragment_outputs
    parts = [select_outputs(graph, names[i:i + per]) for i in range(0, len(names), per)] or [graph]
    with tempfile.TemporaryDirectory() as tmp:
        for target in glsl.TARGETS:
            for part in parts:
                _validate_one(validator, tmp, glsl.generate(part, target, standalone=True).code, target)


def _validate_one(validator: str, tmp: str, code: str, target: str) -> None:
    """Check one standalone shader of ``target`` with glslangValidator (SPIR-V for glsl450)."""
    path = Path(tmp) / f"{target}.frag"
    path.write_text(code, encoding="utf-8")
    args = [validator] + (["-V", "-o", os.devnull] if target == "glsl450" else []) + [str(path)]
    r = subprocess.run(args, capture_output=True, text=True)
    assert r.returncode == 0, f"{target}:\n{r.stdout}{r.stderr}\n{code}"
