// A toy sparkle method for tests/test_adding_a_method.py (docs/adding-a-method.md): the
// surface is cut into square cells, TOY_CELLS per metre of the surface coordinates, and a
// hash lights half of them; a lit cell reflects E max(N.L, 0) of every point, distant, rect
// and disk light. Its float64 twin is `toy_radiance` in the test file.
// Needs (glints.glsl includes them): pcg.glsl, footprint.glsl.

uniform float u_toyCells;          // cells per metre

struct MethodPixel {
    float on;                      // 1 in a lit cell, else 0
};

MethodPixel methodSetup(vec2 st, vec2 dsx, vec2 dsy) {
    MethodPixel mp;
    ivec2 cell = ivec2(floor(st * u_toyCells));
    mp.on = float(pcg3d(uvec3(uvec2(cell), 7u)).x & 1u);
    return mp;
}

// The glint radiance of one light per unit irradiance (times E and u_glColor outside).
vec3 methodLight(MethodPixel mp, vec3 N, vec3 T, vec3 B, vec3 V, vec3 L) {
    return vec3(mp.on * max(dot(N, L), 0.0));
}
