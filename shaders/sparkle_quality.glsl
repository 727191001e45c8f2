// Quality modes of the multigrid sparkle (docs/quality.md), beside the paper's sparkle.glsl
// (whose cell and flake functions, uniforms and noise helpers it uses):
//   QUALITY_FOOTPRINT: each (level, seed, instance) term is alpha' X + (1 - alpha') E, X the
//     paper's flake intensity, E its expected value over the pixel footprint (a table
//     computed on the CPU, usdsparkle/core/footprint.py; an instance's E is summed over its
//     seeds before the clamp at 0), alpha' the point-sample weight
//     from the footprint area in cells; X (its noise and cell) is not evaluated where
//     alpha' = 0 and QUALITY_SKIP_ZERO_WEIGHT is 1 (always, but for the bench's measure of
//     what the skip saves): alpha' X is then 0 exactly, so the skip changes no pixel. The
//     skipped instances leave a loop early (spLevel), which llvmpipe does jump over.
//   QUALITY_SMOOTHLOD: levels z0 = floor(x) and z0 + 1 blended by w = fract(x),
//     x = log2(0.3 dist + 3) / log2 1.3, instead of eq 2's floor alone.
// Value macros (literals, or uniforms in the uber shader): QUALITY_FOOTPRINT, QUALITY_SMOOTHLOD,
// QUALITY_HARMONICS (how many harmonics of the layer-mean table are not 0).
// QUALITY_TERM_PROBE (measurement only, 0 in every render: 1 or 2 makes spTermProbe, whose
// factors surface.frag.glsl then writes to the AOV targets in place of the AOVs).
// The constants are those of footprint.py (tests/test_quality.py checks they agree).
#include "common.glsl"
#include "sparkle.glsl"

#define SP_C_NODES 17
#define SP_HARMONICS 6
#define SP_SIGMA_MAX 1024.0
#define SP_C_MIN 0.0625
#define SP_KAPPA 1.0
#define SP_AREA_MIN 1e-30
#define SP_ALPHA_LO 0.3
#define SP_ALPHA_HI 0.4
#define SP_COEFS (1 + 2 * SP_HARMONICS)

// Layer mean H(h; c) / peak as Fourier rows [M, a_1, b_1, .., a_6, b_6] at c = i / 16
// (footprint.fourier_table), 17 x 13 row-major. Harmonics above QUALITY_HARMONICS are 0 in
// the table (footprint.harmonic_count, a literal of the variant): the loops stop there.
uniform float u_spLayerFourier[SP_C_NODES * SP_COEFS];

// The complex product a b of a = a.x + i a.y and b (the harmonics' angle-addition recurrences).
vec2 spComplexMul(vec2 a, vec2 b) { return vec2(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x); }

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

// The seeds' share of the layer-mean harmonics of level z: sum over seeds of
// e^(2 pi i n v_s) for n = 1 .. QUALITY_HARMONICS, v_s the seed's view term on `axis`. The
// grid position on that axis is k P_a + v_s, so harmonic n of seed s is
// e^(2 pi i n k P_a) e^(2 pi i n v_s): an instance sums its seeds' expected values with one
// sincos of its own (spInstanceExpected), not one per seed.
void spSeedPhases(vec3 viewTerms[SEED_COUNT_MAX], int axis, out vec2 phases[SP_HARMONICS]) {
    for (int n = 0; n < SP_HARMONICS; ++n) phases[n] = vec2(0.0);
    int s = 0;
    if (SEED_COUNT > 0) do {
        float angle = 2.0 * PI * fract(viewTerms[s][axis]);
        vec2 e1 = vec2(cos(angle), sin(angle));
        vec2 en = e1;
        for (int n = 0; n < QUALITY_HARMONICS; ++n) {
            phases[n] += en;
            en = spComplexMul(en, e1);
        }
    } while (++s < SEED_COUNT);
}

