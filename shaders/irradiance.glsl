// The irradiance E of a local UsdLux light at squared distance d2 (docs/model.md), one copy
// for the renderer's light loops (lights.glsl) and the MaterialX light shaders
// (mtlx/*_light.glsl, which MaterialX's generator includes): plain GLSL, no includes.
//   sphere / point: E = power / max(d^2, floor),              power = Le pi r^2, floor = r^2
//   rect / disk:    E = power max(0, cos theta_e) / max(d^2, floor), power = Le A, floor = A / pi
// The floor is at least 1e-12 (a zero-size light at d = 0 gives a finite E): core/lights.py's
// SHADER_D2_FLOOR. The float64 reference floors d^2 at 1e-300 instead (a float32 d^2 below
// 1e-12 m^2 is rounding; that comment says where the two differ, and why on purpose).

vec3 sphereIrradiance(vec3 power, float d2, float floorD2) {
    return power / max(d2, max(floorD2, 1e-12));
}

vec3 areaIrradiance(vec3 power, float cosEmit, float d2, float floorD2) {
    return power * cosEmit / max(d2, max(floorD2, 1e-12));
}
