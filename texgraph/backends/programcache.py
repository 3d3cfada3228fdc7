"""Linked GL programs kept between runs: ``glGetProgramBinary`` after a link, ``glProgramBinary``
instead of compiling and linking the next time the same shaders meet the same driver.

moderngl compiles programs only from source and exposes no program binaries, so the few calls
this needs go to GL directly (through EGL's ``eglGetProcAddress``, as :mod:`.gltextures` does),
on moderngl's current context, and a program loaded from a binary is a :class:`BinaryProgram`:
the small part of moderngl's ``Program`` and ``VertexArray`` that :mod:`.gl` uses (uniforms by
name, a draw of the full-screen triangle, release).

**Entries.**  One file per program in ``<cache>/programs/`` (the cache directory of
:mod:`texgraph.io.cache`: ``$TEXGRAPH_CACHE_DIR``, ``$XDG_CACHE_HOME/texgraph`` or
``~/.cache/texgraph``; ``TEXGRAPH_NO_CACHE=1`` turns it off), named by the SHA-256 of the key:
both shader sources and the driver's vendor, renderer and version strings.  A file holds a magic
line, the key's digest again, the binary format, the payload's length and SHA-256, then the
payload; one whose header, digest, length or checksum does not match, or whose binary the
driver refuses (``GL_LINK_STATUS`` false, as a driver update may cause), is ignored, the program is
compiled from source and the entry written again.  Files are written to a temporary name and
renamed over the entry, so a reader never sees half an entry; a directory that cannot be written
only means nothing is kept.  The directory keeps the :data:`MAX_ENTRIES` entries used last (a hit
touches its entry; a write removes the least recently used beyond that).  Nothing here raises
because of the cache.

**When it is used.**  Only where the driver offers a binary format (``GL_NUM_PROGRAM_BINARY_FORMATS``
> 0; Mesa's llvmpipe offers ``GL_PROGRAM_BINARY_FORMAT_MESA``), the context is GL 4.1 or newer
(for ``glProgramUniform``), and every active uniform is a scalar, vector or sampler, not an array
or a matrix; otherwise the program is compiled from source as before.
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import struct
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ..io import cache
from ..io.atomic import write_bytes

MAGIC = b"texgraph program binary 1\n"
_HEADER = struct.Struct("<32sIQ32s")  # key digest, binary format, payload length, payload sha256
SUBDIR = "programs"
MAX_ENTRIES = 256  # about 20-100 KB each on llvmpipe

GL_NUM_PROGRAM_BINARY_FORMATS = 0x87FE
GL_PROGRAM_BINARY_LENGTH = 0x8741
GL_LINK_STATUS = 0x8B82
GL_ACTIVE_UNIFORMS = 0x8B86
GL_TRIANGLES = 0x0004

_FLOAT, _VEC2, _VEC3, _VEC4 = 0x1406, 0x8B50, 0x8B51, 0x8B52
_INT, _IVEC2, _IVEC3, _IVEC4 = 0x1404, 0x8B53, 0x8B54, 0x8B55
_UINT, _UVEC2, _UVEC3, _UVEC4 = 0x1405, 0x8DC6, 0x8DC7, 0x8DC8
_BOOL, _BVEC2, _BVEC3, _BVEC4 = 0x8B56, 0x8B57, 0x8B58, 0x8B59
_SAMPLERS = {0x8B5D, 0x8B5E, 0x8B5F, 0x8B60, 0x8B62, 0x8DC1, 0x8DC4, 0x8DC5, 0x8DCA, 0x8DCB, 0x8DCC, 0x8DCF,
             0x8DD2, 0x8DD3, 0x8DD4, 0x8DD7, 0x900C, 0x900E, 0x900F, 0x9108, 0x910B}
# GL type -> (glProgramUniform suffix, components)
_UNIFORM_TYPES = {_FLOAT: ("f", 1), _VEC2: ("f", 2), _VEC3: ("f", 3), _VEC4: ("f", 4),
                  _INT: ("i", 1), _IVEC2: ("i", 2), _IVEC3: ("i", 3), _IVEC4: ("i", 4),
                  _UINT: ("ui", 1), _UVEC2: ("ui", 2), _UVEC3: ("ui", 3), _UVEC4: ("ui", 4),
                  _BOOL: ("i", 1), _BVEC2: ("i", 2), _BVEC3: ("i", 3), _BVEC4: ("i", 4),
                  **{s: ("i", 1) for s in _SAMPLERS}}


class _GL:
    """The GL entry points the cache calls, looked up on the current context."""

    def __init__(self) -> None:
        egl = ctypes.CDLL("libEGL.so.1")
        egl.eglGetProcAddress.restype = ctypes.c_void_p
        egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
        u, i, p = ctypes.c_uint, ctypes.c_int, ctypes.c_void_p
        ip, up = ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_uint)

        def fn(name: str, restype, *args):
            address = egl.eglGetProcAddress(name.encode())
            if not address:
                raise OSError(f"no {name}")
            return ctypes.CFUNCTYPE(restype, *args)(address)

        self.get_integerv = fn("glGetIntegerv", None, u, ip)
        self.create_program = fn("glCreateProgram", u)
        self.delete_program = fn("glDeleteProgram", None, u)
        self.get_programiv = fn("glGetProgramiv", None, u, u, ip)
        self.get_program_binary = fn("glGetProgramBinary", None, u, i, ip, up, p)
        self.program_binary = fn("glProgramBinary", None, u, u, p, i)
        self.get_active_uniform = fn("glGetActiveUniform", None, u, u, i, ip, ip, up, ctypes.c_char_p)
        self.get_uniform_location = fn("glGetUniformLocation", i, u, ctypes.c_char_p)
        self.use_program = fn("glUseProgram", None, u)
        self.gen_vertex_arrays = fn("glGenVertexArrays", None, i, up)
        self.bind_vertex_array = fn("glBindVertexArray", None, u)
        self.delete_vertex_arrays = fn("glDeleteVertexArrays", None, i, up)
        self.draw_arrays = fn("glDrawArrays", None, u, i, i)
        self.get_error = fn("glGetError", u)
        self.uniform = {}
        for suffix, ctype in (("f", ctypes.c_float), ("i", ctypes.c_int), ("ui", ctypes.c_uint)):
            for n in (1, 2, 3, 4):
                self.uniform[(suffix, n)] = fn(f"glProgramUniform{n}{suffix}", None, u, i, *([ctype] * n))


@lru_cache(maxsize=1)
def _gl() -> _GL | None:
    try:
        return _GL()
    except (OSError, AttributeError):
        return None


def _driver(ctx) -> str:
    info = ctx.info
    return "\n".join(str(info.get(k, "")) for k in ("GL_VENDOR", "GL_RENDERER", "GL_VERSION"))


def key(vertex: str, fragment: str, driver: str) -> bytes:
    """The entry's key: the SHA-256 of the shader sources and the driver's strings."""
    h = hashlib.sha256()
    for part in (driver, vertex, fragment):
        data = part.encode("utf-8")
        h.update(struct.pack("<Q", len(data)))
        h.update(data)
    return h.digest()


def entry_path(folder: Path, digest: bytes) -> Path:
    return folder / f"{digest.hex()}.bin"


def encode(digest: bytes, fmt: int, payload: bytes) -> bytes:
    """An entry's bytes."""
    return MAGIC + _HEADER.pack(digest, fmt, len(payload), hashlib.sha256(payload).digest()) + payload


