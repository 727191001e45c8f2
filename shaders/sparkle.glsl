// The multi-grid sparkle model (shared/docs/sparkle-model.md, canonical reading) with the
// additions of docs/model.md (colour variation, distance fade, size/falloff/peak).
// I_total depends on P, C and N only: it is computed once per pixel and reused for every light.
//
// Value macros (literals in a specialised variant, uniforms in the uber shader):
//   GRID_COUNT, SEED_COUNT, ANISOTROPIC, JITTER, COLOR_VARIATION, FADE, SPACE_WORLD,
//   STRETCH (eq 8's grazing stretch on), WANG_VIEW (wang2016's view term p_v normalize(v),
//   without the per-seed r_s of eq 4, as Wang & Bowles have it).
// Block switches (always literals): WITH_NOISE, WITH_COLOR_VARIATION, WITH_WORLD_SPACE.
#include "common.glsl"
#if WITH_COLOR_VARIATION
#include "pcg.glsl"
#endif
#if WITH_NOISE
#if NOISE_TEXTURE
#include "noise_texture.glsl"
#else
#include "perlin.glsl"
#endif
#endif

#define SPARKLE_MAX_SEEDS 16
#if UBER
#define SEED_COUNT_MAX SPARKLE_MAX_SEEDS
#else
#define SEED_COUNT_MAX (SEED_COUNT > 0 ? SEED_COUNT : 1)
#endif
#define SPARKLE_LEVELS 96          // levels z = 0 .. 95 cover camera distances up to ~1e10 m

// SPARKLE_PARAMETER is `uniform` here; the MaterialX node build (mtlx/sparkle_bsdf.glsl)
// defines it empty, making these globals that its node inputs fill.
#ifndef SPARKLE_PARAMETER
#define SPARKLE_PARAMETER uniform
#endif
#ifndef SPARKLE_POW13_TABLE
#define SPARKLE_POW13_TABLE 1
#endif
SPARKLE_PARAMETER float u_spScale;           // p_s
SPARKLE_PARAMETER float u_spViewInfluence;   // p_v
SPARKLE_PARAMETER float u_spJitter;          // p_n
SPARKLE_PARAMETER float u_spNoiseRatio;      // p_d / p_s
SPARKLE_PARAMETER float u_spTau;             // size * p_s^2 / 75000
SPARKLE_PARAMETER float u_spPeak;
SPARKLE_PARAMETER float u_spFalloff;
SPARKLE_PARAMETER float u_spColorVariation;
SPARKLE_PARAMETER float u_spFadeDistance;
SPARKLE_PARAMETER vec3 u_spRs[SPARKLE_MAX_SEEDS];    // r_s = pcg3d(seed, s, 0) / 2^32 - 0.5 (CPU)
SPARKLE_PARAMETER uint u_spSeed;
#if SPARKLE_POW13_TABLE
SPARKLE_PARAMETER float u_spPow13[SPARKLE_LEVELS];   // 1.3^z, computed in float64 on the CPU
float sparklePow13(int z) { return u_spPow13[z]; }
#else
float sparklePow13(int z) { return pow(1.3, float(z)); }  // the MaterialX node: no CPU table
#endif
// Ward (eq 11), log-space: log k_s (-1e4 for k_s = 0), 1/a_x, 1/a_y, log(4 pi a_x a_y).
SPARKLE_PARAMETER float u_spLogKs;
SPARKLE_PARAMETER float u_spInvAx;
SPARKLE_PARAMETER float u_spInvAy;
SPARKLE_PARAMETER float u_spLog4PiAxAy;

#if WITH_WORLD_SPACE
// World sparkle space: the grid coordinate k * P_world needs more digits than float32 has
// 1e4-1e5 m from the origin, so P_world = C + (P - C) and the grid arithmetic run in float64
// (GLSL 4.00 doubles) for the few operations that need them.
uniform dvec3 u_cameraWorld;
uniform double u_spScaleD;
uniform double u_spNoiseRatioD;
uniform dvec3 u_spRsD[SPARKLE_MAX_SEEDS];
uniform double u_spPow13D[SPARKLE_LEVELS];
#endif

