// UsdLux lights as docs/model.md defines their irradiance E at P (on a plane facing the light).
// Lights are sorted by kind: [sphere+point | distant | rect | disk | dome], N_<KIND> each.
// Three vec4 per light (packed by usdsparkle/render/lights.py):
//   [0] xyz: camera-relative position (metres), w: lower bound of d^2 (r^2, or A/pi);
//       a dome's w is 1 when it is the textured dome (environment.glsl), else 0
//   [1] rgb: Le * pi r^2 (sphere, point), Le * A (rect, disk), Le * solid-angle factor
//            (distant), Le (dome)
//   [2] xyz: the light's emitting axis (its -Z), world space, unit; w: reach^2 (metres^2),
//       beyond which the light's irradiance is below the renderer's light cutoff (float max:
//       no limit; usdsparkle/render/lights.py light_reaches)
#include "common.glsl"
#include "irradiance.glsl"
uniform vec4 u_lights[LIGHT_SLOTS * 3];

#define SPHERE_BEGIN 0
#define DISTANT_BEGIN (SPHERE_BEGIN + N_SPHERE)
#define RECT_BEGIN (DISTANT_BEGIN + N_DISTANT)
#define DISK_BEGIN (RECT_BEGIN + N_RECT)
#define DOME_BEGIN (DISK_BEGIN + N_DISK)

// Per-pixel light culling: a local light (sphere, point, rect, disk) farther from P than its
// reach adds less than the cutoff's share of the brightest light's irradiance: skipped.
// (row0, row2: a light's first and third rows, wherever they are stored: light_tiles.glsl)
bool outOfReach(vec4 row0, vec4 row2, vec3 P) {
    vec3 d = row0.xyz - P;
    return dot(d, d) > row2.w;
}

bool lightOutOfReach(int i, vec3 P) { return outOfReach(u_lights[3 * i], u_lights[3 * i + 2], P); }

// SphereLight (and treatAsPoint / point): E = Le pi r^2 / max(d^2, r^2), from its first two rows.
void sphereLightRows(vec4 row0, vec4 row1, vec3 P, out vec3 L, out vec3 E) {
    vec3 d = row0.xyz - P;
    float d2 = dot(d, d);
    L = safeNormalize(d, vec3(0.0, 0.0, 1.0));
    E = sphereIrradiance(row1.rgb, d2, row0.w);
}

void sphereLight(int i, vec3 P, out vec3 L, out vec3 E) {
    sphereLightRows(u_lights[3 * i], u_lights[3 * i + 1], P, L, E);
}

// RectLight and DiskLight as a point at the centre with the emitter's cosine:
// E = Le A max(0, cos theta_e) / max(d^2, A / pi).
void areaLight(int i, vec3 P, out vec3 L, out vec3 E) {
    vec3 d = u_lights[3 * i].xyz - P;
    float d2 = dot(d, d);
    L = safeNormalize(d, -u_lights[3 * i + 2].xyz);
    float cosEmit = max(dot(u_lights[3 * i + 2].xyz, -L), 0.0);
    E = areaIrradiance(u_lights[3 * i + 1].rgb, cosEmit, d2, u_lights[3 * i].w);
}

// DistantLight: L is the opposite of the emitting axis, E = Le 2 pi (1 - cos(theta / 2)).
void distantLight(int i, out vec3 L, out vec3 E) {
    L = -u_lights[3 * i + 2].xyz;
    E = u_lights[3 * i + 1].rgb;
}

vec3 domeRadiance(int i) { return u_lights[3 * i + 1].rgb; }
bool domeTextured(int i) { return u_lights[3 * i].w > 0.5; }
