"""``texgraph bundle FILE -o DIR``: everything a host needs to draw a graph, in one movable folder.

What the folder holds (docs/embedding.md):

* ``<target>.json`` for each target (glsl330, glsl450, essl300): the manifest, the host contract
  (:mod:`texgraph.manifest`, schema ``texgraph/schema/manifest-v1.json``);
* ``<target>.glsl``: the function form, to embed in a host's own shader after the manifest's
  ``glsl.prelude``; ``<target>.frag``: the complete fragment shader that bakes every output (when
  the outputs fit the target's draw buffers);
* ``textures/<name>.<level>.exr``: each texture a lookup reads, every level the shader reads, as
  the shader expects it: float32 RGBA in the linear working space (or raw data), straight alpha,
  the first scanline GL's first row (t = 0), the layers, slices or faces of a level stacked one
  above the other in the file (layer k's rows from k·h).  A host uploads these rows as they are,
  sets the manifest's sampler state, and never builds a pyramid.

Every file path in a manifest is relative to it, so the folder can be moved (``source`` and a
sampler's ``file`` name the inputs as declared, for information: a host reads only the bundle).  Every file is written by
:mod:`texgraph.io.atomic`'s rules (a complete file or none), the textures and GLSL before the
manifests that name them; no output may be an input of the run.
"""
from __future__ import annotations

import errno
import os
from dataclasses import dataclass
from pathlib import Path

import click
import numpy as np
import OpenImageIO as oiio

from . import manifest
from .backends.glsl import DIALECTS, TARGETS, generate
from .commandline import EXIT_OK, diagnosing, report
from .diagnostics import CompileError, Diagnostic
from .io.atomic import OutputError, atomic_path, check_outputs, write_text
from .ir import Graph
from .passes import effects
from .pipeline import compile_file, input_files

TEXTURE_DIR = "textures"


def manifest_name(target: str) -> str:
    return f"{target}.json"


def level_file(texture: str, level: int) -> str:
    """A level's file, relative to the bundle (texture names are identifiers: safe in a path)."""
    return f"{TEXTURE_DIR}/{texture}.{level}.exr"


@dataclass
class Bundle:
    """What :func:`write` wrote: the folder and its files, relative to it."""

    directory: Path
    files: list[str]


def _rgba(level: np.ndarray) -> np.ndarray:
    """``(slices, h, w, c)`` as ``(slices·h, w, 4)`` float32 RGBA (missing channels 0, alpha 1),
    rows in GL order: what the GL runner uploads (backends/gltextures.py)."""
    s, h, w, c = level.shape
    out = np.zeros((s, h, w, 4), dtype=np.float32)
    out[..., 3] = 1.0
    out[..., :c] = level
    return np.ascontiguousarray(out.reshape(s * h, w, 4))


def write_exr(path: str | Path, pixels: np.ndarray, colorspace: str) -> None:
    """``(rows, w, 4)`` float32 as an uncompressed scanline EXR through OpenImageIO, the first
    array row the file's first scanline, values and alpha untouched, no timestamp."""
    rows, w, c = pixels.shape
    spec = oiio.ImageSpec(w, rows, c, "float")
    spec.channelnames = ("R", "G", "B", "A")
    spec.alpha_channel = 3
    spec.attribute("compression", "none")  # a host's reader needs no decompressor
    spec.attribute("oiio:ColorSpace", colorspace)
    spec.attribute("oiio:UnassociatedAlpha", 1)  # straight alpha: OIIO must not multiply by it
    spec.attribute("DateTime", "")  # same pixels, same bytes
    with atomic_path(path) as tmp:
        out = oiio.ImageOutput.create("openexr")
        if out is None:
            raise OSError(oiio.geterror() or "OpenImageIO has no EXR writer")
        try:
            if not out.open(str(tmp), spec) or not out.write_image(pixels):
                raise OSError(out.geterror() or "the EXR writer failed")
        finally:
            out.close()


