"""Start-up: each command imports what it uses (docs/performance.md, start-up; the times are
benchmarks/startup.py's, never a test's).  ``texgraph --help``, ``check`` and ``compile`` load none
of the heavy third-party modules; the command registry's summaries are the commands' own; the
hex-colour table is OpenColorIO's; the parser's cached tables survive a bad cache file."""
from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import click
import pytest

from texgraph import cli as cli_module
from texgraph.io import cache, color

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "marble.tg"
HEAVY = ("OpenImageIO", "PyOpenColorIO", "moderngl", "glcontext", "watchfiles", "pygls")

_PROBE = """
import json, sys
from texgraph.cli import cli
try:
    cli.main(sys.argv[2:], prog_name="texgraph")
except SystemExit:
    pass
open(sys.argv[1], "w").write(json.dumps(sorted(sys.modules)))
"""


def _modules_after(tmp_path: Path, *args: str, env: dict | None = None) -> set[str]:
    out = tmp_path / "modules.json"
    p = subprocess.run([sys.executable, "-c", _PROBE, str(out), *args], cwd=ROOT, capture_output=True, text=True,
                       env={**os.environ, **(env or {})})
    assert out.exists(), p.stderr[-2000:]
    return set(json.loads(out.read_text()))


@pytest.mark.parametrize("args", [("--help",), ("check", str(EXAMPLE)), ("compile", str(EXAMPLE)),
                                  ("compile", str(EXAMPLE), "--standalone", "--target", "essl300")])
def test_help_check_and_compile_load_no_heavy_module(tmp_path, args):
    loaded = _modules_after(tmp_path, *args)
    assert [m for m in HEAVY if m in loaded] == []
    assert not [m for m in loaded if m.startswith("texgraph.commands.") and m != "texgraph.commands.build"
                and not m.endswith(".shared")]


def test_help_loads_no_command_module_and_not_numpy(tmp_path):
    loaded = _modules_after(tmp_path, "--help")
    assert "numpy" not in loaded and "lark" not in loaded
    assert not [m for m in loaded if m.startswith("texgraph.commands") or m == "texgraph.pipeline"]


def test_the_render_command_still_loads_what_it_needs(tmp_path):
    loaded = _modules_after(tmp_path, "render", str(EXAMPLE), "-o", str(tmp_path / "m.png"), "--size", "8")
    assert (tmp_path / "m_albedo.png").exists()
    assert "OpenImageIO" in loaded and "PyOpenColorIO" in loaded  # the image was written through them


def test_every_summary_is_its_commands_help():
    # The registry's summary is what `texgraph --help` shows without importing the module.
    for name, entry in cli_module.COMMANDS.items():
        if not cli_module._available(entry):
            continue
        command = cli_module.cli.commands[name]
        for limit in (40, 60, 200, 10_000):
            assert (click.Command(name, help=entry.summary).get_short_help_str(limit)
                    == command.get_short_help_str(limit)), name


def test_the_help_from_the_registry_is_the_help_with_every_command_loaded():
    fresh = cli_module._Group(cli_module.cli.name, callback=cli_module.cli.callback, help=cli_module.cli.help,
                              params=cli_module.cli.params, context_settings=cli_module.cli.context_settings)
    ctx = click.Context(fresh, info_name="texgraph")
    before = fresh.get_help(ctx)
    assert fresh.commands.loaded == {}
    for name in list(fresh.commands):
        fresh.commands[name]  # noqa: B018  (load each)
    assert fresh.get_help(ctx) == before


def test_an_unknown_command_is_still_a_diagnostic():
    from click.testing import CliRunner

    r = CliRunner().invoke(cli_module.cli, ["nosuch"])
    assert r.exit_code == 1 and "No such command 'nosuch'" in r.output


def test_the_hex_table_is_opencolorio_s_conversion():
    assert color._decode_table() == color._decode_table_from_ocio()


def test_hex_colours_decode_the_same_with_and_without_the_table(monkeypatch):
    samples = ["#000", "#fff", "#ece8e0", "#4a4540", "#12345678", "#80808080", "#010203"]
    with_table = [color.decode_hex(s) for s in samples]
    monkeypatch.setattr(color, "_builtin_config", lambda: False)
    assert [color.decode_hex(s) for s in samples] == with_table


def test_a_studio_config_decodes_through_opencolorio(monkeypatch):
    calls = []
    real = color.convert
    monkeypatch.setattr(color, "convert", lambda *a: calls.append(a) or real(*a))
    monkeypatch.setenv("OCIO", "ocio://cg-config-latest")
    color.decode_hex("#ece8e0")
    assert calls


def test_the_cache_directory_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.delenv(cache.ENV_DIR, raising=False)
    monkeypatch.delenv(cache.ENV_OFF, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.directory() == tmp_path / "xdg" / "texgraph"
    monkeypatch.setenv("XDG_CACHE_HOME", "relative/ignored")
    assert cache.directory() == Path.home() / ".cache" / "texgraph"
    monkeypatch.setenv(cache.ENV_DIR, str(tmp_path / "mine"))
    assert cache.directory() == tmp_path / "mine"
    assert cache.ensure("sub") == tmp_path / "mine" / "sub" and (tmp_path / "mine" / "sub").is_dir()
    monkeypatch.setenv(cache.ENV_DIR, "")
    assert cache.directory() is None and cache.ensure() is None
    monkeypatch.setenv(cache.ENV_DIR, str(tmp_path / "mine"))
    monkeypatch.setenv(cache.ENV_OFF, "1")
    assert cache.directory() is None


@pytest.mark.parametrize("damage", ["garbage", "truncated", "read-only"])
def test_a_bad_parser_cache_is_rebuilt_or_skipped(tmp_path, damage):
    folder = tmp_path / "cache"
    env = {cache.ENV_DIR: str(folder)}
    check = [sys.executable, "-m", "texgraph", "check", str(EXAMPLE)]
    first = subprocess.run(check, cwd=ROOT, capture_output=True, text=True, env={**os.environ, **env})
    assert first.returncode == 0, first.stderr
    (tables,) = folder.glob("grammar-*.lalr")
    data = tables.read_bytes()
    if damage == "garbage":
        tables.write_bytes(b"not a cache\n" + os.urandom(512))
    elif damage == "truncated":
        tables.write_bytes(data[: len(data) // 2])
    else:
        tables.unlink()
        folder.chmod(0o500)
    try:
        again = subprocess.run(check, cwd=ROOT, capture_output=True, text=True, env={**os.environ, **env})
    finally:
        folder.chmod(0o700)
    assert again.returncode == 0 and again.stderr == first.stderr, again.stderr
    if damage != "read-only":
        assert tables.read_bytes().split(b"\n", 1)[0] == data.split(b"\n", 1)[0]  # rebuilt and written again
