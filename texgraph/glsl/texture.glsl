//! helper texture_reduce
// A texture coordinate reduced before its taps (exact in real arithmetic, and it keeps every later
// number small): NaN -> 0; repeat u - floor(u), mirrored repeat u - 2 floor(u/2) (+-inf -> 0 for
// both); clamp to edge and to border clamp(u, -2, 3), beyond which no filter's taps reach the texture.
// Wrap codes: 0 repeat, 1 mirrored repeat, 2 clamp to edge, 3 clamp to border.
float tg_texture_reduce(float u, int wrap) {
    if (isnan(u)) return 0.0;
    if (wrap >= 2) return clamp(u, -2.0, 3.0);
    if (isinf(u)) return 0.0;
    return wrap == 0 ? u - floor(u) : u - 2.0 * floor(u * 0.5);
}
//! helper texture_wrap
// GL 4.6 table 8.20 applied to tap index i on an axis of n texels (i >= -2n, which reduced
// coordinates guarantee, keeps % on non-negative operands); -1 stands for the border.
int tg_texture_wrap(int i, int n, int wrap) {
    if (wrap == 0) return (i + 2 * n) % n;
    if (wrap == 1) {
        int m = (i + 2 * n) % (2 * n) - n;
        return n - 1 - (m >= 0 ? m : -1 - m);
    }
    if (wrap == 2) return clamp(i, 0, n - 1);
    return i >= 0 && i < n ? i : -1;
}
//! helper texture_axis needs texture_reduce
// The taps on one axis of n texels: the first (unwrapped) texel, the tap count, the separable
// weights and, for the smooth filter, each texel centre minus the sample point, in texels.
// Filter codes: 0 nearest, 1 bilinear, 2 bicubic (Catmull-Rom), 3 sharp (cosine), 4 smooth.
struct tg_TexAxis { int first; int taps; vec4 w; vec4 d; };
tg_TexAxis tg_texture_axis(float u, int n, int wrap, int filt) {
    tg_TexAxis a;
    u = tg_texture_reduce(u, wrap);
    float fn = float(n);
    a.w = vec4(1.0, 0.0, 0.0, 0.0);
    a.d = vec4(0.0);
    if (filt == 0) {
        a.first = int(floor(u * fn));
        a.taps = 1;
        return a;
    }
    float x = u * fn - 0.5;
    float fi = floor(x);
    float s = x - fi;
    a.first = int(fi);
    if (filt == 1 || filt == 3) {
        float c = filt == 1 ? s : 0.5 - 0.5 * cos(3.14159265 * s);
        a.taps = 2;
        a.w = vec4(1.0 - c, c, 0.0, 0.0);
        return a;
    }
    a.first -= 1;
    a.taps = 4;
    a.w = vec4(s * (s * (-0.5 * s + 1.0) - 0.5), s * s * (1.5 * s - 2.5) + 1.0,
               s * (s * (-1.5 * s + 2.0) + 0.5), s * s * (0.5 * s - 0.5));
    a.d = vec4(-1.0 - s, -s, 1.0 - s, 2.0 - s);
    return a;
}
//! helper texture_radial
// The smooth filter's radial weight (1 - r^2/4)^2 (zero from r = 2 texels), from r^2.
float tg_texture_radial(float r2) {
    float q = max(1.0 - r2 * 0.25, 0.0);
    return q * q;
}
//! helper texture_lod
// The two levels to blend and the weight f of the second, from the squared footprint r2 (texels^2).
// Mip codes: 0 none, 1 nearest level, 2 linear between levels.
void tg_texture_lod(float r2, int levels, int mip, out int d0, out int d1, out float f) {
    d0 = 0;
    f = 0.0;
    if (mip == 1) {
        // d = ceil(lambda + 1/2) - 1, found by exact comparisons of r2 with 2^(2d+1)
        float edge = 2.0;
        while (d0 < levels - 1 && r2 > edge) {
            d0 += 1;
            edge *= 4.0;
        }
    } else if (mip == 2) {
        float lam = clamp(0.5 * log2(max(r2, 1.0)), 0.0, float(levels - 1));
        d0 = int(floor(lam));
        f = lam - float(d0);
    }
    d1 = min(d0 + 1, levels - 1);
}
//! helper texture_taps
// The anisotropic tap count N = min(a_max, ceil(Pmax/Pmin)), from the squared lengths, by exact
// comparisons (Pmin = 0 gives a_max).
int tg_texture_taps(float px, float py, int amax) {
    float lo = min(px, py);
    float hi = max(px, py);
    int n = 1;
    while (n < amax && float(n * n) * lo < hi) n += 1;
    return n;
}
//! helper texture_deriv vec
// A derivative made finite: NaN -> 0, clamped to +-2^32 texture widths.
$T tg_texture_deriv($T d) { return clamp(mix(d, $T(0.0), isnan(d)), -4294967296.0, 4294967296.0); }
//! helper texture_texel over 2d 2darray needs texture_wrap
// Texel (i, j) of level lvl (n texels), wrapped (GL 4.6 table 8.20); -1 (clamp to border): the border.
vec4 tg_texture_texel_$F($sampler t, int lvl, int i, int j, ivec2 n, $args) {
    int x = tg_texture_wrap(i, n.x, wrap.x);
    int y = tg_texture_wrap(j, n.y, wrap.y);
    return x < 0 || y < 0 ? border : texelFetch(t, $texel, lvl);
}
//! helper texture_level over 2d 2darray cube needs texture_axis texture_radial texture_texel_$F
// One mip level of a $F texture from explicit taps (y, then x, as the interpreter's).  Level sizes
// follow GL's rule max(1, n >> level): llvmpipe (Mesa 22) answers textureSize(t, level) whose level
// differs across the pixels of a quad with one pixel's answer.
vec4 tg_texture_level_$F($sampler t, int lvl, vec2 uv, int filt, $args) {
    ivec2 n = max(textureSize(t, 0).xy >> lvl, 1);
    tg_TexAxis ax = tg_texture_axis(uv.x, n.x, $wrap.x, filt);
    tg_TexAxis ay = tg_texture_axis(uv.y, n.y, $wrap.y, filt);
    $nearest
    vec4 acc = vec4(0.0);
    float wsum = 0.0;
    for (int j = 0; j < ay.taps; ++j) {
        for (int i = 0; i < ax.taps; ++i) {
            vec4 c = tg_texture_texel_$F(t, lvl, ax.first + i, ay.first + j, n, $pass);
            float w = filt == 4 ? tg_texture_radial(ax.d[i] * ax.d[i] + ay.d[j] * ay.d[j]) : ax.w[i] * ay.w[j];
            wsum += w;
            acc += w * c;
        }
    }
    return filt == 4 ? acc / wsum : acc;
}
//! helper texture_level_3d needs texture_axis texture_wrap texture_radial
// One mip level of a 3D texture, from explicit texelFetch taps (loops z, y, x as the interpreter's).
vec4 tg_texture_level_3d(sampler3D t, int lvl, vec3 uvw, int filt, ivec3 wrap, vec4 border) {
    ivec3 n = max(textureSize(t, 0) >> lvl, 1);
    tg_TexAxis ax = tg_texture_axis(uvw.x, n.x, wrap.x, filt);
    tg_TexAxis ay = tg_texture_axis(uvw.y, n.y, wrap.y, filt);
    tg_TexAxis az = tg_texture_axis(uvw.z, n.z, wrap.z, filt);
    vec4 acc = vec4(0.0);
    float wsum = 0.0;
    for (int k = 0; k < az.taps; ++k) {
        int z = tg_texture_wrap(az.first + k, n.z, wrap.z);
        for (int j = 0; j < ay.taps; ++j) {
            int y = tg_texture_wrap(ay.first + j, n.y, wrap.y);
            for (int i = 0; i < ax.taps; ++i) {
                int x = tg_texture_wrap(ax.first + i, n.x, wrap.x);
                vec4 c = x < 0 || y < 0 || z < 0 ? border : texelFetch(t, ivec3(x, y, z), lvl);
                float w = filt == 4
                    ? tg_texture_radial(ax.d[i] * ax.d[i] + ay.d[j] * ay.d[j] + az.d[k] * az.d[k])
                    : ax.w[i] * ay.w[j] * az.w[k];
                wsum += w;
                acc += w * c;
            }
        }
    }
    return filt == 4 ? acc / wsum : acc;
}
//! helper texture_sample over 2d 2darray 3d cube needs texture_deriv:$deriv texture_taps texture_lod texture_level_$F
// Explicit sampling of a $F texture with `levels` mip levels, as textures/sampling.py (cube maps:
// cube.py) defines it: the kind's footprint px, py, N anisotropic taps along the major derivative,
// each filtered at the level(s) of max(px, py)/N^2, averaged.  (texture.glsl: one body for all kinds.)
vec4 tg_texture_sample_$F($sampler t, int levels, $coord coord, $deriv dx, $deriv dy, $modes) {
    dx = tg_texture_deriv(dx);
    dy = tg_texture_deriv(dy);
    $footprint
    int n = tg_texture_taps(px, py, amax);
    $deriv major = px >= py ? dx : dy;
    int d0, d1;
    float f;
    tg_texture_lod(max(px, py) / float(n * n), levels, mip, d0, d1, f);
    vec4 acc = vec4(0.0);
    for (int k = 1; k <= n; ++k) {
        $deriv p = $origin + (float(k) / float(n + 1) - 0.5) * major;
        $tap
        vec4 a = tg_texture_level_$F(t, d0, $point, filt, $pass);
        // a * 1.0 + b * 0.0 is a, exactly
        acc += f == 0.0 ? a : a * (1.0 - f) + tg_texture_level_$F(t, d1, $point, filt, $pass) * f;
    }
    return acc / float(n);
}
//! case 2d
// The kinds of texture_texel, texture_level and texture_sample.  A case's parameters: $sampler,
// $coord and $deriv the sampler, coordinate and derivative types; $modes the parameters of
// tg_texture_sample after dy (they name amax, filt and mip); $footprint what computes px and py
// from the finite dx and dy (and anything the taps need); $origin the point the taps move from along
// the major derivative; $tap what turns a tap's point p into the coordinate $point of the kind's
// level lookup, tg_texture_level(t, lvl, $point, filt, $pass); $args the declarations of the names
// $pass passes to it and its texel reads; $wrap the two axes' wrap codes, $nearest what filters the
// nearest texel itself, and $texel the texelFetch coordinate of wrapped x and y.
// A 2D texture (a 1D one too: one texel high, sampled at v = 0.5 with wrap.y clamp to edge).
//! $sampler sampler2D
//! $coord vec2
//! $deriv vec2
//! $modes ivec2 wrap, int filt, int mip, int amax, vec4 border
//! $footprint
    vec2 size = vec2(textureSize(t, 0));
    vec2 ex = dx * size;
    vec2 ey = dy * size;
    float px = ex.x * ex.x + ex.y * ex.y;
    float py = ey.x * ey.x + ey.y * ey.y;
