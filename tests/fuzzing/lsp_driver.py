"""The language server under random edits and requests: ``texgraph lsp`` over stdio, spoken to by
a small synchronous JSON-RPC client (the campaign needs no event loop), with requests at random
positions, past the end of lines and of the file, and now and then a negative one.

A finding: a handler that failed (an Error logged, an internal-error response, diagnostics saying
the server failed inside), a request not answered in :data:`ANSWER_S`, or the server dying.  After
a hang or a death the server is started again."""
from __future__ import annotations

import json
import queue
import random
import subprocess
import sys
import threading
from pathlib import Path
from typing import Any

from .oracle import Finding

ANSWER_S = 10.0
INTERNAL_ERROR = -32603
LOG_PREFIX = "texgraph lsp:"  # how the server's log records begin (texgraph.lsp.server.run)
REFUSAL = "pygls.exceptions.JsonRpc"  # the exceptions a handler raises to answer with an error
REQUESTS = ("textDocument/hover", "textDocument/completion", "textDocument/definition", "textDocument/references",
            "textDocument/documentSymbol", "textDocument/formatting", "textDocument/prepareRename",
            "textDocument/rename")


class _Hang(Exception):
    pass


class LspServer:
    """One ``texgraph lsp`` process and the messages it sent."""

    def __init__(self, folder: Path) -> None:
        self.folder = folder
        self._id = 0
        self._start()

    def _start(self) -> None:
        self.proc = subprocess.Popen([sys.executable, "-m", "texgraph", "lsp", "--debounce-ms", "0"], cwd=self.folder,
                                     stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        self.inbox: queue.Queue[dict | None] = queue.Queue()
        self.stderr: list[bytes] = []
        threading.Thread(target=self._read, daemon=True).start()
        threading.Thread(target=lambda: self.stderr.extend(self.proc.stderr), daemon=True).start()
        self.request("initialize", {"processId": None, "rootUri": self.folder.as_uri(), "capabilities": {}})
        self.notify("initialized", {})

    def _read(self) -> None:
        out = self.proc.stdout
        while True:
            length = None
            while (line := out.readline()) not in (b"\r\n", b""):
                if line.lower().startswith(b"content-length:"):
                    length = int(line.split(b":")[1])
            if not line or length is None:
                self.inbox.put(None)
                return
            self.inbox.put(json.loads(out.read(length)))

    def _send(self, message: dict) -> None:
        body = json.dumps(message).encode("utf-8")
        self.proc.stdin.write(b"Content-Length: %d\r\n\r\n" % len(body) + body)
        self.proc.stdin.flush()

    def notify(self, method: str, params: Any) -> None:
        self._send({"jsonrpc": "2.0", "method": method, "params": params})

    def request(self, method: str, params: Any, seen: list[dict] | None = None) -> dict:
        """The response to one request (raises _Hang when none comes); notifications that arrive
        meanwhile go to ``seen``."""
        self._id += 1
        self._send({"jsonrpc": "2.0", "id": self._id, "method": method, "params": params})
        while True:
            try:
                msg = self.inbox.get(timeout=ANSWER_S)
            except queue.Empty:
                raise _Hang(method) from None
            if msg is None:
                raise BrokenPipeError("the server closed its output")
            if msg.get("id") == self._id and "method" not in msg:
                return msg
            if seen is not None:
                seen.append(msg)

    def restart(self) -> None:
        self.stop()
        self._start()

    def stop(self) -> None:
        try:
            self.proc.kill()
            self.proc.wait(5)
        except OSError:
            pass


def _position(rng: random.Random, text: str) -> dict:
    lines = text.split("\n")
    line = rng.randrange(len(lines) + 3)
    width = len(lines[line]) if line < len(lines) else 0
    character = rng.choice((0, width, width + rng.randrange(1, 200), rng.randrange(width + 1)))
    if rng.random() < 0.03:
        line, character = rng.choice(((-1, 0), (0, -1), (2**31, 2**31)))
    return {"line": line, "character": character}


def _edit(rng: random.Random, text: str) -> str:
    at = rng.randrange(len(text) + 1)
    if rng.random() < 0.5:
        return text[:at] + text[at + rng.randrange(1, 20):]
    return text[:at] + rng.choice(("(", ")", "{", "}", ".", ",", ":", "let x = ", "fbm(", "\n", "\r", "\x00",
                                   "😀", "1e99999", "/*", "```", '"', "#fff")) + text[at:]


def _params(method: str, uri: str, position: dict) -> dict:
    params: dict[str, Any] = {"textDocument": {"uri": uri}}
    if method in ("textDocument/formatting",):
        params["options"] = {"tabSize": 4, "insertSpaces": True}
    elif method != "textDocument/documentSymbol":
        params["position"] = position
    if method == "textDocument/references":
        params["context"] = {"includeDeclaration": True}
    if method == "textDocument/rename":
        params["newName"] = "renamed"
    return params


def _failures(messages: list[dict], uri: str) -> list[str]:
    out = []
    for m in messages:
        if m.get("method") == "window/logMessage" and m["params"].get("type") == 1:
            out.append(m["params"]["message"].strip().splitlines()[-1][:200])
        if m.get("method") == "textDocument/publishDiagnostics" and m["params"]["uri"] == uri:
            out += [d["message"][:200] for d in m["params"]["diagnostics"] if "failed inside" in d["message"]]
    return out


def session(server: LspServer, text: str, rng: random.Random, edits: int = 3, requests: int = 4) -> list[Finding]:
    """Open ``text``, edit it ``edits`` times and send ``requests`` random requests after each
    change; the findings."""
    uri = (server.folder / "edited.tg").as_uri()
    seen: list[dict] = []
    findings: list[Finding] = []
    method = "textDocument/didOpen"
    try:
        server.notify(method, {"textDocument": {"uri": uri, "languageId": "texgraph", "version": 1, "text": text}})
        for version in range(2, edits + 3):
            for _ in range(requests):
                method = rng.choice(REQUESTS)
                r = server.request(method, _params(method, uri, _position(rng, text)), seen)
                error = r.get("error")
                if error and (error.get("code") == INTERNAL_ERROR or "Traceback" in error.get("message", "")):
                    findings.append(Finding("lsp", method, error.get("message", "")[:200].splitlines()[0]))
            text = _edit(rng, text)
            method = "textDocument/didChange"
            server.notify(method, {"textDocument": {"uri": uri, "version": version},
                                   "contentChanges": [{"text": text}]})
        method = "textDocument/documentSymbol"
        server.request("textDocument/documentSymbol", {"textDocument": {"uri": uri}}, seen)
        server.notify("textDocument/didClose", {"textDocument": {"uri": uri}})
    except _Hang:
        findings.append(Finding("hang", f"lsp:{method}", f"no answer to {method} in {ANSWER_S} s"))
        server.restart()
        return findings
    except (BrokenPipeError, OSError):
        findings.append(Finding("traceback", f"lsp:{method}", "the language server died",
                                b"".join(server.stderr).decode("utf-8", "replace")[-3000:]))
        server.restart()
        return findings
    findings += [Finding("lsp", "lsp", message) for message in _failures(seen, uri)]
    log = b"".join(server.stderr).decode("utf-8", "replace")
    server.stderr.clear()
    for tail in log.split("Traceback (most recent call last)")[1:]:
        # The exception's line: the last one neither indented nor the next log record's.
        lines = [x for x in tail.splitlines() if x.strip() and not x[0].isspace() and not x.startswith(LOG_PREFIX)]
        last = (lines[-1] if lines else "?")[:200]
        if not last.startswith(REFUSAL):  # a deliberate error response, which pygls logs too
            findings.append(Finding("traceback", "lsp", last, tail[-3000:]))
    return findings
