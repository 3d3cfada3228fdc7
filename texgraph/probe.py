"""The precision probe: what the GL implementation in use really does, op by op.

The cross-check's default bound (texgraph/ops/precision.py) charges every operation what the GLSL
and Vulkan specifications allow, which holds on any conforming GPU but is loose on a precise one
(2⁻¹¹ for ``sin`` where llvmpipe is within an ulp).  This module measures, on the renderer in use,
the actual error of every operation that model charges — ``sin``, ``cos``, ``tan``, ``atan``,
``atan2``, ``exp``, ``exp2``, ``log``, ``log2``, ``pow``, ``sqrt``, ``inversesqrt``, division (by
values and by literals), ``+ − ×`` and whether the compiler fuses, reassociates or factors them,
``floor``/``fract`` near integers, ``texelFetch`` of float texels, and the hardware sampler's
sub-texel weights and level of detail — against float64 references at the same float32
arguments, with small GLSL programs (one full-screen pass per op, arguments read exactly from an
RGBA32F texture, results written to an RGBA32F framebuffer).  The interpreter's float32 built-ins
are measured at the same arguments.

The result is a :class:`Profile`, kept as JSON in the cache directory
(``$TEXGRAPH_CACHE_DIR``, else ``$XDG_CACHE_HOME/texgraph``, else ``~/.cache/texgraph``; this
module's files are ``precision/profile-<key>.json``), keyed by the GL vendor, renderer and version
strings (the driver), numpy's version and :data:`PROFILE_VERSION`.  :func:`current` returns the
profile of the renderer in use: the cached one when it is readable and of this driver, else a new
measurement (a missing, corrupt, stale or foreign file is ignored and replaced, atomically).
:meth:`Profile.precision` turns it into the error model's constants, each measured error times
:data:`SAFETY`.
"""
from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .backends import interp
from .backends.glcontext import VERTEX, context
from .backends.glsl import generate
from .io import cache
from .io.atomic import write_text
from .ops.precision import EPS, SPEC, Precision
from .pipeline import compile_text

PROFILE_VERSION = 1
FORMAT = "texgraph-precision-profile"
SAFETY = 4.0  # the calibrated bound: each measured error times this
SIDE = 128  # arguments per program: SIDE × SIDE
CACHE_SUBDIR = "precision"

# What a profile measures: name → meaning (the JSON's "measured" object holds these keys).
MEASURED = {
    "sin_cos_abs": "GLSL sin/cos: largest absolute error for |x| ≤ π",
    "sin_cos_reduction": "GLSL sin/cos for |x| up to 1e5: (error − sin_cos_abs) / (ε|x|), largest",
    "tan_ulp": "GLSL tan in ulps of the result, |x| ≤ 1.4",
    "exp_ulp": "GLSL exp and exp2 in ulps, |x| ≤ 1",
    "exp_slope": "GLSL exp and exp2: (ulps − exp_ulp) / |x|, largest, |x| ≤ 20",
    "log_abs": "GLSL log and log2: largest absolute error inside [0.5, 2]",
    "log_ulp": "GLSL log and log2 in ulps outside [0.5, 2] (1e-6 to 1e6)",
    "pow_ulp": "GLSL pow in ulps, x in [0.01, 10], y in [-4, 4]",
    "atan_ulp": "GLSL atan and atan(y, x) in ulps",
    "div_ulp": "GLSL division in ulps (by values and by literals)",
    "sqrt_ulp": "GLSL sqrt in ulps",
    "inversesqrt_ulp": "GLSL inversesqrt in ulps",
    "numpy_ulp": "the interpreter's float32 sin, cos, tan, exp, log, pow, atan2 in ulps",
    "noise_ratio": "the noise ops' GLSL (perlin, value_noise, turbulence, fbm at |p| up to 1e6): largest "
                   "|GLSL − interpreter| over the interpreter's own largest difference from float64",
    "sampler_weight_abs": "hardware bilinear: largest error of a sub-texel weight",
    "sampler_weight_bits": "hardware bilinear: fractional bits of its sub-texel weights",
    "lod_abs": "hardware trilinear: largest error of the level of detail λ",
}
FLAGS = {
    "correctly_rounded": "ops whose GLSL results equal the interpreter's correctly rounded float32 ones",
    "contracts": "a·b + c came back fused (one rounding)",
    "reassociates": "(a + c₁) + c₂ or (a·c₁)·c₂ came back in another order",
    "factors": "a·b + a·c came back as a·(b + c)",
    "floor_fract_exact": "floor and fract near integers equal the interpreter's",
    "texel_fetch_exact": "texelFetch of RGBA32F texels returns their bits",
}


