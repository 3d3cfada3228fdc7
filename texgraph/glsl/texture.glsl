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
//! helper texture_level_2d needs texture_axis texture_wrap texture_radial
// One mip level of a 2D texture, interpolated from explicit texelFetch taps.  Level sizes follow GL's
// rule max(1, n >> level) instead of textureSize(t, level): llvmpipe (Mesa 22) answers a size query
// whose level differs across the pixels of a quad with one pixel's answer.
vec4 tg_texture_level_2d(sampler2D t, int lvl, vec2 uv, ivec2 wrap, int filt, vec4 border) {
    ivec2 n = max(textureSize(t, 0) >> lvl, 1);
    tg_TexAxis ax = tg_texture_axis(uv.x, n.x, wrap.x, filt);
    tg_TexAxis ay = tg_texture_axis(uv.y, n.y, wrap.y, filt);
    vec4 acc = vec4(0.0);
    float wsum = 0.0;
    for (int j = 0; j < ay.taps; ++j) {
        int y = tg_texture_wrap(ay.first + j, n.y, wrap.y);
        for (int i = 0; i < ax.taps; ++i) {
            int x = tg_texture_wrap(ax.first + i, n.x, wrap.x);
            vec4 c = x < 0 || y < 0 ? border : texelFetch(t, ivec2(x, y), lvl);
            float w = filt == 4 ? tg_texture_radial(ax.d[i] * ax.d[i] + ay.d[j] * ay.d[j]) : ax.w[i] * ay.w[j];
            wsum += w;
            acc += w * c;
        }
    }
    return filt == 4 ? acc / wsum : acc;
}
//! helper texture_level_2darray needs texture_axis texture_wrap texture_radial
// One mip level of one layer of a 2D array texture, from explicit texelFetch taps.
vec4 tg_texture_level_2darray(sampler2DArray t, int lvl, vec2 uv, int layer, ivec2 wrap, int filt, vec4 border) {
    ivec2 n = max(textureSize(t, 0).xy >> lvl, 1);
    tg_TexAxis ax = tg_texture_axis(uv.x, n.x, wrap.x, filt);
    tg_TexAxis ay = tg_texture_axis(uv.y, n.y, wrap.y, filt);
    vec4 acc = vec4(0.0);
    float wsum = 0.0;
    for (int j = 0; j < ay.taps; ++j) {
        int y = tg_texture_wrap(ay.first + j, n.y, wrap.y);
        for (int i = 0; i < ax.taps; ++i) {
            int x = tg_texture_wrap(ax.first + i, n.x, wrap.x);
            vec4 c = x < 0 || y < 0 ? border : texelFetch(t, ivec3(x, y, layer), lvl);
            float w = filt == 4 ? tg_texture_radial(ax.d[i] * ax.d[i] + ay.d[j] * ay.d[j]) : ax.w[i] * ay.w[j];
            wsum += w;
            acc += w * c;
        }
    }
    return filt == 4 ? acc / wsum : acc;
}
//! helper texture_level_3d needs texture_axis texture_wrap texture_radial
// One mip level of a 3D texture, from explicit texelFetch taps (loops z, y, x as the interpreter's).
vec4 tg_texture_level_3d(sampler3D t, int lvl, vec3 uvw, ivec3 wrap, int filt, vec4 border) {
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
//! helper texture_mip_2d needs texture_lod texture_level_2d
vec4 tg_texture_mip_2d(sampler2D t, int levels, vec2 uv, float r2, ivec2 wrap, int filt, int mip, vec4 border) {
    int d0, d1;
    float f;
    tg_texture_lod(r2, levels, mip, d0, d1, f);
    vec4 a = tg_texture_level_2d(t, d0, uv, wrap, filt, border);
    if (f == 0.0) return a;  // a * 1.0 + b * 0.0 is a, exactly
    return a * (1.0 - f) + tg_texture_level_2d(t, d1, uv, wrap, filt, border) * f;
}
//! helper texture_mip_2darray needs texture_lod texture_level_2darray
vec4 tg_texture_mip_2darray(sampler2DArray t, int levels, vec2 uv, int layer, float r2, ivec2 wrap, int filt,
                        int mip, vec4 border) {
    int d0, d1;
    float f;
    tg_texture_lod(r2, levels, mip, d0, d1, f);
    vec4 a = tg_texture_level_2darray(t, d0, uv, layer, wrap, filt, border);
    if (f == 0.0) return a;
    return a * (1.0 - f) + tg_texture_level_2darray(t, d1, uv, layer, wrap, filt, border) * f;
}
//! helper texture_mip_3d needs texture_lod texture_level_3d
vec4 tg_texture_mip_3d(sampler3D t, int levels, vec3 uvw, float r2, ivec3 wrap, int filt, int mip, vec4 border) {
    int d0, d1;
    float f;
    tg_texture_lod(r2, levels, mip, d0, d1, f);
    vec4 a = tg_texture_level_3d(t, d0, uvw, wrap, filt, border);
    if (f == 0.0) return a;
    return a * (1.0 - f) + tg_texture_level_3d(t, d1, uvw, wrap, filt, border) * f;
}
//! helper texture_sample_2d needs texture_deriv:vec2 texture_taps texture_mip_2d
// Explicit sampling of a 2D texture with `levels` mip levels (a 1D texture too, at v = 0.5 with
// wrap.y clamp to edge): footprint, anisotropic taps along the major derivative, level selection
// and interpolation, exactly as texgraph/textures/sampling.py defines them.
vec4 tg_texture_sample_2d(sampler2D t, int levels, vec2 uv, vec2 dx, vec2 dy, ivec2 wrap, int filt, int mip,
                      int amax, vec4 border) {
    vec2 size = vec2(textureSize(t, 0));
    dx = tg_texture_deriv(dx);
    dy = tg_texture_deriv(dy);
    vec2 ex = dx * size;
    vec2 ey = dy * size;
    float px = ex.x * ex.x + ex.y * ex.y;
    float py = ey.x * ey.x + ey.y * ey.y;
    int n = tg_texture_taps(px, py, amax);
    vec2 major = px >= py ? dx : dy;
    float r2 = max(px, py) / float(n * n);
    vec4 acc = vec4(0.0);
    for (int k = 1; k <= n; ++k) {
        vec2 p = uv + (float(k) / float(n + 1) - 0.5) * major;
        acc += tg_texture_mip_2d(t, levels, p, r2, wrap, filt, mip, border);
    }
    return acc / float(n);
}
//! helper texture_sample_2darray needs texture_deriv:vec2 texture_taps texture_mip_2darray
// Explicit sampling of a 2D array texture: uvl.z is the layer, clamp(floor(l + 0.5), 0, layers - 1).
vec4 tg_texture_sample_2darray(sampler2DArray t, int levels, vec3 uvl, vec2 dx, vec2 dy, ivec2 wrap, int filt,
                           int mip, int amax, vec4 border) {
    ivec3 dims = textureSize(t, 0);
    vec2 size = vec2(dims.xy);
    float l = isnan(uvl.z) ? 0.0 : uvl.z;
    int layer = int(clamp(floor(l + 0.5), 0.0, float(dims.z - 1)));
    dx = tg_texture_deriv(dx);
    dy = tg_texture_deriv(dy);
    vec2 ex = dx * size;
    vec2 ey = dy * size;
    float px = ex.x * ex.x + ex.y * ex.y;
    float py = ey.x * ey.x + ey.y * ey.y;
    int n = tg_texture_taps(px, py, amax);
    vec2 major = px >= py ? dx : dy;
    float r2 = max(px, py) / float(n * n);
    vec4 acc = vec4(0.0);
    for (int k = 1; k <= n; ++k) {
        vec2 p = uvl.xy + (float(k) / float(n + 1) - 0.5) * major;
        acc += tg_texture_mip_2darray(t, levels, p, layer, r2, wrap, filt, mip, border);
    }
    return acc / float(n);
}
//! helper texture_sample_3d needs texture_deriv:vec3 texture_taps texture_mip_3d
// Explicit sampling of a 3D texture.
vec4 tg_texture_sample_3d(sampler3D t, int levels, vec3 uvw, vec3 dx, vec3 dy, ivec3 wrap, int filt, int mip,
                      int amax, vec4 border) {
    vec3 size = vec3(textureSize(t, 0));
    dx = tg_texture_deriv(dx);
    dy = tg_texture_deriv(dy);
    vec3 ex = dx * size;
    vec3 ey = dy * size;
    float px = ex.x * ex.x + ex.y * ex.y + ex.z * ex.z;
    float py = ey.x * ey.x + ey.y * ey.y + ey.z * ey.z;
    int n = tg_texture_taps(px, py, amax);
    vec3 major = px >= py ? dx : dy;
    float r2 = max(px, py) / float(n * n);
    vec4 acc = vec4(0.0);
    for (int k = 1; k <= n; ++k) {
        vec3 p = uvw + (float(k) / float(n + 1) - 0.5) * major;
        acc += tg_texture_mip_3d(t, levels, p, r2, wrap, filt, mip, border);
    }
    return acc / float(n);
}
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
