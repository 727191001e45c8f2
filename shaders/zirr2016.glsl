// Zirr & Kaplanyan 2016, "Real-time rendering of procedural multiscale materials" (I3D), as
// docs/methods.md reads it: a biscale NDF (microdetail orientations ~ Beckmann(roughnessX/Y),
// each detail a Beckmann micro-lobe of roughness alpha_mu) evaluated stochastically: per patch
// of the multiscale lattice (sized by the footprint's short axis, marched along its long
// axis) and per half-vector cone of the paraboloid map, a binomial / normal count of the
// details that reflect. The float64 twin is usdsparkle/reference/zirr2016.py.
// Needs: pcg.glsl, hashrand.glsl, patches.glsl, common.glsl.

#define ZIRR_POISSON_BELOW 6.0     // Poisson inverse CDF below this mean, normal above
#define ZIRR_POISSON_TERMS 24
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

// Binomial(n, p) by its inverse CDF at u, n a whole number < ZIRR_POISSON_TERMS.
float zirrBinomialSmall(float n, float p, float u) {
    float term = exp(n * zirrLog1m(p));
    float cdf = term;
    float odds = p / (1.0 - p);
    float k = 0.0;
    for (int i = 1; i <= ZIRR_POISSON_TERMS; ++i) {
        if (u < cdf || float(i) > n) break;
        term *= (n - float(i) + 1.0) / float(i) * odds;
        cdf += term;
        k = float(i);
    }
    return k;
}

// Reflecting details of a patch bin among n, each with probability p (p <= 1 - 1e-6):
// ~ Binomial(n, p) by its inverse CDF at u while n p < ZIRR_POISSON_BELOW (below
// ZIRR_POISSON_TERMS details the two whole numbers around n, blended by the fraction of n, so
// that the mean is n p exactly), else the normal approximation floor(n p + sqrt(n p (1 - p)) g
// + 1/2) >= 0; at most `cap`.
float zirrCount(float n, float p, float u, float g, float cap) {
    float lambda = n * p;
    float k;
    if (lambda < ZIRR_POISSON_BELOW) {
        if (n < float(ZIRR_POISSON_TERMS)) {
            float n0 = floor(n);
            float k0 = zirrBinomialSmall(n0, p, u);
            k = n > n0 ? mix(k0, zirrBinomialSmall(n0 + 1.0, p, u), n - n0) : k0;
        } else {
            float term = exp(n * zirrLog1m(p));
            float cdf = term;
            float odds = p / (1.0 - p);
            k = 0.0;
            for (int i = 1; i <= ZIRR_POISSON_TERMS; ++i) {
                if (u < cdf) break;
                term *= (n - float(i) + 1.0) / float(i) * odds;
                cdf += term;
                k = float(i);
            }
        }
    } else {
        k = max(0.0, floor(lambda + sqrt(lambda * (1.0 - p)) * g + 0.5));
    }
    return min(k, cap);
}

// The count at probability p, interpolated between the two neighbouring powers of 0.9 with
// the same random numbers (Zirr & Kaplanyan quantise p "for stability"): continuous in p, so
// a half vector that moves, or float32 rounding of p, no longer flips a count by one detail.
// E[X] = n p still (the count's mean is linear in p).
float zirrCountSmooth(float n, float p, float u, float g, float cap) {
    p = min(p, ZIRR_P_MAX);
    float k = floor(log(max(p, 1e-30)) * ZIRR_INV_LOG_Q);
    float pHi = min(exp(k * ZIRR_LOG_Q), ZIRR_P_MAX);  // 0.9^k >= p
    float pLo = exp(k * ZIRR_LOG_Q) * ZIRR_Q;
    float t = clamp((p - pLo) / (pHi - pLo), 0.0, 1.0);
    return mix(zirrCount(n, pLo, u, g, cap), zirrCount(n, pHi, u, g, cap), t);
}

// Sum over the bin corners of one patch (hash `ph`, n details) of w_c X / (m n).
float zirrPatchBins(uvec3 ph, float n, vec2 cone0, float p) {
    // Each patch's cones are jittered by its own phase (the authors jitter their cones per
    // cell): one lattice for all patches made the contrast pulse.
    vec2 bin = cone0 + vec2(hashUnit24(ph.y), hashUnit24(ph.z));
    vec2 base = floor(bin);
    vec2 f = bin - base;
    ivec2 ib = ivec2(base);
    float sum = 0.0;
    for (int c = 0; c < 4; ++c) {
        int cx = c & 1, cy = c >> 1;
        float wc = (cx == 1 ? f.x : 1.0 - f.x) * (cy == 1 ? f.y : 1.0 - f.y);
        uvec3 h = pcg3d(uvec3(uvec2(ib + ivec2(cx, cy)), ph.x));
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
        sum += wc * ratio;
    }
    return sum;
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
