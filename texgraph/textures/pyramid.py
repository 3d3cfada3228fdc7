"""Mip pyramids: the classic 2×2 box pre-filter (Williams 1983), extended exactly to odd sizes.

Level ``l + 1`` halves each filtered axis of level ``l`` to ``max(1, ⌊n/2⌋)`` texels, the sizes GL
gives a mip chain, so the same levels upload to GL unchanged.  Each axis is filtered separately:

* an even axis averages texel pairs: ``(a[2i] + a[2i+1]) / 2`` (in 2D the pairs along x then y make
  the classic 2×2 box);
* an odd axis ``n = 2m + 1`` gives ``m`` texels, each the area-weighted average of the input over its
  footprint ``[i·n/m, (i+1)·n/m)`` (width ``2 + 1/m`` texels), i.e. three taps ``2i, 2i+1, 2i+2``
  with weights ``(m−i)/n, m/n, (i+1)/n``.  The weights sum to 1 and every input texel contributes
  ``m/n`` in total, so the mean of the level is preserved and no texel is dropped or favoured;
* an axis of one texel is kept.

Levels are computed in float64, each from the float64 level before it, and stored as float32.
"""
from __future__ import annotations

import numpy as np


def level_count(sizes: tuple[int, ...]) -> int:
    """Levels of a full chain over axes of ``sizes``: ``⌊log2 max(sizes)⌋ + 1``."""
    return max(sizes).bit_length()


def halve(a: np.ndarray, axis: int) -> np.ndarray:
    """One mip step along ``axis`` of ``a`` (float64), as the module docstring defines it."""
    n = a.shape[axis]
    if n == 1:
        return a
    m = n // 2
    even = np.take(a, np.arange(0, 2 * m, 2), axis=axis)
    odd = np.take(a, np.arange(1, 2 * m, 2), axis=axis)
    if n % 2 == 0:
        return (even + odd) * 0.5
    shape = [1] * a.ndim
    shape[axis] = m
    i = np.arange(m, dtype=np.float64)
    third = np.take(a, np.arange(2, 2 * m + 1, 2), axis=axis)
    return (even * ((m - i) / n).reshape(shape) + odd * (m / n)
            + third * ((i + 1) / n).reshape(shape))


def build(texels: np.ndarray, axes: tuple[int, ...]) -> tuple[np.ndarray, ...]:
    """The full chain of ``texels`` (float32), filtering the array axes ``axes``; level 0 is
    ``texels`` itself.  Every level is a read-only float32 array."""
    count = level_count(tuple(texels.shape[a] for a in axes))
    base = np.ascontiguousarray(texels, dtype=np.float32)
    base.flags.writeable = False
    levels = [base]
    current = base.astype(np.float64)
    for _ in range(1, count):
        for a in axes:
            current = halve(current, a)
        level = current.astype(np.float32)
        level.flags.writeable = False
        levels.append(level)
    return tuple(levels)
