"""``texgraph ops`` (the op reference), ``texgraph lsp`` (the language server) and ``texgraph fmt``
(the formatter)."""
from __future__ import annotations

import click

from .. import opsdoc
from ..commandline import EXIT_OK, EXIT_USER, diagnosing, emit, report
from ..diagnostics import CompileError
from ..fmt import expand, format_bytes, format_file, read_stdin
from ..lsp import DEFAULT_DEBOUNCE_MS
from .shared import write_output


@click.command("ops")
@click.argument("name", required=False)
@click.option("--format", "fmt", type=click.Choice(["text", "markdown", "derivatives"]), default="text",
              show_default=True,
              help=f"markdown is docs/ops.md ({opsdoc.REGENERATE}); derivatives is the rules table of "
                   f"{opsdoc.DERIVATIVES_DOC}.")
@diagnosing
def ops(name: str | None, fmt: str) -> int:
    """List every op with its signature and documentation (or just op NAME), with the operators,
    constructors, built-in inputs and constants."""
    emit(opsdoc.render(fmt, name), nl=False)
    return EXIT_OK


@click.command("lsp")
@click.option("--debounce-ms", type=click.IntRange(0, 10_000), default=DEFAULT_DEBOUNCE_MS, show_default=True,
              help="How long to wait after an edit before checking the document again.")
def lsp(debounce_ms: int) -> int:
    """Run the language server on stdin and stdout, for editors: diagnostics as you type, hover,
    completion, go to definition, references, outline, rename and formatting (docs/editor.md)."""
    from ..lsp.server import run  # pygls is loaded only by this command

    run(debounce_ms)
    return EXIT_OK


@click.command("fmt")
@click.argument("files", nargs=-1, required=True, metavar="FILE...")
@click.option("--check", is_flag=True,
              help="Change nothing: list on stdout each file that would change; exit 1 if any would.")
@diagnosing
def fmt_command(files: tuple[str, ...], check: bool) -> int:
    """Rewrite FILEs (and the .tg files under folders) in the canonical layout, keeping comments.

    Only files that change are written (to a temporary file renamed over the original), each
    named on stderr. '-' reads a file from stdin and writes it formatted to stdout. Exit 1 if a
    file does not parse (it is left alone) or, with --check, if any file would change."""
    failed = changed = False
    for f in expand(list(files)):
        try:
            if f == "-":
                data = read_stdin()
                new = format_bytes(data, "<stdin>")
            else:
                data, new = format_file(f)
        except CompileError as e:
            report(e.diagnostics)
            failed = True
            continue
        differs = new.encode("utf-8") != data
        changed |= differs
        if check:
            if differs:
                emit("<stdin>" if f == "-" else f)
        elif f == "-":
            emit(new, nl=False)
        elif differs:
            write_output(f, new)
            click.echo(f"formatted {f}", err=True)
    return EXIT_USER if failed or (check and changed) else EXIT_OK
