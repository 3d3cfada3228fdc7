"""The op registry: each op declared once with its signature, docs and both implementations.

An op family module calls :func:`op` for each op it defines.  The signature string is parsed here
and drives type checking and argument binding in the resolver, the generated documentation and
the language server.  Signature parameter types:

``float`` ``vec2`` ``vec3`` ``vec4`` ``color`` ``rgba`` ``int`` ``bool``
    a concrete type (ints, scalar floats and colours promote to it as docs/language.md says);
``T``
    a float type shared by every ``T`` parameter: the widest argument wins, scalars are splatted;
``V``
    like ``T`` but a vector (width 2 to 4);
``N``
    like ``T`` but ``int`` when every ``N`` argument is an int;
``S``
    a scalar number (int or float) shared by every ``S`` parameter;
``A``
    any type shared by every ``A`` parameter;
``P``
    a point: float, vec2 or vec3, padded with zeros to vec3;
``const int`` / ``const float``
    a compile-time constant (a literal or an expression of literals), stored as an attribute;
``enum(a|b|c)``
    one of the listed names, written bare (``kind: abs``), stored as an attribute;
``stops``
    a list of ``(position, value)`` pairs with constant positions (colour ramps);
``texture``
    the name of a ``texture`` declaration, stored as a :class:`texgraph.ir.TextureRef` attribute.

``const`` also takes a vector type (``const rgba``): a constant vector, stored as a tuple.

Derivative rules (``derivative=``, used by :mod:`texgraph.passes.derive`; docs/derivatives.md)
----------------------------------------------------------------------------------------------
A rule is called as ``derivative(d, node, dargs)`` and returns the id of the node holding the
node's derivative along one pixel direction, or ``None`` when that derivative is zero:

``d``
    a :class:`texgraph.passes.derive.Builder`: adds nodes to the graph being built (``d.const``,
    ``d.add``, ``d.sub``, ``d.mul``, ``d.div``, ``d.neg``, ``d.splat``, ``d.swizzle``, ``d.dot``,
    ``d.select_lt``, ``d.op`` for any op), differentiates any node of that graph (``d.derive``,
    for rules that differentiate the op's formula written as IR) and knows the direction
    (``d.direction``, ``'x'`` or ``'y'``).  Its arithmetic treats ``None`` as zero and splats
    scalars to the other operand's width.
``node``
    the op's node; ``node.args`` are ids in the graph being built, so a rule may use the
    arguments' values and the node's own value (``node.id``).
``dargs``
    one entry per ``node.args``: the id of that argument's derivative (same width as the
    argument), or ``None`` where it is zero (a constant, a param, an int or bool, a piecewise
    constant op), so that the rule can skip that work.

The returned node has the node's width and a float type.  The pass asks only for the derivative
of float-typed nodes, and only when some argument's derivative is not ``None`` (or the op has no
arguments, as ``input``).  Two markers stand in for a rule: :data:`PIECEWISE_CONSTANT` (zero
almost everywhere: constants, ``floor``, ``step``, ``checker``; the pass does not differentiate
the arguments) and :func:`not_differentiable` (a rule that refuses with a reason).  A rule may
raise :class:`DerivativeError` itself; the pass reports it at the node, with a note where the
derivative was asked for.
"""
from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Any, Callable

from ..types import BY_NAME

TYPE_VARS = {"T", "V", "N", "S", "A"}


@dataclass(frozen=True)
class OpParam:
    name: str
    kind: str  # 'value' | 'const' | 'enum' | 'stops'
    type: str  # a concrete type name, a type variable, 'P', or for const the base type
    default: Any = None
    has_default: bool = False
    choices: tuple[str, ...] = ()

    def describe(self) -> str:
        if self.kind == "enum":
            t = "|".join(self.choices)
        elif self.kind == "const":
            t = f"const {self.type}"
        elif self.kind == "stops":
            t = "stops"
        else:
            t = self.type
        shown = str(self.default).lower() if isinstance(self.default, bool) else self.default  # as written
        d = f" = {shown}" if self.has_default else ""
        return f"{self.name}: {t}{d}"


