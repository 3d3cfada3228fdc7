"""The texgraph language server (``texgraph lsp``): pygls over stdio.

Diagnostics are published when a document opens and, debounced, after it changes; every request
is answered from the analysis of the document's current text (:mod:`.analysis`,
:mod:`.completion`), made again only when that text changed.  A failure inside a handler is logged
to stderr and answered with nothing: the server never dies on what an editor sends it.
"""
from __future__ import annotations

import asyncio
import functools
import logging
import traceback
from pathlib import Path
from typing import Any, Callable

from cattrs.errors import BaseValidationError
from lsprotocol import types as lsp
from pygls.exceptions import JsonRpcException, JsonRpcInvalidParams
from pygls.lsp.server import LanguageServer
from pygls.protocol import LanguageServerProtocol
from pygls.uris import from_fs_path, to_fs_path

from .. import __version__
from ..diagnostics import SOURCES, CompileError, Diagnostic, Span, escape
from ..fmt import format_text
from ..lang.parse import recursion_headroom
from . import DEFAULT_DEBOUNCE_MS
from .analysis import Document, RenameError, Symbol
from .completion import complete
from .positions import Positions

log = logging.getLogger("texgraph.lsp")

SYMBOL_KINDS = {
    "import": lsp.SymbolKind.Module, "param": lsp.SymbolKind.Constant, "let": lsp.SymbolKind.Variable,
    "output": lsp.SymbolKind.Field, "fn": lsp.SymbolKind.Function, "fn_param": lsp.SymbolKind.Variable,
    "fn_let": lsp.SymbolKind.Variable,
}
COMPLETION_KINDS = {
    "param": lsp.CompletionItemKind.Constant, "let": lsp.CompletionItemKind.Variable,
    "output": lsp.CompletionItemKind.Field, "fn": lsp.CompletionItemKind.Function,
    "fn_param": lsp.CompletionItemKind.Variable, "fn_let": lsp.CompletionItemKind.Variable,
    "input": lsp.CompletionItemKind.Variable, "constant": lsp.CompletionItemKind.Constant,
    "op": lsp.CompletionItemKind.Function, "constructor": lsp.CompletionItemKind.Constructor,
    "op_param": lsp.CompletionItemKind.Property, "enum": lsp.CompletionItemKind.EnumMember,
    "member": lsp.CompletionItemKind.Field, "type": lsp.CompletionItemKind.TypeParameter,
    "keyword": lsp.CompletionItemKind.Keyword,
}
SEVERITIES = {"error": lsp.DiagnosticSeverity.Error, "warning": lsp.DiagnosticSeverity.Warning}


def file_of(uri: str) -> str:
    """The file name a document is analysed under: its path, or the URI when it has none."""
    return to_fs_path(uri) or uri


class NotOpen(Exception):
    """A request names a document the editor never opened (or closed): it is answered with
    nothing, and nothing is read from the disk for it."""


class _Answered:
    """Stands for a request that was answered while it was read (its parameters did not fit)."""

    jsonrpc = "2.0"


ANSWERED = _Answered()


class TexgraphProtocol(LanguageServerProtocol):
    """pygls's protocol, except that a request whose parameters do not fit LSP's types (a negative
    position, a string for a number) is answered with an InvalidParams error at once: pygls
    drops such a message unanswered, and the editor would wait for it for ever."""

    def structure_message(self, data: dict[str, Any]) -> Any:
        method = data.get("method") if isinstance(data.get("method"), str) else None
        request_type = self.get_message_type(method) if "jsonrpc" in data and "id" in data and method else None
        if request_type is None:
            return super().structure_message(data)
        try:
            return self._converter.structure(data, request_type)
        except (BaseValidationError, ValueError, TypeError, KeyError) as e:
            log.warning("answered %s request %r with an error: its parameters are invalid (%s)",
                        method, data["id"], escape(str(e)))
            error = JsonRpcInvalidParams(f"invalid parameters for {method}").to_response_error()
            self._send_response(data["id"], error=error)
            return ANSWERED

    def handle_message(self, message: Any) -> None:
        if message is not ANSWERED:
            super().handle_message(message)


