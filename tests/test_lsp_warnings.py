"""The language server shows a warning (NaN/Inf texels replaced at load) as a warning, beside the
errors of the same file, and a file with only warnings as checked."""
from __future__ import annotations

from pathlib import Path

import pytest
import pytest_lsp
from lsprotocol import types as lsp
from pytest_lsp import LanguageClient

from lsp_client import config, diagnostics, errors_logged, initialize, open_doc, uri_of

pytestmark = pytest.mark.asyncio(loop_scope="module")

NAN_INF = Path(__file__).resolve().parents[1] / "examples" / "textures" / "nan_inf.exr"


@pytest_lsp.fixture(scope="module", config=config(debounce_ms=20))
async def client(lsp_client: LanguageClient):
    await initialize(lsp_client)
    yield
    await lsp_client.shutdown_session()
    assert errors_logged(lsp_client) == []


async def test_nan_and_inf_texels_show_as_a_warning(client: LanguageClient, tmp_path):
    text = f'texture sky: 2d = "{NAN_INF}"\noutput o: rgba = sample(sky, uv)\n'
    uri = uri_of(tmp_path / "w.tg")
    open_doc(client, uri, text)
    (d,) = await diagnostics(client, uri, 1)
    assert d.severity == lsp.DiagnosticSeverity.Warning and d.source == "texgraph"
    assert d.message.startswith(f"texture file '{NAN_INF}' has 4 NaN or infinite channel values")
    assert (d.range.start.line, d.range.start.character) == (0, 18)  # the path


async def test_a_warning_stays_beside_an_error(client: LanguageClient, tmp_path):
    text = f'texture sky: 2d = "{NAN_INF}"\noutput o: rgba = sample(sky, uv) + nope\n'
    uri = uri_of(tmp_path / "e.tg")
    open_doc(client, uri, text)
    diags = await diagnostics(client, uri, 1)
    assert sorted((d.severity, d.range.start.line) for d in diags) == [
        (lsp.DiagnosticSeverity.Error, 1), (lsp.DiagnosticSeverity.Warning, 0)]
