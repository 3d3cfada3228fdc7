"""The GL program-binary cache (texgraph/backends/programcache.py): entries are validated, and a
bad entry (corrupt, truncated, refused by the driver, written for another driver), a cache
directory that cannot be written, or a driver without binary formats each fall back to compiling
from source, with the same image."""
from __future__ import annotations

import ctypes

import numpy as np
import pytest

from texgraph.backends import gl, programcache as pc
from texgraph.io import cache
from texgraph.pipeline import compile_text

SOURCE = """param k: float = 3.0
output v: vec4 = vec4(fbm(position * k, octaves: 3), uv, 1.0)
output w: float = fract(uv.x * k) + perlin(position * 5.0)
"""
SIZE = 24


# ------------------------------------------------------------------ entries, without a GL context
def test_an_entry_round_trips():
    digest = pc.key("v", "f", "driver")
    data = pc.encode(digest, 0x875F, b"payload bytes")
    assert pc.decode(data, digest) == (0x875F, b"payload bytes")


def test_the_key_covers_both_sources_and_the_driver():
    keys = {pc.key("v", "f", "d"), pc.key("v", "f", "d2"), pc.key("v2", "f", "d"), pc.key("v", "f2", "d"),
            pc.key("vf", "", "d"), pc.key("", "vf", "d")}
    assert len(keys) == 6


@pytest.mark.parametrize("damage", ["truncated", "flipped", "extended", "magic", "empty", "header only"])
def test_a_damaged_entry_is_refused(damage):
    digest = pc.key("v", "f", "driver")
    data = pc.encode(digest, 1, bytes(range(200)))
    bad = {"truncated": data[:-7], "flipped": data[:-1] + bytes([data[-1] ^ 1]), "extended": data + b"x",
           "magic": b"X" + data[1:], "empty": b"", "header only": data[:len(pc.MAGIC) + 10]}[damage]
    assert pc.decode(bad, digest) is None


def test_an_entry_of_another_key_is_refused():
    data = pc.encode(pc.key("v", "f", "driver A"), 1, b"payload")
    assert pc.decode(data, pc.key("v", "f", "driver B")) is None


def test_writes_are_atomic_and_never_raise(tmp_path, monkeypatch):
    path = tmp_path / "entry.bin"
    pc._write(path, b"first")
    pc._write(path, b"second")
    assert path.read_bytes() == b"second"
    assert [p.name for p in tmp_path.iterdir()] == ["entry.bin"]  # no temporary file left

    def refuse(*args, **kwargs):
        raise PermissionError(13, "read-only")

    monkeypatch.setattr(pc, "write_bytes", refuse)
    pc._write(tmp_path / "other.bin", b"x")  # no exception
    assert not (tmp_path / "other.bin").exists()