class TexgraphServer(LanguageServer):
    """The language server, with the analyses of open documents and their pending diagnostics."""

    def __init__(self, debounce_ms: int = DEFAULT_DEBOUNCE_MS):
        super().__init__("texgraph", __version__, text_document_sync_kind=lsp.TextDocumentSyncKind.Full,
                         protocol_cls=TexgraphProtocol)
        self.debounce_s = debounce_ms / 1000
        self.open: set[str] = set()
        self._analyses: dict[str, Document] = {}
        self._pending: dict[str, asyncio.TimerHandle] = {}
        self._positions: tuple[str, Positions] | None = None

    # ------------------------------------------------------------------ analyses
    def analysis(self, uri: str) -> Document:
        """The analysis of the document's current text (:class:`NotOpen` for a document that is
        not open: pygls would read it from the disk, whatever it is)."""
        if uri not in self.open:
            raise NotOpen(uri)
        text = self.workspace.get_text_document(uri).source
        cached = self._analyses.get(uri)
        if cached is None or cached.text != text:
            with recursion_headroom():
                cached = Document(text, file_of(uri))
            self._analyses[uri] = cached
        return cached

    def forget(self, uri: str | None = None) -> None:
        """Drop the analysis of ``uri`` (closed), or every analysis (a file on disk changed, and
        documents may import it)."""
        if uri is None:
            self._analyses.clear()
        else:
            self._analyses.pop(uri, None)

    def positions(self, text: str) -> Positions:
        """The position conversions for ``text`` (kept for the last text: every diagnostic and
        location of one answer needs them, and making them splits the whole text)."""
        if self._positions is None or self._positions[0] is not text:
            self._positions = (text, Positions(text, self.workspace.position_codec.client_num_units))
        return self._positions[1]

    def location(self, doc: Document, uri: str, span: Span) -> lsp.Location:
        if span.file == doc.file:
            return lsp.Location(uri=uri, range=self.positions(doc.text).range(span))
        path = Path(span.file).resolve()
        return lsp.Location(uri=from_fs_path(str(path)) or str(path),
                            range=self.positions(SOURCES.texts.get(span.file, "")).range(span))

    # ------------------------------------------------------------------ diagnostics
    def schedule(self, uri: str, delay_s: float) -> None:
        """Publish the document's diagnostics after ``delay_s``, unless it changes again first."""
        self.cancel(uri)
        self._pending[uri] = asyncio.get_running_loop().call_later(delay_s, self.publish, uri)

    def cancel(self, uri: str) -> None:
        handle = self._pending.pop(uri, None)
        if handle is not None:
            handle.cancel()

    def publish(self, uri: str) -> None:
        self._pending.pop(uri, None)
        if uri not in self.open:
            return
        try:
            doc = self.analysis(uri)
            diags = [self.lsp_diagnostic(doc, uri, d) for d in doc.diagnostics]
        except Exception:
            log.exception("checking %s failed", uri)
            self.window_log_message(lsp.LogMessageParams(
                type=lsp.MessageType.Error, message=f"checking {uri} failed:\n{traceback.format_exc()}"))
            diags = [lsp.Diagnostic(range=lsp.Range(start=lsp.Position(line=0, character=0),
                                                    end=lsp.Position(line=0, character=0)),
                                    message="texgraph failed inside while checking this file; "
                                            "the language server's log has the details",
                                    severity=lsp.DiagnosticSeverity.Error, source="texgraph")]
        version = self.workspace.get_text_document(uri).version
        self.text_document_publish_diagnostics(lsp.PublishDiagnosticsParams(uri=uri, diagnostics=diags,
                                                                            version=version))

    def lsp_diagnostic(self, doc: Document, uri: str, d: Diagnostic) -> lsp.Diagnostic:
        start = lsp.Position(line=0, character=0)
        rng = self.positions(doc.text).range(d.span) if d.span else lsp.Range(start=start, end=start)
        lines = [d.message]
        if d.hint:
            lines.append(f"hint: {d.hint}")
        lines += [f"note: {m}" for m, s in d.notes if s is None]
        related = [lsp.DiagnosticRelatedInformation(location=self.location(doc, uri, s), message=escape(m, True))
                   for m, s in d.notes if s is not None]
        return lsp.Diagnostic(range=rng, message=escape("\n".join(lines), newlines=True), source="texgraph",
                              severity=SEVERITIES.get(d.severity, lsp.DiagnosticSeverity.Information),
                              related_information=related or None)


