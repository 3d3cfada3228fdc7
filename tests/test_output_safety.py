"""Outputs never destroy: devices and pipes are written into, not replaced; an input of the run is
never overwritten; in-place fmt keeps links, mode and owner; stdout failures are one line and
exit 1; a killed run leaves the old file or the new one, and its temporaries are found later.

Every command that writes a file is driven against every kind of thing an output path can name
(the classes, not only the instances the fuzzer found), through the real command line.
"""
from __future__ import annotations

import os
import random
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import CliRunner

from texgraph.cli import cli
from texgraph.io import atomic

SOURCE = "param s: float = 4\noutput h: float = fract(position.x * s)\n"
UGLY = "output   h :float=position.x\n"
ROOT = Path(__file__).resolve().parents[1]


def run(*args) -> "click.testing.Result":  # noqa: F821
    return CliRunner().invoke(cli, [str(a) for a in args])


def run_process(*args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "texgraph", *map(str, args)], capture_output=True, **kw)


@pytest.fixture
def source(tmp_path) -> Path:
    p = tmp_path / "g.tg"
    p.write_text(SOURCE)
    return p


def _char_device(path: Path) -> Path | None:
    """A private copy of /dev/null (same major/minor) at ``path``, where this user may make one."""
    try:
        os.mknod(path, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    except (PermissionError, OSError):
        return None
    try:
        with open(path, "wb") as f:
            f.write(b"x")
    except OSError:  # a filesystem mounted nodev
        path.unlink()
        return None
    return path


# ------------------------------------------------------------------- devices, pipes, directories
def _writers(source: Path, out: Path) -> dict[str, list]:
    return {
        "compile -o": ["compile", source, "-o", out],
        "compile --reflect": ["compile", source, "-o", out.parent / "x.glsl", "--reflect", out],
    }


@pytest.mark.parametrize("writer", ["compile -o", "compile --reflect"])
def test_a_character_device_is_written_into_not_replaced(source, tmp_path, writer):
    dev = _char_device(tmp_path / "null")
    if dev is None:
        dev = Path("/dev/null")  # the very case that broke a machine: still a device afterwards
    before = os.stat(dev)
    result = run(*_writers(source, dev)[writer])
    assert result.exit_code == 0, result.output
    after = os.stat(dev)
    assert stat.S_ISCHR(after.st_mode) and after.st_rdev == before.st_rdev
    assert not list(tmp_path.glob(".null*"))


def test_dev_null_stays_a_device():
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)  # (after the tests above, in this process)


@pytest.mark.parametrize("writer", ["compile -o", "compile --reflect"])
def test_a_fifo_is_written_into(source, tmp_path, writer):
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    received = []

    import threading

    def reader():
        with open(fifo, "rb") as f:
            received.append(f.read())

    t = threading.Thread(target=reader, daemon=True)
    t.start()
    result = run(*_writers(source, fifo)[writer])
    t.join(timeout=30)
    assert result.exit_code == 0, result.output
    assert stat.S_ISFIFO(os.stat(fifo).st_mode)
    assert received and received[0].strip()  # the GLSL or the manifest came through the pipe


def test_a_directory_is_refused(source, tmp_path):
    folder = tmp_path / "d"
    folder.mkdir()
    result = run("compile", source, "-o", folder)
    assert result.exit_code == 1 and "directory" in result.output
    assert folder.is_dir() and not list(folder.iterdir())


def test_dash_is_standard_output(source):
    result = run("compile", source, "-o", "-")
    assert result.exit_code == 0 and result.stdout == run("compile", source).stdout != ""
    assert not Path("-").exists()
    both = run("compile", source, "--reflect", "-")
    assert both.exit_code == 1 and "cannot both go to standard output" in both.output


# -------------------------------------------------------------------------- inputs of the run
def test_compile_never_overwrites_its_source(source):
    for flag in ("-o", "--reflect"):
        args = ["compile", source, flag, source] + (["-o", source.with_suffix(".glsl")] if flag == "--reflect" else [])
        result = run(*args)
        assert result.exit_code == 1 and "is an input of this run" in result.output
        assert source.read_text() == SOURCE


