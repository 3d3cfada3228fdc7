"""The backends that render a graph, by name: what the command line, the cross-check and the
scene code choose from.  A new backend (numba, a Vulkan runner) is one :class:`Backend` subclass
added to :data:`BACKENDS` (docs/architecture.md)."""
from __future__ import annotations

import platform
from typing import Callable

import numpy as np

from ..ir import Graph
from ..types import PRECISIONS
from . import gl, interp


class Backend:
    """One way to render a graph: its name, a line for ``--help``, what it supports, and
    :meth:`render`."""

    name = ""
    summary = ""
    precisions: tuple[str, ...] = ("f32",)  # the texgraph.types.PRECISIONS it renders in
    tiled = False  # takes a tile size (bounded memory)
    hardware_derivatives = False  # can compute dx/dy as the GPU's quad differences
    mesh_pass = "cpu"  # where a scene's mesh pass runs for it: 'cpu' (ray cast) or 'gl' (raster)

    def render(self, graph: Graph, width: int, height: int, *, params: dict[str, tuple] | None = None,
               extra: dict | None = None, precision: str = "f32", tile_pixels: int | None = None,
               progress: Callable[[int, int], None] | None = None) -> dict[str, np.ndarray]:
        """Every output of ``graph`` as ``(height, width, channels)`` float arrays, row 0 at the top."""
        raise NotImplementedError

    def renderer(self) -> str:
        """What does the work, in words (for reports)."""
        raise NotImplementedError


class Cpu(Backend):
    name = "cpu"
    summary = "the numpy interpreter"
    precisions = tuple(PRECISIONS)
    tiled = True

    def render(self, graph, width, height, *, params=None, extra=None, precision="f32", tile_pixels=None,
               progress=None):
        return interp.evaluate(graph, width, height, precision=precision, params=params, extra=extra,
                               tile_pixels=tile_pixels or interp.DEFAULT_TILE, progress=progress)

    def renderer(self) -> str:
        return f"numpy {np.__version__} on {platform.machine() or 'this CPU'}"


class Gl(Backend):
    name = "gl"
    summary = "the generated GLSL through OpenGL (a GPU or llvmpipe)"
    hardware_derivatives = True
    mesh_pass = "gl"

    def render(self, graph, width, height, *, params=None, extra=None, precision="f32", tile_pixels=None,
               progress=None):
        return gl.render(graph, width, height, params=params, extra=extra)

    def renderer(self) -> str:
        return gl.renderer()


BACKENDS: dict[str, Backend] = {b.name: b for b in (Cpu(), Gl())}
DEFAULT = "cpu"


def get(name: str) -> Backend:
    return BACKENDS[name]


def help_text() -> str:
    """The ``--backend`` help: each backend's name and summary."""
    return "; ".join(f"{b.name}: {b.summary}" for b in BACKENDS.values()) + "."