def _safe(default: Any = None) -> Callable:
    """Log a handler's failure (to stderr and to the editor's log of the server) and answer
    ``default`` instead of failing the request.  Deliberate protocol errors (a refused rename)
    pass through."""

    def wrap(handler: Callable) -> Callable:
        @functools.wraps(handler)
        def run(ls: TexgraphServer, params: Any) -> Any:
            try:
                return handler(ls, params)
            except JsonRpcException:
                raise
            except NotOpen as e:
                log.info("%s: %s is not open; answered with nothing", handler.__name__, escape(str(e)))
                return default
            except Exception:
                log.exception("%s failed", handler.__name__)
                ls.window_log_message(lsp.LogMessageParams(
                    type=lsp.MessageType.Error, message=f"{handler.__name__} failed:\n{traceback.format_exc()}"))
                return default

        return run

    return wrap


def _cursor(ls: TexgraphServer, params: Any) -> tuple[Document, int, int]:
    """The analysed document of a positional request and its cursor as a compiler (line, col)."""
    uri = params.text_document.uri
    doc = ls.analysis(uri)
    line, col = ls.positions(doc.text).from_lsp(params.position)
    return doc, line, col


# ---------------------------------------------------------------------- document sync
@_safe()
def did_open(ls: TexgraphServer, params: lsp.DidOpenTextDocumentParams) -> None:
    ls.open.add(params.text_document.uri)
    ls.publish(params.text_document.uri)


@_safe()
def did_change(ls: TexgraphServer, params: lsp.DidChangeTextDocumentParams) -> None:
    ls.schedule(params.text_document.uri, ls.debounce_s)


@_safe()
def did_save(ls: TexgraphServer, params: lsp.DidSaveTextDocumentParams) -> None:
    # A saved file may be imported by the other open documents: check them all again.
    ls.forget()
    for uri in sorted(ls.open):
        ls.schedule(uri, 0)


@_safe()
def did_close(ls: TexgraphServer, params: lsp.DidCloseTextDocumentParams) -> None:
    uri = params.text_document.uri
    ls.cancel(uri)
    ls.open.discard(uri)
    ls.forget(uri)
    ls.text_document_publish_diagnostics(lsp.PublishDiagnosticsParams(uri=uri, diagnostics=[]))


# ---------------------------------------------------------------------- requests
@_safe()
def hover(ls: TexgraphServer, params: lsp.HoverParams) -> lsp.Hover | None:
    doc, line, col = _cursor(ls, params)
    h = doc.hover(line, col)
    if h is None:
        return None
    return lsp.Hover(contents=lsp.MarkupContent(kind=lsp.MarkupKind.Markdown, value=escape(h.text, newlines=True)),
                     range=ls.positions(doc.text).range(h.span))


@_safe()
def completion(ls: TexgraphServer, params: lsp.CompletionParams) -> lsp.CompletionList | None:
    doc, line, col = _cursor(ls, params)
    items = []
    for i, c in enumerate(complete(doc, line, col)):
        items.append(lsp.CompletionItem(  # sorted by rank, then in the order given (x, y, z; declarations)
            label=c.label, kind=COMPLETION_KINDS.get(c.kind), detail=escape(c.detail) if c.detail else None,
            documentation=lsp.MarkupContent(kind=lsp.MarkupKind.Markdown, value=escape(c.doc, newlines=True))
            if c.doc else None,
            insert_text=c.insert, sort_text=f"{c.rank}{i:05d}"))
    return lsp.CompletionList(is_incomplete=False, items=items)


@_safe()
def definition(ls: TexgraphServer, params: lsp.DefinitionParams) -> lsp.Location | None:
    doc, line, col = _cursor(ls, params)
    span = doc.definition(line, col)
    return ls.location(doc, params.text_document.uri, span) if span is not None else None


@_safe()
def references(ls: TexgraphServer, params: lsp.ReferenceParams) -> list[lsp.Location] | None:
    doc, line, col = _cursor(ls, params)
    spans = doc.references(line, col, params.context.include_declaration)
    return [ls.location(doc, params.text_document.uri, s) for s in spans]


