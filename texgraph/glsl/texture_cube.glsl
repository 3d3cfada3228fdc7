//! helper texture_cube_frame
// Face f's frame as the columns S, T, N: face coordinates (sc, tc) at distance m are the direction
// m*N + sc*S + tc*T, the inverse of cube_face's table (GL 4.6 table 8.19); faces +X -X +Y -Y +Z -Z
// are 0..5.  Signed unit axes, so frame * v and v * frame are exact.
mat3 tg_texture_cube_frame(int f) {
    if (f == 0) return mat3(0.0, 0.0, -1.0, 0.0, -1.0, 0.0, 1.0, 0.0, 0.0);
    if (f == 1) return mat3(0.0, 0.0, 1.0, 0.0, -1.0, 0.0, -1.0, 0.0, 0.0);
    if (f == 2) return mat3(1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0);
    if (f == 3) return mat3(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, -1.0, 0.0);
    if (f == 4) return mat3(1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 1.0);
    return mat3(-1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0);
}
//! helper texture_cube_fold needs cube_face texture_cube_frame
// The texel (x, y, face) that tap (i, j) of face f reads when it is outside the face in one axis
// (i, j within [-n, 2n - 1]): the tap's centre on the face's plane, scaled by n, folded over the
// edge onto the adjacent face, and the texel under that direction.
ivec3 tg_texture_cube_fold(int f, int i, int j, int n) {
    int sc = 2 * i + 1 - n;
    int tc = 2 * j + 1 - n;
    vec3 p;
    if (abs(sc) > n) p = vec3(float(sc < 0 ? -n : n), float(tc), float(2 * n - abs(sc)));
    else p = vec3(float(sc), float(tc < 0 ? -n : n), float(2 * n - abs(tc)));
    vec3 c = tg_cube_face(tg_texture_cube_frame(f) * p);
    float fn = float(n);
    return ivec3(clamp(int(floor(c.x * fn)), 0, n - 1), clamp(int(floor(c.y * fn)), 0, n - 1), int(c.z));
}
//! helper texture_cube_texel needs texture_cube_fold
// Seamless tap (i, j) of face f at level lvl of n texels: inside the face its texel; outside in one
// axis the adjacent face's texel at the same depth; at a corner (no texel) the mean of the three
// texels meeting there.
vec4 tg_texture_cube_texel(sampler2DArray t, int lvl, int f, int i, int j, int n) {
    i = clamp(i, -n, 2 * n - 1);
    j = clamp(j, -n, 2 * n - 1);
    bool in_i = i >= 0 && i < n;
    bool in_j = j >= 0 && j < n;
    if (in_i && in_j) return texelFetch(t, ivec3(i, j, f), lvl);
    if (in_i || in_j) return texelFetch(t, tg_texture_cube_fold(f, i, j, n), lvl);
    int ci = clamp(i, 0, n - 1);
    int cj = clamp(j, 0, n - 1);
    vec4 a = texelFetch(t, ivec3(ci, cj, f), lvl);
    vec4 b = texelFetch(t, tg_texture_cube_fold(f, i < 0 ? -1 : n, cj, n), lvl);
    vec4 c = texelFetch(t, tg_texture_cube_fold(f, ci, j < 0 ? -1 : n, n), lvl);
    return (a + b + c) * 0.333333343;
}
//! helper texture_level_cube needs texture_axis texture_radial texture_cube_texel
// One mip level of a cube map (six layers of a 2D array) at face coordinates st of face f, with
// the 2D sampler's taps and weights and seamless texel reads.
vec4 tg_texture_level_cube(sampler2DArray t, int lvl, vec2 st, int f, int filt) {
    int n = max(textureSize(t, 0).x >> lvl, 1);
    tg_TexAxis ax = tg_texture_axis(st.x, n, 2, filt);
    tg_TexAxis ay = tg_texture_axis(st.y, n, 2, filt);
    if (filt == 0) return texelFetch(t, ivec3(clamp(ax.first, 0, n - 1), clamp(ay.first, 0, n - 1), f), lvl);
    vec4 acc = vec4(0.0);
    float wsum = 0.0;
    for (int j = 0; j < ay.taps; ++j) {
        for (int i = 0; i < ax.taps; ++i) {
            vec4 c = tg_texture_cube_texel(t, lvl, f, ax.first + i, ay.first + j, n);
            float w = filt == 4 ? tg_texture_radial(ax.d[i] * ax.d[i] + ay.d[j] * ay.d[j]) : ax.w[i] * ay.w[j];
            wsum += w;
            acc += w * c;
        }
    }
    return filt == 4 ? acc / wsum : acc;
}
//! helper texture_mip_cube needs texture_lod texture_level_cube
vec4 tg_texture_mip_cube(sampler2DArray t, int levels, vec2 st, int f, float r2, int filt, int mip) {
    int d0, d1;
    float fr;
    tg_texture_lod(r2, levels, mip, d0, d1, fr);
    vec4 a = tg_texture_level_cube(t, d0, st, f, filt);
    if (fr == 0.0) return a;
    return a * (1.0 - fr) + tg_texture_level_cube(t, d1, st, f, filt) * fr;
}
//! helper texture_cube_deriv
// A face-coordinate derivative (s', t') by the quotient rule on the major axis, from the frame
// components d = (sc', tc', m') of a direction derivative at face coordinates st, distance m:
// 0.5 (d.xy - q d.z) / m with q = 2 st - 1 (0 where m = 0), made finite (NaN -> 0, +-2^32).
vec2 tg_texture_cube_deriv(vec2 st, float m, vec3 d) {
    vec2 q = 2.0 * st - 1.0;
    vec2 num = 0.5 * (d.xy - q * d.z);
    vec2 r = m == 0.0 ? vec2(0.0) : num / m;
    return clamp(mix(r, vec2(0.0), isnan(r)), -4294967296.0, 4294967296.0);
}
//! helper texture_sample_cube needs texture_deriv:vec3 texture_taps texture_mip_cube texture_cube_deriv
// Explicit sampling of a cube map uploaded as a 2D array of six layers (GL's face order), in
// direction r with screen derivatives dx, dy: face, quotient-rule footprint, anisotropic taps
// along the major derivative of the direction, seamless filtering, exactly as
// texgraph/textures/cube.py defines them.
vec4 tg_texture_sample_cube(sampler2DArray t, int levels, vec3 r, vec3 dx, vec3 dy, int filt, int mip, int amax) {
    float size = float(textureSize(t, 0).x);
    r = clamp(mix(r, vec3(0.0), isnan(r)), -8.50705917e37, 8.50705917e37);
    dx = tg_texture_deriv(dx);
    dy = tg_texture_deriv(dy);
    vec3 c = tg_cube_face(r);
    mat3 fr = tg_texture_cube_frame(int(c.z));
    float m = dot(r, fr[2]);
    vec2 ex = tg_texture_cube_deriv(c.xy, m, dx * fr) * size;
    vec2 ey = tg_texture_cube_deriv(c.xy, m, dy * fr) * size;
    float px = ex.x * ex.x + ex.y * ex.y;
    float py = ey.x * ey.x + ey.y * ey.y;
    int n = tg_texture_taps(px, py, amax);
    vec3 major = px >= py ? dx : dy;
    float r2 = max(px, py) / float(n * n);
    vec4 acc = vec4(0.0);
    for (int k = 1; k <= n; ++k) {
        vec3 ck = tg_cube_face(r + (float(k) / float(n + 1) - 0.5) * major);
        acc += tg_texture_mip_cube(t, levels, ck.xy, int(ck.z), r2, filt, mip);
    }
    return acc / float(n);
}
//! helper texture_hw_cube needs texture_deriv:vec3
// The hardware path: a samplerCube with the GL sampler state (seamless cube maps on) and the
// compiler's derivatives; the direction is made finite as on the explicit path.
vec4 tg_texture_hw_cube(samplerCube t, vec3 r, vec3 dx, vec3 dy) {
    r = clamp(mix(r, vec3(0.0), isnan(r)), -8.50705917e37, 8.50705917e37);
    return textureGrad(t, r, tg_texture_deriv(dx), tg_texture_deriv(dy));
}
