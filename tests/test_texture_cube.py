"""Cube maps: loading six faces, face selection and GL's tie rule, seamless taps across every edge
and at every corner, the quotient-rule footprint and its level, both backends (explicit GLSL bit
for bit where no cos or log2 is involved; llvmpipe's own seamless cube sampler as a check on the
rule), the hard cases, and the diagnostics of bad faces."""
from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from texgraph.backends import gl, glsl, interp
from texgraph.crosscheck import crosscheck
from texgraph.diagnostics import CompileError
from texgraph.textures.faces import cube_face_coords
from texgraph.pipeline import compile_text
from texgraph.textures import FILTERS, MIPS, Sampler, Texture, load, sample
from texgraph.textures import cube, texture
from texgraph.backends import gltextures as texgl

from sampling import validate_glsl

ROOT = Path(__file__).resolve().parents[1]
TEXTURES = ROOT / "examples" / "textures"
U = 2.0**-24
# One colour per face, +X −X +Y −Y +Z −Z, with every channel telling the faces apart.
COLOURS = np.array([[1, 0, 0, 0.1], [0, 1, 0, 0.2], [0, 0, 1, 0.3],
                    [1, 1, 0, 0.4], [0, 1, 1, 0.5], [1, 0, 1, 0.6]], dtype=np.float32)
FLAT = Texture.from_array(np.broadcast_to(COLOURS[:, None, None, :], (6, 4, 4, 4)).copy(), "cube")
rng = np.random.default_rng(5)
RANDOM = Texture.from_array(rng.random((6, 5, 5, 3)).astype(np.float32), "cube")  # NPOT: 5, 2, 1
BILINEAR = Sampler("bilinear", "none")
NEAREST = Sampler("nearest", "none")


def look(tex: Texture, sampler: Sampler, dirs, dx=None, dy=None, gl_too: bool = False):
    """``sample`` at a list of directions (and derivatives), on the interpreter and optionally GL."""
    cols = lambda v: None if v is None else [np.asarray(v, dtype=np.float64)[:, k] for k in range(3)]
    args = (cols(dirs), cols(dx), cols(dy))
    cpu = sample(tex, sampler, *args)
    return (cpu, texgl.sample_gl(tex, sampler, *args)) if gl_too else cpu


# ------------------------------------------------------------------------------ the face table

def test_frames_invert_cube_faces_table():
    """m·N + sc·S + tc·T lands on face f at (½(sc/m + 1), ½(tc/m + 1)): FRAMES is the inverse of
    cube_face's own table, not a second one."""
    sc, tc = np.meshgrid(np.linspace(-0.9, 0.9, 7), np.linspace(-0.9, 0.9, 7))
    for f in range(6):
        S, T, N = cube.FRAMES[f]
        d = 2.0 * N + sc[..., None] * 2.0 * S + tc[..., None] * 2.0 * T
        c = cube_face_coords(d)
        assert np.all(c[..., 2] == f)
        np.testing.assert_allclose(c[..., 0], 0.5 * (sc + 1), atol=1e-15)
        np.testing.assert_allclose(c[..., 1], 0.5 * (tc + 1), atol=1e-15)


@pytest.mark.parametrize("direction, face", [
    ((1, 0, 0), 0), ((-1, 0, 0), 1), ((0, 1, 0), 2), ((0, -1, 0), 3), ((0, 0, 1), 4), ((0, 0, -1), 5),
    # edges: z wins over y, y over x
    ((1, 1, 0), 2), ((-1, -1, 0), 3), ((1, -1, 0), 3), ((0, 1, 1), 4), ((0, -1, -1), 5),
    ((1, 0, -1), 5), ((-1, 0, 1), 4),
    # corners: z
    ((1, 1, 1), 4), ((-1, -1, -1), 5), ((1, -1, -1), 5), ((-1, 1, 1), 4),
    # the zero vector: +Z at its centre
    ((0, 0, 0), 4),
])
def test_nearest_reads_the_face_the_tie_rule_picks(gl_context, direction, face):
    cpu, gpu = look(FLAT, NEAREST, [direction], gl_too=True)
    assert np.array_equal(cpu[0], COLOURS[face]) and np.array_equal(gpu[0], COLOURS[face])


