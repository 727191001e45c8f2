// Zirr & Kaplanyan 2016, "Real-time rendering of procedural multiscale materials" (I3D), as
// docs/methods.md reads it: a biscale NDF (microdetail orientations ~ Beckmann(roughnessX/Y),
// each detail a Beckmann micro-lobe of roughness alpha_mu) evaluated stochastically: per patch
// of the multiscale lattice (sized by the footprint's short axis, marched along its long
// axis), at the half vector's nearest cone of the paraboloid map, a binomial / normal count of
// the details that reflect. The float64 twin is usdsparkle/reference/zirr2016.py.
#include "common.glsl"
#include "pcg.glsl"
#include "hashrand.glsl"
#include "patches.glsl"

#define ZIRR_POISSON_BELOW 6.0     // binomial inverse CDF below this mean, normal above
#define ZIRR_POISSON_TERMS 24      // at most this many details counted by the inverse CDF
#define ZIRR_Q 0.9                 // probabilities quantised to powers of 0.9
#define ZIRR_LOG_Q -0.105360515658
#define ZIRR_INV_LOG_Q -9.49122158102
#define ZIRR_P_MAX 0.999999        // p < 1 keeps the binomial's odds finite

uniform float u_zrLogDensity;      // ln(microdetails per m^2)
uniform float u_zrVariation;       // glint-size variation v (0: off)
uniform float u_zrDynamicRange;    // cap of X / (m N) at this times p (0: no cap)
uniform float u_zrAx;              // alpha_t x = sqrt(roughnessX^2 + alpha_mu^2)
uniform float u_zrAy;
uniform float u_zrPeakRatio;       // alpha_mu^2 / (alpha_t x alpha_t y): max of p
uniform float u_zrInvPeakArea;     // 1 / (pi alpha_mu^2): a detail's slope-space peak
uniform float u_zrCone;            // cone size on the paraboloid map: c mu + search cone

struct ZirrPixel {
    PatchFootprint fp;
};

ZirrPixel zirrSetup(vec2 st, vec2 dsx, vec2 dsy) {
    ZirrPixel zp;
    zp.fp = patchFootprint(st, dsx, dsy);
    return zp;
}

float zirrLog1m(float p) { return p < 1e-4 ? -p * (1.0 + 0.5 * p) : log(1.0 - p); }

// Binomial(N, p.x) and Binomial(N, p.y) (N a whole number, p < 1) by their inverse CDFs at the
// same u, in one loop (the authors compute their two quantised binomials together), at most
// ZIRR_POISSON_TERMS; `want` says which of the two are wanted.
vec2 zirrBinomialPair(float N, vec2 p, float u, bvec2 want) {
    vec2 term = exp(N * vec2(zirrLog1m(p.x), zirrLog1m(p.y)));
    vec2 cdf = term;
    vec2 odds = p / (1.0 - p);
    vec2 k = vec2(0.0);
    bvec2 going = bvec2(want.x && u >= cdf.x, want.y && u >= cdf.y);
    for (int i = 1; i <= ZIRR_POISSON_TERMS; ++i) {
        if (!any(going) || float(i) > N) break;
        term *= (N - float(i) + 1.0) / float(i) * odds;
        cdf += term;
        k = mix(k, vec2(float(i)), vec2(going));
        going = bvec2(going.x && u >= cdf.x, going.y && u >= cdf.y);
    }
    return k;
}

