// Vertex stage for MaterialX-generated pixel stages. It reads the renderer's own buffers
// (camera-relative instancing, as surface.vert.glsl) and writes MaterialX's VertexData block.
// MX_VERTEX_MEMBERS is the member list of the pixel stage's block, in its order (GLSL matches
// blocks member by member); MX_<MEMBER> switches say which members exist. "World" space is
// camera-relative world space: the generated code gets u_viewPosition = 0, and light positions
// are camera-relative too, so far-from-origin scenes keep their precision.
#include "common.glsl"

in vec3 in_position;
in vec3 in_normal;
#if MX_TANGENTWORLD || MX_BITANGENTWORLD || MX_TANGENTOBJECT
in vec3 in_tangent;
#endif
#if MX_TEXCOORD_0 || MX_GEOMPROP_ST
in vec2 in_uv;
#endif
in mat4 in_camrelModel;
in mat3 in_objectFromWorld;

uniform mat3 u_viewRotation;
uniform mat4 u_projection;
uniform vec3 u_centre;

out VertexData
{
    MX_VERTEX_MEMBERS
} vd;

invariant gl_Position;

void main() {
    vec4 rel = in_camrelModel * vec4(in_position, 1.0);
    mat3 linear = mat3(in_camrelModel);
#if MX_POSITIONWORLD
    vd.positionWorld = rel.xyz;
#endif
#if MX_NORMALWORLD
    vd.normalWorld = safeNormalize(transpose(in_objectFromWorld) * in_normal, vec3(0.0, 0.0, 1.0));
#endif
#if MX_TANGENTWORLD
    vd.tangentWorld = safeNormalize(linear * in_tangent, vec3(1.0, 0.0, 0.0));
#endif
#if MX_BITANGENTWORLD
    vd.bitangentWorld = safeNormalize(cross(transpose(in_objectFromWorld) * in_normal, linear * in_tangent), vec3(0.0, 1.0, 0.0));
#endif
#if MX_TEXCOORD_0
    vd.texcoord_0 = in_uv;
#endif
#if MX_GEOMPROP_ST
    vd.geomprop_st = in_uv;
#endif
#if MX_POSITIONOBJECT
    vd.positionObject = in_position + u_centre;
#endif
#if MX_NORMALOBJECT
    vd.normalObject = safeNormalize(in_normal, vec3(0.0, 0.0, 1.0));
#endif
#if MX_TANGENTOBJECT
    vd.tangentObject = safeNormalize(in_tangent, vec3(1.0, 0.0, 0.0));
#endif
    gl_Position = u_projection * vec4(u_viewRotation * rel.xyz, 1.0);
}
