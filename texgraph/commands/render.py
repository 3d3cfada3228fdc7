"""``texgraph render`` and ``texgraph watch``: graphs to image files, on a backend of the registry."""
from __future__ import annotations

from pathlib import Path

import click

from .. import watch
from ..backends.registry import BACKENDS, DEFAULT as DEFAULT_BACKEND, help_text as backend_help
from ..commandline import (EXIT_OK, EXIT_USER, diagnosing, nothing_to_render, parse_size, progress_bar,
                           report, set_option, size_option)
from ..diagnostics import CompileError, Diagnostic
from ..io import color, images
from ..ir import Graph
from ..params import Assignment, check_declared, overrides, parse_assignments
from ..pipeline import compile_file, input_files
from ..scene import render as scene_render
from .shared import DERIVATIVES_OPTION, check_output_paths
# The render command's streaming, cluster and UDIM machinery (docs/scale.md).
import contextlib
import os
from ..commandline import EXIT_UNAVAILABLE
from ..distributed import CONNECT_TIMEOUT, Cluster, ClusterError, local_strips, whole_strips
from ..io import streaming
from ..textures import udim as udim_module

DEFAULT_TILE = 128  # cpu tiles of 128x128 pixels
MAX_TILE = 16384  # a tile larger than the largest image is the whole image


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
        for name, path in dests.items():
            images.check_depth(path, bits, half, graph.output_type(name))
            if path in seen:
                raise CompileError(Diagnostic(f"'{f}' and '{seen[path]}' would both write '{path}'", None,
                                              hint="render them into different --out-dir folders"))
            seen[path] = f
        plans.append((f, graph, dests))
    inputs = [i for f, graph in graphs for i in input_files(graph, f)]
    check_output_paths([str(p) for p in seen], inputs)
    return plans


@click.command("render")
@click.argument("files", nargs=-1, required=True, metavar="FILE...")
@click.option("-o", "--out", "out", metavar="IMAGE", help="Write to IMAGE (.png, .exr, .tif or .jpg); one FILE only.")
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
@click.option("--bits", type=click.Choice(["8", "16"]), default=None, help="PNG/TIFF bits per channel (JPEG is 8)  [default: 8]")
@click.option("--half", is_flag=True, help="EXR: 16-bit half floats instead of 32-bit floats.")
@click.option("--view", default=None, metavar="VIEW",
              help="A scene's colour in PNG/TIFF: the OpenColorIO view of the 'sRGB - Display' "
                   "display  [default: the config's default view]")
@DERIVATIVES_OPTION
@click.option("--tiled", is_flag=True, help="EXR/TIFF: write a tiled file (tiles of --tile pixels) instead of scanlines.")
@click.option("--udim", metavar="TILES|MESH",
              help="Bake one image per UDIM tile, <stem>_<output>.<UDIM>.<ext>: tile numbers and ranges "
                   "(1001-1004,1011) or a mesh (.obj) whose uv range picks the tiles; uv of tile 1001+u+10v "
                   "runs over [u, u+1] x [v, v+1] (docs/scale.md).")
@click.option("--scheduler", metavar="ADDRESS",
              help="cpu: render the strips on the Dask cluster of this scheduler (tcp://HOST:PORT; docs/scale.md).")
@click.option("--workers", type=int, default=None, metavar="N",
              help="cpu: start a local Dask cluster of N worker processes and render on it.")
@click.option("--jobs", type=click.IntRange(min=1), default=1, show_default=True, metavar="N",
              help="cpu: evaluate N tiles at once on threads (the interpreter's per-op Python work "
                   "holds the GIL: with large --tile sizes only; --workers runs processes)")
