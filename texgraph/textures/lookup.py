"""One entry point for sampling any texture on the CPU: cube maps by :mod:`.cube` (seamless across
faces), every other kind by :mod:`.sampling`, which the cube sampler itself builds on."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from . import cube, sampling
from .sampling import Sampler
from .texture import Texture


def sample(tex: Texture, sampler: Sampler, coords: Sequence, dx: Sequence | None = None,
           dy: Sequence | None = None, precision: str = "f32") -> np.ndarray:
    """Sample ``tex`` as :func:`texgraph.textures.sampling.sample` describes (a cube map: a
    direction and its derivatives, :func:`texgraph.textures.cube.sample`)."""
    if tex.kind == "cube":
        return cube.sample(tex, sampler, coords, dx, dy, precision)
    return sampling.sample(tex, sampler, coords, dx, dy, precision)
