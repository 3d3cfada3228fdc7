"""A small sample of the fuzz campaign (tests/fuzzing; the long one is benchmarks/fuzz.py): a few
hundred generated and mutated inputs through check, compile to every target with
glslangValidator, fmt and the command line, a few language-server sessions, and every saved
reproducer in tests/fuzz_corpus/.  None may end in a traceback, a hang, invalid GLSL or a
formatter that is not idempotent.  Deterministic when CI is set; new inputs each run elsewhere.
"""
from __future__ import annotations

import importlib.util
import os
import random
import sys
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, note, settings

from fuzzing import grammar
from fuzzing.lsp_driver import LspServer, session
from fuzzing.mutators import fuzz_inputs
from fuzzing.oracle import Finding, Outcome, examine
from fuzzing.reduce import minimise
from fuzzing.sandbox import Sandbox
from fuzzing.seeds import doc_programs, example_programs, seed_programs
from fuzzing.validate import glsl_error
from texgraph.diagnostics import CompileError
from texgraph.lang.parse import parse_text

ROOT = Path(__file__).resolve().parents[1]
CORPUS = ROOT / "tests" / "fuzz_corpus"
SAMPLE = 200
LSP_SESSIONS = 6
CI = bool(os.environ.get("CI"))

# Reproducers of open defects owned elsewhere: file name -> the defect (strict: fixing it fails
# the test until the entry goes).
XFAIL: dict[str, str] = {}
# What the sample tolerates while a defect above is open: (kind, summary) -> its reproducer.
KNOWN: dict[tuple[str, str], str] = {}


@pytest.fixture(scope="module")
def sandbox():
    with Sandbox() as box:
        yield box


def _report(findings: list[Finding]) -> str:
    return "\n".join(f"{f.kind} in {f.stage}: {f.summary}\n{f.detail[-1500:]}" for f in findings)


@settings(max_examples=SAMPLE, deadline=None, derandomize=CI, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture])
@given(data=fuzz_inputs())
def test_sample_of_the_campaign(sandbox, data):
    outcome = sandbox.run(data)
    note(f"input: {data!r}"[:4000])
    unknown = [f for f in outcome.findings if (f.kind, f.summary) not in KNOWN]
    assert unknown == [], _report(unknown)


def test_each_tolerated_defect_has_a_strict_reproducer():
    assert set(KNOWN.values()) <= set(XFAIL)
    assert all((CORPUS / name).is_file() for name in XFAIL)


def _corpus() -> list:
    return [pytest.param(p, id=p.name, marks=[pytest.mark.xfail(strict=True, reason=XFAIL[p.name])]
                         if p.name in XFAIL else []) for p in sorted(CORPUS.glob("*.tg"))]


@pytest.mark.parametrize("path", _corpus())
def test_saved_reproducers(sandbox, path):
    outcome = sandbox.run(path.read_bytes())
    assert outcome.findings == [], _report(outcome.findings)


def test_the_language_server_under_random_edits(tmp_path):
    rng = random.Random(0 if CI else None)
    server = LspServer(tmp_path)
    try:
        found = [session(server, rng.choice(seed_programs()), rng, edits=4) for _ in range(LSP_SESSIONS)]
    finally:
        server.stop()
    assert [f for fs in found for f in fs] == [], _report([f for fs in found for f in fs])


# ----------------------------------------------------------------- the harness itself can fail
def test_the_seeds_are_the_examples_and_the_docs_programs():
    examples, docs = example_programs(), doc_programs()
    assert len(examples) >= len(list((ROOT / "examples").glob("*.tg")))
    assert any(w.startswith("language.md") for w, _ in docs) and any(w.startswith("scenes.md") for w, _ in docs)
    assert seed_programs() == tuple(s for _, s in examples + docs)


@settings(max_examples=60, deadline=None, derandomize=CI, database=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
@given(src=grammar.programs())
def test_programs_written_from_the_grammar_parse(src):
    try:
        parse_text(src)
    except CompileError as e:
        # Only the checks after parsing (nesting depth) may refuse a sentence of the grammar.
        assert all("nested" in d.message for d in e.diagnostics), (src, e.diagnostics)


def _spin(data: bytes, path: Path, stage) -> Outcome:
    stage("spin" if data == b"spin" else "quick")
    while data == b"spin":
        pass
    return Outcome("compiled")


def test_the_sandbox_reports_a_hang_and_keeps_going():
    with Sandbox(_spin, cpu_limit=1, wall_limit=30) as box:
        t0 = time.monotonic()
        hung = box.run(b"spin")
        assert [(f.kind, f.stage) for f in hung.findings] == [("hang", "spin")]
        assert time.monotonic() - t0 < 20
        assert box.run(b"ok") == Outcome("compiled")


def test_the_oracle_sees_invalid_glsl_and_a_crash():
    assert glsl_error("#version 330\nvoid main() { undeclared = 1; }\n", "glsl330")
    assert glsl_error("#version 330\nout vec4 c;\nvoid main() { c = vec4(1); }\n", "glsl330") is None
    with Sandbox() as box:
        outcome = box.run("output o: float = uv.x\n".encode())
        assert outcome == Outcome("compiled")
        rejected = examine(b"output o: float = nope\n", box.folder / "x.tg")
        assert rejected == Outcome("rejected")


def test_the_minimiser_keeps_the_failure():
    data = b"let a = 1\nlet b = boom(2)\noutput o: float = a\n"
    assert minimise(data, lambda d: b"boom" in d) == b"boom"


def _fuzz_script():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    spec = importlib.util.spec_from_file_location("fuzz_script", ROOT / "benchmarks" / "fuzz.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_campaign_rewrites_only_its_own_section():
    fuzz = _fuzz_script()
    page = "# Reliability\n\n## Input limits\n\ntheirs\n\n## Fuzz campaign\n\nold\n\n## Later\n\nkept\n"
    new = fuzz.replace_section(page, "## Fuzz campaign\n\nnew\n")
    assert new == "# Reliability\n\n## Input limits\n\ntheirs\n\n## Fuzz campaign\n\nnew\n\n## Later\n\nkept\n"
    assert fuzz.replace_section("# Reliability\n\n## Input limits\n\ntheirs\n", "## Fuzz campaign\n\nx\n") == \
        "# Reliability\n\n## Input limits\n\ntheirs\n\n## Fuzz campaign\n\nx\n"
