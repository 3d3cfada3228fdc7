"""The ``texgraph`` command line: a thin layer over the library.

stdout carries data (GLSL, JSON, the op reference); diagnostics, logs and progress go to stderr.
"""
from __future__ import annotations

import os
import sys
from pathlib import Path

import click

from . import __version__, manifest, opsdoc, watch
from .backends.registry import BACKENDS, DEFAULT as DEFAULT_BACKEND, help_text as backend_help
from .backends.glsl import TARGETS, generate
from .commandline import (EXIT_OK, EXIT_USER, StdoutFailed, abandon_stdout, diagnosing, emit, finish_stdout,
                          nothing_to_render, parse_size, progress_bar, report, set_option, size_option)
from .diagnostics import CompileError, Diagnostic, escape, render_json
from .fmt import expand, format_bytes, format_file, read_stdin
from .io import color, images
from .scene import render as scene_render
from .io.atomic import OutputError, check_outputs, install_signal_cleanup, write_text
from .ir import Graph
from .lsp import DEFAULT_DEBOUNCE_MS
from .params import Assignment, check_declared, overrides, parse_assignments
from .passes import effects
from .passes.derive import DERIVATIVES
from .lang.parse import decode_source
from .pipeline import Compiled, compile_file, compile_text, input_files

EXIT_INTERNAL = 4  # a bug in texgraph (the last-resort handler in _Group.main)
DEFAULT_TILE = 128  # cpu tiles of 128x128 pixels
MAX_TILE = 16384  # a tile larger than the largest image is the whole image
# click >= 8.2 raises this for a bare 'texgraph'; older versions print the help themselves.
_NO_ARGS_IS_HELP = getattr(click.exceptions, "NoArgsIsHelpError", ())


class _Group(click.Group):
    """Reports click's usage errors (unknown option, bad choice) as diagnostics with exit 1, like
    every other user mistake, instead of click's usage text and exit 2."""

    def main(self, *args, standalone_mode: bool = True, **kwargs):  # type: ignore[override]
        install_signal_cleanup()  # SIGTERM and SIGHUP remove temporary files on the way out
        try:
            code = super().main(*args, standalone_mode=False, **kwargs)
            finish_stdout()
        except StdoutFailed as e:
            abandon_stdout()
            click.echo(f"texgraph: cannot write to standard output: {e}", err=True)
            code = EXIT_USER
        except _NO_ARGS_IS_HELP as e:  # plain 'texgraph': the help, on stderr as click does
            click.echo(e.ctx.get_help(), err=True)
            code = EXIT_USER
        except click.ClickException as e:
            command = e.ctx.command_path if getattr(e, "ctx", None) else "texgraph"
            report([Diagnostic(e.format_message(), None, hint=f"'{command} --help' lists the options")])
            code = EXIT_USER
        except click.Abort:
            click.echo("texgraph: interrupted", err=True)
            code = EXIT_USER
        except Exception as e:  # a bug: every mistake in the input is a diagnostic before this
            if os.environ.get("TEXGRAPH_DEBUG"):
                raise
            summary = escape(f"{type(e).__name__}: {e}".splitlines()[0] if str(e) else type(e).__name__)[:300]
            click.echo(f"texgraph: internal error, please report it with the input: texgraph {__version__}: "
                       f"{summary} (TEXGRAPH_DEBUG=1 shows the traceback)", err=True)
            code = EXIT_INTERNAL
        if not standalone_mode:
            return code
        sys.exit(code if isinstance(code, int) else EXIT_OK)


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="texgraph")
def cli() -> None:
    """texgraph: compile texture graphs (.tg files) to GLSL and render them.

    Exit status: 0 success; 1 a mistake in the input or the command line (diagnostics on stderr);
    2 this machine cannot do what was asked (no OpenGL context for --backend gl: the message says
    what to install); 3 a failed crosscheck; 4 an internal error (a bug: please report it).
    """


def _write_text(path: str, text: str) -> None:
    """Write an output file ('-': standard output) by the rules of :mod:`texgraph.io.atomic`."""
    if path == "-":
        emit(text, nl=False)
        return
    try:
        write_text(path, text)
    except OSError as e:
        raise CompileError(Diagnostic(f"cannot write '{path}': {e.strerror or e}", None)) from None


def _check_outputs(outputs: list[str], inputs: list[str]) -> None:
    """No output may be an input of the run, nor two outputs one file (before anything is written)."""
    try:
        check_outputs(outputs, inputs)
    except OutputError as e:
        raise CompileError(Diagnostic(f"cannot write: {e.strerror}", None,
                                      hint="choose another output path")) from None


STDIN_NAME = "<stdin>"  # how diagnostics name a source read from standard input ('-')


