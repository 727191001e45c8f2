// Point-evaluation harness (tests/point_eval.py): the sparkle radiance of one
// delta light of unit irradiance from L, at one chosen point, through the same shader files
// and the same composition as surface.frag.glsl (Ward x I_total for the multi-grid family,
// the glint term for the peers, both for the hybrid), without the early-out of the surface
// shader. Object space = world space.
#include "common.glsl"
#if WITH_SPARKLE
#include "sparkle.glsl"
#endif
#if WITH_GLINTS
#include "glints.glsl"
#endif

uniform vec3 u_peP;      // the point, world = object space
uniform vec3 u_peRel;    // P - C, world
uniform vec3 u_peN;      // shading normal (unit)
uniform vec3 u_peV;      // towards the camera (unit)
uniform vec3 u_peL;      // towards the light (unit)
uniform vec3 u_peT;      // the tangent as the vertex stage would pass it (any length)
uniform int u_peOrtho;
#if WITH_SPARKLE
uniform vec3 u_spColor;
#endif

layout(location = 0) out vec4 o_radiance;  // rgb: sparkle radiance for E = 1
layout(location = 1) out vec4 o_terms;     // x: Ward s, yzw: I_total (multi-grid family)

void main() {
    vec3 N = u_peN;
    vec3 V = u_peV;
    vec3 L = u_peL;
    vec3 T;
    vec3 B;
    buildFrame(N, u_peT, T, B);
    float dist = length(u_peRel);
    vec3 radiance = vec3(0.0);
    o_terms = vec4(0.0);
#if WITH_GLINTS
    GlintPixel glints = glintSetup(u_peP, N, u_peRel, u_peRel, dist, u_peOrtho != 0);
    radiance += u_glColor * glintLight(glints, N, T, B, V, L, vec3(1.0), GLINT_LIGHT_POINT);
#endif
#if WITH_SPARKLE
    if (SPARKLE != 0) {
        vec3 viewDir = safeNormalize(u_peRel, -N);
        float factor = sparkleWard(N, T, B, V, L);
        o_terms.x = factor;
        // the hybrid's far parent, where its record gives point lights to the glints
#if HYBRID && GLINT_POINT_LIGHTS
        hybridSetView(glints, STRETCH == 0 ? 1.0 : abs(dot(viewDir, N)));
        factor = hybridFarLight(glints, N, T, B, V, L);
#endif
        vec3 I = sparkleIntensity(u_peP, viewDir, N, u_peRel, dist);
        radiance += u_spColor * I * (UNLIT != 0 ? 1.0 : factor);
        o_terms.yzw = I;
    }
#endif
    o_radiance = vec4(radiance, 1.0);
}
