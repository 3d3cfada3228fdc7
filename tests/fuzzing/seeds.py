"""The programs mutations start from: every example and every ``tg`` code block of the docs."""
from __future__ import annotations

import re
from functools import lru_cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
# Folders next to the examples that their imports, textures and meshes name relatively.
RESOURCES = ("lib", "textures", "models")

_FENCE = re.compile(r"^```tg[ \t]*\n(.*?)^```", re.M | re.S)


def doc_programs(docs: Path = ROOT / "docs") -> list[tuple[str, str]]:
    """``(where, source)`` for each code block tagged ``tg`` in ``docs/*.md`` and the README."""
    out = []
    for md in sorted(docs.glob("*.md")) + [ROOT / "README.md"]:
        for i, m in enumerate(_FENCE.finditer(md.read_text(encoding="utf-8"))):
            out.append((f"{md.name}#{i}", m.group(1)))
    return out


def example_programs() -> list[tuple[str, str]]:
    """``(where, source)`` for each ``examples/*.tg`` and ``examples/lib/*.tg``."""
    files = sorted(EXAMPLES.glob("*.tg")) + sorted((EXAMPLES / "lib").glob("*.tg"))
    return [(f.relative_to(ROOT).as_posix(), f.read_text(encoding="utf-8")) for f in files]


@lru_cache(maxsize=1)
def seed_programs() -> tuple[str, ...]:
    """Every seed's source, examples first (a fixed order: hypothesis shrinks towards the first)."""
    return tuple(src for _, src in example_programs() + doc_programs())


def link_resources(folder: Path) -> None:
    """Make ``folder`` look like ``examples/`` to a file in it: its lib, textures and models."""
    for name in RESOURCES:
        link = folder / name
        if not link.exists():
            link.symlink_to(EXAMPLES / name, target_is_directory=True)