def _compile(file: str, outputs: list[str] | None = None, **options) -> Compiled:
    """Compile a file, or standard input for '-' (its imports resolve from the working directory)."""
    if file != "-":
        return compile_file(file, outputs, **options)
    return compile_text(decode_source(STDIN_NAME, read_stdin()), STDIN_NAME, outputs, **options)


# ---------------------------------------------------------------------------------------- check
@cli.command()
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
            diags.extend(_compile(f).graph.warnings)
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


# -------------------------------------------------------------------------------------- compile
_DERIVATIVES_OPTION = click.option(
    "--derivatives", type=click.Choice(DERIVATIVES), default="analytic", show_default=True,
    help="analytic: dx, dy and filterwidth are the compiler's exact derivatives (both backends agree); "
         "hardware: GLSL dFdx, dFdy and fwidth of the value, differences across 2x2 pixel quads "
         "(GL only: the cpu backend keeps the analytic ones).")
@cli.command("compile")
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
@_DERIVATIVES_OPTION
@diagnosing
def compile_command(file: str, target: str, out: str | None, standalone: bool, reflect: str | None,
                    outputs: tuple[str, ...], dump_ir: bool, explain: bool, derivatives: str) -> int:
    """Compile FILE ('-': standard input) to GLSL: one function per output (same input, same bytes)."""
    if out in (None, "-") and reflect == "-":
        raise CompileError(Diagnostic("the GLSL and the manifest cannot both go to standard output", None,
                                      hint="give -o PATH or --reflect PATH a file"))
    compiled = _compile(file, list(outputs) or None, keep_stages=dump_ir, derivatives=derivatives)
    _check_outputs([p for p in (out, reflect) if p], input_files(compiled.graph, None if file == "-" else file))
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
    _write_text(out or "-", program.code)
    if reflect:
        base = None if reflect == "-" else Path(reflect).parent  # the manifest's paths are relative to it
        _write_text(reflect, manifest.dumps(manifest.build(compiled.graph, program, standalone, base=base)))
    return EXIT_OK


# --------------------------------------------------------------------------------------- render
def _render_options(backend: str, precision: str, tile: int | None, out: str | None, out_dir: str | None,
                    ext: str | None, files: tuple[str, ...]) -> list[Diagnostic]:
    """The option combinations render refuses, as diagnostics."""
    bad = []
    if (out is None) == (out_dir is None):
        bad.append(Diagnostic("give exactly one of -o FILE and --out-dir DIR", None,
                              hint="-o for one file, --out-dir for several"))
    if out is not None and len(files) > 1:
        bad.append(Diagnostic(f"-o names one image, but {len(files)} files were given", None,
                              hint="use --out-dir DIR: each output goes to DIR/<file>_<output>.<ext>"))
    if out is not None and ext is not None:
        bad.append(Diagnostic("--ext is for --out-dir; with -o the extension of its path picks the format", None))
    chosen = BACKENDS[backend]
    if precision not in chosen.precisions:
        able = " or ".join(b.name for b in BACKENDS.values() if precision in b.precisions)
        bad.append(Diagnostic(f"--precision {precision} needs --backend {able} ({backend} renders in "
                              f"{', '.join(chosen.precisions)})", None))
    if tile is not None and not chosen.tiled:
        bad.append(Diagnostic(f"--tile applies to --backend {' or '.join(b.name for b in BACKENDS.values() if b.tiled)}",
                              None))
    if tile is not None and not 1 <= tile <= MAX_TILE:
        bad.append(Diagnostic(f"--tile {tile} is outside 1..{MAX_TILE}", None))
    return bad


def _destinations(graph: Graph, file: str, out: str | None, out_dir: str | None, ext: str) -> dict[str, Path]:
    """Output name -> image path (see ``render --help``)."""
    names = list(graph.outputs)
    if out is not None:
        target = Path(out)
        if len(names) == 1:
            return {names[0]: target}
        return {n: target.with_name(f"{target.stem}_{n}{target.suffix}") for n in names}
    return {n: Path(out_dir) / f"{Path(file).stem}_{n}.{ext}" for n in names}


def _plan(graphs: list[tuple[str, Graph]], out: str | None, out_dir: str | None, ext: str, bits: int | None,
          half: bool) -> list[tuple[str, Graph, dict[str, Path]]]:
    """Each file's graph and image paths, checked before anything renders: every path's format
    and depth, and no two outputs writing one path."""
    plans = []
    seen: dict[Path, str] = {}
    for f, graph in graphs:
        dests = _destinations(graph, f, out, out_dir, ext)
        for path in dests.values():
            images.check_depth(path, bits, half)
            if path in seen:
                raise CompileError(Diagnostic(f"'{f}' and '{seen[path]}' would both write '{path}'", None,
                                              hint="render them into different --out-dir folders"))
            seen[path] = f
        plans.append((f, graph, dests))
    inputs = [i for f, graph in graphs for i in input_files(graph, f)]
    _check_outputs([str(p) for p in seen], inputs)
    return plans


