// Deliot & Belcour 2023, "Real-Time Rendering of Glinty Appearances using Distributed Binomial
// Laws on Anisotropic Grids" (CGF 42(8)), as docs/methods.md reads it. The float64 twin is
// usdsparkle/reference/deliot2023.py (same steps, same pcg3d draws).
#include "common.glsl"
#include "pcg.glsl"
#include "hashrand.glsl"
#include "footprint.glsl"

#define DELIOT_GRIDS 4             // vertices of the (rotation, ratio, lod) tetrahedron
#define DELIOT_SLOTS 12            // 3 simplex vertices per grid
#define DELIOT_MAX_ANISOTROPY 16.0

uniform float u_dlScreenScale;     // s: screen-space glint scale
uniform float u_dlLogDensity;      // log microfacet density (per m^2 of a grid cell)
uniform float u_dlRoughness;       // r_m: microfacet roughness (slope-lattice spacing)
uniform float u_dlRandomization;   // std. dev. of the per-cell log density
uniform uint u_dlSeed;             // material seed
uniform float u_dlAx;              // GGX alpha along T (roughnessX, >= 1e-6)
uniform float u_dlAy;              // GGX alpha along B
uniform float u_dlDmaxOverR;       // D(n) / r_m = 1 / (pi a_x a_y r_m)

struct DeliotPixel {
    int count;                     // used vertex slots
    float bary[DELIOT_SLOTS];      // barycentric weight b
    float cells[DELIOT_SLOTS];     // N: microfacets of the vertex's cell
    float blended[DELIOT_SLOTS];   // N_b = W N
    uint seed[DELIOT_SLOTS];       // slope-lattice seed
    vec2 offset[DELIOT_SLOTS];     // the vertex's slope-lattice phase in [0, 1)^2
};

float dlLog1m(float p) { return p < 1e-4 ? -p * (1.0 + 0.5 * p) : log(1.0 - min(p, 1.0 - 1e-6)); }
float dlOneMinusExp(float x) { return x > -1e-4 ? -x * (1.0 + 0.5 * x) : 1.0 - exp(x); }

// The paper's tetrahedral interpolation over (rotation, ratio, lod): the 4 grids (lod level,
// ratio exponent e, rotation bin) and weights of a point (theta degrees in [0, 180), ratio in
// [1, 16], lod). The twin of tetra_grids in the reference, which documents the scheme.
void deliotTetraGrids(float theta, float ratio, float lod, out float level[DELIOT_GRIDS],
                      out float es[DELIOT_GRIDS], out float bins[DELIOT_GRIDS],
                      out float weight[DELIOT_GRIDS]) {
    float lod0 = floor(lod);
    float z = lod - lod0;
    float e0 = floor(log2(ratio));
    float y = clamp(ratio / exp2(e0) - 1.0, 0.0, 1.0);
    bool iso = e0 == 0.0;
    float rho0 = exp2(e0);
    float tb = theta / (iso ? 45.0 : 90.0 / rho0);
    float j0 = floor(tb);
    float x = tb - j0;
    // The (rotation, ratio) triangle, vertices (e, bin) sorted in the global order, weights w.
    vec2 va, vb, vc;
    vec3 w;
    if (iso) {  // (the one grid), bins j1, j1 + 1 of level 1
        va = vec2(0.0);
        vb = vec2(1.0, mod(j0, 4.0));
        vc = vec2(1.0, mod(j0 + 1.0, 4.0));
        w = vec3(1.0 - y, y * (1.0 - x), y * x);
    } else {
        float bins0 = 2.0 * rho0, bins1 = 4.0 * rho0;
        vec2 low0 = vec2(e0, mod(j0, bins0)), low1 = vec2(e0, mod(j0 + 1.0, bins0));
        vec2 up0 = vec2(e0 + 1.0, mod(2.0 * j0, bins1));
        vec2 up1 = vec2(e0 + 1.0, mod(2.0 * j0 + 1.0, bins1));
        vec2 up2 = vec2(e0 + 1.0, mod(2.0 * j0 + 2.0, bins1));
        float rightT = 2.0 * (1.0 - x);
        if (y >= 2.0 * x) {          // A: (0,0), (0,1), (1/2,1)
            va = low0; vb = up0; vc = up1;
            w = vec3(1.0 - y, y - 2.0 * x, 2.0 * x);
        } else if (y >= rightT) {    // C: (1,0), (1/2,1), (1,1)
            va = low1; vb = up1; vc = up2;
            w = vec3(1.0 - y, rightT, y - rightT);
        } else {                     // B: (0,0), (1,0), (1/2,1)
            va = low0; vb = low1; vc = up1;
            w = vec3(max(1.0 - x - 0.5 * y, 0.0), max(x - 0.5 * y, 0.0), y);
        }
    }
    // The triangle's prism over z, split into (a0,b0,c0,c1), (a0,b0,b1,c1), (a0,a1,b1,c1).
    float c1 = clamp(z, 0.0, w.z);
    float b1 = clamp(z - w.z, 0.0, w.y);
    float a1 = clamp(z - w.y - w.z, 0.0, w.x);
    bool upperB = z > w.y + w.z;
    bool upperC = z > w.z;
    vec2 v2 = upperB ? va : vb, v3 = upperC ? vb : vc;
    level = float[DELIOT_GRIDS](lod0, lod0 + 1.0, lod0 + (upperB ? 1.0 : 0.0),
                                lod0 + (upperC ? 1.0 : 0.0));
    es = float[DELIOT_GRIDS](va.x, vc.x, v2.x, v3.x);
    bins = float[DELIOT_GRIDS](va.y, vc.y, v2.y, v3.y);
    weight = float[DELIOT_GRIDS](w.x - a1, c1, upperB ? a1 : w.y - b1, upperC ? b1 : w.z - c1);
}