@dataclass
class OpDef:
    """One op: what the resolver, both backends, the docs and the tests need to know about it.

    A *primitive* has ``numpy``, ``glsl`` and ``derivative``: each backend implements it, and the
    derive pass applies its rule.  A *composite* has ``build``: a function that writes the op as
    IR from other ops (see :func:`composite`); the expand pass replaces each of its nodes by what
    ``build`` makes, so its numpy and derivative follow from those ops and are never written
    again.  A composite may keep ``glsl`` (and ``helpers``) as a *native lowering*: a faster GLSL
    form of the same operations in the same order (a loop for unrolled octaves).  Such a composite
    stays one node; the interpreter evaluates it and the derive pass differentiates it through its
    expansion (texgraph/ops/composite.py), and the cross-check holds the lowering to that."""

    name: str
    signature: str
    doc: str
    numpy: Callable[..., Any] | None
    glsl: str | Callable[..., str] | None
    family: str
    helpers: tuple[str, ...] = ()
    hidden: bool = False
    pure: bool = True
    # Error class for cross-check tolerances: 'exact', 'arith', 'transcendental' or 'noise'.
    accuracy: str = "arith"
    # Validates const/enum attributes beyond their type: returns (param name, message) or None.
    check_attrs: Callable[[dict[str, Any]], tuple[str, str] | None] | None = None
    # Forward-mode derivative rule, beside the two implementations: given the node and the
    # derivatives of its arguments, builds the IR of the node's derivative (the derive pass;
    # the contract is in the module docstring).  None: no rule, an error where one is needed.
    derivative: Callable[..., Any] | None = None
    # A composite's IR builder, called as ``build(b, node, args) -> id``: ``b`` a
    # :class:`texgraph.ir.NodeBuilder` over the graph being expanded, ``node`` the composite's
    # node (its type and attributes), ``args`` the ids of its arguments there.
    build: Callable[..., int] | None = None
    # The cross-check's rule for this primitive (texgraph/ops/precision.py): how far its GLSL may
    # be from its numpy on the same inputs.  None: its accuracy class decides.
    error: Callable[..., Any] | None = None
    # The derivative rule in words, for docs/derivatives.md's table (generated from these):
    # (the op as written, its derivative, what it is where the op is not differentiable).
    derivative_doc: tuple[str, str, str] | None = None
    # The effect class that ``compile --explain`` reports for a node of this op ("projection"),
    # kept through expansion as an ``effect`` marker around the composite's result.
    effect: str | None = None
    # For a composite with a native GLSL lowering: which calls keep it (given the call's const and
    # enum attributes); the others are expanded like any composite.  None: every call.
    native: Callable[[dict[str, Any]], bool] | None = None
    params: list[OpParam] = field(default_factory=list)
    result: str = ""

    def __post_init__(self) -> None:
        self.params, self.result = parse_signature(self.name, self.signature)

    @property
    def is_composite(self) -> bool:
        return self.build is not None

    def keeps_native(self, attrs: dict[str, Any]) -> bool:
        """Whether a call with ``attrs`` stays one node for the native GLSL lowering."""
        return self.glsl is not None and (self.native is None or self.native(attrs))

    @property
    def value_params(self) -> list[OpParam]:
        return [p for p in self.params if p.kind == "value"]

    @property
    def summary(self) -> str:
        return self.doc.strip().split("\n\n")[0].replace("\n", " ")


_SIG = re.compile(r"^\s*(\w+)\s*\((.*)\)\s*->\s*(\w+)\s*$")


def _parse_default(text: str) -> Any:
    text = text.strip()
    if text.startswith("(") and text.endswith(")"):
        return tuple(float(x) for x in text[1:-1].split(","))  # a vector
    if text in ("true", "false"):
        return text == "true"
    try:
        return int(text)
    except ValueError:
        pass
    try:
        return float(text)
    except ValueError:
        return text  # an enum choice


