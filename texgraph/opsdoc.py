"""The op reference, rendered from the op registry: ``texgraph ops`` shows it as text, and
``docs/ops.md`` is the markdown form (``texgraph ops --format markdown > docs/ops.md``).

Every op's signature and text come from its one declaration (:func:`texgraph.ops.registry.op`); the
operators' texts come from the hidden core ops they lower to, the inputs from
:mod:`texgraph.inputs` and the constants from the resolver, so nothing here can drift from them.
"""
from __future__ import annotations

from .diagnostics import CompileError, Diagnostic, did_you_mean
from .inputs import INPUTS
from .lang.resolve import CONSTANTS, CONSTRUCTORS, signature_text
from .lang.layers import LAYER_CALLS
from .ops.registry import OpDef, all_ops, public_ops
from .types import BY_NAME

REGENERATE = "texgraph ops --format markdown > docs/ops.md"

# How to read a signature (see texgraph/ops/registry.py).
SIGNATURE_TYPES = [
    ("float, vec2, vec3, vec4, color, rgba, int, bool", "that type; ints, scalars and colours promote "
                                                        "to it as the language's promotion rules say"),
    ("T", "one float type shared by every T parameter: the widest argument wins, scalars are repeated"),
    ("V", "like T, but a vector (2 to 4 components)"),
    ("N", "like T, but int when every N argument is an int"),
    ("S", "a scalar number (int or float) shared by every S parameter"),
    ("A", "any type shared by every A parameter"),
    ("P", "a point: float, vec2 or vec3, padded with zeros to vec3"),
    ("const int, const float, const rgba", "a compile-time constant: a literal or an expression of literals"),
    ("a|b|c", "one of the listed names, written bare (kind: abs)"),
    ("stops", "a list of (position, value) pairs with constant positions"),
    ("texture", "the name of a texture declaration"),
    ("name: type = value", "an optional argument and its default"),
]

# Operators from loosest to tightest binding (grammar/texgraph.lark): each row's syntax and the
# ops it lowers to.
OPERATORS: list[list[tuple[str, str]]] = [
    [("if cond then a else b", "select")],
    [("a or b", "or")],
    [("a and b", "and")],
    [("not a", "not")],
    [("a < b", "lt"), ("a <= b", "le"), ("a > b", "gt"), ("a >= b", "ge"), ("a == b", "eq"), ("a != b", "ne")],
    [("a + b", "add"), ("a - b", "sub")],
    [("a * b", "mul"), ("a / b", "div"), ("a % b", "mod")],
    [("-a", "neg")],
    [("v.x", "swizzle")],
]
OPERATOR_NOTES = (
    "Comparisons take two scalars, give a bool, and do not chain (`a < b < c` is a syntax error). `and`, `or`, `not` and "
    "`if` take bools. Arithmetic on a scalar and a vector repeats the scalar; two vectors must have "
    "the same width.")


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _families(ops: dict[str, OpDef]) -> dict[str, list[OpDef]]:
    """Public ops by family: families by name (so the order does not depend on which module was
    imported first), ops in the order their family module declares them."""
    out: dict[str, list[OpDef]] = {}
    for d in ops.values():
        out.setdefault(d.family, []).append(d)
    return dict(sorted(out.items()))


def _operator_text(row: list[tuple[str, str]]) -> str:
    """What a row of operators does: each op's text, where it says more than the syntax itself."""
    ops = all_ops()
    parts = []
    for syntax, name in row:
        d = ops[name]
        text = _one_line(d.summary)
        if text in (f"`{syntax}`.", ""):
            continue
        # A hidden core op's text starts with its syntax; a public op is also callable by name.
        parts.append(text if d.hidden else f"`{syntax}` is the `{name}` op: {text}")
    return " ".join(parts)


# The layer calls of texgraph/ops/image.py are not registry ops: each expands into ops listed above.
LAYERS_INTRO = ("Calls the compiler expands into the image ops above (`transform_uv`, `sample`, `over`, "
                "`blend`), so each piece keeps its one definition and both backends agree as they do.")


def _syntax(row: list[tuple[str, str]]) -> str:
    return ", ".join(syntax for syntax, _ in row)


def lookup(name: str) -> OpDef:
    """A public op by name, or a diagnostic with a did-you-mean hint."""
    ops = public_ops()
    if name not in ops:
        raise CompileError(Diagnostic(f"no op named '{name}'", None,
                                      hint=did_you_mean(name, ops) or "'texgraph ops' lists every op"))
    return ops[name]


# ------------------------------------------------------------------------------------------ text
def _indent(text: str, prefix: str) -> str:
    return "\n".join(prefix + line if line else "" for line in text.strip().splitlines())


def op_text(d: OpDef) -> str:
    """One op as plain text: signature, then its documentation indented."""
    return f"  {signature_text(d)}\n{_indent(d.doc, '      ')}"


