"""AST to IR: names, imports, params, types and calls are checked, and the typed DAG is built.

This module is the driver: :func:`resolve` and the :class:`Resolver`, which walks the
declarations and their expressions and gives each its node.  Its parts, one job each:

- :mod:`.symbols`: the symbol table, what each name means (scopes, definitions, each use);
- :mod:`.imports`: imported files, read and parsed once, and the fns they bring;
- :mod:`.texture_decls`: texture declarations, checked and loaded;
- :mod:`.coerce`: the type rules (promotion, declared types, constructors, swizzles, op signatures);
- :mod:`.binding`: call arguments bound to an op's or a fn's parameters, defaults, enum choices;
- :mod:`.inline`: fns inlined at each call, and checked once on their own.

Top-level bindings are order-independent (a binding may use one declared below it), so names are
resolved on demand with a stack that detects cycles.  Every mistake becomes a diagnostic with a
place; independent declarations keep being checked after one fails, so a run reports as many
errors as it can.  The scene declarations (:mod:`.scene`) and the layer calls (:mod:`.layers`)
use the resolver's services below; the language server reads :attr:`Resolver.symbols`.
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Callable

from ..diagnostics import SOURCES, CompileError, Diagnostic, Span, did_you_mean
from ..inputs import INPUTS
from ..io.color import decode_hex
from ..io.inputs import read_file
from ..ir import Graph, ParamInfo, TextureInfo
from ..ops.registry import public_ops
from ..ops.registry import get as get_op  # operators lower to internal (hidden) ops
from ..passes.fold import constant_value
from ..scene.model import channel_output
from ..types import BOOL, BY_NAME, COLOR, FLOAT, INT, RGBA, Type
from . import ast
from .binding import bind, call_op, fn_arguments, signature_text
from .coerce import apply, as_declared, coerce, construct, expect_bool, swizzle
from .imports import Imports
from .inline import Inliner, Limit, Poisoned, Scope
from .layers import LAYER_CALLS, LayerCall
from .parse import keywords, recursion_headroom
from .scene import SceneDeclarer
from .symbols import CONSTANTS, CONSTRUCTORS, SymbolTable
from .texture_decls import declare_texture

__all__ = ["CONSTANTS", "CONSTRUCTORS", "MAX_CHAIN", "Resolver", "resolve", "signature_text"]

BINARY_OPS = {"+": "add", "-": "sub", "*": "mul", "/": "div", "%": "mod", "<": "lt", "<=": "le",
              ">": "gt", ">=": "ge", "==": "eq", "!=": "ne", "and": "and", "or": "or"}
# How deeply definitions may nest while they are resolved: a binding using a binding using ...,
# a fn calling a fn calling ... (each resolved recursively).  Deeper is a diagnostic at the use
# that goes past it, well before Python's stack (room for expressions nested MAX_NESTING deep
# within them is not guaranteed: that rarer case still ends in "definitions nest too deeply").
MAX_CHAIN = 1000
# The most IR nodes resolving may build: MAX_NODES, and NODES_PER_CHAR more per character of the
# file and its imports.  fns are inlined at every call, so a few lines of fns each calling the one
# before twice would otherwise expand to billions of nodes; this keeps the graph linear in the input.
MAX_NODES = 100_000
NODES_PER_CHAR = 10


class Resolver:
    """Resolves one module into :attr:`graph`.  After :meth:`resolve`, whether or not it raised,
    :attr:`symbols` holds every definition and name use of the module."""

    def __init__(self) -> None:
        self.graph = Graph()
        self.diags: list[Diagnostic] = []
        self.ops = public_ops()
        self.symbols = SymbolTable(self.ops)
        self.decls: dict[str, ast.Decl] = self.symbols.declared  # the top-level values, by name
        self.memo: dict[str, int] = {}  # the node of each top-level value resolved
        self.poisoned: set[str] = set()  # names whose definition failed: their uses fail quietly
        self.active: list[tuple[str, Span]] = []  # the top-level values being resolved, and their uses
        self.imports = Imports(self.diags, read_file)
        self.inliner = Inliner(self)
        self.max_nodes = MAX_NODES  # raised by the size of the input in resolve()

    # ------------------------------------------------------------------ entry
    def resolve(self, module: ast.Module) -> Graph:
        """Check ``module`` and build its graph (raises CompileError with every diagnostic found)."""
        self.graph.source = module.path
        root_fns = self.imports.load(module, [Path(module.path).resolve()])
        chars = len(SOURCES.texts.get(module.path, "")) + \
            sum(len(SOURCES.texts.get(m.module.path, "")) for m in self.imports.modules.values())
        self.max_nodes = MAX_NODES + NODES_PER_CHAR * chars
        self.symbols.declare(module, root_fns, self.diags)
        self.poisoned |= self.symbols.rejected
        self.inliner.bad_fns |= self.symbols.rejected_fns
        self.symbols.index(module)
        try:
            return self._resolve_declarations(module)
        finally:
            self._record_types()

    def _resolve_declarations(self, module: ast.Module) -> Graph:
        for d in module.decls:
            if isinstance(d, (ast.Param, ast.Let, ast.Output)) and self.decls.get(d.name) is d:
                self._guard(lambda d=d: self._global(d.name, d.name_span), d.name_span)
            elif isinstance(d, ast.Fn) and self.symbols.fns.get(d.name) is d:
                self._guard(lambda d=d: self.inliner.check(d), d.name_span)
            elif isinstance(d, ast.Texture) and self.decls.get(d.name) is d:
                self._guard(lambda d=d: self.texture(d.name), d.name_span)
        scene_decls = [d for d in module.decls if isinstance(d, ast.SceneDecl) and self.decls.get(d.name) is d]
        if scene_decls:
            try:
                self.graph.scene = SceneDeclarer(self).declare(scene_decls)
            except CompileError as e:
                self.diags.extend(e.diagnostics)
        outputs = [d for d in module.decls if isinstance(d, ast.Output)]
        # A file of fns alone is a library for others to import: it checks clean, and the
        # commands that render or compile it say there is nothing to do.
        library = any(isinstance(d, ast.Fn) for d in module.decls)
        if not outputs and not scene_decls and not library and not any(d.severity == "error" for d in self.diags):
            self.diags.append(Diagnostic("the file declares no output", Span.point(module.path),
                                         hint="add one, e.g. 'output albedo: color = #808080'"))
        for o in outputs:
            if o.name in self.memo:
                self.graph.outputs[o.name] = self.memo[o.name]
                self.graph.output_spans[o.name] = o.name_span
        if any(d.severity == "error" for d in self.diags):
            raise CompileError(_unique(self.diags))  # warnings found so far ride along
        self.graph.warnings = _unique(self.diags)
        self.graph.imports = sorted(str(p) for p in self.imports.modules)
        return self.graph

    def _record_types(self) -> None:
        """The types of the top-level values resolved, into their definitions in the symbol table."""
        for name, d in self.decls.items():
            if name in self.memo:
                self.symbols.definition_of(d).type = self.t(self.memo[name]).name

    def _guard(self, fn: Callable[[], object], span: Span) -> None:
        try:
            fn()
        except Limit as e:
            self.diags.extend(e.diagnostics)
            raise CompileError(_unique(self.diags)) from None
        except CompileError as e:
            self.diags.extend(e.diagnostics)
        except RecursionError:
            # A chain of thousands of bindings (or fns) each using the next.  Stop here: every later
            # declaration of the chain would walk it again.
            self.diags.append(Diagnostic("definitions nest too deeply to compile", span,
                                         hint="a chain of bindings each using the next, or of fns "
                                              "each calling the next, is too long; shorten it"))
            raise CompileError(_unique(self.diags)) from None

    # ------------------------------------------------------------------ globals
    def _global(self, name: str, use: Span) -> int:
        if name in self.memo:
            return self.memo[name]
        if name in self.poisoned:
            raise Poisoned()
        d = self.decls[name]
        if isinstance(d, ast.SceneDecl):
            raise CompileError(Diagnostic(f"'{name}' is a scene {d.kind}, not a value", use))
        if isinstance(d, ast.Texture):
            raise CompileError(Diagnostic(f"'{name}' is a texture, not a value", use,
                                          hint=f"sample it, e.g. 'sample({name}, uv)'"))
        if any(n == name for n, _ in self.active):
            i = [n for n, _ in self.active].index(name)
            chain = " -> ".join([n for n, _ in self.active[i:]] + [name])
            first = self.decls[self.active[i][0]]
            self.poisoned.update(n for n, _ in self.active[i:])
            raise CompileError(Diagnostic(f"cycle between bindings: {chain}", first.name_span,
                                          hint="a binding cannot depend on itself"))
        self.check_depth(use)
        self.active.append((name, use))
        try:
            if isinstance(d, ast.Param):
                nid = self._param(d)
            else:
                nid = self.expr(d.value, None)
                if d.type is not None:
                    nid = self.declared(nid, d.type, d.value.span,
                                        "output" if isinstance(d, ast.Output) else "binding", d.name)
        except (CompileError, Poisoned):
            self.poisoned.add(name)
            raise
        finally:
            self.active.pop()
        self.memo[name] = nid
        return nid

    def check_depth(self, span: Span, local: int = 0) -> None:
        """A diagnostic at ``span`` when one more definition would nest past MAX_CHAIN (``local``:
        the lets of an inlined call being resolved)."""
        if len(self.active) + len(self.inliner.fn_stack) + local >= MAX_CHAIN + 1:
            raise Limit(Diagnostic(f"definitions nest more than {MAX_CHAIN} deep here", span,
                                   hint="a chain of bindings each using the next, or of fns "
                                        "each calling the next, is too long; shorten it"))

    def declared(self, nid: int, tref: ast.TypeRef, span: Span, what: str, name: str) -> int:
        """``nid`` as the declared type ``tref`` of the binding or output ``name`` (``what``)."""
        t = BY_NAME[tref.name]
        if what == "output" and not t.is_float:
            raise CompileError(Diagnostic(f"output '{name}' is {t}, but outputs are float types", tref.span,
                                          hint="use float, vec2, vec3, vec4, color or rgba; "
                                               "'if b then 1 else 0' turns a bool into a float"))
        return self.as_declared(nid, t, span, f"{what} '{name}' is declared {t}")

    def _param(self, d: ast.Param) -> int:
        if d.name in self.memo:
            return self.memo[d.name]
        t = BY_NAME[d.type.name]
        default = self.constant(d.default, t, f"the default of param '{d.name}'")
        rng = None
        if d.range is not None:
            lo = self.constant(d.range[0], FLOAT, "a range bound")[0]
            hi = self.constant(d.range[1], FLOAT, "a range bound")[0]
            if lo > hi:
                raise CompileError(Diagnostic(f"empty range [{lo:g}, {hi:g}]", d.range[0].span))
            if t.base == "b":
                raise CompileError(Diagnostic("a bool param has no range", d.range[0].span))
            rng = (lo, hi)
            bad = [v for v in default if not lo <= v <= hi]
            if bad:
                raise CompileError(Diagnostic(f"the default {bad[0]:g} of '{d.name}' is outside its range "
                                              f"[{lo:g}, {hi:g}]", d.default.span))
        self.graph.params[d.name] = ParamInfo(d.name, t, default, rng, d.name_span)
        nid = self.graph.add("param", (), t, d.name_span, name=d.name)
        self.memo[d.name] = nid
        return nid

    def texture(self, name: str) -> TextureInfo:
        """The texture declared as ``name``, loaded on first use (a bad image is a diagnostic at
        its declaration)."""
        if name in self.graph.textures:
            return self.graph.textures[name]
        if name in self.poisoned:
            raise Poisoned()
        try:
            info = declare_texture(self.decls[name], self.ops["sample"], self.diags)
        except CompileError:
            self.poisoned.add(name)
            raise
        self.graph.textures[name] = info
        return info

    # ------------------------------------------------------------------ names in expressions
    def _lookup(self, e: ast.Name, scope: Scope | None) -> int:
        name = e.name
        d = self.symbols.lookup(name, scope.names if scope is not None else None)
        if d is not None:
            if d.kind == "fn_param":
                return scope.values[name]
            if d.kind == "fn_let":
                return self.inliner.local(scope, name, e.span)
            if d.kind == "input":
                return self.graph.add("input", (), INPUTS[name][0], e.span, name=name)
            if d.kind == "constant":
                return self.graph.add("const", (), FLOAT, e.span, value=(CONSTANTS[name],))
            return self._global(name, e.span)
        visible = set(INPUTS) | set(CONSTANTS)
        visible |= set(scope.values) | set(scope.lets) if scope else set(self.decls)
        hint = did_you_mean(name, visible)
        if name in keywords():
            hint = f"'{name}' is a keyword, not a name"
        elif name in self.symbols.fns or name in self.ops:
            hint = f"'{name}' is a function: call it, '{name}(...)'"
        elif scope is not None and name in self.decls:
            hint = f"a fn sees only its parameters, its lets and built-in inputs; pass '{name}' as an argument"
        raise CompileError(Diagnostic(f"unknown name '{name}'", e.span, hint=hint))

    # ------------------------------------------------------------------ expressions
    def t(self, nid: int) -> Type:
        """The type of node ``nid``."""
        return self.graph.nodes[nid].type

    def expr(self, e: ast.Expr, scope: Scope | None) -> int:
        """The node of expression ``e``, written at the top level (``scope`` None) or in an inlined fn."""
        g = self.graph
        if isinstance(e, ast.Number):
            if e.is_int:
                # The length first: int() refuses text of more than 4300 digits.
                value = int(e.text) if len(e.text.lstrip("0")) <= 10 else 2**31
                if value > 2**31 - 1:
                    raise CompileError(Diagnostic(f"integer {e.text} does not fit in 32 bits", e.span,
                                                  hint="write it as a float: add '.0'"))
                return g.add("const", (), INT, e.span, value=(value,))
            value = float(e.text)
            if not math.isfinite(value) or abs(value) > 3.4028234e38:
                raise CompileError(Diagnostic(f"number {e.text} is too large for a float", e.span))
            return g.add("const", (), FLOAT, e.span, value=(value,))
        if isinstance(e, ast.HexColor):
            try:
                value = decode_hex(e.text)
            except ValueError:
                raise CompileError(Diagnostic(f"malformed colour '{e.text}'", e.span,
                                              hint="colours are #rgb, #rgba, #rrggbb or #rrggbbaa")) from None
            return g.add("const", (), COLOR if len(value) == 3 else RGBA, e.span, value=value)
        if isinstance(e, ast.Bool):
            return g.add("const", (), BOOL, e.span, value=(e.value,))
        if isinstance(e, ast.Name):
            return self._lookup(e, scope)
        if isinstance(e, ast.Vector):
            parts = [self.expr(x, scope) for x in e.items]
            return construct(g, parts, [x.span for x in e.items], None, e.span)
        if isinstance(e, ast.ListExpr):
            raise CompileError(Diagnostic("a list is only allowed as the stops of a ramp", e.span))
        if isinstance(e, ast.Swizzle):
            return swizzle(g, self.expr(e.base, scope), e)
        if isinstance(e, ast.Unary):
            a = self.expr(e.operand, scope)
            if e.op == "not":
                return g.add("not", (expect_bool(g, a, e.operand.span, "'not'"),), BOOL, e.span)
            return apply(g, get_op("neg"), [a], [e.operand.span], e.span, "'-'")
        if isinstance(e, ast.Binary):
            a, b = self.expr(e.left, scope), self.expr(e.right, scope)
            name = BINARY_OPS[e.op]
            if e.op in ("and", "or"):
                a = expect_bool(g, a, e.left.span, f"'{e.op}'")
                b = expect_bool(g, b, e.right.span, f"'{e.op}'")
                return g.add(name, (a, b), BOOL, e.span)
            return apply(g, get_op(name), [a, b], [e.left.span, e.right.span], e.span, f"'{e.op}'")
        if isinstance(e, ast.Select):
            c = expect_bool(g, self.expr(e.cond, scope), e.cond.span, "'if'")
            a, b = self.expr(e.then, scope), self.expr(e.otherwise, scope)
            return apply(g, get_op("select"), [c, a, b], [e.cond.span, e.then.span, e.otherwise.span],
                         e.span, "'if ... then ... else'")
        if isinstance(e, ast.Call):
            return self._call(e, scope)
        if isinstance(e, ast.String):
            raise CompileError(Diagnostic("a string is not a value", e.span,
                                          hint="strings name files: in 'import', 'texture' and mesh(...)"))
        raise AssertionError(f"unhandled expression {e!r}")  # pragma: no cover

    # ------------------------------------------------------------------ calls
    def _call(self, e: ast.Call, scope: Scope | None) -> int:
        name = e.callee
        callee = self.symbols.callee(name)
        if callee is not None and callee.kind == "constructor":
            if e.kwargs:
                raise CompileError(Diagnostic(f"{name}(...) takes no keyword arguments", e.kwargs[0].span))
            if not e.args:
                raise CompileError(Diagnostic(f"{name}(...) needs at least one component", e.span))
            parts = [self.expr(a, scope) for a in e.args]
            return construct(self.graph, parts, [a.span for a in e.args], BY_NAME[name], e.span)
        if name in ("int", "bool"):
            raise CompileError(Diagnostic(f"there is no {name}(...) conversion", e.callee_span,
                                          hint="use floor() for whole numbers, a comparison for a bool"))
        if callee is not None:
            if callee.kind == "fn":
                return self._inline(callee.decl, fn_arguments(self, callee.decl, e, scope), e.span)
            if callee.kind == "op":
                return call_op(self, callee.decl, e, scope)
            return self._call_layer(callee.decl, e, scope)
        if name in self.inliner.bad_fns or name in self.imports.unparsed_fns:
            raise Poisoned()  # reported already (a rejected fn, or one whose file did not parse)
        hint = did_you_mean(name, list(self.ops) + list(LAYER_CALLS) + list(self.symbols.fns) + sorted(CONSTRUCTORS))
        is_value = name in INPUTS or name in CONSTANTS or \
            (name in scope.values or name in scope.lets if scope else name in self.decls)
        if is_value:
            hint = f"'{name}' is a value, not a function"
        raise CompileError(Diagnostic(f"unknown op '{name}'", e.callee_span,
                                      hint=hint or "'texgraph ops' lists every op"))

    def _inline(self, f: ast.Fn, args: list[int], call_span: Span) -> int:
        """Every inlining of a fn goes through here (its calls and its check)."""
        return self.inliner.inline(f, args, call_span)

    def _call_layer(self, c: LayerCall, e: ast.Call, scope: Scope | None) -> int:
        """A layer op written as registered ops (texgraph/ops/image.py): its arguments bound, expanded."""
        return c.expand(self, bind(e, list(c.params), set(c.required), c.signature), e, scope)

    # ------------------------------------------------------------------ services (scene, layers, binding)
    def constant(self, e: ast.Expr, t: Type, what: str) -> tuple:
        """The value of ``e`` (written at the top level) as a constant of type ``t``; ``what`` names it."""
        nid = self.coerce(self.expr(e, None), t, e.span, f"{what} must be {t}")
        value = constant_value(self.graph, nid)
        if value is None:
            raise CompileError(Diagnostic(f"{what} must be a constant", e.span,
                                          hint="use literals and ops of literals, not params or inputs"))
        return value

    def coerce(self, nid: int, target: Type, span: Span, context: str) -> int:
        """Convert node ``nid`` to ``target`` by the promotion rules, or report a type mismatch."""
        return coerce(self.graph, nid, target, span, context)

    def as_declared(self, nid: int, t: Type, span: Span, context: str) -> int:
        """``coerce`` to a declared type (of a binding, an output, a fn parameter or result)."""
        return as_declared(self.graph, nid, t, span, context)

    def apply(self, name: str, args: list[int], spans: list[Span], span: Span, what: str, *,
              attrs: dict | None = None) -> int:
        """The registered op ``name`` of resolved ``args`` (a composite's step); ``what`` names the call."""
        return apply(self.graph, self.ops[name], args, spans, span, what, attrs=attrs)

    def check_texture_arg(self, callee: str, pname: str, a: ast.Expr) -> None:
        """Argument ``a`` for the texture parameter ``pname`` of ``callee`` names a declared texture."""
        if not (isinstance(a, ast.Name) and isinstance(self.decls.get(a.name), ast.Texture)):
            got = f"'{a.name}'" if isinstance(a, ast.Name) else "an expression"
            raise CompileError(Diagnostic(f"'{pname}' of '{callee}' is the name of a texture; got {got}", a.span,
                                          hint="declare one: texture name: 2d = \"file.png\""))

    def texture_kind(self, a: ast.Name) -> str:
        """The kind of the texture named by the (checked) argument ``a``."""
        return self.texture(a.name).texture.kind

    def texture_for_scene(self, name: str, span: Span, kind: str, what: str) -> TextureInfo:
        """The texture ``name`` that a scene declaration (an environment) reads, of ``kind``."""
        d = self.decls.get(name)
        if not isinstance(d, ast.Texture):
            textures_declared = [n for n, x in self.decls.items() if isinstance(x, ast.Texture)]
            raise CompileError(Diagnostic(f"unknown texture '{name}'", span,
                                          hint=did_you_mean(name, textures_declared) or
                                          f"declare it, e.g. 'texture {name}: {kind} = \"...\"'"))
        info = self.texture(name)
        if info.texture.kind != kind:
            raise CompileError(Diagnostic(f"{what} needs a {kind} texture; '{name}' is {info.texture.kind}",
                                          span, notes=[("declared here", d.name_span)]))
        return info

    def reads_input(self, material, name: str) -> bool:
        """Whether any channel of ``material`` (already resolved) reads the built-in input ``name``."""
        roots = [self.graph.outputs[channel_output(material.name, c)] for c in material.channels
                 if channel_output(material.name, c) in self.graph.outputs]
        return any(self.graph.nodes[n].op == "input" and self.graph.nodes[n].attr("name") == name
                   for n in self.graph.reachable(roots))

    # ------------------------------------------------------------------ editor queries
    def type_of(self, e: ast.Expr, fn: ast.Fn | None = None) -> Type | None:
        """The type of expression ``e`` written at the top level, or in the body of ``fn`` (its
        parameters standing for values of their declared types); None where it does not check.
        For the language server (hover, completion), after :meth:`resolve`; adds nodes to the graph."""
        return self._types_in([e], fn)[0]

    def local_types(self, fn: ast.Fn) -> dict[str, Type]:
        """The types of the lets of ``fn`` that check (see :meth:`type_of`); each is also recorded
        on the let's definition in :attr:`symbols`."""
        types = self._types_in([ast.Name(let.name_span, let.name) for let in fn.lets], fn)
        return {let.name: t for let, t in zip(fn.lets, types) if t is not None}

    def _types_in(self, exprs: list[ast.Expr], fn: ast.Fn | None) -> list[Type | None]:
        scope = None
        if fn is not None:
            values = {p.name: self.graph.add("param", (), BY_NAME[p.type.name], p.name_span,
                                             name=f"<{fn.name}.{p.name}>") for p in fn.params}
            scope = Scope(fn, self.symbols.fn_scope(fn), values, {let.name: let for let in fn.lets})
        out: list[Type | None] = []
        for e in exprs:
            try:
                out.append(self.t(self.expr(e, scope)))
            except (CompileError, Poisoned, RecursionError):
                out.append(None)
        return out


def _unique(diags: list[Diagnostic]) -> list[Diagnostic]:
    """Diagnostics without repeats (a fn body checked on its own and again at a call)."""
    seen: set[tuple] = set()
    out = []
    for d in diags:
        key = (d.message, d.span)
        if key not in seen:
            seen.add(key)
            out.append(d)
    return out


def resolve(module: ast.Module) -> Graph:
    """Check a parsed module and build its IR (raises CompileError with every diagnostic found)."""
    with recursion_headroom():
        return Resolver().resolve(module)
