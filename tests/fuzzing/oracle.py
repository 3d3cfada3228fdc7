"""The oracle: one input through every entry point, and what went wrong.

Per input: decode and compile (the library), standalone GLSL for every target validated by
glslangValidator, ``fmt`` (idempotent; the formatted source compiles to the same GLSL), then the
command line itself (``check``, ``compile --target`` each target, ``fmt -``) in this process
through click's runner.  The outcome is *rejected* (a diagnostic) or *compiled*, plus a finding
for each failure: a traceback (any exception but :class:`CompileError`, or 'Traceback' or an
internal-error message in the CLI's output), invalid GLSL, a formatter that is not idempotent or
changes the GLSL, a CLI exit status other than the library's verdict.  Hangs are the sandbox's
business (:mod:`fuzzing.sandbox`): :func:`examine` announces each stage so that a hang is placed.
"""
from __future__ import annotations

import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable

from click.testing import CliRunner

from texgraph.backends import glsl
from texgraph.cli import cli
from texgraph.diagnostics import CompileError
from texgraph.fmt import format_text
from texgraph.lang.parse import decode_source, parse_text
from texgraph.pipeline import compile_text, select_outputs

from .validate import glsl_error

TARGETS = tuple(glsl.TARGETS)
KINDS = ("traceback", "hang", "invalid_glsl", "fmt", "cli", "lsp")


@dataclass
class Finding:
    """One failure: its kind (one of :data:`KINDS`), the stage, a one-line summary that identifies
    the defect (the exception and where it was raised), and the detail (the traceback's end)."""

    kind: str
    stage: str
    summary: str
    detail: str = ""

    def signature(self) -> tuple[str, str, str]:
        return (self.kind, self.stage.split(":")[0], self.summary)


@dataclass
class Outcome:
    """What one input did: ``rejected`` or ``compiled``, and its findings."""

    status: str = "rejected"
    findings: list[Finding] = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)

    @staticmethod
    def from_dict(d: dict) -> "Outcome":
        return Outcome(d["status"], [Finding(**f) for f in d["findings"]])


def exception_finding(stage: str, e: BaseException) -> Finding:
    """A traceback finding named by the exception's type and the innermost texgraph frame."""
    frames = traceback.extract_tb(e.__traceback__)
    ours = [f for f in frames if "/texgraph/" in f.filename] or frames
    where = f"{Path(ours[-1].filename).name}:{ours[-1].name}" if ours else "?"
    lines = traceback.format_exception(type(e), e, e.__traceback__)
    return Finding("traceback", stage, f"{type(e).__name__} in {where}: {str(e)[:120]}",
                   "".join(lines)[-3000:])


Stage = Callable[[str], None]


def _noop(stage: str) -> None:
    pass


def examine(data: bytes, path: Path, stage: Stage = _noop, cli_checks: bool = True) -> Outcome:
    """Run one input (written to ``path``, whose folder holds what it may import) through every
    entry point; ``stage(name)`` is called as each begins."""
    out = Outcome()
    path.write_bytes(data)
    name = str(path)
    code = _library(data, name, out, stage)
    if out.status == "compiled" or _parses(data, name):
        _formatter(data, name, code, out, stage)
    if cli_checks:
        _command_line(path, out, stage)
    return out


def _parses(data: bytes, name: str) -> bool:
    """Whether fmt should accept the file (it parses; resolution may still fail)."""
    try:
        parse_text(decode_source(name, data), name)
        return True
    except Exception:  # noqa: BLE001 - a rejection, or a crash the library stage reports
        return False


def _glsl(text: str, name: str) -> dict[str, str]:
    """Standalone GLSL per target (``target#k``: the k-th group of outputs, for a file with more
    outputs than a standalone shader may write, which ``compile --standalone`` refuses)."""
    graph = compile_text(text, name).graph
    code = {}
    for t in TARGETS:
        most = glsl.DIALECTS[t].max_fragment_outputs
        names = list(graph.outputs)
        if len(names) <= most:
            code[t] = glsl.generate(graph, t, standalone=True).code
            continue
        for k in range(0, len(names), most):
            part = select_outputs(graph, names[k:k + most])
            code[f"{t}#{k // most}"] = glsl.generate(part, t, standalone=True).code
    return code


