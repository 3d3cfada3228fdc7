"""What several commands share: writing text outputs, checking output paths, compiling a file or
standard input, and the ``--derivatives`` option."""
from __future__ import annotations

import click

from ..commandline import emit
from ..diagnostics import CompileError, Diagnostic
from ..fmt import read_stdin
from ..io.atomic import OutputError, check_outputs, write_text
from ..lang.parse import decode_source
from ..passes.derive import DERIVATIVES
from ..pipeline import Compiled, compile_file, compile_text


def write_output(path: str, text: str) -> None:
    """Write an output file ('-': standard output) by the rules of :mod:`texgraph.io.atomic`."""
    if path == "-":
        emit(text, nl=False)
        return
    try:
        write_text(path, text)
    except OSError as e:
        raise CompileError(Diagnostic(f"cannot write '{path}': {e.strerror or e}", None)) from None


def check_output_paths(outputs: list[str], inputs: list[str]) -> None:
    """No output may be an input of the run, nor two outputs one file (before anything is written)."""
    try:
        check_outputs(outputs, inputs)
    except OutputError as e:
        raise CompileError(Diagnostic(f"cannot write: {e.strerror}", None,
                                      hint="choose another output path")) from None


STDIN_NAME = "<stdin>"  # how diagnostics name a source read from standard input ('-')


def compile_source(file: str, outputs: list[str] | None = None, **options) -> Compiled:
    """Compile a file, or standard input for '-' (its imports resolve from the working directory)."""
    if file != "-":
        return compile_file(file, outputs, **options)
    return compile_text(decode_source(STDIN_NAME, read_stdin()), STDIN_NAME, outputs, **options)




DERIVATIVES_OPTION = click.option(
    "--derivatives", type=click.Choice(DERIVATIVES), default="analytic", show_default=True,
    help="analytic: dx, dy and filterwidth are the compiler's exact derivatives (both backends agree); "
         "hardware: GLSL dFdx, dFdy and fwidth of the value, differences across 2x2 pixel quads "
         "(GL only: the cpu backend keeps the analytic ones).")
