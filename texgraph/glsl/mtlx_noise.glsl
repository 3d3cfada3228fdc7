//! helper mx_hash
// MaterialX's noise (its stdlib mx_noise.glsl, from OSL): Bob Jenkins' lookup3 final mix, and the
// lattice cell of a point clamped into int range (MaterialX's int(floor(x)) wherever that is defined).
uint tg_mx_rotl(uint x, int k) { return (x << k) | (x >> (32 - k)); }
uint tg_mx_bjfinal(uint a, uint b, uint c) {
    c ^= b; c -= tg_mx_rotl(b, 14);
    a ^= c; a -= tg_mx_rotl(c, 11);
    b ^= a; b -= tg_mx_rotl(a, 25);
    c ^= b; c -= tg_mx_rotl(b, 16);
    a ^= c; a -= tg_mx_rotl(c, 4);
    b ^= a; b -= tg_mx_rotl(a, 14);
    c ^= b; c -= tg_mx_rotl(b, 24);
    return c;
}
uint tg_mx_hash2(uint x, uint y) {
    uint s = 0xdeadbeefu + 21u;
    return tg_mx_bjfinal(s + x, s + y, s);
}
uint tg_mx_hash3(uint x, uint y, uint z) {
    uint s = 0xdeadbeefu + 25u;
    return tg_mx_bjfinal(s + x, s + y, s + z);
}
uvec3 tg_mx_cell(vec3 i) { return uvec3(ivec3(clamp(i, -2147483648.0, 2147483520.0))); }
float tg_mx_fade(float t) { return t * t * t * (t * (t * 6.0 - 15.0) + 10.0); }
float tg_mx_grad2(uint h, float x, float y) {
    h = h & 7u;
    float u = h < 4u ? x : y;
    float v = 2.0 * (h < 4u ? y : x);
    return ((h & 1u) != 0u ? -u : u) + ((h & 2u) != 0u ? -v : v);
}
float tg_mx_grad3(uint h, float x, float y, float z) {
    h = h & 15u;
    float u = h < 8u ? x : y;
    float v = h < 4u ? y : ((h == 12u || h == 14u) ? x : z);
    return ((h & 1u) != 0u ? -u : u) + ((h & 2u) != 0u ? -v : v);
}
float tg_mx_bilerp(float v0, float v1, float v2, float v3, float s, float t) {
    float s1 = 1.0 - s;
    return (1.0 - t) * (v0 * s1 + v1 * s) + t * (v2 * s1 + v3 * s);
}
float tg_mx_trilerp(float v0, float v1, float v2, float v3, float v4, float v5, float v6, float v7,
                    float s, float t, float r) {
    float s1 = 1.0 - s;
    float t1 = 1.0 - t;
    float r1 = 1.0 - r;
    return (r1 * (t1 * (v0 * s1 + v1 * s) + t * (v2 * s1 + v3 * s)) +
            r * (t1 * (v4 * s1 + v5 * s) + t * (v6 * s1 + v7 * s)));
}
// one channel of a noise: the hash itself (shift 32: the float noise) or one of its low bytes
uint tg_mx_channel(uint h, int k) { return k == 32 ? h : (h >> uint(k)) & 255u; }
float tg_mx_perlin2(vec2 p, int k) {
    vec2 i = floor(p);
    vec2 f = p - i;
    uvec3 c = tg_mx_cell(vec3(i, 0.0));
    float gx = f.x - 1.0, gy = f.y - 1.0;
    float r = tg_mx_bilerp(
        tg_mx_grad2(tg_mx_channel(tg_mx_hash2(c.x, c.y), k), f.x, f.y),
        tg_mx_grad2(tg_mx_channel(tg_mx_hash2(c.x + 1u, c.y), k), gx, f.y),
        tg_mx_grad2(tg_mx_channel(tg_mx_hash2(c.x, c.y + 1u), k), f.x, gy),
        tg_mx_grad2(tg_mx_channel(tg_mx_hash2(c.x + 1u, c.y + 1u), k), gx, gy),
        tg_mx_fade(f.x), tg_mx_fade(f.y));
    return 0.6616 * r;
}
float tg_mx_perlin3(vec3 p, int k) {
    vec3 i = floor(p);
    vec3 f = p - i;
    uvec3 c = tg_mx_cell(i);
    uvec3 d = c + 1u;
    vec3 g = f - 1.0;
    float r = tg_mx_trilerp(
        tg_mx_grad3(tg_mx_channel(tg_mx_hash3(c.x, c.y, c.z), k), f.x, f.y, f.z),
        tg_mx_grad3(tg_mx_channel(tg_mx_hash3(d.x, c.y, c.z), k), g.x, f.y, f.z),
        tg_mx_grad3(tg_mx_channel(tg_mx_hash3(c.x, d.y, c.z), k), f.x, g.y, f.z),
        tg_mx_grad3(tg_mx_channel(tg_mx_hash3(d.x, d.y, c.z), k), g.x, g.y, f.z),
        tg_mx_grad3(tg_mx_channel(tg_mx_hash3(c.x, c.y, d.z), k), f.x, f.y, g.z),
        tg_mx_grad3(tg_mx_channel(tg_mx_hash3(d.x, c.y, d.z), k), g.x, f.y, g.z),
        tg_mx_grad3(tg_mx_channel(tg_mx_hash3(c.x, d.y, d.z), k), f.x, g.y, g.z),
        tg_mx_grad3(tg_mx_channel(tg_mx_hash3(d.x, d.y, d.z), k), g.x, g.y, g.z),
        tg_mx_fade(f.x), tg_mx_fade(f.y), tg_mx_fade(f.z));
    return 0.9820 * r;
}
// the change of the noise along dp: each corner's gradient of dp blended as the noise blends it,
// plus the fade's slope 30t^2(t - 1)^2 times the blend's change along each axis
float tg_mx_fade_slope(float t) { float g = t - 1.0; return 30.0 * t * t * g * g; }
float tg_mx_perlin2_d(vec2 p, vec2 dp, int k) {
    vec2 i = floor(p);
    vec2 f = p - i;
    uvec3 c = tg_mx_cell(vec3(i, 0.0));
    float gx = f.x - 1.0, gy = f.y - 1.0;
    uint h0 = tg_mx_channel(tg_mx_hash2(c.x, c.y), k), h1 = tg_mx_channel(tg_mx_hash2(c.x + 1u, c.y), k);
    uint h2 = tg_mx_channel(tg_mx_hash2(c.x, c.y + 1u), k), h3 = tg_mx_channel(tg_mx_hash2(c.x + 1u, c.y + 1u), k);
    float v0 = tg_mx_grad2(h0, f.x, f.y), v1 = tg_mx_grad2(h1, gx, f.y);
    float v2 = tg_mx_grad2(h2, f.x, gy), v3 = tg_mx_grad2(h3, gx, gy);
    float s = tg_mx_fade(f.x), t = tg_mx_fade(f.y);
    float ds = tg_mx_fade_slope(f.x) * dp.x, dt = tg_mx_fade_slope(f.y) * dp.y;
    float s1 = 1.0 - s;
    float a0 = v0 * s1 + v1 * s, a1 = v2 * s1 + v3 * s;
    float d = tg_mx_bilerp(tg_mx_grad2(h0, dp.x, dp.y), tg_mx_grad2(h1, dp.x, dp.y), tg_mx_grad2(h2, dp.x, dp.y),
                           tg_mx_grad2(h3, dp.x, dp.y), s, t)
              + ((1.0 - t) * (v1 - v0) + t * (v3 - v2)) * ds + (a1 - a0) * dt;
    return 0.6616 * d;
}
float tg_mx_perlin3_d(vec3 p, vec3 dp, int k) {
    vec3 i = floor(p);
    vec3 f = p - i;
    uvec3 c = tg_mx_cell(i);
    uvec3 e = c + 1u;
    vec3 g = f - 1.0;
    float v[8];
    float dv[8];
    for (int n = 0; n < 8; n++) {
        bool bx = (n & 1) != 0, by = (n & 2) != 0, bz = (n & 4) != 0;
        uint h = tg_mx_channel(tg_mx_hash3(bx ? e.x : c.x, by ? e.y : c.y, bz ? e.z : c.z), k);
        v[n] = tg_mx_grad3(h, bx ? g.x : f.x, by ? g.y : f.y, bz ? g.z : f.z);
        dv[n] = tg_mx_grad3(h, dp.x, dp.y, dp.z);
    }
    float s = tg_mx_fade(f.x), t = tg_mx_fade(f.y), r = tg_mx_fade(f.z);
    float s1 = 1.0 - s, t1 = 1.0 - t, r1 = 1.0 - r;
    float a0 = v[0] * s1 + v[1] * s, a1 = v[2] * s1 + v[3] * s, a2 = v[4] * s1 + v[5] * s, a3 = v[6] * s1 + v[7] * s;
    float d_s = r1 * (t1 * (v[1] - v[0]) + t * (v[3] - v[2])) + r * (t1 * (v[5] - v[4]) + t * (v[7] - v[6]));
    float d_t = r1 * (a1 - a0) + r * (a3 - a2);
    float d_r = (t1 * a2 + t * a3) - (t1 * a0 + t * a1);
    float d = tg_mx_trilerp(dv[0], dv[1], dv[2], dv[3], dv[4], dv[5], dv[6], dv[7], s, t, r)
              + d_s * tg_mx_fade_slope(f.x) * dp.x + d_t * tg_mx_fade_slope(f.y) * dp.y
              + d_r * tg_mx_fade_slope(f.z) * dp.z;
    return 0.9820 * d;
}
float tg_mx_bits_to_01(uint h) { return float(h) / float(0xffffffffu); }
//! helper mx_noise2d needs mx_hash
float tg_mx_noise2d(vec2 p) { return tg_mx_perlin2(p, 32); }
//! helper mx_noise3d needs mx_hash
float tg_mx_noise3d(vec3 p) { return tg_mx_perlin3(p, 32); }
//! helper mx_vnoise2d needs mx_hash
vec3 tg_mx_vnoise2d(vec2 p) { return vec3(tg_mx_perlin2(p, 0), tg_mx_perlin2(p, 8), tg_mx_perlin2(p, 16)); }
//! helper mx_vnoise3d needs mx_hash
vec3 tg_mx_vnoise3d(vec3 p) { return vec3(tg_mx_perlin3(p, 0), tg_mx_perlin3(p, 8), tg_mx_perlin3(p, 16)); }
//! helper mx_noise2d_d needs mx_hash
float tg_mx_noise2d_d(vec2 p, vec2 dp) { return tg_mx_perlin2_d(p, dp, 32); }
//! helper mx_noise3d_d needs mx_hash
float tg_mx_noise3d_d(vec3 p, vec3 dp) { return tg_mx_perlin3_d(p, dp, 32); }
//! helper mx_vnoise2d_d needs mx_hash
vec3 tg_mx_vnoise2d_d(vec2 p, vec2 dp) {
    return vec3(tg_mx_perlin2_d(p, dp, 0), tg_mx_perlin2_d(p, dp, 8), tg_mx_perlin2_d(p, dp, 16));
}
//! helper mx_vnoise3d_d needs mx_hash
vec3 tg_mx_vnoise3d_d(vec3 p, vec3 dp) {
    return vec3(tg_mx_perlin3_d(p, dp, 0), tg_mx_perlin3_d(p, dp, 8), tg_mx_perlin3_d(p, dp, 16));
}
//! helper mx_cellnoise2d needs mx_hash
float tg_mx_cellnoise2d(vec2 p) {
    uvec3 c = tg_mx_cell(vec3(floor(p), 0.0));
    return tg_mx_bits_to_01(tg_mx_hash2(c.x, c.y));
}
//! helper mx_cellnoise3d needs mx_hash
float tg_mx_cellnoise3d(vec3 p) {
    uvec3 c = tg_mx_cell(floor(p));
    return tg_mx_bits_to_01(tg_mx_hash3(c.x, c.y, c.z));
}
//! helper mx_worley needs mx_hash
// MaterialX's mx_worley_noise (metric 0, Euclidean): one feature point per cell at
// cell + (mx_cell_noise_vec3(cell) - 0.5) * jitter + 0.5, the 3^n cells around p searched in its
// loop order with its strict <, keeping the three smallest squared distances and the nearest
// point's offset; the cells' lattice by MaterialX's int addition and int(floor()).
void tg_mx_bjmix(inout uint a, inout uint b, inout uint c) {
    a -= c; a ^= tg_mx_rotl(c, 4); c += b;
    b -= a; b ^= tg_mx_rotl(a, 6); a += c;
    c -= b; c ^= tg_mx_rotl(b, 8); b += a;
    a -= c; a ^= tg_mx_rotl(c, 16); c += b;
    b -= a; b ^= tg_mx_rotl(a, 19); a += c;
    c -= b; c ^= tg_mx_rotl(b, 4); b += a;
}
vec3 tg_mx_cellvec2(uvec3 c) {
    return vec3(tg_mx_bits_to_01(tg_mx_hash3(c.x, c.y, 0u)), tg_mx_bits_to_01(tg_mx_hash3(c.x, c.y, 1u)),
                tg_mx_bits_to_01(tg_mx_hash3(c.x, c.y, 2u)));
}
vec3 tg_mx_cellvec3(uvec3 c) {
    uint s = 0xdeadbeefu + 29u;
    uint a = s + c.x, b = s + c.y, d = s + c.z;
    tg_mx_bjmix(a, b, d);
    return vec3(tg_mx_bits_to_01(tg_mx_bjfinal(a, b, d)), tg_mx_bits_to_01(tg_mx_bjfinal(a + 1u, b, d)),
                tg_mx_bits_to_01(tg_mx_bjfinal(a + 2u, b, d)));
}
// keep dist among the three smallest (MaterialX's if / else-if cascade) and each one's offset
void tg_mx_worley_keep(float dist, vec3 diff, inout vec3 best, inout vec3 o0, inout vec3 o1, inout vec3 o2) {
    if (dist < best.x) { best.z = best.y; best.y = best.x; best.x = dist; o2 = o1; o1 = o0; o0 = diff; }
    else if (dist < best.y) { best.z = best.y; best.y = dist; o2 = o1; o1 = diff; }
    else if (dist < best.z) { best.z = dist; o2 = diff; }
}
// the distances to the nearest n feature points, or (style 1) the cell noise of the nearest one's cell
vec3 tg_mx_worley_result(vec3 best, vec3 at, int style, int n, int dim) {
    if (style == 0) return sqrt(best);
    uvec3 c = tg_mx_cell(floor(at));
    if (n == 1) return vec3(tg_mx_bits_to_01(dim == 2 ? tg_mx_hash2(c.x, c.y) : tg_mx_hash3(c.x, c.y, c.z)));
    return dim == 2 ? tg_mx_cellvec2(c) : tg_mx_cellvec3(c);
}
// each distance F's change along dp: -(offset . dp) / F, 0 at the feature point
float tg_mx_worley_slope(float best, vec3 offset, vec3 dp) {
    float f = sqrt(best);
    return f > 0.0 ? -dot(offset, dp) / f : 0.0;
}
void tg_mx_worley2d_search(vec2 p, float jitter, out vec3 best, out vec3 o0, out vec3 o1, out vec3 o2) {
    vec2 i = floor(p);
    vec2 f = p - i;
    uvec3 c = tg_mx_cell(vec3(i, 0.0));
    best = vec3(1e6);
    o0 = o1 = o2 = vec3(0.0);
    for (int x = -1; x <= 1; ++x) {
        for (int y = -1; y <= 1; ++y) {
            vec2 q = vec2(ivec2(c.xy + uvec2(ivec2(x, y))));
            vec2 off = tg_mx_cellvec2(tg_mx_cell(vec3(floor(q), 0.0))).xy;
            off -= 0.5;
            off *= jitter;
            off += 0.5;
            vec2 diff = (vec2(float(x), float(y)) + off) - f;
            tg_mx_worley_keep(dot(diff, diff), vec3(diff, 0.0), best, o0, o1, o2);
        }
    }
}
void tg_mx_worley3d_search(vec3 p, float jitter, out vec3 best, out vec3 o0, out vec3 o1, out vec3 o2) {
    vec3 i = floor(p);
    vec3 f = p - i;
    uvec3 c = tg_mx_cell(i);
    best = vec3(1e6);
    o0 = o1 = o2 = vec3(0.0);
    for (int x = -1; x <= 1; ++x) {
        for (int y = -1; y <= 1; ++y) {
            for (int z = -1; z <= 1; ++z) {
                vec3 q = vec3(ivec3(c + uvec3(ivec3(x, y, z))));
                vec3 off = tg_mx_cellvec3(tg_mx_cell(floor(q)));
                off -= 0.5;
                off *= jitter;
                off += 0.5;
                vec3 diff = (vec3(float(x), float(y), float(z)) + off) - f;
                tg_mx_worley_keep(dot(diff, diff), diff, best, o0, o1, o2);
            }
        }
    }
}
//! helper mx_worley2d needs mx_worley
vec3 tg_mx_worley2d(vec2 p, float jitter, int style, int n) {
    vec3 best, o0, o1, o2;
    tg_mx_worley2d_search(p, jitter, best, o0, o1, o2);
    return tg_mx_worley_result(best, vec3(o0.xy + p, 0.0), style, n, 2);
}
//! helper mx_worley3d needs mx_worley
vec3 tg_mx_worley3d(vec3 p, float jitter, int style, int n) {
    vec3 best, o0, o1, o2;
    tg_mx_worley3d_search(p, jitter, best, o0, o1, o2);
    return tg_mx_worley_result(best, o0 + p, style, n, 3);
}
//! helper mx_worley2d_d needs mx_worley
vec3 tg_mx_worley2d_d(vec2 p, vec2 dp, float jitter) {
    vec3 best, o0, o1, o2;
    tg_mx_worley2d_search(p, jitter, best, o0, o1, o2);
    vec3 d = vec3(dp, 0.0);
    return vec3(tg_mx_worley_slope(best.x, o0, d), tg_mx_worley_slope(best.y, o1, d), tg_mx_worley_slope(best.z, o2, d));
}
//! helper mx_worley3d_d needs mx_worley
vec3 tg_mx_worley3d_d(vec3 p, vec3 dp, float jitter) {
    vec3 best, o0, o1, o2;
    tg_mx_worley3d_search(p, jitter, best, o0, o1, o2);
    return vec3(tg_mx_worley_slope(best.x, o0, dp), tg_mx_worley_slope(best.y, o1, dp), tg_mx_worley_slope(best.z, o2, dp));
}
