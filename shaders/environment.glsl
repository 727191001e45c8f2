// Image-based lighting from a textured DomeLight (usdsparkle/scene/environment.py builds the
// maps): a prefiltered latlong radiance chain (level k: GGX alpha_k, MaterialX's mapping) and
// an irradiance map holding E(N) / pi. Both are in the dome's frame, OpenEXR latlong layout
// (row 0 = +Y; u = 0.5 - atan(x, z) / 2 pi), sampled periodic in u and clamped in v.
#include "common.glsl"
#include "brdf.glsl"
uniform sampler2D u_envRadiance;
uniform sampler2D u_envIrradiance;
uniform mat3 u_envFromWorld;   // world direction -> the dome's frame
uniform float u_envLevels;     // levels of the radiance chain
uniform float u_spEnvAlpha;    // the sparkle's Ward roughness sqrt(ax ay): its lookup level

vec2 envLatlongUV(vec3 worldDir) {
    vec3 d = normalize(u_envFromWorld * worldDir);
    return vec2(0.5 - atan(d.x, d.z) * (0.5 / PI), 0.5 - asin(clamp(d.y, -1.0, 1.0)) / PI);
}

// MaterialX's mx_latlong_alpha_to_lod: the chain's level for a GGX alpha.
float envLevel(float alpha) {
    float bias = alpha < 0.25 ? sqrt(alpha) : 0.5 * alpha + 0.375;
    return bias * (u_envLevels - 1.0);
}

vec3 envRadiance(vec3 worldDir, float alpha) {
    return textureLod(u_envRadiance, envLatlongUV(worldDir), envLevel(alpha)).rgb;
}

vec3 envIrradianceOverPi(vec3 N) {
    return textureLod(u_envIrradiance, envLatlongUV(N), 0.0).rgb;
}

// A textured dome of radiance scale Le (intensity x 2^exposure x color): the split-sum
// environment of shadeDome with the prefiltered radiance along the mirror direction (at the
// lobe's roughness) and the irradiance at N. A constant texture gives shadeDome's result.
void shadeEnvironment(Surface s, vec3 N, vec3 V, vec3 Le, inout vec3 diffuseSum,
                      inout vec3 specularSum) {
    float NV = clamp(dot(N, V), 1e-4, 1.0);
    vec3 R = reflect(-V, N);
    vec2 ab = environmentBRDF(sqrt(s.alpha), NV);
    vec3 diffuse = s.diffuseAlbedo * envIrradianceOverPi(N);
    vec3 spec = (s.F0 * ab.x + s.F90 * ab.y) * envRadiance(R, s.alpha);
#if WITH_CLEARCOAT
    if (s.clearcoat > 0.0) {
        vec2 cab = environmentBRDF(sqrt(s.clearcoatAlpha), NV);
        float coat = s.clearcoat * (0.04 * cab.x + cab.y);
        diffuse *= 1.0 - coat;
        spec = spec * (1.0 - coat) + coat * envRadiance(R, s.clearcoatAlpha);
    }
#endif
    diffuseSum += diffuse * Le * s.occlusion;
    specularSum += spec * Le * s.occlusion;
}
