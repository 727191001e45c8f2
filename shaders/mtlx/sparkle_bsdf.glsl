// Entry file of the genglsl implementation of ND_usdsparkle_sparkle_bsdf, the sparkle as a
// MaterialX BSDF node. `python -m usdsparkle.mtlx.nodelib_build` runs it through the project's
// preprocessor into usdsparkle/mtlx/nodelib/genglsl/usdsparkle_sparkle_bsdf.glsl (committed;
// a test checks it is current), so hosts that only know MaterialX (Storm, MaterialXView) get
// the project's own multigrid code, self-contained.
//
// The build's defines make the parameters plain globals (SPARKLE_PARAMETER empty) that
// usdsparkleSetParams fills from the node inputs, and the switches runtime values as in the
// uber variant. The node draws the multigrid method in object space with the paper's quality
// (no footprint filtering: its table is computed on the CPU).
// The runtime switches (GRID_COUNT, SEED_COUNT, ... name these), before the code that reads them.
int sp_gridCount;
int sp_seedCount;
int sp_anisotropic;
int sp_jitterOn;
int sp_colorVariationOn;
int sp_fadeOn;

#include "common.glsl"
#include "pcg.glsl"
#include "perlin.glsl"
#include "sparkle.glsl"

// What render/renderer.py's _set_sparkle_uniforms computes on the CPU, here per call.
void usdsparkleSetParams(float scale, float viewInfluence, float jitter, float noiseDensity,
                         float roughnessX, float roughnessY, float specular, float peak,
                         float falloff, float size, int seedCount, int gridCount, int seed,
                         float colorVariation, float fadeDistance) {
    float ax = max(roughnessX, 1e-6);
    float ay = max(roughnessY, 1e-6);
    u_spScale = scale;
    u_spViewInfluence = viewInfluence;
    u_spJitter = jitter;
    u_spNoiseRatio = noiseDensity / scale;
    u_spTau = size * scale * scale / 75000.0;
    u_spPeak = peak;
    u_spFalloff = falloff;
    u_spColorVariation = colorVariation;
    u_spFadeDistance = max(fadeDistance, 1e-30);
    u_spSeed = uint(max(seed, 0));
    u_spLogKs = specular > 0.0 ? log(specular) : -1.0e4;
    u_spInvAx = 1.0 / ax;
    u_spInvAy = 1.0 / ay;
    u_spLog4PiAxAy = log(4.0 * PI) + log(ax) + log(ay);
    sp_seedCount = clamp(seedCount, 1, SPARKLE_MAX_SEEDS);
    sp_gridCount = clamp(gridCount, 1, 3);
    sp_anisotropic = roughnessX != roughnessY ? 1 : 0;
    sp_jitterOn = (jitter != 0.0 && noiseDensity != 0.0) ? 1 : 0;
    sp_colorVariationOn = colorVariation > 0.0 ? 1 : 0;
    sp_fadeOn = fadeDistance > 0.0 ? 1 : 0;
    for (int s = 0; s < sp_seedCount; ++s)  // r_s = pcg3d(seed, s, 0) / 2^32 - 0.5
        u_spRs[s] = vec3(pcg3d(uvec3(u_spSeed, uint(s), 0u))) / 4294967296.0 - 0.5;
}

// The sparkle as a BSDF: for each light, the project's sparkle radiance per unit irradiance
// (colour x intensity x I_total x Ward, eq 11; the light loop multiplies by E). Additive: its
// throughput is 1, so under `layer` or beside another surface nothing below is dimmed.
// position, normal, viewObject: object space (Pobject, Nobject, the object-space view
// direction); tangent: world space (the Ward lobe's frame with closureData.N).
void usdsparkle_sparkle_bsdf(ClosureData closureData, float scale, float viewInfluence,
                             float jitter, float noiseDensity, float roughnessX,
                             float roughnessY, float specular, float peak, float falloff,
                             float size, vec3 color, float intensity, int seedCount,
                             int gridCount, int seed, float colorVariation,
                             float fadeDistance, vec3 position, vec3 normal, vec3 tangent,
                             vec3 viewObject, inout BSDF bsdf) {
    bsdf.throughput = vec3(1.0);
    bsdf.response = vec3(0.0);
    if (closureData.closureType != CLOSURE_TYPE_REFLECTION)
        return;
    usdsparkleSetParams(scale, viewInfluence, jitter, noiseDensity, roughnessX, roughnessY,
                        specular, peak, falloff, size, seedCount, gridCount, seed,
                        colorVariation, fadeDistance);
    vec3 N = closureData.N;
    vec3 T;
    vec3 B;
    buildFrame(N, tangent, T, B);
    float ward = sparkleWard(N, T, B, closureData.V, closureData.L);
    if (ward <= 0.0)
        return;
    vec3 rel = closureData.P - u_viewPosition;
    vec3 Ns = safeNormalize(normal, vec3(0.0, 0.0, 1.0));
    vec3 viewDir = safeNormalize(viewObject, -Ns);
    vec3 I = sparkleIntensity(position, viewDir, Ns, rel, length(rel));
    bsdf.response = max(color, vec3(0.0)) * intensity * I * ward;
}
