"""Image textures: loading (OpenImageIO, OpenColorIO), mip pyramids, and sampling on both backends.

``load`` reads a file into a :class:`Texture` (working-space float32 texels and their pyramid);
``sample`` is the numpy sampler, the definition; :mod:`.glsl` holds the GLSL that mirrors it tap
for tap, and :mod:`.gl` uploads textures and sets hardware sampler state for moderngl; cube maps
are sampled seamlessly by :mod:`.cube` (``sample`` hands them over).
docs/textures.md gives every formula.
"""
from .errors import TextureError
from .sampling import FILTERS, MIPS, WRAPS, Sampler, sample
from .texture import KINDS, Texture, load

__all__ = ["FILTERS", "KINDS", "MIPS", "WRAPS", "Sampler", "Texture", "TextureError", "load", "sample"]
