"""Reading a MaterialX document: MaterialX's own XML reader, its standard libraries, its validator,
and where each element is in the file (for diagnostics)."""
from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path

from ..diagnostics import CompileError, Diagnostic, Span
from . import materialx


@lru_cache(maxsize=1)
def stdlib():
    """MaterialX's standard data libraries (the package ships them), loaded once."""
    mx = materialx()
    lib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)
    return lib


class Document:
    """A MaterialX document read by MaterialX, with its standard libraries imported, and a
    locator from its elements to their lines in the file."""

    def __init__(self, path: str | Path, text: str | None = None):
        mx = materialx()
        self.path = str(path)
        try:
            self.text = text if text is not None else Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as e:
            raise CompileError(Diagnostic(f"cannot read {path}: {e}", None)) from None
        self.doc = mx.createDocument()
        try:
            mx.readFromXmlString(self.doc, self.text)
        except Exception as e:  # MaterialX raises its own exception types from the XML parser
            raise CompileError(Diagnostic(f"not a MaterialX document: {e}", Span.point(self.path))) from None
        self.doc.importLibrary(stdlib())

    def validate(self) -> list[Diagnostic]:
        """MaterialX's validator's findings, one diagnostic per line of its message."""
        ok, message = self.doc.validate()
        if ok:
            return []
        return [Diagnostic(f"MaterialX validation: {line.strip()}", self.span_of_message(line))
                for line in message.splitlines() if line.strip()]

    def span_of_message(self, line: str) -> Span:
        m = re.search(r'name="([^"]+)"', line)
        if m:
            at = self.text.find(f'name="{m.group(1)}"')
            if at >= 0:
                return self._span(at)
        return Span.point(self.path)

    def _span(self, offset: int, length: int = 1) -> Span:
        line = self.text.count("\n", 0, offset) + 1
        col = offset - (self.text.rfind("\n", 0, offset) + 1) + 1
        return Span(self.path, line, col, line, col + length)

    def span(self, element) -> Span:
        """Where ``element`` starts in the file: the tag whose ``name`` attributes follow its
        path of names from the document down (the file's first line if it is not found)."""
        chain = []
        e = element
        while e is not None and e.getParent() is not None:
            chain.append(e)
            e = e.getParent()
        offset = 0
        found = None
        for e in reversed(chain):
            m = re.compile(r'<' + re.escape(e.getCategory()) + r'\b[^>]*?\bname="' + re.escape(e.getName()) + '"')
            hit = m.search(self.text, offset)
            if hit is None:
                break
            found, offset = hit, hit.end()
        if found is None:
            return Span.point(self.path)
        return self._span(found.start() + 1, len(element.getCategory()))
