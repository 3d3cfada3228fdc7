"""Rendering on a Dask cluster for real: a ``dask scheduler`` and two ``dask worker`` processes on
localhost (free ports), the images byte for byte the single-process ones; a worker killed mid-bake
and the bake still complete and correct; a scheduler that cannot be reached is a message, exit 2,
no file."""
from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[1]
ROCK = ROOT / "examples" / "rock.tg"
BIN = Path(sys.executable).parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def texgraph(*args, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "texgraph", *map(str, args)], capture_output=True, text=True,
                          cwd=ROOT, **kw)


def _dask(*args) -> subprocess.Popen:
    return subprocess.Popen([str(BIN / "dask"), *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)


def _workers(address: str) -> int:
    from distributed import Client

    with Client(address, timeout=10) as c:
        return len(c.scheduler_info(n_workers=-1)["workers"])


@pytest.fixture
def cluster():
    """A scheduler and two single-threaded workers; yields (address, worker processes)."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    procs = [_dask("scheduler", "--host", "127.0.0.1", "--port", str(port), "--dashboard-address", ":0")]
    workers = []
    try:
        deadline = time.monotonic() + 60
        while True:
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.2)
        workers = [_dask("worker", address, "--nthreads", "1", "--nworkers", "1", "--no-dashboard",
                         "--death-timeout", "60") for _ in range(2)]
        procs += workers
        while _workers(address) < 2:
            assert time.monotonic() < deadline, "the workers did not join"
            time.sleep(0.3)
        yield address, workers
    finally:
        for p in procs:
            if p.poll() is None:
                os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            try:
                p.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(p.pid, signal.SIGKILL)
                p.wait()


def _same_files(a: Path, b: Path) -> None:
    names = sorted(p.name for p in a.iterdir())
    assert names == sorted(p.name for p in b.iterdir()) and names
    for n in names:
        assert (a / n).read_bytes() == (b / n).read_bytes(), n


def test_a_cluster_renders_the_single_process_images(cluster, tmp_path):
    address, _ = cluster
    common = ["--size", "160x96", "--tile", "16"]
    one = texgraph("render", ROCK, "--out-dir", tmp_path / "one", *common)
    assert one.returncode == 0, one.stderr
    many = texgraph("render", ROCK, ROOT / "examples" / "marble.tg", "--out-dir", tmp_path / "many",
                    "--scheduler", address, *common)
    assert many.returncode == 0, many.stderr
    assert "Traceback" not in many.stderr
    single_marble = texgraph("render", ROOT / "examples" / "marble.tg", "--out-dir", tmp_path / "one", *common)
    assert single_marble.returncode == 0
    _same_files(tmp_path / "one", tmp_path / "many")


def _busy_worker(address: str, workers: list[subprocess.Popen], bake: subprocess.Popen) -> subprocess.Popen:
    """The process (group) of a worker that is rendering a strip of the bake, as soon as one is."""
    from distributed import Client

    by_pid = {w.pid: w for w in workers}
    deadline = time.monotonic() + 120
    with Client(address, timeout=10) as c:
        while time.monotonic() < deadline and bake.poll() is None:
            busy = [addr for addr, keys in c.processing().items() if keys]
            if busy:  # the worker's parent is the `dask worker` process the fixture started
                for addr, parent in c.run(os.getppid, workers=busy).items():
                    if parent in by_pid:
                        return by_pid[parent]
            time.sleep(0.05)
    raise AssertionError("no worker took a strip of the bake before it ended")


def test_a_worker_killed_mid_bake_has_its_strips_rerun(cluster, tmp_path):
    address, workers = cluster
    common = ["--size", "256x512", "--tile", "32", "--ext", "exr"]
    one = texgraph("render", ROCK, "--out-dir", tmp_path / "one", *common)
    assert one.returncode == 0, one.stderr
    bake = subprocess.Popen([sys.executable, "-m", "texgraph", "render", ROCK, "--out-dir", tmp_path / "many",
                             "--scheduler", address, *common], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    victim = _busy_worker(address, workers, bake)  # killed while it holds a strip
    os.killpg(victim.pid, signal.SIGKILL)
    _, err = bake.communicate(timeout=300)
    assert bake.returncode == 0, err
    _same_files(tmp_path / "one", tmp_path / "many")


def test_a_scheduler_that_cannot_be_reached(tmp_path):
    port = _free_port()
    r = texgraph("render", ROCK, "-o", tmp_path / "x.png", "--size", "16", "--scheduler", f"tcp://127.0.0.1:{port}",
                 env={**os.environ, "TEXGRAPH_DASK_TIMEOUT": "2"})
    assert r.returncode == 2
    assert f"cannot reach the Dask scheduler at 'tcp://127.0.0.1:{port}'" in r.stderr
    assert "Traceback" not in r.stderr and list(tmp_path.iterdir()) == []
    r = texgraph("render", ROCK, "-o", tmp_path / "x.png", "--size", "16", "--scheduler", "no such::address",
                 env={**os.environ, "TEXGRAPH_DASK_TIMEOUT": "2"})
    assert r.returncode == 2 and "cannot reach the Dask scheduler" in r.stderr and "Traceback" not in r.stderr
    assert list(tmp_path.iterdir()) == []


def test_cluster_options_are_checked(tmp_path):
    r = texgraph("render", ROCK, "-o", tmp_path / "x.png", "--workers", "2", "--scheduler", "tcp://h:1")
    assert r.returncode == 1 and "not both" in r.stderr
    r = texgraph("render", ROCK, "-o", tmp_path / "x.png", "--workers", "0")
    assert r.returncode == 1 and "outside 1..1024" in r.stderr
    r = texgraph("render", ROCK, "-o", tmp_path / "x.png", "--workers", "2", "--backend", "gl")
    assert r.returncode == 1 and "--backend cpu" in r.stderr


def test_a_local_cluster(tmp_path):
    common = ["--size", "96x64", "--tile", "16"]
    assert texgraph("render", ROCK, "--out-dir", tmp_path / "one", *common).returncode == 0
    r = texgraph("render", ROCK, "--out-dir", tmp_path / "many", "--workers", "2", *common)
    assert r.returncode == 0, r.stderr
    _same_files(tmp_path / "one", tmp_path / "many")
