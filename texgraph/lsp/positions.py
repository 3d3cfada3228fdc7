"""Positions between the compiler and LSP.

The compiler (lark) counts lines from 1, ending them at '\\n', '\\r\\n' or a lone '\\r' as LSP
does, and columns from 1 in characters; LSP counts both from 0, and columns in the code units of the negotiated encoding (UTF-16 unless
the client offers another), so a character outside the Basic Multilingual Plane is two columns.
"""
from __future__ import annotations

from typing import Callable

from lsprotocol import types as lsp

from ..diagnostics import Span, normalise_newlines


class Positions:
    """Conversions for one text; ``units(s)`` is the length of ``s`` in the client's code units."""

    def __init__(self, text: str, units: Callable[[str], int]):
        self.lines = normalise_newlines(text).split("\n")  # lines as the compiler counts them
        self.units = units

    def to_lsp(self, line: int, col: int) -> lsp.Position:
        """A compiler position (1-based, characters) as an LSP position."""
        if line > len(self.lines):  # past the end (a span from a file that changed since)
            return lsp.Position(line=max(0, line - 1), character=max(0, col - 1))
        return lsp.Position(line=max(0, line - 1), character=self.units(self.lines[line - 1][:max(0, col - 1)]))

    def from_lsp(self, pos: lsp.Position) -> tuple[int, int]:
        """An LSP position as a compiler (line, col), clamped to the text."""
        if pos.line >= len(self.lines):
            return len(self.lines), len(self.lines[-1]) + 1
        text = self.lines[pos.line]
        col = used = 0
        while col < len(text) and used < pos.character:
            used += self.units(text[col])
            col += 1
        return pos.line + 1, col + 1

    def range(self, span: Span) -> lsp.Range:
        return lsp.Range(start=self.to_lsp(span.line, span.col), end=self.to_lsp(span.end_line, span.end_col))

    def whole(self) -> lsp.Range:
        """The range of the whole text."""
        return lsp.Range(start=lsp.Position(line=0, character=0),
                         end=lsp.Position(line=len(self.lines) - 1, character=self.units(self.lines[-1])))