# =============================================================================== where
def driver() -> dict[str, str]:
    """The GL implementation in use: vendor, renderer and version strings."""
    info = context().info
    return {"vendor": str(info["GL_VENDOR"]), "renderer": str(info["GL_RENDERER"]),
            "version": str(info["GL_VERSION"])}


def _key(drv: dict[str, str]) -> dict:
    return {"driver": drv, "numpy": np.__version__, "version": PROFILE_VERSION}


def default_path(drv: dict[str, str] | None = None) -> Path | None:
    """Where the profile of ``drv`` (default: the driver in use) is cached; None: no cache."""
    root = cache.directory()
    if root is None:
        return None
    digest = hashlib.sha256(json.dumps(_key(drv or driver()), sort_keys=True).encode()).hexdigest()[:16]
    return root / CACHE_SUBDIR / f"profile-{digest}.json"


# =============================================================================== the profile
class ProfileError(ValueError):
    """A profile file that cannot be used: unreadable, not a profile, or of another version."""


@dataclass
class Profile:
    """What the probe measured on one driver (see :data:`MEASURED` and :data:`FLAGS`)."""

    driver: dict[str, str]
    numpy: str
    measured: dict[str, float]
    correctly_rounded: list[str]
    flags: dict[str, bool]
    samples: int

    def matches(self, drv: dict[str, str]) -> bool:
        """Whether this profile was measured on ``drv`` with this numpy and probe version."""
        return self.driver == drv and self.numpy == np.__version__

    def to_json(self) -> dict:
        return {"format": FORMAT, "version": PROFILE_VERSION, "driver": self.driver, "numpy": self.numpy,
                "samples": self.samples, "measured": self.measured,
                "correctly_rounded": sorted(self.correctly_rounded), "flags": self.flags,
                "meaning": {**MEASURED, **FLAGS}}

    @classmethod
    def from_json(cls, data) -> "Profile":
        """The profile in ``data``; :class:`ProfileError` for anything that is not one of this version."""
        try:
            if data["format"] != FORMAT or data["version"] != PROFILE_VERSION:
                raise ProfileError("not a texgraph precision profile of this version")
            drv = {k: data["driver"][k] for k in ("vendor", "renderer", "version")}
            measured = {k: float(data["measured"][k]) for k in MEASURED}
            flags = {k: bool(data["flags"][k]) for k in FLAGS if k != "correctly_rounded"}
            cr = [str(x) for x in data["correctly_rounded"]]
            samples = int(data["samples"])
            numpy_version = str(data["numpy"])
        except (KeyError, TypeError, ValueError, AttributeError) as e:
            if isinstance(e, ProfileError):
                raise
            raise ProfileError(f"not a precision profile ({type(e).__name__}: {e})") from None
        if not all(isinstance(v, str) for v in drv.values()):
            raise ProfileError("not a precision profile (driver strings)")
        if not all(math.isfinite(v) and v >= 0 for v in measured.values()):
            raise ProfileError("not a precision profile (a measured error is negative or not finite)")
        return cls(drv, numpy_version, measured, cr, flags, samples)

    def precision(self, safety: float = SAFETY, source: str | None = None) -> Precision:
        """The error model's constants from these measurements, each error times ``safety``.
        Where GLSL rounds an operation correctly (it equals the interpreter's correctly rounded
        float32), both sides agree: no error for it.  The compiler's habits (fusing, reordering)
        are taken as measured; where none is seen and + − × are correctly rounded, sums and
        products are charged only where a reordering could reach them."""
        m, f, s = self.measured, self.flags, float(safety)
        cr = set(self.correctly_rounded)
        # A division is 'correctly rounded' only if it is so by values and by literals (a literal
        # divisor may be turned into a product by its reciprocal).
        rounded = frozenset(op for op in ("div", "sqrt") if op in cr and (op != "div" or "div_const" in cr))
        div_total = 0.0 if "div" in rounded else 0.5 + min(SPEC.div_ulp, s * m["div_ulp"])
        name = self.driver["renderer"]
        spec = SPEC

        def cap(key: str, limit: float) -> float:
            # never above what every conforming implementation (numpy's documented bound) allows
            return min(limit, s * m[key])
        return Precision(
            kind="calibrated", source=source or f"profile of {name}", safety=s,
            div_ulp=cap("div_ulp", spec.div_ulp), sqrt_ulp=cap("sqrt_ulp", spec.sqrt_ulp), correctly_rounded=rounded,
            sin_cos_abs=cap("sin_cos_abs", spec.sin_cos_abs),
            sin_cos_reduction=cap("sin_cos_reduction", spec.sin_cos_reduction),
            tan_ulp=s * m["tan_ulp"], exp_ulp=cap("exp_ulp", spec.exp_ulp), exp_slope=cap("exp_slope", spec.exp_slope),
            log_abs=cap("log_abs", spec.log_abs), log_ulp=cap("log_ulp", spec.log_ulp), pow_ulp=s * m["pow_ulp"],
            atan_ulp=cap("atan_ulp", spec.atan_ulp), numpy_ulp=min(spec.numpy_ulp, s * max(m["numpy_ulp"], 0.5)),
            input_ulp=div_total,
            noise_ratio=s * m["noise_ratio"],
            contracts=f["contracts"], reassociates=f["reassociates"], factors=f["factors"],
            exact_arith={"add", "sub", "mul"} <= cr)


