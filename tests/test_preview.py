"""texgraph preview (texgraph/preview.py) in headless Chromium: the page loads, its shader
compiles and its pixels match `texgraph render`; a slider changes the image as --set does; an edit
with a mistake shows the diagnostic with its line:col and keeps the last good image, and fixing it
restores the image; a changed texture redraws; only the bundle is served (no ../, no listing)."""
from __future__ import annotations

import re
import shutil
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from browser import chromium
from texgraph import crosscheck
from texgraph.backends.registry import BACKENDS
from texgraph.params import overrides, parse_assignments
from texgraph.pipeline import compile_file

ROOT = Path(__file__).resolve().parents[1]
W, H = 40, 32
SOURCE = """texture label: 2d = "label.png"
param scale: float = 4.0 in [1, 16]
param tint: color = #80a0c0
param bands: int = 3 in [1, 8]
output albedo: color = mix(tint, sample(label, uv * scale * 0.25).rgb, 0.5 + 0.5 * perlin(position * scale))
output height: float = 0.5 + 0.5 * sin(uv.x * scale * float(bands))
"""
MISTAKE = SOURCE.replace("sin(uv.x", "sine(uv.x")


class Server:
    """`texgraph preview` in a process of its own, its stderr collected."""

    def __init__(self, file: Path):
        self.proc = subprocess.Popen([sys.executable, "-m", "texgraph", "preview", str(file), "--size", f"{W}x{H}"],
                                     stderr=subprocess.PIPE, text=True)
        self.lines: list[str] = []
        self.found = threading.Event()
        threading.Thread(target=self._read, daemon=True).start()
        if not self.found.wait(30):
            self.stop()
            pytest.fail("preview did not start: " + "".join(self.lines))
        self.url = re.search(r"http://127\.0\.0\.1:\d+/", "".join(self.lines)).group(0)
        self.port = int(self.url.rsplit(":", 1)[1].strip("/"))

    def _read(self) -> None:
        for line in self.proc.stderr:
            self.lines.append(line)
            if "http://" in line:
                self.found.set()

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


