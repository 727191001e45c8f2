// Camera-relative vertex stage. The per-instance matrix was composed in float64 on the CPU as
// (world_from_local translated by -camera_position) @ instance @ translate(centre) and only then
// cast to float32, so its translation is small near the camera whatever the world position.
#include "common.glsl"

in vec3 in_position;            // local (instance-space) position minus the item's centre
in vec3 in_normal;
#if WITH_TANGENTS
in vec3 in_tangent;
#endif
#if WITH_UV
in vec2 in_uv;
#endif
#if WITH_COLORS
in vec3 in_color;
#endif
#if WITH_REST_POSITIONS
in vec3 in_restPosition;        // skinned mesh: the vertex in the rest pose, minus the centre
in vec4 in_restRotation;        // quaternion (x, y, z, w): directions here -> rest pose
#endif
#if WITH_PRIMVARS
// UsdPreviewSurface inputs fed per vertex by primvar readers, packed (render/primvars.py).
in vec4 in_pv0;
out vec4 v_pv0;
#if PV_SLOTS > 1
in vec4 in_pv1;
out vec4 v_pv1;
#endif
#if PV_SLOTS > 2
in vec4 in_pv2;
out vec4 v_pv2;
#endif
#if PV_SLOTS > 3
in vec4 in_pv3;
out vec4 v_pv3;
#endif
#endif
in mat4 in_camrelModel;         // per instance: camera-relative world from centred object
in mat3 in_objectFromWorld;     // per instance: inverse of the linear part (sparkle space)

uniform mat3 u_viewRotation;    // world axes -> camera axes (no translation)
uniform mat4 u_projection;
uniform vec3 u_centre;          // the item's centre in its local space

out vec3 v_rel;                 // P - C, world space, metres
out vec3 v_normal;              // world space, unnormalised
out vec3 v_tangent;
out vec2 v_uv;
out vec3 v_color;
out vec3 v_objPos;              // P in object (instance) space
out vec3 v_objView;             // P - C in object space (linear in P: interpolates exactly)
#if WITH_REST_POSITIONS
out mat3 v_objFromWorldNormal;  // world normal -> rest-pose normal direction (per vertex)
#else
flat out mat3 v_objFromWorldNormal;  // world normal -> object-space normal direction
#endif
#if WITH_GLINTS
// Pixel footprint axes in object space (shaders/footprint.glsl), constant per instance.
uniform vec3 u_fpPixelX;        // world ray step per output pixel (per unit depth, or ortho)
uniform vec3 u_fpPixelY;
uniform vec3 u_orthoToCamera;
flat out vec3 v_objPixelX;
flat out vec3 v_objPixelY;
flat out vec3 v_objToCamera;
#endif

// The MaterialX vertex stage (mtlx/mtlx.vert.glsl) computes gl_Position by the same
// expression, so the additive sparkle pass over a MaterialX surface meets its depth exactly.
invariant gl_Position;

void main() {
    vec4 rel = in_camrelModel * vec4(in_position, 1.0);
    mat3 linear = mat3(in_camrelModel);
    v_rel = rel.xyz;
    v_normal = transpose(in_objectFromWorld) * in_normal;  // inverse transpose of `linear`
#if WITH_TANGENTS
    v_tangent = linear * in_tangent;
#else
    v_tangent = vec3(0.0);
#endif
#if WITH_UV
    v_uv = in_uv;
#else
    v_uv = vec2(0.0);
#endif
#if WITH_COLORS
    v_color = in_color;
#else
    v_color = vec3(0.18);
#endif
#if WITH_PRIMVARS
    v_pv0 = in_pv0;
#if PV_SLOTS > 1
    v_pv1 = in_pv1;
#endif
#if PV_SLOTS > 2
    v_pv2 = in_pv2;
#endif
#if PV_SLOTS > 3
    v_pv3 = in_pv3;
#endif
#endif
#if WITH_REST_POSITIONS
    v_objPos = in_restPosition + u_centre;  // the flakes stay where they are on the skin
#else
    v_objPos = in_position + u_centre;
#endif
    v_objView = in_objectFromWorld * rel.xyz;
    v_objFromWorldNormal = transpose(linear);
#if WITH_REST_POSITIONS
    // A skinned vertex: the sparkle's object-space view and normal in the rest pose.
    vec4 q = in_restRotation;
    mat3 toRest = mat3(1.0 - 2.0 * (q.y * q.y + q.z * q.z), 2.0 * (q.x * q.y + q.w * q.z),
                       2.0 * (q.x * q.z - q.w * q.y),
                       2.0 * (q.x * q.y - q.w * q.z), 1.0 - 2.0 * (q.x * q.x + q.z * q.z),
                       2.0 * (q.y * q.z + q.w * q.x),
                       2.0 * (q.x * q.z + q.w * q.y), 2.0 * (q.y * q.z - q.w * q.x),
                       1.0 - 2.0 * (q.x * q.x + q.y * q.y));
    v_objView = toRest * v_objView;
    v_objFromWorldNormal = toRest * v_objFromWorldNormal;
#endif
#if WITH_GLINTS
    v_objPixelX = in_objectFromWorld * u_fpPixelX;
    v_objPixelY = in_objectFromWorld * u_fpPixelY;
    v_objToCamera = in_objectFromWorld * u_orthoToCamera;
#endif
    gl_Position = u_projection * vec4(u_viewRotation * rel.xyz, 1.0);
}
