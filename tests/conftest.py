"""Shared fixtures, and a cache directory of the test run's own."""
from __future__ import annotations

import atexit
import os
import shutil
import tempfile

import pytest

# texgraph caches parser tables, GL program binaries and precision profiles (texgraph/io/cache.py):
# the tests, and the commands they start, use a folder of their own, never the user's
# ~/.cache/texgraph, unless the caller chose one.
if "TEXGRAPH_CACHE_DIR" not in os.environ:
    _CACHE = tempfile.mkdtemp(prefix="texgraph-test-cache-")
    os.environ["TEXGRAPH_CACHE_DIR"] = _CACHE
    atexit.register(shutil.rmtree, _CACHE, ignore_errors=True)


def require_gl_context():
    """The shared headless GL context; without one the calling test fails under CI (the ``CI``
    environment variable is set) and is skipped elsewhere."""
    from texgraph.backends import gl

    try:
        return gl.context()
    except gl.GLUnavailable as e:
        if os.environ.get("CI"):
            pytest.fail(f"no OpenGL context under CI: {e}")
        pytest.skip(str(e))


@pytest.fixture(scope="session")
def gl_context():
    """The shared headless GL context. Under CI a missing context fails the test, never skips it."""
    return require_gl_context()