def test_files_top_row_is_t_zero(tmp_path):
    """A face's first file row is GL's t = 0 and its first column s = 0: the direction of
    +Z's (s, t) = (⅛, ⅛) on a 4×4 face, (−¾, +¾, 1), reads the file's top-left texel."""
    for f, name in enumerate(texture.FACES):
        px = np.zeros((4, 4, 3), dtype=np.float32)
        px[0, 0] = (1.0, f / 8, 0.0)  # top left, as written
        write(tmp_path / f"c_{name}.png", px)
    tex = load(tmp_path / "c_{face}.png", "cube", data=True)
    assert tex.levels[0].shape == (6, 4, 4, 3) and tex.level_count == 3
    got = look(tex, NEAREST, [(-0.75, 0.75, 1.0)])[0]
    np.testing.assert_allclose(got, (1.0, round(4 / 8 * 255) / 255, 0.0), atol=1e-7)


# ------------------------------------------------------------------------------ seamless taps

EDGES = [(a, b, sa, sb) for a, b in itertools.combinations(range(3), 2) for sa in (1, -1) for sb in (1, -1)]


def face_of(axis: int, sign: int) -> int:
    return 2 * axis + (sign < 0)


@pytest.mark.parametrize("a, b, sa, sb", EDGES)
def test_bilinear_on_every_edge_is_the_mean_of_its_two_faces(gl_context, a, b, sa, sb):
    d = np.zeros(3)
    d[a], d[b] = sa, sb
    cpu, gpu = look(FLAT, BILINEAR, [d], gl_too=True)
    want = (COLOURS[face_of(a, sa)].astype(np.float64) + COLOURS[face_of(b, sb)]) / 2
    np.testing.assert_allclose(cpu[0], want, atol=2 * U)
    assert np.array_equal(cpu, gpu)


@pytest.mark.parametrize("signs", list(itertools.product((1, -1), repeat=3)))
def test_bilinear_at_every_corner_is_the_mean_of_its_three_faces(gl_context, signs):
    """The corner tap has no texel and reads the mean of the three meeting there:
    ¼(A + B + C) + ¼·(A + B + C)/3 = (A + B + C)/3."""
    cpu, gpu = look(FLAT, BILINEAR, [signs], gl_too=True)
    want = sum(COLOURS[face_of(k, s)].astype(np.float64) for k, s in enumerate(signs)) / 3
    np.testing.assert_allclose(cpu[0], want, atol=2 * U)
    assert np.array_equal(cpu, gpu)
    # llvmpipe's own seamless cube sampler takes the same rule
    hw = texgl.sample_gl(FLAT, BILINEAR, [np.array([float(s)]) for s in signs], hardware=True)
    np.testing.assert_allclose(hw[0], want, atol=4 * U)


def test_bilinear_weight_across_an_edge_follows_the_position():
    """On +Z of a 4-texel face at s = 7/8 + e the tap row reaches +X's texel by weight 4e."""
    e = np.array([0.0, 1 / 32, 1 / 16, 1 / 8 - 1e-3])
    s = 7 / 8 + e
    dirs = np.stack([2 * s - 1, np.full(4, 0.1), np.ones(4)], axis=-1)
    got = look(FLAT, BILINEAR, dirs)
    c = 4 * e[:, None]
    np.testing.assert_allclose(got, COLOURS[4] * (1 - c) + COLOURS[0] * c, atol=1e-6)


def centre(f: int, i: int, j: int, n: int) -> np.ndarray:
    """Texel (i, j) of face f's centre on the cube of half-size n (scaled face plane)."""
    S, T, N = cube.FRAMES[f]
    return n * N + (2 * i + 1 - n) * S + (2 * j + 1 - n) * T


@pytest.mark.parametrize("n", [1, 2, 5, 8])
def test_a_tap_across_an_edge_reads_the_texel_at_that_depth_in_the_same_row(n):
    """For every face, edge, row and depth k: the folded texel lies on the adjacent face, k texels
    from the shared edge (its centre is 2k + 1 from the edge plane), and depth 0 touches this
    face's edge texel (the two centres are 1 + 1 apart across the edge)."""
    for f in range(6):
        for j in range(n):
            for k in range(n):
                for i, edge_i in ((n + k, n - 1), (-1 - k, 0)):
                    for ii, jj, ei, ej in ((i, j, edge_i, j), (j, i, j, edge_i)):
                        g, gi, gj = (int(x[0]) for x in cube.fold(np.array([f]), np.array([ii]),
                                                                    np.array([jj]), n))
                        assert g != f and g // 2 != f // 2
                        p, q = centre(g, gi, gj, n), centre(f, ei, ej, n)
                        # k texels in from the edge shared with face f (which lies along f's normal)
                        assert np.dot(p, cube.FRAMES[f][2]) == n - (2 * k + 1)
                        if k == 0:
                            assert np.abs(p - q).sum() == 2


