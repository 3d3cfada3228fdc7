"""The documentation's code compiles and its worked values are what the backends compute.

- Every ```tg block in docs/language.md and README.md is a whole file and compiles. A block whose
  first line is ``// file: NAME.tg`` is saved under that name, so other blocks can import it; a
  block without an output is a library and must be imported by another block.
- Each row of the ``| expression | value |`` table in docs/language.md evaluates to its value on
  the CPU interpreter and on GL (llvmpipe). The table prints about 7 significant digits, so values
  compare within 1e-7 plus float32 rounding of the printed value.
"""
from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from texgraph.backends import gl, interp
from texgraph.pipeline import compile_file, compile_text

ROOT = Path(__file__).resolve().parents[1]
LANGUAGE = ROOT / "docs" / "language.md"
BLOCK = re.compile(r"^```tg\n(.*?)^```", re.S | re.M)
FILE_HEADER = re.compile(r"^// file: (\S+\.tg)\n")


def tg_blocks(path: Path) -> list[tuple[str, str]]:
    """(file name, source) for each ```tg block; unnamed blocks are called <doc>-<n>.tg."""
    out = []
    for i, m in enumerate(BLOCK.finditer(path.read_text(encoding="utf-8"))):
        src = m.group(1)
        named = FILE_HEADER.match(src)
        out.append((named.group(1) if named else f"{path.stem}-{i + 1}.tg", src))
    return out


def worked_values() -> list[tuple[str, tuple[float, ...]]]:
    text = LANGUAGE.read_text(encoding="utf-8")
    table = text.split("| expression | value |", 1)[1].split("\n\n", 1)[0]
    rows = []
    for line in table.strip().splitlines()[1:]:
        expr, value = re.findall(r"`([^`]*)`", line)
        numbers = tuple(float(x) for x in value.strip("()").split(","))
        rows.append((expr, numbers))
    return rows


DOCS = [LANGUAGE, ROOT / "README.md", ROOT / "docs" / "scenes.md"]


def test_docs_have_examples():
    assert len(tg_blocks(LANGUAGE)) >= 8
    assert tg_blocks(ROOT / "README.md")
    assert len(worked_values()) >= 10


@pytest.mark.parametrize("doc", DOCS, ids=lambda p: p.name)
def test_every_tg_block_compiles(doc, tmp_path):
    blocks = tg_blocks(doc)
    for name, src in blocks:
        (tmp_path / name).write_text(src, encoding="utf-8")
    libraries = {name for name, src in blocks if not re.search(r"^\s*(output|object)\b", src, re.M)}
    imported = {m for _, src in blocks for m in re.findall(r'^import "([^"]+)"', src, re.M)}
    assert libraries <= imported, f"library blocks nobody imports: {sorted(libraries - imported)}"
    for name, src in blocks:
        if name not in libraries:
            graph = compile_file(tmp_path / name).graph
            assert graph.outputs, name


TYPES = {1: "float", 2: "vec2", 3: "vec3", 4: "vec4"}


@pytest.mark.parametrize("expr,value", worked_values(), ids=[e for e, _ in worked_values()])
def test_worked_value(expr, value, gl_context):
    graph = compile_text(f"output o: {TYPES[len(value)]} = {expr}\n", "worked.tg").graph
    want = np.array(value, dtype=np.float32)
    for backend, images in (("cpu", interp.evaluate(graph, 1, 1)), ("gl", gl.render(graph, 1, 1))):
        got = images["o"][0, 0]
        assert np.all(np.abs(got - want) <= 1e-7 + 1e-7 * np.abs(want)), (backend, got, want)
