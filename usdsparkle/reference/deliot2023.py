"""Float64 reference of the Deliot & Belcour (2023) glint NDF as usdsparkle implements it.

Deliot and Belcour, "Real-Time Rendering of Glinty Appearances using Distributed Binomial Laws
on Anisotropic Grids" (CGF 42(8), 2023). docs/methods.md fixes the reading that this module and
shaders/deliot2023.glsl both implement; every random number comes from pcg3d, so the two draw
the same binomial counts and differ only by float32 rounding. Summary:

1. Footprint: the output pixel's ray differentials on the tangent plane
   (`usdsparkle.core.pixel_footprint`), projected with the surface point to metric triplanar
   coordinates st (metres, object space).
2. Ellipse: J = [dst/dx dst/dy]; major radius sqrt(lambda_max(J J^T)), minor = |det J| / major,
   clamped so that major / minor <= MAX_ANISOTROPY; theta = the major axis angle in [0, 180).
3. Anisotropic grids, interpolated over (LOD, ratio, rotation): lod = log2(minor s / 2),
   ratio levels 2^e, rotation bins of 90 / 2^e degrees (a ratio-1 level has one, unrotated,
   grid). The paper's tetrahedral interpolation (`tetra_grids`): the cell's (rotation, ratio)
   square is split into triangles whose upper-level vertices are the twice denser bins, the
   triangle's prism over LOD into 3 tetrahedra; the point's tetrahedron gives 4 grids with
   weights W (>= 0, sum 1, continuous in theta, ratio and lod).
4. Each grid is a triangular (simplex) lattice in (u, v) = (rotated st) / (L rho, L), cells of
   area A = L^2 rho m^2; the point's 3 lattice vertices get barycentric weights b.
5. Vertex: hv = pcg3d(i, j, grid seed); log density ~ Normal(logDensity, randomization) clamped
   to [0, 50], N = A exp(log density), N_b = W N microfacets (the distributed binomial law).
6. Per light: p = r_m D(h) / D(n) (GGX, roughnessX/Y). Each vertex has its own slope lattice,
   as the authors' code has it: |(h.T, h.B)| / r_m (mirror-symmetric) plus the vertex's random
   phase o = unit24(pcg3d(hv.y, hv.z, hv.x).xy) in [0, 1)^2, with bilinear weights (one lattice
   shared by all vertices made the surface-wide glint contrast pulse ~1.7x as h crossed its
   cells); each lattice corner draws (u, g) from pcg3d(corner, hv.y) and counts
   K = gate(u) (1 + clamp(floor(g sd + mean), 0, N_b - 1)) with P(gate) = 1 - (1 - p)^N_b
   (smoothed), mean = (N_b - 1) p, sd = sqrt((N_b - 1) p (1 - p)).
7. G = sum over grids and vertices of b K / N;  D_glint = G D(n) / r_m (E[D_glint] = D(h)).
   Radiance = color intensity sum_l E_l (N.L) Vis(L, V) D_glint over point and distant lights.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..core.params import SparkleParams
from ..core.pixel_footprint import surface_coords
from ..core import methods
from ..scene.types import LightData
from ..core.lights import light_irradiance
from ..core.pcg import gaussian, pcg3d, unit24
from ..core.vec import dot, safe_normalize
from .ward import tangent_frame

MAX_ANISOTROPY = 16.0
LOD_RANGE = (-40.0, 40.0)       # cell sizes 2^-40 .. 2^40 m: areas stay float32-normal
LOG_DENSITY_RANGE = (0.0, 50.0)  # the paper's clamp of the per-cell log density
NV_MIN = 1.0e-4                  # grazing view clamp of the visibility term
P_MAX = 1.0 - 1.0e-6             # p < 1 keeps log(1 - p) finite
SMOOTH_MIN = 1.0e-7              # below this smoothing width the gate is a hard step
SKEW = (np.sqrt(3.0) - 1.0) / 2.0  # square -> triangular lattice (simplex skew)
LOD_BIAS = 64                    # lod + LOD_BIAS >= 0 feeds the grid seed hash
GRIDS = 4                        # vertices of the (rotation, ratio, lod) tetrahedron


def log1m(p: np.ndarray) -> np.ndarray:
    """log(1 - p) for p in [0, 1), with the series where float32's 1 - p would round."""
    return np.where(p < 1e-4, -p * (1.0 + 0.5 * p), np.log1p(-np.minimum(p, P_MAX)))