// Steps 1-5: the light-independent grid vertices of one point (st metres, footprint dsx, dsy).
DeliotPixel deliotSetup(vec2 st, vec2 dsx, vec2 dsy) {
    DeliotPixel px;
    px.count = 0;
    float major, minor, theta;
    footprintEllipse(dsx, dsy, DELIOT_MAX_ANISOTROPY, major, minor, theta);
    float ratio = clamp(major / minor, 1.0, DELIOT_MAX_ANISOTROPY);
    theta = degrees(theta);
    if (theta < 0.0) theta += 180.0;
    if (theta >= 180.0) theta -= 180.0;

    float lod = clamp(log2(minor * u_dlScreenScale * 0.5), -40.0, 40.0);
    float levels[DELIOT_GRIDS], es[DELIOT_GRIDS], bins[DELIOT_GRIDS], weights[DELIOT_GRIDS];
    deliotTetraGrids(theta, ratio, lod, levels, es, bins, weights);

    for (int g = 0; g < DELIOT_GRIDS; ++g) {
        float weight = weights[g];
        if (weight <= 0.0) continue;
        float level = levels[g];
        float e = es[g];
        float j = bins[g];
        float rho = exp2(e);
        float step_ = 90.0 / rho;
        float phi = radians(j * step_);
        float size = exp2(level);
        float cp = cos(phi), sp = sin(phi);
        float u = (cp * st.x + sp * st.y) / (size * rho);
        float v = (-sp * st.x + cp * st.y) / size;
        float area = size * size * rho;
        uint gridSeed = pcg3d(uvec3(uint(int(level) + 64), uint(int(e) * 64 + int(j)), u_dlSeed)).x;
        // Triangular lattice: skew, pick the triangle, barycentric weights.
        float k = (u + v) * 0.36602540378;
        vec2 sk = vec2(u + k, v + k);
        vec2 base = floor(sk);
        vec2 f = sk - base;
        bool upper = f.x > f.y;
        ivec2 ib = ivec2(base);
        ivec2 ids[3] = ivec2[3](ib, ib + (upper ? ivec2(1, 0) : ivec2(0, 1)), ib + ivec2(1, 1));
        float ws[3] = float[3](1.0 - max(f.x, f.y), abs(f.x - f.y), min(f.x, f.y));
        for (int vtx = 0; vtx < 3; ++vtx) {
            uvec3 hv = pcg3d(uvec3(uvec2(ids[vtx]), gridSeed));
            float logN = clamp(u_dlLogDensity + u_dlRandomization * hashGaussian(hv.x, hv.z), 0.0, 50.0);
            float cells = area * exp(logN);
            int slot = px.count++;
            px.bary[slot] = ws[vtx];
            px.cells[slot] = cells;
            px.blended[slot] = cells * weight;
            px.seed[slot] = hv.y;
            uvec3 phase = pcg3d(uvec3(hv.y, hv.z, hv.x));
            px.offset[slot] = vec2(hashUnit24(phase.x), hashUnit24(phase.y));
        }
    }
    return px;
}

