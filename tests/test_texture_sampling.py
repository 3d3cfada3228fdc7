"""The numpy sampler and pyramid (texgraph/textures/sampling.py, pyramid.py) against values worked
by hand from the definitions in docs/textures.md, and the hard cases: no NaN, ever."""
from __future__ import annotations

import itertools

import numpy as np
import pytest

from texgraph.textures import FILTERS, MIPS, WRAPS, Sampler, Texture, sample
from texgraph.textures import pyramid
from texgraph.textures.sampling import anisotropic_taps, select_levels, wrap_index

F32 = np.float32


def ramp_texture(w: int, h: int) -> Texture:
    """Texel (i, j) holds (i, j, 10 i + j): values name their texel."""
    j, i = np.mgrid[0:h, 0:w]
    return Texture.from_array(np.stack([i, j, 10 * i + j], axis=-1).astype(F32))


def levels_texture(sizes: list[tuple[int, int]]) -> Texture:
    """A texture whose level d is the constant d (its pyramid written by hand, to see selection)."""
    return Texture.with_levels("2d", tuple(np.full((1, h, w, 1), float(d), F32) for d, (w, h) in enumerate(sizes)))


def centre(i: int, n: int) -> float:
    return (i + 0.5) / n


# ---- pyramid

def test_even_levels_are_the_2x2_box():
    rng = np.random.default_rng(0)
    base = rng.random((8, 8, 3)).astype(F32)
    tex = Texture.from_array(base)
    box = base.astype(np.float64).reshape(4, 2, 4, 2, 3).mean(axis=(1, 3))
    assert np.abs(tex.levels[1][0] - box).max() <= 2**-24
    assert [lv.shape[1:3] for lv in tex.levels] == [(8, 8), (4, 4), (2, 2), (1, 1)]


def test_odd_axes_take_three_area_weighted_taps():
    a = np.array([1.0, 2.0, 4.0, 8.0, 16.0])  # n = 5, m = 2: footprints of width 5/2
    assert np.allclose(pyramid.halve(a, 0), [(2 * 1 + 2 * 2 + 1 * 4) / 5, (1 * 4 + 2 * 8 + 2 * 16) / 5])
    b = np.array([3.0, 5.0, 7.0])  # n = 3, m = 1: the whole axis, equally
    assert np.allclose(pyramid.halve(b, 0), [5.0])


def test_npot_pyramids_have_gl_sizes_and_keep_the_mean():
    rng = np.random.default_rng(1)
    tex = Texture.from_array(rng.random((23, 37, 2)).astype(F32))
    sizes = [(37, 23), (18, 11), (9, 5), (4, 2), (2, 1), (1, 1)]
    assert [tex.size(d) for d in range(tex.level_count)] == sizes
    for w, h in sizes:  # GL's rule: max(1, n >> level)
        assert (w, h) in [(max(1, 37 >> d), max(1, 23 >> d)) for d in range(6)]
    mean = tex.levels[0].astype(np.float64).mean(axis=(0, 1, 2))
    for lv in tex.levels[1:]:
        assert np.abs(lv.astype(np.float64).mean(axis=(0, 1, 2)) - mean).max() < 1e-6


def test_3d_pyramids_halve_depth_and_arrays_keep_layers_apart():
    rng = np.random.default_rng(2)
    vol = rng.random((4, 4, 4, 1)).astype(F32)
    tex = Texture.from_array(vol, "3d")
    box = vol.astype(np.float64).reshape(2, 2, 2, 2, 2, 2, 1).mean(axis=(1, 3, 5))
    assert np.abs(tex.levels[1] - box).max() <= 2**-24
    layers = Texture.from_array(vol, "2darray")
    alone = Texture.from_array(vol[2])
    assert all(np.array_equal(a[2], b[0]) for a, b in zip(layers.levels, alone.levels))


def test_constant_textures_stay_constant():
    tex = Texture.from_array(np.full((5, 7, 4), 0.3, F32))
    assert all(np.all(lv == F32(0.3)) for lv in tex.levels)


# ---- wrap modes (GL 4.6 table 8.20)

