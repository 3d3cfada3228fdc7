"""``texgraph check`` and ``texgraph compile``."""
from __future__ import annotations

from pathlib import Path

import click

from .. import manifest
from ..backends.glsl import TARGETS, generate
from ..commandline import EXIT_OK, EXIT_USER, diagnosing, emit, nothing_to_render, report
from ..diagnostics import CompileError, Diagnostic, render_json
from ..passes import effects
from ..pipeline import input_files
from .shared import DERIVATIVES_OPTION, STDIN_NAME, check_output_paths, compile_source, write_output


@click.command("check")
@click.argument("files", nargs=-1, required=True, metavar="FILE...")
@click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text", show_default=True,
              help="text: diagnostics on stderr, and a summary line on success. json: one object {\"diagnostics\": [...]} "
                   "on stdout.")
def check(files: tuple[str, ...], fmt: str) -> int:
    """Check FILEs for mistakes without generating anything ('-': standard input); exit 1 if any
    has an error."""
    diags: list[Diagnostic] = []
    for f in files:
        try:
            diags.extend(compile_source(f).graph.warnings)
        except CompileError as e:
            diags.extend(e.diagnostics)
    errors = sum(d.severity == "error" for d in diags)
    if fmt == "json":
        emit(render_json(diags))
    else:
        report(diags)
        if not errors:
            click.echo(f"checked {_count(len(files), 'file')}: no errors, {_count(len(diags), 'warning')}", err=True)
    return EXIT_USER if errors else EXIT_OK


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


@click.command("compile")
@click.argument("file")
@click.option("--target", type=click.Choice(TARGETS), default="glsl330", show_default=True,
              help="glsl330: desktop GL 3.3; glsl450: Vulkan GLSL (std140 block, set 0 binding 0); "
                   "essl300: WebGL 2 / GLES 3.0.")
@click.option("-o", "--out", "out", metavar="PATH", help="Write the GLSL here instead of stdout ('-': stdout).")
@click.option("--standalone", is_flag=True, help="Emit a complete fragment shader that writes every output.")
@click.option("--reflect", metavar="OUT.json",
              help="Also write the interface manifest (uniforms, outputs, inputs); '-': stdout.")
@click.option("--output", "outputs", multiple=True, metavar="NAME",
              help="Emit only this output (repeatable); default: every output.")
@click.option("--dump-ir", is_flag=True,
              help="Print the IR after each pipeline stage to stderr (stdout keeps the GLSL).")
@click.option("--explain", is_flag=True,
              help="List on stderr every effect the GLSL includes (lights, intersections, derivatives, "
                   "mip chains, projections, helpers) and the node that needs it.")
@DERIVATIVES_OPTION
@diagnosing
def compile_command(file: str, target: str, out: str | None, standalone: bool, reflect: str | None,
                    outputs: tuple[str, ...], dump_ir: bool, explain: bool, derivatives: str) -> int:
    """Compile FILE ('-': standard input) to GLSL: one function per output (same input, same bytes)."""
    if out in (None, "-") and reflect == "-":
        raise CompileError(Diagnostic("the GLSL and the manifest cannot both go to standard output", None,
                                      hint="give -o PATH or --reflect PATH a file"))
    compiled = compile_source(file, list(outputs) or None, keep_stages=dump_ir, derivatives=derivatives)
    check_output_paths([p for p in (out, reflect) if p], input_files(compiled.graph, None if file == "-" else file))
    report(compiled.graph.warnings + nothing_to_render(compiled.graph, STDIN_NAME if file == "-" else file))
    for stage, text in compiled.stages:
        click.echo(f"---- IR after {stage} ----\n{text}", err=True)
    program = generate(compiled.graph, target, standalone=standalone)
    if explain:
        found = effects.analyse(compiled.graph)
        lines = [f"effects included in {file} ({len(found)}):"] + [f"  {e.line()}" for e in found]
        lines += [f"  GLSL helper '{h}': needed by {', '.join(repr(u) for u in users) or 'the emitter'}"
                  for h, users in program.helpers.items()]
        click.echo("\n".join(lines), err=True)
    write_output(out or "-", program.code)
    if reflect:
        base = None if reflect == "-" else Path(reflect).parent  # the manifest's paths are relative to it
        write_output(reflect, manifest.dumps(manifest.build(compiled.graph, program, standalone, base=base)))
    return EXIT_OK