// Ward anisotropic specular of eq 11 for one light direction L, evaluated in log space:
//   log s = (log k_s + log NL - log max(NV, SPARKLE_NV_MIN)) / 2 + log NL - log(4 pi a_x a_y)
//           - 2 (t1^2 + t2^2) / max(1 + H.N, 1e-6)
// so beta's overflow and gamma's underflow at tiny roughness cancel before exp. The guards are
// those of usdsparkle/reference/ward.py and docs/model.md: alpha uses max(N.V, 1e-4), log s is
// capped at SPARKLE_LOG_S_MAX (s <= e^40 = 2.4e17, far from float32's 3.4e38 after the flake
// sum and the irradiance multiply it), and s = 0 when N.L <= 0 or N.V <= 0.
#define SPARKLE_NV_MIN 1e-4
#define SPARKLE_LOG_S_MAX 40.0
float sparkleWard(vec3 N, vec3 T, vec3 B, vec3 V, vec3 L) {
    float NL = dot(N, L);
    float NV = dot(N, V);
    if (NL <= 0.0 || NV <= 0.0) return 0.0;
    vec3 H = safeNormalize(L + V, N);
    float HN = dot(H, N);
    float e;
    if (ANISOTROPIC != 0) {
        float t1 = dot(H, T) * u_spInvAx;
        float t2 = dot(H, B) * u_spInvAy;
        e = t1 * t1 + t2 * t2;
    } else {
        // (H.T)^2 + (H.B)^2 = |H x N|^2: the cross product keeps the tangential part that
        // 1 - (H.N)^2 would round away in float32 (|H x N| < 2.4e-4 is 0 there), which decides
        // the lobe at roughness 1e-6.
        vec3 c = cross(H, N);
        e = dot(c, c) * (u_spInvAx * u_spInvAx);
    }
    float logS = 0.5 * (u_spLogKs + log(NL) - log(max(NV, SPARKLE_NV_MIN))) + log(NL)
                 - u_spLog4PiAxAy - 2.0 * e / max(1.0 + HN, 1e-6);
    return exp(min(logS, SPARKLE_LOG_S_MAX));
}

// Error-free float32 products (Veltkamp split, Dekker): a = hi + lo with 12-bit halves, so
// each partial product hi*hi, hi*lo, ... is exact in float32. `precise` keeps the compiler
// from contracting or reassociating the split (fma() is not reliably fused on every driver).
void splitFloat(vec3 a, out vec3 hi, out vec3 lo) {
    precise vec3 c = 4097.0 * a;
    precise vec3 h = c - (c - a);
    precise vec3 l = a - h;
    hi = h;
    lo = l;
}

// (a * b) mod m of the exact product of float32 vectors, for m a power of two.
vec3 productMod(vec3 a, vec3 b, float m) {
    vec3 ah, al, bh, bl;
    splitFloat(a, ah, al);
    splitFloat(b, bh, bl);
    precise vec3 p0 = ah * bh;
    precise vec3 p1 = ah * bl;
    precise vec3 p2 = al * bh;
    precise vec3 p3 = al * bl;
    precise vec3 sum = (p0 - m * floor(p0 / m)) + (p1 - m * floor(p1 / m))
                     + (p2 - m * floor(p2 / m)) + (p3 - m * floor(p3 / m));
    return sum - m * floor(sum / m);
}

// Noise coordinate q = a * c (eq 7, a = (p_d / p_s) r_s, c = floor(p)) reduced mod 256,
// Perlin's period. A plain float32 product keeps no fractional digits once |q| > 2^24
// (noiseDensity / scale huge): it would be integer-valued, where the noise is 0, and pin every
// flake's jitter. The exact product keeps them.
vec3 noiseCoordMod256(vec3 a, vec3 c) {
    vec3 q = a * c;
    // Below 2^16 the plain product keeps 7 fractional bits or more: take it, skip the cost.
    return all(lessThan(abs(q), vec3(65536.0))) ? q : productMod(a, c, 256.0);
}

