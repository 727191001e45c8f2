// DistantLight in MaterialX's light loop (lights.glsl's distantLight): LightData fields
// (ND_directional_light's inputs): direction = the emitting axis, color = Le x solid-angle
// factor (the irradiance on a plane facing the light), intensity = 1.
void usdsparkle_distant_light(LightData light, vec3 position, out lightshader result)
{
    result.direction = -light.direction;
    result.intensity = light.color * light.intensity;
}
