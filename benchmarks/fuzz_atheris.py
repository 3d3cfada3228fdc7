"""Coverage-guided fuzzing with atheris (libFuzzer for Python; the ``bench`` extra):
``python benchmarks/fuzz_atheris.py FINDINGS.jsonl CORPUS_DIR [libFuzzer flags]``.

texgraph and lark are instrumented, so libFuzzer keeps the inputs that reach new branches of the
parser, the resolver, the passes, the GLSL emitter and the formatter.  Each input goes through the
harness's oracle in process (library, glslangValidator, fmt; the command line is left to the
sandboxed campaign); a failure is appended to FINDINGS.jsonl rather than stopping the run, and
libFuzzer's ``-timeout`` stops it on a hang (benchmarks/fuzz.py counts those and starts it again).
"""
from __future__ import annotations

import json
import sys
import tempfile
from pathlib import Path

import atheris

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

with atheris.instrument_imports(include=["texgraph", "lark"]):
    from fuzzing.oracle import examine
    from fuzzing.seeds import link_resources

FOLDER = Path(tempfile.mkdtemp(prefix="texgraph-atheris-"))
link_resources(FOLDER)
FINDINGS = Path(sys.argv.pop(1))


def one_input(data: bytes) -> None:
    """libFuzzer's entry point: one input through the oracle, its failures recorded."""
    outcome = examine(data, FOLDER / "input.tg", cli_checks=False)
    if outcome.findings:
        with FINDINGS.open("a", encoding="utf-8") as f:
            for finding in outcome.findings:
                f.write(json.dumps({**finding.__dict__, "input": data.decode("utf-8", "backslashreplace")}) + "\n")


if __name__ == "__main__":
    atheris.Setup(sys.argv, one_input)
    atheris.Fuzz()
