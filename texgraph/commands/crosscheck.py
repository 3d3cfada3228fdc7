"""``texgraph crosscheck``: texgraph's interpreter against its GLSL (texgraph/crosscheck.py), or with
``--against materialx`` a MaterialX document rendered by three evaluators, MaterialX's generated GLSL
beside texgraph's interpreter and GLSL of the imported graph (texgraph/mtlx/check.py).

The two checks live in modules of one layer that do not know each other; this command, above both,
takes the options of texgraph's own check unchanged and adds ``--against``.
"""
from __future__ import annotations

import click

from .. import crosscheck as own
from ..commandline import EXIT_USER, diagnosing, report
from ..diagnostics import Diagnostic
from ..mtlx.commands import crosscheck_materialx

AGAINST = ("materialx",)
# Options of texgraph's own check that a MaterialX document's check has no use for.
_OWN_ONLY = {"heatmap_path": "--heatmap", "sets": "--set", "calibrated": "--calibrated",
             "profile_file": "--profile", "refresh": "--probe"}


def _run(ctx: click.Context, against: str | None, **options) -> None:
    """Run texgraph's own cross-check, or MaterialX's with ``--against materialx``."""
    if against is None:
        ctx.invoke(own.crosscheck_command, **options)
        return
    given = [flag for name, flag in _OWN_ONLY.items() if options.get(name) not in (None, False, ())]
    if given:
        report([Diagnostic(f"{', '.join(given)} cannot be combined with --against {against}", None,
                           hint="--against materialx takes --size and --json")])
        ctx.exit(EXIT_USER)
    ctx.exit(diagnosing(crosscheck_materialx)(options["file"], options["size"], options["as_json"]))


crosscheck_command = click.Command(
    "crosscheck", callback=click.pass_context(_run),
    params=[*own.crosscheck_command.params,
            click.Option(["--against"], type=click.Choice(AGAINST),
                         help="Check the MaterialX document FILE instead: MaterialX's generated GLSL, texgraph's "
                              "interpreter and texgraph's GLSL of the imported graph, every pair per output "
                              "(needs the materialx extra; docs/materialx.md).")],
    help=own.crosscheck_command.help + "\n\nWith --against materialx, FILE is a MaterialX document rendered by "
         "three evaluators, MaterialX's generated GLSL and texgraph's interpreter and GLSL of the imported graph, "
         "on one GL context; every pair's largest difference is reported per output, and the exit status is 3 "
         "when MaterialX's and texgraph's differ by more than 1e-4 times max(1, |value|) (docs/materialx.md).")
