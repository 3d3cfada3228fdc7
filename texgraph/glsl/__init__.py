"""GLSL sources of the longer op implementations, split into helpers that are included only when
an emitted op calls them.

Each ``.glsl`` file in this folder holds sections headed ``//! helper NAME [float|vec|any]
[needs DEP[:TYPE] ...]``.  A ``float`` section is the scalar version, a ``vec`` section a template
for vec2/vec3/vec4 and an ``any`` section a template for every float width; a section with no
variant is not templated.  Template text uses ``$T`` (the GLSL type), ``$B`` (its bool vector),
``$N`` (its width) and ``$Z``/``$W`` (the third/fourth component, or the last one there is).

A section headed ``//! helper NAME over F G ...`` is one source for a family of helpers, one per
member named: ``NAME_F`` with ``$F`` replaced by ``F``, and so on, for code that GLSL cannot
parametrise by a function or a type.  A member is either a helper (``NAME_F`` needs it: an octave
loop over each noise basis) or a *case*, a section headed ``//! case F [needs DEP ...]`` that
gives the member's parameters, each on a line ``//! $name value``, or, for text of several lines,
``//! $name`` followed by indented lines (none: the empty text).  Lines of a case that are neither
are its documentation.  In an instantiation over a case, each ``$name`` (a lower-case word) of the
template's text and ``needs`` is replaced by the case's parameter; one standing alone on its line
is replaced by the parameter's lines, indented as it is (an empty one removes the line).  The
instantiation needs those of the case's ``needs`` (what its parameters' text calls) that its text
calls.  So the anisotropic
tap loop of ``texture.glsl`` is written once, and its kinds (``2d``, ``2darray``, ``3d``,
``cube``) are cases: their coordinate types, footprints and level lookups.  A template that uses a
parameter its case does not give is refused as the library loads.
"""
from __future__ import annotations

import re
import textwrap
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Iterable

from ..types import Type
from .names import PREFIX, check_helper_name

# (words separated by exactly one space: no way to split a word, so no exponential backtracking)
_HEADER = re.compile(r"^//! helper (\w+)(?: (float|vec|any))?(?: over (\w+(?: \w+)*?))?(?: needs ([\w:$]+(?: [\w:$]+)*))?\s*$")
_CASE = re.compile(r"^//! case (\w+)(?: needs (\w+(?: \w+)*))?\s*$")
_PARAM_LINE = re.compile(r"^//! \$([a-z]\w*)(?: (.*\S))?\s*$")
_PARAM = re.compile(r"\$([a-z]\w*)")
_ALONE = re.compile(r"^([ \t]*)\$([a-z]\w*)[ \t]*$", re.M)


@dataclass(frozen=True)
class Helper:
    name: str
    variant: str | None  # None: not templated
    needs: tuple[tuple[str, str | None], ...]
    text: str
    template: str | None = None  # the `over` section this helper was instantiated from


@dataclass(frozen=True)
class Case:
    """A member of ``over`` sections that is not a helper: its parameters and what their text needs."""

    name: str
    needs: tuple[str, ...]
    params: dict[str, str]


@lru_cache(maxsize=1)
def library() -> dict[tuple[str, str | None], Helper]:
    files = sorted(resources.files(__package__).iterdir(), key=lambda p: p.name)
    return parse(f.read_text(encoding="utf-8") for f in files if f.name.endswith(".glsl"))


def parse(sources: Iterable[str]) -> dict[tuple[str, str | None], Helper]:
    """The helpers of ``.glsl`` texts (the library's files, in order), keyed by (name, variant);
    a case of one text may be a member of another's ``over``."""
    sections: list[tuple[tuple, str]] = []
    cases: dict[str, Case] = {}
    for source in sources:
        current: list[str] | None = None
        header = None
        for line in source.splitlines() + ["//! helper _end"]:
            m = _HEADER.match(line) or _CASE.match(line)
            if m:
                if header is not None:
                    _section(sections, cases, header, current)
                header, current = (m.re is _CASE, *m.groups()), []
            elif current is not None:
                current.append(line)
    out: dict[tuple[str, str | None], Helper] = {}
    for header, text in sections:
        _add(out, cases, *header, text)
    return out


def _section(sections: list, cases: dict[str, Case], header: tuple, lines: list[str]) -> None:
    is_case, name, *rest = header
    if not is_case:
        sections.append((tuple([name, *rest]), "\n".join(lines).strip() + "\n"))
        return
    if name in cases:
        raise ValueError(f"GLSL case {name} defined twice")
    cases[name] = Case(name, tuple((rest[0] or "").split()), _case_params(name, lines))


def _case_params(case: str, lines: list[str]) -> dict[str, str]:
    params: dict[str, str] = {}
    block: list[str] | None = None  # the lines of a parameter given on the lines below its name
    name = None
    for line in lines + ["//! $_end"]:
        m = _PARAM_LINE.match(line)
        if block is not None and not m and (line[:1] in (" ", "\t") or not line.strip()):
            block.append(line)
            continue
        if block is not None:
            params[name] = textwrap.dedent("\n".join(block)).strip("\n")
            block = None
        if m:
            name = m.group(1)
            if name in params:
                raise ValueError(f"GLSL case {case}: ${name} given twice")
            if m.group(2) is None:
                block = []
            else:
                params[name] = m.group(2)
    params.pop("_end", None)
    return params


def _substitute(text: str, case: Case, template: str) -> str:
    def value(name: str) -> str:
        if name not in case.params:
            raise ValueError(f"GLSL helper {template} over {case.name}: the case gives no ${name}")
        return case.params[name]

    def alone(m: re.Match) -> str:
        lines = value(m.group(2)).splitlines()
        return "\n".join(m.group(1) + v if v.strip() else "" for v in lines) if lines else "\0"

    def inline(m: re.Match) -> str:
        v = value(m.group(1))
        if "\n" in v:
            raise ValueError(f"GLSL helper {template} over {case.name}: ${m.group(1)} has several lines; "
                             "it can only stand alone on a line")
        return v

    text = _ALONE.sub(alone, text)
    text = re.sub(r"\0\n?", "", text)  # an empty parameter alone on its line removes the line
    return _PARAM.sub(inline, text)


def _add(out: dict, cases: dict[str, Case], name: str, variant: str | None, over: str | None, needs: str | None,
         text: str) -> None:
    for fn in (over.split() if over else [None]):
        key = (f"{name}_{fn}" if fn else name, variant)
        if key in out:
            raise ValueError(f"GLSL helper {key} defined twice")
        body, deps = text, needs or ""
        if fn in cases:
            case = cases[fn]
            body, deps = _substitute(body, case, name), _substitute(deps, case, name)
            deps += "".join(f" {d}" for d in case.needs if re.search(rf"\b{PREFIX}{d}\b", body))
        elif _PARAM.search(text + deps):
            raise ValueError(f"GLSL helper {key[0]}: a $parameter outside an instantiation over a case")
        if fn:
            body, deps = body.replace("$F", fn), deps.replace("$F", fn)
        dep_list = tuple((d.split(":")[0], d.split(":")[1] if ":" in d else None) for d in deps.split())
        if fn and fn not in cases:
            dep_list += ((fn, None),)
        for declared in {key[0], *re.findall(rf"\b{PREFIX}(\w+)", body)}:  # what the helper defines and calls
            check_helper_name(declared)
        out[key] = Helper(key[0], variant, dep_list, body, name if fn else None)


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
