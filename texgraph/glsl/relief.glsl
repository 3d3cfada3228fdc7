//! helper parallax_march needs texture_sample_2d div:float
// parallax_march (ops/relief.py): the linear search along uv + shift*d, d the depth 0..1, tested at
// d_i = i/n (the last exactly 1) against the surface depth 1 - h; the first depth at or below the
// surface ends it: the offset there (steep), or at the secant between the last two depths (pom).
// The expansion's operations in its order; the bound is the constant MAX_PARALLAX_STEPS (128).
vec2 tg_parallax_march(sampler2D t, int levels, vec2 uv, vec2 ddx, vec2 ddy, ivec2 wrap, int filt, int mip,
                       vec4 border, vec2 shift, float steps, int max_steps, bool pom) {
    float n = min(max(steps, 1.0), float(max_steps));
    float step = tg_div(1.0, n);
    float f_prev = 0.0;
    float d_prev = 0.0;
    for (int i = 0; i <= 128; i++) {
        float k = float(i);
        bool last = k >= n;
        float d = last ? 1.0 : k * step;
        float h = min(max(tg_texture_sample_2d(t, levels, uv + shift * d, ddx, ddy, wrap, filt, mip, 1, border).x,
                          0.0), 1.0);
        float f = d - (1.0 - h);
        if (f >= 0.0 || last) {
            float at = d;
            if (pom && i > 0) at = d_prev + tg_div(-f_prev, f - f_prev) * (d - d_prev);
            return shift * at;
        }
        f_prev = f;
        d_prev = d;
    }
    return shift;
}