@cli.command()
@click.argument("files", nargs=-1, required=True, metavar="FILE...")
@click.option("-o", "--out", "out", metavar="IMAGE", help="Write to IMAGE (.png, .exr or .tif); one FILE only.")
@click.option("--out-dir", metavar="DIR", help="Write DIR/<file stem>_<output>.<ext> for every output of every FILE.")
@click.option("--ext", type=click.Choice(images.EXTENSIONS), default=None,
              help="Image format with --out-dir  [default: png]")
@click.option("--output", "outputs", multiple=True, metavar="NAME", help="Render only this output (repeatable).")
@size_option()
@click.option("--backend", type=click.Choice(list(BACKENDS)), default=DEFAULT_BACKEND, show_default=True,
              help=backend_help())
@click.option("--precision", type=click.Choice(["f32", "f64"]), default="f32", show_default=True,
              help="Interpreter precision; f64 (the reference) is cpu-only.")
@set_option()
@click.option("--tile", type=int, default=None, metavar="N",
              help=f"cpu: evaluate in tiles of NxN pixels, bounding memory  [default: {DEFAULT_TILE}]")
@click.option("--bits", type=click.Choice(["8", "16"]), default=None, help="PNG/TIFF bits per channel  [default: 8]")
@click.option("--half", is_flag=True, help="EXR: 16-bit half floats instead of 32-bit floats.")
@click.option("--view", default=None, metavar="VIEW",
              help="A scene's colour in PNG/TIFF: the OpenColorIO view of the 'sRGB - Display' "
                   "display  [default: the config's default view]")
@_DERIVATIVES_OPTION
@diagnosing
def render(files: tuple[str, ...], out: str | None, out_dir: str | None, ext: str | None,
           outputs: tuple[str, ...], size: str, backend: str, precision: str, sets: tuple[str, ...],
           tile: int | None, bits: str | None, half: bool, view: str | None, derivatives: str) -> int:
    """Render the outputs of FILEs to images.

    With -o IMAGE and one output, that output goes to IMAGE. With several outputs (and no single
    --output), each goes beside IMAGE as <stem>_<output>.<ext>: -o out/m.png writes out/m_albedo.png,
    out/m_height.png, ... With --out-dir, DIR (created if missing) gets <file stem>_<output>.<ext>
    for every output of every FILE. With several FILEs, each takes the --set values of the params it
    declares.

    EXR keeps values as computed (linear float). PNG and TIFF hold 8 or 16 bits: colour outputs
    (color, rgba) are sRGB-encoded through OpenColorIO, alpha untouched; data outputs (float,
    vec2, vec3, vec4) are written raw; both are clamped to [0, 1]. In PNG and TIFF a vec2 gets a
    third channel B = 0. A scene's 'color' (scene-linear) goes through OpenColorIO's view
    transform for the sRGB display instead (--view picks the view).

    On a terminal, stderr shows a progress bar while the cpu backend works through its tiles.
    With --backend gl and no OpenGL context, the exit status is 2 and the message says what to
    install.
    """
    w_h, assignments = (0, 0), []
    diags = _render_options(backend, precision, tile, out, out_dir, ext, files)
    try:
        w_h = parse_size(size)
    except CompileError as e:
        diags.extend(e.diagnostics)
    try:
        assignments = parse_assignments(sets)
    except CompileError as e:
        diags.extend(e.diagnostics)
    if view is not None and (problem := color.check_view(color.DISPLAY, view)):
        diags.append(Diagnostic(problem, None))
    if diags:
        raise CompileError(diags)
    ext = ext or "png"
    bit_depth = int(bits) if bits else None
    if derivatives == "hardware" and not BACKENDS[backend].hardware_derivatives:  # no pixel quads
        able = " or ".join(b.name for b in BACKENDS.values() if b.hardware_derivatives)
        report([Diagnostic(f"--derivatives hardware applies to --backend {able}; the {backend} backend computes "
                           "the analytic derivatives", None, severity="warning")])
        derivatives = "analytic"
    graphs: list[tuple[str, Graph]] = []
    failed = False
    for f in files:
        try:
            graphs.append((f, compile_file(f, list(outputs) or None, derivatives=derivatives).graph))
            report(graphs[-1][1].warnings + nothing_to_render(graphs[-1][1], f))
        except CompileError as e:
            report(_placed(e.diagnostics, f))
            failed = True
    if len(files) > 1 and not failed:  # with a file that failed, its params are unknown
        check_declared(assignments, [g for _, g in graphs])
    plans = _plan(graphs, out, out_dir, ext, bit_depth, half)
    if out_dir is not None and plans:
        try:
            Path(out_dir).mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise CompileError(Diagnostic(f"cannot create '{out_dir}': {e.strerror or e}", None)) from None
    for f, graph, dests in plans:
        try:
            _render_one(f, graph, dests, w_h, backend, precision, tile, assignments, len(files) > 1,
                        bit_depth, half, view)
        except CompileError as e:
            report(_placed(e.diagnostics, f))
            failed = True
    return EXIT_USER if failed else EXIT_OK


