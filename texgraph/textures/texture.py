"""Textures: an image of a kind (1D, 2D, 3D or a 2D array) with its mip pyramid, loaded once.

Kinds and how their texels are laid out (``levels[l]`` is ``(slices, height, width, channels)``):

``1d``
    an image one texel high; sampled as a 2D texture of height 1 at v = ½ (see
    :mod:`~texgraph.textures.sampling`); its pyramid halves the width.
``2d``
    the first subimage; its pyramid halves width and height.
``3d``
    every subimage is a z-slice (slice ``k`` has its centre at w = (k + ½)/depth); the pyramid
    halves width, height and depth (a 2×2×2 box), as GL's 3D mip chains do.
``2darray``
    every subimage is a layer, chosen by an integer index; each layer has its own 2D pyramid
    (layers are never filtered together).
``cube``
    six square faces of one size, in GL's order +X, −X, +Y, −Y, +Z, −Z (slice ``f`` is face
    ``f`` of ``cube_face``); each face has its own 2D pyramid, as an array's layers do.  Unlike
    every other kind, row ``j`` of a face is GL's ``t = (j + ½)/n`` with row 0 the **top** row of
    the face's file, as GL takes cube faces; :mod:`~texgraph.textures.cube` samples it.  A path
    with ``{face}`` names six files (``{face}`` replaced by px, nx, py, ny, pz, nz); a path without
    it is one file of six subimages in that order.
``udim``
    a UDIM set (:mod:`~texgraph.textures.udim`): a ``2d`` texture declared with ``<UDIM>`` in its
    file name loads every tile file that exists as one layer, in tile order (``tiles[k]`` is layer
    ``k``'s tile number), all of one size and channel count; each layer has its own 2D pyramid, as
    an array's layers do.  It is sampled by uv, the tile ``floor(uv)`` at ``fract(uv)``.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..io import color
from . import pyramid, udim
from .errors import TextureError
from .images import MAX_TEXELS, read_image

KINDS = ("1d", "2d", "3d", "2darray", "cube", "udim")
FACES = ("px", "nx", "py", "ny", "pz", "nz")  # GL's face order, as {face} spells them
# Array axes of (slices, height, width, channels) that each kind's pyramid filters.
_FILTERED_AXES = {"1d": (2,), "2d": (1, 2), "3d": (0, 1, 2), "2darray": (1, 2), "cube": (1, 2), "udim": (1, 2)}
LAYERED = ("2darray", "udim")  # kinds whose slices are layers, each sampled on its own


@dataclass(frozen=True, eq=False)
class Texture:
    """Working-space texels of one kind and their mip chain (``levels[0]`` is the image).

    The chain is built on first use of a level above 0 (``levels``, ``level(l)`` with l > 0), once:
    a texture that nothing samples with mip-mapping never gets one (``pyramid_built`` says)."""

    kind: str
    base: np.ndarray  # level 0, (slices, height, width, channels), read-only float32
    colorspace: str = color.WORKING_SPACE
    path: str | None = None
    nonfinite: int = 0  # NaN/Inf channel values the loader replaced
    tiles: tuple[int, ...] = ()  # a UDIM set's tile number of each layer, ascending
    _sizes: tuple[tuple[int, ...], ...] = field(init=False, repr=False)
    _chain: list = field(init=False, repr=False, default_factory=list)  # [the levels], once built

    def __post_init__(self) -> None:
        shape = list(self.base.shape)
        sizes = [self._spatial(tuple(shape))]
        axes = _FILTERED_AXES[self.kind]
        for _ in range(1, pyramid.level_count(tuple(shape[a] for a in axes))):
            for a in axes:
                shape[a] = max(1, shape[a] // 2)
            sizes.append(self._spatial(tuple(shape)))
        object.__setattr__(self, "_sizes", tuple(sizes))

    @staticmethod
    def with_levels(kind: str, levels: tuple[np.ndarray, ...], colorspace: str = color.WORKING_SPACE) -> "Texture":
        """A texture whose chain is given (each level ``(slices, height, width, channels)``), not
        built: for a test that needs levels of its own making."""
        tex = Texture(kind, levels[0], colorspace)
        if len(levels) != tex.level_count:
            raise ValueError(f"a {kind} texture of {tex.size(0)} has {tex.level_count} levels, not {len(levels)}")
        tex._chain.append(tuple(levels))
        return tex

    @property
    def levels(self) -> tuple[np.ndarray, ...]:
        """Every level of the chain, built now if it was not yet."""
        if not self._chain:
            self._chain.append(pyramid.build(self.base, _FILTERED_AXES[self.kind]))
        return self._chain[0]

    def level(self, index: int) -> np.ndarray:
        """Level ``index`` (level 0 without building the chain)."""
        return self.base if index == 0 else self.levels[index]

    @property
    def pyramid_built(self) -> bool:
        return bool(self._chain)

    def _spatial(self, shape: tuple[int, ...]) -> tuple[int, ...]:
        s, h, w, _ = shape
        return {"1d": (w,), "2d": (w, h), "3d": (w, h, s), "2darray": (w, h), "cube": (w, h), "udim": (w, h)}[self.kind]

    @staticmethod
    def from_array(texels: np.ndarray, kind: str = "2d", colorspace: str = color.WORKING_SPACE,
                   path: str | None = None, nonfinite: int = 0, tiles: tuple[int, ...] = ()) -> "Texture":
        """A texture of working-space ``texels``: ``(height, width, channels)`` for 1D and 2D,
        ``(slices, height, width, channels)`` for 3D, arrays, cube maps (six faces) and UDIM sets
        (one layer per tile of ``tiles``, ascending tile numbers); row 0 is the bottom row (for a
        cube face: GL's t = 0, the top row of its file)."""
        if kind not in KINDS:
            raise ValueError(f"unknown texture kind {kind!r}; expected one of {', '.join(KINDS)}")
        a = np.asarray(texels, dtype=np.float32)
        if a.ndim == 3 and kind in ("1d", "2d"):
            a = a[None]
        if a.ndim != 4 or not 1 <= a.shape[3] <= 4 or min(a.shape) < 1:
            raise ValueError(f"texels of shape {a.shape} do not make a {kind} texture")
        if kind in ("1d", "2d") and a.shape[0] != 1:
            raise ValueError(f"a {kind} texture has one slice, not {a.shape[0]}")
        if kind == "1d" and a.shape[1] != 1:
            raise ValueError(f"a 1d texture is one texel high, not {a.shape[1]}")
        if kind == "cube" and (a.shape[0] != 6 or a.shape[1] != a.shape[2]):
            raise ValueError(f"a cube map has six square faces, not texels of shape {a.shape}")
        if kind == "udim":
            _check_tiles(tuple(tiles), a.shape[0])
        elif tiles:
            raise ValueError(f"only a UDIM set has tiles, not a {kind} texture")
        if not np.all(np.isfinite(a)):
            raise ValueError("texels must be finite (the loader replaces NaN and Inf)")
        base = np.ascontiguousarray(a, dtype=np.float32)
        base.flags.writeable = False
        return Texture(kind, base, colorspace, path, nonfinite, tuple(int(t) for t in tiles))

    @property
    def channels(self) -> int:
        return self.base.shape[3]

    @property
    def layers(self) -> int:
        """Layers of a 2D array or a UDIM set (1 for every other kind)."""
        return self.base.shape[0] if self.kind in LAYERED else 1

    @property
    def level_count(self) -> int:
        """Levels of the full chain (known without building it)."""
        return len(self._sizes)

    def size(self, level: int = 0) -> tuple[int, ...]:
        """Texels along each sampled axis at ``level``: (w,), (w, h) or (w, h, depth)."""
        return self._sizes[level]


def load(path: str | Path, kind: str = "2d", *, colorspace: str | None = None,
         data: bool = False) -> Texture:
    """The texture in ``path`` (read once and cached by path, modification time, kind and colour
    handling; the pyramid is built with it).  ``colorspace`` overrides the file's colour space,
    ``data`` marks a data map (raw, no conversion).  A cube map's path may name its six faces with
    ``{face}``, a 2d texture's the tiles of a UDIM set with ``<UDIM>`` (a texture of kind
    ``udim``; see the module docstring).  Raises :class:`~texgraph.textures.errors.TextureError`."""
    if kind not in KINDS:
        raise ValueError(f"unknown texture kind {kind!r}; expected one of {', '.join(KINDS)}")
    if udim.is_pattern(path):
        if kind not in ("2d", "udim"):
            raise TextureError(f"'{path}' names the tiles of a UDIM set, which is a 2d texture, not {kind}",
                               hint=f"declare it as a 2d texture, or drop {udim.TOKEN} from the path")
        kind = "udim"
    stamps = tuple(_stamp(f) for f in files(path, kind))
    return _load(os.path.abspath(path), str(path), stamps, kind, colorspace, data, color.config_name(),
                 color.WORKING_SPACE)


def files(path: str | Path, kind: str) -> list[str]:
    """The files a texture of ``kind`` declared with ``path`` reads: a cube map's six faces when
    the path holds ``{face}``, a UDIM set's tiles that exist when it holds ``<UDIM>``, else the
    path itself."""
    shown = str(path)
    if kind == "cube" and "{face}" in shown:
        return [shown.replace("{face}", f) for f in FACES]
    if kind in ("2d", "udim") and udim.is_pattern(shown):
        return [str(p) for p in udim.expand(shown).values()]
    return [shown]


def _stamp(path: str) -> tuple[int, int]:
    try:
        st = os.stat(path)
        return st.st_mtime_ns, st.st_size
    except OSError:
        return 0, 0  # missing: _load raises the diagnostic (and errors are never cached)


@lru_cache(maxsize=64)
def _load(resolved: str, shown: str, stamps: tuple[tuple[int, int], ...], kind: str,
          colorspace: str | None, data: bool, config: str, working: str) -> Texture:
    # Read through the path as given, so that messages show it; ``resolved`` only keys the cache.
    if kind == "cube":
        return _load_cube(shown, colorspace, data)
    if kind == "udim":
        return _load_udim(shown, colorspace, data)
    image = read_image(shown, all_subimages=kind in ("3d", "2darray"), colorspace=colorspace,
                       data=data)
    px = image.texels
    if kind == "1d" and px.shape[1] != 1:
        raise TextureError(f"a 1D texture is one texel high; '{shown}' is {px.shape[2]}x{px.shape[1]}",
                           hint="declare it as a 2D texture")
    return Texture.from_array(px if kind in ("3d", "2darray") else px[0], kind, image.colorspace,
                              shown, image.nonfinite)


_FACE_HINT = "a cube map's path names six files through {face} (px, nx, py, ny, pz, nz) or one file of six subimages"


def _load_cube(shown: str, colorspace: str | None, data: bool) -> Texture:
    """Six faces, each read (and colour-converted) on its own, checked square and equal, with
    rows turned back to the file's order: a cube face's first row is GL's t = 0."""
    paths = files(shown, "cube")
    if len(paths) == 1:
        image = read_image(shown, all_subimages=True, colorspace=colorspace, data=data)
        if image.texels.shape[0] != 6:
            raise TextureError(f"cube map '{shown}' has {image.texels.shape[0]} subimage"
                               f"{'s' if image.texels.shape[0] != 1 else ''}; a cube map has six",
                               hint=_FACE_HINT)
        faces, names, images = list(image.texels), [f"subimage {k} of '{shown}'" for k in range(6)], [image]
    else:
        images = [read_image(p, colorspace=colorspace, data=data) for p in paths]
        faces, names = [im.texels[0] for im in images], [f"'{p}'" for p in paths]
    for face, name in zip(faces, names):
        h, w, c = face.shape
        if w != h:
            raise TextureError(f"cube face {name} is {w}x{h}; cube faces are square", hint=_FACE_HINT)
        if face.shape != faces[0].shape:
            raise TextureError(f"cube face {name} is {w}x{h} with {c} channel{'s' if c != 1 else ''}, "
                               f"face {names[0]} is {faces[0].shape[1]}x{faces[0].shape[0]} with "
                               f"{faces[0].shape[2]}", hint="the six faces of a cube map match")
    texels = np.stack(faces)[:, ::-1]  # back to the file's row order: row 0 is t = 0
    return Texture.from_array(texels, "cube", images[0].colorspace, shown,
                              sum(im.nonfinite for im in images))


_UDIM_HINT = (f"a UDIM set's tiles are files named with their tile number (1001 to 1999) in place of "
              f"{udim.TOKEN}, all of one size and channel count")


def _load_udim(shown: str, colorspace: str | None, data: bool) -> Texture:
    """Every tile file of the UDIM pattern ``shown`` that exists, each read (and colour-converted)
    on its own, checked to be of one size and channel count, as the layers of one texture in tile
    order; the texel limit is checked from the first tile's size, before the others are read."""
    try:
        udim.check_pattern(shown)
    except ValueError as e:
        raise TextureError(str(e), hint=_UDIM_HINT) from None
    found = udim.expand(shown)
    if not found:
        raise TextureError(f"no file matches the UDIM pattern '{shown}'",
                           hint=f"the first tile would be '{udim.tile_path(shown, udim.FIRST)}'; {_UDIM_HINT}")
    images: list = []
    for path in found.values():
        image = read_image(str(path), colorspace=colorspace, data=data)
        _, h, w, c = image.texels.shape
        if not images and len(found) * w * h > MAX_TEXELS:
            raise TextureError(f"the UDIM set '{shown}' is {len(found)} tiles of {w}x{h}, {len(found) * w * h} "
                               f"texels; the limit is {MAX_TEXELS}", hint="use smaller tiles, or fewer")
        if images and image.texels.shape != images[0].texels.shape:
            _, h0, w0, c0 = images[0].texels.shape
            raise TextureError(f"UDIM tile '{path}' is {w}x{h} with {c} channel{'s' if c != 1 else ''}, tile "
                               f"'{images[0].path}' is {w0}x{h0} with {c0}", hint=_UDIM_HINT)
        images.append(image)
    return Texture.from_array(np.concatenate([im.texels for im in images]), "udim", images[0].colorspace, shown,
                              sum(im.nonfinite for im in images), tiles=tuple(found))


def _check_tiles(tiles: tuple[int, ...], layers: int) -> None:
    """A :class:`ValueError` unless ``tiles`` numbers each of ``layers`` layers of a UDIM set with a
    distinct tile, ascending."""
    if len(tiles) != layers or list(tiles) != sorted(set(tiles)) or \
            not all(udim.FIRST <= t <= udim.LAST for t in tiles):
        raise ValueError(f"a UDIM set of {layers} layers needs {layers} ascending tile numbers in "
                         f"{udim.FIRST}..{udim.LAST}, not {tiles}")


def cache_clear() -> None:
    """Forget every loaded texture (a changed file is reloaded anyway: its stamp changes)."""
    _load.cache_clear()