def test_bicubic_and_smooth_are_seamless_on_a_constant_cube():
    """Every tap of a constant cube reads the constant, across edges and corners alike, so any
    normalised filter returns it at any direction: no seam, at any level."""
    const = Texture.from_array(np.full((6, 5, 5, 2), 0.625, dtype=np.float32), "cube")
    dirs = np.concatenate([rng.normal(0, 1, (300, 3)), np.array(list(itertools.product((1, -1, 0), repeat=3)))])
    dx = rng.normal(0, 0.3, dirs.shape)
    for filt, mip in itertools.product(FILTERS, MIPS):
        got = look(const, Sampler(filt, mip, anisotropy=4), dirs, dx, 0.5 * dx)
        np.testing.assert_allclose(got, 0.625, rtol=8 * U, err_msg=f"{filt} {mip}")


# ------------------------------------------------------------------------------ footprint and level

def test_footprint_is_the_quotient_rule_on_the_major_axis():
    """+Z at (x, y, z) = (0.5, 0, 1): s = ½(x/z + 1), so ∂s = ½(∂x − (x/z)·∂z)/z.  With ∂r/∂x =
    (0.1, 0, 0.2) and ∂r/∂y = (0, 0.3, 0), on a 5-texel face: ∂s/∂x = ½(0.1 − 0.5·0.2) = 0 and
    ∂t/∂x = 0 (t = ½(−y/z + 1)); ∂t/∂y = −0.15 → py = (5·0.15)² and px = 0."""
    r = np.array([[0.5, 0.0, 1.0], [1.0, 0.0, 2.0]])  # the same direction twice as long
    ddx = np.array([[0.1, 0.0, 0.2], [0.2, 0.0, 0.4]])
    ddy = np.array([[0.0, 0.3, 0.0], [0.0, 0.6, 0.0]])
    fp = cube.footprint(RANDOM, 1, r, ddx, ddy)
    np.testing.assert_allclose(fp.px, 0.0, atol=1e-15)
    np.testing.assert_allclose(fp.py, (5 * 0.15) ** 2, rtol=1e-14)
    assert np.array_equal(fp.major, ddy) and np.all(fp.taps == 1)


@pytest.mark.parametrize("level", [0, 1, 2])
def test_derivative_selects_the_level(gl_context, level):
    """At +Z's centre ∂s = ½∂x; a footprint of 2^d texels on a 5-texel face selects level d with
    nearest-level selection, and equals that level's own bilinear lookup."""
    d = 2.0**level / 5 * 2  # ∂x giving 2^level texels
    got, gpu = look(RANDOM, Sampler("bilinear", "nearest"), [(0.1, 0.05, 1.0)], [(d, 0, 0)], [(0, 0, 0)],
                    gl_too=True)
    c = cube_face_coords(np.array([[0.1, 0.05, 1.0]], dtype=np.float32))
    want = cube.filter_level(RANDOM.levels[level], c[:, 0], c[:, 1], np.array([4]), "bilinear")
    assert np.array_equal(got, want) and np.array_equal(gpu, want)


# ------------------------------------------------------------------------------ both backends

def random_points(count: int = 300):
    r = np.random.default_rng(9)
    dirs = r.normal(0, 1, (count, 3))
    hard = np.array([[0, 0, 0], [1e-30, 0, 0], [np.nan, 1, 0], [np.inf, 1, 0], [np.inf, np.inf, -1],
                     [-np.inf, 2, np.nan], [1e30, 1e30, 1e30], [1, 1, 1], [1, -1, 0], [0, 0, -2]])
    hard_d = np.array([[0, 0, 0], [1e30, 0, 0], [np.inf, 0, 0], [np.nan, 1, 0], [1e-30, 0, 0],
                       [-np.inf, np.inf, 0], [0.5, 0.5, 0], [3, 0, 0], [0, 0, 0], [1e-3, 0, 0]])
    return (np.concatenate([dirs, hard]), np.concatenate([r.normal(0, 0.2, (count, 3)), hard_d]),
            np.concatenate([r.normal(0, 0.1, (count, 3)), np.roll(hard_d, 3, axis=0)]))


