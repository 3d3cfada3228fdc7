"""How small a bug the cross-check catches, with the specification bound and the calibrated one.

For every example, this plants mutations of relative size 1e-3, 1e-4, 1e-5 and 1e-6 into a copy
of the generated GLSL (the interpreter is left alone, as the definition) and runs the cross-check
against the unmutated interpreter with both bounds:

* **fade**: Perlin's fade coefficient, ``f * 6.0`` in ``tg_perlin``, times 1 + r;
* **weight**: the explicit texture filter's second tap weight ``c`` (bilinear, sharp) times 1 + r;
* **mapping**: the bake's coordinates (``uv``, ``position``, a scene's ``world_position``) as the
  output functions read them, times 1 + r (a mapping's scale off by r);
* **colour**: every colour literal of the output functions (a decoded colour: ``vec3(r, g, b)``
  with fractional components) times 1 + r.

A mutation that does not apply to an example (no noise, no texture) is '—'.  It also reports,
per bound, whether the unmutated code passes (no false alarm) and the headroom: the largest
tolerance over the largest observed difference, the difference taken as at least one float32 ulp
of the output's largest value (a difference of 0, bit-identical output, has no ratio otherwise).

    python benchmarks/gate_sensitivity.py [--size 64] [--write] [--only NAME ...]

``--write`` replaces the table between the markers in docs/crosscheck.md.  The same script runs
unchanged on any GL implementation; its profile is the cached one of the renderer in use.
"""
from __future__ import annotations

import argparse
import dataclasses
import re
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from texgraph import crosscheck as cc  # noqa: E402
from texgraph.backends import gl  # noqa: E402
from texgraph.pipeline import compile_file  # noqa: E402
from texgraph.scene import render as scene_render  # noqa: E402

SIZES = (1e-3, 1e-4, 1e-5, 1e-6)
DOC = ROOT / "docs" / "crosscheck.md"
BEGIN, END = "<!-- sensitivity:begin -->", "<!-- sensitivity:end -->"


def _k(r: float) -> str:
    return repr(float(np.float32(1.0 + r)))


def _bodies(code: str, fn) -> str:
    """``fn`` applied to the text of every output function's body (``tg_out_*``)."""
    out, pos = [], 0
    for m in re.finditer(r"^\w+ tg_out_\w+\([^)]*\) \{\n", code, re.M):
        end = code.index("\n}\n", m.end())
        out += [code[pos:m.end()], fn(code[m.end():end])]
        pos = end
    out.append(code[pos:])
    return "".join(out)


def fade(code: str, r: float) -> str:
    return code.replace("f * (f * 6.0 - 15.0)", f"f * (f * (6.0 * {_k(r)}) - 15.0)")


def weight(code: str, r: float) -> str:
    return code.replace("a.w = vec4(1.0 - c, c, 0.0, 0.0);", f"a.w = vec4(1.0 - c, c * {_k(r)}, 0.0, 0.0);")


def mapping(code: str, r: float) -> str:
    pattern = re.compile(r"\btg_in_(uv|position|world_position)\b(?!_)")
    return _bodies(code, lambda body: pattern.sub(lambda m: f"({m.group(0)} * {_k(r)})", body))


_COLOUR = re.compile(r"vec3\((-?\d+\.\d+(?:e-?\d+)?), (-?\d+\.\d+(?:e-?\d+)?), (-?\d+\.\d+(?:e-?\d+)?)\)")


def colour(code: str, r: float) -> str:
    def scale(m):
        vals = [float(v) for v in m.groups()]
        if all(v == int(v) for v in vals):
            return m.group(0)  # a direction or an axis, not a colour
        return f"(vec3({', '.join(m.groups())}) * {_k(r)})"
    return _bodies(code, lambda body: _COLOUR.sub(scale, body))


MUTATIONS = {"fade": fade, "weight": weight, "mapping": mapping, "colour": colour}


class _Mutated:
    """While active, the GL runner's generated GLSL goes through ``mutate``."""

    def __init__(self, mutate):
        self.mutate, self.saved = mutate, gl.generate

    def __enter__(self):
        saved, mutate = self.saved, self.mutate

        def generate(*args, **kwargs):
            prog = saved(*args, **kwargs)
            return dataclasses.replace(prog, code=mutate(prog.code))
        gl.generate = generate

    def __exit__(self, *exc):
        gl.generate = self.saved


def _applies(graph, mutate) -> bool:
    code = gl.generate(graph, "glsl330", standalone=True).code
    return mutate(code, 1e-3) != code


def _headroom(reports, cpu) -> float:
    worst = 0.0
    for o in reports:
        top = float(np.max(np.abs(cpu[o.name][np.isfinite(cpu[o.name])]), initial=0.0))
        floor = float(np.spacing(np.float32(max(top, 2.0**-126))))
        worst = max(worst, o.tolerance / max(o.max_abs, floor))
    return worst


