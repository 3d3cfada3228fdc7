"""The op reference (texgraph/opsdoc.py) and docs/ops.md, which must be what the generator makes now."""
from __future__ import annotations

from pathlib import Path

import pytest

from texgraph import opsdoc
from texgraph.diagnostics import CompileError
from texgraph.inputs import INPUTS
from texgraph.lang.resolve import CONSTANTS, signature_text
from texgraph.ops.registry import public_ops

DOC = Path(__file__).resolve().parents[1] / "docs" / "ops.md"


def test_docs_ops_md_is_current():
    expected = opsdoc.render_markdown()
    current = DOC.read_text(encoding="utf-8") if DOC.exists() else ""
    assert current == expected, (f"docs/ops.md is out of date with the op registry; regenerate it with\n"
                                 f"    {opsdoc.REGENERATE}")


@pytest.mark.parametrize("fmt", ["text", "markdown"])
def test_every_public_op_with_signature_and_doc(fmt):
    text = opsdoc.render(fmt)
    for d in public_ops().values():
        assert signature_text(d) in text, d.name
        assert d.summary.split("\n")[0][:40] in text.replace("\n", " "), d.name
    for name in INPUTS:
        assert f"{name}" in text
    for name, value in CONSTANTS.items():
        assert f"{value!r}" in text and name in text
    for syntax in ("if cond then a else b", "a or b", "a and b", "not a", "a <= b", "a % b", "-a", "v.x"):
        assert syntax in text, syntax
    for ctor in ("vec2(...)", "color(...)", "rgba(...)"):
        assert ctor in text


def test_families_are_sorted_and_group_their_ops():
    text = opsdoc.render_markdown()
    families = sorted({d.family for d in public_ops().values()})
    heads = [text.index(f"\n## {f}\n") for f in families]
    assert heads == sorted(heads)  # by name, whatever order the family modules were imported in
    for d in public_ops().values():
        pos = text.index(f"### `{d.name}`")
        assert text[text.rindex("\n## ", 0, pos):].startswith(f"\n## {d.family}\n"), d.name


def test_hidden_ops_are_not_listed_by_name():
    text = opsdoc.render_markdown()
    assert "### `splat`" not in text and "### `add`" not in text


def test_one_op():
    text = opsdoc.render("text", "mix")
    assert text.startswith("mix(a: T, b: T, t: T) -> T    [math]")
    assert opsdoc.render("markdown", "mix").startswith("### `mix`\n")


def test_unknown_op_has_a_hint():
    with pytest.raises(CompileError) as e:
        opsdoc.render("text", "smoothstp")
    assert e.value.diagnostics[0].message == "no op named 'smoothstp'"
    assert e.value.diagnostics[0].hint == "did you mean 'smoothstep'?"


def test_docs_derivatives_md_holds_the_generated_rules_table():
    from texgraph.opsdoc import DERIVATIVES_BEGIN, DERIVATIVES_END, derivative_table

    text = (Path(__file__).resolve().parents[1] / "docs" / "derivatives.md").read_text(encoding="utf-8")
    start, end = text.index(DERIVATIVES_BEGIN), text.index(DERIVATIVES_END) + len(DERIVATIVES_END) + 1
    assert text[start:end] == derivative_table(), "regenerate it: texgraph ops --format derivatives"


# Internal ops with no syntax of their own, whose rules the table need not show (the derive pass
# lowers dx, dy and filterwidth; the others are built by rules, the scene pass or the resolver).
UNSHOWN = {"const", "input", "param", "to_float", "dx", "dy", "filterwidth", "select_lt", "perlin_gradient",
           "value_noise_gradient", "gradient_noise_gradient", "effect", "region"}


def test_every_primitive_states_its_derivative_rule_for_the_table():
    from texgraph.ops.registry import all_ops

    missing = [n for n, o in all_ops().items() if not o.is_composite and o.derivative_doc is None and n not in UNSHOWN]
    assert not missing, f"give these ops derivative_doc=(shown, rule, edge): {missing}"
    documented = [n for n in UNSHOWN if all_ops()[n].derivative_doc is not None]
    assert not documented, documented  # (then they belong in the table: drop them from UNSHOWN)