def test_the_directory_keeps_the_entries_used_last(tmp_path):
    import os

    for i in range(6):
        path = tmp_path / f"{i:064x}.bin"
        path.write_bytes(b"x")
        os.utime(path, (1000 + i, 1000 + i))
    os.utime(tmp_path / f"{0:064x}.bin", (5000, 5000))  # used last
    writing = tmp_path / f".{1:064x}.bin.tg-1-ab.tmp.bin"  # a writer's temporary: not an entry
    writing.write_bytes(b"half")
    pc._trim(tmp_path, 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == [writing.name] + [f"{i:064x}.bin" for i in (0, 4, 5)]


def test_the_cache_can_be_turned_off(monkeypatch, tmp_path):
    monkeypatch.setenv(cache.ENV_DIR, str(tmp_path))
    monkeypatch.setenv(cache.ENV_OFF, "1")
    assert cache.ensure(pc.SUBDIR) is None


# ---------------------------------------------------------------------------------- on GL
@pytest.fixture
def graph():
    return compile_text(SOURCE, "cache.tg").graph


@pytest.fixture
def cache_dir(tmp_path, monkeypatch):
    monkeypatch.setenv(cache.ENV_DIR, str(tmp_path / "cache"))
    monkeypatch.delenv(cache.ENV_OFF, raising=False)
    return tmp_path / "cache" / pc.SUBDIR


@pytest.fixture
def reference(gl_context, graph, monkeypatch):
    """The images compiled from source with the cache off."""
    with monkeypatch.context() as m:
        m.setenv(cache.ENV_OFF, "1")
        images = gl.render(graph, SIZE, SIZE, params={"k": (2.5,)})
        assert pc.STATS.last == "off"
    return images


@pytest.fixture
def binaries(gl_context):
    if not pc.supported(gl_context):
        pytest.skip("this driver offers no program binary format (Mesa: only with its shader cache on)")


def _render(graph):
    return gl.render(graph, SIZE, SIZE, params={"k": (2.5,)})


def _same(a, b):
    assert a.keys() == b.keys()
    for name in a:
        np.testing.assert_array_equal(a[name], b[name])


def _entry(cache_dir):
    (path,) = cache_dir.glob("*.bin")
    return path


def test_a_second_render_loads_the_binary(graph, cache_dir, reference, binaries):
    _same(_render(graph), reference)
    assert pc.STATS.last == "miss"
    data = _entry(cache_dir).read_bytes()
    _same(_render(graph), reference)
    assert pc.STATS.last == "hit"
    assert _entry(cache_dir).read_bytes() == data


@pytest.mark.parametrize("damage", ["corrupt", "truncated", "refused by the driver", "another file's entry"])
def test_a_bad_entry_is_compiled_again_and_replaced(graph, cache_dir, reference, binaries, damage):
    _render(graph)
    path = _entry(cache_dir)
    data = path.read_bytes()
    digest = bytes.fromhex(path.stem)
    if damage == "corrupt":
        path.write_bytes(data[:-100] + bytes(b ^ 0x5A for b in data[-100:]))
    elif damage == "truncated":
        path.write_bytes(data[:len(data) // 3])
    elif damage == "refused by the driver":  # a valid entry whose binary the driver cannot load
        path.write_bytes(pc.encode(digest, pc.decode(data, digest)[0], b"\0not a program" * 64))
    else:
        path.write_bytes(pc.encode(pc.key("other", "shaders", "driver"), 1, b"payload"))
    _same(_render(graph), reference)
    assert pc.STATS.last == "rejected"
    assert pc.decode(path.read_bytes(), digest) is not None  # rewritten
    _same(_render(graph), reference)
    assert pc.STATS.last == "hit"


def test_a_refused_binary_leaves_no_gl_error_behind(graph, cache_dir, reference, binaries, gl_context, monkeypatch):
    def errors_after(render) -> list[str]:
        while gl_context.error != "GL_NO_ERROR":  # whatever came before
            pass
        render()
        found = []
        while (e := gl_context.error) != "GL_NO_ERROR":
            found.append(e)
        return found

    with monkeypatch.context() as m:
        m.setenv(cache.ENV_OFF, "1")
        plain = errors_after(lambda: _render(graph))  # what a render leaves without the cache
    _render(graph)
    path = _entry(cache_dir)
    path.write_bytes(pc.encode(bytes.fromhex(path.stem), 0xDEAD, b"garbage"))  # an unknown format: GL_INVALID_ENUM
    assert errors_after(lambda: _same(_render(graph), reference)) == plain
    assert pc.STATS.last == "rejected"


def test_another_driver_string_is_another_entry(graph, cache_dir, reference, binaries, monkeypatch):
    _render(graph)
    first = _entry(cache_dir)
    monkeypatch.setattr(pc, "_driver", lambda ctx: "Another vendor\nAnother renderer\n9.9")
    _same(_render(graph), reference)
    assert pc.STATS.last == "miss"
    assert len(list(cache_dir.glob("*.bin"))) == 2 and first.exists()


def test_an_unwritable_cache_directory_compiles_every_time(graph, cache_dir, reference, binaries, monkeypatch):
    cache_dir.mkdir(parents=True)
    cache_dir.chmod(0o500)

    def refuse(*args, **kwargs):  # as root, chmod alone does not stop writes
        raise PermissionError(13, "read-only")

    monkeypatch.setattr(pc, "write_bytes", refuse)
    try:
        for _ in range(2):
            _same(_render(graph), reference)
            assert pc.STATS.last == "miss"
        assert list(cache_dir.iterdir()) == []
    finally:
        cache_dir.chmod(0o700)


def test_a_cache_path_that_is_a_file_is_no_cache(graph, tmp_path, reference, monkeypatch):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    monkeypatch.setenv(cache.ENV_DIR, str(blocker))
    monkeypatch.delenv(cache.ENV_OFF, raising=False)
    _same(_render(graph), reference)
    assert pc.STATS.last == "off"


def test_a_driver_without_binary_formats_compiles_from_source(graph, cache_dir, reference, monkeypatch):
    real = pc._gl()
    if real is None:
        pytest.skip("no GL entry points")

    class NoFormats:
        def __getattr__(self, name):
            return getattr(real, name)

        @staticmethod
        def get_integerv(pname, out):
            ctypes.cast(out, ctypes.POINTER(ctypes.c_int))[0] = 0 if pname == pc.GL_NUM_PROGRAM_BINARY_FORMATS else 1

    monkeypatch.setattr(pc, "_gl", lambda: NoFormats())
    _same(_render(graph), reference)
    assert pc.STATS.last == "off"
    assert not cache_dir.exists() or list(cache_dir.iterdir()) == []


def test_uniforms_of_a_loaded_program_take_new_values(graph, cache_dir, reference, binaries):
    _render(graph)
    other_cold = gl.render(graph, SIZE, SIZE, params={"k": (7.0,)})
    assert pc.STATS.last == "hit"
    with pytest.MonkeyPatch.context() as m:
        m.setenv(cache.ENV_OFF, "1")
        other_source = gl.render(graph, SIZE, SIZE, params={"k": (7.0,)})
    _same(other_cold, other_source)
    assert not np.array_equal(other_source["w"], reference["w"])