@pytest.fixture(scope="module")
def graph_file(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("preview")
    shutil.copy2(ROOT / "examples" / "textures" / "npot_37x23.png", folder / "label.png")
    (folder / "secret.txt").write_text("not for the browser\n")
    f = folder / "g.tg"
    f.write_text(SOURCE)
    return f


@pytest.fixture(scope="module")
def server(graph_file):
    s = Server(graph_file)
    yield s
    s.stop()


@pytest.fixture(scope="module")
def browser():
    with chromium() as b:
        yield b


@pytest.fixture
def page(browser, server):
    p = browser.new_page()
    errors: list[str] = []
    p.on("pageerror", lambda e: errors.append(str(e)))
    p.goto(server.url)
    p.wait_for_function("window.tgPreview && window.tgPreview.version >= 1", timeout=20000)
    yield p
    p.close()
    assert not errors, errors


def read(page, output: str, channels: int) -> np.ndarray:
    flat = page.evaluate("o => Array.from(window.tgPreview.renderer.read(o))", output)
    return np.asarray(flat, dtype=np.float32).reshape(H, W, 4)[::-1][:, :, :channels]


def matches_render(page, file: Path, sets: tuple[str, ...] = ()) -> None:
    graph = compile_file(file).graph
    params = overrides(graph, parse_assignments(sets))
    cpu = BACKENDS["cpu"].render(graph, W, H, params=params)
    ref = BACKENDS["cpu"].render(graph, W, H, params=params, precision="f64")
    bounds = crosscheck.tolerance(graph, W, H, params)
    for name in graph.outputs:
        got = read(page, name, graph.output_type(name).width)
        r = crosscheck.compare(name, cpu[name], got, ref[name], bounds.tolerance[name], bounds.flagged[name])
        assert r.passed, f"{name}: max {r.max_abs:.3g}, {r.over_fraction:.1%} over (tolerance {r.tolerance:.3g})"


def test_page_draws_what_render_does(page, graph_file):
    assert page.evaluate("window.tgPreview.error") is None
    assert page.text_content("#diagnostics") == ""
    options = page.eval_on_selector_all("#output option", "os => os.map(o => o.value)")
    assert options == ["albedo", "height"]
    # A control for every param: sliders for the ranged ones, a colour picker for the colour.
    assert page.get_attribute("#param-scale", "type") == "range"
    assert page.get_attribute("#param-bands", "type") == "range"
    assert page.get_attribute("#param-tint", "type") == "color"
    assert page.input_value("#param-tint") == "#80a0c0"
    matches_render(page, graph_file)
    page.select_option("#output", "height")  # the canvas shows the chosen output
    assert page.input_value("#output") == "height"


def test_slider_changes_the_image_as_set_does(page, graph_file):
    before = read(page, "height", 1)
    page.eval_on_selector("#param-scale", "e => { e.value = '9.5'; e.dispatchEvent(new Event('input')); }")
    page.eval_on_selector("#param-bands", "e => { e.value = '5'; e.dispatchEvent(new Event('input')); }")
    assert not np.array_equal(read(page, "height", 1), before)
    matches_render(page, graph_file, ("scale=9.5", "bands=5"))


def _wait(page, condition: str, timeout_ms: int = 20000) -> None:
    page.wait_for_function(condition, timeout=timeout_ms)


def test_mistake_shows_the_diagnostic_and_keeps_the_image(page, graph_file):
    version = page.evaluate("window.tgPreview.version")
    good = read(page, "albedo", 3)
    try:
        graph_file.write_text(MISTAKE)
        _wait(page, "window.tgPreview.error !== null")
        text = page.text_content("#diagnostics")
        line = MISTAKE.splitlines().index(next(ln for ln in MISTAKE.splitlines() if "sine(" in ln)) + 1
        col = MISTAKE.splitlines()[line - 1].index("sine(") + 1
        assert f"g.tg:{line}:{col}: error" in text and "sine" in text, text
        assert page.evaluate("window.tgPreview.version") == version
        np.testing.assert_array_equal(read(page, "albedo", 3), good)
    finally:
        graph_file.write_text(SOURCE)
    _wait(page, f"window.tgPreview.version > {version} && window.tgPreview.error === null")
    assert page.text_content("#diagnostics") == ""
    matches_render(page, graph_file)


def test_changed_texture_redraws(page, graph_file):
    version = page.evaluate("window.tgPreview.version")
    label = graph_file.parent / "label.png"
    original = label.read_bytes()
    try:
        shutil.copy2(ROOT / "examples" / "textures" / "checker.png", label)
        _wait(page, f"window.tgPreview.version > {version}")
        matches_render(page, graph_file)
    finally:
        label.write_bytes(original)
        time.sleep(0.05)
    _wait(page, f"window.tgPreview.version > {version + 1}")


def _raw_get(port: int, target: str, host: str = "127.0.0.1") -> tuple[int, bytes]:
    with socket.create_connection(("127.0.0.1", port), timeout=10) as s:
        s.sendall(f"GET {target} HTTP/1.1\r\nHost: {host}:{port}\r\nConnection: close\r\n\r\n".encode())
        data = b""
        while chunk := s.recv(65536):
            data += chunk
    status = int(data.split(b" ", 2)[1])
    return status, data.split(b"\r\n\r\n", 1)[1]


@pytest.mark.parametrize("target", [
    "/../secret.txt", "/../../etc/passwd", "/bundle/../secret.txt", "/bundle/1/../../secret.txt",
    "/bundle/%2e%2e/secret.txt", "/bundle/1/%2E%2E/%2e%2e/secret.txt", "/bundle/1/..%2f..%2fsecret.txt",
    "/bundle/1/..\\..\\secret.txt", "/./index.html", "/bundle/1/textures/%00"])
def test_paths_outside_the_bundle_are_refused(server, target):
    status, body = _raw_get(server.port, target)
    assert status == 403, (target, status)
    assert b"not for the browser" not in body and b"root:" not in body


@pytest.mark.parametrize("target", ["/bundle/", "/bundle/1/", "/bundle/1/textures/", "/bundle/1/textures",
                                    "/secret.txt", "/g.tg", "/label.png", "/bundle/x/essl300.json"])
def test_no_listing_and_nothing_but_the_bundle(server, target):
    status, body = _raw_get(server.port, target)
    assert status == 404, (target, status)
    assert b"essl300.json" not in body and b"not for the browser" not in body


def test_serves_the_bundle_and_only_to_its_own_address(server, page):
    version = page.evaluate("window.tgPreview.version")
    status, body = _raw_get(server.port, f"/bundle/{version}/essl300.json")
    assert status == 200 and b'"manifest_version": 1' in body
    assert _raw_get(server.port, "/", host="attacker.example")[0] == 403
    assert server.url.startswith("http://127.0.0.1:")


def test_page_module_is_the_reference_hosts():
    assert (ROOT / "texgraph" / "web" / "tgbundle.js").read_bytes() == \
        (ROOT / "examples" / "hosts" / "webgl2" / "tgbundle.js").read_bytes()
