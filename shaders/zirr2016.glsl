// Zirr & Kaplanyan 2016, "Real-time rendering of procedural multiscale materials" (I3D), as
// docs/methods.md reads it: a biscale NDF (microdetail orientations ~ Beckmann(roughnessX/Y),
// each detail a Beckmann micro-lobe of roughness alpha_mu) evaluated stochastically: per patch
// of the multiscale lattice and per half-vector bin, a Poisson / normal count of the details
// that reflect. The float64 twin is usdsparkle/reference/zirr2016.py.
// Needs: pcg.glsl, hashrand.glsl, patches.glsl, common.glsl.

#define ZIRR_POISSON_BELOW 6.0     // Poisson inverse CDF below this mean, normal above
#define ZIRR_POISSON_TERMS 24
#define ZIRR_Q 0.9                 // probabilities quantised to powers of 0.9
#define ZIRR_LOG_Q -0.105360515658
#define ZIRR_INV_LOG_Q -9.49122158102

uniform float u_zrLogDensity;      // ln(microdetails per m^2)
uniform float u_zrVariation;       // glint-size variation v (0: off)
uniform float u_zrDynamicRange;    // cap of X / (m N) at this times p (0: no cap)
uniform float u_zrMicroAlpha;      // alpha_mu
uniform float u_zrAx;              // alpha_t x = sqrt(roughnessX^2 + alpha_mu^2)
uniform float u_zrAy;
uniform float u_zrPeakRatio;       // alpha_mu^2 / (alpha_t x alpha_t y): max of p
uniform float u_zrInvPeakArea;     // 1 / (pi alpha_mu^2): a detail's slope-space peak

struct ZirrPixel {
    PatchSet patches;
    float count[PATCH_SLOTS];      // N: microdetails of the patch
};

ZirrPixel zirrSetup(vec2 st, vec2 dsx, vec2 dsy) {
    ZirrPixel zp;
    zp.patches = patchSetup(st, dsx, dsy, 1u);
    for (int s = 0; s < PATCH_SLOTS; ++s)
        zp.count[s] = exp(clamp(zp.patches.logArea[s] + u_zrLogDensity, -80.0, 80.0));
    return zp;
}

// Reflecting details of a patch: ~ Poisson(lambda) (inverse CDF at u) for small lambda, else
// the normal approximation; at most max(N, 1).
float zirrCount(float lambda, float u, float g, float cap) {
    float k = 0.0;
    if (lambda < ZIRR_POISSON_BELOW) {
        float term = exp(-lambda);
        float cdf = term;
        for (int i = 1; i <= ZIRR_POISSON_TERMS; ++i) {
            if (u < cdf) break;
            term *= lambda / float(i);
            cdf += term;
            k = float(i);
        }
    } else {
        k = max(0.0, floor(lambda + sqrt(lambda) * g + 0.5));
    }
    return min(k, cap);
}

// The count at probability p, interpolated between the two neighbouring powers of 0.9 with
// the same random numbers (Zirr & Kaplanyan quantise p "for stability"): continuous in p, so
// a half vector that moves, or float32 rounding of p, no longer flips a count by one detail.
// E[X] = n p still (the count's mean is linear in lambda).
float zirrCountSmooth(float n, float p, float u, float g, float cap) {
    float k = floor(log(max(p, 1e-30)) * ZIRR_INV_LOG_Q);
    float pHi = exp(k * ZIRR_LOG_Q);          // 0.9^k >= p
    float pLo = pHi * ZIRR_Q;
    float t = clamp((p - pLo) / (pHi - pLo), 0.0, 1.0);
    return mix(zirrCount(n * pLo, u, g, cap), zirrCount(n * pHi, u, g, cap), t);
}

// (N.L) Vis D_glint of one delta light.
float zirrLight(ZirrPixel zp, vec3 N, vec3 T, vec3 B, vec3 V, vec3 L) {
    float NL, NV, hz;
    vec3 H;
    if (!patchLightGeometry(N, V, L, NL, NV, H, hz)) return 0.0;
    vec2 slope = vec2(dot(H, T), dot(H, B)) / hz;
    vec2 z = slope / vec2(u_zrAx, u_zrAy);
    float p = u_zrPeakRatio * exp(-dot(z, z));  // P(a detail reflects into h)
    vec2 bin0 = slope / u_zrMicroAlpha;
    float total = 0.0;
    for (int s = 0; s < PATCH_SLOTS; ++s) {
        float w = zp.patches.weight[s];
        if (w <= 0.0) continue;
        // Each patch's half-vector bins are jittered by its own phase (the authors' cones are
        // jittered per cell): one lattice for all patches made the contrast pulse.
        vec2 bin = bin0 + vec2(hashUnit24(zp.patches.hash[s].y), hashUnit24(zp.patches.hash[s].z));
        vec2 base = floor(bin);
        vec2 f = bin - base;
        ivec2 ib = ivec2(base);
        float n = zp.count[s];
        float sum = 0.0;
        for (int c = 0; c < 4; ++c) {
            int cx = c & 1, cy = c >> 1;
            float wc = (cx == 1 ? f.x : 1.0 - f.x) * (cy == 1 ? f.y : 1.0 - f.y);
            uvec3 h = pcg3d(uvec3(uvec2(ib + ivec2(cx, cy)), zp.patches.hash[s].x));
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
        total += w * sum;
    }
    float hz2 = hz * hz;
    float D = total * u_zrInvPeakArea / (hz2 * hz2);
    return beckmannShadowing(T, B, V, L, NV, NL, u_zrAx, u_zrAy) * D;
}
