"""Run every benchmark and write docs/performance.md:  python benchmarks/run_all.py

Takes about four minutes on two cores.  Needs an OpenGL context (a GPU, or Mesa's llvmpipe) and
the bench extra (``pip install -e '.[bench]'``: MaterialX for benchmarks/materialx.py).
"""
from __future__ import annotations

import datetime
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import compile_time  # noqa: E402
import fbm  # noqa: E402
import glsl_size  # noqa: E402
import materialx  # noqa: E402
import noise_basis  # noqa: E402
import scaling  # noqa: E402
import scene_effects  # noqa: E402
import startup  # noqa: E402
from common import ROOT, machine_facts, table  # noqa: E402

from texgraph.backends import gl  # noqa: E402

OUT = ROOT / "docs" / "performance.md"
# Sections written by hand, kept at the end of the page (their measurements are on other pages).
HAND_WRITTEN = """## Large bakes: memory and clusters

`texgraph render` streams its images a strip of tiles at a time, so peak memory no longer grows
with the image (rock.tg, every output: 103 MiB at 1024² and **314 MiB at 16384²**, within the
target of 1.5 × 103 + 256 = 411 MiB; whole-image writes took 174 MiB at 1024² and 5,718 MiB at
8192²). The measurements, UDIM bakes, graphs of 10,000 and 50,000 nodes on GL, and rendering on a
Dask cluster are in [docs/scale.md](scale.md) (`benchmarks/scale.py`, `benchmarks/scaling.py --gl`).
"""


def main() -> None:
    sections = [compile_time.run(), scaling.run(), glsl_size.run(), fbm.run(), materialx.run(), noise_basis.run(),
                scene_effects.run(),
                startup.run(), startup.gl_run()]
    facts = machine_facts() + [("GL renderer", gl.renderer()),
                               ("measured", datetime.date.today().isoformat())]
    doc = "\n".join([
        "# Performance",
        "",
        "Measured by the scripts in `benchmarks/`; regenerate this page with",
        "",
        "```sh",
        ".venv/bin/python benchmarks/run_all.py",
        "```",
        "",
        "Each section is also a script of its own (`benchmarks/compile_time.py`, `glsl_size.py`, "
        "`fbm.py`, `materialx.py`, `noise_basis.py`, `scene_effects.py`, `scaling.py`, `startup.py`) that prints its table. Ratios compare runs made in the same process; times are "
        "wall-clock medians. No test asserts on time.",
        "",
        table(["machine", ""], facts),
        "",
        *[s.rstrip() + "\n" for s in sections],
        HAND_WRITTEN,
    ])
    OUT.write_text(doc, encoding="utf-8")
    print(f"wrote {OUT.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