def _symbol(positions: Positions, s: Symbol) -> lsp.DocumentSymbol:
    return lsp.DocumentSymbol(name=s.name, kind=SYMBOL_KINDS.get(s.kind, lsp.SymbolKind.Variable),
                              range=positions.range(s.span), selection_range=positions.range(s.name_span),
                              detail=s.detail or None, children=[_symbol(positions, c) for c in s.children] or None)


@_safe()
def document_symbol(ls: TexgraphServer, params: lsp.DocumentSymbolParams) -> list[lsp.DocumentSymbol] | None:
    doc = ls.analysis(params.text_document.uri)
    positions = ls.positions(doc.text)
    return [_symbol(positions, s) for s in doc.symbols()]


def _refused(e: RenameError) -> JsonRpcException:
    return JsonRpcException(str(e), code=lsp.LSPErrorCodes.RequestFailed)


@_safe()
def prepare_rename(ls: TexgraphServer, params: lsp.PrepareRenameParams) -> lsp.PrepareRenameResult | None:
    doc, line, col = _cursor(ls, params)
    try:
        span, d = doc.prepare_rename(line, col)
    except RenameError as e:
        raise _refused(e) from None
    return lsp.PrepareRenamePlaceholder(range=ls.positions(doc.text).range(span), placeholder=d.name)


@_safe()
def rename(ls: TexgraphServer, params: lsp.RenameParams) -> lsp.WorkspaceEdit | None:
    doc, line, col = _cursor(ls, params)
    try:
        spans = doc.rename(line, col, params.new_name)
    except RenameError as e:
        raise _refused(e) from None
    positions = ls.positions(doc.text)
    edits = [lsp.TextEdit(range=positions.range(s), new_text=params.new_name) for s in spans]
    return lsp.WorkspaceEdit(changes={params.text_document.uri: edits})


@_safe()
def formatting(ls: TexgraphServer, params: lsp.DocumentFormattingParams) -> list[lsp.TextEdit] | None:
    doc = ls.analysis(params.text_document.uri)
    try:
        formatted = format_text(doc.text, doc.file)
    except CompileError:
        return None  # a file with errors is left as it is; its diagnostics say why
    if formatted == doc.text:
        return []
    return [lsp.TextEdit(range=ls.positions(doc.text).whole(), new_text=formatted)]


def make_server(debounce_ms: int = DEFAULT_DEBOUNCE_MS) -> TexgraphServer:
    """A server with every feature registered."""
    server = TexgraphServer(debounce_ms)
    features: list[tuple[str, Callable, Any]] = [
        (lsp.TEXT_DOCUMENT_DID_OPEN, did_open, None),
        (lsp.TEXT_DOCUMENT_DID_CHANGE, did_change, None),
        (lsp.TEXT_DOCUMENT_DID_SAVE, did_save, None),
        (lsp.TEXT_DOCUMENT_DID_CLOSE, did_close, None),
        (lsp.TEXT_DOCUMENT_HOVER, hover, None),
        (lsp.TEXT_DOCUMENT_COMPLETION, completion, lsp.CompletionOptions(trigger_characters=[".", ":", "(", ","])),
        (lsp.TEXT_DOCUMENT_DEFINITION, definition, None),
        (lsp.TEXT_DOCUMENT_REFERENCES, references, None),
        (lsp.TEXT_DOCUMENT_DOCUMENT_SYMBOL, document_symbol, None),
        (lsp.TEXT_DOCUMENT_PREPARE_RENAME, prepare_rename, None),
        (lsp.TEXT_DOCUMENT_RENAME, rename, None),
        (lsp.TEXT_DOCUMENT_FORMATTING, formatting, None),
    ]
    for method, handler, options in features:
        server.feature(method, options)(handler)
    return server


def run(debounce_ms: int = DEFAULT_DEBOUNCE_MS) -> None:
    """Serve over stdin and stdout until the client says exit (logs go to stderr)."""
    logging.basicConfig(level=logging.WARNING, format="texgraph lsp: %(levelname)s %(name)s: %(message)s")
    make_server(debounce_ms).start_io()
