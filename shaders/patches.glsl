// Multiscale patch lattice of the zirr2016 glints (docs/methods.md): square patches in metric
// triplanar coordinates, two LOD levels around the pixel footprint, bilinear weights over the 4
// nearest patch centres of each level (8 slots, weights summing to 1), and the Beckmann
// shadowing; the light geometry and the seed are shared with chermain2020.
// The float64 twin is usdsparkle/reference/patches.py. Needs: pcg.glsl.

#define PATCH_SLOTS 8
#define PATCH_WRAP 16777216.0      // patch indices wrap mod 2^24 (exact in float32)
#define GLINT_MIN_COS_H 0.01       // no glint where h.N <= this (slopes > 100)

uniform uint u_ptSeed;             // material seed

#if GLINT_ZIRR
struct PatchSet {
    float weight[PATCH_SLOTS];     // LOD weight x bilinear weight
    float logArea[PATCH_SLOTS];    // ln(patch area in m^2)
    uvec3 hash[PATCH_SLOTS];       // pcg3d of the corner's multilevel index (ptCoherentKey)
};
#endif

// Geometry of one delta light for the patch glints; false (no glint) where N.L <= 0,
// N.V <= 0 or h.N <= GLINT_MIN_COS_H. Needs common.glsl (safeNormalize).
bool patchLightGeometry(vec3 N, vec3 V, vec3 L, out float NL, out float NV, out vec3 H,
                        out float hz) {
    NL = dot(N, L);
    NV = dot(N, V);
    H = vec3(0.0);
    hz = 0.0;
    if (NL <= 0.0 || NV <= 0.0) return false;
    H = safeNormalize(L + V, N);
    hz = dot(H, N);
    return hz > GLINT_MIN_COS_H;
}

#if GLINT_ZIRR
float ptWrap(float i) { return i - PATCH_WRAP * floor(i / PATCH_WRAP); }

// The multilevel index of a patch corner (Zirr & Kaplanyan's coherent indices): the corner
// (i, j) of level l is the corner (i / 2^k, j / 2^k) of level l + k, k = the common trailing
// zero bits, so every level that has this corner draws the same random numbers there and a
// zoom does not cross-fade unrelated patterns. (0, 0) is the same point at every level.
uvec3 ptCoherentKey(uvec2 id, float level) {
    int kx = id.x == 0u ? 24 : findLSB(id.x);
    int ky = id.y == 0u ? 24 : findLSB(id.y);
    int k = min(kx, ky);
    if (k >= 24) return uvec3(0u, 0u, 255u);
    return uvec3(id >> uint(k), uint(int(level) + 64 + k));
}

// Patches around st (metres) for a footprint dsx, dsy (metres per output pixel); `salt`
// separates the methods' random streams.
PatchSet patchSetup(vec2 st, vec2 dsx, vec2 dsy, uint salt) {
    PatchSet ps;
    float det = abs(dsx.x * dsy.y - dsx.y * dsy.x);
    float rms2 = 0.5 * (dot(dsx, dsx) + dot(dsy, dsy));
    float width = sqrt(max(det, rms2 / 256.0));  // area-equivalent side, >= rms / 16
    float lod = clamp(log2(max(width, 1e-30)), -40.0, 40.0);
    float lod0 = floor(lod);
    float lodF = lod - lod0;
    for (int l = 0; l < 2; ++l) {
        float level = lod0 + float(l);
        float wl = l == 0 ? 1.0 - lodF : lodF;
        vec2 uv = st / exp2(level) - 0.5;
        vec2 base = floor(uv);
        vec2 f = uv - base;
        vec2 wrapped = vec2(ptWrap(base.x), ptWrap(base.y));
        for (int c = 0; c < 4; ++c) {
            int cx = c & 1, cy = c >> 1;
            int slot = 4 * l + c;
            uvec2 id = (uvec2(wrapped) + uvec2(cx, cy)) & uvec2(0xFFFFFFu);
            ps.weight[slot] = wl * (cx == 1 ? f.x : 1.0 - f.x) * (cy == 1 ? f.y : 1.0 - f.y);
            ps.logArea[slot] = 1.38629436112 * level;  // ln(4^level)
            uvec3 key = ptCoherentKey(id, level);
            uint levelSeed = pcg3d(uvec3(key.z, salt, u_ptSeed)).x;
            ps.hash[slot] = pcg3d(uvec3(key.xy, levelSeed));
        }
    }
    return ps;
}
#endif

#if GLINT_ZIRR
// Height-correlated Smith G2 of an anisotropic Beckmann lobe (Walter et al. 2007 rational
// Lambda), divided by 4 N.V: the factor (N.L) Vis of a delta light. N.V >= 1e-4.
float lambdaBeckmann(float cosine, float projectedAlpha) {
    float a = cosine / max(projectedAlpha, 1e-30);
    return a >= 1.6 ? 0.0 : (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a);
}

float beckmannShadowing(vec3 T, vec3 B, vec3 V, vec3 L, float NV, float NL, float ax, float ay) {
    float NVc = max(NV, 1e-4);
    float av = length(vec2(ax * dot(V, T), ay * dot(V, B)));
    float al = length(vec2(ax * dot(L, T), ay * dot(L, B)));
    float g2 = 1.0 / (1.0 + lambdaBeckmann(NVc, av) + lambdaBeckmann(max(NL, 1e-30), al));
    return g2 / (4.0 * NVc);
}
#endif