def test_wrap_indices_by_hand():
    i = np.arange(-6, 9)  # n = 3
    assert list(wrap_index(i, 3, "repeat")) == [0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2, 0, 1, 2]
    assert list(wrap_index(i, 3, "mirror")) == [0, 1, 2, 2, 1, 0, 0, 1, 2, 2, 1, 0, 0, 1, 2]
    assert list(wrap_index(i, 3, "clamp")) == [0] * 6 + [0, 1, 2] + [2] * 6
    assert list(wrap_index(i, 3, "border")) == [-1] * 6 + [0, 1, 2] + [-1] * 6


@pytest.mark.parametrize("wrap, expected", [
    ("repeat", [1, 2, 3, 0, 1, 2, 3, 0, 1, 3]),
    ("mirror", [2, 1, 0, 0, 1, 2, 3, 3, 2, 3]),
    ("clamp", [0, 0, 0, 0, 1, 2, 3, 3, 3, 0]),
    ("border", [-1, -1, -1, 0, 1, 2, 3, -1, -1, -1]),
])
def test_nearest_wraps_negative_and_far_coordinates(wrap, expected):
    # u * 4 = -2.5 ... 5.5 and -4.5: texel indices -3 ... 5 and -5 before wrapping
    u = np.array([-0.625, -0.375, -0.125, 0.125, 0.375, 0.625, 0.875, 1.125, 1.375, -1.125])
    border = (-1.0, -1.0, -1.0, 1.0)
    got = sample(ramp_texture(4, 1), Sampler("nearest", "none", wrap, border=border), (u, 0.5))[:, 0]
    assert list(got) == expected


# ---- interpolation in one level

def test_texel_centres_reproduce_texels_for_every_interpolating_filter():
    tex = ramp_texture(5, 3)
    j, i = np.mgrid[0:3, 0:5]
    for filt, wrap in itertools.product(("nearest", "bilinear", "bicubic", "sharp"), WRAPS):
        got = sample(tex, Sampler(filt, "none", wrap), ((i + 0.5) / 5, (j + 0.5) / 3))
        assert np.array_equal(got, tex.levels[0][0]), (filt, wrap)


def test_bilinear_by_hand():
    t = np.array([[[0.0], [1.0]], [[2.0], [4.0]]], F32)  # rows bottom up: (0, 1) then (2, 4)
    tex = Texture.from_array(t)
    s = Sampler("bilinear", "none", "clamp")
    assert sample(tex, s, (0.5, 0.5))[0] == pytest.approx((0 + 1 + 2 + 4) / 4)  # scalars: shape (C,)
    # u = 0.375: x = 0.375 * 2 - 0.5 = 0.25 -> weights (0.75, 0.25); v at the bottom row's centre
    assert sample(tex, s, (0.375, 0.25))[0] == pytest.approx(0.25)
    assert sample(tex, s, (0.375, 0.5))[0] == pytest.approx(0.5 * 0.25 + 0.5 * (0.75 * 2 + 0.25 * 4))


def test_sharp_uses_the_cosine_weight():
    tex = Texture.from_array(np.array([[[0.0], [1.0]]], F32))
    s = 0.25
    got = sample(tex, Sampler("sharp", "none", "clamp"), ((0.5 + s) / 2, 0.5), precision="f64")[0]
    assert got == pytest.approx((1 - np.cos(np.pi * s)) / 2, abs=1e-15)


def test_bicubic_is_catmull_rom():
    values = np.array([0.0, 0.0, 1.0, 0.0, 0.0, 0.0], F32).reshape(1, 6, 1)
    tex = Texture.from_array(values)
    # halfway between texels 1 and 2: weights (-1/16, 9/16, 9/16, -1/16) on texels 0..3
    got = sample(tex, Sampler("bicubic", "none", "clamp"), (2.0 / 6, 0.5), precision="f64")[0]
    assert got == pytest.approx(9 / 16)
    got = sample(tex, Sampler("bicubic", "none", "clamp"), (3.0 / 6, 0.5), precision="f64")[0]
    assert got == pytest.approx(9 / 16)
    got = sample(tex, Sampler("bicubic", "none", "clamp"), (4.0 / 6, 0.5), precision="f64")[0]
    assert got == pytest.approx(-1 / 16)  # Catmull-Rom overshoots: its lobes are negative
    ramp = Texture.from_array(np.arange(8, dtype=F32).reshape(1, 8, 1))
    u = np.linspace(2.5, 5.5, 13) / 8  # interior: Catmull-Rom reproduces linear functions
    assert np.allclose(sample(ramp, Sampler("bicubic", "none"), (u, 0.5), precision="f64")[:, 0], u * 8 - 0.5)