def one_minus_exp(x: np.ndarray) -> np.ndarray:
    """1 - exp(x) for x <= 0, with the series near 0."""
    return np.where(x > -1e-4, -x * (1.0 + 0.5 * x), -np.expm1(x))


def footprint_ellipse(dsx: np.ndarray, dsy: np.ndarray
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(major, minor, ratio, theta_deg) of the footprint ellipse of J = [dsx dsy].

    minor is clamped to >= major / MAX_ANISOTROPY and major to >= 1e-30 m; theta in [0, 180).
    """
    a = dsx[..., 0] ** 2 + dsy[..., 0] ** 2
    b = dsx[..., 0] * dsx[..., 1] + dsy[..., 0] * dsy[..., 1]
    c = dsx[..., 1] ** 2 + dsy[..., 1] ** 2
    half = 0.5 * (a - c)
    lam = 0.5 * (a + c) + np.sqrt(half * half + b * b)
    major = np.maximum(np.sqrt(lam), 1e-30)
    det = np.abs(dsx[..., 0] * dsy[..., 1] - dsx[..., 1] * dsy[..., 0])
    minor = np.maximum(det / major, major / MAX_ANISOTROPY)
    ratio = np.clip(major / minor, 1.0, MAX_ANISOTROPY)
    degenerate = (np.abs(b) + np.abs(half)) == 0.0
    theta = np.degrees(0.5 * np.arctan2(2.0 * b, a - c))
    theta = np.where(degenerate, 0.0, theta)
    theta = np.where(theta < 0.0, theta + 180.0, theta)
    theta = np.where(theta >= 180.0, theta - 180.0, theta)
    return major, minor, ratio, theta


@dataclass
class GlintVertices:
    """Light-independent part of the glint NDF at S points: V = 3 * GRIDS vertex slots."""

    bary: np.ndarray    # (S, V) barycentric weight (0 for unused slots)
    count: np.ndarray   # (S, V) microfacets N of the vertex's cell
    blended: np.ndarray  # (S, V) N_b = W N
    seed: np.ndarray    # (S, V) uint32 slope-lattice seed hv.y
    offset: np.ndarray  # (S, V, 2) the vertex's slope-lattice phase in [0, 1)^2


def _simplex(u: np.ndarray, v: np.ndarray):
    """Lattice vertex ids (3 x (i, j)) and barycentric weights (3,) of points (u, v)."""
    k = (u + v) * SKEW
    su, sv = u + k, v + k
    iu, iv = np.floor(su), np.floor(sv)
    fu, fv = su - iu, sv - iv
    upper = fu > fv  # triangle (0,0), (1,0), (1,1); else (0,0), (0,1), (1,1)
    ids = [(iu, iv), (iu + np.where(upper, 1.0, 0.0), iv + np.where(upper, 0.0, 1.0)),
           (iu + 1.0, iv + 1.0)]
    weights = [1.0 - np.maximum(fu, fv), np.abs(fu - fv), np.minimum(fu, fv)]
    return ids, weights


def prism_weights(wa: np.ndarray, wb: np.ndarray, wc: np.ndarray, z: np.ndarray):
    """Barycentric weights in the tetrahedron of a triangular prism that holds a point.

    The prism is the triangle a < b < c (a fixed global vertex order) times z in [0, 1], split
    into (a0, b0, c0, c1), (a0, b0, b1, c1), (a0, a1, b1, c1) (suffix: z); the point has
    triangle weights (wa, wb, wc) and height z. A vertex v's weight at z = 1 is z minus the
    weight of the vertices after it, clamped to [0, w_v]. Returns 4 (vertex 0/1/2 = a/b/c,
    z 0/1, weight) slots: a0, c1, then b0 or a1, then c0 or b1.
    """
    c1 = np.clip(z, 0.0, wc)
    b1 = np.clip(z - wc, 0.0, wb)
    a1 = np.clip(z - wb - wc, 0.0, wa)
    upper_b = z > wb + wc   # tetrahedron (a0, a1, b1, c1)
    upper_c = z > wc        # not (a0, b0, c0, c1)
    zeros, ones = np.zeros_like(z), np.ones_like(z)
    vertex = [zeros, 2.0 * ones, np.where(upper_b, 0.0, 1.0), np.where(upper_c, 1.0, 2.0)]
    level = [zeros, ones, np.where(upper_b, 1.0, 0.0), np.where(upper_c, 1.0, 0.0)]
    weight = [wa - a1, c1, np.where(upper_b, a1, wb - b1), np.where(upper_c, b1, wc - c1)]
    return vertex, level, weight


def _ratio_triangle(theta: np.ndarray, e0: np.ndarray, y: np.ndarray):
    """The (rotation, ratio) triangle of each point: 3 x (e, bin) sorted a < b < c in the
    global order, and its weights (wa, wb, wc).

    Above an anisotropic level e0 the vertices are bins j0, j0 + 1 of e0 (y = 0) and 2 j0,
    2 j0 + 1, 2 j0 + 2 of e0 + 1 (y = 1, x = 0, 1/2, 1), x = the rotation fraction at e0's
    spacing, ordered (0,0) < (1,0) < (0,1) < (1/2,1) < (1,1). Above the isotropic level the
    triangle is (the one grid, bins j1 and j1 + 1 of level 1 at x = the fraction at 45 deg).
    """
    iso = e0 == 0.0
    rho0 = np.exp2(e0)
    step0 = np.where(iso, 45.0, 90.0 / rho0)  # the isotropic level: x at level 1's bins
    tb = theta / step0
    j0 = np.floor(tb)
    x = tb - j0
    bins0, bins1 = 2.0 * rho0, 4.0 * rho0
    low = [(e0, np.mod(j0, bins0)), (e0, np.mod(j0 + 1.0, bins0))]
    up = [(e0 + 1.0, np.mod(2.0 * j0 + k, bins1)) for k in range(3)]
    left = y >= 2.0 * x               # A: (0,0), (0,1), (1/2,1)
    right_t = 2.0 * (1.0 - x)
    right = ~left & (y >= right_t)    # C: (1,0), (1/2,1), (1,1)
    # B: (0,0), (1,0), (1/2,1)
    wa = np.where(left | right, 1.0 - y, np.maximum(1.0 - x - 0.5 * y, 0.0))
    wb = np.where(left, y - 2.0 * x, np.where(right, right_t, np.maximum(x - 0.5 * y, 0.0)))
    wc = np.where(left, 2.0 * x, np.where(right, y - right_t, y))
    a = [np.where(right, l1, l0) for l0, l1 in zip(*low)]
    b = [np.where(left, u0, np.where(right, u1, l1)) for u0, u1, l1 in zip(up[0], up[1], low[1])]
    c = [np.where(right, u2, u1) for u1, u2 in zip(up[1], up[2])]
    # The isotropic level: (0, 0), (1, j1), (1, j1 + 1) with (1 - y, y (1 - x), y x).
    j1 = np.mod(j0, 4.0)
    a = [np.where(iso, 0.0, a[0]), np.where(iso, 0.0, a[1])]
    b = [np.where(iso, 1.0, b[0]), np.where(iso, j1, b[1])]
    c = [np.where(iso, 1.0, c[0]), np.where(iso, np.mod(j1 + 1.0, 4.0), c[1])]
    wa = np.where(iso, 1.0 - y, wa)
    wb = np.where(iso, y * (1.0 - x), wb)
    wc = np.where(iso, y * x, wc)
    return (a, b, c), (wa, wb, wc)


def tetra_grids(theta: np.ndarray, ratio: np.ndarray, lod: np.ndarray):
    """The 4 grids and weights of the paper's tetrahedral interpolation at (theta degrees in
    [0, 180), ratio in [1, MAX_ANISOTROPY], lod): 4 arrays each of level, e, bin, weight."""
    lod0 = np.floor(lod)
    lod_f = lod - lod0
    e0 = np.floor(np.log2(ratio))
    ratio_f = np.clip(ratio / np.exp2(e0) - 1.0, 0.0, 1.0)
    corners, tri_w = _ratio_triangle(theta, e0, ratio_f)
    vertex, dz, weight = prism_weights(*tri_w, lod_f)
    levels, es, bins = [], [], []
    for k in range(GRIDS):
        levels.append(lod0 + dz[k])
        es.append(np.select([vertex[k] == 0.0, vertex[k] == 1.0],
                            [corners[0][0], corners[1][0]], corners[2][0]))
        bins.append(np.select([vertex[k] == 0.0, vertex[k] == 1.0],
                              [corners[0][1], corners[1][1]], corners[2][1]))
    return levels, es, bins, weight


def glint_vertices(st: np.ndarray, dsx: np.ndarray, dsy: np.ndarray,
                   params: SparkleParams) -> GlintVertices:
    """Steps 2-5 (module docstring) at points st (S, 2) with footprint dsx, dsy (S, 2)."""
    _, minor, ratio, theta = footprint_ellipse(dsx, dsy)
    s = float(params.deliot_screen_space_scale)
    lod = np.clip(np.log2(minor * s * 0.5), *LOD_RANGE)
    levels, es, bins, weights_w = tetra_grids(theta, ratio, lod)
    n = st.shape[0]
    bary = np.zeros((n, 3 * GRIDS))
    count = np.ones((n, 3 * GRIDS))
    blended = np.zeros((n, 3 * GRIDS))
    seed = np.zeros((n, 3 * GRIDS), np.uint32)
    offset = np.zeros((n, 3 * GRIDS, 2))
    ld, spread = float(params.deliot_log_microfacet_density), float(params.deliot_density_randomization)
    for g in range(GRIDS):
        level, e, j, weight = levels[g], es[g], bins[g], weights_w[g]
        rho = np.exp2(e)
        step = 90.0 / rho
        phi = np.radians(j * step)
        size = np.exp2(level)
        cos_p, sin_p = np.cos(phi), np.sin(phi)
        u = (cos_p * st[:, 0] + sin_p * st[:, 1]) / (size * rho)
        v = (-sin_p * st[:, 0] + cos_p * st[:, 1]) / size
        area = size * size * rho
        grid_seed = pcg3d(np.stack([level + LOD_BIAS, e * 64.0 + j,
                                    np.full(n, float(params.seed))], axis=-1).astype(np.int64)
                          )[:, 0]
        ids, weights = _simplex(u, v)
        for k in range(3):
            iu, iv = ids[k]
            hv = pcg3d(np.stack([iu.astype(np.int64), iv.astype(np.int64),
                                 grid_seed.astype(np.int64)], axis=-1))
            log_n = np.clip(ld + spread * gaussian(hv[:, 0], hv[:, 2]), *LOG_DENSITY_RANGE)
            cells = area * np.exp(log_n)
            slot = 3 * g + k
            used = weight > 0.0
            bary[:, slot] = np.where(used, weights[k], 0.0)
            count[:, slot] = cells
            blended[:, slot] = np.where(used, cells * weight, 0.0)
            seed[:, slot] = hv[:, 1]
            phase = pcg3d(hv[:, [1, 2, 0]].astype(np.int64))
            offset[:, slot] = np.stack([unit24(phase[:, 0]), unit24(phase[:, 1])], axis=-1)
    return GlintVertices(bary, count, blended, seed, offset)


def corner_count(u: np.ndarray, g: np.ndarray, blended: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Step 6: the binomial count of one slope-lattice corner (all arrays broadcast)."""
    p1 = one_minus_exp(blended * log1m(p))
    rest = np.maximum(blended - 1.0, 0.0)
    mean = rest * p
    sd = np.sqrt(rest * p * (1.0 - p))
    width = 0.1 * np.clip(10.0 * p1, 0.0, 1.0) * np.clip(10.0 * (1.0 - p1), 0.0, 1.0)
    soft = np.clip((p1 + width - u) / np.maximum(2.0 * width, 1e-30), 0.0, 1.0)
    gate = np.where(width > SMOOTH_MIN, soft, np.where(u < p1, 1.0, 0.0))
    return gate * (1.0 + np.clip(np.floor(g * sd + mean), 0.0, rest))


