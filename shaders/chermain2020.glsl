// Chermain, Sauvage, Dischler and Dachsbacher 2020, "Procedural Physically based BRDF for
// Real-Time Rendering of Glints" (CGF 39(7)), Algorithms 1-3 as docs/methods.md reads them:
// the pixel footprint's EWA ellipse over square cells at two levels of detail; each cell's slope
// distribution is the product of two 1D marginals of the multiscale dictionary
// (usdsparkle/core/slope_dictionary.py), scaled and randomly rotated, at a dictionary level that
// follows the cell's microfacet count. The float64 twin is usdsparkle/reference/chermain2020.py.
#include "common.glsl"
#include "pcg.glsl"
#include "hashrand.glsl"
#include "patches.glsl"

#define CH_MAX_ANISOTROPY 8.0
#define CH_MAX_CELLS 128           // cells per level (row order); the paper stops at 100
#define CH_MAX_ROWS 40
#define CH_LEVEL_MAX 28.0
#define CH_WRAP 16777216.0         // cell indices wrap mod 2^24
#define CH_LN4 1.38629436112
#define CH_EWA_ALPHA 2.0

uniform sampler2D u_chDictionary;  // R32F, TEXELS x (LEVELS * DISTRIBUTIONS), row = level * D + i
uniform float u_chLogDensity;      // ln(microfacets per m^2)
uniform float u_chRelativeArea;    // fraction of glinty cells
uniform float u_chRandomization;   // zeta: std. dev. of the dictionary level
uniform float u_chSlopeMax;        // tabulated |slope| range [0, SLOPE_MAX)
uniform float u_chAlphaDict;       // roughness of the dictionary
uniform int u_chDistributions;
uniform int u_chLevels;            // LEVELS; cells of level l have side 2^(l - LEVELS + 1) m
uniform float u_chAx;              // Beckmann alpha x (roughnessX)
uniform float u_chAy;

struct ChermainPixel {
    vec2 st;                       // metres
    vec2 d0;                       // footprint axes, |d0| >= |d1| (stretched to the ratio cap)
    vec2 d1;
    float lod;                     // continuous level in [0, LEVEL_MAX]
    uint seedHash;
};

// Alg. 1: order and clamp the footprint, pick the level.
ChermainPixel chermainSetup(vec2 st, vec2 dsx, vec2 dsy) {
    ChermainPixel cp;
    cp.st = st;
    float lx = dot(dsx, dsx), ly = dot(dsy, dsy);
    bool swap = lx < ly;
    cp.d0 = swap ? dsy : dsx;
    cp.d1 = swap ? dsx : dsy;
    float major = sqrt(max(lx, ly)), minor = sqrt(min(lx, ly));
    if (minor * CH_MAX_ANISOTROPY < major && minor > 0.0) {
        float scale = major / (minor * CH_MAX_ANISOTROPY);
        cp.d1 *= scale;
        minor *= scale;
    }
    float top = float(u_chLevels - 1);
    cp.lod = clamp(top + log2(max(minor, 1e-30)), 0.0, CH_LEVEL_MAX);
    cp.seedHash = pcg3d(uvec3(64u, 2u, u_ptSeed)).x;
    return cp;
}

// Dictionary row at |slope| x >= 0: linear from texel floor(t), the last interval flat.
float chMarginal(int row, float x) {
    int texels = textureSize(u_chDictionary, 0).x;
    float t = x * (float(texels) / u_chSlopeMax);
    if (t >= float(texels)) return 0.0;
    float t0 = floor(t);
    int i0 = int(t0);
    float a = texelFetch(u_chDictionary, ivec2(i0, row), 0).r;
    float b = texelFetch(u_chDictionary, ivec2(min(i0 + 1, texels - 1), row), 0).r;
    return a + (t - t0) * (b - a);
}

