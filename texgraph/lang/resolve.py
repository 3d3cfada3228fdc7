"""AST to IR: names, imports, params, types and calls are checked, and the typed DAG is built.

Top-level bindings are order-independent (a binding may use one declared below it), so names are
resolved on demand with a stack that detects cycles.  User functions (``fn``) are inlined at each
call.  Every mistake becomes a diagnostic with a place; independent declarations keep being checked
after one fails, so a run reports as many errors as it can.
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path

from ..diagnostics import SOURCES, CompileError, Diagnostic, Span, did_you_mean
from ..inputs import INPUTS
from ..io.color import decode_hex
from ..io.inputs import InputError, read_file
from .. import textures
from ..ir import Graph, ParamInfo, TextureInfo, TextureRef
from ..ops.image import COORD_WIDTH, wrap_modes
from ..ops.registry import OpDef, OpParam, public_ops
from ..ops.registry import get as get_op  # operators lower to internal (hidden) ops
from ..passes.fold import constant_value
from ..scene.model import channel_output
from ..types import BOOL, BY_NAME, COLOR, FLOAT, INT, RGBA, VEC3, Type, can_convert, float_type, join, same_shape
from . import ast
from .layers import LAYER_CALLS, LayerCall
from .parse import decode_source, keywords, parse_text, recursion_headroom
from .scene import SceneDeclarer

CONSTANTS = {"pi": math.pi, "tau": 2 * math.pi}
# Settings of a texture declaration that are defaults of 'sample'.
TEXTURE_DEFAULTS = ("wrap", "filter", "mip")
SWIZZLE_SETS = ("xyzw", "rgba")
BINARY_OPS = {"+": "add", "-": "sub", "*": "mul", "/": "div", "%": "mod", "<": "lt", "<=": "le",
              ">": "gt", ">=": "ge", "==": "eq", "!=": "ne", "and": "and", "or": "or"}
CONSTRUCTORS = {"float", "vec2", "vec3", "vec4", "color", "rgba"}
# Longest name: mangled into GLSL (``tg_frag_<name>``), a name must stay well inside the limits of
# GLSL tools and drivers (ESSL: 1024 characters; moderngl reads uniform names into 256 bytes).
MAX_NAME = 64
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


class _Poisoned(CompileError):
    """A name whose definition already failed: its users fail quietly (no cascade of errors).

    A CompileError without diagnostics, so that code outside the resolver that catches
    CompileError around its calls into it (scene declarations, composites) lets it go quietly too,
    instead of it escaping as an internal exception."""

    def __init__(self) -> None:
        super().__init__([])


class _Limit(CompileError):
    """Definitions nest past MAX_CHAIN, or the graph grows past its size limit: reported once,
    and resolution stops (every later declaration of the chain would walk it again; the graph
    stays too large)."""


@dataclass
class _Scope:
    """Local names of an inlined ``fn`` call (params bound to nodes, lets resolved on demand)."""

    fn: ast.Fn
    values: dict[str, int]
    lets: dict[str, ast.Let]
    memo: dict[str, int] = field(default_factory=dict)
    active: list[str] = field(default_factory=list)


@dataclass
class _ModuleInfo:
    module: ast.Module
    fns: dict[str, ast.Fn]


class Resolver:
    def __init__(self) -> None:
        self.graph = Graph()
        self.diags: list[Diagnostic] = []
        self.decls: dict[str, ast.Decl] = {}
        self.memo: dict[str, int] = {}
        self.poisoned: set[str] = set()
        self.active: list[tuple[str, Span]] = []
        self.fns: dict[str, ast.Fn] = {}
        self.fn_stack: list[str] = []
        self.bad_fns: set[str] = set()  # fns whose body failed: calls to them fail quietly
        # fns whose check passed; while another fn is checked, a call to one of them stands for its
        # result (its declared type) instead of inlining it again, so checking is linear in the
        # fns' sizes (a chain of fns each calling the previous was quadratic)
        self.checked_fns: set[str] = set()
        self.checking = False
        self.unparsed_fns: set[str] = set()  # fns of imported files that failed to parse
        self.modules: dict[Path, _ModuleInfo] = {}
        self.ops = public_ops()
        self.max_nodes = MAX_NODES  # raised by the size of the input in resolve()

    # ------------------------------------------------------------------ entry
    def resolve(self, module: ast.Module) -> Graph:
        self.graph.source = module.path
        root_fns = self._load_imports(module, [Path(module.path).resolve()])
        chars = len(SOURCES.texts.get(module.path, "")) + \
            sum(len(SOURCES.texts.get(m.module.path, "")) for m in self.modules.values())
        self.max_nodes = MAX_NODES + NODES_PER_CHAR * chars
        self._collect(module, root_fns)
        for d in module.decls:
            if isinstance(d, (ast.Param, ast.Let, ast.Output)) and self.decls.get(d.name) is d:
                self._guard(lambda d=d: self._global(d.name, d.name_span), d.name_span)
            elif isinstance(d, ast.Fn) and self.fns.get(d.name) is d:
                self._guard(lambda d=d: self._check_fn(d), d.name_span)
            elif isinstance(d, ast.Texture) and self.decls.get(d.name) is d:
                self._guard(lambda d=d: self._texture(d.name), d.name_span)
        scene_decls = [d for d in module.decls if isinstance(d, ast.SceneDecl) and self.decls.get(d.name) is d]
        if scene_decls:
            try:
                self.graph.scene = SceneDeclarer(self).declare(scene_decls)
            except CompileError as e:
                self.diags.extend(e.diagnostics)
        outputs = [d for d in module.decls if isinstance(d, ast.Output)]
        if not outputs and not scene_decls and not any(d.severity == "error" for d in self.diags):
            self.diags.append(Diagnostic("the file declares no output", Span.point(module.path),
                                         hint="add one, e.g. 'output albedo: color = #808080'"))
        for o in outputs:
            if o.name in self.memo:
                self.graph.outputs[o.name] = self.memo[o.name]
                self.graph.output_spans[o.name] = o.name_span
        if any(d.severity == "error" for d in self.diags):
            raise CompileError(_unique(self.diags))  # warnings found so far ride along
        self.graph.warnings = _unique(self.diags)
        self.graph.imports = sorted(str(p) for p in self.modules)
        return self.graph

    def _guard(self, fn, span: Span) -> None:
        try:
            fn()
        except _Limit as e:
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

    # ------------------------------------------------------------------ imports and declarations
    def _load_imports(self, module: ast.Module, stack: list[Path]) -> dict[str, ast.Fn]:
        """The fns a module can call: its own and those of every file it imports (transitively)."""
        fns: dict[str, ast.Fn] = {}
        base = Path(module.path).resolve().parent
        for d in module.decls:
            if not isinstance(d, ast.Import):
                continue
            target = (base / d.path).resolve()
            if target in stack:
                chain = " -> ".join(p.name for p in stack[stack.index(target):] + [target])
                self.diags.append(Diagnostic(f"import cycle: {chain}", d.name_span))
                continue
            if target not in self.modules:
                try:
                    data = read_file(target)  # a regular file within the input limit, read once
                except InputError as e:
                    self.diags.append(Diagnostic(f"cannot find imported file '{d.path}'" if e.missing else
                                                 f"cannot import '{d.path}': {e.message}", d.name_span,
                                                 hint=f"imports are relative to {base}" if e.missing else e.hint))
                    continue
                try:
                    shown = _display(target)
                    sub = parse_text(decode_source(shown, data), shown)
                except CompileError as e:
                    for diag in e.diagnostics:
                        diag.notes.append(("imported here", d.name_span))
                    self.diags.extend(e.diagnostics)
                    # Calls to the fns it declares would only repeat its syntax errors.
                    text = data.decode("utf-8", errors="replace")
                    self.unparsed_fns.update(re.findall(r"\bfn\s+([A-Za-z_]\w*)", text))
                    continue
                sub_fns = self._load_imports(sub, stack + [target])
                for f in sub.decls:
                    if isinstance(f, ast.Fn):
                        if f.name in sub_fns:
                            self._duplicate(f.name, f.name_span, sub_fns[f.name].name_span)
                        sub_fns[f.name] = f
                self.modules[target] = _ModuleInfo(sub, sub_fns)
            for name, f in self.modules[target].fns.items():
                if name in fns and fns[name] is not f:
                    self._duplicate(name, d.name_span, fns[name].name_span)
                fns[name] = f
        return fns

    def _collect(self, module: ast.Module, imported: dict[str, ast.Fn]) -> None:
        self.fns = dict(imported)
        for d in module.decls:
            if isinstance(d, ast.Import):
                continue
            if isinstance(d, ast.Fn):
                if not self._check_name(d.name, d.name_span):
                    pass
                elif d.name in self.ops or d.name in CONSTRUCTORS:
                    self.diags.append(Diagnostic(f"fn '{d.name}' would hide the built-in op '{d.name}'",
                                                 d.name_span, hint="choose another name"))
                elif (prev := self.fns.get(d.name) or self.decls.get(d.name)) is not None:
                    self._duplicate(d.name, d.name_span, prev.name_span)
                else:
                    self.fns[d.name] = d
                if d.name not in self.fns:
                    self.bad_fns.add(d.name)  # calls to a rejected fn fail quietly
                continue
            if not self._check_name(d.name, d.name_span):
                if d.name not in INPUTS and d.name not in CONSTANTS:
                    self.poisoned.add(d.name)  # its uses fail quietly: the declaration was reported
            elif (prev := self.decls.get(d.name) or self.fns.get(d.name)) is not None:
                self._duplicate(d.name, d.name_span, prev.name_span)
                if d.name not in self.decls:
                    self.poisoned.add(d.name)
            else:
                self.decls[d.name] = d

    def _check_name(self, name: str, span: Span) -> bool:
        if name in INPUTS or name in CONSTANTS:
            what = "built-in input" if name in INPUTS else "built-in constant"
            self.diags.append(Diagnostic(f"'{name}' is a {what} and cannot be redefined", span))
            return False
        if name.startswith("_") or "__" in name:
            self.diags.append(Diagnostic(f"'{name}': names start with a letter and never contain '__'",
                                         span, hint="'__' is reserved in GLSL"))
            return False
        if len(name) > MAX_NAME:
            self.diags.append(Diagnostic(f"'{name[:16]}...' is {len(name)} characters long; names have at most "
                                         f"{MAX_NAME}", span, hint="GLSL tools and drivers truncate long names"))
            return False
        if name in keywords():
            self.diags.append(Diagnostic(f"'{name}' is a keyword and cannot be a name", span,
                                         hint=f"choose another name, e.g. '{name}_1'"))
            return False
        return True

    def _duplicate(self, name: str, span: Span, first: Span) -> None:
        self.diags.append(Diagnostic(f"'{name}' is defined twice", span, notes=[("first defined here", first)]))

    # ------------------------------------------------------------------ globals
    def _global(self, name: str, use: Span) -> int:
        if name in self.memo:
            return self.memo[name]
        if name in self.poisoned:
            raise _Poisoned()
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
        self._check_depth(use)
        self.active.append((name, use))
        try:
            if isinstance(d, ast.Param):
                nid = self._param(d)
            else:
                nid = self.expr(d.value, None)
                if d.type is not None:
                    nid = self._declared(nid, d.type, d.value.span,
                                         "output" if isinstance(d, ast.Output) else "binding", d.name)
        except (CompileError, _Poisoned):
            self.poisoned.add(name)
            raise
        finally:
            self.active.pop()
        self.memo[name] = nid
        return nid

    def _check_depth(self, span: Span, local: int = 0) -> None:
        """A diagnostic at ``span`` when one more definition would nest past MAX_CHAIN."""
        if len(self.active) + len(self.fn_stack) + local >= MAX_CHAIN + 1:
            raise _Limit(Diagnostic(f"definitions nest more than {MAX_CHAIN} deep here", span,
                                    hint="a chain of bindings each using the next, or of fns "
                                         "each calling the next, is too long; shorten it"))

    def _declared(self, nid: int, tref: ast.TypeRef, span: Span, what: str, name: str) -> int:
        t = self._type(tref)
        if what == "output" and not t.is_float:
            raise CompileError(Diagnostic(f"output '{name}' is {t}, but outputs are float types", tref.span,
                                          hint="use float, vec2, vec3, vec4, color or rgba; "
                                               "'if b then 1 else 0' turns a bool into a float"))
        return self.as_declared(nid, t, span, f"{what} '{name}' is declared {t}")

    def as_declared(self, nid: int, t: Type, span: Span, context: str) -> int:
        """``coerce`` to a declared type (of a binding, an output, a fn parameter or result)."""
        nid = self.coerce(nid, t, span, context)
        if self.t(nid) != t:
            # vec3 and color (vec4 and rgba) share a shape, so coerce adds no node; but a declared
            # name counts (a color output is written sRGB-encoded, a vec3 one as data): retype it.
            nid = self.graph.add("swizzle", (nid,), t, span, index=tuple(range(t.width)))
        return nid

    def texture_for_scene(self, name: str, span: Span, kind: str, what: str) -> TextureInfo:
        """The texture ``name`` that a scene declaration (an environment) reads, of ``kind``."""
        d = self.decls.get(name)
        if not isinstance(d, ast.Texture):
            textures_declared = [n for n, x in self.decls.items() if isinstance(x, ast.Texture)]
            raise CompileError(Diagnostic(f"unknown texture '{name}'", span,
                                          hint=did_you_mean(name, textures_declared) or
                                          f"declare it, e.g. 'texture {name}: {kind} = \"...\"'"))
        info = self._texture(name)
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

    def _texture(self, name: str) -> TextureInfo:
        """The texture declared as ``name``, loaded on first use (a bad image is a diagnostic at
        its declaration)."""
        if name in self.graph.textures:
            return self.graph.textures[name]
        if name in self.poisoned:
            raise _Poisoned()
        d = self.decls[name]
        colorspace, data, defaults = None, False, {}
        try:
            for s in d.settings:
                if isinstance(s.value, tuple) and s.name in ("colorspace", "filter", "mip"):
                    raise CompileError(Diagnostic(f"'{s.name}' of a texture is one value, not one per axis",
                                                  s.value_span, hint="only 'wrap' takes one mode per axis"))
                if s.name in ("data", "raw") and s.value is None:
                    data = True
                elif s.name == "hardware" and s.value is None:
                    defaults["hardware"] = True  # sample's 'hardware' default: the GL sampler path
                elif s.name == "colorspace" and s.value is not None:
                    colorspace = s.value
                elif s.name == "wrap" and isinstance(s.value, tuple):
                    defaults["wrap"] = wrap_modes(list(zip(s.value, s.item_spans)), s.value_span, d.kind,
                                                  "'wrap' of a texture")
                elif s.name in TEXTURE_DEFAULTS and isinstance(s.value, str):
                    choices = next(p for p in self.ops["sample"].params if p.name == s.name).choices
                    if s.value not in choices:
                        raise CompileError(Diagnostic(f"'{s.name}' of a texture is one of {', '.join(choices)}; "
                                                      f"got {s.value}", s.span, hint=did_you_mean(s.value, choices)))
                    defaults[s.name] = s.value
                else:
                    known = ["colorspace", "data", "raw", "hardware", *TEXTURE_DEFAULTS]
                    raise CompileError(Diagnostic(f"unknown texture setting '{s.name}'", s.span,
                                                  hint=did_you_mean(s.name, known) or
                                                  "settings are colorspace: \"...\", data (or raw), "
                                                  "wrap: ..., filter: ..., mip: ..., hardware"))
            if colorspace is not None and data:
                raise CompileError(Diagnostic("a data texture has no colour space", d.name_span,
                                              hint="give 'colorspace' or 'data', not both"))
            path = Path(d.span.file).resolve().parent / d.path
            try:
                tex = textures.load(_display(path), d.kind, colorspace=colorspace, data=data)
            except textures.TextureError as e:
                raise e.at(d.span) from None
            if tex.nonfinite:
                self.diags.append(_nonfinite_warning(d, tex.nonfinite))
        except CompileError:
            self.poisoned.add(name)
            raise
        info = TextureInfo(name, TextureRef(name, str(path.resolve()), tex), d.path,
                           tuple(sorted(defaults.items())), d.span)
        self.graph.textures[name] = info
        return info

    def _type(self, tref: ast.TypeRef) -> Type:
        return BY_NAME[tref.name]

    def _param(self, d: ast.Param) -> int:
        if d.name in self.memo:
            return self.memo[d.name]
        t = self._type(d.type)
        default = self._constant(d.default, t, f"the default of param '{d.name}'")
        rng = None
        if d.range is not None:
            lo = self._constant(d.range[0], FLOAT, "a range bound")[0]
            hi = self._constant(d.range[1], FLOAT, "a range bound")[0]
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

    def _constant(self, e: ast.Expr, t: Type, what: str) -> tuple:
        nid = self.coerce(self.expr(e, None), t, e.span, f"{what} must be {t}")
        value = constant_value(self.graph, nid)
        if value is None:
            raise CompileError(Diagnostic(f"{what} must be a constant", e.span,
                                          hint="use literals and ops of literals, not params or inputs"))
        return value

    def _check_fn(self, f: ast.Fn) -> None:
        """Type-check a fn once with its declared parameter types, even if nothing calls it."""
        args = []
        for p in f.params:
            t = self._type(p.type)
            args.append(self.graph.add("param", (), t, p.name_span, name=f"<{f.name}.{p.name}>"))
        mark = len(self.graph.nodes)
        outer, self.checking = self.checking, True
        try:
            self._inline(f, args, f.name_span)
        finally:
            self.checking = outer
        del self.graph.nodes[mark - len(args):]  # a check only: drop what it built
        self.checked_fns.add(f.name)

    # ------------------------------------------------------------------ names in expressions
    def _lookup(self, e: ast.Name, scope: _Scope | None) -> int:
        name = e.name
        if scope is not None:
            if name in scope.values:
                return scope.values[name]
            if name in scope.lets:
                return self._local(scope, name, e.span)
        elif name in self.decls or name in self.poisoned:
            return self._global(name, e.span)
        if name in INPUTS:
            return self.graph.add("input", (), INPUTS[name][0], e.span, name=name)
        if name in CONSTANTS:
            return self.graph.add("const", (), FLOAT, e.span, value=(CONSTANTS[name],))
        visible = set(INPUTS) | set(CONSTANTS)
        visible |= set(scope.values) | set(scope.lets) if scope else set(self.decls)
        hint = did_you_mean(name, visible)
        if name in keywords():
            hint = f"'{name}' is a keyword, not a name"
        elif name in self.fns or name in self.ops:
            hint = f"'{name}' is a function: call it, '{name}(...)'"
        elif scope is not None and name in self.decls:
            hint = f"a fn sees only its parameters, its lets and built-in inputs; pass '{name}' as an argument"
        raise CompileError(Diagnostic(f"unknown name '{name}'", e.span, hint=hint))

    def _local(self, scope: _Scope, name: str, use: Span) -> int:
        if name in scope.memo:
            return scope.memo[name]
        if name in scope.active:
            chain = " -> ".join(scope.active[scope.active.index(name):] + [name])
            raise CompileError(Diagnostic(f"cycle between bindings: {chain}", scope.lets[name].name_span))
        self._check_depth(use, len(scope.active))
        scope.active.append(name)
        try:
            let = scope.lets[name]
            nid = self.expr(let.value, scope)
            if let.type is not None:
                nid = self._declared(nid, let.type, let.value.span, "binding", name)
        finally:
            scope.active.pop()
        scope.memo[name] = nid
        return nid

    # ------------------------------------------------------------------ expressions
    def t(self, nid: int) -> Type:
        return self.graph.nodes[nid].type

    def expr(self, e: ast.Expr, scope: _Scope | None) -> int:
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
            return self._construct(parts, [x.span for x in e.items], None, e.span)
        if isinstance(e, ast.ListExpr):
            raise CompileError(Diagnostic("a list is only allowed as the stops of a ramp", e.span))
        if isinstance(e, ast.Swizzle):
            return self._swizzle(self.expr(e.base, scope), e)
        if isinstance(e, ast.Unary):
            a = self.expr(e.operand, scope)
            if e.op == "not":
                return g.add("not", (self._expect_bool(a, e.operand.span, "'not'"),), BOOL, e.span)
            return self._apply(get_op("neg"), [a], [e.operand.span], e.span, "'-'")
        if isinstance(e, ast.Binary):
            a, b = self.expr(e.left, scope), self.expr(e.right, scope)
            name = BINARY_OPS[e.op]
            if e.op in ("and", "or"):
                a = self._expect_bool(a, e.left.span, f"'{e.op}'")
                b = self._expect_bool(b, e.right.span, f"'{e.op}'")
                return g.add(name, (a, b), BOOL, e.span)
            return self._apply(get_op(name), [a, b], [e.left.span, e.right.span], e.span,
                               f"'{e.op}'")
        if isinstance(e, ast.Select):
            c = self._expect_bool(self.expr(e.cond, scope), e.cond.span, "'if'")
            a, b = self.expr(e.then, scope), self.expr(e.otherwise, scope)
            return self._apply(get_op("select"), [c, a, b], [e.cond.span, e.then.span, e.otherwise.span],
                               e.span, "'if ... then ... else'")
        if isinstance(e, ast.Call):
            return self._call(e, scope)
        if isinstance(e, ast.String):
            raise CompileError(Diagnostic("a string is not a value", e.span,
                                          hint="strings name files: in 'import', 'texture' and mesh(...)"))
        raise AssertionError(f"unhandled expression {e!r}")  # pragma: no cover

    def _expect_bool(self, nid: int, span: Span, what: str) -> int:
        if self.t(nid) != BOOL:
            raise CompileError(Diagnostic(f"{what} needs a bool, got {self.t(nid)}", span,
                                          hint="compare values to get a bool, e.g. 'x > 0.5'"))
        return nid

    def coerce(self, nid: int, target: Type, span: Span, context: str) -> int:
        """Convert node ``nid`` to ``target`` by the promotion rules, or report a type mismatch."""
        src = self.t(nid)
        if src == target:
            return nid
        if not can_convert(src, target):
            hint = None
            if src.is_float and target.is_float and src.width > target.width:
                hint = f"take components with a swizzle, e.g. '.{'xyzw'[:target.width]}'"
            if src == RGBA and target == COLOR:
                hint = "take the colour with '.rgb'"
            raise CompileError(Diagnostic(f"{context}, but the value is {src}", span, hint=hint))
        g = self.graph
        node = g.nodes[nid]
        if node.op == "const":
            v = node.attr("value")
            if target.is_float:
                v = tuple(float(x) for x in v)
                if len(v) == 1 and target.width > 1:
                    v = v * target.width
                elif src == COLOR and target == RGBA:
                    v = v + (1.0,)
            return g.add("const", (), target, span, value=v)
        if same_shape(src, target):
            return nid  # vec3 <-> color: same GLSL type, no node needed
        if src.base == "i":
            nid = g.add("to_float", (nid,), FLOAT, span)
            if target.width == 1:
                return nid
        if self.t(nid).width == 1:
            return g.add("splat", (nid,), target, span)
        one = g.add("const", (), FLOAT, span, value=(1.0,))
        return g.add("construct", (nid, one), target, span)  # color -> rgba

    def _construct(self, parts: list[int], spans: list[Span], target: Type | None, span: Span) -> int:
        parts = [self.coerce(p, FLOAT, s, "a vector component must be a number") if self.t(p).base == "i" else p
                 for p, s in zip(parts, spans)]
        for p, s in zip(parts, spans):
            if not self.t(p).is_float:
                raise CompileError(Diagnostic(f"a vector component must be a number, got {self.t(p)}", s))
        width = sum(self.t(p).width for p in parts)
        if target is None:
            if not 2 <= width <= 4:
                raise CompileError(Diagnostic(f"a vector has 2 to 4 components, this one has {width}", span))
            target = float_type(width)
        if len(parts) == 1 and self.t(parts[0]).width == 1 and target.width > 1:
            return self.graph.add("splat", (parts[0],), target, span)
        if width != target.width:
            raise CompileError(Diagnostic(f"{target} needs {target.width} components, got {width}", span))
        if len(parts) == 1:
            return self.coerce(parts[0], target, span, f"cannot make {target}")
        nodes = [self.graph.nodes[p] for p in parts]
        if all(n.op == "const" for n in nodes):
            value = tuple(float(x) for n in nodes for x in n.attr("value"))
            return self.graph.add("const", (), target, span, value=value)
        return self.graph.add("construct", tuple(parts), target, span)

    def _swizzle(self, nid: int, e: ast.Swizzle) -> int:
        t = self.t(nid)
        members = e.members
        if t.width == 1:
            raise CompileError(Diagnostic(f"cannot take '.{members}' of a {t}", e.member_span,
                                          hint="swizzles apply to vectors and colours"))
        for charset in SWIZZLE_SETS:
            if all(c in charset for c in members):
                break
        else:
            raise CompileError(Diagnostic(f"'.{members}' is not a swizzle", e.member_span,
                                          hint="use the components x, y, z, w or r, g, b, a"))
        if len(members) > 4:
            raise CompileError(Diagnostic(f"a swizzle takes at most 4 components, '.{members}' has {len(members)}",
                                          e.member_span))
        index = tuple(charset.index(c) for c in members)
        if max(index) >= t.width:
            bad = members[[i >= t.width for i in index].index(True)]
            raise CompileError(Diagnostic(f"{t} has no component '{bad}'", e.member_span,
                                          hint=f"a {t} has {t.width} components"))
        if len(index) == 1:
            rt = FLOAT
        elif charset == "rgba" and len(index) in (3, 4):
            rt = COLOR if len(index) == 3 else RGBA
        else:
            rt = float_type(len(index))
        return self.graph.add("swizzle", (nid,), rt, e.span, index=index)

    # ------------------------------------------------------------------ calls
    def _call(self, e: ast.Call, scope: _Scope | None) -> int:
        name = e.callee
        if name in CONSTRUCTORS:
            if e.kwargs:
                raise CompileError(Diagnostic(f"{name}(...) takes no keyword arguments", e.kwargs[0].span))
            if not e.args:
                raise CompileError(Diagnostic(f"{name}(...) needs at least one component", e.span))
            parts = [self.expr(a, scope) for a in e.args]
            return self._construct(parts, [a.span for a in e.args], BY_NAME[name], e.span)
        if name in ("int", "bool"):
            raise CompileError(Diagnostic(f"there is no {name}(...) conversion", e.callee_span,
                                          hint="use floor() for whole numbers, a comparison for a bool"))
        if name in self.fns:
            return self._call_fn(self.fns[name], e, scope)
        if name in self.ops:
            return self._call_op(self.ops[name], e, scope)
        if name in LAYER_CALLS:
            return self._call_layer(LAYER_CALLS[name], e, scope)
        if name in self.bad_fns:
            raise _Poisoned()
        if name in self.unparsed_fns:
            raise _Poisoned()
        hint = did_you_mean(name, list(self.ops) + list(LAYER_CALLS) + list(self.fns) + sorted(CONSTRUCTORS))
        is_value = name in INPUTS or name in CONSTANTS or \
            (name in scope.values or name in scope.lets if scope else name in self.decls)
        if is_value:
            hint = f"'{name}' is a value, not a function"
        raise CompileError(Diagnostic(f"unknown op '{name}'", e.callee_span,
                                      hint=hint or "'texgraph ops' lists every op"))

    def _call_layer(self, c: LayerCall, e: ast.Call, scope: _Scope | None) -> int:
        """A layer op written as registered ops (texgraph/ops/image.py): its arguments bound, expanded."""
        return c.expand(self, self._bind(e, list(c.params), set(c.required), c.signature), e, scope)

    def check_texture_arg(self, callee: str, pname: str, a: ast.Expr) -> None:
        """Argument ``a`` for the texture parameter ``pname`` of ``callee`` names a declared texture."""
        if not (isinstance(a, ast.Name) and isinstance(self.decls.get(a.name), ast.Texture)):
            got = f"'{a.name}'" if isinstance(a, ast.Name) else "an expression"
            raise CompileError(Diagnostic(f"'{pname}' of '{callee}' is the name of a texture; got {got}", a.span,
                                          hint="declare one: texture name: 2d = \"file.png\""))

    def texture_kind(self, a: ast.Name) -> str:
        """The kind of the texture named by the (checked) argument ``a``."""
        return self._texture(a.name).texture.kind

    def apply(self, name: str, args: list[int], spans: list[Span], span: Span, what: str, *,
              attrs: dict | None = None) -> int:
        """The registered op ``name`` of resolved ``args`` (a composite's step); ``what`` names the call."""
        return self._apply(self.ops[name], args, spans, span, what, attrs=attrs)

    def _bind(self, e: ast.Call, names: list[str], required: set[str], sig: str) -> dict[str, ast.Expr]:
        """Match positional and keyword arguments of call ``e`` to parameter ``names``."""
        bound: dict[str, ast.Expr] = {}
        if len(e.args) > len(names):
            extra = e.args[len(names)]
            raise CompileError(Diagnostic(f"too many arguments: '{e.callee}' takes {len(names)}", extra.span,
                                          hint=f"{sig}"))
        for n, a in zip(names, e.args):
            bound[n] = a
        for kw in e.kwargs:
            if kw.name not in names:
                hint = did_you_mean(kw.name, names) or sig
                raise CompileError(Diagnostic(f"'{e.callee}' has no parameter '{kw.name}'", kw.span, hint=hint))
            if kw.name in bound:
                raise CompileError(Diagnostic(f"argument '{kw.name}' of '{e.callee}' is given twice", kw.span))
            bound[kw.name] = kw.value
        missing = [n for n in names if n in required and n not in bound]
        if missing:
            raise CompileError(Diagnostic(f"missing argument '{missing[0]}' of '{e.callee}'", e.span, hint=sig))
        return bound

    def _call_fn(self, f: ast.Fn, e: ast.Call, scope: _Scope | None) -> int:
        names = [p.name for p in f.params]
        sig = f"{f.name}(" + ", ".join(f"{p.name}: {p.type.name}" for p in f.params) + f") -> {f.result.name}"
        bound = self._bind(e, names, {p.name for p in f.params if p.default is None}, sig)
        args = []
        for p in f.params:
            t = self._type(p.type)
            if p.name in bound:
                a = bound[p.name]
                args.append(self.as_declared(self.expr(a, scope), t, a.span,
                                             f"parameter '{p.name}' of '{f.name}' is {t}"))
            else:
                args.append(self.as_declared(self.expr(p.default, None), t, p.default.span,
                                             f"the default of '{p.name}' must be {t}"))
        return self._inline(f, args, e.span)

    def _inline(self, f: ast.Fn, args: list[int], call_span: Span) -> int:
        if f.name in self.bad_fns:
            raise _Poisoned()  # its body was already reported
        if self.checking and f.name in self.checked_fns:
            # A checked fn cannot be in a cycle (its check would have failed): its result suffices.
            return self.graph.add("param", (), self._type(f.result), call_span, name=f"<{f.name}()>")
        if f.name in self.fn_stack:
            cycle = self.fn_stack[self.fn_stack.index(f.name):]
            self.bad_fns.update(cycle)
            raise CompileError(Diagnostic(f"recursive call: {' -> '.join(cycle + [f.name])}", call_span,
                                          hint="fns are inlined, so they cannot call themselves"))
        self._check_depth(call_span)
        if len(self.graph.nodes) > self.max_nodes:
            raise _Limit(Diagnostic(f"the graph grows past {self.max_nodes:,} nodes here", call_span,
                                    hint="fns are inlined at every call: fns that call others "
                                         "several times multiply; use 'let' for shared values"))
        self.fn_stack.append(f.name)
        try:
            scope = _Scope(f, {p.name: a for p, a in zip(f.params, args)}, self._fn_locals(f))
            nid = self.expr(f.body, scope)
            return self.as_declared(nid, self._type(f.result), f.body.span, f"'{f.name}' returns {f.result.name}")
        except (CompileError, _Poisoned):
            self.bad_fns.add(f.name)
            raise
        finally:
            self.fn_stack.pop()

    def _fn_locals(self, f: ast.Fn) -> dict[str, ast.Let]:
        """A fn's lets by name, after checking that its parameter and let names are valid and unique."""
        first: dict[str, Span] = {}
        lets: dict[str, ast.Let] = {}
        for name, span, let in [(p.name, p.name_span, None) for p in f.params] + \
                [(let.name, let.name_span, let) for let in f.lets]:
            if name in first:
                raise CompileError(Diagnostic(f"'{name}' is defined twice", span,
                                              notes=[("first defined here", first[name])]))
            self._check_name(name, span) or self._raise_last()
            first[name] = span
            if let is not None:
                lets[name] = let
        return lets

    def _raise_last(self) -> None:
        raise CompileError(self.diags.pop())

    def _call_op(self, opdef: OpDef, e: ast.Call, scope: _Scope | None) -> int:
        params = opdef.params
        names = [p.name for p in params]
        sig = signature_text(opdef)
        bound = self._bind(e, names, {p.name for p in params if not p.has_default}, sig)
        attrs: dict[str, object] = {}
        values: list[int] = []
        spans: list[Span] = []
        value_params: list[OpParam] = []
        stop_values: list[int] = []
        stop_spans: list[Span] = []
        tex: TextureInfo | None = None
        for p in params:
            a = bound.get(p.name)
            if p.kind == "texture":
                self.check_texture_arg(opdef.name, p.name, a)
                tex = self._texture(a.name)
                attrs[p.name] = tex.ref
            elif p.kind == "enum":
                if a is None:
                    attrs[p.name] = dict(tex.defaults).get(p.name, p.default) if tex else p.default
                elif isinstance(a, ast.Name) and a.name in p.choices:
                    attrs[p.name] = a.name
                elif tex is not None and p.name == "wrap" and isinstance(a, ast.Vector):
                    names = [(x.name if isinstance(x, ast.Name) else None, x.span) for x in a.items]
                    attrs[p.name] = wrap_modes(names, a.span, tex.texture.kind, f"'wrap' of '{opdef.name}'")
                else:
                    got = a.name if isinstance(a, ast.Name) else "an expression"
                    raise CompileError(Diagnostic(f"'{p.name}' of '{opdef.name}' is one of "
                                                  f"{', '.join(p.choices)}; got {got}", a.span,
                                                  hint=did_you_mean(got, p.choices) if isinstance(a, ast.Name) else None))
            elif p.kind == "const":
                if a is None:
                    attrs[p.name] = dict(tex.defaults).get(p.name, p.default) if tex else p.default
                else:
                    t = INT if p.type == "int" else BY_NAME.get(p.type, FLOAT)
                    raw = self.expr(a, scope)
                    if t == INT and self.t(raw) != INT:
                        raise CompileError(Diagnostic(f"'{p.name}' of '{opdef.name}' must be a whole number",
                                                      a.span))
                    v = constant_value(self.graph, self.coerce(raw, t, a.span, f"'{p.name}' must be {t}"))
                    if v is None:
                        raise CompileError(Diagnostic(f"'{p.name}' of '{opdef.name}' must be a constant", a.span,
                                                      hint="it shapes the generated code; params are uniforms"))
                    attrs[p.name] = v[0] if t.width == 1 else v
            elif p.kind == "stops":
                positions, stop_values, stop_spans = self._stops(a, e, scope)
                attrs[p.name] = positions
            elif tex is not None and p.name in ("ddx", "ddy"):
                # The footprint: the coordinate's derivatives unless the call gives them.
                uv = values[0]
                if a is None:
                    values.append(self.graph.add("dx" if p.name == "ddx" else "dy", (uv,), self.t(uv), e.span))
                    spans.append(e.span)
                else:
                    values.append(self.expr(a, scope))
                    spans.append(a.span)
                value_params.append(p)
            elif tex is not None and p.name == "uv":
                t = float_type(COORD_WIDTH[tex.texture.kind])
                values.append(self.coerce(self.expr(a, scope), t, a.span,
                                          f"the coordinate of the {tex.texture.kind} texture '{tex.name}' is {t}"))
                spans.append(a.span)
                value_params.append(p)
            else:
                if a is None:
                    if isinstance(p.default, tuple):  # a vector default, e.g. '= (0, 1, 0)'
                        dtype, dvalue = float_type(len(p.default)), p.default
                    else:
                        dtype, dvalue = FLOAT if isinstance(p.default, float) else INT, (p.default,)
                    values.append(self.graph.add("const", (), dtype, e.span, value=dvalue))
                    spans.append(e.span)
                else:
                    values.append(self.expr(a, scope))
                    spans.append(a.span)
                value_params.append(p)
        if opdef.check_attrs:
            problem = opdef.check_attrs(attrs)
            if problem:
                pname, msg = problem
                where = bound[pname].span if pname in bound else e.span
                raise CompileError(Diagnostic(msg, where, hint=sig))
        return self._apply(opdef, values, spans, e.span, f"'{opdef.name}'", params=value_params, attrs=attrs,
                           extra=(stop_values, stop_spans))

    def _stops(self, a: ast.Expr | None, e: ast.Call, scope) -> tuple[tuple[float, ...], list[int], list[Span]]:
        if not isinstance(a, ast.ListExpr) or not a.items:
            raise CompileError(Diagnostic("stops are a list of (position, value) pairs",
                                          a.span if a else e.span, hint="stops: [(0, #000000), (1, #ffffff)]"))
        positions, values, spans = [], [], []
        for item in a.items:
            if not isinstance(item, ast.Vector) or len(item.items) != 2:
                raise CompileError(Diagnostic("a stop is a (position, value) pair", item.span))
            pos = self._constant(item.items[0], FLOAT, "a stop position")[0]
            if positions and pos < positions[-1]:
                raise CompileError(Diagnostic("stop positions must not decrease", item.items[0].span))
            positions.append(pos)
            values.append(self.expr(item.items[1], scope))
            spans.append(item.items[1].span)
        return tuple(positions), values, spans

    def _apply(self, opdef: OpDef, args: list[int], spans: list[Span], span: Span, what: str, *,
               params: list[OpParam] | None = None, attrs: dict | None = None, extra=((), ())) -> int:
        """Unify argument types with the op's signature, insert conversions and add the node."""
        params = params if params is not None else opdef.value_params
        stop_values, stop_spans = extra
        all_args = list(args) + list(stop_values)
        all_spans = list(spans) + list(stop_spans)
        kinds = [p.type for p in params] + ["T"] * len(stop_values)
        pnames = [p.name for p in params] + ["stop value"] * len(stop_values)
        resolved: dict[str, Type] = {}
        for var in {k for k in kinds if k in ("T", "V", "N", "S", "A")}:
            members = [(a, s, n) for a, s, n, k in zip(all_args, all_spans, pnames, kinds) if k == var]
            resolved[var] = self._unify(var, members, what)
        out_args = []
        for a, s, n, k in zip(all_args, all_spans, pnames, kinds):
            if k == "P":
                out_args.append(self._point(a, s, n, what))
            else:
                target = resolved.get(k) or BY_NAME[k]
                ctx = f"argument '{n}' of {what} must be {target}"
                out_args.append(self.coerce(a, target, s, ctx))
        rtype = resolved.get(opdef.result) or BY_NAME[opdef.result]
        return self.graph.add(opdef.name, tuple(out_args), rtype, span, **(attrs or {}))

    def _unify(self, var: str, members: list[tuple[int, Span, str]], what: str) -> Type:
        types = [self.t(a) for a, _, _ in members]
        if var == "A":
            out = types[0]
            for (a, s, n), t in zip(members[1:], types[1:]):
                j = join(out, t)
                if j is None:
                    raise CompileError(Diagnostic(f"{what}: {n} is {t}, but the other side is {out}", s))
                out = j
            return out
        if var == "S":
            for (a, s, n), t in zip(members, types):
                if t.width != 1 or t.base == "b":
                    raise CompileError(Diagnostic(f"{what} compares numbers; {n} is {t}", s,
                                                  hint="compare components, e.g. 'v.x < 0.5'"))
            return INT if all(t == INT for t in types) else FLOAT
        for (a, s, n), t in zip(members, types):
            if t.base == "b":
                raise CompileError(Diagnostic(f"{what}: {n} must be a number, got bool", s,
                                              hint="'if b then 1 else 0' turns a bool into a number"))
        if var == "N" and all(t == INT for t in types):
            return INT
        widest = max(types, key=lambda t: t.width)
        for (a, s, n), t in zip(members, types):
            if t.width not in (1, widest.width):
                first = next(nn for (aa, ss, nn), tt in zip(members, types) if tt.width == widest.width)
                raise CompileError(Diagnostic(f"{what}: {n} is {t}, but {first} is {widest}", s,
                                              hint="vectors of different widths do not mix; use a swizzle"))
        if var == "V" and widest.width == 1:
            a, s, n = members[0]
            raise CompileError(Diagnostic(f"{what} needs vectors; {n} is {types[0]}", s))
        colours = [t for t in types if t.is_color and t.width == widest.width]
        return colours[0] if colours else float_type(widest.width)

    def _point(self, a: int, span: Span, name: str, what: str) -> int:
        t = self.t(a)
        if t.base == "i":
            a, t = self.coerce(a, FLOAT, span, ""), FLOAT
        if not t.is_float or t.width > 3:
            raise CompileError(Diagnostic(f"argument '{name}' of {what} is a point (float, vec2 or vec3), "
                                          f"got {t}", span, hint="take '.xyz' of a vec4"))
        if t.width == 3:
            return a if t == VEC3 else self.coerce(a, VEC3, span, "")
        zeros = self.graph.add("const", (), float_type(3 - t.width), span, value=(0.0,) * (3 - t.width)) \
            if t.width == 1 else self.graph.add("const", (), FLOAT, span, value=(0.0,))
        return self.graph.add("construct", (a, zeros), VEC3, span)

    # ------------------------------------------------------------------ editor queries
    def type_of(self, e: ast.Expr, fn: ast.Fn | None = None) -> Type | None:
        """The type of expression ``e`` written at the top level, or in the body of ``fn`` (its
        parameters standing for values of their declared types); None where it does not check.
        For the language server (hover, completion), after :meth:`resolve`; adds nodes to the graph."""
        return self._types_in([e], fn)[0]

    def local_types(self, fn: ast.Fn) -> dict[str, Type]:
        """The types of the lets of ``fn`` that check (see :meth:`type_of`)."""
        types = self._types_in([ast.Name(let.name_span, let.name) for let in fn.lets], fn)
        return {let.name: t for let, t in zip(fn.lets, types) if t is not None}

    def _types_in(self, exprs: list[ast.Expr], fn: ast.Fn | None) -> list[Type | None]:
        scope = None
        if fn is not None:
            values = {p.name: self.graph.add("param", (), self._type(p.type), p.name_span,
                                             name=f"<{fn.name}.{p.name}>") for p in fn.params}
            scope = _Scope(fn, values, {let.name: let for let in fn.lets})
        out: list[Type | None] = []
        for e in exprs:
            try:
                out.append(self.t(self.expr(e, scope)))
            except (CompileError, _Poisoned, RecursionError):
                out.append(None)
        return out


def _nonfinite_warning(d: ast.Texture, count: int) -> Diagnostic:
    """The warning that the loader replaced ``count`` NaN or infinite channel values of ``d``'s file:
    not a failure (every texel is finite after it), but the image is not what it says."""
    values = "value" if count == 1 else "values"
    return Diagnostic(f"texture file '{d.path}' has {count} NaN or infinite channel {values}; NaN reads as 0 "
                      f"and ±Inf as ± the largest finite value of the file's pixel type", d.path_span or d.span,
                      severity="warning", hint="docs/textures.md, 'NaN and Inf'; fix the image to silence this")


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


def signature_text(opdef: OpDef) -> str:
    """The signature as users read it: ``mix(a: T, b: T, t: T) -> T``."""
    return f"{opdef.name}(" + ", ".join(p.describe() for p in opdef.params) + f") -> {opdef.result}"


def _display(path: Path) -> str:
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)


def resolve(module: ast.Module) -> Graph:
    """Check a parsed module and build its IR (raises CompileError with every diagnostic found)."""
    with recursion_headroom():
        return Resolver().resolve(module)
