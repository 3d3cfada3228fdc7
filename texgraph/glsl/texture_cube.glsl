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
//! helper texture_texel_cube needs texture_cube_fold
// Seamless tap (i, j) of face f at level lvl of size.x = n texels (the cube case's texel read of
// texture_level): inside the face its texel; outside in one axis the adjacent face's texel at the
// same depth; at a corner (no texel) the mean of the three texels meeting there.
vec4 tg_texture_texel_cube(sampler2DArray t, int lvl, int i, int j, ivec2 size, int f) {
    int n = size.x;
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
//! case cube needs cube_face texture_cube_frame texture_cube_deriv
// A cube map uploaded as a 2D array of six layers (GL's face order), sampled in direction coord with
// screen derivatives dx, dy, exactly as texgraph/textures/cube.py defines it: the footprint by the
// quotient rule on the major axis of the direction's face, the anisotropic taps move the direction
// (each through its own face), and a level's taps are seamless (texture_texel_cube).  Cube maps
// have no wrap (face coordinates clamp, code 2) and no border.
//! $sampler sampler2DArray
//! $coord vec3
//! $deriv vec3
//! $modes int filt, int mip, int amax
//! $footprint
    float size = float(textureSize(t, 0).x);
    coord = clamp(mix(coord, vec3(0.0), isnan(coord)), -8.50705917e37, 8.50705917e37);
    vec3 c = tg_cube_face(coord);
    mat3 fr = tg_texture_cube_frame(int(c.z));
    float m = dot(coord, fr[2]);
    vec2 ex = tg_texture_cube_deriv(c.xy, m, dx * fr) * size;
    vec2 ey = tg_texture_cube_deriv(c.xy, m, dy * fr) * size;
    float px = ex.x * ex.x + ex.y * ex.y;
    float py = ey.x * ey.x + ey.y * ey.y;
//! $origin coord
//! $tap
    vec3 ck = tg_cube_face(p);
    int face = int(ck.z);
//! $point ck.xy
//! $args int face
//! $pass face
//! $wrap ivec2(2)
//! $nearest
    if (filt == 0) return texelFetch(t, ivec3(clamp(ax.first, 0, n.x - 1), clamp(ay.first, 0, n.y - 1), face), lvl);
//! helper texture_hw_cube needs texture_deriv:vec3
// The hardware path: a samplerCube with the GL sampler state (seamless cube maps on) and the
// compiler's derivatives; the direction is made finite as on the explicit path.
vec4 tg_texture_hw_cube(samplerCube t, vec3 r, vec3 dx, vec3 dy) {
    r = clamp(mix(r, vec3(0.0), isnan(r)), -8.50705917e37, 8.50705917e37);
    return textureGrad(t, r, tg_texture_deriv(dx), tg_texture_deriv(dy));
}