//! $origin coord
//! $tap
//! $point p
//! $args ivec2 wrap, vec4 border
//! $pass wrap, border
//! $wrap wrap
//! $nearest
//! $texel ivec2(x, y)
//! case 2darray
// A 2D array texture: coord.z is the layer, clamp(floor(l + 0.5), 0, layers - 1).
//! $sampler sampler2DArray
//! $coord vec3
//! $deriv vec2
//! $modes ivec2 wrap, int filt, int mip, int amax, vec4 border
//! $footprint
    ivec3 dims = textureSize(t, 0);
    vec2 size = vec2(dims.xy);
    float l = isnan(coord.z) ? 0.0 : coord.z;
    int layer = int(clamp(floor(l + 0.5), 0.0, float(dims.z - 1)));
    vec2 ex = dx * size;
    vec2 ey = dy * size;
    float px = ex.x * ex.x + ex.y * ex.y;
    float py = ey.x * ey.x + ey.y * ey.y;
//! $origin coord.xy
//! $tap
//! $point p
//! $args int layer, ivec2 wrap, vec4 border
//! $pass layer, wrap, border
//! $wrap wrap
//! $nearest
//! $texel ivec3(x, y, layer)
//! case 3d
// A 3D texture (its level lookup is texture_level_3d's three axes).
//! $sampler sampler3D
//! $coord vec3
//! $deriv vec3
//! $modes ivec3 wrap, int filt, int mip, int amax, vec4 border
//! $footprint
    vec3 size = vec3(textureSize(t, 0));
    vec3 ex = dx * size;
    vec3 ey = dy * size;
    float px = ex.x * ex.x + ex.y * ex.y + ex.z * ex.z;
    float py = ey.x * ey.x + ey.y * ey.y + ey.z * ey.z;
