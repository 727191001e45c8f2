// RectLight / DiskLight in MaterialX's light loop, as lights.glsl's areaLight: a point at the
// centre with the emitter's cosine, E = Le A max(0, cos theta_e) / max(d^2, A / pi).
// LightData fields (ND_spot_light's inputs): position = camera-relative centre, direction =
// the emitting axis, color = Le A, intensity = 1, decay_rate = A / pi; the cone angles are unused.
#include "irradiance.glsl"

void usdsparkle_area_light(LightData light, vec3 position, out lightshader result)
{
    vec3 d = light.position - position;
    float d2 = dot(d, d);
    vec3 L = d / sqrt(max(d2, 1e-30));
    float cosEmit = max(dot(light.direction, -L), 0.0);
    result.direction = L;
    result.intensity = areaIrradiance(light.color * light.intensity, cosEmit, d2,
                                      light.decay_rate);
}
