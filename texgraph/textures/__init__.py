"""Image textures: loading (OpenImageIO, OpenColorIO), mip pyramids, and sampling on both backends.

``load`` reads a file into a :class:`Texture` (working-space float32 texels and their pyramid);
``sample`` is the numpy sampler, the definition; :mod:`.glsl` holds the GLSL that mirrors it tap
for tap, and :mod:`texgraph.backends.gltextures` uploads them for moderngl; cube maps
are sampled seamlessly by :mod:`.cube` (``sample``, :mod:`.lookup`, hands them over).
docs/textures.md gives every formula.
"""
from .errors import TextureError
from .lookup import sample
from .sampling import FILTERS, MIPS, WRAPS, Sampler
from .texture import KINDS, Texture, load

__all__ = ["FILTERS", "KINDS", "MIPS", "WRAPS", "Sampler", "Texture", "TextureError", "load", "sample"]
