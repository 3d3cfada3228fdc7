"""The compiler pipeline, in order, in one place:

    parse (lark → AST) → resolve (names, imports, types → IR) → [scene] → expand → derive → fold → cse → prune

(the scene pass runs for a file that declares a scene: texgraph/scene/assemble.py).

``compile_file`` runs it; ``dump`` gives the IR after each step (``texgraph compile --dump-ir``).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from .diagnostics import CompileError, Diagnostic, did_you_mean
from .ir import Graph
from .lang.parse import parse_file, parse_text
from .lang.resolve import resolve
from .passes import cse, derive, expand, fold, prune
from .scene import assemble
from .textures.texture import files as texture_files

# Each pass: one module, one documented `run(graph) -> graph`.
PASSES: list[tuple[str, Callable[[Graph], Graph]]] = [
    ("expand", expand.run),  # composite ops → the primitives their IR builders make
    ("derive", derive.run),  # dx, dy, filterwidth → IR of the derivative (first: the rest optimise it)
    ("fold", fold.run),      # constant folding
    ("cse", cse.run),        # common-subexpression elimination
    ("prune", prune.run),    # dead-node elimination from the requested outputs
]


@dataclass
class Compiled:
    """The optimised graph and, when asked for, the IR after each step."""

    graph: Graph
    stages: list[tuple[str, str]] = field(default_factory=list)


def select_outputs(graph: Graph, names: list[str] | None) -> Graph:
    """Keep only the requested outputs (all when ``names`` is empty)."""
    if not names:
        return graph
    for n in names:
        if n not in graph.outputs:
            raise CompileError(Diagnostic(f"no output named '{n}'", None,
                                          hint=did_you_mean(n, graph.outputs) or
                                          f"outputs: {', '.join(graph.outputs)}"))
    g = graph.rebuild(list(graph.nodes), {n.id: n.id for n in graph.nodes})
    g.outputs = {k: v for k, v in graph.outputs.items() if k in names}
    return g


def optimise(graph: Graph, outputs: list[str] | None = None, keep_stages: bool = False,
             force_effects: bool = False, derivatives: str = "analytic") -> Compiled:
    """Run the passes on a resolved graph (``force_effects``: see :func:`texgraph.scene.assemble.run`;
    ``derivatives='hardware'``: GLSL ``dFdx``/``dFdy`` instead of the derivative's IR, for the GL
    backend only, :func:`texgraph.passes.derive.hardware`)."""
    stages = [("resolve", graph.dump())] if keep_stages else []
    if graph.scene is not None:  # a scene file: camera, objects, materials and shading become one graph
        graph = assemble.run(graph, force_effects)
        if keep_stages:
            stages.append(("scene", graph.dump()))
    graph = select_outputs(graph, outputs)
    for name, run in PASSES:
        graph = derive.run(graph, derivatives) if name == "derive" else run(graph)
        if keep_stages:
            stages.append((name, graph.dump()))
    return Compiled(graph, stages)


def input_files(graph: Graph, root: str | Path | None = None) -> list[str]:
    """Every file compiling and rendering ``graph`` reads: the root source (``root``), the files
    it imports, the images its textures load and the meshes its scene loads."""
    files = [str(root)] if root is not None else []
    files += graph.imports
    files += [f for t in graph.textures.values() for f in texture_files(t.ref.path, t.texture.kind)]
    if graph.scene is not None:
        files += [str(o.mesh.path) for o in graph.scene.meshes]
    return files


def compile_file(path: str | Path, outputs: list[str] | None = None, keep_stages: bool = False,
                 derivatives: str = "analytic") -> Compiled:
    """Parse, resolve and optimise a ``.tg`` file."""
    return optimise(resolve(parse_file(path)), outputs, keep_stages, derivatives=derivatives)


def compile_text(text: str, name: str = "<input>", outputs: list[str] | None = None,
                 keep_stages: bool = False, derivatives: str = "analytic") -> Compiled:
    """Like :func:`compile_file`, for source text (imports resolve relative to ``name``)."""
    return optimise(resolve(parse_text(text, name)), outputs, keep_stages, derivatives=derivatives)