def decode(data: bytes, digest: bytes) -> tuple[int, bytes] | None:
    """(binary format, payload) of an entry written for ``digest``, or None for anything else
    (another key, a truncated or corrupt file)."""
    if not data.startswith(MAGIC) or len(data) < len(MAGIC) + _HEADER.size:
        return None
    stored, fmt, length, checksum = _HEADER.unpack_from(data, len(MAGIC))
    payload = data[len(MAGIC) + _HEADER.size:]
    if stored != digest or length != len(payload) or hashlib.sha256(payload).digest() != checksum:
        return None
    return fmt, payload


def _write(path: Path, data: bytes) -> None:
    """Write an entry by texgraph's rules for outputs (atomic: a reader sees the old entry or the
    new one); never raises, since a cache that cannot be written only keeps nothing."""
    try:
        write_bytes(path, data)
    except OSError:
        pass


def _trim(folder: Path, keep: int) -> None:
    """Remove the least recently used entries beyond ``keep``; never raises.  Temporary files
    (dot-named) are the atomic writer's: it removes those of writers that died itself."""
    try:
        entries = []
        for p in folder.iterdir():
            if p.suffix == ".bin" and not p.name.startswith("."):
                entries.append((p.stat().st_mtime, p))
        entries.sort()
        for _, p in entries[:max(0, len(entries) - keep)]:
            p.unlink()
    except OSError:
        pass


def supported(ctx) -> bool:
    """Whether this context can keep program binaries (see the module's docstring)."""
    gl = _gl()
    if gl is None or ctx.version_code < 410:
        return False
    n = ctypes.c_int(0)
    gl.get_integerv(GL_NUM_PROGRAM_BINARY_FORMATS, ctypes.byref(n))
    return n.value > 0


@dataclass
class _Uniform:
    program: "BinaryProgram"
    location: int
    kind: tuple[str, int]

    @property
    def value(self):
        raise AttributeError("a cached program's uniforms are write-only")

    @value.setter
    def value(self, v) -> None:
        values = tuple(v) if isinstance(v, (tuple, list)) else (v,)
        suffix, n = self.kind
        if len(values) != n:
            raise ValueError(f"uniform takes {n} values, got {len(values)}")
        if suffix != "f":
            values = tuple(int(x) for x in values)
        _gl().uniform[self.kind](self.program.glo, self.location, *values)


