"""The process's headless OpenGL 3.3 context (EGL: a GPU, or Mesa's llvmpipe on a plain CPU
machine), what to install without one, and the full-screen vertex shader every GL pass draws with."""
from __future__ import annotations

import os
from functools import lru_cache

VERTEX = """#version 330 core
// A single triangle that covers the viewport.
const vec2 tg_corners[3] = vec2[3](vec2(-1.0, -1.0), vec2(3.0, -1.0), vec2(-1.0, 3.0));
void main() { gl_Position = vec4(tg_corners[gl_VertexID], 0.0, 1.0); }
"""

INSTALL_HINT = ("install Mesa's EGL and llvmpipe (Debian: apt-get install libegl1 libegl-mesa0 "
                "libgl1-mesa-dri libgl1), or run with a GPU driver")
MAX_SIZE = 16384


class GLUnavailable(RuntimeError):
    """No OpenGL 3.3 context could be created; the message says why and what to install."""


@lru_cache(maxsize=1)
def context():
    """The process's shared headless context (created on first use)."""
    import moderngl

    try:
        return moderngl.create_standalone_context(backend="egl", require=330)
    except Exception as first:  # moderngl raises bare Exceptions from glcontext
        if os.environ.get("DISPLAY"):
            try:
                return moderngl.create_standalone_context(require=330)
            except Exception:
                pass
        raise GLUnavailable(f"cannot create a headless OpenGL 3.3 context ({first}); {INSTALL_HINT}") from None


def renderer() -> str:
    ctx = context()
    return f"{ctx.info['GL_RENDERER']} ({ctx.info['GL_VERSION']})"
