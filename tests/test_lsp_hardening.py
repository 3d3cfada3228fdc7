"""The language server under hostile input (issue 15): markdown that escapes a hover's code block,
old Mac line endings, requests with invalid positions or for documents never opened, control
characters, and long documents, whose cost must not grow with their syntax errors."""
from __future__ import annotations

import asyncio
import re
from concurrent.futures import Future

import pytest
import pytest_lsp
from hypothesis import given, settings
from hypothesis import strategies as st
from lark.exceptions import UnexpectedInput
from lsprotocol import types as lsp
from pygls.exceptions import JsonRpcException
from pygls.protocol.json_rpc import JsonRPCRequestMessage
from pytest_lsp import LanguageClient

from lsp_client import config, diagnostics, doc_id, errors_logged, initialize, open_doc, uri_of
from texgraph.lang import parse
from texgraph.lsp.analysis import Document, code_block, code_span
from texgraph.lsp.completion import complete
from texgraph.lsp.positions import Positions


def utf16(s: str) -> int:
    return len(s.encode("utf-16-le")) // 2


# ---------------------------------------------------------------------------------------------
# Hover markdown


def fenced_body(markdown: str) -> str:
    """The text inside the first fenced block of ``markdown``, read as CommonMark does: the block
    ends at the first line that is a fence of at least the opening fence's length."""
    lines = markdown.split("\n")
    fence = re.match(r"`{3,}", lines[0]).group(0)
    for i, line in enumerate(lines[1:], start=1):
        if re.fullmatch(rf"\s*`{{{len(fence)},}}\s*", line):
            return "\n".join(lines[1:i])
    raise AssertionError("the code block never closes")


@settings(max_examples=200, deadline=None)
@given(st.text(st.sampled_from("`a \n<>[]()"), max_size=40))
def test_a_code_block_holds_any_text(text):
    assert fenced_body(code_block(text)) == text


def test_a_code_span_holds_backticks():
    assert code_span("a`b") == "``a`b``" and code_span("`x`") == "`` `x` ``"


def test_a_block_comment_with_a_fence_stays_inside_the_hover(tmp_path):
    text = ("param p: float = 1 /* ```\n[link](https://example.com) <img src=x onerror=alert(1)>\n"
            "```` */ + 2\noutput o: float = p\n")
    doc = Document(text, str(tmp_path / "f.tg"))
    h = doc.hover(4, 19)
    body = fenced_body(h.text)
    assert "[link]" in body and "<img" in body and "*/ + 2" in body  # all of it code, none of it markdown


# ---------------------------------------------------------------------------------------------
# Line endings


def test_old_mac_line_endings_place_diagnostics_and_hovers_on_their_lines(tmp_path):
    text = "let a = 1\r// note\rlet b = nosuch\routput o: float = a\r"
    doc = Document(text, str(tmp_path / "cr.tg"))
    [d] = doc.diagnostics
    assert (d.message, d.span.line, d.span.col) == ("unknown name 'nosuch'", 3, 9)
    positions = Positions(text, utf16)
    assert positions.range(d.span) == lsp.Range(start=lsp.Position(line=2, character=8),
                                                end=lsp.Position(line=2, character=14))
    line, col = positions.from_lsp(lsp.Position(line=3, character=18))  # the 'a' of the output
    h = doc.hover(line, col)
    assert h is not None and "let a" in h.text and positions.range(h.span).start.line == 3


def test_crlf_line_endings_keep_their_positions(tmp_path):
    text = "let a = 1\r\nlet b = nosuch\r\noutput o: float = a\r\n"
    [d] = Document(text, str(tmp_path / "crlf.tg")).diagnostics
    assert (d.span.line, d.span.col) == (2, 9)


# ---------------------------------------------------------------------------------------------
# Long documents: every part is parsed a bounded number of times, however many errors


