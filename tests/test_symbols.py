"""The symbol table resolution produces (texgraph/lang/symbols.py): definitions with their spans,
kinds and types, and each use of a name with the definition it refers to; the same table the
resolver looks names up in and the language server reads."""
from __future__ import annotations

from pathlib import Path

import pytest

from texgraph.diagnostics import CompileError, Span
from texgraph.lang.parse import parse_partial
from texgraph.lang.resolve import Resolver
from texgraph.lang.symbols import Definition, SymbolTable
from texgraph.lsp.analysis import Document
from texgraph.ops.registry import OpDef

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = sorted((ROOT / "examples").glob("*.tg"))

LIB = "fn twice(x: float) -> float {\n    return x * 2\n}\n"
MAIN = """\
import "lib.tg"
param gain: float = 2.0 in [0, 4]
let base = uv.x * gain
fn shade(q: vec2, k: float = 0.5) -> float {
    let d = length(q) * k
    return twice(d)
}
output o: float = shade(uv, k: gain) + base
"""


def resolved(text: str, file: str) -> tuple[SymbolTable, list]:
    """The symbol table of ``text`` (parsed as far as it parses) and the diagnostics of resolving it."""
    module, syntax = parse_partial(text, file)
    r = Resolver()
    try:
        r.resolve(module)
        found = []
    except CompileError as e:
        found = e.diagnostics
    return r.symbols, syntax + found


def position(text: str, marker: str, offset: int = 0) -> tuple[int, int]:
    """The 1-based (line, column) of ``marker`` (plus ``offset`` characters) in ``text``."""
    i = text.index(marker) + offset
    line = text.count("\n", 0, i) + 1
    return line, i - (text.rfind("\n", 0, i) + 1) + 1


def refers(table: SymbolTable, text: str, marker: str, offset: int = 0) -> Definition | None:
    """The definition the name at ``marker`` refers to (None if no name is recorded there)."""
    line, col = position(text, marker, offset)
    occ = next((o for o in table.occurrences if (o.span.line, o.span.col) == (line, col)), None)
    return occ.definition if occ is not None else None


def name_span(text: str, file: str, marker: str, length: int, offset: int = 0) -> Span:
    line, col = position(text, marker, offset)
    return Span(file, line, col, line, col + length)


@pytest.fixture
def main(tmp_path) -> tuple[SymbolTable, str]:
    (tmp_path / "lib.tg").write_text(LIB)
    file = str(tmp_path / "main.tg")
    table, diags = resolved(MAIN, file)
    assert diags == []
    return table, file


def test_each_use_refers_to_its_definition(main, tmp_path):
    table, file = main
    gain = refers(table, MAIN, "* gain", 2)
    assert (gain.kind, gain.type, gain.span) == ("param", "float", name_span(MAIN, file, "gain", 4))
    assert refers(table, MAIN, "gain) +") is gain  # in a call's argument, at the top level
    base = refers(table, MAIN, "+ base", 2)
    assert (base.kind, base.type, base.span) == ("let", "float", name_span(MAIN, file, "base =", 4))
    k = refers(table, MAIN, "* k", 2)
    assert (k.kind, k.type, k.owner, k.span) == ("fn_param", "float", "shade", name_span(MAIN, file, "k: float", 1))
    assert refers(table, MAIN, "k: gain") is k  # a keyword argument names the fn's parameter
    q = refers(table, MAIN, "length(q", 7)
    assert (q.kind, q.span) == ("fn_param", name_span(MAIN, file, "q: vec2", 1))
    d = refers(table, MAIN, "twice(d", 6)
    # A fn's local has the type the resolver's check of the fn gave it.
    assert (d.kind, d.type, d.owner, d.span) == ("fn_let", "float", "shade", name_span(MAIN, file, "d =", 1))
    shade = refers(table, MAIN, "shade(uv")
    assert (shade.kind, shade.type, shade.span) == ("fn", "float", name_span(MAIN, file, "shade", 5))


def test_imported_names_and_built_ins(main, tmp_path):
    table, file = main
    lib = str((tmp_path / "lib.tg").resolve())
    twice = refers(table, MAIN, "twice")
    assert (twice.kind, twice.span) == ("fn", Span(lib, 1, 4, 1, 9))
    imp = refers(table, MAIN, '"lib.tg"')
    assert (imp.kind, imp.name, imp.span) == ("import", "lib.tg", Span(lib, 1, 1, 1, 1))
    uv = refers(table, MAIN, "uv.x")
    assert (uv.kind, uv.type, uv.span) == ("input", "vec2", None)
    assert refers(table, MAIN, "uv, k") is uv  # one definition per built-in
    length = refers(table, MAIN, "length")
    assert length.kind == "op" and isinstance(length.decl, OpDef) and length.decl.name == "length"


def test_every_definition_is_an_occurrence_at_its_name(main):
    table, file = main
    defined = [(o.definition.name, o.definition.kind) for o in table.occurrences if o.is_definition]
    assert defined == [("lib.tg", "import"), ("gain", "param"), ("base", "let"), ("shade", "fn"), ("q", "fn_param"),
                       ("k", "fn_param"), ("d", "fn_let"), ("o", "output")]
    for o in table.occurrences:
        if o.is_definition and o.definition.kind != "import":
            assert o.span == o.definition.span


def test_an_unknown_name_refers_to_nothing(tmp_path):
    text = "let a = nope + 1\noutput o: float = a\n"
    table, diags = resolved(text, str(tmp_path / "u.tg"))
    assert [d.message for d in diags] == ["unknown name 'nope'"]
    assert refers(table, text, "nope") is None and table.lookup("nope") is None
    assert refers(table, text, "= a", 2).kind == "let"


