"""Texture sampling on GL (llvmpipe through moderngl) against the numpy sampler, with the same
uploaded pyramid: the explicit texelFetch path within float rounding, the hardware sampler within
a bound derived from hardware filtering's documented precision, every wrap x interpolation x mip
mode, NPOT pyramids and the hard cases; the GLSL validates for every target."""
from __future__ import annotations

import itertools
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from texgraph.backends.gl import VERTEX
from texgraph.io import color
from texgraph.textures import FILTERS, MIPS, WRAPS, Sampler, Texture, load, sample
from texgraph.backends import gltextures as texgl
from texgraph.textures import glsl as texglsl
from texgraph.textures.sampling import filter_level, finite_derivative, reduce
from texgraph.textures.texture import KINDS as ALL_KINDS

U = 2.0**-24  # float32 unit roundoff
ROOT = Path(__file__).resolve().parents[1]
DIMS = {"1d": 1, "2d": 2, "3d": 3, "2darray": 2}
KINDS = tuple(k for k in ALL_KINDS if k not in ("cube", "udim"))  # cube maps: test_texture_cube.py; UDIM sets: test_udim.py
rng = np.random.default_rng(7)
TEXTURES = {  # small, NPOT on every axis, random texels in [0, 1)
    "1d": Texture.from_array(rng.random((1, 11, 2)).astype(np.float32), "1d"),
    "2d": Texture.from_array(rng.random((7, 13, 3)).astype(np.float32)),
    "3d": Texture.from_array(rng.random((5, 6, 7, 2)).astype(np.float32), "3d"),
    "2darray": Texture.from_array(rng.random((3, 5, 7, 4)).astype(np.float32), "2darray"),
}
# The hard cases ride along with random points: zero, tiny, huge, infinite and NaN derivatives
# (Pmin = 0 among them), coordinates far outside [0, 1], infinite and NaN, exact texel boundaries.
HARD_C = [0.0, 1.0, 2.0 / 13, 3.0 / 7, -1e-30, 1e6 + 0.3, -1e30, 1e30, np.inf, -np.inf, np.nan, 0.5]
HARD_D = [0.0, 0.0, 1e-30, 1e30, np.inf, -np.inf, np.nan, 0.5, 0.0, 3.0, 1e-3, 0.0]


def points(kind: str, count: int = 244):
    """Coordinates and derivatives: ``count`` random points, then the hard cases."""
    r = np.random.default_rng(11)
    n = count + len(HARD_C)
    coords = [np.concatenate([r.uniform(-2, 3, count), np.roll(HARD_C, k)]) for k in range(DIMS[kind])]
    if kind == "2darray":
        coords.append(np.concatenate([r.uniform(-1, 4, count), HARD_C]))
    dx = [np.concatenate([r.normal(0, 0.15, count), np.roll(HARD_D, k)]) for k in range(DIMS[kind])]
    dy = [np.concatenate([r.normal(0, 0.08, count), np.roll(HARD_D, k + 3)]) for k in range(DIMS[kind])]
    assert all(len(a) == n for a in coords + dx + dy)
    return coords, dx, dy


def llvmpipe(ctx) -> bool:
    return "llvmpipe" in ctx.info["GL_RENDERER"]


