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