// (1 - alpha') E summed over the seeds of one instance: peak max(0, seeds M + sum_n
// sinc(n sigma) (a_n Re + b_n Im)(e^(2 pi i n k P_a) phases_n)), harmonics and the sinc's
// sin(n pi sigma) by angle-addition recurrences.
float spInstanceExpected(SparklePoint sp, SparkleGrid grid, float alpha, float sigma, int axis,
                         float coef[SP_COEFS], vec2 phases[SP_HARMONICS]) {
    float h;
#if WITH_WORLD_SPACE
    if (SPACE_WORLD != 0) h = float(fract(grid.kD * sp.Pw[axis]));
    else
#endif
    h = fract(grid.k * sp.P[axis]);
    float angle = 2.0 * PI * h;
    vec2 e1 = vec2(cos(angle), sin(angle));
    vec2 en = e1;
    float px = PI * sigma;
    vec2 r1 = vec2(cos(px), sin(px));
    vec2 rn = r1;
    float mean = float(SEED_COUNT) * coef[0];
    for (int n = 0; n < QUALITY_HARMONICS; ++n) {
        float npx = float(n + 1) * px;
        float boxed = npx < 1e-4 ? 1.0 : rn.y / npx;
        vec2 w = spComplexMul(en, phases[n]);
        mean += boxed * (coef[2 * n + 1] * w.x + coef[2 * n + 2] * w.y);
        en = spComplexMul(en, e1);
        rn = spComplexMul(rn, r1);
    }
    return (1.0 - alpha) * u_spPeak * max(mean, 0.0);
}