def test_smooth_is_the_normalised_radial_kernel():
    delta = np.zeros((6, 6, 1), F32)
    delta[2, 3] = 1.0
    tex = Texture.from_array(delta)
    # at a texel centre the 4x4 weights are 1 (r=0), 0.5625 four times (r=1), 0.25 four times
    # (r^2=2) and 0 at r >= 2: their sum is 4.25
    s = Sampler("smooth", "none", "clamp")
    at_centre = sample(tex, s, (centre(3, 6), centre(2, 6)), precision="f64")[0]
    beside = sample(tex, s, (centre(4, 6), centre(2, 6)), precision="f64")[0]
    assert at_centre == pytest.approx(1 / 4.25) and beside == pytest.approx(0.5625 / 4.25)


def test_every_filter_is_continuous_but_nearest():
    rng = np.random.default_rng(3)
    tex = Texture.from_array(rng.random((8, 8, 1)).astype(F32))
    u = np.linspace(-0.3, 1.3, 4001)
    for filt in ("bilinear", "bicubic", "sharp", "smooth"):
        got = sample(tex, Sampler(filt, "none", "repeat"), (u, 0.37), precision="f64")[:, 0]
        # step 0.0004 of the texture is 0.0032 texels; with texels in [0, 1] and slopes of at most
        # 1.25 (Catmull-Rom), 1.571 (sharp's cosine) per texel, no step may jump by more than 0.01
        assert np.abs(np.diff(got)).max() < 0.01, filt


# ---- levels

def test_level_of_detail_by_hand():
    tex = levels_texture([(16, 16), (8, 8), (4, 4), (2, 2), (1, 1)])
    near, lin = Sampler("nearest", "nearest"), Sampler("nearest", "linear")

    def at(s: Sampler, ex: float, ey: float = 0.0) -> float:
        """The level read with the x derivative (ex, ey) texels and a smaller y derivative."""
        return float(sample(tex, s, (0.3, 0.6), (ex / 16, ey / 16), (0.0, 0.0), precision="f64")[0])

    assert at(near, 0.0) == 0 and at(lin, 0.0) == 0  # log2 0: clamped to the finest level
    # rho^2 = 2 exactly is lambda = 1/2, still level 0 (d = ceil(lambda + 1/2) - 1); above it, 1
    assert at(near, 1.0, 1.0) == 0 and at(near, 1.0, 1.0001) == 1
    assert at(near, 4.0, 4.0) == 2 and at(near, 4.0, 4.0001) == 3  # rho^2 = 32: lambda = 2.5
    assert at(lin, 2**1.25) == pytest.approx(1.25) and at(lin, 2**3.5) == pytest.approx(3.5)
    for rho in (2**4, 2**9, 1e30, np.inf):  # clamped to the coarsest level
        assert at(near, rho) == 4 and at(lin, rho) == 4


def test_select_levels_counts_edges_exactly():
    r2 = np.array([0.0, 1.0, 2.0, np.nextafter(F32(2), F32(3)), 8.0, 8.5, 1e30], F32)
    d0, _, _ = select_levels(r2, 5, "nearest")
    assert list(d0) == [0, 0, 0, 1, 1, 2, 4]


# ---- anisotropy

def test_anisotropic_tap_count():
    px = np.array([1.0, 4.0, 4.0, 6.25, 100.0, 5.0, 0.0], F32)
    py = np.array([1.0, 1.0, 0.0, 1.0, 1.0, 5.0, 0.0], F32)
    # ratios Pmax/Pmin: 1, 2, inf (Pmin = 0), 2.5, 10 (capped at 8), 1, 0/0 (no footprint)
    assert list(anisotropic_taps(px, py, 8)) == [1, 2, 8, 3, 8, 1, 1]


