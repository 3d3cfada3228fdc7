"""MaterialX interchange (docs/materialx.md): ``import-mtlx`` translates a MaterialX document's node
graphs into a ``.tg`` file, ``export-mtlx`` writes a texgraph graph as a MaterialX document, and
``mtlx-crosscheck`` renders MaterialX's own generated GLSL beside texgraph's two backends.

Everything here reads and writes MaterialX through the ``materialx`` package (the optional extra
``texgraph[mtlx]``); :func:`materialx` imports it, or raises a diagnostic that says how to install it.
"""
from __future__ import annotations

from ..diagnostics import CompileError, Diagnostic

INSTALL = "pip install 'texgraph[mtlx]' (or: pip install materialx)"


def materialx():
    """The ``MaterialX`` module, or a :class:`CompileError` saying that it is missing and how to
    install it."""
    try:
        import MaterialX
        return MaterialX
    except ImportError:
        raise CompileError(Diagnostic("the MaterialX commands need the 'materialx' package, which is not installed",
                                      None, hint=INSTALL)) from None