@pytest.mark.parametrize("filt", FILTERS)
def test_explicit_glsl_agrees_with_the_interpreter(gl_context, filt):
    """Same taps, weights and order: bit for bit but where cos (sharp) or log2 (trilinear) round
    differently, then within the 2D sampler's derived bound (texgraph/crosscheck.py)."""
    dirs, dx, dy = random_points()
    for mip, amax in itertools.product(MIPS, (1, 4)):
        s = Sampler(filt, mip, anisotropy=amax)
        cpu, gpu = look(RANDOM, s, dirs, dx, dy, gl_too=True)
        assert np.all(np.isfinite(cpu)) and np.all(np.isfinite(gpu))
        if filt != "sharp" and mip != "linear":
            assert np.array_equal(cpu, gpu), (mip, amax)
        else:
            bound = 8 * U * amax + 2 * 0.5 * (7.5e-8 + 4 * 2**-23) + 0.5 * (1.1e-6 + 4 * 2**-23 * 32)
            assert np.abs(cpu - gpu).max() <= bound, (mip, amax)


def test_hardware_samplercube_agrees_where_it_filters_alike(gl_context):
    """llvmpipe's seamless samplerCube with the same pyramid, nearest and bilinear without level
    blending: within 2·2^-8·R (8-bit sub-texel weights, two axes), as for 2D textures."""
    dirs, dx, dy = random_points()
    for filt, mip in itertools.product(("nearest", "bilinear"), MIPS):
        hw = look_hw(Sampler(filt, mip, anisotropy=4), dirs, dx, dy)
        assert np.isfinite(hw).all(), (filt, mip)
    # Left out: infinite directions (clamped to ±2^126, llvmpipe's face arithmetic overflows) and
    # the zero vector, where GL leaves the face undefined and llvmpipe's footprint is infinite.
    finite = np.all(np.isfinite(dirs) | np.isnan(dirs), axis=-1) & np.any(dirs != 0, axis=-1)
    dirs, dx, dy = dirs[finite], dx[finite], dy[finite]
    for filt, mip in itertools.product(("nearest", "bilinear"), ("none", "nearest")):
        s = Sampler(filt, mip)
        cpu, hw = look(RANDOM, s, dirs, dx, dy), look_hw(s, dirs, dx, dy)
        assert np.abs(cpu - hw).max() <= 2 * 2.0**-8, (filt, mip)


def look_hw(s: Sampler, dirs, dx, dy) -> np.ndarray:
    return texgl.sample_gl(RANDOM, s, *([v[:, k] for k in range(3)] for v in (dirs, dx, dy)), hardware=True)


def room_graph(expr: str = "sample(room, d).rgb"):
    src = ('texture room: cube = "textures/room_{face}.png"\n'
           "let d = normalize(vec3(2.0 * uv.x - 1.0, 0.6 - 1.7 * uv.y, 0.8 - uv.x))\n"
           f"output o: color = {expr}\n")
    return compile_text(src, str(ROOT / "examples" / "room.tg")).graph


@pytest.mark.parametrize("expr", ["sample(room, d).rgb", "sample(room, d, filter: bicubic, mip: nearest).rgb",
                                  "sample(room, d * 3.0, filter: nearest, aniso: 4).rgb"])
def test_a_graph_samples_the_room_alike_on_both_backends(gl_context, expr):
    graph = room_graph(expr)
    cpu, gpu = interp.evaluate(graph, 24, 20)["o"], gl.render(graph, 24, 20)["o"]
    assert np.abs(cpu - gpu).max() <= 1e-6
    report = crosscheck(graph, 24, 20)
    assert report.passed, [o.to_json() for o in report.outputs]


def test_the_room_loads_and_its_glsl_validates():
    tex = load(TEXTURES / "room_{face}.png", "cube")
    assert tex.kind == "cube" and tex.levels[0].shape == (6, 64, 64, 3) and tex.level_count == 7
    graph = room_graph()
    code = glsl.generate(graph, "glsl330", standalone=True).code
    assert "uniform sampler2DArray tg_tex_room;" in code and "tg_texture_sample_cube(" in code
    validate_glsl(graph)


# ------------------------------------------------------------------------------ bad input

def write(path: Path, px: np.ndarray) -> None:
    h, w, c = px.shape
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), oiio.ImageSpec(w, h, c, "uint8"))
    assert out.write_image(np.ascontiguousarray(px, dtype=np.float32))
    out.close()


def faces(tmp_path: Path, sizes: dict[str, tuple[int, int]] | None = None, skip: str | None = None) -> None:
    for name in texture.FACES:
        if name != skip:
            w, h = (sizes or {}).get(name, (4, 4))
            write(tmp_path / f"room_{name}.png", np.full((h, w, 3), 0.5))