def _library(data: bytes, name: str, out: Outcome, stage: Stage) -> dict[str, str] | None:
    """Decode, compile, generate and validate; the GLSL per target when it compiles."""
    try:
        stage("compile")
        code = _glsl(decode_source(name, data), name)
    except CompileError:
        return None
    except BaseException as e:  # noqa: BLE001 - every other exception is the finding
        out.findings.append(exception_finding("compile", e))
        return None
    out.status = "compiled"
    for key, text in code.items():
        target = key.split("#")[0]
        stage(f"glslang:{target}")
        error = glsl_error(text, target)
        if error:
            out.findings.append(Finding("invalid_glsl", f"glslang:{target}", error))
    return code


def _formatter(data: bytes, name: str, code: dict[str, str] | None, out: Outcome, stage: Stage) -> None:
    """fmt accepts what parses, is idempotent, and keeps the GLSL."""
    try:
        stage("fmt")
        text = decode_source(name, data)
        once = format_text(text, name)
        stage("fmt:again")
        twice = format_text(once, name)
    except CompileError as e:
        out.findings.append(Finding("fmt", "fmt", f"fmt rejects a file that parses: {e.diagnostics[0].message}"))
        return
    except BaseException as e:  # noqa: BLE001
        out.findings.append(exception_finding("fmt", e))
        return
    if twice != once:
        out.findings.append(Finding("fmt", "fmt", "fmt is not idempotent", _first_difference(once, twice)))
    if code is None:
        return
    try:
        stage("fmt:compile")
        again = _glsl(once, name)
    except CompileError as e:
        out.findings.append(Finding("fmt", "fmt:compile", f"formatted source is rejected: {e.diagnostics[0].message}"))
        return
    except BaseException as e:  # noqa: BLE001
        out.findings.append(exception_finding("fmt:compile", e))
        return
    changed = [t for t in code if again.get(t) != code[t]]
    if changed:
        out.findings.append(Finding("fmt", "fmt:compile", f"formatted source compiles to other GLSL ({', '.join(changed)})",
                                    _first_difference(code[changed[0]], again[changed[0]])))


def _first_difference(a: str, b: str) -> str:
    i = next((i for i, (x, y) in enumerate(zip(a, b)) if x != y), min(len(a), len(b)))
    return f"first difference at {i}: {a[max(0, i - 80):i + 80]!r} vs {b[max(0, i - 80):i + 80]!r}"


def _command_line(path: Path, out: Outcome, stage: Stage) -> None:
    """The real commands, in process: exit 0 for what compiles, 1 for what is rejected; never a
    traceback or an internal error."""
    expected = 0 if out.status == "compiled" else 1
    data = path.read_bytes()
    runs = [("cli:check", ["check", str(path)], None)]
    runs += [(f"cli:compile:{t}", ["compile", str(path), "--target", t], None) for t in TARGETS]
    runs += [("cli:fmt", ["fmt", "-"], data)]
    for name, args, stdin in runs:
        stage(name)
        result = CliRunner().invoke(cli, args, input=stdin)
        text = result.stdout_bytes.decode("utf-8", "replace") + result.stderr_bytes.decode("utf-8", "replace")
        if result.exception is not None and not isinstance(result.exception, SystemExit):
            out.findings.append(exception_finding(name, result.exception))
        elif "Traceback (most recent call last)" in text or "internal error" in text:
            tail = text[text.find("Traceback"):][-3000:] if "Traceback" in text else text[-3000:]
            out.findings.append(Finding("traceback", name, tail.strip().splitlines()[-1][:200], tail))
        elif name != "cli:fmt" and result.exit_code != expected:
            out.findings.append(Finding("cli", name, f"exit status {result.exit_code}, the library says {out.status}",
                                        text[-2000:]))
        elif name == "cli:fmt" and result.exit_code not in (0, 1):
            out.findings.append(Finding("cli", name, f"exit status {result.exit_code}", text[-2000:]))
