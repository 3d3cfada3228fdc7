"""texgraph's cache directory, for what is expensive to build and cheap to keep: the parser's
tables (:mod:`texgraph.lang.parse`) and linked GL program binaries
(:mod:`texgraph.backends.programcache`).

Where: ``$TEXGRAPH_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/texgraph``, else
``~/.cache/texgraph``.  ``TEXGRAPH_NO_CACHE=1`` (or ``TEXGRAPH_CACHE_DIR`` set to the empty
string) turns every cache off.  Nothing in it is needed: an entry that is missing, unreadable,
corrupt or stale is rebuilt, and a directory that cannot be created or written only means that
nothing is kept.
"""
from __future__ import annotations

import os
from pathlib import Path

ENV_DIR = "TEXGRAPH_CACHE_DIR"
ENV_OFF = "TEXGRAPH_NO_CACHE"


def directory() -> Path | None:
    """The cache directory (not created), or None when caching is turned off."""
    if os.environ.get(ENV_OFF, "").strip() not in ("", "0"):
        return None
    explicit = os.environ.get(ENV_DIR)
    if explicit is not None:
        return Path(explicit) if explicit.strip() else None
    xdg = os.environ.get("XDG_CACHE_HOME", "").strip()
    base = Path(xdg) if xdg and os.path.isabs(xdg) else Path.home() / ".cache"
    return base / "texgraph"


def ensure(sub: str = "") -> Path | None:
    """The cache directory (or its subdirectory ``sub``), created with mode 0700 if missing; None
    when caching is off or the directory cannot be created."""
    root = directory()
    if root is None:
        return None
    path = root / sub if sub else root
    try:
        path.mkdir(parents=True, exist_ok=True, mode=0o700)
    except OSError:
        return None
    return path if path.is_dir() else None