# The hybrid's near parent divides each vertex's counts by their own expectation over the
# corners' random numbers, E[K] / (N_b p) (`expected_corner_count`), so that its mean is the
# smooth lobe like the far parent's: Deliot's `1 + floor(normal)` count sits up to ~6% above
# the binomial mean N_b p it approximates. The factor is clamped to this range.
DEBIAS_RANGE = (0.5, 2.0)
_SUM_BELOW_SD = 1.0  # below this standard deviation E[floor] is summed term by term
_SUM_HALF_WIDTH = 6.0  # ... over m +- 6 sd


def normal_cdf(x: np.ndarray) -> np.ndarray:
    """Phi(x) by Abramowitz & Stegun 7.1.26 (|error| <= 1.5e-7), as the shader computes it."""
    z = np.abs(x) / np.sqrt(2.0)
    t = 1.0 / (1.0 + 0.3275911 * z)
    poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027
                                                                       + t * 1.061405429))))
    half_erfc = 0.5 * poly * np.exp(-z * z)
    return np.where(x >= 0.0, 1.0 - half_erfc, half_erfc)


def _normal_pdf(x: np.ndarray) -> np.ndarray:
    return np.exp(-0.5 * x * x) / np.sqrt(2.0 * np.pi)


def expected_corner_count(blended: np.ndarray, p: np.ndarray) -> np.ndarray:
    """E[K] of `corner_count` over its random numbers (u uniform, g normal): the gate's
    E = p1, times 1 + E[clamp(floor(m + sd g), 0, R)] (R = max(N_b - 1, 0), m = R p,
    sd^2 = R p (1 - p)). That expectation is sum_{k=1}^{floor R} Phi((m - k) / sd) plus
    frac(R) Phi((m - floor R - 1) / sd); for sd < 1 summed over m +- 6 sd (the terms below
    are 1), else by the midpoint rule with its Euler-Maclaurin correction,
    sd [Psi((m - 1/2) / sd) - Psi((m - K - 1/2) / sd)] + [phi(..K..) - phi(..0..)] / (24 sd),
    Psi(t) = t Phi(t) + phi(t) (error below 1e-8 for sd >= 1)."""
    blended, p = np.broadcast_arrays(np.asarray(blended, np.float64), np.asarray(p, np.float64))
    p1 = one_minus_exp(blended * log1m(p))
    rest = np.maximum(blended - 1.0, 0.0)
    whole = np.floor(rest)
    mean = rest * p
    sd = np.sqrt(rest * p * (1.0 - p))
    sd_safe = np.maximum(sd, 1e-30)
    tail = (rest - whole) * normal_cdf((mean - whole - 1.0) / sd_safe)
    # sd >= 1: the midpoint rule.
    t_hi, t_lo = (mean - 0.5) / sd_safe, (mean - whole - 0.5) / sd_safe
    psi = lambda t: t * normal_cdf(t) + _normal_pdf(t)  # noqa: E731
    smooth = (sd * (psi(t_hi) - psi(t_lo))
              + (_normal_pdf(t_lo) - _normal_pdf(t_hi)) / (24.0 * sd_safe))
    # sd < 1: the terms, k from k_lo (those below are 1) to k_hi.
    k_lo = np.clip(np.floor(mean - _SUM_HALF_WIDTH * sd), 1.0, None)
    summed = np.minimum(k_lo - 1.0, whole)
    for j in range(int(2 * _SUM_HALF_WIDTH * _SUM_BELOW_SD) + 3):
        k = k_lo + j
        summed = summed + np.where(k <= whole, normal_cdf((mean - k) / sd_safe), 0.0)
    floor_mean = np.where(sd >= _SUM_BELOW_SD, smooth, summed) + tail
    return p1 * (1.0 + floor_mean)


