"""The scene pass: a scene file becomes one graph that both backends evaluate per pixel.

    camera ray (from the screen point uv) → every object intersected in its own space → nearest hit
    → the surface inputs there (position, normal, uv, ...) → the materials' channels (the file's own
    nodes, their inputs replaced by those values) → shading (lights, environment) → output `color`

Because it is all IR, the derive pass that runs next differentiates through the intersection: a
material's `dx(uv)` is the ray differential (Igehy 1999) of its texture coordinate, exact for the
analytic primitives, and mip levels, anisotropy and the tangent frame follow from it.  What nothing
reads is pruned, so a scene pays only for the effects it uses; each effect's nodes are marked
(op ``effect``) for ``texgraph compile --explain``.  docs/scenes.md gives every formula.
"""
from __future__ import annotations

import math
import numpy as np

from ..diagnostics import Span
from ..inputs import INPUTS
from ..ir import Graph, Node, ParamInfo
from ..ops.composite import Expander
from ..ops.registry import get
from ..passes.fold import constant_value
from ..types import COLOR, FLOAT, RGBA, VEC2, VEC3, VEC4
from . import displace
from .ir import IR
from .model import CHANNELS, Environment, Scene, SceneObject, channel_output

EPSILON_T = 1e-4  # nearest accepted hit distance: a ray never hits the surface it starts on
MISS = 1e30  # the distance of no hit
TINY = 1e-30  # a zero direction component, replaced by this in the box's slab test
MIN_ALPHA = 2e-3  # GGX α is max(roughness², this): a perfect mirror's highlight is a delta


def run(graph: Graph, force_effects: bool = False) -> Graph:
    """The scene graph of a scene file (a file without a scene is returned unchanged).
    ``force_effects`` builds every shading effect whether the scene needs it or not (a tangent
    frame and normal mapping on every object, GGX specular and environment reflections on every
    material): the baseline that benchmarks/scene_effects.py measures the economy against."""
    if graph.scene is None:
        return graph
    return _Assembler(graph, force_effects).build()


class _SurfaceExpander(Expander):
    """Expands a composite of a material's graph into the scene graph with the built-in inputs
    its builder reads (``bump`` reads ``world_position``, ``world_normal``, ``uv``, the tangent
    frame) replaced by the hit's values, as :meth:`_Assembler._copy` replaces the file's own."""

    def __init__(self, assembler: "_Assembler"):
        super().__init__(assembler.out, keep_native=True)
        self.assembler = assembler

    def op(self, op_name: str, args, type, **attrs) -> int:
        if op_name == "input" and attrs.get("name") in INPUTS:
            return self.assembler.surface(attrs["name"], self.span)
        return super().op(op_name, args, type, **attrs)