def test_an_input_reached_through_a_link_or_an_import_is_protected(source, tmp_path):
    link = tmp_path / "link.glsl"
    link.symlink_to(source)
    assert run("compile", source, "-o", link).exit_code == 1
    lib = tmp_path / "lib.tg"
    lib.write_text("fn twice(x: float) -> float = x * 2\n")
    main = tmp_path / "main.tg"
    main.write_text('import "lib.tg"\noutput h: float = twice(position.x)\n')
    hard = tmp_path / "hard.glsl"
    os.link(lib, hard)
    result = run("compile", main, "-o", hard)
    assert result.exit_code == 1 and "input" in result.output
    assert lib.read_text().startswith("fn twice")


def test_manifest_and_glsl_cannot_be_one_file(source, tmp_path):
    out = tmp_path / "x.glsl"
    result = run("compile", source, "-o", out, "--reflect", out)
    assert result.exit_code == 1 and "same file" in result.output
    assert not out.exists()


def test_render_never_overwrites_a_texture_it_reads(tmp_path):
    import numpy as np
    import OpenImageIO as oiio

    image = tmp_path / "t.png"
    oiio.ImageBuf(np.full((4, 4, 3), 0.5, dtype=np.float32)).write(str(image))
    before = image.read_bytes()
    graph = tmp_path / "t.tg"
    graph.write_text('texture t: 2d = "t.png"\noutput c: color = sample(t, uv).rgb\n')
    result = run("render", graph, "-o", image, "--size", "8")
    assert result.exit_code == 1 and "is an input of this run" in result.output
    assert image.read_bytes() == before


# ------------------------------------------------------------------------- existing files kept
def test_an_existing_output_keeps_its_mode(source, tmp_path):
    out = tmp_path / "x.glsl"
    out.write_text("old")
    out.chmod(0o640)
    assert run("compile", source, "-o", out).exit_code == 0
    assert stat.S_IMODE(out.stat().st_mode) == 0o640 and "old" not in out.read_text()


def test_an_output_symlink_stays_a_link_and_its_target_is_written(source, tmp_path):
    real = tmp_path / "real.glsl"
    real.write_text("old")
    link = tmp_path / "link.glsl"
    link.symlink_to(real.name)
    assert run("compile", source, "-o", link).exit_code == 0
    assert link.is_symlink() and "old" not in real.read_text()


@pytest.fixture
def ugly(tmp_path) -> Path:
    p = tmp_path / "u.tg"
    p.write_text(UGLY)
    return p


@pytest.mark.parametrize("mode", [0o600, 0o755, 0o640])
def test_fmt_keeps_the_mode(ugly, mode):
    ugly.chmod(mode)
    assert run("fmt", ugly).exit_code == 0
    assert ugly.read_text() != UGLY and stat.S_IMODE(ugly.stat().st_mode) == mode


def test_fmt_formats_a_symlinks_target_and_keeps_the_link(ugly, tmp_path):
    link = tmp_path / "l.tg"
    link.symlink_to(ugly.name)
    assert run("fmt", link).exit_code == 0
    assert link.is_symlink() and ugly.read_text() != UGLY


def test_fmt_keeps_hard_links(ugly, tmp_path):
    other = tmp_path / "other.tg"
    os.link(ugly, other)
    assert run("fmt", ugly).exit_code == 0
    assert os.path.samefile(ugly, other) and other.read_text() == ugly.read_text() != UGLY
    assert not [p for p in tmp_path.iterdir() if ".tg-" in p.name]


@pytest.mark.skipif(os.geteuid() != 0, reason="only root may give a file to another owner")
def test_fmt_keeps_the_owner(ugly):
    os.chown(ugly, 65534, 65534)
    assert run("fmt", ugly).exit_code == 0
    st = ugly.stat()
    assert (st.st_uid, st.st_gid) == (65534, 65534) and ugly.read_text() != UGLY


# ------------------------------------------------------------------------ standard output fails
STDOUT_WRITERS = [["compile", "{src}"], ["check", "--format", "json", "{src}"], ["ops"],
                  ["fmt", "-"], ["fmt", "--check", "{ugly}"]]


def _argv(args: list[str], source: Path, ugly_path: Path) -> list[str]:
    return [a.format(src=source, ugly=ugly_path) for a in args]


@pytest.mark.parametrize("args", STDOUT_WRITERS, ids=lambda a: " ".join(a))
def test_a_full_disk_on_stdout_is_one_line_and_exit_1(source, ugly, args):
    with open("/dev/full", "wb") as full:
        p = subprocess.run([sys.executable, "-m", "texgraph", *_argv(args, source, ugly)], stdout=full,
                           stderr=subprocess.PIPE, input=UGLY.encode())
    err = p.stderr.decode()
    assert p.returncode == 1, err
    assert "Traceback" not in err and "cannot write to standard output" in err
    assert len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("args", STDOUT_WRITERS[:3], ids=lambda a: " ".join(a))
