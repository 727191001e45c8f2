// SphereLight / point light in MaterialX's light loop, with the irradiance of lights.glsl:
// E = Le pi r^2 / max(d^2, r^2). LightData fields (ND_point_light's inputs, filled by
// usdsparkle/render/mtlx_draw.py): position = camera-relative position (metres),
// color = Le pi r^2, intensity = 1, decay_rate = r^2 (the lower bound of d^2).
#include "irradiance.glsl"

void usdsparkle_sphere_light(LightData light, vec3 position, out lightshader result)
{
    vec3 d = light.position - position;
    float d2 = dot(d, d);
    result.direction = d / sqrt(max(d2, 1e-30));
    result.intensity = sphereIrradiance(light.color * light.intensity, d2, light.decay_rate);
}