// Step 6: the binomial count at one slope-lattice corner.
float deliotCornerCount(float u, float g, float blended, float p, float logQ) {
    float p1 = dlOneMinusExp(blended * logQ);
    float rest = max(blended - 1.0, 0.0);
    float mean = rest * p;
    float sd = sqrt(rest * p * (1.0 - p));
    float width = 0.1 * clamp(10.0 * p1, 0.0, 1.0) * clamp(10.0 * (1.0 - p1), 0.0, 1.0);
    float gate = width > 1e-7 ? clamp((p1 + width - u) / max(2.0 * width, 1e-30), 0.0, 1.0)
                              : (u < p1 ? 1.0 : 0.0);
    return gate * (1.0 + clamp(floor(g * sd + mean), 0.0, rest));
}

#if HYBRID
// The hybrid's near parent divides each vertex's counts by their expectation over the corners'
// random numbers, E[K] / (N_b p), so that its mean is the smooth lobe like the far parent's
// (the count 1 + floor(normal) sits up to ~6% above N_b p). The float64 twin and its
// derivation: expected_corner_count and debias_factor in usdsparkle/reference/deliot2023.py.
float dlNormalCdf(float x) {  // Abramowitz & Stegun 7.1.26
    float z = abs(x) * 0.70710678118;
    float t = 1.0 / (1.0 + 0.3275911 * z);
    float poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027
                                                                         + t * 1.061405429))));
    float halfErfc = 0.5 * poly * exp(-z * z);
    return x >= 0.0 ? 1.0 - halfErfc : halfErfc;
}

float dlNormalPdf(float x) { return 0.39894228040 * exp(-0.5 * x * x); }

float dlPsi(float t) { return t * dlNormalCdf(t) + dlNormalPdf(t); }

float deliotExpectedCount(float blended, float p, float logQ) {
    float p1 = dlOneMinusExp(blended * logQ);
    float rest = max(blended - 1.0, 0.0);
    float whole = floor(rest);
    float mean = rest * p;
    float sd = sqrt(rest * p * (1.0 - p));
    float sdSafe = max(sd, 1e-30);
    float floorMean = (rest - whole) * dlNormalCdf((mean - whole - 1.0) / sdSafe);
    if (sd >= 1.0) {
        float tHi = (mean - 0.5) / sdSafe, tLo = (mean - whole - 0.5) / sdSafe;
        floorMean += sd * (dlPsi(tHi) - dlPsi(tLo))
                   + (dlNormalPdf(tLo) - dlNormalPdf(tHi)) / (24.0 * sdSafe);
    } else {
        float kLo = max(floor(mean - 6.0 * sd), 1.0);
        floorMean += min(kLo - 1.0, whole);
        for (int j = 0; j < 15; ++j) {
            float k = kLo + float(j);
            if (k > whole) break;
            floorMean += dlNormalCdf((mean - k) / sdSafe);
        }
    }
    return p1 * (1.0 + floorMean);
}

float deliotDebias(float blended, float p, float logQ) {
    float expected = deliotExpectedCount(blended, p, logQ);
    return expected > 1e-30 ? clamp(blended * p / expected, 0.5, 2.0) : 1.0;
}
#endif