def render_text(name: str | None = None) -> str:
    """The reference as plain text; with ``name``, just that op."""
    if name is not None:
        d = lookup(name)
        return f"{signature_text(d)}    [{d.family}]\n\n{_indent(d.doc, '  ')}\n"
    ops = public_ops()
    fams = _families(ops)
    out = [f"{len(ops)} ops in {len(fams)} families; 'texgraph ops NAME' shows one.", ""]
    for family, defs in fams.items():
        out.append(family)
        out.extend(op_text(d) for d in defs)
        out.append("")
    out.append("layers built on images")
    out.extend(f"  {c.signature}\n{_indent(c.doc, '      ')}" for c in LAYER_CALLS.values())
    out.append("")
    out.append("operators (loosest binding first)")
    for row in OPERATORS:
        text = _operator_text(row)
        out.append(f"  {_syntax(row)}" + (f"\n{_indent(text, '      ')}" if text else ""))
    out.append(f"{_indent(OPERATOR_NOTES, '  ')}\n")
    out.append("constructors")
    out.append("  " + ", ".join(f"{c}(...)" for c in BY_NAME if c in CONSTRUCTORS) +
               ", and (a, b, ...) for a vector of 2 to 4 components")
    out.append(f"      {_one_line(all_ops()['construct'].doc)} {_one_line(all_ops()['splat'].doc)}\n")
    out.append("built-in inputs")
    out.extend(f"  {n}: {t}\n{_indent(doc, '      ')}" for n, (t, doc) in INPUTS.items())
    out.append("\nconstants")
    out.extend(f"  {n} = {v!r}" for n, v in CONSTANTS.items())
    out.append("\nsignature types")
    out.extend(f"  {k}\n      {v}" for k, v in SIGNATURE_TYPES)
    return "\n".join(out) + "\n"


# -------------------------------------------------------------------------------------- markdown
def op_markdown(d: OpDef) -> str:
    """One op as a markdown section."""
    return f"### `{d.name}`\n\n```\n{signature_text(d)}\n```\n\n{d.doc.strip()}\n"


def _cell(text: str) -> str:
    return _one_line(text).replace("|", "\\|")


def render_markdown(name: str | None = None) -> str:
    """The reference as markdown (docs/ops.md); with ``name``, just that op."""
    if name is not None:
        return op_markdown(lookup(name))
    ops = public_ops()
    fams = _families(ops)
    out = ["# Op reference", "",
           f"Generated from the op registry by `{REGENERATE}`; do not edit by hand.", "",
           f"{len(ops)} ops in {len(fams)} families: " +
           ", ".join(f"[{f}](#{f})" for f in fams) + ". Also: [operators](#operators), "
           "[constructors](#constructors), [built-in inputs](#built-in-inputs), [constants](#constants) "
           "and [how to read a signature](#reading-signatures).", ""]
    out += ["## Reading signatures", "", "| in a signature | means |", "| --- | --- |"]
    out += [f"| `{_cell(k)}` | {_cell(v)} |" for k, v in SIGNATURE_TYPES]
    out += ["", "## Operators", "", "From loosest to tightest binding.", "", "| syntax | meaning |", "| --- | --- |"]
    out += [f"| {', '.join(f'`{_cell(x)}`' for x, _ in row)} | {_cell(_operator_text(row))} |" for row in OPERATORS]
    out += ["", OPERATOR_NOTES, ""]
    out += ["## Constructors", "",
            ", ".join(f"`{c}(...)`" for c in BY_NAME if c in CONSTRUCTORS) +
            ", and `(a, b, ...)` for a vector of 2 to 4 components. " +
            _one_line(all_ops()["construct"].doc) + " " + _one_line(all_ops()["splat"].doc), ""]
    out += ["## Built-in inputs", "", "| name | type | meaning |", "| --- | --- | --- |"]
    out += [f"| `{n}` | {t} | {_cell(doc)} |" for n, (t, doc) in INPUTS.items()]
    out += ["", "## Constants", "", "| name | value |", "| --- | --- |"]
    out += [f"| `{n}` | {v!r} |" for n, v in CONSTANTS.items()]
    for family, defs in fams.items():
        out += ["", f"## {family}", ""]
        out += [op_markdown(d) for d in defs]
    out += ["", "## Layers built on images", "", LAYERS_INTRO, ""]
    out += [f"### `{c.name}`\n\n```\n{c.signature}\n```\n\n{c.doc.strip()}\n" for c in LAYER_CALLS.values()]
    return "\n".join(out).rstrip("\n") + "\n"


DERIVATIVES_DOC = "docs/derivatives.md"
DERIVATIVES_BEGIN = "<!-- the rules table: `texgraph ops --format derivatives` writes it; do not edit by hand -->"
DERIVATIVES_END = "<!-- end of the rules table -->"


def derivative_table() -> str:
    """docs/derivatives.md's rules table, from each primitive's ``derivative_doc`` (ops whose rule
    reads alike share a row, in registry order) and one row for the composites."""
    order = ["core", "math", "noise", "pattern", "mapping", "image", "scene"]
    rows: dict[tuple[str, str, str], None] = {}
    for d in sorted(all_ops().values(), key=lambda d: (order.index(d.family) if d.family in order else len(order),
                                                         d.family, d.name)):
        if d.derivative_doc is not None and not d.is_composite:
            rows.setdefault(d.derivative_doc, None)
    composites = sorted(n for n, d in all_ops().items() if d.is_composite)
    lines = [DERIVATIVES_BEGIN, "", "| op | derivative | where it is not differentiable |", "|---|---|---|"]
    lines += [f"| {_cell(shown)} | {_cell(rule)} | {_cell(edge)} |" for shown, rule, edge in rows]
    lines.append(f"| the composites ({', '.join(f'`{n}`' for n in composites)}) | those of the primitives "
                 "they build (docs/architecture.md) | as those primitives' |")
    return "\n".join(lines + ["", DERIVATIVES_END]) + "\n"


def render(fmt: str = "text", name: str | None = None) -> str:
    """The reference in ``fmt`` ('text', 'markdown', or 'derivatives': the rules table of
    docs/derivatives.md)."""
    if fmt == "derivatives":
        return derivative_table()
    return render_markdown(name) if fmt == "markdown" else render_text(name)