class _Assembler:
    def __init__(self, src: Graph, force_effects: bool = False):
        self.src = src
        self.force = force_effects
        self.scene: Scene = src.scene
        self.out = Graph(params=dict(src.params), source=src.source, imports=list(src.imports),
                         textures=dict(src.textures), warnings=list(src.warnings), scene=src.scene)
        self.b = IR(self.out)
        self.remap: dict[int, int] = {}
        self.memo: dict[str, int] = {}

    # ================================================================ geometry
    def build(self) -> Graph:
        b, scene = self.b, self.scene
        cam = scene.camera
        b.span = cam.span
        self.screen = b.input("uv", VEC2)
        aspect = b.input("aspect", FLOAT)
        r, u, f = cam.frame()
        self.frame = (r, u, f)
        n = b.sub(b.mul(self.screen, b.c(2.0)), b.c(1.0))
        nx, ny = b.swizzle(n, 0), b.swizzle(n, 1)
        if cam.kind == "perspective":
            k = cam.tan_half
            d = b.sum(b.c(f, VEC3), b.mul(b.mul(nx, b.mul(aspect, b.c(k))), b.c(r, VEC3)),
                      b.mul(b.mul(ny, b.c(k)), b.c(u, VEC3)))
            self.dir = b.normalize(d)
            self.origin = b.c(cam.eye, VEC3)
        else:
            half = cam.height / 2
            self.origin = b.sum(b.c(cam.eye, VEC3), b.mul(b.mul(nx, b.mul(aspect, b.c(half))), b.c(r, VEC3)),
                                b.mul(b.mul(ny, b.c(half)), b.c(u, VEC3)))
            self.dir = b.c(f, VEC3)
        for o in scene.objects:  # a displaced object's height, compiled for its vertices
            if o.displacement is not None:
                scene.heights[o.index] = displace.compile_height(self.src, o.displacement.output)
        self.hits = [self._intersect(o) for o in scene.objects]
        self._nearest()
        outputs: dict[str, int] = {}
        spans: dict[str, Span | None] = {}
        b.span = None
        outputs["color"] = self._shade()
        spans["color"] = cam.span
        for name, nid in self.src.outputs.items():
            if "." in name:
                continue  # a material channel: shaded above
            value = self._copy(nid)
            zero = b.c(0.0, self.b.type(value))
            outputs[name] = b.select(self.hit, value, zero)
            spans[name] = self.src.output_spans.get(name)
        self.out.outputs, self.out.output_spans = outputs, spans
        return self.out

    def _intersect(self, obj: SceneObject) -> dict[str, int]:
        """Object ``obj``'s hit: ``valid`` (bool), ``t``, and object-space ``p``, ``n``, ``uv``."""
        b = self.b
        b.span = obj.span
        m = obj.matrix
        inv = np.linalg.inv(m)
        o = b.matvec(inv[:3, :3], self.origin, inv[:3, 3])
        d = b.matvec(inv[:3, :3], self.dir)
        disp = obj.displacement
        hit = getattr(self, "_mesh" if disp is not None else f"_{obj.shape}")(obj, o, d)
        hit["t"] = b.effect(hit["t"], f"{obj.shape} {obj.name}")
        if disp is not None:  # drawn by the mesh pass: tessellated, displaced by a vertex stage
            b.span = disp.span
            how = (f"tessellation {disp.tessellation}" + (f", adaptive to {disp.edge_pixels:g} px"
                                                          if disp.edge_pixels is not None else ""))
            hit["t"] = b.op("effect", (hit["t"],), b.type(hit["t"]),
                            name=f"displacement of {obj.shape} {obj.name} ({how}; vertex stage on GL)",
                            by="displacement")
            b.span = obj.span
        return hit

    def _quadratic(self, o: int, d: int, radius: float) -> tuple[int, int, int]:
        """The roots (near, far) of |o + t·d|² = r² and whether there are any, in the robust form
        of Haines et al. (Ray Tracing Gems, ch. 7): the discriminant from the ray's closest approach."""
        b = self.b
        a = b.dot(d, d)
        bb = b.dot(o, d)
        closest = b.sub(o, b.mul(d, b.div(bb, a)))
        disc = b.sub(b.c(radius * radius), b.dot(closest, closest))  # divided by a
        real = b.cmp("ge", disc, b.c(0.0))
        sq = b.fn("sqrt", b.mul(a, b.fn("max", disc, b.c(0.0))))
        q = b.neg(b.add(bb, b.select(b.cmp("ge", bb, b.c(0.0)), sq, b.neg(sq))))
        c = b.sub(b.dot(o, o), b.c(radius * radius))
        ta, tb = b.div(q, a), b.div(c, q)
        return b.fn("min", ta, tb), b.fn("max", ta, tb), real

    def _first(self, near: int, far: int) -> tuple[int, int]:
        """The nearer root in front of the ray, and whether one is."""
        b = self.b
        eps = b.c(EPSILON_T)
        t = b.select(b.cmp("gt", near, eps), near, far)
        return t, b.cmp("gt", t, eps)

    def _sphere(self, obj: SceneObject, o: int, d: int) -> dict[str, int]:
        b = self.b
        near, far, real = self._quadratic(o, d, obj.size[0])
        t, ahead = self._first(near, far)
        p = b.add(o, b.mul(d, t))
        return {"valid": b.both(real, ahead), "t": t, "p": p, "n": b.normalize(p),
                "uv": b.op("spherical", (p, b.c(0.0, VEC3)), VEC2)}

    def _plane(self, obj: SceneObject, o: int, d: int) -> dict[str, int]:
        b = self.b
        t = b.div(b.neg(b.swizzle(o, 1)), b.swizzle(d, 1))
        x = b.add(b.swizzle(o, 0), b.mul(b.swizzle(d, 0), t))
        z = b.add(b.swizzle(o, 2), b.mul(b.swizzle(d, 2), t))
        p = b.vec(x, b.c(0.0), z)  # on the plane exactly: a 3D pattern sees y = 0, not rounding noise
        valid = b.cmp("gt", t, b.c(EPSILON_T))
        if obj.size:
            w, depth = obj.size
            for coord, extent in ((x, w), (z, depth)):
                valid = b.both(valid, b.cmp("le", b.fn("abs", coord), b.c(extent / 2)))
            uv = b.vec2(b.add(b.mul(x, b.c(1 / w)), b.c(0.5)), b.sub(b.c(0.5), b.mul(z, b.c(1 / depth))))
        else:
            uv = b.vec2(x, b.neg(z))
        return {"valid": valid, "t": t, "p": p, "n": b.c((0.0, 1.0, 0.0), VEC3), "uv": uv}

    def _box(self, obj: SceneObject, o: int, d: int) -> dict[str, int]:
        b = self.b
        size = np.asarray(obj.size)
        half = b.c(size / 2, VEC3)
        safe = b.op("select_lt", (b.fn("abs", d), b.c(TINY, VEC3), b.c(TINY, VEC3), d), VEC3)
        t1 = b.div(b.sub(b.neg(half), o), safe)
        t2 = b.div(b.sub(half, o), safe)
        lo, hi = b.fn("min", t1, t2), b.fn("max", t1, t2)
        near = b.fn("max", b.fn("max", b.swizzle(lo, 0), b.swizzle(lo, 1)), b.swizzle(lo, 2))
        far = b.fn("min", b.fn("min", b.swizzle(hi, 0), b.swizzle(hi, 1)), b.swizzle(hi, 2))
        t, ahead = self._first(near, far)
        p = b.add(o, b.mul(d, t))
        q = b.div(p, half)
        a = b.fn("abs", q)
        ax, ay, az = (b.swizzle(a, i) for i in range(3))
        unit = []
        for i in range(3):
            s = b.select(b.cmp("ge", b.swizzle(q, i), b.c(0.0)), b.c(1.0), b.c(-1.0))
            axis = [b.c(0.0)] * 3
            axis[i] = s
            unit.append(b.vec(*axis))
        x_major = b.both(b.cmp("ge", ax, ay), b.cmp("ge", ax, az))
        normal = b.select(x_major, unit[0], b.select(b.cmp("ge", ay, az), unit[1], unit[2]))
        local = b.add(b.div(p, b.c(size, VEC3)), b.c(0.5))
        uv = b.op("box_uv", (local, normal), VEC2, plane="dominant")
        return {"valid": b.both(b.cmp("le", near, far), ahead), "t": t, "p": p, "n": normal, "uv": uv}

    def _cylinder(self, obj: SceneObject, o: int, d: int) -> dict[str, int]:
        b = self.b
        radius, height = obj.size
        h2 = b.c(height / 2)
        flat = np.diag([1.0, 0.0, 1.0])
        o_xz, d_xz = b.matvec(flat, o), b.matvec(flat, d)
        near, far, real = self._quadratic(o_xz, d_xz, radius)
        eps = b.c(EPSILON_T)

        def on_side(t: int) -> int:
            y = b.add(b.swizzle(o, 1), b.mul(b.swizzle(d, 1), t))
            return b.both(b.both(real, b.cmp("gt", t, eps)), b.cmp("le", b.fn("abs", y), h2))

        def on_cap(t: int) -> int:
            p = b.add(o, b.mul(d, t))
            r2 = b.add(b.mul(b.swizzle(p, 0), b.swizzle(p, 0)), b.mul(b.swizzle(p, 2), b.swizzle(p, 2)))
            return b.both(b.cmp("gt", t, eps), b.cmp("le", r2, b.c(radius * radius)))

        top = b.div(b.sub(h2, b.swizzle(o, 1)), b.swizzle(d, 1))
        bottom = b.div(b.sub(b.neg(h2), b.swizzle(o, 1)), b.swizzle(d, 1))
        cands = [(on_side(near), near), (on_side(far), far), (on_cap(top), top), (on_cap(bottom), bottom)]
        valid, t, part = self._choose(cands)
        p = b.add(o, b.mul(d, t))
        side_n = b.normalize(b.matvec(flat, p))
        cap_n = b.select(b.cmp("gt", b.swizzle(p, 1), b.c(0.0)), b.c((0.0, 1.0, 0.0), VEC3), b.c((0.0, -1.0, 0.0), VEC3))
        is_side = b.cmp("lt", part, b.c(1.5))
        cyl = b.op("cylindrical", (p, b.c(0.0, VEC3)), VEC2)
        side_uv = b.vec2(b.swizzle(cyl, 0), b.add(b.mul(b.swizzle(p, 1), b.c(1 / height)), b.c(0.5)))
        k = 1 / (2 * radius)
        cap_uv = b.vec2(b.add(b.mul(b.swizzle(p, 0), b.c(k)), b.c(0.5)), b.sub(b.c(0.5), b.mul(b.swizzle(p, 2), b.c(k))))
        return {"valid": valid, "t": t, "p": p, "n": b.select(is_side, side_n, cap_n),
                "uv": b.select(is_side, side_uv, cap_uv)}

    def _mesh(self, obj: SceneObject, o: int, d: int) -> dict[str, int]:
        """The mesh pass found the hit; the ray is intersected again with the hit triangle's plane
        (held constant over the pixel), so that the derive pass differentiates the ray there."""
        b = self.b
        record = self._mesh_input("mesh_hit", VEC4)
        valid = b.both(b.cmp("gt", b.swizzle(record, 3), b.c(0.5)), b.cmp("eq", b.swizzle(record, 1), b.c(float(obj.index))))
        anchor = self._mesh_input("mesh_object_position", VEC3)
        face = self._mesh_input("mesh_face_normal", VEC3)
        t = b.div(b.dot(b.sub(anchor, o), face), b.dot(d, face))
        p = b.add(o, b.mul(d, t))
        offset = b.sub(p, anchor)
        uv = b.add(self._mesh_input("mesh_uv", VEC2),
                   b.vec2(b.dot(self._mesh_input("mesh_grad_u", VEC3), offset),
                          b.dot(self._mesh_input("mesh_grad_v", VEC3), offset)))
        return {"valid": valid, "t": t, "p": p, "n": self._mesh_input("mesh_normal", VEC3), "uv": uv}

    def _mesh_input(self, name: str, type) -> int:
        key = f"input {name}"
        if key not in self.memo:
            self.memo[key] = self.b.effect(self.b.input(name, type), "mesh pass")
        return self.memo[key]

    def _choose(self, cands: list[tuple[int, int]]) -> tuple[int, int, int]:
        """The nearest valid candidate: (any valid, its t, its index as a float)."""
        b = self.b
        best, index = b.c(MISS), b.c(-1.0)
        for k, (valid, t) in enumerate(cands):
            take = b.both(valid, b.cmp("lt", t, best))
            best = b.select(take, t, best)
            index = b.select(take, b.c(float(k)), index)
        return b.cmp("ge", index, b.c(0.0)), best, index

    def _nearest(self) -> None:
        self.hit, self.t, self.index = self._choose([(h["valid"], h["t"]) for h in self.hits])

    def pick(self, values: list[int]) -> int:
        """Per pixel, ``values[k]`` of the object ``k`` the ray hit (``values[0]`` where it hit
        none: every such pixel shows the background)."""
        b = self.b
        acc = values[0]
        for k in range(1, len(values)):
            if values[k] != acc:
                acc = b.select(b.cmp("eq", self.index, b.c(float(k))), values[k], acc)
        return acc

    # ================================================================ surface inputs
    def surface(self, name: str, span: Span | None = None) -> int:
        """The node of surface input ``name`` at the hit (built once, on first use; ``span``: the
        place that first needs it, which ``--explain`` shows)."""
        if name in self.memo:
            return self.memo[name]
        b, objs = self.b, self.scene.objects
        outer, b.span = b.span, span
        r, u, f = self.frame
        view3 = np.stack([r, u, -f])
        if name == "position":
            v = self.pick([h["p"] for h in self.hits])
        elif name == "normal":
            v = self.pick([h["n"] for h in self.hits])
        elif name == "uv":
            v = self.pick([h["uv"] for h in self.hits])
        elif name == "world_position":
            # The object's own point carried to the world: a plane's points keep y exactly.
            v = self.pick([b.matvec(o.matrix[:3, :3], h["p"], o.matrix[:3, 3]) for o, h in zip(objs, self.hits)])
        elif name == "world_normal":
            v = self.pick([b.normalize(b.matvec(np.linalg.inv(o.matrix[:3, :3]).T, h["n"]))
                           for o, h in zip(objs, self.hits)])
        elif name == "eye_position":
            v = b.matvec(view3, self.surface("world_position"), -view3 @ np.asarray(self.scene.camera.eye, dtype=np.float64))
        elif name == "eye_normal":
            v = b.matvec(view3, self.surface("world_normal"))
        elif name == "view":
            v = b.neg(self.dir)
        elif name == "to_light":
            v = self._to_light(self.scene.lights[0])[0] if self.scene.lights else b.c(0.0, VEC3)
        elif name in ("tangent", "bitangent"):
            self._tangent_frame()
            v = self.memo[name]
        else:  # pragma: no cover - every input of INPUTS is handled
            raise AssertionError(name)
        self.memo[name] = v
        b.span = outer
        return v

    def _tangent_frame(self) -> None:
        """Tangent and bitangent.  A mesh has its own, interpolated per vertex (Lengyel's, from
        the mesh pass): smooth across its triangles.  Elsewhere they come from the derivatives of
        position and uv (Schüler 2013's cotangent frame): exact for the analytic primitives,
        because their derivatives are, and needing no per-vertex data."""
        b = self.b
        n = self.surface("world_normal")
        frames: list[tuple[int, int]] = []
        cotangent = None  # built once, and only if a primitive needs it
        for o in self.scene.objects:
            if o.shape == "mesh":
                record = self._mesh_input("mesh_tangent", VEC4)
                t = b.normalize(b.matvec(o.matrix[:3, :3], b.swizzle(record, 0, 1, 2)))
                frames.append((t, b.mul(b.cross(n, t), b.swizzle(record, 3))))
            else:
                cotangent = cotangent or self._cotangent_frame(n)
                frames.append(cotangent)
        self.memo["tangent"] = b.effect(self.pick([t for t, _ in frames]), "tangent frame")
        self.memo["bitangent"] = b.effect(self.pick([s for _, s in frames]), "tangent frame")

    def _cotangent_frame(self, n: int) -> tuple[int, int]:
        b = self.b
        p, uv = self.surface("world_position"), self.surface("uv")
        dp1, dp2 = b.op("dx", (p,), VEC3), b.op("dy", (p,), VEC3)
        duv1, duv2 = b.op("dx", (uv,), VEC2), b.op("dy", (uv,), VEC2)
        dp2perp, dp1perp = b.cross(dp2, n), b.cross(n, dp1)
        t = b.add(b.mul(dp2perp, b.swizzle(duv1, 0)), b.mul(dp1perp, b.swizzle(duv2, 0)))
        s = b.add(b.mul(dp2perp, b.swizzle(duv1, 1)), b.mul(dp1perp, b.swizzle(duv2, 1)))
        return b.normalize(t), b.normalize(s)

    def _copy(self, nid: int) -> int:
        """The file's node ``nid`` in the scene graph, its inputs replaced by the surface's."""
        if nid in self.remap:
            return self.remap[nid]
        src = self.src
        for k in sorted(src.reachable([nid])):
            if k in self.remap:
                continue
            n: Node = src.nodes[k]
            if n.op == "input" and n.attr("name") in INPUTS:
                self.remap[k] = self.surface(n.attr("name"), n.span)
            elif get(n.op).is_composite and get(n.op).glsl is None:
                # Expanded here, not by the expand pass: what its builder reads of the surface
                # (bump's position, normal and frame) is the hit's.
                expander = _SurfaceExpander(self)
                expander.span = n.span
                self.remap[k] = expander.op(n.op, tuple(self.remap[a] for a in n.args), n.type, **n.attr_dict)
            else:
                self.remap[k] = self.out.add(n.op, tuple(self.remap[a] for a in n.args), n.type, n.span, **n.attr_dict)
        return self.remap[nid]

    # ================================================================ shading
    def channel(self, material: str, name: str) -> int:
        key = channel_output(material, name)
        if key in self.src.outputs:
            return self._copy(self.src.outputs[key])
        t, default = CHANNELS[name]
        return self.b.c(default, t)

    def per_object(self, name: str) -> int:
        return self.pick([self.region(self.channel(o.material, name), o.material) for o in self.scene.objects])

    def region(self, value: int, material: str) -> int:
        """``value`` marked as needed only on the pixels of the objects that wear ``material``
        (constants are not marked: they cost nothing anywhere)."""
        if self.out.nodes[value].op == "const":
            return value
        objects = tuple(float(o.index) for o in self.scene.objects if o.material == material)
        return self.b.op("region", (value, self.index), self.b.type(value), objects=objects)

    def _is_zero(self, name: str) -> bool:
        """Whether channel ``name`` is the constant 0 on every object."""
        return self._is_everywhere(name, 0.0)

    def _is_everywhere(self, name: str, value: float) -> bool:
        """Whether channel ``name`` folds to the constant ``value`` on every object: then an effect
        that it scales to nothing is not built at all (not computed and multiplied by 0)."""
        for o in self.scene.objects:
            v = constant_value(self.out, self.channel(o.material, name))
            if v is None or any(x != value for x in v):
                return False
        return True

    def _env_lookup(self, direction: int, what: str) -> int:
        """The environment's radiance along ``direction`` (a unit vector)."""
        env: Environment = self.scene.environment
        b = self.b
        b.span = env.span
        if env.kind == "uniform":
            return b.c(env.color, COLOR)
        info = env.texture
        coord = b.op("latlong", (direction,), VEC2) if env.kind == "latlong" else direction
        ct = b.type(coord)
        defaults = dict(info.defaults)
        texel = b.op("sample", (coord, b.op("dx", (coord,), ct), b.op("dy", (coord,), ct)), RGBA,
                     tex=info.ref, wrap=defaults.get("wrap", "repeat" if env.kind == "latlong" else "clamp"),
                     filter=defaults.get("filter", "bilinear"), mip=defaults.get("mip", "linear"), aniso=1,
                     border=(0.0, 0.0, 0.0, 0.0))
        rgb = b.op("swizzle", (texel,), COLOR, index=(0, 1, 2))
        if env.intensity != 1.0:
            rgb = b.mul(rgb, b.c(env.intensity))
        return b.effect(rgb, what)

    def _ambient(self) -> tuple[float, float, float] | None:
        env = self.scene.environment
        if env is None:
            return None
        if env.ambient is not None:
            return env.ambient
        if env.kind == "uniform":
            return env.color
        texels = env.texture.texture.level(0)[..., :3]  # the mean of the image, as its coarsest level
        return tuple(float(x) * env.intensity for x in texels.reshape(-1, texels.shape[-1]).mean(axis=0))

    def _shade(self) -> int:
        b, scene = self.b, self.scene
        albedo = self.per_object("albedo")
        metallic = self.per_object("metallic")
        roughness = self.per_object("roughness")
        emission = self.per_object("emission")
        opacity = self.per_object("opacity")
        view = self.surface("view")
        ng = self.surface("world_normal")
        b.span = None
        behind = b.cmp("lt", b.dot(ng, view), b.c(0.0))
        facing = b.select(behind, b.neg(ng), ng)  # two-sided surfaces
        normals = [self._shading_normal(o, ng, behind, facing) for o in scene.objects]
        n = self.pick(normals)
        n_dot_v = b.fn("max", b.dot(n, view), b.c(1e-4))
        specular_on = self.force or not (self._is_zero("specular") and self._is_zero("metallic"))
        diffuse_w = b.mul(albedo, b.sub(b.c(1.0), metallic))
        f0 = None
        if specular_on:
            dielectric = b.mul(self.per_object("specular"), b.c(0.08))
            f0 = b.fn("mix", b.op("splat", (dielectric,), COLOR), albedo, b.op("splat", (metallic,), COLOR))
        alpha = b.fn("max", b.mul(roughness, roughness), b.c(MIN_ALPHA))
        a2 = b.mul(alpha, alpha)
        total = emission
        for light in scene.lights:
            if not self.force and not np.any(np.asarray(light.color) * light.intensity):
                continue  # a black light or one of intensity 0 adds nothing
            b.span = light.span
            radiance = b.c(np.asarray(light.color) * light.intensity, COLOR)
            to_light, d2 = self._to_light(light)
            if d2 is not None:
                radiance = b.div(radiance, d2)
            n_dot_l = b.fn("max", b.dot(n, to_light), b.c(0.0))
            diffuse = b.mul(diffuse_w, b.c(1 / math.pi))
            if specular_on:
                h = b.normalize(b.add(to_light, view))
                n_dot_h = b.fn("max", b.dot(n, h), b.c(0.0))
                v_dot_h = b.fn("max", b.dot(view, h), b.c(0.0))
                denom = b.add(b.mul(b.mul(n_dot_h, n_dot_h), b.sub(a2, b.c(1.0))), b.c(1.0))
                dist = b.div(a2, b.mul(b.c(math.pi), b.mul(denom, denom)))
                one_minus_a2 = b.sub(b.c(1.0), a2)

                def lam(x: int) -> int:
                    return b.fn("sqrt", b.add(b.mul(b.mul(x, x), one_minus_a2), a2))

                vis = b.div(b.c(0.5), b.add(b.mul(n_dot_l, lam(n_dot_v)), b.mul(n_dot_v, lam(n_dot_l))))
                fresnel = self._schlick(f0, v_dot_h)
                spec = b.mul(fresnel, b.mul(dist, vis))
                diffuse = b.mul(diffuse, b.sub(b.c(1.0), fresnel))
                brdf = b.add(diffuse, spec)
            else:
                brdf = diffuse
            direct = b.mul(b.mul(brdf, radiance), n_dot_l)
            if light is scene.lights[0] and not self._is_everywhere("shadow", 1.0):
                # the materials' shadow toward the first light (parallax_shadow), where one is set
                direct = b.mul(direct, b.effect(self.per_object("shadow"), f"shadow channel for light {light.name}"))
            total = b.add(total, b.effect(direct, f"{light.kind} light {light.name}"))
        env = scene.environment
        b.span = env.span if env else None
        ambient = self._ambient()
        if ambient is not None and any(ambient):
            total = b.add(total, b.mul(diffuse_w, b.c(ambient, COLOR)))
        # The reflection is scaled by the gloss 1 − roughness: with roughness 1 everywhere, by 0.
        if env is not None and specular_on and (self.force or not self._is_everywhere("roughness", 1.0)):
            r = b.op("reflection", (view, n), VEC3)
            fr = self._schlick(f0, n_dot_v)
            gloss = b.sub(b.c(1.0), roughness)
            total = b.add(total, b.mul(b.mul(self._env_lookup(r, "environment reflection"), fr), gloss))
        background = self._env_lookup(self.dir, "environment background") if env is not None else b.c(0.0, COLOR)
        b.span = None
        surface = b.fn("mix", background, total, b.op("splat", (b.fn("clamp", opacity, b.c(0.0), b.c(1.0)),), COLOR))
        return b.select(self.hit, surface, background)

    def _to_light(self, light) -> tuple[int, int | None]:
        """The unit vector from the hit toward ``light``, and for a point light the squared
        distance to it (None for a directional light, whose direction is a constant)."""
        b = self.b
        if light.kind == "directional":
            v = -np.asarray(light.vector, dtype=np.float64)
            return b.c(v / np.linalg.norm(v), VEC3), None
        lv = b.sub(b.c(light.vector, VEC3), self.surface("world_position"))
        d2 = b.dot(lv, lv)
        return b.div(lv, b.fn("sqrt", d2)), d2

    def _shading_normal(self, o: SceneObject, ng: int, behind: int, facing: int) -> int:
        """Object ``o``'s shading normal: ``facing`` (the geometric normal turned toward the eye),
        bent by its material's ``normal`` channel in the material's ``normal_space``
        (docs/relief.md).  Where the channel is the unperturbed normal, exactly ``facing``; a
        surface seen from behind takes the bent normal negated (its bumps are the front's)."""
        b = self.b
        mat = self.scene.materials[o.material]
        space = mat.normal_space
        bends = "normal" in mat.channels and not (space == "tangent" and self._default_normal(o.material))
        if not bends and not self.force:
            return facing
        if bends:
            c = self.channel(o.material, "normal")
        else:  # forced normal mapping: the tangent frame's, with a normal no compiler can fold
            c, space = self._forced_normal(), "tangent"
        flip = b.select(behind, b.c(-1.0), b.c(1.0))
        if space == "tangent":
            t, s = self.surface("tangent", mat.span), self.surface("bitangent", mat.span)
            x, y = b.swizzle(c, 0), b.swizzle(c, 1)
            flat = b.both(b.cmp("eq", x, b.c(0.0)), b.cmp("eq", y, b.c(0.0)))
            across = b.mul(b.add(b.mul(t, x), b.mul(s, y)), flip)
            bent = b.normalize(b.add(across, b.mul(facing, b.swizzle(c, 2))))
        else:
            b.span = mat.span
            if space == "object":
                unbent = self.surface("normal")
                world = b.matvec(np.linalg.inv(o.matrix[:3, :3]).T, c)
            else:
                unbent, world = ng, c
            flat = b.cmp("eq", b.length(b.sub(c, unbent)), b.c(0.0))
            bent = b.mul(b.normalize(world), flip)
            bent = b.effect(bent, f"{space}-space normal of material {o.material}")
            b.span = None
        return self.region(b.select(flat, facing, bent), o.material)

    def _default_normal(self, material: str) -> bool:
        """Whether ``material``'s tangent-space ``normal`` is the default (0, 0, 1): not set, or
        written out or folded to it (then no tangent frame is built for it)."""
        if "normal" not in self.scene.materials[material].channels:
            return True
        v = constant_value(self.out, self.channel(material, "normal"))
        return v is not None and tuple(v) == (0.0, 0.0, 1.0)

    def _forced_normal(self) -> int:
        """The flat tangent-space normal as a uniform: forced normal mapping that no GLSL compiler
        can fold away (a constant (0, 0, 1) would let it drop the tangent frame)."""
        if "forced_normal" not in self.out.params:
            self.out.params["forced_normal"] = ParamInfo("forced_normal", VEC3, (0.0, 0.0, 1.0), None, None)
        return self.b.op("param", (), VEC3, name="forced_normal")

    def _schlick(self, f0: int, cosine: int) -> int:
        b = self.b
        m = b.sub(b.c(1.0), cosine)
        m2 = b.mul(m, m)
        m5 = b.mul(b.mul(m2, m2), m)
        return b.add(f0, b.mul(b.sub(b.c(1.0, COLOR), f0), m5))
