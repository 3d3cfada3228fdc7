//! helper dominant_axis
// The axis of v's largest |component|; ties go to z over y over x (llvmpipe's and D3D10's cube rule).
int tg_dominant_axis(vec3 v) {
    vec3 a = abs(v);
    return a.z >= max(a.x, a.y) ? 2 : (a.y >= a.x ? 1 : 0);
}
//! helper cube_face needs dominant_axis
// (s, t, face) of GL 4.6 table 8.19; faces +X -X +Y -Y +Z -Z are 0..5.
vec3 tg_cube_face(vec3 r) {
    int k = tg_dominant_axis(r);
    float ma = k == 2 ? r.z : (k == 1 ? r.y : r.x);
    bool neg = ma < 0.0;
    float face = float(2 * k) + (neg ? 1.0 : 0.0);
    float sc = k == 2 ? (neg ? -r.x : r.x) : (k == 1 ? r.x : (neg ? r.z : -r.z));
    float tc = k == 1 ? (neg ? -r.z : r.z) : -r.y;
    float m = abs(ma);
    if (m == 0.0) return vec3(0.5, 0.5, face);
    return vec3(0.5 * (sc / m + 1.0), 0.5 * (tc / m + 1.0), face);
}
//! helper reflection needs normalize:vec3
vec3 tg_reflection(vec3 v, vec3 n) {
    vec3 m = tg_normalize(n);
    return 2.0 * dot(m, v) * m - v;
}
//! helper triplanar_weights needs dominant_axis
vec3 tg_triplanar_weights(vec3 n, float blend) {
    vec3 a = abs(n);
    float b = min(blend, 1.0);
    if (!(b > 0.0)) {
        int k = tg_dominant_axis(n);
        return vec3(k == 0 ? 1.0 : 0.0, k == 1 ? 1.0 : 0.0, k == 2 ? 1.0 : 0.0);
    }
    float m = max(max(a.x, a.y), a.z);
    // The dominant axis's deficit is exactly 0, so its weight is 1 and the sum at least 1.
    vec3 d = m == 0.0 ? vec3(0.0) : (m - a) / m;
    vec3 t = clamp(1.0 - d / b, 0.0, 1.0);
    vec3 w = t * t * (3.0 - 2.0 * t);
    return w / (w.x + w.y + w.z);
}
//! helper box_plane
// p on the box face of axis k facing n's sign there: unmirrored seen from outside.
vec2 tg_box_plane(vec3 p, vec3 n, int k) {
    if (k == 0) return n.x < 0.0 ? vec2(p.z, p.y) : vec2(-p.z, p.y);
    if (k == 1) return n.y < 0.0 ? vec2(p.x, p.z) : vec2(p.x, -p.z);
    return n.z < 0.0 ? vec2(-p.x, p.y) : p.xy;
}
