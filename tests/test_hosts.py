"""The reference hosts in examples/hosts/ draw bundles, reading nothing else, and match `texgraph
render` within the cross-check's tolerance: the Python one (moderngl on EGL) and the WebGL2 one
(headless Chromium), for an untextured graph, a textured graph with mip-mapping and anisotropy
(an odd-sized texture with alpha), and a scene."""
from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from browser import chromium, serve
from conftest import require_gl_context
from texgraph import bundle, crosscheck
from texgraph.backends.registry import BACKENDS
from texgraph.pipeline import compile_file
from texgraph.scene import render as scene_render

ROOT = Path(__file__).resolve().parents[1]
HOSTS = ROOT / "examples" / "hosts"
TEXTURES = ROOT / "examples" / "textures"
W, H = 48, 32

UNTEXTURED = """
param scale: float = 5.0 in [1, 16]
param tint: color = #c06030
let n = fbm(position * scale, octaves: 5)
output albedo: color = mix(tint, #f0f0e8, smoothstep(-0.3, 0.5, n))
output height: float = 0.5 + 0.5 * n
output flow: vec2 = fract(uv * 3.0 + n)
"""
TEXTURED = f"""
texture label: 2d = "{TEXTURES / 'npot_37x23.png'}"
texture grid: 2d = "{TEXTURES / 'checker.png'}" (data)
let d = 1.05 - uv.y
let plane = projective((8.0 * (uv.x - 0.5) - d, 8.0 - d, d))
output far: rgba = sample(label, plane, aniso: 4)
output tiles: float = sample(grid, plane, filter: bicubic, mip: linear, aniso: 8).r
output decal: color = decal(#406080, label, uv, center: (0.5, 0.5), size: (0.8, 0.6), rotation: 0.3)
"""
CASES = {"untextured": UNTEXTURED, "textured": TEXTURED, "scene": None}


@pytest.fixture(scope="module")
def bundles(tmp_path_factory) -> dict[str, tuple[object, Path]]:
    """Each case's graph and its bundle, in one folder the browser is served."""
    root = tmp_path_factory.mktemp("hosts")
    out = {}
    for name, source in CASES.items():
        if source is None:
            path = ROOT / "examples" / "scene_globe.tg"
        else:
            path = root / f"{name}.tg"
            path.write_text(source)
        graph = compile_file(path).graph
        bundle.write(graph, root / "bundles" / name)
        out[name] = (graph, root / "bundles" / name)
    shutil.copytree(HOSTS / "webgl2", root / "host")
    return out


@pytest.fixture(scope="module")
def references(bundles) -> dict[str, tuple[dict, dict, object]]:
    """Per case: the cpu render (float32, what `texgraph render` writes), the float64 one and the
    cross-check's bounds."""
    out = {}
    for name, (graph, _) in bundles.items():
        extra = scene_render.mesh_records(graph, W, H, BACKENDS["cpu"].mesh_pass)
        cpu = BACKENDS["cpu"].render(graph, W, H, extra=extra)
        ref = BACKENDS["cpu"].render(graph, W, H, extra=extra, precision="f64")
        out[name] = (cpu, ref, crosscheck.tolerance(graph, W, H, extra=extra))
    return out


def _check(name: str, graph, pixels: dict[str, np.ndarray], references) -> None:
    cpu, ref, bounds = references[name]
    assert set(pixels) == set(graph.outputs)
    for output in graph.outputs:
        r = crosscheck.compare(output, cpu[output], pixels[output], ref[output], bounds.tolerance[output],
                               bounds.flagged[output])
        assert r.passed, f"{name}/{output}: max {r.max_abs:.3g}, {r.over_fraction:.1%} over (tolerance {r.tolerance:.3g})"


@pytest.mark.parametrize("case", list(CASES))
def test_python_host(case, bundles, references, tmp_path):
    require_gl_context()
    graph, folder = bundles[case]
    out = tmp_path / "pixels.npz"
    r = subprocess.run([sys.executable, str(HOSTS / "python" / "host.py"), str(folder), "-o", str(out),
                        "--size", f"{W}x{H}"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    with np.load(out) as data:
        _check(case, graph, {k: data[k] for k in data.files}, references)


def test_python_host_is_short():
    assert len((HOSTS / "python" / "host.py").read_text().splitlines()) < 100


@pytest.fixture(scope="module")
def page(bundles):
    with chromium() as browser, serve(next(iter(bundles.values()))[1].parents[1]) as url:
        p = browser.new_page()
        p.base_url = url
        yield p


@pytest.mark.parametrize("case", list(CASES))
def test_webgl2_host(case, bundles, references, page):
    graph, _ = bundles[case]
    page.goto(f"{page.base_url}/host/index.html?bundle=../bundles/{case}/essl300.json&size={W}x{H}")
    pixels = {}
    for output in graph.outputs:
        flat = page.evaluate("async (o) => Array.from((await window.tgHost).read(o))", output)
        rows = np.asarray(flat, dtype=np.float32).reshape(H, W, 4)[::-1]  # GL's first row is the bottom
        pixels[output] = np.ascontiguousarray(rows[:, :, :graph.output_type(output).width])
    _check(case, graph, pixels, references)
    assert "drew" in page.text_content("#status")


INCOMPLETE = """([minFilter, maxLevel]) => {
  const gl = document.createElement('canvas').getContext('webgl2');
  gl.getExtension('EXT_color_buffer_float');
  const compile = (type, src) => { const s = gl.createShader(type); gl.shaderSource(s, src); gl.compileShader(s); return s; };
  const p = gl.createProgram();
  gl.attachShader(p, compile(gl.VERTEX_SHADER, `#version 300 es
    void main() { gl_Position = vec4(vec2[3](vec2(-1, -1), vec2(3, -1), vec2(-1, 3))[gl_VertexID], 0, 1); }`));
  gl.attachShader(p, compile(gl.FRAGMENT_SHADER, `#version 300 es
    precision highp float; uniform highp sampler2D t; out vec4 o;
    void main() { o = texelFetch(t, ivec2(0), 0); }`));
  gl.linkProgram(p);
  const tex = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, tex);
  gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGBA32F, 2, 2, 0, gl.RGBA, gl.FLOAT, new Float32Array(16).fill(0.5));
  if (minFilter) {
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl[minFilter]);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
  }
  if (maxLevel !== null) gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAX_LEVEL, maxLevel);
  const target = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, target);
  gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA32F, 1, 1);
  const fbo = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, target, 0);
  gl.viewport(0, 0, 1, 1);
  gl.useProgram(p);
  gl.activeTexture(gl.TEXTURE0);
  gl.bindTexture(gl.TEXTURE_2D, tex);
  gl.bindVertexArray(gl.createVertexArray());
  gl.drawArrays(gl.TRIANGLES, 0, 3);
  const out = new Float32Array(4);
  gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.FLOAT, out);
  return [Array.from(out), gl.getError()];
}"""


@pytest.mark.parametrize("state, expected", [
    ((None, None), 0.0),                        # GL's defaults: an incomplete float texture
    (("NEAREST_MIPMAP_NEAREST", None), 0.0),    # one level given, max level left at 1000
    (("NEAREST_MIPMAP_NEAREST", 0), 0.5),       # the manifest's state for one level
    (("NEAREST", None), 0.5),
])
def test_why_the_manifest_gives_the_sampler_state(page, state, expected):
    """What the issue found: texelFetch of an RGBA32F texture that is incomplete reads 0, with no
    GL error; the manifest's state makes it complete."""
    values, error = page.evaluate(INCOMPLETE, list(state))
    assert error == 0
    assert values[:3] == [expected] * 3
