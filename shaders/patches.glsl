// Multiscale patch lattice of the zirr2016 glints (docs/methods.md): square patches in metric
// triplanar coordinates sized by the footprint's short axis at two LOD levels, marched along
// its long axis (each marched sample with bilinear weights over its 4 nearest patch centres;
// all weights sum to 1), and the Beckmann shadowing; the light geometry and the seed are shared
// with chermain2020.
// The float64 twin is usdsparkle/reference/patches.py.
#include "common.glsl"
#include "pcg.glsl"
#include "footprint.glsl"

#define PATCH_WRAP 16777216.0      // patch indices wrap mod 2^24 (exact in float32)
#define GLINT_MIN_COS_H 0.01       // no glint where h.N <= this (slopes > 100)

uniform uint u_ptSeed;             // material seed

#if GLINT_ZIRR
// The footprint of a zirr2016 pixel (Zirr & Kaplanyan's design, our weights): square patches
// sized by the footprint's short axis at two LOD levels, marched along its long axis.
#define PATCH_MAX_ANISOTROPY 16.0  // long / short axis at most (the authors' limit)
#define PATCH_MARCH_MAX 33         // marched samples per level at most (2 a + 3 <= 33)
#define PATCH_MARCH_STEP 2.0       // march step, patch sides (each sample's bilinear patches
                                   // reach one side either way, so the steps leave no gap)
struct PatchFootprint {
    vec2 st;                       // the point, metres
    vec2 axis;                     // unit long axis u
    float lod0;                    // the finer level: patch side 2^lod0 m
    float lodF;                    // weight of the coarser level lod0 + 1
    float major;                   // long-axis radius A, metres
    float minor;                   // short-axis radius x = max(minor, A / 16)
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

// The footprint ellipse of J = [dsx dsy] (metres per output pixel): long axis u with radius
// A = sqrt(lambda_max(J J^T)), short radius |det J| / A clamped to >= A / 16; the patches are
// sized by the short radius, lod = clamp(log2 x, -40, 40).
PatchFootprint patchFootprint(vec2 st, vec2 dsx, vec2 dsy) {
    PatchFootprint fp;
    float major, minor, theta;
    footprintEllipse(dsx, dsy, PATCH_MAX_ANISOTROPY, major, minor, theta);
    float lod = clamp(log2(minor), -40.0, 40.0);
    fp.st = st;
    fp.axis = vec2(cos(theta), sin(theta));
    fp.lod0 = floor(lod);
    fp.lodF = lod - fp.lod0;
    fp.major = major;
    fp.minor = minor;
    return fp;
}

// Integral of the unit tent max(0, 1 - |x|) from -inf to x.
float ptTentIntegral(float x) {
    x = clamp(x, -1.0, 1.0);
    return x <= 0.0 ? 0.5 * (x + 1.0) * (x + 1.0) : 1.0 - 0.5 * (1.0 - x) * (1.0 - x);
}

// Weight of the marched sample at tau (patch sides along u from the point) for a box of
// half-length a: the box convolved with the unit tent, / 2a (sums to 1 over integer steps).
float ptMarchWeight(float tau, float a) {
    return a < 1e-3 ? max(0.0, 1.0 - abs(tau))
                    : (ptTentIntegral(tau + a) - ptTentIntegral(tau - a)) / (2.0 * a);
}

// One level of the footprint: the march along u in steps S = PATCH_MARCH_STEP L. Level weight
// wl; the box half-length a = (A - x) / S steps beyond the tent; the march takes the lattice
// positions k S along u (k - c in [-(a + 1), a + 1], c = st.u / S) with weights
// ptMarchWeight, blended with the point itself by s = min(a, 1) (so that near an isotropic
// footprint, where u is ill-defined, the march fades out). Returns the sample count.
void patchLevel(PatchFootprint fp, int l, out float level, out float wl, out float a,
                out float c, out float kMin, out int count) {
    level = fp.lod0 + float(l);
    wl = l == 0 ? 1.0 - fp.lodF : fp.lodF;
    float step = PATCH_MARCH_STEP * exp2(level);
    a = max(fp.major - fp.minor, 0.0) / step;
    c = dot(fp.st, fp.axis) / step;
    kMin = ceil(c - a - 1.0);
    count = a > 0.0 ? min(int(floor(c + a + 1.0) - kMin) + 1, PATCH_MARCH_MAX) : 0;
}

// The position and weight of marched sample j of a level (j = -1: the point itself).
void patchSample(PatchFootprint fp, float level, float wl, float a, float c, float kMin, int j,
                 out vec2 q, out float w) {
    float s = min(a, 1.0);
    if (j < 0) {
        q = fp.st;
        w = wl * (1.0 - s);
        return;
    }
    float tau = kMin + float(j) - c;
    q = fp.st + (tau * PATCH_MARCH_STEP * exp2(level)) * fp.axis;
    w = wl * s * ptMarchWeight(tau, a);
}

// Bilinear patch `corner` (0..3) around q at `level`: its weight (times w) and hash;
// `salt` separates the methods' random streams.
void patchCorner(vec2 q, float level, int corner, uint salt, out float weight, out uvec3 hash) {
    vec2 uv = q / exp2(level) - 0.5;
    vec2 base = floor(uv);
    vec2 f = uv - base;
    int cx = corner & 1, cy = corner >> 1;
    uvec2 id = (uvec2(vec2(ptWrap(base.x), ptWrap(base.y))) + uvec2(cx, cy)) & uvec2(0xFFFFFFu);
    weight = (cx == 1 ? f.x : 1.0 - f.x) * (cy == 1 ? f.y : 1.0 - f.y);
    uvec3 key = ptCoherentKey(id, level);
    uint levelSeed = pcg3d(uvec3(key.z, salt, u_ptSeed)).x;
    hash = pcg3d(uvec3(key.xy, levelSeed));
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
