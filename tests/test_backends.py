"""The backend registry: every backend renders the same graph to the same shapes and values within
rounding, and the command line offers exactly the registered backends with their capabilities."""
from __future__ import annotations

import numpy as np
import pytest
from click.testing import CliRunner

from texgraph.backends.registry import BACKENDS, help_text
from texgraph.cli import cli
from texgraph.pipeline import compile_text

SOURCE = "output a: float = uv.x * 0.5 + 0.25\noutput b: color = color(uv.x, uv.y, 0.5)\n"


@pytest.mark.parametrize("name", sorted(BACKENDS))
def test_every_backend_renders_every_output(name, gl_context):
    g = compile_text(SOURCE, "b.tg").graph
    out = BACKENDS[name].render(g, 8, 4)
    assert set(out) == {"a", "b"} and out["a"].shape == (4, 8, 1) and out["b"].shape == (4, 8, 3)
    u = (np.arange(8) + 0.5) / 8
    np.testing.assert_allclose(out["a"][0, :, 0], u * 0.5 + 0.25, rtol=0, atol=1e-6)
    assert BACKENDS[name].renderer()


def test_the_command_line_offers_the_registered_backends():
    text = CliRunner().invoke(cli, ["render", "--help"]).output
    assert all(f"{name}:" in help_text() and name in text for name in BACKENDS)
    r = CliRunner().invoke(cli, ["render", "x.tg", "-o", "x.png", "--backend", "nosuch"])
    assert r.exit_code == 1 and all(repr(n) in r.output or n in r.output for n in BACKENDS)


def test_capabilities_decide_the_options():
    only_f32 = [b.name for b in BACKENDS.values() if "f64" not in b.precisions]
    for name in only_f32:
        r = CliRunner().invoke(cli, ["render", "x.tg", "-o", "x.png", "--backend", name, "--precision", "f64"])
        assert r.exit_code == 1 and "--precision f64 needs --backend cpu" in r.output
