"""Effect analysis: which costly effects the optimised graph still contains, and which node needs
each (``texgraph compile --explain``).  It reads the graph only: whatever pruning removed is not
there to report, which is the point (docs/scenes.md, "Only what the scene uses")."""
from __future__ import annotations

from dataclasses import dataclass

from ..diagnostics import Span
from ..inputs import MESH_INPUTS, SEEDS
from ..ir import Graph, Node
from ..ops.registry import get

# Effect markers whose nodes read the derivative seeds (the scene's frame, relief's bump).
DERIVATIVE_EFFECTS = ("tangent frame", "bump mapping 'bump'")
# Ops that read a texture through the explicit filter besides 'sample' (their texture attribute,
# and their footprint's arguments): parallax's and its shadow's height lookups, each march in one
# loop node.
TEXTURE_READERS = {"sample": ("tex", 1), "parallax_march": ("tex", 3), "parallax_shadow_march": ("tex", 5)}


def _texture(n: Node) -> str | None:
    """The texture a lookup node reads (None for any other node)."""
    reader = TEXTURE_READERS.get(n.op)
    return n.attr(reader[0]).name if reader else None


@dataclass(frozen=True)
class Effect:
    """One included effect: what it is, the op that needs it and where that op comes from."""

    name: str
    op: str
    span: Span | None

    def line(self) -> str:
        where = f" at {self.span}" if self.span else ""
        if self.op == "effect":  # a scene declaration's own effect
            return f"{self.name}: declared{where}"
        return f"{self.name}: needed by '{self.op}'{where}"


def _one(effects: list[Effect], seen: set, name: str, node: Node) -> None:
    key = (name, node.span)
    if key not in seen:
        seen.add(key)
        # An effect marker that a composite's expansion made names that composite ('by').
        effects.append(Effect(name, node.attr("by") or node.op, node.span))


def analyse(graph: Graph) -> list[Effect]:
    """Every effect of ``graph`` (optimised and pruned), in graph order, each once per place."""
    effects: list[Effect] = []
    seen: set = set()
    live = graph.reachable(graph.outputs.values())
    nodes = [n for n in graph.nodes if n.id in live]
    for n in nodes:
        if n.op == "effect":
            _one(effects, seen, n.attr("name"), n)
        elif n.op == "input" and n.attr("name") in MESH_INPUTS:
            _one(effects, seen, "mesh pass", n)
        elif n.op in TEXTURE_READERS:
            tex = _texture(n)
            if n.attr("mip") != "none":
                _one(effects, seen, f"mip chain of texture '{tex}' ({n.attr('mip')} level selection)", n)
            if int(n.attr("aniso") or 1) > 1:
                _one(effects, seen, f"anisotropic filtering of texture '{tex}' (up to {n.attr('aniso')} taps)", n)
            _one(effects, seen, f"texture '{tex}' ({n.attr('filter')})", n)
        elif (kind := get(n.op).effect) is not None:  # an op's own effect class (a projection)
            _one(effects, seen, f"{kind} '{n.op}'", n)
    seeds = [n for n in nodes if n.op == "input" and n.attr("name") in SEEDS]
    if seeds:
        # Who asked for the derivative pass's nodes: each texture lookup's footprint, the tangent
        # frame and bump mapping (listed as effects of their own too); a bare dx/dy is named by
        # its first user.
        askers = [n for n in nodes if (n.op in TEXTURE_READERS and any(
                  graph.nodes[a].op != "const" for a in n.args[TEXTURE_READERS[n.op][1]:]))
                  or (n.op == "effect" and n.attr("name") in DERIVATIVE_EFFECTS)]
        askers = askers or [graph.nodes[u] for u in graph.users()[seeds[0].id] if u in live][:1]
        name = f"derivatives (seeds {', '.join(sorted({s.attr('name') for s in seeds}))})"
        for n in askers:
            _one(effects, seen, name, n)
    return effects


def textures_with_mips(graph: Graph) -> set[str]:
    """Textures some live sample node reads with mip-mapping: only these need a pyramid."""
    live = graph.reachable(graph.outputs.values())
    return {_texture(n) for n in graph.nodes
            if n.id in live and n.op in TEXTURE_READERS and n.attr("mip") != "none"}