@diagnosing
def render(files: tuple[str, ...], out: str | None, out_dir: str | None, ext: str | None,
           outputs: tuple[str, ...], size: str, backend: str, precision: str, sets: tuple[str, ...],
           tile: int | None, bits: str | None, half: bool, view: str | None, derivatives: str,
           tiled: bool = False, udim: str | None = None, scheduler: str | None = None,
           workers: int | None = None, jobs: int = 1) -> int:
    """Render the outputs of FILEs to images.

    With -o IMAGE and one output, that output goes to IMAGE. With several outputs (and no single
    --output), each goes beside IMAGE as <stem>_<output>.<ext>: -o out/m.png writes out/m_albedo.png,
    out/m_height.png, ... With --out-dir, DIR (created if missing) gets <file stem>_<output>.<ext>
    for every output of every FILE. With several FILEs, each takes the --set values of the params it
    declares.

    EXR keeps values as computed (linear float). PNG and TIFF hold 8 or 16 bits: colour outputs
    (color, rgba) are sRGB-encoded through OpenColorIO, alpha untouched; data outputs (float,
    vec2, vec3, vec4) are written raw; both are clamped to [0, 1]. In PNG and TIFF a vec2 gets a
    third channel B = 0. JPEG is PNG's 8-bit encoding, compressed lossily, with no alpha (an
    rgba or vec4 output is refused). A scene's 'color' (scene-linear) goes through OpenColorIO's view
    transform for the sRGB display instead (--view picks the view).

    Images are written as they render, a strip of tiles at a time, for every output at once, so
    memory holds a strip of each, whatever --size (docs/scale.md); each file appears complete at
    the end, or not at all. A size whose images cannot fit the disk, or an output folder that
    cannot be written, is refused before anything renders.

    --scheduler ADDRESS (a running 'dask scheduler') or --workers N (a local cluster) spread the
    strips, and the files of a batch, over a Dask cluster; the images are the same, bit for bit.
    A cluster that cannot be reached or used exits with status 2.

    The cpu backend evaluates --jobs tiles at once on threads (the same pixels, bit for bit).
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
    if (scheduler is not None or workers is not None) and not BACKENDS[backend].tiled:
        diags.append(Diagnostic(f"--scheduler and --workers render with the interpreter; --backend {backend} "
                                "renders on this machine", None, hint="use --backend cpu"))
    if scheduler is not None and workers is not None:
        diags.append(Diagnostic("give --scheduler ADDRESS (a running cluster) or --workers N (a local one), "
                                "not both", None))
    if workers is not None and not 1 <= workers <= 1024:
        diags.append(Diagnostic(f"--workers {workers} is outside 1..1024", None))
    chosen_ext = ext or (Path(out).suffix.lower().lstrip(".") if out is not None else "png")
    if tiled and chosen_ext in ("png", "jpg", "jpeg"):
        diags.append(Diagnostic(f"--tiled is for EXR and TIFF files; {'JPEG' if chosen_ext != 'png' else 'PNG'} "
                                "is written by scanlines", None))
    udim_tiles: list[int] | None = None
    if udim is not None:
        if not BACKENDS[backend].tiled:
            diags.append(Diagnostic(f"--udim bakes with the interpreter; --backend {backend} bakes uv [0, 1] only",
                                    None, hint="use --backend cpu"))
        try:
            udim_tiles = udim_module.parse_tiles(udim)
        except CompileError as e:
            diags.extend(e.diagnostics)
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
    if udim_tiles is not None:
        plans = [(f, graph, {(name, t): udim_module.tile_path(path, t) for name, path in dests.items()
                             for t in udim_tiles}) for f, graph, dests in plans]
    created = out_dir is not None and plans and not Path(out_dir).exists()
    if out_dir is not None and plans:
        try:
            Path(out_dir).mkdir(parents=True, exist_ok=True)
        except OSError as e:
            raise CompileError(Diagnostic(f"cannot create '{out_dir}': {e.strerror or e}", None)) from None
    try:  # before anything renders: folders that cannot be written, images that cannot fit the disk
        streaming.check_destinations([(path, graph.output_type(key[0] if isinstance(key, tuple) else key))
                                      for _, graph, dests in plans for key, path in dests.items()],
                                     *w_h, bit_depth, half)
    except CompileError:
        if created:
            with contextlib.suppress(OSError):
                Path(out_dir).rmdir()
        raise
    # The cluster, if any, is reached before anything is written; the files of a batch share its queue.
    try:
        cluster = Cluster(scheduler, workers, timeout=float(os.environ.get("TEXGRAPH_DASK_TIMEOUT", CONNECT_TIMEOUT))) \
            if scheduler is not None or workers is not None else None
    except ClusterError as e:
        report([e.diagnostic])
        return EXIT_UNAVAILABLE
    renders = [(f, graph, {name: path for (name, t), path in dests.items() if t == u} if udim_tiles else dests, u)
               for f, graph, dests in plans for u in (udim_tiles or [None])]
    with cluster or contextlib.nullcontext():
        queued: dict[int, int] = {}
        if cluster is not None:
            for k, (f, graph, dests, u) in enumerate(renders):
                try:
                    queued[k] = _queue_job(cluster, graph, w_h, precision, tile, assignments, len(files) > 1, u)
                except CompileError as e:
                    report(_placed(e.diagnostics, f))
                    failed = True
        for k, (f, graph, dests, u) in enumerate(renders):
            if cluster is not None and k not in queued:
                continue
            try:
                _render_one(f, graph, dests, w_h, backend, precision, tile, assignments, len(files) > 1,
                            bit_depth, half, view, tiled=tiled, udim=u,
                            source=(cluster, queued[k]) if cluster is not None else None,
                            jobs=jobs)
            except CompileError as e:
                report(_placed(e.diagnostics, f))
                failed = True
            except ClusterError as e:
                report([e.diagnostic])
                return EXIT_UNAVAILABLE
    return EXIT_USER if failed else EXIT_OK


def _queue_job(cluster: Cluster, graph: Graph, size: tuple[int, int], precision: str, tile: int | None,
               assignments: list[Assignment], shared_sets: bool, udim: int | None) -> int:
    """Put one render on the cluster's queue (the scene's mesh pass runs here, on the CPU)."""
    values = overrides(graph, assignments, ignore_unknown=shared_sets)
    w, h = size
    side = tile or DEFAULT_TILE
    with scene_render.mesh_inputs(graph, w, h, "cpu") as extra:
        return cluster.job(graph, w, h, params=values, extra=extra, precision=precision, tile_pixels=side * side,
                           uv_offset=udim_module.offset(udim) if udim is not None else None)


def _placed(diags: list[Diagnostic], file: str) -> list[Diagnostic]:
    """Say which file a diagnostic without a source place (a missing --output, a bad --set) is
    about, since render takes several."""
    for d in diags:
        if d.span is None and file not in d.message:
            d.notes.append((f"while rendering {file}", None))
    return diags


def _render_one(file: str, graph: Graph, dests: dict[str, Path], size: tuple[int, int], backend: str,
                precision: str, tile: int | None, assignments: list[Assignment], shared_sets: bool,
                bits: int | None, half: bool, view: str | None = None, *, tiled: bool = False,
                udim: int | None = None, source: tuple[Cluster, int] | None = None, jobs: int = 1) -> None:
    """Render ``graph`` and stream its outputs into ``dests`` (texgraph/io/streaming.py): strips
    from this process, from the cluster's job ``source``, or (GL) cut from the whole images."""
    values = overrides(graph, assignments, ignore_unknown=shared_sets)
    w, h = size
    chosen = BACKENDS[backend]
    side = tile or DEFAULT_TILE
    types = {name: (path, graph.output_type(name)) for name, path in dests.items()}
    views = {name: (color.DISPLAY, view) for name in dests if graph.scene is not None and name == "color"}
    label = Path(file).name if udim is None else f"{Path(file).name} {udim}"
    with progress_bar(label) as progress, contextlib.ExitStack() as stack:
        if source is not None:  # a cluster's job: its strips as the workers render them
            strips = stack.enter_context(contextlib.closing(source[0].strips(source[1], progress)))
        elif chosen.tiled:  # this process, tile by tile
            extra = stack.enter_context(scene_render.mesh_inputs(graph, w, h, chosen.mesh_pass))
            strips = local_strips(graph, w, h, params=values, extra=extra, precision=precision, tile_pixels=side * side,
                                  progress=progress, uv_offset=udim_module.offset(udim) if udim is not None else None,
                                  jobs=jobs)
        else:  # GL renders the whole image at once
            with scene_render.mesh_inputs(graph, w, h, chosen.mesh_pass) as extra:
                pixels = chosen.render(graph, w, h, params=values, extra=extra, precision=precision,
                                       tile_pixels=side * side, progress=progress)
            strips = whole_strips(pixels, side)
        streaming.write_strips(types, w, h, strips, bits=bits, half=half, views=views, tile=side if tiled else None)
    for path in dests.values():
        click.echo(f"wrote {path}", err=True)


@click.command("watch")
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
