"""Every example compiles for every target to GLSL that glslangValidator accepts, byte-identical
on a second run, and bakes on the CPU without NaN or Inf."""
from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from texgraph.backends import interp
from texgraph.backends.glsl import TARGETS, generate
from texgraph.pipeline import compile_file
from texgraph.scene import render as scene_render

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples").glob("*.tg"))
STAGE = {"glsl330": [], "glsl450": ["-V"], "essl300": []}


def test_there_are_examples():
    assert len(EXAMPLES) >= 8
    scenes = [p for p in EXAMPLES if p.stem.startswith("scene_")]
    assert len(scenes) >= 7  # one per projection, and the filters side by side


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_bakes_finite(path):
    graph = compile_file(path).graph
    images = interp.evaluate(graph, 24, 24, extra=scene_render.mesh_records(graph, 24, 24, "cpu"))
    assert set(images) == set(graph.outputs)
    for name, img in images.items():
        assert np.isfinite(img).all(), name


@pytest.mark.parametrize("target", TARGETS)
@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_example_glsl_validates_and_is_deterministic(path, target, tmp_path):
    validator = shutil.which("glslangValidator")
    assert validator, "glslangValidator is needed (Debian: glslang-tools)"
    code = generate(compile_file(path).graph, target, standalone=True).code
    assert generate(compile_file(path).graph, target, standalone=True).code == code
    shader = tmp_path / f"{path.stem}.frag"
    shader.write_text(code)
    args = [validator, *STAGE[target], "-S", "frag", str(shader)]
    if target == "glsl450":
        args += ["-o", str(tmp_path / "out.spv")]
    result = subprocess.run(args, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
