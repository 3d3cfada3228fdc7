"""docs/editor.md's Neovim 0.7 set-up, run in a real headless Neovim (Debian's 0.7.2): the block is
taken from the page, so the page and the test cannot drift apart.  Under CI a missing ``nvim``
fails (tools/bootstrap.sh --test installs it); elsewhere the tests skip."""
from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
MARKER = "<!-- neovim 0.7 set-up"

# Waits for the server's diagnostics, then writes what the buffer shows to $PROBE_RESULT.
DIAGNOSTICS_PROBE = r"""
vim.wait(30000, function() return #vim.diagnostic.get(0) > 0 end, 50)
local out = {}
for _, d in ipairs(vim.diagnostic.get(0)) do
  local message = d.message:gsub("\n", " | ")
  table.insert(out, string.format("diagnostic %d:%d %s", d.lnum + 1, d.col + 1, message))
end
table.insert(out, "filetype " .. vim.bo.filetype)
table.insert(out, "commentstring " .. vim.bo.commentstring)
for _, c in pairs(vim.lsp.buf_get_clients(0)) do table.insert(out, "client " .. c.name) end
vim.fn.writefile(out, os.getenv("PROBE_RESULT"))
vim.cmd("qa!")
"""
# Waits until the client is initialised, then saves the buffer (the set-up formats on save).
SAVE_PROBE = r"""
vim.wait(30000, function()
  for _, c in pairs(vim.lsp.buf_get_clients(0)) do
    if c.initialized then return true end
  end
  return false
end, 50)
vim.cmd("write")
vim.fn.writefile({"written"}, os.getenv("PROBE_RESULT"))
vim.cmd("qa!")
"""


def _nvim() -> str:
    exe = shutil.which("nvim")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("no nvim under CI: tools/bootstrap.sh --test installs Debian's neovim")
        pytest.skip("nvim is not installed")
    return exe


def _setup_block() -> str:
    text = (ROOT / "docs" / "editor.md").read_text(encoding="utf-8")
    block = re.search(r"```lua\n(.*?)```", text[text.index(MARKER):], re.S)
    assert block, "docs/editor.md has the Neovim 0.7 block after its marker"
    return block.group(1)


def _run(tmp_path: Path, probe: str, file: Path) -> list[str]:
    (tmp_path / "init.lua").write_text(_setup_block())
    (tmp_path / "probe.lua").write_text(probe)
    result = tmp_path / "result.txt"
    env = {**os.environ, "PROBE_RESULT": str(result), "HOME": str(tmp_path),
           "XDG_CONFIG_HOME": str(tmp_path / "config"), "XDG_DATA_HOME": str(tmp_path / "data"),
           "XDG_STATE_HOME": str(tmp_path / "state"),
           "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"}
    subprocess.run([_nvim(), "--headless", "-n", "-u", str(tmp_path / "init.lua"),
                    # a mistake in the probe quits at once (headless Neovim would wait on its message)
                    "-c", f"lua local ok, e = pcall(dofile, '{tmp_path / 'probe.lua'}') "
                          "if not ok then io.stderr:write(e) vim.cmd('cquit') end", str(file)],
                   cwd=tmp_path, env=env, timeout=90, check=True, capture_output=True, stdin=subprocess.DEVNULL)
    return result.read_text(encoding="utf-8").splitlines()


def test_the_documented_neovim_07_setup_shows_diagnostics(tmp_path):
    bad = tmp_path / "bad.tg"
    bad.write_text("param k: float = 1\noutput o: float = sine(k)\n")
    lines = _run(tmp_path, DIAGNOSTICS_PROBE, bad)
    assert lines[0] == "diagnostic 2:19 unknown op 'sine' | hint: did you mean 'sin'?"
    assert "filetype texgraph" in lines and "commentstring // %s" in lines and "client texgraph" in lines


def test_the_documented_neovim_07_setup_formats_on_save(tmp_path):
    ugly = tmp_path / "ugly.tg"
    ugly.write_text("output   o: float=1+2\n")
    assert _run(tmp_path, SAVE_PROBE, ugly) == ["written"]
    assert ugly.read_text() == "output o: float = 1 + 2\n"
