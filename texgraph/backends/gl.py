"""The GL runner: compiles the standalone glsl330 shader with moderngl on a headless EGL context
(a GPU, or Mesa's llvmpipe on a plain CPU machine) and reads the outputs back from float targets.
Linked programs are kept between runs as program binaries where the driver offers them
(:mod:`.programcache`), so a second render of an unchanged graph skips compiling and linking."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..diagnostics import CompileError, Diagnostic
from ..glsl import names
from ..inputs import MESH_INPUTS
from ..ir import Graph
from ..passes import effects
from . import gltextures as texgl, programcache
from .glcontext import INSTALL_HINT, MAX_SIZE, VERTEX, GLUnavailable, context, renderer
from .glsl import DIALECTS, Emitter, gbuffer_sampler, generate

__all__ = ["INSTALL_HINT", "MAX_SIZE", "VERTEX", "GLUnavailable", "Prepared", "context", "render", "renderer"]

@dataclass
class _Program:
    program: object
    vao: object
    outputs: list[str]


def _build(graph: Graph) -> _Program:
    ctx = context()
    code = generate(graph, "glsl330", standalone=True).code
    try:
        program = programcache.program(ctx, VERTEX, code)
    except Exception as e:  # the shader is ours: a failure here is a texgraph bug, say so clearly
        raise RuntimeError(f"the generated GLSL did not compile on {renderer()}:\n{e}") from None
    # A program loaded from a binary draws its attribute-less triangle itself.
    vao = program if isinstance(program, programcache.BinaryProgram) else ctx.vertex_array(program, [])
    return _Program(program, vao, list(graph.outputs))


def _set_uniform(program, name: str, value) -> None:
    if name not in program:
        return  # optimised away by the driver
    u = program[name]
    v = tuple(value)
    u.value = v[0] if len(v) == 1 else v


def render(graph: Graph, width: int, height: int, *, params: dict[str, tuple] | None = None,
           outputs: list[str] | None = None, extra: dict | None = None) -> dict[str, np.ndarray]:
    """Render the named outputs (all by default) into ``(height, width, channels)`` float32 arrays,
    row 0 at the top, as the interpreter does.  More outputs than the driver has draw buffers
    (8 on llvmpipe) are rendered in several passes.  ``extra``: renderer inputs (a scene's mesh
    pass), each a ``(height·width, C)`` array (row 0 at the top) or a moderngl RGBA32F texture."""
    if not (0 < width <= MAX_SIZE and 0 < height <= MAX_SIZE):
        raise CompileError(Diagnostic(f"image size {width}x{height} is outside 1..{MAX_SIZE}", None))
    names = list(outputs or graph.outputs)
    info = context().info
    per_pass = min(info["GL_MAX_DRAW_BUFFERS"], info["GL_MAX_COLOR_ATTACHMENTS"], DIALECTS["glsl330"].max_fragment_outputs)
    result: dict[str, np.ndarray] = {}
    for i in range(0, len(names), per_pass):
        result.update(_render_pass(_with_outputs(graph, names[i:i + per_pass]), width, height, params,
                                   extra or {}))
    return result


def _gbuffer_texture(ctx, value, width: int, height: int):
    """(texture, owned): a renderer input as an RGBA32F texture, GL rows (bottom first)."""
    if not isinstance(value, np.ndarray):
        return value, False
    img = np.zeros((height, width, 4), dtype=np.float32)
    a = value.reshape(height, width, -1)
    img[:, :, :a.shape[2]] = a
    tex = ctx.texture((width, height), 4, np.ascontiguousarray(img[::-1]).tobytes(), dtype="f4")
    tex.filter = (ctx.NEAREST, ctx.NEAREST)
    return tex, True


def _with_outputs(graph: Graph, names: list[str]) -> Graph:
    g = graph.rebuild(list(graph.nodes), {n.id: n.id for n in graph.nodes})
    g.outputs = {name: graph.outputs[name] for name in names}
    return g


def _render_pass(graph: Graph, width: int, height: int, params: dict[str, tuple] | None,
                 extra: dict) -> dict[str, np.ndarray]:
    """Every output of ``graph`` (at most one per draw buffer) in one draw."""
    with Prepared(graph, width, height, params, extra) as frame:
        frame.draw()
        return frame.images()


class Prepared:
    """A graph ready to draw: program linked, uniforms set, textures and renderer inputs bound,
    float targets attached.  ``draw()`` renders a frame (and waits for it), ``images()`` reads the
    outputs back; what the frame time of a benchmark measures is ``draw()`` alone."""

    def __init__(self, graph: Graph, width: int, height: int, params: dict[str, tuple] | None = None,
                 extra: dict | None = None):
        ctx = self.ctx = context()
        self.graph, self.width, self.height = graph, width, height
        self.owned: list = []
        self.samplers: list = []  # GL sampler objects of the hardware path, released with the frame
        self.prog = prog = _build(graph)
        try:
            for name, p in graph.params.items():
                if name in graph.used_params():
                    _set_uniform(prog.program, names.param(name), (params or {}).get(name, p.default))
            _set_uniform(prog.program, names.RESOLUTION, (float(width), float(height)))
            # One unit per sampler uniform.  A texture is uploaded once per layout (a cube map's
            # hardware path is a GL cube map, its explicit path a 2D array); a hardware uniform also
            # binds a sampler object with its state, so one texture can be read several ways.
            slots = Emitter(graph).slots()
            mipmapped = effects.textures_with_mips(graph)
            uploads: dict[tuple[str, bool], object] = {}
            for slot in slots:
                tex = graph.textures[slot.texture].texture
                key = (slot.texture, slot.hardware is not None and tex.kind == "cube")
                if key not in uploads:  # uploads use unit 0
                    uploads[key] = texgl.upload(ctx, tex, hardware=key[1], mips=slot.texture in mipmapped)
                    self.owned.append(uploads[key])
            for unit, slot in enumerate(slots):
                kind = graph.textures[slot.texture].texture.kind
                uploads[(slot.texture, slot.hardware is not None and kind == "cube")].use(unit)
                if slot.hardware is not None:
                    self.samplers.append(texgl.make_sampler(ctx, kind, slot.hardware))
                    self.samplers[-1].use(unit)
                _set_uniform(prog.program, slot.glsl_name, (unit,))
            unit = len(slots)
            for name in graph.used_inputs():
                if name in MESH_INPUTS:
                    if name not in (extra or {}):
                        raise ValueError(f"the graph reads the renderer input '{name}', which was not given")
                    tex, own = _gbuffer_texture(ctx, extra[name], width, height)
                    if own:
                        self.owned.append(tex)
                    tex.use(unit)
                    _set_uniform(prog.program, gbuffer_sampler(name), (unit,))
                    unit += 1
            self.targets = [ctx.texture((width, height), 4, dtype="f4") for _ in prog.outputs]
            self.owned.extend(self.targets)
            self.fbo = ctx.framebuffer(color_attachments=self.targets)
        except BaseException:
            self.release()
            raise

    def draw(self) -> None:
        self.fbo.use()
        self.ctx.viewport = (0, 0, self.width, self.height)
        self.prog.vao.render(mode=self.ctx.TRIANGLES, vertices=3)
        self.ctx.finish()

    def images(self) -> dict[str, np.ndarray]:
        result = {}
        for i, name in enumerate(self.prog.outputs):
            raw = np.frombuffer(self.fbo.read(components=4, attachment=i, dtype="f4"), dtype=np.float32)
            img = raw.reshape(self.height, self.width, 4)[::-1]  # GL rows start at the bottom
            channels = self.graph.output_type(name).width
            result[name] = np.ascontiguousarray(img[:, :, :channels])
        return result

    def release(self) -> None:
        if getattr(self, "fbo", None) is not None:
            self.fbo.release()
        if self.samplers:  # later draws on these units read their textures' own state again
            self.ctx.clear_samplers(0, len(self.owned) + len(self.samplers))
        for smp in self.samplers:
            smp.release()
        for t in self.owned:
            t.release()
        self.prog.vao.release()
        self.prog.program.release()

    def __enter__(self) -> "Prepared":
        return self

    def __exit__(self, *exc) -> None:
        self.release()