def diagnostic(tmp_path: Path, decl: str = 'texture room: cube = "room_{face}.png"'):
    texture.cache_clear()
    src = f"{decl}\noutput o: rgba = sample(room, normalize(vec3(uv, 1.0)))\n"
    with pytest.raises(CompileError) as e:
        compile_text(src, str(tmp_path / "t.tg"))
    (d,) = e.value.diagnostics
    assert (d.span.line, d.span.col) == (1, 1)
    return d


def test_a_missing_face_is_named(tmp_path):
    faces(tmp_path, skip="nz")
    d = diagnostic(tmp_path)
    assert "room_nz.png" in d.message and "does not exist" in d.message


def test_a_face_that_is_not_square_is_named(tmp_path):
    faces(tmp_path, {"py": (4, 3)})
    d = diagnostic(tmp_path)
    assert "room_py.png" in d.message and "4x3" in d.message and "square" in d.message


def test_faces_of_unequal_sizes_are_named(tmp_path):
    faces(tmp_path, {"ny": (8, 8)})
    d = diagnostic(tmp_path)
    assert "room_ny.png" in d.message and "8x8" in d.message and "room_px.png" in d.message


def test_one_file_needs_six_subimages(tmp_path):
    write(tmp_path / "one.png", np.full((4, 4, 3), 0.5))
    d = diagnostic(tmp_path, 'texture room: cube = "one.png"')
    assert "one.png" in d.message and "six" in d.message and "{face}" in d.hint


def test_one_file_of_six_subimages_is_a_cube(tmp_path):
    specs = [oiio.ImageSpec(2, 2, 3, "float") for _ in range(6)]
    path = str(tmp_path / "six.exr")
    out = oiio.ImageOutput.create(path)
    assert out.open(path, specs)
    for k in range(6):
        if k:
            assert out.open(path, specs[k], "AppendSubimage")
        assert out.write_image(np.full((2, 2, 3), k / 8, dtype=np.float32))
    out.close()
    tex = load(path, "cube")
    for f in range(6):
        np.testing.assert_allclose(look(tex, NEAREST, [cube.FRAMES[f][2]])[0], f / 8)


def test_a_wrap_mode_on_a_cube_map_is_a_diagnostic(tmp_path):
    faces(tmp_path)
    texture.cache_clear()
    src = 'texture room: cube = "room_{face}.png"\noutput o: rgba = sample(room, vec3(uv, 1.0), wrap: clamp)\n'
    with pytest.raises(CompileError) as e:
        compile_text(src, str(tmp_path / "t.tg"))
    (d,) = e.value.diagnostics
    assert "no wrap mode" in d.message
    assert (d.span.line, d.span.col) == (2, src.split("\n")[1].index("clamp") + 1)


def test_the_files_a_cube_map_reads():
    """What a watcher follows and the cache stamps: the six faces, or the one file."""
    six = [f"t/room_{f}.png" for f in ("px", "nx", "py", "ny", "pz", "nz")]
    assert texture.files("t/room_{face}.png", "cube") == six
    assert texture.files("t/six.exr", "cube") == ["t/six.exr"]
    assert texture.files("t/a_{face}.png", "2d") == ["t/a_{face}.png"]


def test_the_crosscheck_rule_bounds_the_face_divisions_and_flags_nearest_texel_edges(tmp_path):
    """The rule's own term grows with the face size (a tap position's rounding is 3ε·n texels),
    and a nearest lookup exactly on a texel edge of the face (s = i/4 on 4-texel faces) is
    flagged, while a bilinear one there is not (its weights are continuous)."""
    from texgraph.crosscheck import EPS, tolerance

    r = np.random.default_rng(2)
    for name in texture.FACES:
        write(tmp_path / f"room_{name}.png", r.random((4, 4, 3)))
    texture.cache_clear()
    tex = load(tmp_path / "room_{face}.png", "cube", data=True)
    spread = float(np.ptp(np.concatenate([lv.reshape(-1) for lv in tex.levels])))
    bounds = {}
    for filt in ("nearest", "bilinear"):
        src = ('texture room: cube = "room_{face}.png" (data)\n'
               f"output o: vec3 = sample(room, vec3(2.0 * (uv.x - 0.125) - 1.0, 0.1, 1.0), filter: {filt}, "
               "mip: none).rgb\n")
        bounds[filt] = tolerance(compile_text(src, str(tmp_path / "t.tg")).graph, 4, 2)
    assert bounds["nearest"].flagged["o"].all() and not bounds["bilinear"].flagged["o"].any()
    own = 2 * 1.0 * 3 * EPS * 4 * spread  # two axes, bilinear's weight slope 1, n = 4
    assert np.all(bounds["bilinear"].tolerance["o"] >= own)
