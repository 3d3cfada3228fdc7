"""Scene declarations to the scene model: each constructor's arguments bound, typed and checked,
every mistake a diagnostic at its place (docs/scenes.md lists the constructors)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..diagnostics import CompileError, Diagnostic, Span, did_you_mean
from ..scene import displace, mesh as meshes
from ..scene.camera import Camera
from ..types import COLOR, FLOAT, VEC2, VEC3
from . import ast
from ..scene.model import (CHANNELS, NORMAL_SPACES, Environment, Light, Material, Scene, SceneObject, channel_output,
                           object_matrix)

REQUIRED = object()


@dataclass(frozen=True)
class Arg:
    """One constructor argument: its kind (a value type, 'scale' (float or vec3), 'string',
    'texture', 'material', 'channel', or a tuple of names: one of them, written bare) and its
    default (REQUIRED, or None: absent)."""

    name: str
    kind: Any
    default: Any = None


_PLACE = [Arg("material", "material", REQUIRED), Arg("translate", VEC3, (0.0, 0.0, 0.0)),
          Arg("rotate", VEC3, (0.0, 0.0, 0.0)), Arg("scale", "scale", (1.0, 1.0, 1.0))]
# Displacement (docs/relief.md): any object may take a height graph, moved along its normal.
_DISPLACE = [Arg("displacement", "height", None), Arg("displacement_scale", FLOAT, (1.0,)),
             Arg("tessellation", FLOAT, None), Arg("edge_pixels", FLOAT, None)]
_LOOK = [Arg("eye", VEC3, REQUIRED), Arg("target", VEC3, (0.0, 0.0, 0.0)), Arg("up", VEC3, (0.0, 1.0, 0.0))]

CONSTRUCTORS: dict[str, dict[str, list[Arg]]] = {
    "camera": {
        "perspective": _LOOK + [Arg("fov", FLOAT, (45.0,))],
        "orthographic": _LOOK + [Arg("height", FLOAT, (2.0,))],
    },
    "light": {
        "directional": [Arg("direction", VEC3, REQUIRED), Arg("color", COLOR, (1.0, 1.0, 1.0)),
                        Arg("intensity", FLOAT, (1.0,))],
        "point": [Arg("position", VEC3, REQUIRED), Arg("color", COLOR, (1.0, 1.0, 1.0)),
                  Arg("intensity", FLOAT, (1.0,))],
    },
    "environment": {
        "uniform": [Arg("color", COLOR, REQUIRED), Arg("ambient", COLOR, None)],
        "latlong": [Arg("texture", "texture", REQUIRED), Arg("intensity", FLOAT, (1.0,)), Arg("ambient", COLOR, None)],
        "cube": [Arg("texture", "texture", REQUIRED), Arg("intensity", FLOAT, (1.0,)), Arg("ambient", COLOR, None)],
    },
    "material": {"surface": [Arg(name, "channel", None) for name in CHANNELS]
                 + [Arg("normal_space", NORMAL_SPACES, "tangent")]},
    "object": {
        "plane": [Arg("size", VEC2, None)] + _PLACE + _DISPLACE,
        "box": [Arg("size", VEC3, (1.0, 1.0, 1.0))] + _PLACE + _DISPLACE,
        "sphere": [Arg("radius", FLOAT, (1.0,))] + _PLACE + _DISPLACE,
        "cylinder": [Arg("radius", FLOAT, (0.5,)), Arg("height", FLOAT, (1.0,))] + _PLACE + _DISPLACE,
        "mesh": [Arg("file", "string", REQUIRED)] + _PLACE + _DISPLACE,
    },
}
TEXTURE_KIND = {"latlong": "2d", "cube": "cube"}

# What each constructor makes (the language server's hover; docs/scenes.md has the maths).
DOCS: dict[str, str] = {
    "perspective": "A pinhole camera at `eye` looking at `target`, `up` giving the roll; `fov` is the vertical field of view in degrees.",
    "orthographic": "A parallel-projection camera at `eye` looking at `target`; `height` is the world-space height of the view.",
    "directional": "A light from infinitely far, travelling along `direction`: irradiance `color · intensity`.",
    "point": "A light at `position`: irradiance `color · intensity / d²`.",
    "uniform": "An environment of one colour: the background, and the ambient light unless `ambient` says otherwise.",
    "latlong": "An environment from an equirectangular `texture`: background, ambient (its mean) and reflections.",
    "cube": "An environment from a cube-map `texture` (`texture t: cube = ...`): background, ambient and reflections.",
    "surface": "A material: Lambert diffuse plus GGX specular; every channel is a graph value read at the surface.",
    "plane": "The plane y = 0 with normal +y, `size: (w, d)` wide and deep (infinite without `size`).",
    "box": "An axis-aligned box of `size`, centred; each face carries the unit square of `box_uv`.",
    "sphere": "A sphere of `radius`, centred; uv is `spherical(position)`.",
    "cylinder": "A capped cylinder about y of `radius` and `height`, centred; uv is `cylindrical` on the side.",
    "mesh": "The triangles of an OBJ `file` (relative to this file), with its uvs and normals.",
}


def signature(kind: str, name: str) -> str:
    """``sphere(radius: float = 1, material: material, ...) -> object``, for hover and completion."""
    def value(v: tuple) -> str:
        return f"{v[0]:g}" if len(v) == 1 else "(" + ", ".join(f"{x:g}" for x in v) + ")"

    def arg(a: Arg) -> str:
        if a.kind == "channel":
            t, default = CHANNELS[a.name]
            return f"{a.name}: {t.name} = {value(default)}"
        if a.kind == "height":
            return f"{a.name}: float = none"
        if isinstance(a.kind, tuple):
            return f"{a.name}: {'|'.join(a.kind)} = {a.default}"
        t = a.kind if isinstance(a.kind, str) else a.kind.name
        if a.default is REQUIRED:
            return f"{a.name}: {t}"
        return f"{a.name}: {t}" + (" = none" if a.default is None else f" = {value(a.default)}")

    return f"{name}({', '.join(arg(a) for a in CONSTRUCTORS[kind][name])}) -> {kind}"


def constructor_kind(name: str) -> str | None:
    """The scene declaration kind whose constructor ``name`` is, or None."""
    return next((kind for kind, ctors in CONSTRUCTORS.items() if name in ctors), None)


def _bind(d: ast.SceneDecl) -> tuple[list[Arg], dict[str, ast.Expr]]:
    call = d.call
    ctors = CONSTRUCTORS[d.kind]
    if call.callee not in ctors:
        raise CompileError(Diagnostic(f"unknown {d.kind} '{call.callee}'", call.callee_span,
                                      hint=did_you_mean(call.callee, ctors) or f"a {d.kind} is one of "
                                      + ", ".join(f"{c}(...)" for c in ctors)))
    spec = ctors[call.callee]
    names = [a.name for a in spec]
    bound: dict[str, ast.Expr] = {}
    if len(call.args) > 1:
        raise CompileError(Diagnostic(f"{call.callee}() takes at most one argument without a keyword",
                                      call.args[1].span, hint="name the others, e.g. 'intensity: 2'"))
    if call.args:
        bound[spec[0].name] = call.args[0]
    for kw in call.kwargs:
        if kw.name not in names:
            raise CompileError(Diagnostic(f"{call.callee}() has no argument '{kw.name}'", kw.span,
                                          hint=did_you_mean(kw.name, names) or "it takes " + ", ".join(names)))
        if kw.name in bound:
            raise CompileError(Diagnostic(f"argument '{kw.name}' is given twice", kw.span))
        bound[kw.name] = kw.value
    for a in spec:
        if a.default is REQUIRED and a.name not in bound:
            raise CompileError(Diagnostic(f"{call.callee}() needs '{a.name}'", call.span,
                                          hint=f"e.g. {call.callee}({a.name}: ...)"))
    return spec, bound


class SceneDeclarer:
    """Builds the :class:`Scene` of one file with the resolver's services (constants, values,
    textures)."""

    def __init__(self, resolver: Any):
        self.r = resolver
        self.failed_materials: set[str] = set()  # reported already: objects naming them stay quiet

    def declare(self, decls: list[ast.SceneDecl]) -> Scene:
        scene = Scene()
        diags: list[Diagnostic] = []
        order = ["material", "camera", "light", "environment", "object"]  # objects name materials
        for kind in order:
            for d in (d for d in decls if d.kind == kind):
                try:
                    getattr(self, f"_{kind}")(scene, d)
                except CompileError as e:
                    diags.extend(e.diagnostics)
                    if kind == "material":
                        self.failed_materials.add(d.name)
        cameras = [d for d in decls if d.kind == "camera"]
        envs = [d for d in decls if d.kind == "environment"]
        for extra in cameras[1:] + envs[1:]:
            diags.append(Diagnostic(f"a scene has one {extra.kind}; this is a second", extra.name_span))
        if not cameras and not diags:
            first = decls[0]
            diags.append(Diagnostic("the scene has no camera", first.span,
                                    hint="add one, e.g. 'camera main = perspective(eye: (0, 1, 4))'"))
        if not any(d.kind == "object" for d in decls) and not diags:
            diags.append(Diagnostic("the scene has no object", decls[0].span,
                                    hint="add one, e.g. 'object ball = sphere(material: m)'"))
        if diags:
            raise CompileError(diags)
        if not scene.lights and scene.environment is None:
            self.r.diags.append(Diagnostic(
                "the scene has no light and no environment: only emission will show", decls[0].span,
                severity="warning", hint="add one, e.g. 'light sun = directional(direction: (-1, -1, -1))'"))
        return scene

    # ---------------------------------------------------------------- argument values
    def _value(self, a: Arg, e: ast.Expr, what: str) -> Any:
        if isinstance(a.kind, tuple):
            if not isinstance(e, ast.Name) or e.name not in a.kind:
                got = e.name if isinstance(e, ast.Name) else "an expression"
                raise CompileError(Diagnostic(f"{what} is one of {', '.join(a.kind)}; got {got}", e.span,
                                              hint=did_you_mean(got, a.kind) if isinstance(e, ast.Name) else None))
            return e.name
        if a.kind == "string":
            if not isinstance(e, ast.String):
                raise CompileError(Diagnostic(f"{what} is a file name in quotes", e.span))
            return e.text
        if a.kind in ("texture", "material"):
            if not isinstance(e, ast.Name):
                raise CompileError(Diagnostic(f"{what} names a {a.kind}", e.span))
            return e.name
        if isinstance(e, ast.String):
            raise CompileError(Diagnostic(f"{what} is a value, not a string", e.span))
        if a.kind == "scale":
            t = self.r.type_of(e)
            kind = FLOAT if t is not None and t.width == 1 else VEC3
            v = self.r.constant(e, kind, what)
            return v * 3 if len(v) == 1 else v
        return self.r.constant(e, a.kind, what)

    def _args(self, d: ast.SceneDecl) -> tuple[dict[str, Any], dict[str, ast.Expr]]:
        spec, bound = _bind(d)
        values = {}
        for a in spec:
            if a.kind in ("channel", "height"):  # graph values, resolved by their declaration
                continue
            if a.name in bound:
                values[a.name] = self._value(a, bound[a.name], f"'{a.name}' of {d.call.callee}()")
            elif a.default is not REQUIRED:
                values[a.name] = a.default
        return values, bound

    # ---------------------------------------------------------------- declarations
    def _camera(self, scene: Scene, d: ast.SceneDecl) -> None:
        v, _ = self._args(d)
        cam = Camera(d.call.callee, v["eye"], v["target"], v["up"],
                     fov=v.get("fov", (45.0,))[0], height=v.get("height", (2.0,))[0], span=d.span)
        problem = cam.problem()
        if problem:
            raise CompileError(Diagnostic(problem, d.call.span))
        if scene.camera is None:
            scene.camera = cam

    def _light(self, scene: Scene, d: ast.SceneDecl) -> None:
        v, bound = self._args(d)
        vector = v.get("direction", v.get("position"))
        if d.call.callee == "directional" and sum(x * x for x in vector) < 1e-18:
            raise CompileError(Diagnostic("a directional light's direction has zero length", bound["direction"].span))
        if v["intensity"][0] < 0:
            raise CompileError(Diagnostic("a light's intensity cannot be negative", bound["intensity"].span))
        scene.lights.append(Light(d.name, d.call.callee, vector, v["color"], v["intensity"][0], d.span))

    def _environment(self, scene: Scene, d: ast.SceneDecl) -> None:
        v, bound = self._args(d)
        if scene.environment is not None:
            return
        tex = None
        if "texture" in v:
            tex = self.r.texture_for_scene(v["texture"], bound["texture"].span,
                                           TEXTURE_KIND[d.call.callee], f"{d.call.callee}()")
        scene.environment = Environment(d.name, d.call.callee, v.get("color", (0.0, 0.0, 0.0)), tex,
                                        v.get("intensity", (1.0,))[0], v.get("ambient"), d.span)

    def _material(self, scene: Scene, d: ast.SceneDecl) -> None:
        values, bound = self._args(d)
        set_channels = []
        for name, e in bound.items():
            if name not in CHANNELS:
                continue
            t, _ = CHANNELS[name]
            nid = self.r.expr(e, None)
            nid = self.r.as_declared(nid, t, e.span, f"the material channel '{name}' is {t}")
            self.r.graph.outputs[channel_output(d.name, name)] = nid
            self.r.graph.output_spans[channel_output(d.name, name)] = e.span
            set_channels.append(name)
            if name == "normal":
                self._check_normal_space(nid, e, values["normal_space"], d.name)
        scene.materials[d.name] = Material(d.name, tuple(set_channels), d.span, values["normal_space"])

    def _check_normal_space(self, nid: int, e: ast.Expr, space: str, material: str) -> None:
        """A relief op's result given in another space than the material takes is a mistake."""
        node = self.r.graph.nodes[nid]
        given = {"bump": node.attr("space"), "normal_from_map": node.attr("space"),
                 "blend_normals": "tangent"}.get(node.op)
        if given is not None and given != space:
            raise CompileError(Diagnostic(
                f"'{node.op}' gives a {given}-space normal here, but material '{material}' takes its normal "
                f"in {space} space", e.span,
                hint=f"add 'normal_space: {given}' to the material" if given != "tangent" else
                     "remove 'normal_space', or give the op the material's space"))

    def _object(self, scene: Scene, d: ast.SceneDecl) -> None:
        v, bound = self._args(d)
        shape = d.call.callee
        if v["material"] in self.failed_materials:
            raise CompileError([])  # its material's own mistake is the one to read
        if v["material"] not in scene.materials:
            names = list(scene.materials)
            raise CompileError(Diagnostic(f"unknown material '{v['material']}'", bound["material"].span,
                                          hint=did_you_mean(v["material"], names) or
                                          ("materials: " + ", ".join(names) if names else
                                           "declare one, e.g. 'material m = surface(albedo: #808080)'")))
        scale = v["scale"]
        if any(abs(s) < 1e-9 for s in scale):
            raise CompileError(Diagnostic("an object's scale cannot be zero", bound["scale"].span))
        size: tuple[float, ...] = ()
        if shape == "plane" and v.get("size") is not None:
            size = tuple(v["size"])
        elif shape == "box":
            size = tuple(v["size"])
        elif shape == "sphere":
            size = tuple(v["radius"])
        elif shape == "cylinder":
            size = (v["radius"][0], v["height"][0])
        if any(not s > 0 for s in size):
            key = next((k for k in ("size", "radius", "height") if k in bound), None)
            raise CompileError(Diagnostic(f"a {shape} must have a positive size", (bound[key] if key else d.call).span))
        mesh = None
        if shape == "mesh":
            mesh = self._mesh(d, v["file"], bound["file"].span, scene.materials[v["material"]])
        disp = self._displacement(d, v, bound, size, mesh)
        scene.objects.append(SceneObject(d.name, shape, v["material"], len(scene.objects),
                                         object_matrix(v["translate"], v["rotate"], scale), size, mesh, d.span,
                                         disp))

    def _displacement(self, d: ast.SceneDecl, v: dict, bound: dict, size: tuple, mesh: Any):
        """The object's checked ``displacement`` arguments, its height kept as a graph output."""
        shape = d.call.callee
        knobs = ("displacement_scale", "tessellation", "edge_pixels")
        if "displacement" not in bound:
            for k in knobs:
                if k in bound:
                    raise CompileError(Diagnostic(f"'{k}' does nothing without 'displacement'", bound[k].span,
                                                  hint="add 'displacement: <height>', or remove it"))
            return None
        e = bound["displacement"]
        nid = self.r.as_declared(self.r.expr(e, None), FLOAT, e.span, "a displacement is a float height")
        g = self.r.graph
        read = sorted({g.nodes[n].attr("name") for n in g.reachable([nid]) if g.nodes[n].op == "input"})
        wrong = [i for i in read if i not in displace.VERTEX_INPUTS]
        if wrong:
            raise CompileError(Diagnostic(
                f"a displacement is evaluated at the vertices, where there is no '{wrong[0]}'", e.span,
                hint="it may read " + ", ".join(displace.VERTEX_INPUTS)))
        if shape == "plane" and not size:
            raise CompileError(Diagnostic("an infinite plane cannot be displaced", e.span,
                                          hint="give the plane a size, e.g. 'size: (4, 4)'"))
        if mesh is not None and not mesh.has_uv and "uv" in read:
            raise CompileError(Diagnostic(f"the displacement reads uv, but the mesh '{v['file']}' has no "
                                          "texture coordinates", e.span,
                                          hint="add vt coordinates to the OBJ, or read position instead of uv"))
        scale = v["displacement_scale"][0]
        if not math.isfinite(scale):
            raise CompileError(Diagnostic(f"the displacement scale must be a finite number, not {scale}",
                                          bound["displacement_scale"].span))
        if "tessellation" in bound:
            n = v["tessellation"][0]
            if not (math.isfinite(n) and n == int(n) and 1 <= n <= displace.MAX_TESSELLATION):
                raise CompileError(Diagnostic(
                    f"the tessellation is a whole number of segments per edge from 1 to "
                    f"{displace.MAX_TESSELLATION}, not {n:g}", bound["tessellation"].span))
            n = int(n)
        else:
            n = 1 if shape == "mesh" else displace.PRIMITIVE_TESSELLATION
        base = mesh.count if mesh is not None else {"plane": 2, "sphere": 4, "box": 12, "cylinder": 12}[shape]
        if base * n * n > displace.MAX_TRIANGLES:
            raise CompileError(Diagnostic(
                f"tessellation {n} makes {base * n * n} triangles, more than the {displace.MAX_TRIANGLES} "
                "a displaced object may have", bound.get("tessellation", e).span))
        pixels = None
        if "edge_pixels" in bound:
            pixels = v["edge_pixels"][0]
            if not (math.isfinite(pixels) and pixels >= 0.5):
                raise CompileError(Diagnostic(f"'edge_pixels' is a length on screen of at least 0.5 pixel, "
                                              f"not {pixels:g}", bound["edge_pixels"].span))
        output = displace.output_name(d.name)
        g.outputs[output] = nid
        g.output_spans[output] = e.span
        return displace.Displacement(output, float(scale), n, pixels, e.span)

    def _reads_op(self, material: Material, op: str, **attrs: str) -> bool:
        """Whether a channel of ``material`` reaches a node of ``op`` with these attributes."""
        g = self.r.graph
        roots = [g.outputs[channel_output(material.name, c)] for c in material.channels
                 if channel_output(material.name, c) in g.outputs]
        return any(g.nodes[n].op == op and all(g.nodes[n].attr(k) == v for k, v in attrs.items())
                   for n in g.reachable(roots))

    def _mesh(self, d: ast.SceneDecl, file: str, span: Span, material: Material) -> Any:

        path = Path(d.span.file).resolve().parent / file
        try:
            m = meshes.load_obj(str(path))
        except meshes.MeshError as e:
            where = f"{file}:{e.line}: " if getattr(e, "line", None) else ""
            raise CompileError(Diagnostic(f"cannot use mesh '{file}': {where}{e}", span)) from None
        # The tangent frame comes from uv's derivatives: a normal map needs uvs as much as uv does.
        needs = [what for what, used in (
            ("reads uv", self.r.reads_input(material, "uv")),
            ("reads the tangent frame", self.r.reads_input(material, "tangent") or
             self.r.reads_input(material, "bitangent")),
            ("has a normal map", "normal" in material.channels and material.normal_space == "tangent"),
            ("bumps with form: blinn", self._reads_op(material, "bump", form="blinn"))) if used]
        if not m.has_uv and needs:
            raise CompileError(Diagnostic(f"the mesh '{file}' has no texture coordinates, but its material "
                                          f"'{material.name}' {needs[0]}", span,
                                          hint="add vt coordinates to the OBJ, or map the material by "
                                               "position (planar, box_uv, triplanar_weights)"))
        return m