def check(path: Path, size: int, precision) -> dict:
    graph = compile_file(path).graph
    extra = scene_render.mesh_records(graph, size, size, cc.REFERENCE.mesh_pass)
    cpu = cc.REFERENCE.render(graph, size, size, extra=extra)
    ref = cc.REFERENCE.render(graph, size, size, extra=extra, precision="f64")
    bounds = {"spec": cc.tolerance(graph, size, size, extra=extra),
              "calibrated": cc.tolerance(graph, size, size, extra=extra, precision=precision)}

    def verdicts(gpu) -> dict[str, list]:
        return {k: [cc.compare(n, cpu[n], gpu[n], ref[n], b.tolerance[n], b.flagged[n]) for n in graph.outputs]
                for k, b in bounds.items()}

    plain = verdicts(cc.CHECKED.render(graph, size, size, extra=extra))
    row = {"name": path.stem, "outputs": len(graph.outputs)}
    for k, reports in plain.items():
        row[f"{k}_pass"] = all(o.passed for o in reports)
        row[f"{k}_headroom"] = _headroom(reports, cpu)
        row[f"{k}_tolerance"] = max(o.tolerance for o in reports)
    row["max_abs"] = max(o.max_abs for o in plain["spec"])
    for fam, mutate in MUTATIONS.items():
        if not _applies(graph, mutate):
            row[fam] = None
            continue
        caught = {"spec": [], "calibrated": []}
        for r in SIZES:
            with _Mutated(lambda code, r=r: mutate(code, r)):
                gpu = cc.CHECKED.render(graph, size, size, extra=extra)
            for k, reports in verdicts(gpu).items():
                if not all(o.passed for o in reports):
                    caught[k].append(r)
        row[fam] = caught
    return row


def _smallest(caught: list[float]) -> str:
    """The smallest size caught, when every larger one is caught too ('none' otherwise)."""
    best = None
    for r in SIZES:
        if r not in caught:
            break
        best = r
    return "none" if best is None else f"{best:.0e}".replace("e-0", "e-")


def table(rows: list[dict], size: int, renderer: str, precision, seconds: float) -> str:
    lines = [f"Measured on {renderer}, {size}×{size} pixels per example, by "
             f"`python benchmarks/gate_sensitivity.py --write` in {seconds:.0f} s; calibrated bound: "
             f"{precision.describe()}.",
             "",
             "Each mutation cell gives the smallest relative size caught (every larger one caught too) with "
             "the spec bound / the calibrated one; '—': the example has nothing to mutate there. Headroom: the "
             "largest tolerance over the largest difference (at least an ulp of the output) on the unmutated code.",
             "",
             "| example | unmutated spec / cal. | headroom spec | headroom cal. | fade | weight | mapping | colour |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cells = []
        for fam in MUTATIONS:
            c = r[fam]
            cells.append("—" if c is None else f"{_smallest(c['spec'])} / {_smallest(c['calibrated'])}")
        ok = f"{'pass' if r['spec_pass'] else 'FAIL'} / {'pass' if r['calibrated_pass'] else 'FAIL'}"
        lines.append(f"| {r['name']} | {ok} | {r['spec_headroom']:.3g}× | {r['calibrated_headroom']:.3g}× | "
                     + " | ".join(cells) + " |")
    return "\n".join(lines)


def summary(rows: list[dict]) -> list[str]:
    """Where the target (calibrated: every mutation ≥ 1e-5 caught, no false alarm, headroom ≤ 100×) is missed."""
    misses = []
    for r in rows:
        if not r["calibrated_pass"]:
            misses.append(f"{r['name']}: false alarm on the unmutated code")
        if r["calibrated_headroom"] > 100:
            misses.append(f"{r['name']}: calibrated headroom {r['calibrated_headroom']:.3g}×")
        for fam in MUTATIONS:
            c = r[fam]
            if c is not None and not {1e-3, 1e-4, 1e-5} <= set(c["calibrated"]):
                misses.append(f"{r['name']}: {fam} mutation of {max(set(SIZES[:3]) - set(c['calibrated'])):.0e} missed")
    return misses


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--write", action="store_true", help="replace the table in docs/crosscheck.md")
    ap.add_argument("--only", nargs="*", help="example names (default: every examples/*.tg)")
    args = ap.parse_args(argv)
    precision, warnings = cc.calibrated()
    for w in warnings:
        print("warning:", w, file=sys.stderr)
    paths = sorted((ROOT / "examples").glob("*.tg"))
    if args.only:
        paths = [p for p in paths if p.stem in args.only]
    start = time.perf_counter()
    rows = []
    for p in paths:
        t0 = time.perf_counter()
        rows.append(check(p, args.size, precision))
        print(f"{p.stem}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    text = table(rows, args.size, cc.CHECKED.renderer(), precision, time.perf_counter() - start)
    misses = summary(rows)
    text += "\n\n" + ("Target met on every example." if not misses else
                      "Target missed: " + "; ".join(misses) + ".")
    print(text)
    if args.write:
        doc = DOC.read_text(encoding="utf-8")
        if BEGIN not in doc:
            raise SystemExit(f"{DOC} has no {BEGIN} marker")
        head, rest = doc.split(BEGIN, 1)
        tail = rest.split(END, 1)[1]
        DOC.write_text(head + BEGIN + "\n" + text + "\n" + END + tail, encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
