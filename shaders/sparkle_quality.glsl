// Quality modes of the multigrid sparkle (docs/quality.md), beside the paper's sparkle.glsl
// (whose cell and flake functions, uniforms and noise helpers it uses):
//   QUALITY_FOOTPRINT: each (level, seed, instance) term is alpha' X + (1 - alpha') E, X the
//     paper's flake intensity, E its expected value over the pixel footprint (a table
//     computed on the CPU, usdsparkle/core/footprint.py), alpha' the point-sample weight
//     from the footprint area in cells; X (its noise and cell) is not evaluated where
//     alpha' = 0 and QUALITY_SKIP_ZERO_WEIGHT is 1 (always, but for the bench's measure of
//     what the skip saves): alpha' X is then 0 exactly, so the skip changes no pixel. The
//     skipped instances leave a loop early (spLevel), which llvmpipe does jump over.
//   QUALITY_SMOOTHLOD: levels z0 = floor(x) and z0 + 1 blended by w = fract(x),
//     x = log2(0.3 dist + 3) / log2 1.3, instead of eq 2's floor alone.
// Value macros (literals, or uniforms in the uber shader): QUALITY_FOOTPRINT, QUALITY_SMOOTHLOD.
// The constants are those of footprint.py (tests/test_quality.py checks they agree).
#include "common.glsl"
#include "sparkle.glsl"

#define SP_C_NODES 17
#define SP_HARMONICS 6
#define SP_SIGMA_MAX 1024.0
#define SP_C_MIN 0.0625
#define SP_KAPPA 1.0
#define SP_AREA_MIN 1e-30
#define SP_ALPHA_LO 0.05
#define SP_ALPHA_HI 0.1
#define SP_COEFS (1 + 2 * SP_HARMONICS)

// Layer mean H(h; c) / peak as Fourier rows [M, a_1, b_1, .., a_6, b_6] at c = i / 16
// (footprint.fourier_table), 17 x 13 row-major.
uniform float u_spLayerFourier[SP_C_NODES * SP_COEFS];

// Point-sample weight alpha' from the footprint area A in cells^2 and c = |V.N|.
float spPointWeight(float area, float c) {
    float af = clamp(PI * min(u_spTau, 1.0) / max(c, SP_C_MIN), SP_AREA_MIN, 1.0);
    float alpha = 1.0 / (1.0 + area / (SP_KAPPA * af));
    float t = clamp((alpha - SP_ALPHA_LO) / (SP_ALPHA_HI - SP_ALPHA_LO), 0.0, 1.0);
    return alpha * (t * t * (3.0 - 2.0 * t));
}

// alpha' of grid instance `grid` (1 but in the footprint modes).
float spInstanceWeight(SparkleGrid grid, float sqrtArea, float cosV) {
    float kAbs = min(abs(grid.k), 1e18);
    float cellArea = min(kAbs * sqrtArea, 1e18);
    cellArea *= cellArea;
    return QUALITY_FOOTPRINT != 0 ? spPointWeight(cellArea, cosV) : 1.0;
}

// Instances gBegin .. gEnd - 1 of level z, each seed's alpha' X + (1 - alpha') E added to
// `total` in the order (instance, seed). withFlakes false: E alone, for instances at
// alpha' = 0 (X is not evaluated). do-while loops, as sparkleIntensity's: on llvmpipe a for
// loop runs one more masked pass of its body, and a loop ends once no lane is left in it,
// whereas an `if` runs its block under a mask even when no lane takes it.
void spInstances(inout vec3 total, int gBegin, int gEnd, bool withFlakes, int z,
                 SparklePoint sp, vec3 viewTerms[SEED_COUNT_MAX], float tenZeta, float cosV,
                 int axis, float sqrtArea, float spread, float coef[SP_COEFS]) {
    if (gBegin >= gEnd || SEED_COUNT <= 0) return;
    int g = gBegin;
    do {
        SparkleGrid grid = sparkleGrid(g, z, tenZeta);
        float sigma = min(min(abs(grid.k), 1e18) * spread, SP_SIGMA_MAX);
        float alpha = spInstanceWeight(grid, sqrtArea, cosV);
        // The box over h of width sigma scales harmonic n by sinc(n sigma): per instance.
        float boxed[SP_HARMONICS];
        if (QUALITY_FOOTPRINT != 0 && alpha < 1.0) {
            // sin(n pi sigma) by the angle-addition recurrence; sinc = 1 for sigma -> 0.
            float px = PI * sigma;
            vec2 r1 = vec2(cos(px), sin(px));
            vec2 rn = r1;
            for (int n = 0; n < SP_HARMONICS; ++n) {
                float npx = float(n + 1) * px;
                boxed[n] = npx < 1e-4 ? 1.0 : rn.y / npx;
                rn = vec2(rn.x * r1.x - rn.y * r1.y, rn.x * r1.y + rn.y * r1.x);
            }
        }
        int s = 0;
        do {
            SparkleCell cell = sparkleCell(sp, grid, viewTerms[s]);
            vec3 term = vec3(0.0);
            if (QUALITY_FOOTPRINT != 0 && alpha < 1.0) {
                // Expected I / peak: M + sum_n sinc(n sigma) (a_n cos 2 pi n h + b_n sin ..),
                // harmonics by the angle-addition recurrence from n = 1.
                float angle = 2.0 * PI * cell.frac[axis];
                vec2 e1 = vec2(cos(angle), sin(angle));
                vec2 en = e1;
                float mean = coef[0];
                for (int n = 0; n < SP_HARMONICS; ++n) {
                    mean += boxed[n] * (coef[2 * n + 1] * en.x + coef[2 * n + 2] * en.y);
                    en = vec2(en.x * e1.x - en.y * e1.y, en.x * e1.y + en.y * e1.x);
                }
                term = vec3((1.0 - alpha) * u_spPeak * max(mean, 0.0));
            }
            if (!withFlakes || (QUALITY_SKIP_ZERO_WEIGHT != 0 && alpha <= 0.0)) {
                total += term;
                continue;
            }
            term += alpha * sparkleCellFlake(sp, cell, s, grid.inst);
            total += term;
        } while (++s < SEED_COUNT);
    } while (++g < gEnd);
}