//! $origin coord
//! $tap
//! $point p
//! $pass wrap, border
//! helper texture_hw_2d needs texture_reduce texture_deriv:vec2
// The hardware path: the GL sampler state filters (wrap, min/mag filter, mip, anisotropy) with the
// compiler's derivatives; coordinates are reduced as the explicit path reduces them, which
// explicit gradients make harmless and which keeps huge coordinates exact.
vec4 tg_texture_hw_2d(sampler2D t, vec2 uv, vec2 dx, vec2 dy, ivec2 wrap) {
    vec2 p = vec2(tg_texture_reduce(uv.x, wrap.x), tg_texture_reduce(uv.y, wrap.y));
    return textureGrad(t, p, tg_texture_deriv(dx), tg_texture_deriv(dy));
}
//! helper texture_hw_2darray needs texture_reduce texture_deriv:vec2
vec4 tg_texture_hw_2darray(sampler2DArray t, vec3 uvl, vec2 dx, vec2 dy, ivec2 wrap) {
    vec3 p = vec3(tg_texture_reduce(uvl.x, wrap.x), tg_texture_reduce(uvl.y, wrap.y), isnan(uvl.z) ? 0.0 : uvl.z);
    return textureGrad(t, p, tg_texture_deriv(dx), tg_texture_deriv(dy));
}
//! helper texture_hw_3d needs texture_reduce texture_deriv:vec3
vec4 tg_texture_hw_3d(sampler3D t, vec3 uvw, vec3 dx, vec3 dy, ivec3 wrap) {
    vec3 p = vec3(tg_texture_reduce(uvw.x, wrap.x), tg_texture_reduce(uvw.y, wrap.y), tg_texture_reduce(uvw.z, wrap.z));
    return textureGrad(t, p, tg_texture_deriv(dx), tg_texture_deriv(dy));
}
//! helper texture_udim_cell
// The entry of a UDIM set's tile table for uv (textures/udim.py): with box = (u0, v0, columns,
// rows) the set's tiles' bounds, tile (floor(u), floor(v)) inside it is entry
// (floor(v) - v0) * columns + floor(u) - u0; outside it (or infinite) the table's last entry, -1.
// NaN reads as 0.
int tg_texture_udim_cell(vec2 uv, ivec4 box) {
    vec2 f = floor(mix(uv, vec2(0.0), isnan(uv))) - vec2(box.xy);
    if (f.x >= 0.0 && f.y >= 0.0 && f.x < float(box.z) && f.y < float(box.w)) return int(f.y) * box.z + int(f.x);
    return box.z * box.w;
}
//! helper texture_sample_udim needs texture_udim_cell texture_sample_2darray
// A UDIM set, uploaded as a 2D array of one layer per tile: layer `layer` (the tile uv falls in,
// from the set's table; -1: no tile, transparent black) at fract(uv), clamped to the tile's edges
// so that neighbouring tiles never bleed, as textures/sampling.py defines it.
vec4 tg_texture_sample_udim(sampler2DArray t, int levels, vec2 uv, vec2 dx, vec2 dy, int layer, int filt, int mip, int amax) {
    if (layer < 0) return vec4(0.0);
    uv = mix(uv, vec2(0.0), isnan(uv));
    return tg_texture_sample_2darray(t, levels, vec3(uv - floor(uv), float(layer)), dx, dy, ivec2(2), filt, mip, amax, vec4(0.0));
}
