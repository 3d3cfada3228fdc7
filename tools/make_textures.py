#!/usr/bin/env python3
"""Make the small textures of examples/textures/ (the examples and the texture tests read them).

    python tools/make_textures.py [OUTDIR]      (default: examples/textures)

Every texture is computed here from integer hashes and closed formulas, so the same command gives
the same pixels everywhere; nothing is downloaded.  The files, and what each is for:

brick_albedo.png     64x64 RGB 8-bit, sRGB: a running-bond brick wall (16x8 bricks, 1-texel mortar)
brick_albedo.jpg     32x32 RGB JPEG of the same wall at half size (the JPEG reader)
detail.png           32x32 grey 8-bit, sRGB: tileable value noise around 0.5, for detail textures
checker.png          64x64 grey 8-bit: 8x8-texel squares of 0.1 and 0.9 (the minification case)
npot_37x23.png       37x23 RGBA 8-bit: colour ramps with an alpha ramp (NPOT pyramids)
one_texel.png        1x1 RGB 8-bit
column_1x16.png      1 wide, 16 high, grey 8-bit ramp (a 1xN texture)
ramp_16x1.png        16x1 RGB 8-bit ramp (a 1D texture)
height_16bit.tif     32x32 grey 16-bit TIFF: a smooth bump (a data map)
normal.png           32x32 RGB 8-bit: the bump's tangent-space normals (a data map)
nan_inf.exr          16x16 RGB half EXR, scene-linear, with one NaN and one +Inf texel
sky.hdr              32x16 Radiance HDR: a sky gradient with a sun of radiance 50
slices3.exr          8x8 RGB float EXR with 3 subimages: the slices of a 3D texture (or the
                     layers of a 2D array), each a different pattern
atlas_tiles.tif      16x16 RGB 8-bit TIFF with 4 pages, sRGB: the layers of a 2D array of floor
                     tiles (0 paving stones, 1 wooden planks, 2 grass, 3 glazed ceramic)
atlas_ids.png        8x8 grey 8-bit data map: per texel, the code of the layer that covers that
                     cell of the floor (a path, a deck and a ceramic corner in grass)
room_{face}.png      six 64x64 RGB 8-bit faces of a cube map, face = px nx py ny pz nz (GL's order
                     +X -X +Y -Y +Z -Z), top row first (GL's t = 0): four walls of distinct
                     colours, a light ceiling (+Y) and a dark floor (-Y), each with an 8-texel grid
                     of 1-texel lines so that seams show, and a white dot near s = t = 0
sky_latlong.exr      256x128 RGB half EXR, scene-linear: a lat-long sky (as `latlong` maps it)
                     with a horizon-to-zenith gradient, a dark ground and a sun of radiance 1000
                     at azimuth 40 degrees (towards +x from -z), elevation 30 degrees
paint.<UDIM>.png     three 16x16 RGB 8-bit tiles of a UDIM set, sRGB: 1001 (uv [0,1]x[0,1]), 1002
                     ([1,2]x[0,1]) and 1011 ([0,1]x[1,2]); 1012 is left out (it reads transparent
                     black). Each has its own colour, a 1-texel light frame at its edges (where a
                     neighbouring tile would bleed in, if tiles were filtered together) and a dark
                     diagonal from its lower-left corner, so that orientation shows
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from texgraph.backends import interp
from texgraph.io import images
from texgraph.pipeline import compile_file

ROOT = Path(__file__).resolve().parents[1]


def hash2(x: np.ndarray, y: np.ndarray, seed: int = 0) -> np.ndarray:
    """A uint32 hash of integer lattice points (lowbias32 of a combined key), as floats in [0, 1)."""
    h = (x.astype(np.uint32) * np.uint32(0x8DA6B343)) ^ (y.astype(np.uint32) * np.uint32(0xD8163841))
    h ^= np.uint32(seed * 0x9E3779B9 & 0xFFFFFFFF)
    h ^= h >> np.uint32(16)
    h *= np.uint32(0x7FEB352D)
    h ^= h >> np.uint32(15)
    h *= np.uint32(0x846CA68B)
    h ^= h >> np.uint32(16)
    return (h >> np.uint32(8)).astype(np.float64) / float(1 << 24)


def grid(w: int, h: int) -> tuple[np.ndarray, np.ndarray]:
    """Texel column and row indices, row 0 at the top (the file's first row)."""
    return np.meshgrid(np.arange(w), np.arange(h))


def write(path: Path, pixels, pixel_type: str, colorspace: str | None = None) -> None:
    """Write ``pixels`` ((h, w, c) floats, top row first; or a list of them: one subimage each)."""
    images = pixels if isinstance(pixels, list) else [pixels]
    specs = []
    for px in images:
        h, w, c = px.shape
        spec = oiio.ImageSpec(w, h, c, pixel_type)
        spec.channelnames = tuple("Y" if c == 1 else "RGBA"[k] for k in range(c))
        if c in (2, 4):
            spec.alpha_channel = c - 1
        if colorspace:
            spec.attribute("oiio:ColorSpace", colorspace)
        spec.attribute("DateTime", "")  # no timestamp: the same pixels give the same bytes
        spec.attribute("oiio:UnassociatedAlpha", 1)
        if path.suffix == ".jpg":
            spec.attribute("Compression", "jpeg:95")
        specs.append(spec)
    out = oiio.ImageOutput.create(str(path))
    if out is None or not out.open(str(path), specs):
        raise OSError(f"cannot write {path}: {oiio.geterror()}")
    for k, px in enumerate(images):
        if k and not out.open(str(path), specs[k], "AppendSubimage"):
            raise OSError(f"cannot append to {path}: {out.geterror()}")
        if not out.write_image(np.ascontiguousarray(px, dtype=np.float32)):
            raise OSError(f"cannot write {path}: {out.geterror()}")
    out.close()


def bricks(w: int = 64, h: int = 64) -> np.ndarray:
    x, y = grid(w, h)
    row = y // 8
    shifted = x + 8 * (row % 2)
    col = shifted // 16
    mortar = (y % 8 == 7) | (shifted % 16 == 15)
    tone = hash2(col % (w // 16), row, seed=1)[..., None]
    grain = hash2(x, y, seed=2)[..., None]
    brick = np.array([0.58, 0.27, 0.19]) * (0.8 + 0.35 * tone) + 0.05 * (grain - 0.5)
    mortar_rgb = np.array([0.74, 0.72, 0.68]) + 0.04 * (grain - 0.5)
    return np.clip(np.where(mortar[..., None], mortar_rgb, brick), 0.0, 1.0)


def value_noise(w: int, h: int, cells: int) -> np.ndarray:
    """Tileable smooth value noise on a ``cells`` x ``cells`` lattice, in [0, 1)."""
    x, y = grid(w, h)
    fx, fy = (x + 0.5) * cells / w, (y + 0.5) * cells / h
    ix, iy = np.floor(fx).astype(int), np.floor(fy).astype(int)
    sx, sy = fx - ix, fy - iy
    sx, sy = sx * sx * (3 - 2 * sx), sy * sy * (3 - 2 * sy)

    def lattice(i, j):
        return hash2(i % cells, j % cells, seed=3)

    top = lattice(ix, iy) * (1 - sx) + lattice(ix + 1, iy) * sx
    bottom = lattice(ix, iy + 1) * (1 - sx) + lattice(ix + 1, iy + 1) * sx
    return top * (1 - sy) + bottom * sy


def bump(n: int = 32) -> np.ndarray:
    x, y = grid(n, n)
    r2 = ((x + 0.5) / n - 0.5) ** 2 + ((y + 0.5) / n - 0.5) ** 2
    return np.exp(-r2 / 0.03)


def normals(height: np.ndarray, strength: float = 4.0) -> np.ndarray:
    gy, gx = np.gradient(height)
    n = np.stack([-gx * strength, gy * strength, np.ones_like(height)], axis=-1)  # rows run down
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    return 0.5 + 0.5 * n


def atlas_tiles(n: int = 16) -> list[np.ndarray]:
    """The four layers of the atlas example, each tileable across its edges."""
    x, y = grid(n, n)
    grain = hash2(x, y, seed=4)[..., None]
    # 0: paving stones, 2x2 per tile, each its own grey, with dark joints.
    stone = np.array([0.52, 0.50, 0.47]) * (0.8 + 0.4 * hash2(x // 8, y // 8, seed=5)[..., None])
    joint = ((x % 8 == 7) | (y % 8 == 7))[..., None]
    stones = np.where(joint, np.array([0.22, 0.21, 0.20]), stone + 0.06 * (grain - 0.5))
    # 1: planks four texels wide, each its own tone, with grain along them.
    tone = hash2(x // 4, 0 * y, seed=6)[..., None]
    planks = np.array([0.45, 0.28, 0.14]) * (0.8 + 0.35 * tone) * (0.9 + 0.2 * np.sin(y[..., None] * np.pi / 4 + 3 * tone))
    planks = np.where((x % 4 == 3)[..., None], np.array([0.16, 0.10, 0.05]), planks)
    # 2: grass: green value noise.
    grass = np.array([0.20, 0.42, 0.12]) * (0.7 + 0.6 * value_noise(n, n, 4)[..., None]) + 0.04 * (grain - 0.5)
    # 3: glazed ceramic: a blue square in a white frame.
    frame = ((x % 16 < 2) | (y % 16 < 2))[..., None]
    ceramic = np.where(frame, np.array([0.92, 0.92, 0.88]), np.array([0.10, 0.25, 0.62]) + 0.03 * grain)
    return [np.clip(layer, 0.0, 1.0) for layer in (stones, planks, grass, ceramic)]


def atlas_ids(n: int = 8) -> np.ndarray:
    """The layer codes of the atlas example's floor, row 0 at the top."""
    x, y = grid(n, n)
    ids = np.full((n, n), 2)                    # grass
    ids[(y == 4) | (x == 2)] = 0                # a paved path
    ids[(x >= 5) & (y <= 2)] = 1                # a wooden deck, top right
    ids[(x <= 1) & (y >= 6)] = 3                # a ceramic corner, bottom left
    return ids


def room_faces(n: int = 64) -> list[np.ndarray]:
    """The room's six faces, each top row first (a cube face's file stores GL's t = 0 first)."""
    x, y = grid(n, n)
    # +X brick red, -X blue, +Y ceiling, -Y floor, +Z green, -Z ochre
    tones = [(0.75, 0.35, 0.30), (0.30, 0.55, 0.75), (0.90, 0.88, 0.82), (0.25, 0.22, 0.20),
             (0.40, 0.65, 0.35), (0.80, 0.70, 0.35)]
    lines = ((x % 8 == 0) | (y % 8 == 0))[..., None]
    dot = ((x >= 2) & (x < 6) & (y >= 2) & (y < 6))[..., None]
    faces = []
    for k, tone in enumerate(tones):
        grain = 0.04 * (hash2(x, y, seed=10 + k) - 0.5)
        base = np.array(tone) * (1.0 + grain[..., None])
        ink = np.full(3, 0.7 if k == 3 else 0.08)  # light lines on the dark floor
        faces.append(np.clip(np.where(dot, 1.0, np.where(lines, ink, base)), 0.0, 1.0))
    return faces


def latlong_sky(w: int = 256, h: int = 128) -> np.ndarray:
    """A lat-long sky, top row first: row 0 is the zenith; column c is the azimuth
    φ = 2π(c + ½)/w − π, the direction (sin φ cos e, sin e, −cos φ cos e), as ``latlong`` maps it."""
    x, y = grid(w, h)
    elevation = np.pi / 2 - (y + 0.5) / h * np.pi
    azimuth = (x + 0.5) / w * 2 * np.pi - np.pi
    up = np.clip(np.sin(elevation), 0.0, 1.0)[..., None]
    sky = np.array([0.85, 0.9, 1.0]) * (1 - up) + np.array([0.25, 0.45, 0.9]) * up
    px = np.where((elevation > 0)[..., None], sky, np.array([0.18, 0.16, 0.14]))
    e, a = np.radians(30.0), np.radians(40.0)
    sun = np.array([np.sin(a) * np.cos(e), np.sin(e), -np.cos(a) * np.cos(e)])
    ce = np.cos(elevation)
    d = np.stack([np.sin(azimuth) * ce, np.sin(elevation), -np.cos(azimuth) * ce], -1)
    angle = np.arccos(np.clip(d @ sun, -1.0, 1.0))
    glow = 1000.0 * np.exp(-(angle / 0.02) ** 2) + 2.0 * np.exp(-(angle / 0.25) ** 2)
    return px + glow[..., None]


def globe(w: int = 256, h: int = 128) -> np.ndarray:
    """An equirectangular planet for spherical mapping: land and sea from tileable value noise,
    ice caps by latitude, and a graticule every 30°, so that seams and poles show."""
    x, y = grid(w, h)
    land = 0.55 * value_noise(w, h, 8) + 0.3 * value_noise(w, h, 16) + 0.15 * value_noise(w, h, 32)
    lat = 90 - (y + 0.5) * 180 / h
    lon = (x + 0.5) * 360 / w
    sea = np.array([0.05, 0.16, 0.38])
    ground = np.array([0.20, 0.38, 0.12]) + 0.25 * (land[..., None] - 0.5) * np.array([1.0, 0.6, 0.3])
    rgb = np.where((land > 0.52)[..., None], ground, sea)
    rgb = np.where((np.abs(lat) > 72)[..., None], np.array([0.92, 0.94, 0.96]), rgb)
    lines = (np.abs((lat + 0.5) % 30 - 0.5) < 0.71) | (np.abs((lon + 0.7) % 30 - 0.7) < 0.71)
    return np.clip(np.where(lines[..., None], np.array([0.85, 0.8, 0.6]), rgb), 0.0, 1.0)


def udim_tiles(n: int = 16) -> dict[int, np.ndarray]:
    """The UDIM example's tiles by number, each top row first."""
    x, y = grid(n, n)
    frame = ((x == 0) | (y == 0) | (x == n - 1) | (y == n - 1))[..., None]
    diagonal = (x == n - 1 - y)[..., None]  # lower-left to upper-right (row 0 is the top)
    grain = 0.08 * (hash2(x, y, seed=9)[..., None] - 0.5)
    out = {}
    for tile, colour in ((1001, (0.70, 0.22, 0.12)), (1002, (0.15, 0.45, 0.20)), (1011, (0.18, 0.28, 0.65))):
        body = np.asarray(colour) + grain
        out[tile] = np.clip(np.where(frame, 0.92, np.where(diagonal, 0.05, body)), 0.0, 1.0)
    return out


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else ROOT / "examples" / "textures"
    out.mkdir(parents=True, exist_ok=True)
    wall = bricks()
    write(out / "brick_albedo.png", wall, "uint8")
    write(out / "brick_albedo.jpg", wall.reshape(32, 2, 32, 2, 3).mean(axis=(1, 3)), "uint8")
    write(out / "detail.png", (0.5 + 0.3 * (value_noise(32, 32, 8) - 0.5))[..., None], "uint8")
    x, y = grid(64, 64)
    write(out / "checker.png", np.where((x // 8 + y // 8) % 2 == 0, 0.9, 0.1)[..., None], "uint8")
    x, y = grid(37, 23)
    npot = [(x + 0.5) / 37, (y + 0.5) / 23, 0.5 + 0.5 * np.sin(x * 0.7 + y * 0.3), 1.0 - (x + y) / (36 + 22)]
    write(out / "npot_37x23.png", np.stack(npot, axis=-1), "uint8")
    write(out / "one_texel.png", np.array([[[0.8, 0.4, 0.2]]]), "uint8")
    write(out / "column_1x16.png", ((np.arange(16) + 0.5) / 16).reshape(16, 1, 1), "uint8")
    t = (np.arange(16) + 0.5) / 16
    write(out / "ramp_16x1.png", np.stack([t, 1 - t, 0.5 + 0.5 * np.cos(6.0 * t)], axis=-1)[None], "uint8")
    height = bump()
    write(out / "height_16bit.tif", height[..., None], "uint16")
    write(out / "normal.png", normals(height), "uint8")
    x, y = grid(16, 16)
    hdr = np.stack([(x + 1) / 8.0, (y + 1) / 8.0, np.full(x.shape, 0.25)], axis=-1)
    hdr[5, 3] = np.nan
    hdr[2, 10, 1] = np.inf
    write(out / "nan_inf.exr", hdr, "half", "lin_rec709_scene")
    x, y = grid(32, 16)
    sky = np.stack([0.3 + 0.4 * y / 15, 0.5 + 0.4 * y / 15, np.full(x.shape, 1.0)], axis=-1)
    sky[((x - 24) ** 2 + (y - 4) ** 2) <= 4] = 50.0
    write(out / "sky.hdr", sky, "float")
    x, y = grid(8, 8)
    slices = [np.stack([(x + 0.5) / 8, (y + 0.5) / 8, np.full(x.shape, 0.0)], axis=-1),
              np.stack([np.full(x.shape, 0.5), ((x + y) % 2).astype(float), (y + 0.5) / 8], axis=-1),
              np.stack([1 - (x + 0.5) / 8, np.full(x.shape, 0.25), np.full(x.shape, 1.0)], axis=-1)]
    write(out / "slices3.exr", slices, "float", "lin_rec709_scene")
    write(out / "atlas_tiles.tif", atlas_tiles(), "uint8")
    write(out / "atlas_ids.png", (atlas_ids() / 255.0)[..., None], "uint8")
    for face, px in zip(("px", "nx", "py", "ny", "pz", "nz"), room_faces()):
        write(out / f"room_{face}.png", px, "uint8")
    write(out / "sky_latlong.exr", latlong_sky(), "half", "lin_rec709_scene")
    write(out / "globe.png", globe(), "uint8")
    for tile, px in udim_tiles().items():
        write(out / f"paint.{tile}.png", px, "uint8")
    # A height map baked by texgraph itself, from the graph that says how (its first lines).
    baked = compile_file(ROOT / "examples" / "lib" / "brick_height.tg").graph
    images.write_image(out / "brick_height.png", interp.evaluate(baked, 128, 128)["height"],
                       baked.output_type("height"), bits=16)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