def parse_signature(name: str, sig: str) -> tuple[list[OpParam], str]:
    m = _SIG.match(sig)
    if not m or m.group(1) != name:
        raise ValueError(f"op {name}: malformed signature {sig!r}")
    params = []
    body = m.group(2).strip()
    for part in filter(None, (p.strip() for p in re.split(r",(?![^(]*\))", body))):
        pname, _, rest = part.partition(":")
        rest, has_default, default = rest.strip(), False, None
        if "=" in rest:
            rest, _, dtext = rest.partition("=")
            rest, has_default, default = rest.strip(), True, _parse_default(dtext)
        if rest.startswith("enum("):
            choices = tuple(c.strip() for c in rest[5:-1].split("|"))
            params.append(OpParam(pname.strip(), "enum", "enum", default, has_default, choices))
        elif rest.startswith("const "):
            params.append(OpParam(pname.strip(), "const", rest[6:].strip(), default, has_default))
        elif rest == "texture":
            params.append(OpParam(pname.strip(), "texture", "texture"))
        elif rest == "stops":
            params.append(OpParam(pname.strip(), "stops", "T", default, has_default))
        else:
            if rest not in BY_NAME and rest not in TYPE_VARS and rest != "P":
                raise ValueError(f"op {name}: unknown parameter type {rest!r}")
            params.append(OpParam(pname.strip(), "value", rest, default, has_default))
    result = m.group(3)
    if result not in BY_NAME and result not in TYPE_VARS:
        raise ValueError(f"op {name}: unknown result type {result!r}")
    return params, result


class DerivativeError(Exception):
    """Raised by a derivative rule that cannot differentiate its node; the message says why."""


def PIECEWISE_CONSTANT(d: Any, node: Any, dargs: list[int | None]) -> None:
    """The derivative rule of an op that is constant or piecewise constant: zero (almost
    everywhere; at its jumps the derivative does not exist and is taken as zero too)."""
    return None


def not_differentiable(reason: str) -> Callable[..., Any]:
    """A derivative rule that refuses: the derive pass reports ``reason`` where it is needed (the
    rule's ``reason`` attribute, for docs and tests)."""
    def rule(d: Any, node: Any, dargs: list[int | None]) -> None:
        raise DerivativeError(reason)
    rule.reason = reason  # type: ignore[attr-defined]
    return rule


REGISTRY: dict[str, OpDef] = {}


def op(name: str, signature: str, doc: str, *, numpy: Callable[..., Any], glsl: str | Callable[..., str],
       family: str, **kw: Any) -> OpDef:
    """Declare an op.  ``glsl`` is a template (``"mix({a}, {b}, {t})"``) or a callable
    ``(g, node, args: dict[str, str]) -> str`` returning a GLSL expression."""
    if name in REGISTRY:
        raise ValueError(f"op {name} declared twice")
    d = OpDef(name, signature, doc, numpy, glsl, family, **kw)
    REGISTRY[name] = d
    return d


def composite(name: str, signature: str, doc: str, *, build: Callable[..., int], family: str,
              glsl: str | Callable[..., str] | None = None, **kw: Any) -> OpDef:
    """Declare a composite op: ``build(b, node, args)`` writes it as IR from other ops (primitives
    or composites) and returns the id of its result, of ``node.type``.  It has no numpy or
    derivative of its own: those of the ops it builds apply (texgraph/passes/expand.py).
    ``glsl`` (with ``helpers``) is an optional native GLSL lowering of the same operations, as a
    primitive's GLSL is given; the cross-check compares it against the expansion."""
    for own in ("numpy", "derivative"):
        if own in kw:
            raise ValueError(f"composite {name}: '{own}' follows from its IR and is not given")
    if kw.get("helpers") and glsl is None:
        raise ValueError(f"composite {name}: helpers belong to a native GLSL lowering, and it has none")
    return op(name, signature, doc, numpy=None, glsl=glsl, family=family, build=build, **kw)


def get(name: str) -> OpDef:
    _load()
    return REGISTRY[name]


def all_ops() -> dict[str, OpDef]:
    _load()
    return REGISTRY


def public_ops() -> dict[str, OpDef]:
    return {k: v for k, v in all_ops().items() if not v.hidden}


_loaded = False


def _load() -> None:
    """Import every family module in this package (each declares its ops when imported)."""
    global _loaded
    if not _loaded:
        _loaded = True
        import importlib
        import pkgutil

        from .. import ops

        for info in sorted(pkgutil.iter_modules(ops.__path__), key=lambda i: (i.name != "core", i.name)):
            if info.name != "registry":
                importlib.import_module(f"texgraph.ops.{info.name}")