def test_anisotropic_taps_lie_along_the_major_axis():
    tex = ramp_texture(16, 16)
    s = Sampler("nearest", "none", "clamp", anisotropy=4)
    # Px = 0.25 * 16 = 4 texels along u, Py = 1 texel: N = 4 taps at offsets k/5 - 1/2 of the major
    # derivative: u*16 = 8.3 -> 8.3 + 4 * (-0.3, -0.1, 0.1, 0.3) = 7.1, 7.9, 8.7, 9.5 -> 7, 7, 8, 9
    got = sample(tex, s, (8.3 / 16, centre(5, 16)), (0.25, 0.0), (0.0, 1 / 16), precision="f64")
    assert got[0] == pytest.approx((7 + 7 + 8 + 9) / 4) and got[1] == 5
    # the y derivative is the major one now: taps along v
    got = sample(tex, s, (centre(5, 16), 8.3 / 16), (1 / 16, 0.0), (0.0, 0.25), precision="f64")
    assert got[0] == 5 and got[1] == pytest.approx((7 + 7 + 8 + 9) / 4)


def test_anisotropic_level_comes_from_pmax_over_n():
    tex = levels_texture([(16, 16), (8, 8), (4, 4), (2, 2), (1, 1)])
    # Pmax = 8 texels, Pmin = 1: N = 8 (a_max 8) -> level of 8/8 = 1 texel: 0; a_max 2 -> 8/2 = 4: 2
    for a_max, level in ((8, 0), (2, 2), (1, 3)):
        s = Sampler("nearest", "nearest", anisotropy=a_max)
        got = sample(tex, s, (0.4, 0.4), (0.5, 0.0), (0.0, 1 / 16))
        assert got[0] == level


# ---- hard cases: every mode, no NaN

HARD_TEXTURES = {
    "1x1": Texture.from_array(np.array([[[0.25, 0.5, 0.75]]], F32)),
    "1xN": Texture.from_array(np.linspace(0, 1, 9, dtype=F32).reshape(9, 1, 1)),
    "Nx1": Texture.from_array(np.linspace(0, 1, 9, dtype=F32).reshape(1, 9, 1)),
    "1d": Texture.from_array(np.linspace(0, 1, 7, dtype=F32).reshape(1, 7, 1), "1d"),
    "npot": Texture.from_array(np.random.default_rng(4).random((5, 7, 2)).astype(F32)),
}
HARD_COORDS = np.array([0.0, 1.0, 0.5, -0.5, 1e-30, -1e-30, 3.0 / 7, 1e6 + 0.3, -1e6, 1e30, -1e30,
                        np.inf, -np.inf, np.nan])
HARD_DERIVS = np.array([0.0, 0.0, 1e-30, 1e30, np.inf, -np.inf, np.nan, 0.5, 0.0, 3.0, 1e-3, 0.0, 0.0, 0.0])


@pytest.mark.parametrize("name", list(HARD_TEXTURES))
def test_hard_cases_are_finite_in_every_mode(name):
    tex = HARD_TEXTURES[name]
    n = len(HARD_COORDS)
    coords = [HARD_COORDS] if tex.kind == "1d" else [HARD_COORDS, HARD_COORDS[::-1]]
    dx = [HARD_DERIVS] + ([np.zeros(n)] if tex.kind != "1d" else [])
    dy = [np.zeros(n)] + ([HARD_DERIVS[::-1]] if tex.kind != "1d" else [])
    lo, hi = tex.levels[0].min(), tex.levels[0].max()
    for filt, wrap, mip, a in itertools.product(FILTERS, WRAPS, MIPS, (1, 8)):
        s = Sampler(filt, mip, wrap, anisotropy=a, border=(0.5, 0.5, 0.5, 1.0))
        got = sample(tex, s, coords, dx, dy)
        assert np.isfinite(got).all(), (filt, wrap, mip, a)
        if filt != "bicubic":  # convex combinations stay within the texels (and the border)
            assert got.min() >= min(lo, 0.5) - 1e-6 and got.max() <= max(hi, 0.5) + 1e-6


def test_a_1x1_texture_is_its_texel_everywhere():
    tex = HARD_TEXTURES["1x1"]
    for filt, wrap, mip in itertools.product(FILTERS, ("repeat", "mirror", "clamp"), MIPS):
        got = sample(tex, Sampler(filt, mip, wrap, anisotropy=4), (HARD_COORDS, HARD_COORDS),
                     (HARD_DERIVS, HARD_DERIVS), (0.0, HARD_DERIVS))
        assert np.abs(got - tex.levels[0][0, 0, 0]).max() <= 2e-7, (filt, wrap, mip)