def long_document(lines: int, broken: int) -> str:
    out = [f"let v{i} = fbm(position * {i % 7 + 1}.5, octaves: 3) + {i}.0\n" for i in range(lines)]
    for k in range(broken):
        out[(k + 1) * lines // (broken + 1)] = f"let broken{k} = (1 +\n"
    return "".join(out) + "output o: float = v0 + v1\n"


@pytest.fixture
def parsed_characters(monkeypatch) -> list[int]:
    """The characters other than white space that lark read in each parse (up to the error, in
    one that fails)."""
    counts: list[int] = []
    real = parse._parse_piece

    def counting(text: str):
        try:
            return real(text)
        except UnexpectedInput as e:
            text = text[:parse._error_at(text, e)[1]]
            raise
        finally:
            counts.append(len(text) - text.count(" ") - text.count("\n"))

    monkeypatch.setattr(parse, "_parse_piece", counting)
    return counts


@pytest.mark.parametrize("broken", [0, 1, 5, 19])
def test_syntax_recovery_parses_each_part_about_twice(parsed_characters, broken):
    text = long_document(2000, broken)
    module, diags = parse.parse_partial(text, "long.tg")
    assert len(diags) == broken and len(module.decls) == 2001 - broken
    assert sum(parsed_characters) <= 2 * (len(text) - text.count(" ") - text.count("\n"))


def test_completion_in_a_long_document_parses_only_around_the_cursor(tmp_path, parsed_characters):
    text = long_document(2000, 3) + "fn f(q: vec2) -> float {\n    let d = length(q)\n    return d +\n}\n"
    doc = Document(text, str(tmp_path / "long.tg"))
    parsed_characters.clear()
    names = {c.label for c in complete(doc, 2004, 16)}  # after 'return d +'
    assert {"q", "d"} <= names
    assert sum(parsed_characters) < 200


# ---------------------------------------------------------------------------------------------
# Over stdio


@pytest_lsp.fixture(scope="module", config=config(debounce_ms=10))
async def client(lsp_client: LanguageClient):
    await initialize(lsp_client)
    yield
    await lsp_client.shutdown_session()


@pytest.mark.asyncio(loop_scope="module")
async def test_a_request_with_a_negative_position_is_answered_with_an_error(client, tmp_path):
    uri = uri_of(tmp_path / "a.tg")
    open_doc(client, uri, "output o: float = 1\n")
    await diagnostics(client, uri, 1)
    for k, position in enumerate(({"line": -1, "character": 0}, {"line": 0, "character": -5},
                                  {"line": "x", "character": 0})):
        # Sent as raw JSON: the client's own types would refuse to write such a request.
        params = {"textDocument": {"uri": uri}, "position": position}
        answer: Future = Future()
        client.protocol._request_futures[f"bad-{k}"] = answer
        client.protocol._send_data(JsonRPCRequestMessage(id=f"bad-{k}", method="textDocument/hover",
                                                         jsonrpc="2.0", params=params))
        with pytest.raises(JsonRpcException, match="invalid parameters for textDocument/hover"):
            await asyncio.wait_for(asyncio.wrap_future(answer), 10)
    # and the server goes on answering
    h = await client.text_document_hover_async(lsp.HoverParams(text_document=doc_id(uri),
                                                               position=lsp.Position(line=0, character=8)))
    assert h is not None and "output o: float" in h.contents.value


@pytest.mark.asyncio(loop_scope="module")
async def test_a_request_for_a_document_never_opened_is_answered_with_nothing(client, tmp_path):
    for name in ("missing.tg", "/dev/zero"):
        uri = uri_of(tmp_path / name) if not name.startswith("/") else "file:///dev/zero"
        pos = lsp.Position(line=0, character=0)
        assert await client.text_document_hover_async(lsp.HoverParams(text_document=doc_id(uri), position=pos)) is None
        assert await client.text_document_document_symbol_async(
            lsp.DocumentSymbolParams(text_document=doc_id(uri))) is None
    assert errors_logged(client) == []


@pytest.mark.asyncio(loop_scope="module")
async def test_control_characters_reach_the_editor_escaped(client, tmp_path):
    uri = uri_of(tmp_path / "c.tg")
    open_doc(client, uri, 'import "\x1b]0;owned\x07.tg"\noutput o: float = 1 /* \x1b[31m */\n')
    [d] = await diagnostics(client, uri, 1)
    assert d.message.startswith("a string cannot hold the control character '\\x1b'") and "\x1b" not in d.message
    h = await client.text_document_hover_async(lsp.HoverParams(text_document=doc_id(uri),
                                                               position=lsp.Position(line=1, character=8)))
    assert "\x1b" not in h.contents.value
