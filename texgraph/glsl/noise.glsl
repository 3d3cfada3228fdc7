//! helper pcg3d
// Jarzynski & Olano 2020, "Hash Functions for GPU Rendering": 32-bit unsigned, wraps like numpy.
uvec3 tg_pcg3d(uvec3 v) {
    v = v * 1664525u + 1013904223u;
    v.x += v.y * v.z; v.y += v.z * v.x; v.z += v.x * v.y;
    v ^= v >> 16u;
    v.x += v.y * v.z; v.y += v.z * v.x; v.z += v.x * v.y;
    return v;
}
//! helper lattice
// Lattice cell of a floored point: clamped into int range (int() of larger floats is undefined
// in GLSL), then the same bits as uint.
uvec3 tg_lattice(vec3 i) { return uvec3(ivec3(clamp(i, -2147483648.0, 2147483520.0))); }
//! helper cell_noise needs pcg3d lattice
float tg_cell_noise(vec3 p) { return float(tg_pcg3d(tg_lattice(floor(p))).x >> 8u) * (1.0 / 16777216.0); }
//! helper value_noise needs pcg3d lattice
// r(i, j, k) in [-1, 1): the top 24 bits of the hash, exactly.
float tg_value_r(uvec3 c) { return float(tg_pcg3d(c).x >> 8u) * (1.0 / 8388608.0) - 1.0; }
// The cubic weight w(t) = 2|t|^3 - 3t^2 + 1, for |t| in [0, 1].
vec3 tg_value_w(vec3 t) { return (2.0 * t - 3.0) * t * t + 1.0; }
float tg_value_noise(vec3 p) {
    vec3 i = floor(p);
    vec3 f = p - i;
    vec3 w0 = tg_value_w(f), w1 = tg_value_w(1.0 - f);
    uvec3 c = tg_lattice(i), d = c + 1u;
    float x00 = w0.x * tg_value_r(c) + w1.x * tg_value_r(uvec3(d.x, c.y, c.z));
    float x10 = w0.x * tg_value_r(uvec3(c.x, d.y, c.z)) + w1.x * tg_value_r(uvec3(d.x, d.y, c.z));
    float x01 = w0.x * tg_value_r(uvec3(c.x, c.y, d.z)) + w1.x * tg_value_r(uvec3(d.x, c.y, d.z));
    float x11 = w0.x * tg_value_r(uvec3(c.x, d.y, d.z)) + w1.x * tg_value_r(d);
    return w0.z * (w0.y * x00 + w1.y * x10) + w1.z * (w0.y * x01 + w1.y * x11);
}
//! helper perlin
// Ken Perlin's improved noise (2002) and his permutation table
const int tg_perlin_perm[256] = int[256](151,160,137,91,90,15,131,13,201,95,96,53,194,233,7,225,140,36,
103,30,69,142,8,99,37,240,21,10,23,190,6,148,247,120,234,75,0,26,197,62,94,252,219,203,117,35,11,32,57,
177,33,88,237,149,56,87,174,20,125,136,171,168,68,175,74,165,71,134,139,48,27,166,77,146,158,231,83,111,
229,122,60,211,133,230,220,105,92,41,55,46,245,40,244,102,143,54,65,25,63,161,1,216,80,73,209,76,132,187,
208,89,18,169,200,196,135,130,116,188,159,86,164,100,109,198,173,186,3,64,52,217,226,250,124,123,5,202,
38,147,118,126,255,82,85,212,207,206,59,227,47,16,58,17,182,189,28,42,223,183,170,213,119,248,152,2,44,
154,163,70,221,153,101,155,167,43,172,9,129,22,39,253,19,98,108,110,79,113,224,232,178,185,112,104,218,
246,97,228,251,34,242,193,238,210,144,12,191,179,162,241,81,51,145,235,249,14,239,107,49,192,214,31,181,
199,106,157,184,84,204,176,115,121,50,45,127,4,150,254,138,236,205,93,222,114,67,29,24,72,243,141,128,
195,78,66,215,61,156,180);
int tg_perlin_p(int i) { return tg_perlin_perm[i & 255]; }
float tg_perlin_grad(int h, vec3 d) {
    h = tg_perlin_p(h) & 15;
    float u = h < 8 ? d.x : d.y;
    float v = h < 4 ? d.y : (h == 12 || h == 14 ? d.x : d.z);
    return ((h & 1) == 0 ? u : -u) + ((h & 2) == 0 ? v : -v);
}
float tg_perlin_lerp(float t, float a, float b) { return a + t * (b - a); }
// an x edge of the cell: two corners' gradient terms blended by the fade s
float tg_perlin_x(int h0, int h1, vec3 d, float s) {
    return tg_perlin_lerp(s, tg_perlin_grad(h0, d), tg_perlin_grad(h1, d - vec3(1.0, 0.0, 0.0)));
}
float tg_perlin(vec3 p) {
    vec3 i = floor(p);
    vec3 f = p - i;
    // floor(p) mod 256 in float: exact at any magnitude, unlike int()
    ivec3 c = ivec3(i - 256.0 * floor(i * 0.00390625));
    vec3 s = f * f * f * (f * (f * 6.0 - 15.0) + 10.0);
    int a = tg_perlin_p(c.x) + c.y, aa = tg_perlin_p(a) + c.z, ab = tg_perlin_p(a + 1) + c.z;
    int b = tg_perlin_p(c.x + 1) + c.y, ba = tg_perlin_p(b) + c.z, bb = tg_perlin_p(b + 1) + c.z;
    float y0 = tg_perlin_lerp(s.y, tg_perlin_x(aa, ba, f, s.x),
        tg_perlin_x(ab, bb, f - vec3(0.0, 1.0, 0.0), s.x));
    float y1 = tg_perlin_lerp(s.y, tg_perlin_x(aa + 1, ba + 1, f - vec3(0.0, 0.0, 1.0), s.x),
        tg_perlin_x(ab + 1, bb + 1, f - vec3(0.0, 1.0, 1.0), s.x));
    return tg_perlin_lerp(s.z, y0, y1);
}
//! helper gradient_noise needs pcg3d lattice
// Hashed gradient noise: Perlin's improved noise with the corner gradient picked by the top 4 bits
// of pcg3d(corner).x instead of his permutation table (integer arithmetic, no array reads).
// The signs are flipped by the bits (the same bits as negation).
float tg_gradient_noise_g(uvec3 c, vec3 d) {
    uint h = tg_pcg3d(c).x >> 28u;
    float u = h < 8u ? d.x : d.y;
    float v = h < 4u ? d.y : (h == 12u || h == 14u ? d.x : d.z);
    return uintBitsToFloat(floatBitsToUint(u) ^ (h << 31u)) + uintBitsToFloat(floatBitsToUint(v) ^ ((h >> 1u) << 31u));
}
float tg_gradient_noise_lerp(float t, float a, float b) { return a + t * (b - a); }
// an x edge of the cell: two corners' gradient terms blended by the fade s
float tg_gradient_noise_x(uvec3 c0, uvec3 c1, vec3 d, float s) {
    return tg_gradient_noise_lerp(s, tg_gradient_noise_g(c0, d), tg_gradient_noise_g(c1, d - vec3(1.0, 0.0, 0.0)));
}
float tg_gradient_noise(vec3 p) {
    vec3 i = floor(p);
    vec3 f = p - i;
    vec3 s = f * f * f * (f * (f * 6.0 - 15.0) + 10.0);
    uvec3 c = tg_lattice(i), d = c + 1u;
    float y0 = tg_gradient_noise_lerp(s.y, tg_gradient_noise_x(c, uvec3(d.x, c.y, c.z), f, s.x),
        tg_gradient_noise_x(uvec3(c.x, d.y, c.z), uvec3(d.x, d.y, c.z), f - vec3(0.0, 1.0, 0.0), s.x));
    // on a lattice plane of z (a 2D bake's z = 0) the upper corners weigh 0: the lower face's value
    if (s.z == 0.0) return y0;
    float y1 = tg_gradient_noise_lerp(s.y,
        tg_gradient_noise_x(uvec3(c.x, c.y, d.z), uvec3(d.x, c.y, d.z), f - vec3(0.0, 0.0, 1.0), s.x),
        tg_gradient_noise_x(uvec3(c.x, d.y, d.z), d, f - vec3(0.0, 1.0, 1.0), s.x));
    return tg_gradient_noise_lerp(s.z, y0, y1);
}
//! helper turbulence over perlin value_noise gradient_noise
// sum of noise(2^i f p) / (2^i f), i < octaves; frequency 0 gives 0 (as x / 0 does)
float tg_turbulence_$F(vec3 p, int octaves, float f, bool absolute) {
    float sum = 0.0, amp = f == 0.0 ? 0.0 : 1.0 / f;
    for (int i = 0; i < octaves; ++i) {
        float n = tg_$F(f * p);
        sum += amp * (absolute ? abs(n) : n);
        f *= 2.0; amp *= 0.5;
    }
    return sum;
}
//! helper fbm over perlin value_noise gradient_noise
// sum of gain^i noise(lacunarity^i p), i < octaves
float tg_fbm_$F(vec3 p, int octaves, float lacunarity, float gain) {
    float sum = 0.0, amp = 1.0, f = 1.0;
    for (int i = 0; i < octaves; ++i) {
        sum += amp * tg_$F(f * p);
        f *= lacunarity; amp *= gain;
    }
    return sum;
}
//! helper octaves over perlin value_noise gradient_noise
// fbm and turbulence with filter: box, the expansion's operations in order: octave i is faded by
// a = clamp(2 - f w / 0.5, 0, 1) to its mean (0 signed, `mean` for |noise|); its noise is computed
// only where a > 0, and a signed sum ends at the first octave faded out (with lacunarity >= 1 every
// later one is faded out too, and adds amp * (0 * 0)).
float tg_octaves_$F(vec3 p, int octaves, float w, float f, float amp, float lacunarity, float gain,
                    bool absolute, float mean) {
    float sum = 0.0;
    // |w| where below 1e30, else 1e30 (NaN and infinities too), by the bits: a compiler may drop a
    // comparison's NaN case, an unsigned comparison of the bits it cannot
    uint bits = floatBitsToUint(w) & 0x7fffffffu;
    w = bits < 0x7149f2cau ? uintBitsToFloat(bits) : 1.0e+30;
    for (int i = 0; i < octaves; ++i) {
        float a = min(max(2.0 - f * w * 2.0, 0.0), 1.0);
        if (a <= 0.0 && !absolute && lacunarity >= 1.0) break;
        float n = 0.0;
        if (a > 0.0) {
            n = tg_$F(f * p);
            if (absolute) n = abs(n);
        }
        float term = a * n;
        if (absolute) term = term + (1.0 - a) * mean;
        sum += amp * term;
        f *= lacunarity; amp *= gain;
    }
    return sum;
}
//! helper perlin_gradient needs perlin
// grad(h, d) is dot(g, d) for a direction g of two signed unit axes: the corner's gradient.
vec3 tg_perlin_gdir(int h) {
    h = tg_perlin_p(h) & 15;
    vec3 u = h < 8 ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 1.0, 0.0);
    vec3 v = h < 4 ? vec3(0.0, 1.0, 0.0) : (h == 12 || h == 14 ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 0.0, 1.0));
    return ((h & 1) == 0 ? u : -u) + ((h & 2) == 0 ? v : -v);
}
// a corner's (gradient, value) pair
vec4 tg_perlin_corner(int h, vec3 d) { return vec4(tg_perlin_gdir(h), tg_perlin_grad(h, d)); }
// lerp of (gradient, value) pairs by the fade s, plus the fade's slope ds (along one axis) times
// the values' difference
vec4 tg_perlin_dlerp(float s, vec3 ds, vec4 a, vec4 b) { return a + s * (b - a) + vec4(ds * (b.w - a.w), 0.0); }
// the analytic gradient of tg_perlin: its trilinear blend, with s'(t) = 30 t^2 (t - 1)^2
vec3 tg_perlin_gradient(vec3 p) {
    vec3 i = floor(p);
    vec3 f = p - i;
    ivec3 c = ivec3(i - 256.0 * floor(i * 0.00390625));
    vec3 s = f * f * f * (f * (f * 6.0 - 15.0) + 10.0);
    vec3 g = f - 1.0;
    vec3 ds = 30.0 * f * f * g * g;
    int a = tg_perlin_p(c.x) + c.y, aa = tg_perlin_p(a) + c.z, ab = tg_perlin_p(a + 1) + c.z;
    int b = tg_perlin_p(c.x + 1) + c.y, ba = tg_perlin_p(b) + c.z, bb = tg_perlin_p(b + 1) + c.z;
    vec3 dx = vec3(ds.x, 0.0, 0.0), dy = vec3(0.0, ds.y, 0.0), dz = vec3(0.0, 0.0, ds.z);
    vec4 x00 = tg_perlin_dlerp(s.x, dx, tg_perlin_corner(aa, f), tg_perlin_corner(ba, vec3(g.x, f.y, f.z)));
    vec4 x10 = tg_perlin_dlerp(s.x, dx, tg_perlin_corner(ab, vec3(f.x, g.y, f.z)),
        tg_perlin_corner(bb, vec3(g.x, g.y, f.z)));
    vec4 x01 = tg_perlin_dlerp(s.x, dx, tg_perlin_corner(aa + 1, vec3(f.x, f.y, g.z)),
        tg_perlin_corner(ba + 1, vec3(g.x, f.y, g.z)));
    vec4 x11 = tg_perlin_dlerp(s.x, dx, tg_perlin_corner(ab + 1, vec3(f.x, g.y, g.z)), tg_perlin_corner(bb + 1, g));
    vec4 y0 = tg_perlin_dlerp(s.y, dy, x00, x10), y1 = tg_perlin_dlerp(s.y, dy, x01, x11);
    return tg_perlin_dlerp(s.z, dz, y0, y1).xyz;
}
//! helper value_noise_gradient needs value_noise
// w0 a + w1 b of (gradient, value) pairs whose weights' slopes along one axis are -k and +k
vec4 tg_value_dblend(float w0, float w1, vec3 k, vec4 a, vec4 b) { return w0 * a + w1 * b + vec4(k * (b.w - a.w), 0.0); }
vec4 tg_value_corner(uvec3 c) { return vec4(0.0, 0.0, 0.0, tg_value_r(c)); }
// the analytic gradient of tg_value_noise: w'(t) = 6t(t - 1), so w(f) and w(1 - f) have slopes
// -k and +k with k = 6f(1 - f)
vec3 tg_value_noise_gradient(vec3 p) {
    vec3 i = floor(p);
    vec3 f = p - i;
    vec3 w0 = tg_value_w(f), w1 = tg_value_w(1.0 - f);
    vec3 k = 6.0 * f * (1.0 - f);
    uvec3 c = tg_lattice(i), d = c + 1u;
    vec3 kx = vec3(k.x, 0.0, 0.0), ky = vec3(0.0, k.y, 0.0), kz = vec3(0.0, 0.0, k.z);
    vec4 x00 = tg_value_dblend(w0.x, w1.x, kx, tg_value_corner(c), tg_value_corner(uvec3(d.x, c.y, c.z)));
    vec4 x10 = tg_value_dblend(w0.x, w1.x, kx, tg_value_corner(uvec3(c.x, d.y, c.z)),
        tg_value_corner(uvec3(d.x, d.y, c.z)));
    vec4 x01 = tg_value_dblend(w0.x, w1.x, kx, tg_value_corner(uvec3(c.x, c.y, d.z)),
        tg_value_corner(uvec3(d.x, c.y, d.z)));
    vec4 x11 = tg_value_dblend(w0.x, w1.x, kx, tg_value_corner(uvec3(c.x, d.y, d.z)), tg_value_corner(d));
    vec4 y0 = tg_value_dblend(w0.y, w1.y, ky, x00, x10), y1 = tg_value_dblend(w0.y, w1.y, ky, x01, x11);
    return tg_value_dblend(w0.z, w1.z, kz, y0, y1).xyz;
}
//! helper gradient_noise_gradient needs gradient_noise
// the corner's gradient direction (two signed unit axes, as tg_perlin_gdir) and its term
vec4 tg_gradient_noise_corner(uvec3 c, vec3 d) {
    uint h = tg_pcg3d(c).x >> 28u;
    vec3 u = h < 8u ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 1.0, 0.0);
    vec3 v = h < 4u ? vec3(0.0, 1.0, 0.0) : (h == 12u || h == 14u ? vec3(1.0, 0.0, 0.0) : vec3(0.0, 0.0, 1.0));
    return vec4(((h & 1u) == 0u ? u : -u) + ((h & 2u) == 0u ? v : -v), tg_gradient_noise_g(c, d));
}
vec4 tg_gradient_noise_dlerp(float s, vec3 ds, vec4 a, vec4 b) { return a + s * (b - a) + vec4(ds * (b.w - a.w), 0.0); }
// the analytic gradient of tg_gradient_noise, as tg_perlin_gradient's; on a lattice plane of z
// (fade and slope 0 there) the lower face's alone
vec3 tg_gradient_noise_gradient(vec3 p) {
    vec3 i = floor(p);
    vec3 f = p - i;
    vec3 s = f * f * f * (f * (f * 6.0 - 15.0) + 10.0);
    vec3 g = f - 1.0;
    vec3 ds = 30.0 * f * f * g * g;
    uvec3 c = tg_lattice(i), d = c + 1u;
    vec3 dx = vec3(ds.x, 0.0, 0.0), dy = vec3(0.0, ds.y, 0.0), dz = vec3(0.0, 0.0, ds.z);
    vec4 x00 = tg_gradient_noise_dlerp(s.x, dx, tg_gradient_noise_corner(c, f),
        tg_gradient_noise_corner(uvec3(d.x, c.y, c.z), vec3(g.x, f.y, f.z)));
    vec4 x10 = tg_gradient_noise_dlerp(s.x, dx, tg_gradient_noise_corner(uvec3(c.x, d.y, c.z), vec3(f.x, g.y, f.z)),
        tg_gradient_noise_corner(uvec3(d.x, d.y, c.z), vec3(g.x, g.y, f.z)));
    vec4 y0 = tg_gradient_noise_dlerp(s.y, dy, x00, x10);
    if (s.z == 0.0 && ds.z == 0.0) return y0.xyz;
    vec4 x01 = tg_gradient_noise_dlerp(s.x, dx, tg_gradient_noise_corner(uvec3(c.x, c.y, d.z), vec3(f.x, f.y, g.z)),
        tg_gradient_noise_corner(uvec3(d.x, c.y, d.z), vec3(g.x, f.y, g.z)));
    vec4 x11 = tg_gradient_noise_dlerp(s.x, dx, tg_gradient_noise_corner(uvec3(c.x, d.y, d.z), vec3(f.x, g.y, g.z)),
        tg_gradient_noise_corner(d, g));
    vec4 y1 = tg_gradient_noise_dlerp(s.y, dy, x01, x11);
    return tg_gradient_noise_dlerp(s.z, dz, y0, y1).xyz;
}
