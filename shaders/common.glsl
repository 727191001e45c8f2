// Shared constants and numerically safe helpers (no NaN/Inf from a zero-length vector).
const float PI = 3.14159265358979;

// Unit vector of v, or `fallback` when v has (near) zero length.
vec3 safeNormalize(vec3 v, vec3 fallback) {
    float l2 = dot(v, v);
    return l2 > 1e-30 ? v * inversesqrt(l2) : fallback;
}

float maxComponent(vec3 v) { return max(v.x, max(v.y, v.z)); }

// Orthonormal frame (T, B) around unit N from a candidate tangent. The candidate is
// Gram-Schmidt re-orthonormalised; when it is zero or parallel to N, |t| <= 1e-6 |candidate|
// (relative, as usdsparkle/reference/ward.py: a scaled instance's tangent is not unit), the
// frame is built from N alone (Duff et al. 2017, "Building an orthonormal basis, revisited").
// B = N x T.
void buildFrame(vec3 N, vec3 candidate, out vec3 T, out vec3 B) {
    vec3 t = candidate - dot(candidate, N) * N;
    // A second pass removes the N component the first leaves behind (its rounding, about
    // 6e-8 |candidate|, is large against |t| when the candidate leans close to N): twice is
    // enough (Kahan), as the float64 reference's single pass is exact to its own precision.
    t -= dot(t, N) * N;
    float tt = dot(t, t);
    if (tt > 1e-12 * dot(candidate, candidate) && tt > 1e-36) {
        T = t * inversesqrt(tt);
    } else {
        float s = N.z >= 0.0 ? 1.0 : -1.0;
        float a = -1.0 / (s + N.z);
        float b = N.x * N.y * a;
        T = vec3(1.0 + s * N.x * N.x * a, s * b, -s * N.x);
    }
    B = cross(N, T);
}