// One LOD level z of the sum: sum over instances and seeds of alpha' X + (1 - alpha') E.
// alpha' falls as |k| grows, so the instances at alpha' = 0 are the last ones of the order
// 0, -1, +1: `live` counts those before them, which loop with X; the rest add E alone.
// The loops' trip counts are per pixel, so a block of pixels all past an instance skips
// its noise and cell (an `if` would not, on llvmpipe). The sums keep their order: the image
// is that of evaluating X everywhere (alpha' X = 0 exactly where alpha' = 0).
vec3 spLevel(int z, SparklePoint sp, vec3 viewDir, float cosV, int axis, float sqrtArea,
             float spread, float coef[SP_COEFS]) {
    vec3 total = vec3(0.0);
    vec3 viewTerms[SEED_COUNT_MAX];
    float tenZeta = sparkleViewTerms(z, viewDir, viewTerms);
    int live = GRID_COUNT;
    if (QUALITY_FOOTPRINT != 0 && QUALITY_SKIP_ZERO_WEIGHT != 0) {
        live = 0;
        for (int g = 0; g < GRID_COUNT; ++g)
            if (!(spInstanceWeight(sparkleGrid(g, z, tenZeta), sqrtArea, cosV) <= 0.0))
                live = g + 1;
    }
    spInstances(total, 0, live, true, z, sp, viewTerms, tenZeta, cosV, axis, sqrtArea,
                spread, coef);
    if (QUALITY_FOOTPRINT != 0 && QUALITY_SKIP_ZERO_WEIGHT != 0)
        spInstances(total, live, GRID_COUNT, false, z, sp, viewTerms, tenZeta, cosV, axis,
                    sqrtArea, spread, coef);
    return total;
}

// I_total of a quality mode. Arguments as sparkleIntensity, plus the footprint axes
// dPdx, dPdy: fine screen derivatives of the sparkle-space position (object P, or rel).
vec3 sparkleIntensityQuality(vec3 P, vec3 viewDir, vec3 N, vec3 rel, float dist,
                             vec3 dPdx, vec3 dPdy) {
    float x = log2(0.3 * dist + 3.0) / 0.37851162325;
    float zf = floor(x);
    int z0 = clamp(int(zf), 0, SPARKLE_LEVELS - 1);
    float wUp = 0.0;
    if (QUALITY_SMOOTHLOD != 0) {
        wUp = x - zf;
        if (z0 > SPARKLE_LEVELS - 2) { z0 = SPARKLE_LEVELS - 2; wUp = 1.0; }
    }
    SparklePoint sp = sparklePoint(P, viewDir, N, rel);
    float cosV = STRETCH != 0 ? abs(dot(viewDir, N)) : 1.0;  // c = 1: no stretch (stretch off)
    // Footprint: area |dPdx x dPdy| and spread along the normal's dominant axis.
    vec3 nAbs = abs(N);
    int axis = (nAbs.x >= nAbs.y && nAbs.x >= nAbs.z) ? 0 : (nAbs.y >= nAbs.z ? 1 : 2);
    float sqrtArea = sqrt(min(length(cross(dPdx, dPdy)), 1e30));
    float spread = min(abs(dPdx[axis]) + abs(dPdy[axis]), 1e30);
    // Per pixel: the Fourier coefficients of the layer mean at c = |V.N| (linear in c).
    float coef[SP_COEFS];
    for (int n = 0; n < SP_COEFS; ++n) coef[n] = 0.0;
    if (QUALITY_FOOTPRINT != 0) {
        float ci = clamp(cosV, 0.0, 1.0) * float(SP_C_NODES - 1);
        int row0 = min(int(floor(ci)), SP_C_NODES - 2);
        float rowMix = ci - float(row0);
        for (int n = 0; n < SP_COEFS; ++n)
            coef[n] = u_spLayerFourier[row0 * SP_COEFS + n] * (1.0 - rowMix)
                      + u_spLayerFourier[(row0 + 1) * SP_COEFS + n] * rowMix;
    }
    vec3 total = vec3(0.0);
    if (wUp < 1.0)
        total += (1.0 - wUp) * spLevel(z0, sp, viewDir, cosV, axis, sqrtArea, spread, coef);
    if (QUALITY_SMOOTHLOD != 0 && wUp > 0.0)
        total += wUp * spLevel(z0 + 1, sp, viewDir, cosV, axis, sqrtArea, spread, coef);
    if (FADE != 0) total *= exp2(-dist / u_spFadeDistance);
    return total;
}
