// Point-evaluation harness (tests/point_eval.py): one full-screen triangle; the
// fragment stage evaluates the sparkle of one chosen (P, N, V, L, T) per draw. The object
// space is the world (identity transform), so the footprint axes pass through unchanged.
#if WITH_GLINTS
uniform vec3 u_fpPixelX;
uniform vec3 u_fpPixelY;
uniform vec3 u_orthoToCamera;
flat out vec3 v_objPixelX;
flat out vec3 v_objPixelY;
flat out vec3 v_objToCamera;
#endif

void main() {
    float x = gl_VertexID == 1 ? 3.0 : -1.0;
    float y = gl_VertexID == 2 ? 3.0 : -1.0;
#if WITH_GLINTS
    v_objPixelX = u_fpPixelX;
    v_objPixelY = u_fpPixelY;
    v_objToCamera = u_orthoToCamera;
#endif
    gl_Position = vec4(x, y, 0.0, 1.0);
}