// Step 7: G for a local half-vector slope (h.T, h.B) and p = r_m D(h) / D(n). Each vertex
// reads its own slope lattice, |slope| / r_m shifted by the vertex's phase (the authors' code).
float deliotGlintFactor(DeliotPixel px, vec2 slope, float p) {
    vec2 sc0 = abs(slope) / u_dlRoughness;
    p = clamp(p, 0.0, 1.0 - 1e-6);
    float logQ = dlLog1m(p);
    float total = 0.0;
    for (int slot = 0; slot < px.count; ++slot) {
        vec2 sc = sc0 + px.offset[slot];
        vec2 base = floor(sc);
        vec2 f = sc - base;
        ivec2 ib = ivec2(base);
        float sum = 0.0;
        for (int corner = 0; corner < 4; ++corner) {
            int cx = corner & 1, cy = corner >> 1;
            float w = (cx == 1 ? f.x : 1.0 - f.x) * (cy == 1 ? f.y : 1.0 - f.y);
            uvec3 h = pcg3d(uvec3(uvec2(ib + ivec2(cx, cy)), px.seed[slot]));
            sum += w * deliotCornerCount(hashUnit24(h.x), hashGaussian(h.y, h.z), px.blended[slot], p, logQ);
        }
#if HYBRID
        sum *= deliotDebias(px.blended[slot], p, logQ);
#endif
        total += px.bary[slot] * sum / px.cells[slot];
    }
    return total;
}

// GGX terms of one delta light: false when unlit; else D(h) / D(n) and (N.L) Vis.
bool deliotGgx(vec3 N, vec3 T, vec3 B, vec3 V, vec3 L, out vec2 slope, out float ratio,
               out float nlVis) {
    float NL = dot(N, L);
    float NV = dot(N, V);
    if (NL <= 0.0 || NV <= 0.0) return false;
    vec3 H = safeNormalize(L + V, N);
    float hx = dot(H, T), hy = dot(H, B), hz = dot(H, N);
    float q = (hx / u_dlAx) * (hx / u_dlAx) + (hy / u_dlAy) * (hy / u_dlAy) + hz * hz;
    float qc = max(q, 1e-6);  // D(h) / D(n) = 1 / q^2 <= 1e12
    ratio = 1.0 / (qc * qc);
    slope = vec2(hx, hy);
    float NVc = max(NV, 1e-4);
    float vt = dot(V, T), vb = dot(V, B), lt = dot(L, T), lb = dot(L, B);
    float gv = NL * sqrt((u_dlAx * vt) * (u_dlAx * vt) + (u_dlAy * vb) * (u_dlAy * vb) + NVc * NVc);
    float gl = NVc * sqrt((u_dlAx * lt) * (u_dlAx * lt) + (u_dlAy * lb) * (u_dlAy * lb) + NL * NL);
    nlVis = NL * 0.5 / max(gv + gl, 1e-8);
    return true;
}

// Glint radiance factor of one delta light: (N.L) Vis D_glint, times E outside.
float deliotLight(DeliotPixel px, vec3 N, vec3 T, vec3 B, vec3 V, vec3 L) {
    vec2 slope;
    float ratio, nlVis;
    if (!deliotGgx(N, T, B, V, L, slope, ratio, nlVis)) return 0.0;
    float G = deliotGlintFactor(px, slope, u_dlRoughness * ratio);
    return nlVis * G * u_dlDmaxOverR;
}

// Its expected value (N.L) Vis D(h): E[G] = r_m D(h) / D(n), the smooth GGX lobe.
float deliotMeanLight(vec3 N, vec3 T, vec3 B, vec3 V, vec3 L) {
    vec2 slope;
    float ratio, nlVis;
    if (!deliotGgx(N, T, B, V, L, slope, ratio, nlVis)) return 0.0;
    return nlVis * ratio * u_dlRoughness * u_dlDmaxOverR;
}