def debias_factor(blended: np.ndarray, p: np.ndarray) -> np.ndarray:
    """N_b p / E[K] (1 where E[K] is 0), clamped to DEBIAS_RANGE: the hybrid's near parent."""
    expected = expected_corner_count(blended, p)
    ratio = np.divide(blended * p, expected, out=np.ones_like(expected), where=expected > 1e-30)
    return np.clip(ratio, *DEBIAS_RANGE)


def glint_factor(vertices: GlintVertices, slope: np.ndarray, p: np.ndarray,
                 params: SparkleParams, debias: bool = False) -> np.ndarray:
    """G (S,) of step 7 for local half-vector slopes (S, 2) and probabilities p (S,)."""
    r = float(params.deliot_microfacet_roughness)
    sc = np.abs(slope)[:, None, :] / r + vertices.offset  # (S, V, 2): each vertex's lattice
    base = np.floor(sc)
    f = sc - base
    ib = base.astype(np.int64)
    p = np.clip(p, 0.0, P_MAX)[:, None]
    counts = np.zeros_like(vertices.bary)
    for cx in (0, 1):
        for cy in (0, 1):
            w = (f[..., 0] if cx else 1.0 - f[..., 0]) * (f[..., 1] if cy else 1.0 - f[..., 1])
            ids = np.stack([ib[..., 0] + cx, ib[..., 1] + cy,
                            vertices.seed.astype(np.int64)], axis=-1)
            h = pcg3d(ids)
            counts += w * corner_count(unit24(h[..., 0]), gaussian(h[..., 1], h[..., 2]),
                                       vertices.blended, p)
    if debias:
        counts = counts * debias_factor(vertices.blended, p)
    return np.sum(vertices.bary * counts / vertices.count, axis=1)


