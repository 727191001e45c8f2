// V, the unit direction from a shading point towards the camera, one copy for the passes that
// shade (surface.frag.glsl, deferred_lights.frag.glsl); the renderer writes both uniforms
// (renderer.py, _view_direction_uniforms).
#include "common.glsl"
uniform int u_ortho;            // orthographic camera: V is the camera's backward axis
uniform vec3 u_orthoToCamera;   // world direction towards an orthographic camera

// V at the camera-relative point `rel` (a point at the camera: +z).
vec3 viewDirection(vec3 rel) {
    return u_ortho != 0 ? u_orthoToCamera : safeNormalize(-rel, vec3(0.0, 0.0, 1.0));
}
