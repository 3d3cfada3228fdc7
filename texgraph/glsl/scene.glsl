//! helper decode_normal
// normalize(2 rgb - 1), and +z where that is the zero vector (a texel of exactly 0.5 grey).
vec3 tg_decode_normal(vec3 rgb) {
    vec3 n = rgb * 2.0 - 1.0;
    float l = sqrt(dot(n, n));
    return l > 0.0 ? n / l : vec3(0.0, 0.0, 1.0);
}