def ggx_terms(n: np.ndarray, t: np.ndarray, b: np.ndarray, L: np.ndarray, V: np.ndarray,
              params: SparkleParams):
    """(lit, slope (S, 2), D(h)/D(n), N.L, Vis) of anisotropic GGX with alpha = roughnessX/Y."""
    ax, ay = params.alphas
    nl, nv = dot(n, L), dot(n, V)
    lit = (nl > 0.0) & (nv > 0.0)
    h, _ = safe_normalize(L + V)
    hx, hy, hz = dot(h, t), dot(h, b), dot(h, n)
    q = (hx / ax) ** 2 + (hy / ay) ** 2 + hz * hz
    ratio = np.where(lit, 1.0 / np.maximum(q, 1e-6) ** 2, 0.0)  # D(h)/D(n) <= 1e12
    nv_c = np.maximum(nv, NV_MIN)
    nl_c = np.maximum(nl, 0.0)
    gv = nl_c * np.sqrt((ax * dot(V, t)) ** 2 + (ay * dot(V, b)) ** 2 + nv_c ** 2)
    gl = nv_c * np.sqrt((ax * dot(L, t)) ** 2 + (ay * dot(L, b)) ** 2 + nl_c ** 2)
    vis = 0.5 / np.maximum(gv + gl, 1e-8)
    return lit, np.stack([hx, hy], axis=-1), ratio, nl_c, vis