class BinaryProgram:
    """A program loaded with ``glProgramBinary``: uniforms by name (``name in p``, ``p[name].value
    = ...``), and, as its own vertex array, ``render(mode, vertices)`` of attribute-less vertices."""

    def __init__(self, glo: int, uniforms: dict[str, tuple[int, tuple[str, int]]]):
        self.glo = glo
        self._uniforms = uniforms
        vao = ctypes.c_uint(0)
        _gl().gen_vertex_arrays(1, ctypes.byref(vao))
        self.vao = vao.value

    def __contains__(self, name: str) -> bool:
        return name in self._uniforms

    def __getitem__(self, name: str) -> _Uniform:
        location, kind = self._uniforms[name]
        return _Uniform(self, location, kind)

    def render(self, mode: int = GL_TRIANGLES, vertices: int = 3) -> None:
        gl = _gl()
        gl.use_program(self.glo)
        gl.bind_vertex_array(self.vao)
        gl.draw_arrays(mode, 0, vertices)
        gl.bind_vertex_array(0)

    def release(self) -> None:
        gl = _gl()
        if self.vao:
            vao = ctypes.c_uint(self.vao)
            gl.delete_vertex_arrays(1, ctypes.byref(vao))
            self.vao = 0
        if self.glo:
            gl.delete_program(self.glo)
            self.glo = 0


def _uniforms(glo: int) -> dict[str, tuple[int, tuple[str, int]]] | None:
    """Name -> (location, kind) of the program's active uniforms, or None if one is of a kind a
    :class:`BinaryProgram` does not set (an array, a matrix)."""
    gl = _gl()
    count = ctypes.c_int(0)
    gl.get_programiv(glo, GL_ACTIVE_UNIFORMS, ctypes.byref(count))
    found = {}
    buf = ctypes.create_string_buffer(512)
    for i in range(count.value):
        length, size, gltype = ctypes.c_int(0), ctypes.c_int(0), ctypes.c_uint(0)
        gl.get_active_uniform(glo, i, len(buf), ctypes.byref(length), ctypes.byref(size), ctypes.byref(gltype), buf)
        name = buf.value.decode("utf-8", "replace")
        if size.value != 1 or gltype.value not in _UNIFORM_TYPES or name.endswith("]"):
            return None
        found[name] = (gl.get_uniform_location(glo, name.encode()), _UNIFORM_TYPES[gltype.value])
    return found


def _load(fmt: int, payload: bytes) -> BinaryProgram | None:
    gl = _gl()
    glo = gl.create_program()
    if not glo:
        return None
    buf = ctypes.create_string_buffer(payload, len(payload))
    gl.program_binary(glo, fmt, buf, len(payload))
    status = ctypes.c_int(0)
    gl.get_programiv(glo, GL_LINK_STATUS, ctypes.byref(status))
    uniforms = _uniforms(glo) if status.value else None
    while gl.get_error():  # a refused binary may leave GL_INVALID_ENUM behind; moderngl checks errors
        pass
    if uniforms is None:
        gl.delete_program(glo)
        return None
    return BinaryProgram(glo, uniforms)


def _binary(glo: int) -> tuple[int, bytes] | None:
    gl = _gl()
    length = ctypes.c_int(0)
    gl.get_programiv(glo, GL_PROGRAM_BINARY_LENGTH, ctypes.byref(length))
    if length.value <= 0:
        return None
    buf = ctypes.create_string_buffer(length.value)
    written, fmt = ctypes.c_int(0), ctypes.c_uint(0)
    gl.get_program_binary(glo, length.value, ctypes.byref(written), ctypes.byref(fmt), buf)
    while gl.get_error():
        pass
    if written.value <= 0:
        return None
    return fmt.value, buf.raw[:written.value]


@dataclass
class Stats:
    """What :func:`program` did, for tests and benchmarks: 'hit', 'miss' (compiled, entry
    written), 'rejected' (an entry was there but unusable; compiled, entry rewritten), 'off'."""

    last: str = ""


STATS = Stats()


def program(ctx, vertex: str, fragment: str):
    """A linked program of the two shaders: from the cache when it holds a usable binary for this
    driver, else compiled by moderngl (``ctx.program``) and its binary kept.  Returns a moderngl
    ``Program`` or a :class:`BinaryProgram`; compile errors are moderngl's, as without a cache."""
    folder = cache.ensure(SUBDIR)
    if folder is None or not supported(ctx):
        STATS.last = "off"
        return ctx.program(vertex_shader=vertex, fragment_shader=fragment)
    digest = key(vertex, fragment, _driver(ctx))
    path = entry_path(folder, digest)
    outcome = "miss"
    try:
        data = path.read_bytes()
    except OSError:
        data = None
    if data is not None:
        entry = decode(data, digest)
        loaded = _load(*entry) if entry is not None else None
        if loaded is not None:
            STATS.last = "hit"
            try:
                os.utime(path)  # recently used: kept when the directory is trimmed
            except OSError:
                pass
            return loaded
        outcome = "rejected"
    compiled = ctx.program(vertex_shader=vertex, fragment_shader=fragment)
    STATS.last = outcome
    got = _binary(compiled.glo)
    if got is not None and _uniforms(compiled.glo) is not None:
        _write(path, encode(digest, got[0], got[1]))
        _trim(folder, MAX_ENTRIES)
    return compiled
