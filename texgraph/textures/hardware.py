"""How far a GPU's sampler (the hardware path, ``sample(..., hardware: true)``) may differ from
the definition in :mod:`texgraph.textures.sampling`: the cross-check's rule for hardware samples
(docs/crosscheck.md, docs/textures.md "Agreement, measured").

* **Sub-texel weights.**  NVIDIA and D3D-class GPUs (and llvmpipe for 8-bit formats) quantise the
  bilinear fraction ``s`` to 8 bits, rounding, so ``|Δs| ≤ 2^-9``.  A bilinear value moves by
  ``Δs·∂f/∂s`` per axis, and ``|∂f/∂s|`` is at most the largest difference between neighbouring
  taps along that axis (at any position it is a convex combination of such differences); the
  product terms (``Δs·Δt·∂²f/∂s∂t``, ``|∂²f/∂s∂t| ≤ 2·D``) add less than ``2^-8`` of that, covered by
  :data:`PRODUCT_SLACK`.  Nearest interpolation has no fraction.
* **Level of detail.**  llvmpipe's λ is a piecewise-linear log2 of ρ², off by up to ½·0.0861 =
  0.0431 (measured, tests/test_texture_gl.py); GPUs keep 8 fractional bits of λ (2^-8 more).  The
  trilinear blend weight moves by that much, and the result by that times the difference of the
  two levels' lookups, bounded here per pixel by the largest difference between any two adjacent
  levels' lookups at the coordinate.  Nearest-level selection: llvmpipe's rule coincides with the
  exact one at the level edges (powers of two), so it adds nothing there.
* **Anisotropy.**  llvmpipe's anisotropic filter is EWA-like (elliptical, Gaussian-weighted, its
  footprint from the coordinates' differences across each 2×2 quad), not N equal taps along the major axis:
  the two are different filters.  Both results are weighted means of texels (and the border
  colour) with weights that are non-negative and sum to 1, so they lie within the texels' range
  and differ by at most that range R: the only bound that holds for any footprint.
"""
from __future__ import annotations

from functools import lru_cache

import numpy as np

from .lookup import sample
from .sampling import Sampler
from .texture import Texture

SUBTEXEL = 2.0**-9  # half a step of an 8-bit sub-texel weight
PRODUCT_SLACK = 2.0**-7  # relative: the product terms of 2 and 3 quantised fractions
LOD_ERROR = 0.0431 + 2.0**-8  # llvmpipe's piecewise-linear λ (measured), + 8 fractional LOD bits
_AXES = {"1d": (2,), "2d": (2, 1), "3d": (2, 1, 0), "2darray": (2, 1)}  # array axis per u, v, w


def _levels(tex: Texture, sampler: Sampler) -> tuple[np.ndarray, ...]:
    return (tex.level(0),) if sampler.mip == "none" else tex.levels


def neighbour_steps(tex: Texture, sampler: Sampler) -> list[float]:
    """Per wrapped axis, the largest difference between two taps a bilinear lookup can blend: two
    neighbouring texels of a level read, the last and first texel under repeat, and an edge texel
    and the border colour under clamp to border (mirror and clamp to edge only repeat a texel)."""
    if tex.kind == "cube":  # taps cross faces at seams: bound by the whole range, per face axis
        r = max(float(np.ptp(lv)) for lv in _levels(tex, sampler))
        return [r, r]
    wraps = sampler.wraps(len(_AXES[tex.kind]))
    border = np.asarray(sampler.border[:tex.channels], dtype=np.float64)
    steps = []
    for axis, wrap in zip(_AXES[tex.kind], wraps):
        worst = 0.0
        for level in _levels(tex, sampler):
            a = np.asarray(level, dtype=np.float64)
            if a.shape[axis] > 1:
                worst = max(worst, float(np.max(np.abs(np.diff(a, axis=axis)))))
            first, last = np.take(a, [0], axis=axis), np.take(a, [-1], axis=axis)
            if wrap == "repeat":
                worst = max(worst, float(np.max(np.abs(last - first))))
            elif wrap == "border":
                worst = max(worst, float(np.max(np.abs(np.concatenate([first, last]) - border))))
        steps.append(worst)
    return steps


@lru_cache(maxsize=32)
def _single_levels(tex: Texture) -> tuple[Texture, ...]:
    """Each level of ``tex`` as a texture of its own (to look one level up without mips)."""
    return tuple(Texture.from_array(lv, tex.kind) for lv in tex.levels)


def level_steps(tex: Texture, sampler: Sampler, coords: list[np.ndarray]) -> np.ndarray:
    """Per point and channel, the largest difference between the lookups of two adjacent levels
    at ``coords`` (the interpolation of ``sampler``, no mips): what a trilinear blend weight
    multiplies."""
    one = Sampler(sampler.filter, "none", sampler.wrap, 1, sampler.border)
    looks = [sample(t, one, coords, precision="f64") for t in _single_levels(tex)]
    worst = np.zeros_like(looks[0])
    for a, b in zip(looks, looks[1:]):
        worst = np.maximum(worst, np.abs(a - b))
    return worst


def disagreement(tex: Texture, sampler: Sampler, coords: list[np.ndarray]) -> np.ndarray | float:
    """How far a GPU's hardware lookup may differ from the definition at ``coords`` (each a float
    array of the points, one per coordinate component): a float, or per point and channel."""
    texels = [lv.reshape(-1) for lv in _levels(tex, sampler)]
    if "border" in sampler.wrap:
        texels.append(np.asarray(sampler.border[:tex.channels], dtype=np.float32))
    r = float(np.ptp(np.concatenate(texels)))
    if sampler.anisotropy > 1:
        return r  # EWA against N taps: two weighted means of the same texels
    own: np.ndarray | float = 0.0
    if sampler.filter == "bilinear":
        own = SUBTEXEL * (1 + PRODUCT_SLACK) * sum(neighbour_steps(tex, sampler))
    if sampler.mip == "linear" and tex.level_count > 1:
        if tex.kind == "cube":
            own = own + LOD_ERROR * r
        else:
            own = own + LOD_ERROR * level_steps(tex, sampler, coords)
    return own