def load(path: str | Path) -> Profile:
    """The profile in the file ``path`` (:class:`ProfileError` if it cannot be used; OSError if
    it cannot be read)."""
    raw = Path(path).read_bytes()
    try:
        data = json.loads(raw.decode("utf-8"))
    except ValueError as e:  # not UTF-8, or not JSON
        raise ProfileError(f"not JSON ({e})") from None
    return Profile.from_json(data)


def save(profile: Profile, path: str | Path) -> None:
    """Write ``profile`` to ``path`` atomically (a reader sees the old file or the new one)."""
    Path(path).parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    write_text(path, json.dumps(profile.to_json(), indent=1, sort_keys=True) + "\n")


def current(refresh: bool = False) -> tuple[Profile, Path | None]:
    """The profile of the driver in use, and the file it is kept in (None: not kept).  The cached
    file is used when it is readable, a profile of this version, and of this driver and numpy;
    otherwise (or with ``refresh``) the probe runs and its profile replaces the file."""
    drv = driver()
    path = default_path(drv)
    if path is not None and not refresh:
        try:
            cached = load(path)
            if cached.matches(drv):
                return cached, path
        except (OSError, ProfileError):
            pass  # missing, unreadable, corrupt or of another version: measured again below
    profile = measure()
    if path is not None:
        try:
            save(profile, path)
        except OSError:
            path = None  # an unwritable cache only means that nothing is kept
    return profile, path


# =============================================================================== measuring
_FRAGMENT = """#version 330 core
uniform sampler2D tg_args;
out vec4 tg_result;
void main() {
    vec4 a = texelFetch(tg_args, ivec2(gl_FragCoord.xy), 0);
    tg_result = vec4(%s);
}
"""