def plan(graph: Graph, targets: tuple[str, ...] = TARGETS) -> dict[str, object]:
    """The bundle's files, relative to its folder: name -> what to write (texture levels first,
    then the GLSL, then the manifests)."""
    mipmapped = effects.textures_with_mips(graph)
    files: dict[str, object] = {}
    levels: dict[str, list[str]] = {}
    for name in graph.used_textures():
        tex = graph.textures[name].texture
        count = tex.level_count if name in mipmapped else 1
        levels[name] = [level_file(name, d) for d in range(count)]
        space = manifest.stored_interop_id(tex)
        for d, f in enumerate(levels[name]):
            files[f] = ("exr", tex, d, space)
    manifests = {}
    for target in targets:
        standalone = len(graph.outputs) <= DIALECTS[target].max_fragment_outputs
        function = generate(graph, target)
        glsl = {"function": f"{target}.glsl"}
        files[glsl["function"]] = ("text", function.code)
        program = function
        if standalone:
            program = generate(graph, target, standalone=True)
            glsl["standalone"] = f"{target}.frag"
            files[glsl["standalone"]] = ("text", program.code)
        manifests[manifest_name(target)] = (graph, program, standalone, glsl)
    for name, (g, program, standalone, glsl) in manifests.items():
        files[name] = ("manifest", g, program, standalone, {"glsl": glsl, "textures": levels})
    return files


def write(graph: Graph, directory: str | Path, targets: tuple[str, ...] = TARGETS,
          inputs: list[str] | None = None) -> Bundle:
    """Write the bundle of ``graph`` into ``directory`` (created if missing).  Raises CompileError
    (a diagnostic) when the folder cannot be made or written, or a file would overwrite an input."""
    directory = Path(directory)
    files = plan(graph, targets)
    try:
        check_outputs([directory / f for f in files], inputs if inputs is not None else input_files(graph))
    except OutputError as e:
        raise CompileError(Diagnostic(f"cannot write the bundle: {e.strerror}", None,
                                      hint="choose another output folder")) from None
    try:
        if directory.exists() and not directory.is_dir():
            raise OSError(errno.ENOTDIR, "it exists and is not a folder")
        (directory / TEXTURE_DIR).mkdir(parents=True, exist_ok=True)
        for rel, what in files.items():
            path = directory / rel
            if what[0] == "exr":
                _, tex, level, space = what
                write_exr(path, _rgba(tex.level(level)), space)
            elif what[0] == "text":
                write_text(path, what[1])
            else:
                _, g, program, standalone, bundled = what
                write_text(path, manifest.dumps(manifest.build(g, program, standalone, files=bundled)))
    except OSError as e:
        raise CompileError(Diagnostic(f"cannot write the bundle to '{directory}': {e.strerror or e}",
                                      None)) from None
    return Bundle(directory, list(files))


@click.command("bundle")
@click.argument("file")
@click.option("-o", "--out-dir", "out", required=True, metavar="DIR",
              help="The folder to write (created if missing; files of an earlier bundle are replaced).")
@click.option("--output", "outputs", multiple=True, metavar="NAME",
              help="Bundle only this output (repeatable); default: every output.")
@click.option("--target", "targets", multiple=True, type=click.Choice(TARGETS),
              help="Only this GLSL target (repeatable); default: every target.")
@diagnosing
def bundle_command(file: str, out: str, outputs: tuple[str, ...], targets: tuple[str, ...]) -> int:
    """Write FILE's bundle to DIR: per target its manifest (DIR/<target>.json), the function-form
    GLSL (.glsl) and the complete shader (.frag), and every texture level the shader reads
    (DIR/textures/<name>.<level>.exr), as the shader expects them. Paths are relative to the
    manifest, so DIR can be moved (docs/embedding.md)."""
    compiled = compile_file(file, list(outputs) or None)
    report(compiled.graph.warnings)
    result = write(compiled.graph, out, tuple(dict.fromkeys(targets)) or TARGETS,
                   inputs=input_files(compiled.graph, file))
    click.echo(f"wrote {os.path.join(str(result.directory), '')} ({len(result.files)} files)", err=True)
    return EXIT_OK
