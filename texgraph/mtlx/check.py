"""``texgraph mtlx-crosscheck``: a MaterialX document rendered by MaterialX's own generated GLSL
(texgraph/mtlx/shadergen.py) beside texgraph's interpreter and GLSL of the imported graph, on one
GL context, compared pairwise per output.

The verdict is on the pair MaterialX GLSL ↔ texgraph GLSL and MaterialX GLSL ↔ interpreter: each
output's largest difference must be within :data:`TOLERANCE` times max(1, the output's largest
magnitude).  MaterialX's noise, arithmetic and the nodes built from them are the same float32
operations in texgraph (0 difference on llvmpipe); what is approximated (an image read by the
GPU's sampler in MaterialX and by texgraph's explicit filter, transcendental built-ins) shows as
a difference in the report, docs/materialx.md gives the measured ones.  texgraph's own
interpreter-against-GLSL bound is ``texgraph crosscheck`` on the imported file.
"""
from __future__ import annotations

import numpy as np

from ..backends.registry import BACKENDS
from ..pipeline import compile_text
from . import shadergen
from .reader import Document
from .translate import Translator, _own

EXIT_FAIL = 3
TOLERANCE = 1e-4


def _outputs(doc: Document) -> list[tuple[str, object]]:
    """(texgraph output name, MaterialX output element) of every node graph output, as
    import-mtlx names them."""
    graphs = [g for g in doc.doc.getNodeGraphs() if _own(g) and not g.hasNodeDefString()]
    single = len(graphs) <= 1
    pairs = [(o.getName() if single else f"{g.getName()}_{o.getName()}", o) for g in graphs for o in g.getOutputs()]
    pairs += [(o.getName(), o) for o in filter(_own, doc.doc.getOutputs())]
    return pairs


def check_file(path: str, width: int, height: int, tolerance: float = TOLERANCE) -> dict:
    """The three renders of every output compared: a JSON-ready report with a verdict."""
    doc = Document(path)
    translator = Translator(doc)
    tg = translator.translate()
    graph = compile_text(tg, name=path).graph
    cpu = BACKENDS["cpu"].render(graph, width, height)
    gl = BACKENDS["gl"].render(graph, width, height)
    report: dict = {"file": path, "size": [width, height], "outputs": {}, "pass": True}
    for name, element in _outputs(doc):
        if name not in graph.outputs:
            continue
        c, g = np.asarray(cpu[name], np.float64), np.asarray(gl[name], np.float64)
        n = c.shape[-1]
        m = shadergen.render(doc, element, width, height)[..., :n].astype(np.float64)
        scale = max(1.0, float(np.max(np.abs(c))))
        pairs = {}
        for label, a, b in (("materialx-interpreter", m, c), ("materialx-glsl", m, g), ("interpreter-glsl", c, g)):
            d = np.abs(a - b)
            pairs[label] = {"max": float(d.max()), "mean": float(d.mean()), "differing": int((d > 0).sum())}
        ok = pairs["materialx-glsl"]["max"] <= tolerance * scale and \
            pairs["materialx-interpreter"]["max"] <= tolerance * scale
        report["outputs"][name] = {"pass": ok, "tolerance": tolerance * scale, "pairs": pairs}
        report["pass"] &= ok
    return report