// fract(p_n * eta) of the exact product; p_n up to 2^14 leaves the plain product 10 bits of
// fraction, above it float32 rounds p_n eta to whole numbers (to multiples of 8 at 1e8).
float jitterFraction(float jitter, float eta) {
    return jitter <= 16384.0 ? fract(jitter * eta)
                             : productMod(vec3(jitter), vec3(eta), 1.0).x;
}

// The squared distance beyond which flakeOutOfReach skips a cell's noise: tau with a margin
// that keeps the skip exact against float rounding (only clear misses skip).
float flakeSkipBeyond() {
    return u_spTau * (1.0 + 1e-3) + 1e-4;
}

// rho((1,1,1)) under eq 8's stretch (t, tScaled): the direction the jitter moves rho along.
vec3 flakeJitterDir(vec3 t, vec3 tScaled) {
    return vec3(1.0) + (t.x + t.y + t.z) * tScaled;
}

// The smallest rho.rho of this cell's flake: rho(j) moves along the fixed direction jitterDir
// as the jitter j/2 runs over [0, 0.5], so the nearest point of that segment to the cell
// centre decides (`jitter` false: the one point j = 0.25, the flake of jitter 0.5).
float flakeNearestDelta(vec3 cellFrac, vec3 t, vec3 tScaled, vec3 jitterDir,
                        float jitterDirInv, bool jitter) {
    vec3 a = cellFrac - 0.75;
    vec3 A = a + dot(a, t) * tScaled;
    float j = jitter ? clamp(-dot(A, jitterDir) * jitterDirInv, 0.0, 0.5) : 0.25;
    vec3 nearest = A + j * jitterDir;
    return dot(nearest, nearest);
}

#if WITH_NOISE
// True when no jitter in [0, 1) can bring this cell's flake onto the sample (its nearest
// point, flakeNearestDelta, is beyond skipBeyond). Lets the caller skip the noise on sure
// misses.
bool flakeOutOfReach(vec3 cellFrac, vec3 t, vec3 tScaled, vec3 jitterDir, float jitterDirInv,
                     float skipBeyond) {
    return flakeNearestDelta(cellFrac, t, tScaled, jitterDir, jitterDirInv, true) > skipBeyond;
}
#endif

// The flake profile ((tau - delta) / tau)^falloff at rho.rho = delta < tau (eqs 9-10, I / peak):
// flakeTerm's, and the quantisation study's bound of a cell (sparkle_quality.glsl).
float flakeProfile(float delta) {
    return pow((u_spTau - delta) / u_spTau, u_spFalloff);
}

// One flake's intensity with its colour tint (eqs 6, 8-10 and docs/model.md): `cellFrac` is
// fract(p), `jitter` the fraction of eq 6, `t`/`tScaled` the grazing stretch of eq 8.
vec3 flakeTerm(vec3 cellFrac, float jitter, vec3 t, vec3 tScaled, uvec3 cellHash, int s,
               int inst) {
    vec3 dp = cellFrac + 0.5 * jitter - 0.75;
    vec3 rho = dp + dot(dp, t) * tScaled;
    float delta = dot(rho, rho);
    if (delta >= u_spTau) return vec3(0.0);
    float I = u_spPeak * flakeProfile(delta);
    vec3 tint = vec3(1.0);
#if WITH_COLOR_VARIATION
    if (COLOR_VARIATION != 0) {
        uvec3 h = pcg3d(cellHash + uvec3(1013u * uint(s), 7919u * uint(inst + 1), u_spSeed));
        tint = mix(vec3(1.0), 2.0 * (vec3(h) / 4294967296.0), u_spColorVariation);
    }
#endif
    return I * tint;
}

// The one sparkle cell computation, shared by the paper's sparkleIntensity below and the
// quality modes (sparkle_quality.glsl): the sample's frame, a level's view terms, a grid
// instance's scale, the cell of eq 4 and its flake (eqs 5-10).