def test_a_closed_stdout_is_one_line_and_exit_1(source, ugly, args):
    p = subprocess.run([sys.executable, "-m", "texgraph", *_argv(args, source, ugly)], stdout=subprocess.DEVNULL,
                       stderr=subprocess.PIPE, stdin=subprocess.DEVNULL,
                       preexec_fn=lambda: os.close(1))
    err = p.stderr.decode()
    assert p.returncode == 1 and "Traceback" not in err and "standard output is closed" in err


def test_a_broken_pipe_is_one_line_and_exit_1():
    r, w = os.pipe()
    os.close(r)  # nobody will read: the first write gets EPIPE
    try:
        p = subprocess.run([sys.executable, "-m", "texgraph", "ops"], stdout=w, stderr=subprocess.PIPE)
    finally:
        os.close(w)
    err = p.stderr.decode()
    assert p.returncode == 1 and "Traceback" not in err and "Broken pipe" in err


def test_an_absurd_tile_is_a_diagnostic(source, tmp_path):
    result = run("render", source, "-o", tmp_path / "x.png", "--tile", "99999999999")
    assert result.exit_code == 1 and "--tile 99999999999 is outside 1..16384" in result.output


# ----------------------------------------------------------------------- temporaries and kills
def test_leftover_temporaries_of_dead_processes_are_removed(tmp_path):
    target = tmp_path / "x.glsl"
    child = subprocess.Popen(["true"])  # a pid whose process has finished
    child.wait()
    mine_dead = tmp_path / f".x.glsl.tg-{child.pid}-0123abcd.tmp.glsl"
    alive = tmp_path / f".x.glsl.tg-{os.getppid()}-0123abcd.tmp.glsl"
    unrelated = tmp_path / ".x.glsl.swp"
    for p in (mine_dead, alive, unrelated):
        p.write_text("partial")
    atomic.write_text(target, "new")
    assert target.read_text() == "new"
    assert not mine_dead.exists() and alive.exists() and unrelated.exists()


def test_sigterm_removes_the_temporary(tmp_path):
    code = ("import os, signal; from texgraph.io import atomic; atomic.install_signal_cleanup()\n"
            f"with atomic.atomic_path({str(tmp_path / 'x.txt')!r}) as t:\n"
            "    t.write_text('half'); os.kill(os.getpid(), signal.SIGTERM)\n")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True)
    assert p.returncode == 128 + signal.SIGTERM
    assert list(tmp_path.iterdir()) == []


KILLED = {
    "render": lambda d: ["render", ROOT / "examples" / "marble.tg", "-o", d / "m.png", "--size", "160x160",
                         "--output", "albedo"],
    "compile -o": lambda d: ["compile", ROOT / "examples" / "marble.tg", "-o", d / "m.glsl"],
    "fmt": lambda d: ["fmt", d / "f.tg"],
}


@pytest.mark.parametrize("command", sorted(KILLED))
def test_sigkill_at_random_moments_leaves_old_or_new_and_no_temporary_for_long(tmp_path, command):
    rng = random.Random(f"kill {command}")
    args = KILLED[command](tmp_path)
    target = {"render": tmp_path / "m.png", "compile -o": tmp_path / "m.glsl", "fmt": tmp_path / "f.tg"}[command]
    marble = (ROOT / "examples" / "marble.tg").read_text()
    old = marble.replace(" = ", "  =   ").encode() if command == "fmt" else b"old contents"
    target.write_bytes(old)
    complete = run_process(*args)
    assert complete.returncode == 0, complete.stderr
    new = target.read_bytes()
    assert new != old
    start = time.monotonic()
    done = run_process(*args)  # how long one run takes, to spread the kills over it
    span = time.monotonic() - start
    assert done.returncode == 0
    for _ in range(4):
        target.write_bytes(old)
        p = subprocess.Popen([sys.executable, "-m", "texgraph", *map(str, args)],
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(rng.uniform(0.3, 1.0) * span)
        p.send_signal(signal.SIGKILL)
        p.wait()
        assert target.read_bytes() in (old, new)  # never a part of either
    # A later run to the same target removes what the killed runs left.
    assert run_process(*args).returncode == 0
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
    assert target.read_bytes() == new