// Alg. 3: P22 of cell (ci, cj) (wrapped indices) of level `level` at slope `slope`.
float chCellP22(int level, uint ci, uint cj, uint seedHash, vec2 slope) {
    uvec3 h = pcg3d(uvec3(ci << uint(level), cj << uint(level), seedHash));
    if (hashUnit24(h.x) >= u_chRelativeArea) return 0.0;
    uvec3 h2 = pcg3d(h);
    float lDist = float(level - (u_chLevels - 1)) + u_chLogDensity / CH_LN4
                + u_chRandomization * hashGaussian(h.y, h2.z);
    int k = int(clamp(floor(lDist + 0.5), 0.0, float(u_chLevels)));
    if (k >= u_chLevels) {
        vec2 z = slope / vec2(u_chAx, u_chAy);
        return exp(-dot(z, z)) / (PI * u_chAx * u_chAy);
    }
    float angle = 2.0 * PI * hashUnit24(h.z);
    float c = cos(angle), s = sin(angle);
    vec2 uv = slope * (u_chAlphaDict / vec2(u_chAx, u_chAy));
    float x = abs(uv.x * c + uv.y * s);
    float y = abs(-uv.x * s + uv.y * c);
    if (x >= u_chSlopeMax || y >= u_chSlopeMax) return 0.0;
    int i = int(floor(hashUnit24(h2.x) * float(u_chDistributions)));
    int j = int(floor(hashUnit24(h2.y) * float(u_chDistributions)));
    int base = k * u_chDistributions;
    return chMarginal(base + i, x) * chMarginal(base + j, y)
         * (u_chAlphaDict * u_chAlphaDict / (u_chAx * u_chAy));
}

// Alg. 2: the EWA-weighted mean P22 over the cells of one level inside the footprint ellipse.
float chLevelP22(ChermainPixel cp, float level, vec2 slope) {
    float scale = exp2(float(u_chLevels - 1) - level);
    vec2 c = cp.st * scale - 0.5;
    vec2 a0 = cp.d0 * scale, a1 = cp.d1 * scale;
    float sxx = a0.x * a0.x + a1.x * a1.x + 1.0;
    float syy = a0.y * a0.y + a1.y * a1.y + 1.0;
    float sxy = a0.x * a0.y + a1.x * a1.y;
    float det = sxx * syy - sxy * sxy;
    vec2 base = floor(c);
    vec2 local = c - base;
    uvec2 wrapped = uvec2(base - CH_WRAP * floor(base / CH_WRAP));
    float halfT = sqrt(syy);
    float tLo = ceil(local.y - halfT);
    int rows = min(int(floor(local.y + halfT) - tLo) + 1, CH_MAX_ROWS);
    float sum = 0.0, sumW = 0.0;
    int visited = 0;
    for (int k = 0; k < rows && visited < CH_MAX_CELLS; ++k) {
        float dt = tLo + float(k);
        float tt = dt - local.y;
        float qb = -2.0 * sxy * tt;
        float qc = sxx * tt * tt - det;
        float disc = qb * qb - 4.0 * syy * qc;
        if (disc <= 0.0) continue;
        float root = sqrt(disc);
        float sLo = ceil(local.x + (-qb - root) / (2.0 * syy));
        float sHi = floor(local.x + (-qb + root) / (2.0 * syy));
        uint cj = (wrapped.y + uint(int(dt))) & 0xFFFFFFu;
        for (float ds = sLo; ds <= sHi && visited < CH_MAX_CELLS; ds += 1.0) {
            float ss = ds - local.x;
            float r2 = (syy * ss * ss - 2.0 * sxy * ss * tt + sxx * tt * tt) / det;
            if (r2 >= 1.0) continue;
            ++visited;
            float w = exp(-CH_EWA_ALPHA * r2) - exp(-CH_EWA_ALPHA);
            uint ci = (wrapped.x + uint(int(ds))) & 0xFFFFFFu;
            sum += w * chCellP22(int(level), ci, cj, cp.seedHash, slope);
            sumW += w;
        }
    }
    return sumW > 0.0 ? sum / sumW : 0.0;
}

// (N.L) f of one delta light: G D / (4 N.V) with the V-cavity G (the paper's).
float chermainLight(ChermainPixel cp, vec3 N, vec3 T, vec3 B, vec3 V, vec3 L) {
    float NL, NV, hz;
    vec3 H;
    if (!patchLightGeometry(N, V, L, NL, NV, H, hz)) return 0.0;
    vec2 slope = -vec2(dot(H, T), dot(H, B)) / hz;
    float level0 = floor(cp.lod);
    float f = cp.lod - level0;
    float p22 = (1.0 - f) * chLevelP22(cp, level0, slope);
    if (f > 0.0) p22 += f * chLevelP22(cp, level0 + 1.0, slope);
    float hz2 = hz * hz;
    float D = p22 / (hz2 * hz2);
    float NVc = max(NV, 1e-4);
    float g = min(1.0, 2.0 * hz * NVc / max(dot(V, H), 1e-30))
            * min(1.0, 2.0 * hz * NL / max(dot(L, H), 1e-30));
    return g * D / (4.0 * NVc);
}
