"""Source spans, diagnostics and their rendering (text with a caret, or JSON)."""
from __future__ import annotations

import json
import re
from dataclasses import dataclass, field

from .io.inputs import InputError, read_file


@dataclass(frozen=True)
class Span:
    """A range in a source file: 1-based lines and columns, end exclusive."""

    file: str
    line: int
    col: int
    end_line: int
    end_col: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.col}"

    @staticmethod
    def point(file: str, line: int = 1, col: int = 1) -> "Span":
        return Span(file, line, col, line, col + 1)


@dataclass
class Diagnostic:
    """A user-facing error or warning with a place."""

    message: str
    span: Span | None
    severity: str = "error"
    hint: str | None = None
    notes: list[tuple[str, Span | None]] = field(default_factory=list)
    quote: bool = True  # render quotes the source line (not for a file that is not text)

    def to_json(self) -> dict:
        d: dict = {"severity": self.severity, "message": self.message}
        if self.span:
            s = self.span
            d.update(file=s.file, line=s.line, column=s.col, end_line=s.end_line, end_column=s.end_col)
        if self.hint:
            d["hint"] = self.hint
        if self.notes:
            d["notes"] = [{"message": m, **({"file": s.file, "line": s.line, "column": s.col} if s else {})}
                          for m, s in self.notes]
        return d


class CompileError(Exception):
    """Raised with one or more diagnostics when compilation cannot go on."""

    def __init__(self, diagnostics: list[Diagnostic] | Diagnostic):
        self.diagnostics = diagnostics if isinstance(diagnostics, list) else [diagnostics]
        super().__init__("; ".join(d.message for d in self.diagnostics))


def error(message: str, span: Span | None, hint: str | None = None) -> CompileError:
    return CompileError(Diagnostic(message, span, hint=hint))


_LONE_CR = re.compile(r"\r(?!\n)")


def normalise_newlines(text: str) -> str:
    """``text`` with each '\\r' that is not part of '\\r\\n' turned into '\\n'.  The length and
    every offset stay the same, and lines then count as editors (and LSP) count them: a file with
    old Mac line endings has as many lines as it shows, not one."""
    return _LONE_CR.sub("\n", text) if "\r" in text else text


class SourceCache:
    """Source text by file name, so diagnostics can quote the offending line."""

    def __init__(self) -> None:
        self.texts: dict[str, str] = {}

    def add(self, name: str, text: str) -> None:
        self.texts[name] = text

    def line(self, name: str, line: int) -> str | None:
        text = self.texts.get(name)
        if text is None:
            try:  # guarded like every input: never a device, a directory or a huge file
                text = read_file(name).decode("utf-8", errors="replace")
            except InputError:
                return None
            self.texts[name] = text
        # Lines end at '\n' only, as the parser counts them ('\r', form feeds and U+2028 do not
        # start a line there, so they must not here).
        lines = normalise_newlines(text).split("\n")
        return lines[line - 1].removesuffix("\r") if 0 < line <= len(lines) else None


SOURCES = SourceCache()
# The most characters of a source line a diagnostic quotes (a window around the span).
MAX_QUOTE = 160


def _printable(line: str) -> str:
    """A quoted source line as the terminal may show it: one character per column (so the caret
    lines up), anything that does not print (an escape sequence's ESC, a bidi override) as '?'."""
    return "".join(c if c.isprintable() or c == "\t" else "?" for c in line)


def _escaped(c: str) -> str:
    n = ord(c)
    return f"\\x{n:02x}" if n < 0x100 else f"\\u{n:04x}" if n < 0x10000 else f"\\U{n:08x}"


def escape(text: str, newlines: bool = False) -> str:
    """``text`` with every character that does not print (control characters such as ESC, C1
    controls, bidi overrides, stray surrogates) written as a Python-style escape (``\\x1b``), so a
    name, path or source fragment can never send the terminal or editor an escape sequence.
    ``newlines`` keeps '\\n' as it is (for text that is several lines on purpose)."""
    if text.isprintable():
        return text
    return "".join(c if c.isprintable() or (newlines and c == "\n") else _escaped(c) for c in text)


def _where(span: Span) -> str:
    return f"{escape(span.file)}:{span.line}:{span.col}"


def render(diag: Diagnostic, sources: SourceCache = SOURCES) -> str:
    """``path:line:col: error: message``, then the line with a caret under the span, then hints.
    Names, paths and messages are shown with :func:`escape`: nothing in the result but its own
    line breaks is a control character."""
    out = []
    where = f"{_where(diag.span)}: " if diag.span else "texgraph: "
    out.append(f"{where}{diag.severity}: {escape(diag.message, newlines=True)}")
    if diag.span:
        text = sources.line(diag.span.file, diag.span.line) if diag.quote else None
        if text is not None:
            text = _printable(text.expandtabs(1))
            col = diag.span.col
            width = 1
            if diag.span.end_line == diag.span.line:
                width = max(1, diag.span.end_col - col)
            if len(text) > MAX_QUOTE:  # a very long line: the part around the span
                start = max(0, col - 1 - MAX_QUOTE // 2)
                text = ("…" if start else "") + text[start:start + MAX_QUOTE] + \
                    ("…" if start + MAX_QUOTE < len(text) else "")
                col -= start - (1 if start else 0)
            width = min(width, max(1, len(text) - col + 1))
            out.append(f"    {text}")
            out.append("    " + " " * (col - 1) + "^" + "~" * (width - 1))
    if diag.hint:
        out.append(f"  hint: {escape(diag.hint, newlines=True)}")
    for msg, span in diag.notes:
        msg = escape(msg, newlines=True)
        out.append(f"  note: {_where(span)}: {msg}" if span else f"  note: {msg}")
    return "\n".join(out)


def render_json(diags: list[Diagnostic]) -> str:
    return json.dumps({"diagnostics": [d.to_json() for d in diags]}, indent=2)


def did_you_mean(name: str, candidates) -> str | None:
    """A 'did you mean' hint for a misspelt name, or None."""
    import difflib

    close = difflib.get_close_matches(name, list(candidates), n=1, cutoff=0.6)
    return f"did you mean '{close[0]}'?" if close else None
