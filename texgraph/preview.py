"""``texgraph preview FILE``: the graph live in a browser.

A local web server, bound to 127.0.0.1 only (a free port unless ``--port``), serves a WebGL2 page
(``texgraph/web/preview.html`` with the reference host's module, ``texgraph/web/tgbundle.js``)
that draws the graph from its essl300 bundle, with a slider, number field, checkbox or colour
picker for every param of the manifest and a choice of output.  The watch machinery
(:mod:`texgraph.watch`) rebuilds the bundle whenever the file, a file it imports or an image it
reads changes, and the page hears of it by server-sent events (``/events``): ``bundle`` with the
new manifest's address, or ``diagnostics`` with the diagnostics (file:line:col and the caret), after
which the page keeps its last good image.

The server answers ``/`` (the page), ``/tgbundle.js``, ``/events`` and ``/bundle/<n>/<file>``, a
file of the n-th bundle it built; nothing else.  A path with a ``..`` or ``.`` segment, a
backslash, a NUL or an encoded one of them is refused (403) before it is looked at; a folder is
never listed (404); a request naming another host than the server's own address is refused (a
page elsewhere cannot reach it by DNS rebinding).
"""
from __future__ import annotations

import http.server
import json
import shutil
import tempfile
import threading
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote, urlsplit

import click

from . import bundle, watch
from .commandline import EXIT_OK, diagnosing, parse_size, size_option
from .diagnostics import CompileError, Diagnostic, render as render_diagnostic
from .ir import Graph
from .pipeline import compile_file

WEB = Path(__file__).resolve().parent / "web"
PAGES = {"/": ("preview.html", "text/html; charset=utf-8"),
         "/index.html": ("preview.html", "text/html; charset=utf-8"),
         "/tgbundle.js": ("tgbundle.js", "text/javascript; charset=utf-8")}
TYPES = {".json": "application/json", ".frag": "text/plain; charset=utf-8", ".glsl": "text/plain; charset=utf-8",
         ".exr": "image/x-exr"}
TARGET = "essl300"
KEEP = 3  # bundles kept on disk: a page may still be fetching the one before the newest
KEEPALIVE_S = 15.0


@dataclass
class _State:
    """What the page is told: the events so far (the newest bundle and, while the file is broken,
    its diagnostics), shared between the watcher and the request threads."""

    root: Path
    size: tuple[int, int]
    source: str
    version: int = 0
    events: list[tuple[str, dict]] = field(default_factory=list)
    error: dict | None = None
    cond: threading.Condition = field(default_factory=threading.Condition)
    closed: bool = False

    def publish(self, kind: str, data: dict) -> None:
        with self.cond:
            self.events.append((kind, data))
            self.error = data if kind == "diagnostics" else None
            self.cond.notify_all()

    def current(self) -> list[tuple[str, dict]]:
        """What a page that connects now is told first."""
        last = next((e for e in reversed(self.events) if e[0] == "bundle"), None)
        return [e for e in (last, ("diagnostics", self.error) if self.error else None) if e is not None]

    def close(self) -> None:
        with self.cond:
            self.closed = True
            self.cond.notify_all()


def _diagnostics(diags: list[Diagnostic]) -> dict:
    return {"diagnostics": [{"text": render_diagnostic(d), "message": d.message, "severity": d.severity,
                             "file": d.span.file if d.span else None, "line": d.span.line if d.span else None,
                             "col": d.span.col if d.span else None} for d in diags]}


class _Handler(http.server.BaseHTTPRequestHandler):
    state: _State  # set on the subclass the server is made with
    server_version = "texgraph-preview"

    def log_message(self, *args) -> None:  # stderr carries the watcher's lines, not every request
        pass

    def _send(self, status: int, body: bytes, ctype: str = "text/plain; charset=utf-8") -> None:
        self.send_response(status)
        self.send_header("Content-Type", ctype)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        self.end_headers()
        if self.command != "HEAD":
            self.wfile.write(body)

    def _host_ok(self) -> bool:
        host = (self.headers.get("Host") or "").rsplit(":", 1)[0].strip("[]")
        return host in ("127.0.0.1", "localhost")

    def do_HEAD(self) -> None:
        self.do_GET()

    def do_GET(self) -> None:
        if not self._host_ok():
            return self._send(403, b"forbidden\n")
        path = urlsplit(self.path).path
        decoded = unquote(path)
        segments = decoded.split("/")[1:]
        if not path.startswith("/") or any(s in (".", "..") for s in segments) or "\\" in decoded or "\0" in decoded:
            return self._send(403, b"forbidden\n")
        if path in PAGES:
            name, ctype = PAGES[path]
            return self._send(200, (WEB / name).read_bytes(), ctype)
        if path == "/events":
            return self._events()
        if len(segments) >= 3 and segments[0] == "bundle" and segments[1].isdigit() and all(segments[2:]):
            folder = (self.state.root / segments[1]).resolve()
            target = folder.joinpath(*segments[2:]).resolve()
            if target.is_relative_to(folder) and target.is_file():
                return self._send(200, target.read_bytes(), TYPES.get(target.suffix, "application/octet-stream"))
        return self._send(404, b"not found\n")

    def _events(self) -> None:
        self.send_response(200)
        self.send_header("Content-Type", "text/event-stream")
        self.send_header("Cache-Control", "no-store")
        self.end_headers()
        state = self.state
        with state.cond:
            pending, seen = state.current(), len(state.events)
        try:
            while True:
                for kind, data in pending:
                    self.wfile.write(f"event: {kind}\ndata: {json.dumps(data)}\n\n".encode())
                if not pending:
                    self.wfile.write(b": keep-alive\n\n")
                self.wfile.flush()
                with state.cond:
                    state.cond.wait_for(lambda: len(state.events) > seen or state.closed, KEEPALIVE_S)
                    if state.closed:
                        return
                    pending, seen = state.events[seen:], len(state.events)
        except (BrokenPipeError, ConnectionResetError):
            return