// The count at probability p of a bin of n details (p <= 1 - 1e-6), interpolated between the
// two neighbouring powers of 0.9 with the same random numbers (Zirr & Kaplanyan quantise p
// "for stability"): continuous in p, so a half vector that moves, or float32 rounding of p, no
// longer flips a count by one detail. At each power q: while n q < ZIRR_POISSON_BELOW,
// Binomial(ceil(n), q n / ceil(n)) (the authors' whole number of details with the same mean)
// by its inverse CDF at u; else the normal approximation floor(n q + sqrt(n q (1 - q)) g + 1/2)
// >= 0; at most `cap`. E[X] = n p (the count's mean is linear in p).
float zirrCountSmooth(float n, float p, float u, float g, float cap) {
    p = min(p, ZIRR_P_MAX);
    float k = floor(log(max(p, 1e-30)) * ZIRR_INV_LOG_Q);
    vec2 q = vec2(exp(k * ZIRR_LOG_Q) * ZIRR_Q, min(exp(k * ZIRR_LOG_Q), ZIRR_P_MAX));
    float t = clamp((p - q.x) / (q.y - q.x), 0.0, 1.0);
    vec2 lambda = n * q;
    bvec2 small = lessThan(lambda, vec2(ZIRR_POISSON_BELOW));
    float whole = max(ceil(n), 1.0);
    vec2 drawn = zirrBinomialPair(whole, q * (n / whole), u, small);
    vec2 normal = max(vec2(0.0), floor(lambda + sqrt(lambda * (1.0 - q)) * g + 0.5));
    vec2 counts = min(mix(normal, drawn, vec2(small)), vec2(cap));
    return mix(counts.x, counts.y, t);
}

// w_c X / (m n) of a patch (hash `ph`, n details) at the half vector's nearest cone.
float zirrPatchBins(uvec3 ph, float n, vec2 cone0, float p) {
    // The authors' nearest cone on the paraboloid map, its lattice jittered by the patch's
    // own phase: one lattice for all patches would re-draw every patch at once.
    vec2 bin = cone0 + vec2(hashUnit24(ph.y), hashUnit24(ph.z));
    uvec3 h = pcg3d(uvec3(uvec2(ivec2(floor(bin))), ph.x));
    // Glint-size variation (the authors' code): this bin's count multiplier m.
    float m = 1.0;
    if (u_zrVariation > 0.0) {
        uvec3 hm = pcg3d(h);
        m = 1.0 + u_zrVariation * 0.70710678118 * hashGaussian(hm.x, hm.y);
        if (m <= 0.0) m = fract(m) / (1.0 - m);
        m = max(m, 1e-12);
    }
    float expected = n * m;
    float drawn = max(expected, min(1.0, n));
    float ratio = zirrCountSmooth(drawn, p, hashUnit24(h.x), hashGaussian(h.y, h.z),
                                  max(drawn, 1.0)) / expected;
    if (u_zrDynamicRange > 0.0) ratio = min(ratio, u_zrDynamicRange * p);
    return ratio;
}

// (N.L) Vis D_glint of one delta light.
float zirrLight(ZirrPixel zp, vec3 N, vec3 T, vec3 B, vec3 V, vec3 L) {
    float NL, NV, hz;
    vec3 H;
    if (!patchLightGeometry(N, V, L, NL, NV, H, hz)) return 0.0;
    vec2 slope = vec2(dot(H, T), dot(H, B)) / hz;
    vec2 z = slope / vec2(u_zrAx, u_zrAy);
    float p = u_zrPeakRatio * exp(-dot(z, z));  // P(a detail reflects into h)
    // The half vector on the authors' paraboloid map, 0.75 h.xy / (1 + h.z), in cones of
    // mu + their search cone (usdsparkle.peers.uniforms.zirr_cone).
    vec2 cone0 = (0.75 / (1.0 + hz)) * vec2(dot(H, T), dot(H, B)) / u_zrCone;
    float total = 0.0;
    for (int l = 0; l < 2; ++l) {
        float level, wl, a, c, kMin;
        int count;
        patchLevel(zp.fp, l, level, wl, a, c, kMin, count);
        if (wl <= 0.0) continue;
        float n = exp(clamp(1.38629436112 * level + u_zrLogDensity, -80.0, 80.0));
        for (int j = -1; j < count; ++j) {
            vec2 q;
            float w;
            patchSample(zp.fp, level, wl, a, c, kMin, j, q, w);
            if (w <= 0.0) continue;
            for (int corner = 0; corner < 4; ++corner) {
                float wp;
                uvec3 ph;
                patchCorner(q, level, corner, 1u, wp, ph);
                if (wp <= 0.0) continue;
                total += w * wp * zirrPatchBins(ph, n, cone0, p);
            }
        }
    }
    float hz2 = hz * hz;
    float D = total * u_zrInvPeakArea / (hz2 * hz2);
    return beckmannShadowing(T, B, V, L, NV, NL, u_zrAx, u_zrAy) * D;
}
