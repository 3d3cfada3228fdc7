"""The long fuzz campaign: ``python benchmarks/fuzz.py --count 10000``.

Draws inputs from the harness's strategies (tests/fuzzing: mutated examples and docs programs,
programs written from the grammar, byte-level changes), runs each in a sandbox through check,
compile to every target with glslangValidator, fmt and the command line, every ``--lsp-every``-th
also through the language server, minimises each distinct failure, saves the reproducers
(``--save``) and rewrites its own section of docs/reliability.md (the rest of the page is kept).
``--atheris-seconds N`` adds a coverage-guided run (atheris, libFuzzer for Python: the ``bench``
extra) seeded with the examples and the docs' programs (benchmarks/fuzz_atheris.py).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from common import ROOT, machine_facts, table

sys.path.insert(0, str(ROOT / "tests"))

from fuzzing import campaign  # noqa: E402
from fuzzing.oracle import KINDS  # noqa: E402
from fuzzing.seeds import seed_programs  # noqa: E402

HEADING = "## Fuzz campaign"
PAGE = ROOT / "docs" / "reliability.md"
TITLE = "# Reliability\n"
LABELS = {"traceback": "tracebacks", "hang": "hangs over 10 s of CPU", "invalid_glsl": "invalid GLSL",
          "fmt": "fmt not idempotent or changing the GLSL", "cli": "CLI exit status wrong",
          "lsp": "language-server handler failures"}


def replace_section(page: str, section: str, heading: str = HEADING) -> str:
    """``page`` with the section under ``heading`` (up to the next ``## `` heading) replaced by
    ``section``, or with ``section`` appended when there is none."""
    lines = page.splitlines(keepends=True)
    start = next((i for i, line in enumerate(lines) if line.rstrip() == heading), None)
    if start is None:
        return page.rstrip("\n") + "\n\n" + section if page.strip() else TITLE + "\n" + section
    end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
    tail = "".join(lines[end:])
    return "".join(lines[:start]) + section + ("\n" + tail if tail else "")


def atheris_run(seconds: int) -> dict:
    """A coverage-guided run of ``seconds`` (restarted after each hang libFuzzer stops on)."""
    with tempfile.TemporaryDirectory(prefix="texgraph-atheris-") as tmp:
        corpus, found = Path(tmp) / "corpus", Path(tmp) / "findings.jsonl"
        corpus.mkdir()
        for i, src in enumerate(seed_programs()):
            (corpus / f"seed{i}.tg").write_text(src, encoding="utf-8")
        script = ROOT / "benchmarks" / "fuzz_atheris.py"
        deadline, runs, timeouts, log = time.monotonic() + seconds, 0, 0, ""
        while (left := int(deadline - time.monotonic())) > 5:
            r = subprocess.run([sys.executable, str(script), str(found), str(corpus), f"-max_total_time={left}",
                                "-timeout=10", "-rss_limit_mb=4096", f"-artifact_prefix={tmp}/", "-print_final_stats=1"],
                               capture_output=True, text=True, errors="replace")
            runs += 1
            log = r.stderr
            timeouts += "ERROR: libFuzzer: timeout" in log
            if r.returncode == 0 or "ERROR: libFuzzer: timeout" not in log:
                break
        execs = [int(line.rsplit(":", 1)[1]) for line in log.splitlines() if line.startswith("stat::number_of_executed_units")]
        cov = [line for line in log.splitlines() if " cov: " in line]
        findings = [json.loads(line) for line in found.read_text().splitlines()] if found.exists() else []
        return {"seconds": seconds, "executions": execs[-1] if execs else 0, "hangs": timeouts, "runs": runs,
                "corpus": len(list(corpus.iterdir())), "findings": findings,
                "coverage": cov[-1].split(" cov: ")[1].split()[0] if cov else "?"}


def section(fig: campaign.Figures, count: int, seed_value: int, jobs: int, lsp_every: int, fuzzed: dict | None) -> str:
    """The Markdown section of a campaign's figures."""
    rows = [("inputs", fig.inputs), ("rejected cleanly (a diagnostic, exit 1)", fig.rejected),
            ("compiled", fig.compiled), ("language-server sessions (of those inputs)", fig.lsp_sessions)]
    rows += [(LABELS[k], fig.failing[k]) for k in KINDS]
    rows += [("time", f"{fig.seconds:.0f} s ({jobs} worker{'s' if jobs > 1 else ''})")]
    out = [HEADING, "",
           f"`python benchmarks/fuzz.py --count {count} --seed {seed_value} --jobs {jobs} --lsp-every {lsp_every}`"
           " (tests/fuzzing): each input is a mutated example or docs program, a program written from the grammar, "
           "or a byte-level change of either; it runs in a sandboxed worker (10 s of CPU per stage) through "
           "`check`, compile to glsl330, glsl450 and essl300 with glslangValidator, `fmt` (idempotent, and "
           "the formatted source compiles to the same GLSL) and the command line (`check`, `compile`, `fmt -`); "
           f"every {lsp_every}th also through the language server (random edits and requests at random "
           "positions, past the end included). An input counts once per kind of failure it shows.", "",
           table(("", "inputs"), rows), ""]
    if fig.failures:
        out += ["Distinct failures (reproducers in tests/fuzz_corpus/ when minimised):", ""]
        out += [f"- {f.finding.kind} in {f.finding.stage} ({f.count} inputs): {f.finding.summary}"
                for f in sorted(fig.failures.values(), key=lambda f: -f.count)]
        out.append("")
    if fuzzed is not None:
        out += [f"Coverage-guided (atheris, libFuzzer for Python, seeded with the {len(seed_programs())} examples and "
                f"docs programs, in process): {fuzzed['executions']} executions in {fuzzed['seconds']} s, "
                f"coverage {fuzzed['coverage']} edges, {len(fuzzed['findings'])} failing inputs, "
                f"{fuzzed['hangs']} over 10 s.", ""]
    out += [table(("machine", ""), machine_facts()), ""]
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--count", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=2, help="sandboxed workers side by side")
    ap.add_argument("--lsp-every", type=int, default=20, help="every Nth input also through the language server")
    ap.add_argument("--atheris-seconds", type=int, default=0, help="add a coverage-guided run this long")
    ap.add_argument("--save", type=Path, default=None, help="write each failure's minimal reproducer here")
    ap.add_argument("--report", type=Path, default=None, help="write every failure as JSON here")
    ap.add_argument("--no-docs", action="store_true", help="do not touch docs/reliability.md")
    args = ap.parse_args()

    inputs = campaign.generate(args.count, args.seed)
    last = [0.0]

    def progress(fig: campaign.Figures) -> None:
        if time.monotonic() - last[0] > 30:
            last[0] = time.monotonic()
            print(f"{fig.inputs}/{len(inputs)} in {fig.seconds:.0f} s: {fig.failing}", file=sys.stderr, flush=True)

    fig = campaign.run(inputs, jobs=args.jobs, lsp_every=args.lsp_every, seed_value=args.seed, progress=progress)
    campaign.minimise_failures(fig)
    if args.save:  # before the coverage-guided run: the campaign's results are kept whatever it does
        for p in campaign.save(fig, args.save):
            print(f"saved {p}", file=sys.stderr)
    report = [{**f.finding.__dict__, "count": f.count, "input": (f.minimal or f.example).decode("utf-8", "backslashreplace")}
              for f in fig.failures.values()]
    if args.report:
        args.report.write_text(json.dumps(report, indent=1))
    fuzzed = atheris_run(args.atheris_seconds) if args.atheris_seconds else None
    if args.report and fuzzed:
        args.report.write_text(json.dumps(report + fuzzed["findings"], indent=1))
    text = section(fig, args.count, args.seed, args.jobs, args.lsp_every, fuzzed)
    print(text)
    if not args.no_docs:
        PAGE.write_text(replace_section(PAGE.read_text(encoding="utf-8") if PAGE.exists() else "", text),
                        encoding="utf-8")


if __name__ == "__main__":
    main()
