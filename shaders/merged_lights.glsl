// Merged far lights (usdsparkle/render/light_clusters.py), compiled only with LIGHT_MERGED:
// a tiled draw's representatives, each standing for a group of far lights at their
// power-weighted centroid with their summed power. NODE_ROWS (4) vec4 per node
// (light_tiles.glsl's node block, indexed by node id):
//   [0] xyz: camera-relative centroid (metres), [1] rgb: summed power (Le pi r^2 each),
//   [1] w: (reach + radius)^2 (float max: no limit),
//   [2] Cxx Cyy Czz Cxy, [3] Cxz Cyz - -: the power-weighted covariance C of the lights'
//   positions about the centroid.
#include "brdf.glsl"
#include "light_tiles.glsl"

// A representative's highlight: the GGX alpha^2 grows by this times its lights' angular
// variance across L (their highlights blur into one wider lobe; chosen on the animated
// sample, docs/benchmarks.md).
#define MERGED_LOBE_WIDEN 0.25

// The surface a representative shades: its GGX lobes widened by its lights' spread2.
Surface widenedLobes(Surface s, float spread2) {
    Surface lit = s;
    lit.alpha = sqrt(s.alpha * s.alpha + MERGED_LOBE_WIDEN * spread2);
    lit.clearcoatAlpha = sqrt(s.clearcoatAlpha * s.clearcoatAlpha + MERGED_LOBE_WIDEN * spread2);
    return lit;
}

// L and E of a representative, E scaled so that its Lambert term N.L E is its lights' sum
// to second order in their spread: the sum of w (n.v_j) / |v_j|^3 about the centroid v is
// g(v) + 1/2 sum_ab H_ab C_ab, H the Hessian of g(v) = (n.v) / |v|^3, which gives the factor
// 1 + 15/2 (v'Cv) / r^4 - 3 (n'Cv) / ((n.v) r^2) - 3/2 tr(C) / r^2 (clamped to [0, 4]).
// spread2: the lights' angular variance across L seen from P.
void mergedLight(int i, vec3 P, vec3 N, out vec3 L, out vec3 E, out float spread2) {
    vec3 d = u_nodes[NODE_ROWS * i].xyz - P;
    float d2 = max(dot(d, d), 1e-12);  // irradiance.glsl's floor (core/lights.SHADER_D2_FLOOR)
    L = safeNormalize(d, vec3(0.0, 0.0, 1.0));
    vec4 c0 = u_nodes[NODE_ROWS * i + 2];
    vec4 c1 = u_nodes[NODE_ROWS * i + 3];
    mat3 C = mat3(c0.x, c0.w, c1.x, c0.w, c0.y, c1.y, c1.x, c1.y, c0.z);
    vec3 Cd = C * d;
    float nd = dot(N, d);
    float f = 1.0 + 7.5 * dot(d, Cd) / (d2 * d2) - 1.5 * (c0.x + c0.y + c0.z) / d2
              - 3.0 * dot(N, Cd) / ((nd < 0.0 ? -1.0 : 1.0) * max(abs(nd), 1e-6 * sqrt(d2)) * d2);
    E = u_nodes[NODE_ROWS * i + 1].rgb / d2 * clamp(f, 0.0, 4.0);
    spread2 = max(c0.x + c0.y + c0.z - dot(d, Cd) / d2, 0.0) / d2;
}

// List entry k, a representative, as a light at P (mergedLight); false where P is beyond
// reach + radius of its centroid. The one body of every merged loop.
bool tileMergedLight(int k, vec3 P, vec3 N, out vec3 L, out vec3 E, out float spread2) {
    int i = tileNode(k);
    vec3 d = u_nodes[NODE_ROWS * i].xyz - P;
    if (dot(d, d) > u_nodes[NODE_ROWS * i + 1].w) return false;
    mergedLight(i, P, N, L, E, spread2);
    return true;
}
