// UsdPreviewSurface base shading: Lambert diffuse + GGX / height-correlated Smith specular,
// metallic and specular workflows, clearcoat (white GGX lobe, F0 = 0.04).
// Switch: WITH_CLEARCOAT (some surface the program shades may have a coat: render/variants.py);
// 0 leaves the lobe out, which adds exactly nothing where the coat is 0.
#include "common.glsl"
struct Surface {
    vec3 diffuseAlbedo;   // already reduced by metallic in the metallic workflow
    vec3 F0;
    vec3 F90;
    float alpha;          // GGX alpha = roughness^2, roughness clamped to >= MIN_ROUGHNESS
    float clearcoat;
    float clearcoatAlpha;
    vec3 emissive;
    float opacity;
    float occlusion;
};

const float MIN_ROUGHNESS = 0.01;  // GGX D stays below ~3e7 (finite, no overflow)

vec3 fresnelSchlick(vec3 F0, vec3 F90, float cosTheta) {
    float m = clamp(1.0 - cosTheta, 0.0, 1.0);
    float m2 = m * m;
    return F0 + (F90 - F0) * (m2 * m2 * m);
}

float ggxD(float NH, float alpha) {
    float a2 = alpha * alpha;
    float d = NH * NH * (a2 - 1.0) + 1.0;
    return a2 / (PI * d * d);
}

// Smith height-correlated visibility G2 / (4 NL NV); the denominator is kept away from 0.
float smithVisibility(float NL, float NV, float alpha) {
    float a2 = alpha * alpha;
    float gv = NL * sqrt(NV * NV * (1.0 - a2) + a2);
    float gl = NV * sqrt(NL * NL * (1.0 - a2) + a2);
    return 0.5 / max(gv + gl, 1e-8);
}

// Outgoing radiance from one light of irradiance E (on a plane facing the light) along L,
// added to two sums: the diffuse body, which UsdPreviewSurface's opacity covers, and the
// specular and clearcoat reflection, which it does not (clear glass, opacity 0, still
// reflects: the UsdPreviewSurface spec's opacity).
void shadeLight(Surface s, vec3 N, vec3 V, vec3 L, vec3 E, inout vec3 diffuseSum,
                inout vec3 specularSum) {
    float NL = dot(N, L);
    if (NL <= 0.0) return;
    float NV = max(dot(N, V), 1e-4);
    vec3 H = safeNormalize(L + V, N);
    float NH = clamp(dot(N, H), 0.0, 1.0);
    float VH = clamp(dot(V, H), 0.0, 1.0);
    vec3 F = fresnelSchlick(s.F0, s.F90, VH);
    vec3 spec = F * (ggxD(NH, s.alpha) * smithVisibility(NL, NV, s.alpha));
    vec3 diffuse = (1.0 - F) * s.diffuseAlbedo / PI;
#if WITH_CLEARCOAT
    if (s.clearcoat > 0.0) {
        float Fc = fresnelSchlick(vec3(0.04), vec3(1.0), VH).x * s.clearcoat;
        float coat = Fc * ggxD(NH, s.clearcoatAlpha) * smithVisibility(NL, NV, s.clearcoatAlpha);
        diffuse *= 1.0 - Fc;
        spec = spec * (1.0 - Fc) + vec3(coat);
    }
#endif
    diffuseSum += diffuse * E * NL;
    specularSum += spec * E * NL;
}

// Analytic fit of the split-sum environment BRDF (Karis 2014, "mobile" approximation).
vec2 environmentBRDF(float roughness, float NV) {
    const vec4 c0 = vec4(-1.0, -0.0275, -0.572, 0.022);
    const vec4 c1 = vec4(1.0, 0.0425, 1.04, -0.04);
    vec4 r = roughness * c0 + c1;
    float a004 = min(r.x * r.x, exp2(-9.28 * NV)) * r.x + r.y;
    return vec2(-1.04, 1.04) * a004 + r.zw;
}

// Radiance from a uniform dome of radiance Le (ambient term, scaled by occlusion), split
// like shadeLight.
void shadeDome(Surface s, vec3 N, vec3 V, vec3 Le, inout vec3 diffuseSum,
               inout vec3 specularSum) {
    float NV = clamp(dot(N, V), 1e-4, 1.0);
    vec2 ab = environmentBRDF(sqrt(s.alpha), NV);
    vec3 diffuse = s.diffuseAlbedo;
    vec3 spec = s.F0 * ab.x + s.F90 * ab.y;
#if WITH_CLEARCOAT
    if (s.clearcoat > 0.0) {
        vec2 cab = environmentBRDF(sqrt(s.clearcoatAlpha), NV);
        float coat = s.clearcoat * (0.04 * cab.x + cab.y);
        diffuse *= 1.0 - coat;
        spec = spec * (1.0 - coat) + vec3(coat);
    }
#endif
    diffuseSum += diffuse * Le * s.occlusion;
    specularSum += spec * Le * s.occlusion;
}
