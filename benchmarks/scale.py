"""Peak memory and time of large bakes: ``texgraph render`` of a file (every output) at growing
sizes, each in its own process, its peak RSS read from the kernel when it ends (``os.wait4``'s
rusage: the same number as ``/usr/bin/time -v``'s "Maximum resident set size").

    python benchmarks/scale.py                        # rock.tg at 1024, 2048, 4096
    python benchmarks/scale.py --sizes 1024 16384     # the memory target of docs/scale.md
    python benchmarks/scale.py --sizes 4096 --workers 2   # also on a local two-worker Dask cluster

Prints a Markdown table (size, seconds, peak RSS in MiB, RSS / the 1024² peak) and checks the
target: a bake's peak within 1.5× the 1024² peak plus 256 MiB.  With ``--workers N`` each size is
also rendered with ``--workers N`` (the client's peak RSS; the workers are separate processes) and
the images compared with the single-process ones, byte for byte.
"""
from __future__ import annotations

import argparse
import filecmp
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def bake(file: Path, size: int, out: Path, extra: list[str]) -> tuple[float, float]:
    """Seconds and peak RSS (MiB) of one render process."""
    cmd = [sys.executable, "-m", "texgraph", "render", str(file), "--out-dir", str(out), "--size", str(size), *extra]
    start = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - start
    proc.returncode = os.waitstatus_to_exitcode(status)
    err = proc.stderr.read().decode(errors="replace")
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed ({proc.returncode}):\n{err}")
    return seconds, usage.ru_maxrss / 1024  # Linux: KiB


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--file", default=str(ROOT / "examples" / "rock.tg"))
    ap.add_argument("--sizes", type=int, nargs="+", default=[1024, 2048, 4096])
    ap.add_argument("--ext", default="png", choices=["png", "exr", "tif"])
    ap.add_argument("--workers", type=int, default=None, help="also render on a local Dask cluster of N workers")
    ap.add_argument("--keep", metavar="DIR", help="write the images here instead of a temporary folder")
    args = ap.parse_args()
    file = Path(args.file)
    rows = []
    with tempfile.TemporaryDirectory(dir=args.keep) as tmp:
        base = None
        for size in args.sizes:
            one = Path(tmp) / f"one-{size}"
            seconds, rss = bake(file, size, one, ["--ext", args.ext])
            base = base if base is not None else (rss if size == 1024 else None)
            rows.append((size, "1 process", seconds, rss))
            print(f"{size}²  1 process  {seconds:8.1f} s  {rss:8.0f} MiB", file=sys.stderr, flush=True)
            if args.workers:
                many = Path(tmp) / f"dask-{size}"
                seconds, rss = bake(file, size, many, ["--ext", args.ext, "--workers", str(args.workers)])
                same = all(filecmp.cmp(p, many / p.name, shallow=False) for p in one.iterdir())
                rows.append((size, f"--workers {args.workers}" + ("" if same else " (IMAGES DIFFER)"), seconds, rss))
                print(f"{size}²  --workers {args.workers}  {seconds:8.1f} s  {rss:8.0f} MiB (client)  "
                      f"{'same bytes' if same else 'DIFFERENT'}", file=sys.stderr, flush=True)
            for p in one.iterdir():
                p.unlink()
    print("| size | how | seconds | peak RSS (MiB) | vs 1024² |\n|---|---|---:|---:|---:|")
    for size, how, seconds, rss in rows:
        ratio = f"{rss / base:.2f}×" if base else "–"
        print(f"| {size}² | {how} | {seconds:.1f} | {rss:.0f} | {ratio} |")
    if base is not None:
        limit = 1.5 * base + 256
        worst = max(r[3] for r in rows if r[1] == "1 process")
        print(f"\ntarget: every peak within 1.5 × {base:.0f} + 256 = {limit:.0f} MiB; largest {worst:.0f} MiB: "
              f"{'met' if worst <= limit else 'NOT MET'}")
        return 0 if worst <= limit else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