def deliot_mean_term(N: np.ndarray, T: np.ndarray, L: np.ndarray, V: np.ndarray,
                     params: SparkleParams) -> np.ndarray:
    """E[(N.L) Vis D_glint] = (N.L) Vis D_GGX(h) of one delta light (per unit irradiance):
    the smooth lobe the glints converge to (E[G] = r_m D(h) / D(n))."""
    n, t, b = tangent_frame(N, T)
    V, _ = safe_normalize(np.asarray(V, np.float64))
    L, _ = safe_normalize(np.asarray(L, np.float64))
    n, t, b, L, V = np.broadcast_arrays(n, t, b, L, V)
    lit, _, ratio, nl, vis = ggx_terms(n, t, b, L, V, params)
    return np.where(lit, nl * vis * ratio * d_max(params), 0.0)


def d_max(params: SparkleParams) -> float:
    """D(n) = 1 / (pi a_x a_y) of the GGX lobe."""
    return 1.0 / (np.pi * params.alphas[0] * params.alphas[1])


def deliot_lobes(params: SparkleParams) -> tuple[float, float]:
    """Slope widths (the record's `lobes`): the smooth GGX lobe's alpha, the lattice's r_m."""
    return min(params.alphas), params.deliot_microfacet_roughness


def deliot_peak(st: np.ndarray, dsx: np.ndarray, dsy: np.ndarray, params: SparkleParams) -> float:
    """Upper bound of (N.L) Vis D_glint at surface points st (the record's `bound`): a vertex
    counts at most max(N_b, 1) microfacets of its N, so G <= max(1, 1 / min N) (a cell holding
    less than one microfacet on average flashes with 1 / N when it has one), and
    N.L Vis <= 1 / (4 N.V) with N.V >= NV_MIN: max(1, 1 / min N) D(n) / r_m / (4 NV_MIN)."""
    vertices = glint_vertices(st, dsx, dsy, params)
    g_max = max(1.0, 1.0 / float(vertices.count.min()))
    return g_max * d_max(params) / float(params.deliot_microfacet_roughness) / (4.0 * NV_MIN)