// What every level, grid instance and seed of one sample shares: its position, the grazing
// stretch of eq 8 and the noise skip's jitter segment.
struct SparklePoint {
    vec3 P;               // position in sparkle space (object space; unused in world space)
#if WITH_WORLD_SPACE
    dvec3 Pw;             // world position in float64: C + (P - C)
#endif
    vec3 t;               // viewDir - (V.N) N
    vec3 tScaled;         // (|V.N| - 1) t / (t.t): rho = dp + (dp.t) tScaled (eq 8)
#if WITH_NOISE
    vec3 jitterDir;       // rho((1,1,1)): the jitter moves rho along it (flakeOutOfReach)
    float jitterDirInv;
    float skipBeyond;
#endif
};

SparklePoint sparklePoint(vec3 P, vec3 viewDir, vec3 N, vec3 rel) {
    SparklePoint sp;
    sp.P = P;
#if WITH_WORLD_SPACE
    sp.Pw = u_cameraWorld + dvec3(rel);
#endif
    float VN = dot(viewDir, N);
    sp.t = viewDir - VN * N;
    float tt = dot(sp.t, sp.t);
    sp.tScaled = (STRETCH != 0 && tt > 1e-12) ? sp.t * ((abs(VN) - 1.0) / tt) : vec3(0.0);
#if WITH_NOISE
    // The jitter moves dp along (1,1,1) by j = jitter / 2 in [0, 0.5], so rho(j) = A + j D with
    // D = rho((1,1,1)) fixed per pixel: a sample whose whole segment j in [0, 0.5] stays
    // outside the flake radius gets no flake whatever the noise says, and skips the noise.
    // The margin keeps the skip exact against float rounding (only clear misses skip).
    sp.jitterDir = flakeJitterDir(sp.t, sp.tScaled);
    sp.jitterDirInv = 1.0 / max(dot(sp.jitterDir, sp.jitterDir), 1e-30);
    sp.skipBeyond = flakeSkipBeyond();
#endif
    return sp;
}

// Level z's 10 zeta = 1.3^z - 2 (eq 2), and the view term of eq 4 of each seed: it depends on
// the seed only, not on the grid instance (0 when |v + r_s| = 0).
float sparkleViewTerms(int z, vec3 viewDir, out vec3 viewTerms[SEED_COUNT_MAX]) {
    float tenZeta = sparklePow13(z) - 2.0;
    // Remapped view vector (eq 3).
    vec3 v = (0.1 * tenZeta) * viewDir;
    v = sign(v) * fract(abs(v));
    for (int s = 0; s < SEED_COUNT; ++s) {
        vec3 w = WANG_VIEW != 0 ? v : v + u_spRs[s];
        float ww = dot(w, w);
        viewTerms[s] = ww > 1e-30 ? u_spViewInfluence * w * inversesqrt(ww) : vec3(0.0);
    }
    return tenZeta;
}

// Grid instance g of level z: its offset inst in the order 0, -1, +1 and its frequency
// k_i = p_s l_i = p_s (1.2 + 5 i) / (1.3^z - 2).
struct SparkleGrid {
    int inst;
    float k;
#if WITH_WORLD_SPACE
    double kD;
#endif
};

SparkleGrid sparkleGrid(int g, int z, float tenZeta) {
    SparkleGrid grid;
    grid.inst = g == 0 ? 0 : (g == 1 ? -1 : 1);
    grid.k = u_spScale * (1.2 + 5.0 * float(grid.inst)) / tenZeta;
#if WITH_WORLD_SPACE
    grid.kD = u_spScaleD * (1.2LF + 5.0LF * double(grid.inst)) / (u_spPow13D[z] - 2.0LF);
#endif
    return grid;
}

// The cell of the grid position p = k P + viewTerm (eq 4).
struct SparkleCell {
    vec3 frac;            // fract(p)
    vec3 c;               // floor(p), object space
#if WITH_WORLD_SPACE
    dvec3 cD;             // floor(p) in float64, world space
#endif
};