def _run(expr: str, *args: np.ndarray) -> np.ndarray:
    """GLSL ``expr`` (of ``a.x .. a.w``, giving up to 4 floats) at every argument tuple: (n, 4)."""
    ctx = context()
    n = args[0].size
    w = SIDE
    h = -(-n // w)
    data = np.zeros((h * w, 4), np.float32)
    for i, a in enumerate(args):
        data[:n, i] = a
    tex = ctx.texture((w, h), 4, data.tobytes(), dtype="f4")
    out = ctx.texture((w, h), 4, dtype="f4")
    fbo = ctx.framebuffer([out])
    prog = ctx.program(vertex_shader=VERTEX, fragment_shader=_FRAGMENT % expr)
    vao = ctx.vertex_array(prog, [])
    try:
        fbo.use()
        ctx.viewport = (0, 0, w, h)
        tex.use(0)
        if "tg_args" in prog:
            prog["tg_args"].value = 0
        vao.render(vertices=3)
        res = np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(h * w, 4)
    finally:
        for obj in (vao, prog, fbo, out, tex):
            obj.release()
    return res[:n].copy()


def _ulps(got: np.ndarray, exact: np.ndarray) -> np.ndarray:
    """|got − exact| in ulps of float32 at the exact value."""
    spacing = np.spacing(np.maximum(np.abs(exact), 2.0**-126).astype(np.float32)).astype(np.float64)
    with np.errstate(invalid="ignore"):
        return np.abs(got.astype(np.float64) - exact) / spacing


def _finite_max(x: np.ndarray) -> float:
    x = x[np.isfinite(x)]
    return float(x.max()) if x.size else 0.0


def _uniform(rng, lo: float, hi: float, n: int) -> np.ndarray:
    return rng.uniform(lo, hi, n).astype(np.float32)


def _log_uniform(rng, lo: float, hi: float, n: int) -> np.ndarray:
    return np.exp(rng.uniform(math.log(lo), math.log(hi), n)).astype(np.float32)


def measure(samples: int = SIDE * SIDE, seed: int = 17) -> Profile:
    """Run the probe on the driver in use: every measurement of :data:`MEASURED` and :data:`FLAGS`."""
    rng = np.random.default_rng(seed)
    n = samples
    m: dict[str, float] = {}
    numpy_ulps: list[float] = []
    f64 = np.float64

    # ---- sine and cosine: absolute inside [-π, π], then the reduction's growth with |x|
    inside = _uniform(rng, -math.pi, math.pi, n)
    g = _run("sin(a.x), cos(a.x), 0.0, 0.0", inside)
    m["sin_cos_abs"] = max(_finite_max(np.abs(g[:, 0] - np.sin(inside.astype(f64)))),
                           _finite_max(np.abs(g[:, 1] - np.cos(inside.astype(f64)))))
    numpy_ulps += [_finite_max(_ulps(np.sin(inside), np.sin(inside.astype(f64)))),
                   _finite_max(_ulps(np.cos(inside), np.cos(inside.astype(f64))))]
    coef = 0.0
    for scale in (10.0, 1e3, 1e5):
        x = _uniform(rng, -scale, scale, n)
        x = x[np.abs(x) > math.pi]
        g = _run("sin(a.x), cos(a.x), 0.0, 0.0", x)
        x64 = x.astype(f64)
        for col, fn in ((0, np.sin), (1, np.cos)):
            err = np.abs(g[:, col] - fn(x64))
            coef = max(coef, _finite_max((err - m["sin_cos_abs"]) / (EPS * np.abs(x64))))
            numpy_ulps.append(_finite_max(_ulps(fn(x), fn(x64))))
    m["sin_cos_reduction"] = coef

    # ---- tangent, away from its poles
    x = _uniform(rng, -1.4, 1.4, n)
    g = _run("tan(a.x), 0.0, 0.0, 0.0", x)
    m["tan_ulp"] = _finite_max(_ulps(g[:, 0], np.tan(x.astype(f64))))
    numpy_ulps.append(_finite_max(_ulps(np.tan(x), np.tan(x.astype(f64)))))

    # ---- exponentials: ulps near 0, then their growth with |x|
    small = _uniform(rng, -1, 1, n)
    big = _uniform(rng, -20, 20, n)
    g_small = _run("exp(a.x), exp2(a.x), 0.0, 0.0", small)
    g_big = _run("exp(a.x), exp2(a.x), 0.0, 0.0", big)
    e_small = max(_finite_max(_ulps(g_small[:, 0], np.exp(small.astype(f64)))),
                  _finite_max(_ulps(g_small[:, 1], np.exp2(small.astype(f64)))))
    m["exp_ulp"] = e_small
    slope = 0.0
    for col, fn in ((0, np.exp), (1, np.exp2)):
        u = _ulps(g_big[:, col], fn(big.astype(f64)))
        ax = np.abs(big.astype(f64))
        sel = ax > 1
        slope = max(slope, _finite_max((u[sel] - e_small) / ax[sel]))
    m["exp_slope"] = slope
    numpy_ulps.append(_finite_max(_ulps(np.exp(big), np.exp(big.astype(f64)))))

    # ---- logarithms: absolute inside [0.5, 2], ulps outside
    x_in = _uniform(rng, 0.5, 2.0, n)
    g = _run("log(a.x), log2(a.x), 0.0, 0.0", x_in)
    m["log_abs"] = max(_finite_max(np.abs(g[:, 0] - np.log(x_in.astype(f64)))),
                       _finite_max(np.abs(g[:, 1] - np.log2(x_in.astype(f64)))))
    x_out = _log_uniform(rng, 1e-6, 1e6, n)
    x_out = x_out[(x_out < 0.5) | (x_out > 2.0)]
    g = _run("log(a.x), log2(a.x), 0.0, 0.0", x_out)
    m["log_ulp"] = max(_finite_max(_ulps(g[:, 0], np.log(x_out.astype(f64)))),
                       _finite_max(_ulps(g[:, 1], np.log2(x_out.astype(f64)))))
    numpy_ulps.append(_finite_max(_ulps(np.log(x_out), np.log(x_out.astype(f64)))))

    # ---- pow
    px, py = _log_uniform(rng, 0.01, 10, n), _uniform(rng, -4, 4, n)
    g = _run("pow(a.x, a.y), 0.0, 0.0, 0.0", px, py)
    exact = np.power(px.astype(f64), py.astype(f64))
    m["pow_ulp"] = _finite_max(_ulps(g[:, 0], exact))
    numpy_ulps.append(_finite_max(_ulps(np.power(px, py), exact)))

    # ---- arc tangents
    x = _uniform(rng, -100, 100, n)
    ay, ax_ = _uniform(rng, -10, 10, n), _uniform(rng, -10, 10, n)
    g1 = _run("atan(a.x), 0.0, 0.0, 0.0", x)
    g2 = _run("atan(a.x, a.y), 0.0, 0.0, 0.0", ay, ax_)
    e2 = np.arctan2(ay.astype(f64), ax_.astype(f64))
    m["atan_ulp"] = max(_finite_max(_ulps(g1[:, 0], np.arctan(x.astype(f64)))), _finite_max(_ulps(g2[:, 0], e2)))
    numpy_ulps.append(_finite_max(_ulps(np.arctan2(ay, ax_), e2)))

    # ---- division, square roots; + − × and what the compiler does with them
    cr: list[str] = []
    a = (_log_uniform(rng, 1e-3, 1e3, n) * rng.choice([-1, 1], n)).astype(np.float32)
    b = (_log_uniform(rng, 1e-3, 1e3, n) * rng.choice([-1, 1], n)).astype(np.float32)
    c = _uniform(rng, -10, 10, n)
    g = _run("a.x / a.y, a.x + a.y, a.x - a.y, a.x * a.y", a, b)
    div_ulp = _finite_max(_ulps(g[:, 0], a.astype(f64) / b.astype(f64)))
    for name, col, want in (("div", 0, a / b), ("add", 1, a + b), ("sub", 2, a - b), ("mul", 3, a * b)):
        if np.array_equal(g[:, col], want):
            cr.append(name)
    literals = (3.0, 7.0, 0.1, 1.3)
    g = _run(", ".join(f"a.x / {k!r}" for k in literals), a)
    div_ulp = max(div_ulp, *(_finite_max(_ulps(g[:, i], a.astype(f64) / k)) for i, k in enumerate(literals)))
    if all(np.array_equal(g[:, i], a / np.float32(k)) for i, k in enumerate(literals)):
        cr.append("div_const")
    m["div_ulp"] = div_ulp
    x = _log_uniform(rng, 1e-6, 1e6, n)
    g = _run("sqrt(a.x), inversesqrt(a.x), 0.0, 0.0", x)
    m["sqrt_ulp"] = _finite_max(_ulps(g[:, 0], np.sqrt(x.astype(f64))))
    m["inversesqrt_ulp"] = _finite_max(_ulps(g[:, 1], 1 / np.sqrt(x.astype(f64))))
    if np.array_equal(g[:, 0], np.sqrt(x)):
        cr.append("sqrt")
    m["numpy_ulp"] = max(numpy_ulps)

    # a·b + c: fused where it equals the product-and-sum rounded once and not the two roundings
    u, v = _uniform(rng, -10, 10, n), _uniform(rng, -10, 10, n)
    g = _run("a.x * a.y + a.z, a.x * 3.3 + a.y, (a.x + 0.013) - 0.5, (a.x * a.y) * 3.3", u, v, c)
    unfused = u * v + c
    fused = (u.astype(f64) * v.astype(f64) + c.astype(f64)).astype(np.float32)
    unfused_k = u * np.float32(3.3) + v
    fused_k = (u.astype(f64) * np.float32(3.3).astype(f64) + v.astype(f64)).astype(np.float32)
    contracts = bool(np.any((g[:, 0] != unfused) & (g[:, 0] == fused))
                     or np.any((g[:, 1] != unfused_k) & (g[:, 1] == fused_k)))
    reassociates = bool(np.any(g[:, 2] != (u + np.float32(0.013)) - np.float32(0.5))
                        or np.any(g[:, 3] != (u * v) * np.float32(3.3)))
    g = _run("a.x * a.y + a.x * a.z, 0.0, 0.0, 0.0", u, v, c)
    factors = bool(np.any(g[:, 0] != u * v + u * c))

    # ---- floor and fract near integers; texelFetch of float texels
    ints = np.round(_log_uniform(rng, 1, 2**22, n // 5)) * rng.choice([-1, 1], n // 5)
    ints = ints.astype(np.float32)
    near = np.concatenate([ints, np.nextafter(ints, np.float32(np.inf)), np.nextafter(ints, np.float32(-np.inf)),
                           ints + np.float32(0.5), _uniform(rng, -4, 4, n // 5)]).astype(np.float32)
    g = _run("floor(a.x), fract(a.x), 0.0, 0.0", near)
    exact_floor = bool(np.array_equal(g[:, 0], np.floor(near)) and np.array_equal(g[:, 1], near - np.floor(near)))
    bits = rng.integers(0, 2**32, (n, 4), dtype=np.uint64).astype(np.uint32)
    bits = (bits & np.uint32(0x807FFFFF)) | (rng.integers(1, 254, (n, 4)).astype(np.uint32) << np.uint32(23))
    texels = bits.view(np.float32)
    g = _run("a", *(texels[:, i] for i in range(4)))
    fetch_exact = bool(np.array_equal(g.view(np.uint32), bits))

    m["noise_ratio"] = _noise_ratio(rng, n)
    m["sampler_weight_abs"], m["sampler_weight_bits"] = _sampler_weights()
    m["lod_abs"] = _sampler_lod()
    flags = {"contracts": contracts, "reassociates": reassociates, "factors": factors,
             "floor_fract_exact": exact_floor, "texel_fetch_exact": fetch_exact}
    return Profile(driver(), np.__version__, m, sorted(cr), flags, samples)


# The noise ops the probe measures, as texgraph source over a point p (the input 'position').
NOISE_PROBES = {
    "perlin": "perlin(position)",
    "value_noise": "value_noise(position)",
    "turbulence": "turbulence(position, octaves: 6, kind: abs)",
    "fbm": "fbm(position, octaves: 5, lacunarity: 1.93)",
}


def _noise_ratio(rng, n: int) -> float:
    """Each noise op's generated GLSL and the interpreter at the same float32 points (cells near
    the origin and at 10³, 10⁵, 10⁶): their largest difference over the interpreter's largest
    difference from float64 (0: the same bits everywhere)."""
    k = n // 4
    points = np.concatenate([rng.uniform(-4, 4, (k, 3)) + off for off in (0.0, 1e3, 1e5, 1e6)]).astype(np.float32)
    side = SIDE
    rows = -(-points.shape[0] // side)
    padded = np.zeros((rows * side, 3), np.float32)
    padded[:points.shape[0]] = points
    worst = 0.0
    for op, src in NOISE_PROBES.items():
        graph = compile_text(f"output h: float = {src}\n", f"probe_{op}.tg").graph
        cpu = interp.evaluate(graph, side, rows, extra={"position": padded})["h"][..., 0]
        f64 = interp.evaluate(graph, side, rows, extra={"position": padded}, precision="f64")["h"][..., 0]
        cpu, f64 = cpu.reshape(-1), f64.reshape(-1)  # extra's rows are the image's, as the texture's
        code = generate(graph).code
        g = _run_function(code, "tg_out_h(a.xyz), 0.0, 0.0, 0.0", padded)[:, 0]
        m = _finite_max(np.abs(cpu.astype(np.float64) - f64))
        d = _finite_max(np.abs(g.astype(np.float64) - cpu))
        worst = max(worst, d / m if m > 0 else (math.inf if d > 0 else 0.0))
    return worst if math.isfinite(worst) else 1e30


def _run_function(code: str, expr: str, points: np.ndarray) -> np.ndarray:
    """Like :func:`_run`, with generated function-form GLSL ``code`` before main."""
    global _FRAGMENT
    saved = _FRAGMENT
    _FRAGMENT = saved.replace("uniform sampler2D tg_args;", "uniform sampler2D tg_args;\n" + code.replace("%", "%%"))
    try:
        return _run(expr, points[:, 0], points[:, 1], points[:, 2])
    finally:
        _FRAGMENT = saved


_SAMPLER = """#version 330 core
uniform sampler2D tg_tex;
uniform int tg_n;
uniform float tg_scale;
out vec4 tg_result;
void main() {
    float t = (gl_FragCoord.x - 0.5) / float(tg_n - 1);
    %s
}
"""


def _pass(body: str, tex, n: int, setup=None) -> np.ndarray:
    ctx = context()
    out = ctx.texture((n, 1), 4, dtype="f4")
    fbo = ctx.framebuffer([out])
    prog = ctx.program(vertex_shader=VERTEX, fragment_shader=_SAMPLER % body)
    vao = ctx.vertex_array(prog, [])
    try:
        fbo.use()
        ctx.viewport = (0, 0, n, 1)
        tex.use(0)
        for name, value in (("tg_tex", 0), ("tg_n", n)):
            if name in prog:
                prog[name].value = value
        vao.render(vertices=3)
        return np.frombuffer(fbo.read(components=4, dtype="f4"), np.float32).reshape(n, 4)[:, 0].astype(np.float64)
    finally:
        for obj in (vao, prog, fbo, out):
            obj.release()


def _sampler_weights() -> tuple[float, float]:
    """Bilinear filtering of texels 0 and 1 at n sub-texel positions: the weight's largest error
    and how many fractional bits its distinct values show."""
    ctx = context()
    tex = ctx.texture((2, 1), 4, np.array([[0, 0, 0, 1], [1, 1, 1, 1]], np.float32).tobytes(), dtype="f4")
    tex.filter = (ctx.LINEAR, ctx.LINEAR)
    tex.repeat_x = tex.repeat_y = False
    n = 4096
    try:
        g = _pass("float u = (0.5 + t) / 2.0; tg_result = texture(tg_tex, vec2(u, 0.5));", tex, n)
    finally:
        tex.release()
    t = (np.arange(n) / (n - 1)).astype(np.float32)
    u = (np.float32(0.5) + t) / np.float32(2.0)
    exact = u.astype(np.float64) * 2 - 0.5
    levels = np.unique(g).size
    return _finite_max(np.abs(g - exact)), float(math.log2(max(levels - 1, 1)))


def _sampler_lod() -> float:
    """Trilinear filtering of a mip chain whose level k holds k, with an isotropic footprint of
    2^λ texels: the level of detail's largest error against λ, for λ in [0.05, 5.95]."""
    ctx = context()
    size = 64
    tex = ctx.texture((size, size), 4, np.zeros((size, size, 4), np.float32).tobytes(), dtype="f4")
    tex.build_mipmaps(0, int(math.log2(size)))
    level, s = 0, size
    while s >= 1:
        tex.write(np.full((s, s, 4), float(level), np.float32).tobytes(), level=level)
        level, s = level + 1, s // 2
    tex.filter = (ctx.LINEAR_MIPMAP_LINEAR, ctx.LINEAR)
    n = 2048
    try:
        body = ("float lam = 0.05 + 5.9 * t; float d = exp2(lam) / 64.0;"
                " tg_result = vec4(textureGrad(tg_tex, vec2(0.5), vec2(d, 0.0), vec2(0.0, d)).r, lam, d, 0.0);")
        g = _pass(body, tex, n)
        lam = 0.05 + 5.9 * (np.arange(n) / (n - 1))
    finally:
        tex.release()
    return _finite_max(np.abs(g - lam))