def _placed(diags: list[Diagnostic], file: str) -> list[Diagnostic]:
    """Say which file a diagnostic without a source place (a missing --output, a bad --set) is
    about, since render takes several."""
    for d in diags:
        if d.span is None and file not in d.message:
            d.notes.append((f"while rendering {file}", None))
    return diags


def _render_one(file: str, graph: Graph, dests: dict[str, Path], size: tuple[int, int], backend: str,
                precision: str, tile: int | None, assignments: list[Assignment], shared_sets: bool,
                bits: int | None, half: bool, view: str | None = None) -> None:
    values = overrides(graph, assignments, ignore_unknown=shared_sets)
    w, h = size
    chosen = BACKENDS[backend]
    with scene_render.mesh_inputs(graph, w, h, chosen.mesh_pass) as extra:
        side = tile or DEFAULT_TILE
        with progress_bar(Path(file).name) as progress:
            pixels = chosen.render(graph, w, h, params=values, extra=extra, precision=precision,
                                   tile_pixels=side * side, progress=progress)
    for name, path in dests.items():
        shown = (color.DISPLAY, view) if graph.scene is not None and name == "color" else None
        images.write_image(path, pixels[name], graph.output_type(name), bits=bits, half=half, view=shown)
        click.echo(f"wrote {path}", err=True)


# ------------------------------------------------------------------------------------------ ops
@cli.command()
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


# ------------------------------------------------------------------------------------------ lsp
@cli.command()
@click.option("--debounce-ms", type=click.IntRange(0, 10_000), default=DEFAULT_DEBOUNCE_MS, show_default=True,
              help="How long to wait after an edit before checking the document again.")
def lsp(debounce_ms: int) -> int:
    """Run the language server on stdin and stdout, for editors: diagnostics as you type, hover,
    completion, go to definition, references, outline, rename and formatting (docs/editor.md)."""
    from .lsp.server import run  # pygls is loaded only by this command

    run(debounce_ms)
    return EXIT_OK


# ------------------------------------------------------------------------------------------ fmt
@cli.command("fmt")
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
            _write_text(f, new)
            click.echo(f"formatted {f}", err=True)
    return EXIT_USER if failed or (check and changed) else EXIT_OK


# ---------------------------------------------------------------------------------------- watch
@cli.command("watch")
@click.argument("file")
@click.option("-o", "--out", "out", required=True, metavar="IMAGE",
              help="Write to IMAGE (.png, .exr or .tif); several outputs go beside it, as with render.")
@click.option("--output", "outputs", multiple=True, metavar="NAME", help="Render only this output (repeatable).")
@size_option("256x256")
@click.option("--backend", type=click.Choice(list(BACKENDS)), default=DEFAULT_BACKEND, show_default=True,
              help=backend_help())
@set_option()
@diagnosing
def watch_command(file: str, out: str, outputs: tuple[str, ...], size: str, backend: str,
                  sets: tuple[str, ...]) -> int:
    """Render FILE, then render it again each time FILE or a file it imports changes; Ctrl-C stops.

    While FILE is invalid (half-way through an edit), its diagnostics are printed and the last
    good image stays as it was."""
    w_h = parse_size(size)
    assignments = parse_assignments(sets)
    images.file_format(out)

    def build() -> Graph:
        return compile_file(file, list(outputs) or None).graph

    def render_graph(graph: Graph) -> None:
        ((_, _, dests),) = _plan([(file, graph)], out, None, "png", None, False)
        _render_one(file, graph, dests, w_h, backend, "f32", None, assignments, False, None, False)

    try:
        watch.run(file, build, render_graph)
    except KeyboardInterrupt:
        click.echo("stopped", err=True)
    return EXIT_OK


# The crosscheck command lives in texgraph/crosscheck.py; the other commands do not need it, so the
# CLI works without that module (only its own absence is tolerated, not a failing import inside it).
try:
    from .crosscheck import crosscheck_command
except ModuleNotFoundError as e:
    if e.name != f"{__package__}.crosscheck":
        raise
else:
    cli.add_command(crosscheck_command, "crosscheck")
from .bundle import bundle_command  # noqa: E402  (texgraph/bundle.py)

cli.add_command(bundle_command, "bundle")


def main() -> None:
    """The console-script entry point."""
    cli.main(prog_name="texgraph")