SparkleCell sparkleCell(SparklePoint sp, SparkleGrid grid, vec3 viewTerm) {
    SparkleCell cell;
#if WITH_WORLD_SPACE
    if (SPACE_WORLD != 0) {
        dvec3 p = grid.kD * sp.Pw + dvec3(viewTerm);
        cell.cD = floor(p);
        cell.frac = vec3(p - cell.cD);
    } else
#endif
    {
        vec3 p = grid.k * sp.P + viewTerm;
        cell.c = floor(p);
        cell.frac = p - cell.c;
    }
    return cell;
}

// The flake of seed s's cell: its noise jitter (eqs 5-7, along (1,1,1) only) and its intensity
// with its tint (flakeTerm). A sure miss whatever the jitter is 0 without the noise.
vec3 sparkleCellFlake(SparklePoint sp, SparkleCell cell, int s, int inst) {
    vec3 q;
    uvec3 cellHash;
#if WITH_WORLD_SPACE
    if (SPACE_WORLD != 0) {
        // Noise period 256 (and 16 for the noise texture): reduce before float32.
        q = vec3(mod(u_spNoiseRatioD * cell.cD * u_spRsD[s], 256.0LF));
        cellHash = uvec3(mod(cell.cD, 65536.0LF));
    } else
#endif
    {
        q = noiseCoordMod256(u_spNoiseRatio * u_spRs[s], cell.c);
        cellHash = uvec3(ivec3(cell.c - 65536.0 * floor(cell.c / 65536.0)));
    }
    // Without noise fract(0 + 0.5) = 0.5.
    float jitter = 0.5;
#if WITH_NOISE
    if (JITTER != 0) {
        if (flakeOutOfReach(cell.frac, sp.t, sp.tScaled, sp.jitterDir, sp.jitterDirInv,
                            sp.skipBeyond))
            return vec3(0.0);
        // fract(p_n eta + 0.5) of the exact product: float32 rounds p_n eta to a
        // multiple of 8 at p_n = 1e8, which would pin the jitter to 0.5.
        jitter = fract(jitterFraction(u_spJitter, perlin3(q)) + 0.5);
    }
#endif
    return flakeTerm(cell.frac, jitter, sp.t, sp.tScaled, cellHash, s, inst);
}

// I_total (RGB when colour variation is on) at a point of the sparkle space.
//   P:       position in sparkle space (object space; unused in world space)
//   viewDir: (P - C) / |P - C| in sparkle space;  N: unit normal in sparkle space
//   rel:     P - C in world space (metres), dist = |rel|
vec3 sparkleIntensity(vec3 P, vec3 viewDir, vec3 N, vec3 rel, float dist) {
    // Level (eq 2).
    int z = clamp(int(floor(log2(0.3 * dist + 3.0) / 0.37851162325)), 0, SPARKLE_LEVELS - 1);
    SparklePoint sp = sparklePoint(P, viewDir, N, rel);
    vec3 viewTerms[SEED_COUNT_MAX];
    float tenZeta = sparkleViewTerms(z, viewDir, viewTerms);
    vec3 total = vec3(0.0);
    // do-while, not for: llvmpipe runs a for loop's body once more, under an all-off mask,
    // before it sees that no lane is left (the exit test comes after a full pass), so a
    // for over 3 instances x 3 seeds cost 4 x 4 bodies. The same sums in the same order.
    int g = 0;
    if (GRID_COUNT > 0) do {
        SparkleGrid grid = sparkleGrid(g, z, tenZeta);
        int s = 0;
        if (SEED_COUNT > 0) do {
            total += sparkleCellFlake(sp, sparkleCell(sp, grid, viewTerms[s]), s, grid.inst);
        } while (++s < SEED_COUNT);
    } while (++g < GRID_COUNT);
    if (FADE != 0) total *= exp2(-dist / u_spFadeDistance);
    return total;
}