def test_far_coordinates_equal_their_reduction():
    tex = HARD_TEXTURES["npot"]
    u = np.array([1e6 + 0.3, -1e6 - 0.7, 12345.678, 1e30], F32)
    for wrap in ("repeat", "mirror"):
        period = 1 if wrap == "repeat" else 2
        reduced = u - period * np.floor(u / period)
        for filt in FILTERS:
            s = Sampler(filt, "none", wrap)
            assert np.array_equal(sample(tex, s, (u, 0.4)), sample(tex, s, (reduced, 0.4)))
    s = Sampler("bilinear", "none", "clamp")
    clamped = sample(tex, s, (np.array([-1e30, 1e30]), 0.4))
    assert np.array_equal(clamped, sample(tex, s, (np.array([0.0, 1.0]), 0.4)))


def test_exact_texel_boundaries_pick_the_upper_texel():
    tex = ramp_texture(8, 1)
    u = np.arange(9) / 8  # i/8 exactly: floor(u * 8) = i; 8/8 wraps to texel 0 under repeat
    got = sample(tex, Sampler("nearest", "none", "repeat"), (u, 0.5))[:, 0]
    assert list(got) == [0, 1, 2, 3, 4, 5, 6, 7, 0]


def test_non_finite_coordinates_sample_at_zero():
    tex = HARD_TEXTURES["npot"]
    for wrap in ("repeat", "mirror"):
        s = Sampler("bilinear", "none", wrap)
        at_zero = sample(tex, s, (0.0, 0.4))
        for bad in (np.nan, np.inf, -np.inf):
            assert np.array_equal(sample(tex, s, (bad, 0.4)), at_zero)
    s = Sampler("bilinear", "none", "clamp")
    assert np.array_equal(sample(tex, s, (np.inf, 0.4)), sample(tex, s, (1.0, 0.4)))
    assert np.array_equal(sample(tex, s, (np.nan, 0.4)), sample(tex, s, (0.0, 0.4)))


def test_array_layers_round_and_clamp():
    stack = np.stack([np.full((2, 2, 1), k, F32) for k in range(3)])
    tex = Texture.from_array(stack, "2darray")
    layer = np.array([-5.0, 0.49, 0.5, 1.49, 2.6, 99.0, np.nan])
    got = sample(tex, Sampler(), (0.5, 0.5, layer))[:, 0]
    assert list(got) == [0, 0, 1, 1, 2, 2, 0]


# ---- precision and the interface

def test_float32_agrees_with_float64_to_rounding():
    rng = np.random.default_rng(5)
    tex = Texture.from_array(rng.random((12, 9, 3)).astype(F32))
    u, v = rng.uniform(-2, 3, 200), rng.uniform(-2, 3, 200)
    dx = (rng.normal(0, 0.1, 200), rng.normal(0, 0.1, 200))
    dy = (rng.normal(0, 0.1, 200), rng.normal(0, 0.1, 200))
    for filt in ("bilinear", "bicubic", "sharp", "smooth"):
        s = Sampler(filt, "linear", "mirror", anisotropy=4)
        a, b = sample(tex, s, (u, v), dx, dy), sample(tex, s, (u, v), dx, dy, precision="f64")
        assert a.dtype == np.float32 and b.dtype == np.float64
        assert np.abs(a - b).max() < 1e-5, filt


def test_shapes_broadcast():
    tex = HARD_TEXTURES["npot"]
    got = sample(tex, Sampler(), (np.zeros((3, 4)), 0.5))
    assert got.shape == (3, 4, 2)


@pytest.mark.parametrize("kwargs, message", [
    (dict(filter="cubic"), "unknown filter 'cubic'"),
    (dict(mip="trilinear"), "unknown mip 'trilinear'"),
    (dict(wrap="wrap"), "wrap 'wrap'"),
    (dict(anisotropy=17), "anisotropy 17 is outside 1..16"),
    (dict(border=(0, 0, 0, np.nan)), "4 finite components"),
])
def test_bad_sampler_options(kwargs, message):
    with pytest.raises(ValueError, match=message):
        Sampler(**kwargs)