// Instances gBegin .. gEnd - 1 of level z, each adding its seeds' (1 - alpha') E, then (with
// flakes) alpha' X of each seed, to `total`. withFlakes false: E alone, for instances at
// alpha' = 0 (no cell, no noise). do-while loops, as sparkleIntensity's: on llvmpipe a for
// loop runs one more masked pass of its body, and a loop ends once no lane is left in it,
// whereas an `if` runs its block under a mask even when no lane takes it.
void spInstances(inout vec3 total, int gBegin, int gEnd, bool withFlakes, int z,
                 SparklePoint sp, vec3 viewTerms[SEED_COUNT_MAX], float tenZeta, float cosV,
                 int axis, float sqrtArea, float spread, float coef[SP_COEFS],
                 vec2 phases[SP_HARMONICS]) {
    if (gBegin >= gEnd || SEED_COUNT <= 0) return;
    int g = gBegin;
    do {
        SparkleGrid grid = sparkleGrid(g, z, tenZeta);
        float alpha = spInstanceWeight(grid, sqrtArea, cosV);
        if (QUALITY_FOOTPRINT != 0 && alpha < 1.0) {
            float sigma = min(min(abs(grid.k), 1e18) * spread, SP_SIGMA_MAX);
            total += vec3(spInstanceExpected(sp, grid, alpha, sigma, axis, coef, phases));
        }
        if (withFlakes && !(QUALITY_SKIP_ZERO_WEIGHT != 0 && alpha <= 0.0)) {
            int s = 0;
            do {
                total += alpha * sparkleCellFlake(sp, sparkleCell(sp, grid, viewTerms[s]), s,
                                                  grid.inst);
            } while (++s < SEED_COUNT);
        }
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
    vec2 phases[SP_HARMONICS];
    spSeedPhases(viewTerms, axis, phases);
    int live = GRID_COUNT;
    if (QUALITY_FOOTPRINT != 0 && QUALITY_SKIP_ZERO_WEIGHT != 0) {
        live = 0;
        for (int g = 0; g < GRID_COUNT; ++g)
            if (!(spInstanceWeight(sparkleGrid(g, z, tenZeta), sqrtArea, cosV) <= 0.0))
                live = g + 1;
    }
    spInstances(total, 0, live, true, z, sp, viewTerms, tenZeta, cosV, axis, sqrtArea,
                spread, coef, phases);
    if (QUALITY_FOOTPRINT != 0 && QUALITY_SKIP_ZERO_WEIGHT != 0)
        spInstances(total, live, GRID_COUNT, false, z, sp, viewTerms, tenZeta, cosV, axis,
                    sqrtArea, spread, coef, phases);
    return total;
}

// The level z0 of a sample at `dist` (eq 2's x) and, with QUALITY_SMOOTHLOD, the weight wUp
// of level z0 + 1 (the last level's: z0 + 1 takes it all); 0 without it.
void spLevels(float dist, out int z0, out float wUp) {
    float x = log2(0.3 * dist + 3.0) / 0.37851162325;
    float zf = floor(x);
    z0 = clamp(int(zf), 0, SPARKLE_LEVELS - 1);
    wUp = 0.0;
    if (QUALITY_SMOOTHLOD != 0) {
        wUp = x - zf;
        if (z0 > SPARKLE_LEVELS - 2) { z0 = SPARKLE_LEVELS - 2; wUp = 1.0; }
    }
}

// I_total of a quality mode. Arguments as sparkleIntensity, plus the footprint axes
// dPdx, dPdy: fine screen derivatives of the sparkle-space position (object P, or rel).
vec3 sparkleIntensityQuality(vec3 P, vec3 viewDir, vec3 N, vec3 rel, float dist,
                             vec3 dPdx, vec3 dPdy) {
    int z0;
    float wUp;
    spLevels(dist, z0, wUp);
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
        for (int n = 0; n < 1 + 2 * QUALITY_HARMONICS; ++n)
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

#if QUALITY_TERM_PROBE
// Measurement only (usdsparkle/bench/quantum_skip.py; docs/quality.md, "The quantisation
// skip"): what bounds each term alpha' X of level z0 before its noise runs. Term (g, s) adds
// at most alpha'_g cell[g][s] peak (1 + colorVariation) fade to I_total: cell = max over the
// jitter of ((tau - delta) / tau)^falloff for the seed's cell (the segment flakeOutOfReach
// tests; the jitter 0.5 without jitter), stored as -1 - cell where the noise does not run.
struct SpTermProbe {
    vec3 alpha;       // alpha' of instances g = 0, 1, 2 at level z0 (0 past GRID_COUNT)
    float wUp;        // the smooth LOD's weight of level z0 + 1
    vec3 alphaUp;     // alpha' at level z0 + 1
    vec3 cell[3];     // cell[g][s], s = 0, 1, 2 (-2 past GRID_COUNT or SEED_COUNT)
};

SpTermProbe spTermProbe(vec3 P, vec3 viewDir, vec3 N, vec3 rel, float dist, vec3 dPdx,
                        vec3 dPdy) {
    SpTermProbe probe;
    int z0;
    spLevels(dist, z0, probe.wUp);  // sparkleIntensityQuality's levels
    int z1 = min(z0 + 1, SPARKLE_LEVELS - 1);
    SparklePoint sp = sparklePoint(P, viewDir, N, rel);
    float cosV = STRETCH != 0 ? abs(dot(viewDir, N)) : 1.0;
    float sqrtArea = sqrt(min(length(cross(dPdx, dPdy)), 1e30));
    vec3 viewTerms[SEED_COUNT_MAX];
    float tenZeta = sparkleViewTerms(z0, viewDir, viewTerms);
    vec3 upTerms[SEED_COUNT_MAX];
    float tenZetaUp = sparkleViewTerms(z1, viewDir, upTerms);
    vec3 jitterDir = flakeJitterDir(sp.t, sp.tScaled);  // sparklePoint's (WITH_NOISE only)
    float jitterDirInv = 1.0 / max(dot(jitterDir, jitterDir), 1e-30);
    float skipBeyond = flakeSkipBeyond();  // sparklePoint's
    probe.alpha = vec3(0.0);
    probe.alphaUp = vec3(0.0);
    for (int g = 0; g < 3; ++g) {
        probe.cell[g] = vec3(-2.0);
        if (g >= GRID_COUNT) continue;
        SparkleGrid grid = sparkleGrid(g, z0, tenZeta);
        probe.alpha[g] = spInstanceWeight(grid, sqrtArea, cosV);
        probe.alphaUp[g] = spInstanceWeight(sparkleGrid(g, z1, tenZetaUp), sqrtArea, cosV);
        for (int s = 0; s < min(SEED_COUNT, 3); ++s) {
            SparkleCell cell = sparkleCell(sp, grid, viewTerms[s]);
            float delta = flakeNearestDelta(cell.frac, sp.t, sp.tScaled, jitterDir, jitterDirInv,
                                            JITTER != 0);
            float bound = delta < u_spTau ? flakeProfile(delta) : 0.0;
            bool noise = JITTER != 0 && WITH_NOISE != 0 && !(delta > skipBeyond);
            probe.cell[g][s] = noise ? bound : -1.0 - bound;
        }
    }
    return probe;
}
#endif
