"""The MaterialX commands: ``import-mtlx``, ``export-mtlx`` and ``mtlx-crosscheck`` (docs/materialx.md;
``crosscheck --against materialx``, texgraph/commands/crosscheck.py, runs the last).

Each says clearly when the ``materialx`` package is missing (the optional extra ``texgraph[mtlx]``)
and exits 1, as for any other mistake a user can fix.
"""
from __future__ import annotations

import json
from pathlib import Path

import click

from ..commandline import EXIT_OK, diagnosing, emit, parse_size, report, size_option
from ..io.atomic import atomic_path
from . import materialx
from .check import EXIT_FAIL, check_file
from .export import export_file
from .translate import import_document


def _write(text: str, out: str | None) -> None:
    if out in (None, "-"):
        emit(text, nl=False)
    else:
        with atomic_path(out) as tmp:
            Path(tmp).write_text(text, encoding="utf-8")


@click.command("import-mtlx")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("-o", "--out", "out", metavar="FILE.tg", help="Write the .tg file here instead of stdout ('-': stdout).")
@click.option("--scene", is_flag=True, help="Also declare a preview scene: each material's surface on a sphere.")
@diagnosing
def import_command(file: str, out: str | None, scene: bool) -> int:
    """Translate the node graphs of the MaterialX document FILE into a .tg file (formatted as
    texgraph fmt does): interface inputs become params, nodes lets, outputs outputs; a node texgraph
    cannot translate is an error naming it, its type and its line (docs/materialx.md)."""
    materialx()
    out_dir = Path(out).parent if out not in (None, "-") else Path(file).parent
    text, warnings = import_document(file, out_dir, scene=scene)
    report(warnings)
    _write(text, out)
    return EXIT_OK


@click.command("export-mtlx")
@click.argument("file", type=click.Path(dir_okay=False))
@click.option("-o", "--out", "out", metavar="FILE.mtlx", help="Write the document here instead of stdout ('-': stdout).")
@diagnosing
def export_command(file: str, out: str | None) -> int:
    """Write the outputs of the .tg FILE as a MaterialX document: one node graph of standard-library
    nodes, its params as interface inputs; an op without a MaterialX counterpart is an error that
    names it and says why. The document is checked with MaterialX's validator."""
    materialx()
    _write(export_file(file, Path(out).parent if out not in (None, "-") else None), out)
    return EXIT_OK


def crosscheck_materialx(file: str, size: str, as_json: bool) -> int:
    """Render the MaterialX document ``file`` three ways (MaterialX's generated GLSL, texgraph's
    interpreter and GLSL of the imported graph) and report each pair per output: JSON on stdout, or
    one line per output on stderr; the exit status (3 when MaterialX's and texgraph's differ by more
    than the tolerance).  Both ``crosscheck --against materialx`` and ``mtlx-crosscheck`` run it."""
    materialx()
    w, h = parse_size(size)
    result = check_file(file, w, h)
    if as_json:
        emit(json.dumps(result, indent=2))
    else:
        for name, r in result["outputs"].items():
            status = "ok" if r["pass"] else "FAIL"
            pairs = ", ".join(f"{k} {v['max']:.3g}" for k, v in r["pairs"].items())
            click.echo(f"{status} {name}: {pairs} (tolerance {r['tolerance']:.3g})", err=True)
    return EXIT_OK if result["pass"] else EXIT_FAIL


@click.command("mtlx-crosscheck")
@click.argument("file", type=click.Path(dir_okay=False))
@size_option("128x128")
@click.option("--json", "as_json", is_flag=True, help="Print the report as JSON on stdout.")
@diagnosing
def crosscheck_command(file: str, size: str, as_json: bool) -> int:
    """Render the MaterialX document FILE three ways: MaterialX's own generated GLSL, and texgraph's
    interpreter and GLSL of the imported graph, all on one GL context; report every pair's largest
    difference per output. Exit 3 when MaterialX's GLSL and texgraph's differ by more than the
    tolerance (docs/materialx.md). The same as crosscheck --against materialx."""
    return crosscheck_materialx(file, size, as_json)