def gl_eval(ctx, expr: str, x: np.ndarray) -> np.ndarray:
    """``expr`` (GLSL, of float x) evaluated on GL at each of the float32 values ``x``."""
    w = 256
    h = -(-len(x) // w)
    data = np.zeros(w * h, np.float32)
    data[:len(x)] = x
    src = ctx.texture((w, h), 1, data.tobytes(), dtype="f4")
    out = ctx.texture((w, h), 1, dtype="f4")
    fbo = ctx.framebuffer(color_attachments=[out])
    program = ctx.program(vertex_shader=VERTEX, fragment_shader=f"""#version 330 core
uniform sampler2D tg_x;
out float tg_y;
void main() {{ float x = texelFetch(tg_x, ivec2(gl_FragCoord.xy), 0).r; tg_y = {expr}; }}""")
    try:
        src.use(0)
        program["tg_x"].value = 0
        fbo.use()
        ctx.viewport = (0, 0, w, h)
        ctx.vertex_array(program, []).render(mode=ctx.TRIANGLES, vertices=3)
        return np.frombuffer(fbo.read(components=1, dtype="f4"), np.float32)[:len(x)]
    finally:
        for o in (fbo, out, src, program):
            o.release()


@pytest.fixture(scope="module")
def transcendental_error(gl_context):
    """The absolute errors of the two transcendental functions in the sampler, GL's and numpy's
    float32 ones, measured against float64 on 2^16 arguments each: cos(π s) of the sharp weight
    (s in [0, 1)) and log2(ρ²) of the level (ρ² in [1, 2^30]).  The GLSL specification allows
    2^-11 for cos and 3 ULP for log2; the bound uses what this driver really does."""
    s = (np.arange(65536, dtype=np.float32) / 65536).astype(np.float32)
    arg = (np.float32(np.pi) * s).astype(np.float32)  # the float32 argument both backends form
    cos_gl = gl_eval(gl_context, "cos(3.14159265 * x)", s)
    cos_np = np.cos(arg)
    exact = np.cos(arg.astype(np.float64))
    r2 = (2.0 ** np.linspace(0, 30, 65536)).astype(np.float32)
    log_gl = gl_eval(gl_context, "log2(x)", r2)
    log_exact = np.log2(r2.astype(np.float64))
    return {"cos": float(np.abs(cos_gl - exact).max() + np.abs(cos_np - exact).max()),
            "log2": float(np.abs(log_gl - log_exact).max() + np.abs(np.log2(r2) - log_exact).max())}


def explicit_bound(tex: Texture, s: Sampler, errors: dict[str, float], exact_arithmetic: bool) -> float:
    """How far the explicit GLSL may be from the float32 interpreter.

    Both evaluate the same operations in the same order, so on a GL that rounds each operation as
    IEEE float32 does without contracting a*b+c (llvmpipe) they differ only through cos and log2:
    a weight c = ½ − ½cos(πs) off by δ = ½·err_cos moves a result by at most δ·R per axis (R the
    range of the texels and border), and λ off by ½·err_log2 moves the blend a(1−f) + b·f by at
    most that times R; a few roundings of the perturbed sums add 8·u·M.  A GL that contracts adds,
    for each backend, γ_k·W·M (k operations per result, W the weights' absolute sum)."""
    values = np.concatenate([tex.levels[0].ravel(), s.border[:tex.channels]])
    r, m = float(values.max() - values.min()), float(np.abs(values).max())
    dims = DIMS[tex.kind] + (tex.kind == "1d")
    bound = 8 * U * m
    if s.filter == "sharp":
        bound += dims * 0.5 * errors["cos"] * r
    if s.mip == "linear":
        bound += 0.5 * errors["log2"] * r
    if not exact_arithmetic:
        taps = {"nearest": 1, "bilinear": 2, "sharp": 2, "bicubic": 4, "smooth": 4}[s.filter] ** dims
        k = taps * (2 if s.mip == "linear" else 1) * s.anisotropy + 16
        w = 1.25**dims if s.filter == "bicubic" else 1.0
        bound += 2 * k * U * w * m
    return bound


def configurations(kind: str):
    wraps = list(WRAPS) + ([("mirror", "border")] if kind == "2d" else [])
    if kind == "3d":
        wraps.append(("repeat", "clamp", "mirror"))
    return [Sampler(f, m, w, anisotropy=a, border=(0.25, 0.5, 0.75, 1.0))
            for f, w, m, a in itertools.product(FILTERS, wraps, MIPS, (1, 4))]


# ---- the explicit path: float rounding

@pytest.mark.parametrize("kind", KINDS)
def test_explicit_path_agrees_to_float_rounding(gl_context, transcendental_error, kind):
    tex = TEXTURES[kind]
    coords, dx, dy = points(kind)
    exact_arithmetic = llvmpipe(gl_context)
    worst = 0.0
    for s in configurations(kind):
        ours = sample(tex, s, coords, dx, dy)
        theirs = texgl.sample_gl(tex, s, coords, dx, dy)
        assert np.isfinite(theirs).all(), s
        diff = float(np.abs(ours - theirs).max())
        if exact_arithmetic and s.filter != "sharp" and s.mip != "linear":
            assert diff == 0.0, s  # no transcendental function on the way: bit for bit
        assert diff <= explicit_bound(tex, s, transcendental_error, exact_arithmetic), (s, diff)
        worst = max(worst, diff)
    print(f"\n{kind}: explicit GLSL vs interpreter, largest difference {worst:.3g}")


# ---- the hardware path: hardware filtering's precision

def hardware_bound(tex: Texture, s: Sampler, coords, dx, dy) -> tuple[np.ndarray, np.ndarray]:
    """Per point, how far the GL sampler may be from the interpreter, and which points to compare.

    * Bilinear weights: GPUs keep 8 bits of sub-texel position (D3D-class hardware; llvmpipe keeps
      float32 for float textures), so each axis' weight may be off by 2^-8: 2^-8·R per axis.
    * Level: GL leaves ρ's approximation and λ's precision to the driver; with axis-aligned
      derivatives every allowed approximation of ρ is exact, and llvmpipe's λ comes from a
      piecewise-linear log2 of ρ² (off by at most ½·0.0861), plus 2^-8 for 8-bit LOD fractions:
      Λ = 0.0431 + 2^-8, which moves a trilinear blend by Λ·|level k+1 − level k| at the point.
    * Discontinuities are not compared within those precisions of a jump: nearest filtering
      within 2^-8 texel of a texel edge, nearest-level selection within Λ of λ = d + ½."""
    values = np.concatenate([tex.levels[0].ravel(), s.border[:tex.channels]])
    r = float(values.max() - values.min())
    dims = DIMS[tex.kind]
    lam_err = 0.0431 + 2**-8
    n = coords[0].shape[0]
    bound = np.full(n, dims * 2**-8 * r + 1e-6) if s.filter == "bilinear" else np.full(n, 1e-6)
    compare = np.ones(n, bool)
    def length2(d):
        return sum((finite_derivative(np.asarray(c, np.float32)) * np.float32(k)) ** 2
                   for c, k in zip(d, tex.size(0)))

    px, py = length2(dx), length2(dy)
    rho2 = np.maximum(px, py).astype(np.float64)
    lam = np.clip(0.5 * np.log2(np.maximum(rho2, 1.0)), 0, tex.level_count - 1)
    if s.mip == "nearest":
        compare &= np.abs(lam - np.round(lam - 0.5) - 0.5) > lam_err
    levels = {0} if s.mip == "none" else set(range(tex.level_count))
    layer = None if tex.kind != "2darray" else np.clip(np.floor(np.nan_to_num(coords[2]) + 0.5), 0,
                                                        tex.layers - 1).astype(np.int64)
    spatial = [np.asarray(c, np.float32) for c in coords[:dims]]
    if tex.kind == "1d":
        spatial.append(np.full(n, 0.5, np.float32))
    wraps = s.wraps(dims) + (("clamp",) if tex.kind == "1d" else ())
    if s.filter == "nearest":
        for d in levels:
            for c, k, w in zip(spatial, tex.size(d) + ((1,) if tex.kind == "1d" else ()), wraps):
                x = reduce(c, w).astype(np.float64) * k
                compare &= np.abs(x - np.round(x)) > 2**-8
    if s.mip == "linear":
        per_level = [filter_level(tex.levels[d], spatial, layer, wraps, s.filter,
                                  np.asarray(s.border[:tex.channels], np.float32))
                     for d in range(tex.level_count)]
        step = np.zeros(n)
        for a, b in zip(per_level, per_level[1:]):
            step = np.maximum(step, np.abs(b - a).max(axis=1))
        bound += lam_err * step
    return bound, compare


def aligned_points(kind: str, count: int = 256):
    """Random coordinates with axis-aligned derivatives (∂/∂x along u, ∂/∂y along v)."""
    r = np.random.default_rng(13)
    dims = DIMS[kind]
    coords = [r.uniform(-2, 3, count) for _ in range(dims)]
    if kind == "2darray":
        coords.append(r.uniform(-1, 4, count))
    size = TEXTURES[kind].size(0)
    lengths = 2.0 ** r.uniform(-3, 4, (2, count))  # footprints of 1/8 to 16 texels
    dx = [lengths[0] / size[0]] + [np.zeros(count)] * (dims - 1)
    dy = ([np.zeros(count), lengths[1] / size[1]] + [np.zeros(count)] * (dims - 2)) if dims > 1 \
        else [np.zeros(count)]
    return coords, dx, dy


@pytest.mark.parametrize("kind", KINDS)
def test_hardware_path_agrees_within_hardware_precision(gl_context, kind):
    tex = TEXTURES[kind]
    coords, dx, dy = aligned_points(kind)
    worst = 0.0
    for f, w, m in itertools.product(texgl.HARDWARE_FILTERS, WRAPS, MIPS):
        s = Sampler(f, m, w, border=(0.25, 0.5, 0.75, 1.0))
        ours = sample(tex, s, coords, dx, dy)
        theirs = texgl.sample_gl(tex, s, coords, dx, dy, hardware=True)
        bound, compare = hardware_bound(tex, s, coords, dx, dy)
        assert compare.mean() > 0.8, s  # the exclusions near jumps stay a small minority
        diff = np.abs(ours - theirs).max(axis=1)
        assert np.all(diff[compare] <= bound[compare]), (s, diff[compare].max())
        worst = max(worst, float(diff[compare].max()))
    print(f"\n{kind}: hardware sampler vs interpreter, largest difference {worst:.3g}")


def test_hardware_hard_cases_are_finite(gl_context):
    for kind in KINDS:
        coords, dx, dy = points(kind, count=0)
        for f, w, m in itertools.product(texgl.HARDWARE_FILTERS, WRAPS, MIPS):
            got = texgl.sample_gl(TEXTURES[kind], Sampler(f, m, w, anisotropy=4), coords, dx, dy,
                                  hardware=True)
            assert np.isfinite(got).all(), (kind, f, w, m)


def affine_grid(a: float, b: float, c: float, d: float, n: int = 32):
    """A 16x16 screen grid mapped by u = 0.3 + a·x + b·y, v = 0.25 + c·x + d·y (in texels of an
    n-texel texture per pixel): the derivatives are the mapping's own, the same at every pixel."""
    y, x = np.mgrid[0:16, 0:16] + 0.5
    a, b, c, d = (q / n for q in (a, b, c, d))
    return (0.3 + a * x + b * y, 0.25 + c * x + d * y), (a, c), (b, d)


@pytest.mark.parametrize("mapping", [(2, 0, 0, 0.5), (0.5, 0, 0, 3), (1.5, 1.5, -0.3, 0.3), (4, 1, 0.2, 0.6)])
@pytest.mark.parametrize("a_max", [2, 4, 16])
def test_hardware_anisotropy_is_compared_loosely(gl_context, mapping, a_max):
    """llvmpipe's anisotropic filter is EWA (a Gaussian-weighted ellipse of texels, its footprint
    taken from each 2x2 pixel quad's coordinate differences rather than from textureGrad's
    gradients, hence the smooth affine mapping here), not texgraph's N taps, so the two agree only
    where every normalised symmetric filter does: on linear texels, up to how far the filter's
    weighted centroid may sit from the point (half a texel of the level used) and 8-bit weights.
    On a random texture they must merely stay finite and within the texels' range."""
    n = 32
    j, i = np.mgrid[0:n, 0:n]
    ramp = Texture.from_array(np.stack([(i + 0.5) / n, (j + 0.5) / n], axis=-1).astype(np.float32))
    coords, dx, dy = affine_grid(*mapping)
    s = Sampler("bilinear", "linear", "clamp", anisotropy=a_max)
    exact = np.stack(coords, axis=-1)
    ours = sample(ramp, s, coords, dx, dy)
    theirs = texgl.sample_gl(ramp, s, coords, dx, dy, hardware=True)
    inside = (exact > 0.2).all(axis=-1) & (exact < 0.8).all(axis=-1)  # footprints clear of the edges
    pmin = min(np.hypot(*dx), np.hypot(*dy)) * n
    level = max(0.0, np.log2(max(pmin, 1e-9)))
    assert np.abs(ours - exact)[inside].max() < 1e-5  # the N symmetric taps are exact on a ramp
    assert np.abs(theirs - exact)[inside].max() <= 0.5 * 2**np.ceil(level) / n + 2 * 2**-8
    noise = Texture.from_array(np.random.default_rng(3).random((32, 32, 3)).astype(np.float32))
    got = texgl.sample_gl(noise, Sampler("bilinear", "linear", "repeat", anisotropy=a_max), coords, dx, dy,
                          hardware=True)
    assert np.isfinite(got).all() and got.min() >= 0 and got.max() <= noise.levels[0].max()


# ---- colour, uploads, GLSL

def test_same_texel_same_working_space_value_on_both_backends(gl_context):
    tex = load(ROOT / "examples" / "textures" / "brick_albedo.png")
    j, i = np.mgrid[0:64, 0:64]
    coords = ((i + 0.5) / 64, (j + 0.5) / 64)
    s = Sampler("nearest", "none", "clamp")
    cpu = sample(tex, s, coords)
    assert np.array_equal(cpu, tex.levels[0][0])
    assert np.array_equal(texgl.sample_gl(tex, s, coords), cpu)
    assert np.array_equal(texgl.sample_gl(tex, s, coords, hardware=True), cpu)
    code = np.float32(128 / 255)  # and the working-space value is OpenColorIO's decode
    assert tex.colorspace == color.SRGB_ENCODED
    expected = color.convert(np.array([code] * 3), color.SRGB_ENCODED, color.WORKING_SPACE)
    assert expected[0] == pytest.approx(((128 / 255 + 0.055) / 1.055) ** 2.4, abs=1e-6)


def test_upload_carries_every_level(gl_context):
    for kind, tex in TEXTURES.items():
        gltex = texgl.upload(gl_context, tex)
        try:
            if kind in ("1d", "2d"):
                for d, level in enumerate(tex.levels):
                    got = np.frombuffer(gltex.read(level=d), np.float32).reshape(level.shape[1:3] + (4,))
                    assert np.array_equal(got[..., :tex.channels], level[0]), (kind, d)
            else:
                got = np.frombuffer(gltex.read(), np.float32).reshape(tex.levels[0].shape[:3] + (4,))
                assert np.array_equal(got[..., :tex.channels], tex.levels[0]), kind
        finally:
            gltex.release()


def test_hardware_path_refuses_filters_it_lacks():
    with pytest.raises(ValueError, match="no 'bicubic' interpolation"):
        texgl.apply_sampler(None, "2d", Sampler("bicubic"))


STAGE = {"glsl330": [], "glsl450": ["-V", "-o", os.devnull], "essl300": []}
HEAD = {"glsl330": "#version 330 core", "glsl450": "#version 450",
        "essl300": "#version 300 es\nprecision highp float;\nprecision highp int;\n" + texglsl.ESSL_PRECISION}


@pytest.mark.parametrize("target", list(STAGE))
def test_glsl_validates_for_every_target(target, tmp_path):
    validator = shutil.which("glslangValidator")
    assert validator, "glslangValidator is needed (Debian: glslang-tools)"
    names = [texglsl.helper(k, hw) for k in ("2d", "2darray", "3d") for hw in (False, True)]
    decls, calls = [], []
    for binding, kind in enumerate(("1d", "2d", "2darray", "3d")):
        layout = f"layout(set = 0, binding = {binding}) " if target == "glsl450" else ""
        decls.append(f"{layout}uniform {texglsl.SAMPLER_TYPE[kind]} t{binding};")
        coord = {"1d": "c.x", "2d": "c.xy", "2darray": "c", "3d": "c"}[kind]
        deriv = {"1d": "c.x", "2d": "c.xy", "2darray": "c.xy", "3d": "c"}[kind]
        for hardware in (False, True):
            modes = texglsl.literals(Sampler("bilinear", "linear", "mirror", anisotropy=8), kind)
            calls.append(texglsl.call(kind, f"t{binding}", coord, deriv, deriv, modes, "5", hardware))
    out = "layout(location = 0) out vec4 o;"
    main = "void main() {\n    vec3 c = gl_FragCoord.xyz;\n    o = " + "\n      + ".join(calls) + ";\n}\n"
    shader = "\n".join([HEAD[target], *decls, out, texglsl.source(*names), main])
    path = tmp_path / f"texture_{target}.frag"
    path.write_text(shader)
    result = subprocess.run([validator, *STAGE[target], str(path)], capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
