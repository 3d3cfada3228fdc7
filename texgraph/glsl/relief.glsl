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

//! helper parallax_shadow_march needs texture_sample_2d div:float
// parallax_shadow_march (ops/relief.py): the occlusion of the point at uv, height h0, along the
// light's ray over uv + run*t at height h0 + (1 - h0)*t, tested at t_j = j/n, j = 1 .. n-1: the
// running maximum of (h_j > z_j ? 1 : 0) (hard) or clamp((h_j - z_j)*(1 - t_j)/penumbra, 0, 1)
// (soft), ended once it is 1. The expansion's operations in its order; the bound is 128.
float tg_parallax_shadow_march(sampler2D t, int levels, vec2 uv, vec2 ddx, vec2 ddy, ivec2 wrap, int filt,
                               int mip, vec4 border, vec2 run, float h0, float steps, float penumbra,
                               int max_steps, bool hard) {
    float n = min(max(steps, 1.0), float(max_steps));
    float step = tg_div(1.0, n);
    float rise = 1.0 - h0;
    float acc = 0.0;
    for (int j = 1; j < 128; j++) {
        float k = float(j);
        if (k >= n) break;
        float tj = k * step;
        float h = min(max(tg_texture_sample_2d(t, levels, uv + run * tj, ddx, ddy, wrap, filt, mip, 1, border).x,
                          0.0), 1.0);
        float z = h0 + rise * tj;
        float s = hard ? (h > z ? 1.0 : 0.0) : min(max(tg_div((h - z) * (1.0 - tj), penumbra), 0.0), 1.0);
        acc = max(acc, s);
        if (acc >= 1.0 || k + 1.0 >= n) break;
    }
    return acc;
}
