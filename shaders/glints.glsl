// Glint (peer) methods of docs/methods.md: the per-pixel setup before the light loops and the
// per-light term. Block switches: GLINT_DELIOT (deliot2023, hybrid), HYBRID (hybrid),
// GLINT_ZIRR (zirr2016), GLINT_CHERMAIN (chermain2020), GLINT_METHOD (a registered method's
// own file METHOD_FILE, docs/adding-a-method.md: MethodPixel, methodSetup, methodLight).
// Light kinds: GLINT_LIGHT_POINT (sphere/point and distant lights: delta directions),
// GLINT_LIGHT_AREA (rect, disk: from their centre); domes are not passed. Which kinds a method
// takes is its record's `light_kinds` (usdsparkle/core/methods.py), which the variant turns
// into the switches GLINT_POINT_LIGHTS and GLINT_AREA_LIGHTS (render/variants.py). Deliot takes
// point lights only (the paper's restriction; under the hybrid the multi-grid term takes the
// others: surface.frag.glsl, MULTIGRID_POINT_TERM).
#include "pcg.glsl"
#include "hashrand.glsl"
#include "footprint.glsl"
#if GLINT_DELIOT
#include "deliot2023.glsl"
#endif
#if GLINT_ZIRR || GLINT_CHERMAIN
#include "patches.glsl"
#endif
#if GLINT_ZIRR
#include "zirr2016.glsl"
#endif
#if GLINT_CHERMAIN
#include "chermain2020.glsl"
#endif
#if GLINT_METHOD
#include METHOD_FILE
#endif

#define GLINT_LIGHT_POINT 0
#define GLINT_LIGHT_AREA 1

uniform vec3 u_glColor;            // sparkle colour x intensity
#if HYBRID
uniform float u_hyTransition;      // transition distance D, metres
// E[I_total] / (peak seeds grids) at c = |Vdir.N| = i / 16: the flake sum's volume mean
// (usdsparkle.core.footprint.fourier_table, column 0), times peak seeds grids.
#define HYBRID_MEAN_NODES 17
uniform float u_hyMeanI[HYBRID_MEAN_NODES];
#endif

struct GlintPixel {
#if GLINT_DELIOT
    DeliotPixel deliot;
#endif
#if GLINT_ZIRR
    ZirrPixel zirr;
#endif
#if GLINT_CHERMAIN
    ChermainPixel chermain;
#endif
#if GLINT_METHOD
    MethodPixel method;
#endif
    float nearWeight;              // weight of the glint term (1 - the hybrid's far weight)
#if HYBRID
    float farScale;                // (1 - nearWeight) / E[I_total] (hybridSetView)
#endif
};

#if HYBRID
// Far weight of the hybrid: smoothstep over one octave of distance, [D / sqrt 2, D sqrt 2].
float hybridFarWeight(float dist) {
    return smoothstep(0.0, 1.0, log2(max(dist, 1e-30) / u_hyTransition) + 0.5);
}

// The hybrid's far parent, brightness-matched: under point and distant lights the multi-grid
// flakes normalised to mean 1 (I_total / E[I_total]) carry the Deliot parent's expected value
// (N.L) Vis D_GGX(h), so the mean is continuous across the transition band (docs/methods.md).
// `sparkleCos` = |Vdir.N| in sparkle space (eq 8's c; 1 with the stretch off).
void hybridSetView(inout GlintPixel gp, float sparkleCos) {
    float ci = clamp(sparkleCos, 0.0, 1.0) * float(HYBRID_MEAN_NODES - 1);
    int i0 = min(int(floor(ci)), HYBRID_MEAN_NODES - 2);
    float mean = mix(u_hyMeanI[i0], u_hyMeanI[i0 + 1], ci - float(i0));
    gp.farScale = mean > 1e-30 ? (1.0 - gp.nearWeight) / mean : 0.0;
}

// The far parent's factor of one point or distant light (times I_total and E outside).
float hybridFarLight(GlintPixel gp, vec3 N, vec3 T, vec3 B, vec3 V, vec3 L) {
    return gp.farScale * deliotMeanLight(N, T, B, V, L);
}
#endif

GlintPixel glintSetup(vec3 Pobj, vec3 Nobj, vec3 relObj, vec3 relWorld, float dist, bool ortho) {
    GlintPixel gp;
    gp.nearWeight = 1.0;
#if HYBRID
    gp.nearWeight = 1.0 - hybridFarWeight(dist);
    gp.farScale = 0.0;
#endif
#if GLINT_DELIOT
    gp.deliot.count = 0;
    if (gp.nearWeight > 0.0) {
        vec2 st, dsx, dsy;
        surfaceFootprint(Pobj, relObj, Nobj, relWorld, ortho, st, dsx, dsy);
        gp.deliot = deliotSetup(st, dsx, dsy);
    }
#endif
#if GLINT_ZIRR || GLINT_CHERMAIN || GLINT_METHOD
    vec2 st, dsx, dsy;
    surfaceFootprint(Pobj, relObj, Nobj, relWorld, ortho, st, dsx, dsy);
#if GLINT_ZIRR
    gp.zirr = zirrSetup(st, dsx, dsy);
#endif
#if GLINT_CHERMAIN
    gp.chermain = chermainSetup(st, dsx, dsy);
#endif
#if GLINT_METHOD
    gp.method = methodSetup(st, dsx, dsy);
#endif
#endif
    return gp;
}

// Glint radiance of one light (before u_glColor) of irradiance E along L.
vec3 glintLight(GlintPixel gp, vec3 N, vec3 T, vec3 B, vec3 V, vec3 L, vec3 E, int kind) {
    if ((kind == GLINT_LIGHT_POINT && GLINT_POINT_LIGHTS == 0)
        || (kind == GLINT_LIGHT_AREA && GLINT_AREA_LIGHTS == 0))
        return vec3(0.0);  // a kind this method does not take
#if GLINT_DELIOT
    if (gp.nearWeight > 0.0)
        return (gp.nearWeight * deliotLight(gp.deliot, N, T, B, V, L)) * E;
#endif
#if GLINT_ZIRR
    return zirrLight(gp.zirr, N, T, B, V, L) * E;
#endif
#if GLINT_CHERMAIN
    return chermainLight(gp.chermain, N, T, B, V, L) * E;
#endif
#if GLINT_METHOD
    return methodLight(gp.method, N, T, B, V, L) * E;
#endif
    return vec3(0.0);
}
