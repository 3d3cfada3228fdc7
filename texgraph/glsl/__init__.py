"""GLSL sources of the longer op implementations, split into helpers that are included only when
an emitted op calls them.

Each ``.glsl`` file in this folder holds sections headed ``//! helper NAME [float|vec|any]
[needs DEP[:TYPE] ...]``.  A ``float`` section is the scalar version, a ``vec`` section a template
for vec2/vec3/vec4 and an ``any`` section a template for every float width; a section with no
variant is not templated.  Template text uses ``$T`` (the GLSL type), ``$B`` (its bool vector),
``$N`` (its width) and ``$Z``/``$W`` (the third/fourth component, or the last one there is).

A section headed ``//! helper NAME over F G ...`` is one source for a family of helpers, one per
function named: ``NAME_F`` with ``$F`` replaced by ``F`` (and needing helper ``F``), and so on, for
code that GLSL cannot parametrise by a function (an octave loop over each noise basis).
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from ..types import Type
from .names import PREFIX, check_helper_name

_HEADER = re.compile(r"^//! helper (\w+)(?: (float|vec|any))?(?: over ((?:\w+ ?)+?))?(?: needs ((?:[\w:]+ ?)+))?\s*$")


@dataclass(frozen=True)
class Helper:
    name: str
    variant: str | None  # None: not templated
    needs: tuple[tuple[str, str | None], ...]
    text: str


@lru_cache(maxsize=1)
def library() -> dict[tuple[str, str | None], Helper]:
    out: dict[tuple[str, str | None], Helper] = {}
    for f in sorted(resources.files(__package__).iterdir(), key=lambda p: p.name):
        if not f.name.endswith(".glsl"):
            continue
        current: list[str] | None = None
        header = None
        for line in f.read_text(encoding="utf-8").splitlines() + ["//! helper _end"]:
            m = _HEADER.match(line)
            if m:
                if header is not None:
                    _add(out, *header, "\n".join(current).strip() + "\n")
                header, current = m.groups(), []
            elif current is not None:
                current.append(line)
    return out


def _add(out: dict, name: str, variant: str | None, over: str | None, needs: str | None, text: str) -> None:
    deps = tuple((d.split(":")[0], d.split(":")[1] if ":" in d else None) for d in (needs or "").split())
    for fn in (over.split() if over else [None]):
        key = (f"{name}_{fn}" if fn else name, variant)
        if key in out:
            raise ValueError(f"GLSL helper {key} defined twice")
        body = text.replace("$F", fn) if fn else text
        for declared in {key[0], *re.findall(rf"\b{PREFIX}(\w+)", body)}:  # what the helper defines and calls
            check_helper_name(declared)
        out[key] = Helper(key[0], variant, deps + (((fn, None),) if fn else ()), body)


def lookup(name: str, t: Type | None) -> Helper:
    lib = library()
    if t is not None:
        for variant in (("float", "any") if t.width == 1 else ("vec", "any")):
            if (name, variant) in lib:
                return lib[(name, variant)]
    if (name, None) in lib:
        return lib[(name, None)]
    raise KeyError(f"no GLSL helper {name} for {t}")


def instantiate(helper: Helper, t: Type | None) -> str:
    text = helper.text
    if helper.variant is None or t is None:
        return text
    w = t.width
    subs = {"$T": t.glsl, "$B": f"bvec{w}" if w > 1 else "bool", "$N": str(w),
            "$Z": ".z" if w >= 3 else ".x", "$W": ".w" if w == 4 else (".z" if w == 3 else ".y")}
    return re.sub(r"\$[TBNZW]", lambda m: subs[m.group(0)], text)