def deliot_radiance(P_obj: np.ndarray, N_obj: np.ndarray, dPx: np.ndarray, dPy: np.ndarray,
                    P: np.ndarray, C: np.ndarray, N: np.ndarray, T: np.ndarray,
                    lights: Sequence[LightData], params: SparkleParams,
                    weight: np.ndarray | None = None, debias: bool = False) -> np.ndarray:
    """Glint radiance (S, 3): object-space point, normal and footprint for the grid lookup,
    world P, C, N, T for the lights and the GGX terms. `weight` (S,) scales the result (the
    hybrid's near weight; `debias` divides the counts by their expectation, as the hybrid's near
    parent does). Only the lights of the record's `light_kinds` give glints (point, sphere and
    distant for deliot2023 and the hybrid)."""
    st, dsx, dsy = surface_coords(P_obj, N_obj, dPx, dPy)
    vertices = glint_vertices(st, dsx, dsy, params)
    n, t, b = tangent_frame(N, T)
    V, _ = safe_normalize(np.asarray(C, np.float64) - P)
    out = np.zeros(P.shape)
    r = float(params.deliot_microfacet_roughness)
    for light in methods.get(params.method).split_lights(lights)[0]:
        E, L = light_irradiance(light, P, N=n, V=V)
        lit, slope, ratio, nl, vis = ggx_terms(n, t, b, L, V, params)
        G = np.where(lit, glint_factor(vertices, slope, r * ratio, params, debias), 0.0)
        out += (nl * vis * G * (d_max(params) / r))[:, None] * E
    colour = np.asarray(params.color, np.float64) * float(params.intensity)
    if weight is not None:
        out = out * weight[:, None]
    return colour * out