class Preview:
    """The server and its watcher.  ``start()`` binds and begins watching; ``url`` is the page;
    ``stop()`` ends both and removes the bundles."""

    def __init__(self, file: str, size: tuple[int, int], port: int = 0):
        self.file = file
        self.state = _State(Path(tempfile.mkdtemp(prefix="texgraph-preview-")), size, Path(file).name)
        handler = type("Handler", (_Handler,), {"state": self.state})
        try:
            self.server = http.server.ThreadingHTTPServer(("127.0.0.1", port), handler)
        except OSError as e:
            shutil.rmtree(self.state.root, ignore_errors=True)
            raise CompileError(Diagnostic(f"cannot serve on 127.0.0.1:{port}: {e.strerror or e}", None,
                                          hint="choose another --port, or leave it out for a free one")) from None
        self.server.daemon_threads = True
        self.stop_event = threading.Event()
        self.threads: list[threading.Thread] = []

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.server.server_address[1]}/"

    def _build(self) -> Graph:
        try:
            return compile_file(self.file).graph
        except CompileError as e:
            self.state.publish("diagnostics", _diagnostics(e.diagnostics))
            raise

    def _render(self, graph: Graph) -> None:
        state = self.state
        n = state.version + 1
        try:
            bundle.write(graph, state.root / str(n), (TARGET,))
        except CompileError as e:
            state.publish("diagnostics", _diagnostics(e.diagnostics))
            raise
        state.version = n
        w, h = state.size
        state.publish("bundle", {"version": n, "manifest": f"/bundle/{n}/{bundle.manifest_name(TARGET)}",
                                 "source": state.source, "size": [w, h],
                                 "warnings": _diagnostics(graph.warnings)["diagnostics"]})
        for old in state.root.iterdir():
            if old.name.isdigit() and int(old.name) <= n - KEEP:
                shutil.rmtree(old, ignore_errors=True)

    def _watch(self) -> None:
        try:
            watch.run(self.file, self._build, self._render, self.stop_event)
        except CompileError as e:  # nothing to watch: the file's folder is gone
            self.state.publish("diagnostics", _diagnostics(e.diagnostics))
        except Exception as e:  # a bug: said in the page and on stderr in one line, as the CLI does
            message = f"internal error, please report it with the input: {type(e).__name__}: {e}".splitlines()[0]
            click.echo(f"texgraph: {message}", err=True)
            self.state.publish("diagnostics", _diagnostics([Diagnostic(message, None)]))

    def start(self) -> "Preview":
        for target in (self.server.serve_forever, self._watch):
            t = threading.Thread(target=target, daemon=True)
            t.start()
            self.threads.append(t)
        return self

    def stop(self) -> None:
        self.stop_event.set()
        self.state.close()
        self.server.shutdown()
        self.server.server_close()
        for t in self.threads:
            t.join(timeout=5)
        shutil.rmtree(self.state.root, ignore_errors=True)


@click.command("preview")
@click.argument("file")
@click.option("--port", type=click.IntRange(0, 65535), default=0, show_default=True,
              help="The port on 127.0.0.1 (0: a free one).")
@size_option("512x512")
@diagnosing
def preview_command(file: str, port: int, size: str) -> int:
    """Serve FILE live on http://127.0.0.1:PORT/: a WebGL2 page drawing its outputs, with a
    control for every param and a choice of output, updated whenever FILE, a file it imports or
    a texture it reads changes (a mistake is shown in the page, with the last good image kept).
    Only this machine can connect; Ctrl-C stops."""
    w_h = parse_size(size)
    if not Path(file).is_file():
        raise CompileError(Diagnostic(f"cannot read '{file}': the file does not exist", None))
    preview = Preview(file, w_h, port)
    click.echo(f"preview of {Path(file).name} at {preview.url} (Ctrl-C to stop)", err=True)
    preview.start()
    try:
        while not preview.stop_event.wait(0.5):
            pass
    except KeyboardInterrupt:
        click.echo("stopped", err=True)
    finally:
        preview.stop()
    return EXIT_OK