def test_names_past_a_resolution_error_are_kept(tmp_path):
    # Resolving the output stops at 'missing'; the names after it are still recorded.
    text = "output o: float = sin(missing) + later * 2\nlet later = 1\n"
    table, diags = resolved(text, str(tmp_path / "e.tg"))
    assert [d.message for d in diags] == ["unknown name 'missing'"]
    assert refers(table, text, "sin").kind == "op"
    assert refers(table, text, "later *").kind == "let"


def test_text_that_does_not_parse_keeps_the_names_of_what_parses(tmp_path):
    text = "let a = (1 +\nlet b = 2\noutput o: float = b * 3\n"
    table, diags = resolved(text, str(tmp_path / "p.tg"))
    assert diags and refers(table, text, "b * 3").span.line == 2


def test_a_fn_body_sees_only_its_parameters_lets_and_built_ins(tmp_path):
    text = "let top = 1\nfn f(x: float) -> float {\n    return x + top\n}\noutput o: float = f(1)\n"
    table, diags = resolved(text, str(tmp_path / "f.tg"))
    assert refers(table, text, "top\n") is None  # the resolver agrees: 'top' is unknown in f
    assert [d.message for d in diags] == ["unknown name 'top'"] and "pass 'top' as an argument" in diags[0].hint
    assert refers(table, text, "x + top").kind == "fn_param"


def test_a_declaration_cannot_take_a_built_in_name(tmp_path):
    text = "let pi = 3\noutput o: float = pi\n"
    table, diags = resolved(text, str(tmp_path / "b.tg"))
    assert [d.message for d in diags] == ["'pi' is a built-in constant and cannot be redefined"]
    assert refers(table, text, "= pi", 2).kind == "constant"  # as the resolver reads it
    assert [o.definition.kind for o in table.occurrences if o.is_definition] == ["let", "output"]


def test_op_parameters_and_enum_choices(tmp_path):
    text = "let t = turbulence(position, octaves: 3, kind: abs)\noutput o: float = t\n"
    table, _ = resolved(text, str(tmp_path / "k.tg"))
    octaves = refers(table, text, "octaves")
    assert (octaves.kind, octaves.owner) == ("op_param", "turbulence")
    choice = refers(table, text, "abs")
    assert (choice.kind, choice.owner, choice.decl.name) == ("enum", "turbulence", "kind")


def test_a_texture_argument_names_a_top_level_texture_inside_a_fn():
    text = ('texture t: 2d = "textures/checker.png"\nfn look(p: vec2) -> color {\n    return sample(t, p).rgb\n}\n'
            "output o: color = look(uv)\n")
    table, diags = resolved(text, str(ROOT / "examples" / "look.tg"))
    assert diags == []
    t = refers(table, text, "t, p")
    assert (t.kind, t.span.line) == ("texture", 1)


def test_a_scene_declaration_calls_a_constructor_of_its_kind():
    text = ('camera c = perspective(eye: (0, 1, 4))\ntexture sky: 2d = "textures/globe.png"\n'
            "environment env = latlong(texture: sky)\nmaterial m = surface(albedo: #808080)\n"
            "object ball = sphere(material: m)\n")
    table, _ = resolved(text, str(ROOT / "examples" / "scene.tg"))
    latlong = refers(table, text, "latlong")  # an op too, but here the environment constructor
    assert (latlong.kind, latlong.type) == ("constructor", "environment")
    assert (refers(table, text, "texture: sky").kind, refers(table, text, "sky)").kind) == ("scene_param", "texture")
    assert refers(table, text, "m)").kind == "material"


def test_the_language_server_reads_the_resolvers_table(tmp_path):
    (tmp_path / "lib.tg").write_text(LIB)
    doc = Document(MAIN, str(tmp_path / "main.tg"))
    assert doc.table is doc.resolver.symbols and doc.occurrences is doc.table.occurrences
    line, col = position(MAIN, "* k", 2)
    assert doc.occurrence_at(line, col).definition is doc.table.fn_scope(doc.module.decls[3]).params["k"]


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_every_reference_in_the_examples_names_its_definition(path):
    """Property: each name the language server reports resolves to a definition of that name, and
    is among the references of that definition."""
    doc = Document(path.read_text(), str(path))
    assert doc.occurrences
    for o in doc.occurrences:
        if o.definition.kind == "import":
            continue
        assert doc.source(o.span) == o.definition.name, (o.span, o.definition)
        assert o.span in doc.references(o.span.line, o.span.col)
        d = o.definition.span
        if d is not None:
            assert doc.source(d) == o.definition.name, (d, o.definition)


def test_the_language_server_follows_the_compilers_scopes():
    """What the table knows beyond a name-by-name guess: a scene declaration's constructor (not the
    op of the same name), and a texture named inside a fn (the resolver reads the top level's)."""
    text = ('texture sky: 2d = "textures/globe.png"\nfn look(p: vec2) -> color {\n    return sample(sky, p).rgb\n}\n'
            "camera c = perspective(eye: (0, 1, 4))\nenvironment env = latlong(texture: sky)\n"
            "material m = surface(albedo: look(uv))\nobject ball = sphere(material: m)\n")
    doc = Document(text, str(ROOT / "examples" / "scope.tg"))
    hover = doc.hover(*position(text, "latlong"))
    assert "latlong(texture: texture" in hover.text and "environment constructor" in hover.text
    assert doc.references(*position(text, "sky")) == [name_span(text, doc.file, marker, 3) for marker in
                                                     ("sky:", "sky, p", "sky)")]
