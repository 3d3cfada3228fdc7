//! helper checker
// (floor x + floor y + floor z) mod 2, summed as parities so that it is exact at any magnitude.
float tg_checker(vec3 p) {
    vec3 c = floor(p);
    c -= 2.0 * floor(c * 0.5);
    float s = c.x + c.y + c.z;
    return s - 2.0 * floor(s * 0.5);
}
//! helper gradient
// fract(dot(p, axis)), the dot product written out so that it rounds as the interpreter's does
float tg_gradient(vec3 p, vec3 a) {
    float d = p.x * a.x + p.y * a.y + p.z * a.z;
    return d - floor(d);
}
