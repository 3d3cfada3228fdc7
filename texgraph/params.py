"""``--set name=value``: parsing param overrides and checking them against the graph's params.

Values are written as in the language, without the type:

* ``float``: a number (``2.5``, ``1e-3``); ``int``: a whole number; ``bool``: ``true`` or ``false``;
* ``vec2``/``vec3``/``vec4``: comma-separated numbers (``0.5,0.25``, parentheses optional); a single
  number fills every component, as a scalar does in the language;
* ``color``/``rgba``: a hex colour (``#4a4540``, sRGB-encoded, decoded into the working space as
  hex literals are) or comma-separated working-space (linear) numbers; a ``color`` value given to
  an ``rgba`` param gets alpha 1.

Each component must lie in the param's declared range.  Every mistake is a diagnostic with a note
pointing at the param's declaration; all of them are reported together.  When a name is given
twice, the last value wins.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Iterable, Sequence

from .diagnostics import CompileError, Diagnostic, did_you_mean
from .io.color import decode_hex
from .ir import Graph, ParamInfo

INT_RANGE = (-(2**31), 2**31 - 1)
# Numbers and hex colours as the command line accepts them: ASCII only.
_INT = re.compile(r"[+-]?[0-9]+", re.ASCII)
_FLOAT = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?", re.ASCII)
_HEX_DIGITS = re.compile(r"#[0-9a-fA-F]+", re.ASCII)


@dataclass(frozen=True)
class Assignment:
    """One ``name=value`` from the command line, value still text."""

    name: str
    text: str


def parse_assignments(items: Sequence[str]) -> list[Assignment]:
    """Split ``name=value`` items; a malformed item is a diagnostic."""
    out, diags = [], []
    for item in items:
        name, eq, text = item.partition("=")
        name, text = name.strip(), text.strip()
        if not eq or not name.isidentifier():
            diags.append(Diagnostic(f"--set '{item}' is not name=value", None,
                                    hint="write --set scale=4 (vectors: --set offset=0.5,0.25)"))
        elif not text:
            diags.append(Diagnostic(f"--set {name}= has no value", None))
        else:
            out.append(Assignment(name, text))
    if diags:
        raise CompileError(diags)
    return out


def _declared_note(p: ParamInfo) -> tuple[str, object]:
    rng = f" in [{p.range[0]:g}, {p.range[1]:g}]" if p.range else ""
    return (f"'{p.name}' is declared here as {p.type}{rng}", p.span)


def _number(text: str, whole: bool) -> float | int:
    """One component; ValueError with a readable reason.  Only ASCII digits, as in the language:
    int() and float() would also take '٣', '８' or '1_000'."""
    if not whole and text.lstrip("+-").lower() in ("nan", "inf", "infinity"):
        raise ValueError(f"{text} is not a finite float")
    if not (_INT if whole else _FLOAT).fullmatch(text):
        shown = text if len(text) <= 40 else text[:40] + "..."
        raise ValueError(f"'{shown}' is not {'a whole number' if whole else 'a number'}")
    if whole and len(text.lstrip("+-0")) > 10:  # int() refuses more than 4300 digits
        raise ValueError(f"{text[:40]}... does not fit in 32 bits")
    value = int(text) if whole else float(text)
    if whole and not INT_RANGE[0] <= value <= INT_RANGE[1]:
        raise ValueError(f"{text} does not fit in 32 bits")
    if not whole and (not math.isfinite(value) or abs(value) > 3.4028234e38):
        raise ValueError(f"{text} is not a finite float")
    return value


def _components(p: ParamInfo, text: str) -> tuple:
    """The value of ``text`` for param ``p``: one Python number (or bool) per component."""
    t = p.type
    if t.base == "b":
        if text not in ("true", "false"):
            raise ValueError("a bool is true or false")
        return (text == "true",)
    if text.startswith("#"):
        if not t.is_color:
            raise ValueError(f"a hex colour is a color or rgba, and '{p.name}' is {t}")
        if not _HEX_DIGITS.fullmatch(text):
            raise ValueError(f"malformed colour '{text}': hex digits are 0-9 and a-f")
        value = decode_hex(text)  # ValueError for a wrong number of digits
        if len(value) == 3 and t.width == 4:
            value = value + (1.0,)
        if len(value) != t.width:
            raise ValueError(f"'{text}' has alpha, and '{p.name}' is {t}")
        return value
    body = text[1:-1] if text.startswith("(") and text.endswith(")") else text
    parts = [s.strip() for s in body.split(",")]
    values = tuple(_number(s, t.base == "i") for s in parts)
    if len(values) == 1 and t.width > 1:
        return values * t.width
    if len(values) == 3 and t.name == "rgba":
        return values + (1.0,)
    if len(values) != t.width:
        raise ValueError(f"'{p.name}' is {t}, which has {t.width} component{'s' * (t.width > 1)}, "
                         f"not {len(values)}")
    return values


_EXAMPLES = {"float": "2.5", "int": "3", "bool": "true", "vec2": "0.5,0.25", "vec3": "1,0,0",
             "vec4": "1,0,0,1", "color": "#4a4540", "rgba": "#4a4540ff"}


def _article(word: str) -> str:
    return "an" if word[0] in "aeiou" else "a"


def _value(p: ParamInfo, a: Assignment) -> tuple:
    try:
        value = _components(p, a.text)
    except ValueError as e:
        raise CompileError(Diagnostic(f"bad value for --set {a.name}: {e}", None,
                                      hint=f"{_article(p.type.name)} {p.type} is written like --set {a.name}={_EXAMPLES[p.type.name]}",
                                      notes=[_declared_note(p)])) from None
    if p.range:
        lo, hi = p.range
        bad = [v for v in value if not lo <= v <= hi]
        if bad:
            raise CompileError(Diagnostic(f"--set {a.name}={a.text}: {bad[0]:g} is outside the range "
                                          f"[{lo:g}, {hi:g}] of '{a.name}'", None, notes=[_declared_note(p)]))
    return value


def _unknown(a: Assignment, names: Iterable[str], where: str) -> Diagnostic:
    names = list(names)
    hint = did_you_mean(a.name, names) or (f"params: {', '.join(names)}" if names else f"{where} declares no param")
    return Diagnostic(f"--set {a.name}: no param named '{a.name}' in {where}", None, hint=hint)


def overrides(graph: Graph, assignments: Sequence[Assignment], *, ignore_unknown: bool = False) -> dict[str, tuple]:
    """Validated param values by name for ``graph``; names the graph does not declare are errors
    unless ``ignore_unknown`` (when one ``--set`` serves several files)."""
    out: dict[str, tuple] = {}
    diags: list[Diagnostic] = []
    for a in assignments:
        p = graph.params.get(a.name)
        if p is None:
            if not ignore_unknown:
                diags.append(_unknown(a, graph.params, graph.source or "the file"))
            continue
        try:
            out[a.name] = _value(p, a)
        except CompileError as e:
            diags.extend(e.diagnostics)
    if diags:
        raise CompileError(diags)
    return out


def check_declared(assignments: Sequence[Assignment], graphs: Sequence[Graph]) -> None:
    """With several files, each ``--set`` name must be a param of at least one of them."""
    declared = sorted({name for g in graphs for name in g.params})
    diags = [_unknown(a, declared, "any of the files") for a in assignments if a.name not in declared]
    if diags:
        raise CompileError(diags)
