"""Float64 reference of the Zirr & Kaplanyan (2016) biscale glints as usdsparkle reads them.

Zirr and Kaplanyan, "Real-time rendering of procedural multiscale materials" (I3D 2016).
docs/methods.md fixes the reading that this module and shaders/zirr2016.glsl implement; every
random number is a pcg3d hash, so both draw the same counts. Summary:

1. Biscale NDF: microdetail slopes ~ Beckmann(alpha_x, alpha_y) = roughnessX/Y (the large
   scale), each detail a Beckmann micro-lobe of roughness alpha_mu (the small scale). Their
   convolution is Beckmann with alpha_t = sqrt(alpha^2 + alpha_mu^2) per axis: the lobe the
   glints converge to.
2. A detail reflects into the half vector h (slope s) with probability
   p = pi alpha_mu^2 P_t(s) = alpha_mu^2 / (alpha_tx alpha_ty) exp(-z.z), z = s / alpha_t.
3. Patches of the multiscale lattice (`reference.patches`, salt 1: sized by the footprint's
   short axis, marched along its long axis, coherent multilevel indices) hold
   N = area x exp(logDensity) details (ln N clamped to [-80, 80]).
4. Per patch, at the half vector's nearest cone (the authors' paraboloid map
   0.75 h.xy / (1 + h.z) in cones of mu + their search cone 0.01 (`zirr_cone`), the lattice
   shifted by the patch's phase (unit24(hash.y), unit24(hash.z)): cone = floor(map / cone size
   + phase)), the count X of reflecting details: while N p < 6, Binomial(ceil(N),
   p N / ceil(N)) (the authors' whole number of details, same mean) by its inverse CDF at u
   (at most 24 terms), else floor(N p + sqrt(N p (1 - p)) g + 1/2) clamped at 0;
   X <= max(N, 1); p <= 1 - 1e-6.
   u = unit24(h.x), g = Box-Muller(h.y, h.z), h = pcg3d(cone, patch hash.x); the count
   is interpolated between p's neighbouring powers of 0.9 with the same u, g (`count_smooth`,
   the authors' quantised probabilities), so it is continuous in p. With `zirr:sizeVariation`
   v > 0 the bin draws its count multiplier m = 1 + v g' / sqrt 2 (g' = Box-Muller of
   pcg3d(h).xy; m <= 0 folded to fract(m) / (1 - m)): X is drawn from max(m N, min(1, N))
   details and divided by m N; `zirr:dynamicRange` R > 0 caps that ratio at R p.
5. D_glint = sum_patches w X / N / (pi alpha_mu^2 (h.N)^4): each reflecting
   detail adds its micro-lobe's peak, so E[D_glint] = D_t(h), the smooth biscale lobe.
   Radiance = color intensity sum_l E_l G2 / (4 N.V) D_glint over point and distant lights
   (h.N > 0.01), G2 the height-correlated Smith term of Beckmann(alpha_t).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..core.params import SparkleParams
from ..core.pixel_footprint import surface_coords
from ..scene.types import LightData
from .patches import MIN_COS_H, NV_MIN, PatchSet, delta_light_sum, patch_set
from ..core.pcg import gaussian, pcg3d, unit24
from ..peers.uniforms import zirr_cone

SALT = 1
POISSON_BELOW = 6.0
POISSON_TERMS = 24
LOG_COUNT_RANGE = (-80.0, 80.0)


def lobe_alphas(params: SparkleParams) -> tuple[float, float, float]:
    """(alpha_mu, alpha_tx, alpha_ty) of the biscale NDF."""
    mu = float(params.zirr_micro_roughness)
    ax, ay = params.alphas
    return mu, float(np.hypot(ax, mu)), float(np.hypot(ay, mu))


@dataclass
class ZirrPatches:
    patches: PatchSet
    count: np.ndarray  # (S, SLOTS) N


def zirr_patches(st, dsx, dsy, params: SparkleParams) -> ZirrPatches:
    ps = patch_set(st, dsx, dsy, SALT, int(params.seed))
    log_n = np.clip(ps.log_area + float(params.zirr_log_microdetail_density), *LOG_COUNT_RANGE)
    return ZirrPatches(ps, np.exp(log_n))


P_MAX = 0.999999  # p < 1 keeps the binomial's odds finite (ZIRR_P_MAX)


def _log1m(p: np.ndarray) -> np.ndarray:
    return np.where(p < 1e-4, -p * (1.0 + 0.5 * p), np.log1p(-np.minimum(p, P_MAX)))


def _binomial_inverse(n: np.ndarray, p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """k with CDF(k - 1) <= u < CDF(k) of Binomial(n, p), n a whole number, k <= n and at most
    POISSON_TERMS."""
    term = np.exp(n * _log1m(p))
    cdf = term.copy()
    odds = p / (1.0 - p)
    k = np.zeros(n.shape)
    going = u >= cdf
    for i in range(1, POISSON_TERMS + 1):
        going = going & (i <= n)
        term = term * (n - i + 1.0) / i * odds
        cdf = np.where(going, cdf + term, cdf)
        k = np.where(going, float(i), k)
        going = going & (u >= cdf)
    return k


def count(n: np.ndarray, p: np.ndarray, u: np.ndarray, g: np.ndarray, cap: np.ndarray
          ) -> np.ndarray:
    """Step 4's count X of n details with probability p each (arrays broadcast): while
    n p < 6, Binomial(ceil(n), p n / ceil(n)) (the authors' whole number of details with the
    same mean n p) by its inverse CDF at u, else floor(n p + sqrt(n p (1 - p)) g + 1/2) >= 0;
    <= cap."""
    n, p, u, g, cap = np.broadcast_arrays(*(np.asarray(a, np.float64) for a in (n, p, u, g, cap)))
    lam = n * p
    whole = np.maximum(np.ceil(n), 1.0)
    k = _binomial_inverse(whole, p * (n / whole), u)
    normal = np.maximum(0.0, np.floor(lam + np.sqrt(lam * (1.0 - p)) * g + 0.5))
    return np.minimum(np.where(lam < POISSON_BELOW, k, normal), cap)


Q = 0.9  # probabilities quantised to powers of Q (count_smooth)


def count_smooth(n: np.ndarray, p: np.ndarray, u: np.ndarray, g: np.ndarray, cap: np.ndarray
                 ) -> np.ndarray:
    """The count at probability p interpolated between the neighbouring powers of 0.9 with the
    same random numbers (the authors' quantised probabilities): continuous in p, mean n p."""
    p = np.minimum(p, P_MAX)
    k = np.floor(np.log(np.maximum(p, 1e-30)) / np.log(Q))
    p_hi = np.minimum(np.exp(k * np.log(Q)), P_MAX)
    p_lo = np.exp(k * np.log(Q)) * Q
    t = np.clip((p - p_lo) / (p_hi - p_lo), 0.0, 1.0)
    return (1.0 - t) * count(n, p_lo, u, g, cap) + t * count(n, p_hi, u, g, cap)


def glint_ndf(zp: ZirrPatches, slope: np.ndarray, hz: np.ndarray, params: SparkleParams
              ) -> np.ndarray:
    """D_glint (S,) of step 5 at half-vector slopes (S, 2) with h.N = hz (> MIN_COS_H)."""
    mu, atx, aty = lobe_alphas(params)
    z2 = (slope[:, 0] / atx) ** 2 + (slope[:, 1] / aty) ** 2
    p = (mu * mu / (atx * aty)) * np.exp(-z2)
    phase = np.stack([unit24(zp.patches.hash[..., 1]), unit24(zp.patches.hash[..., 2])], -1)
    # The paraboloid map 0.75 h.xy / (1 + h.z) (h.xy = slope h.z), in cones of zirr_cone; each
    # patch takes its nearest cone on its own jittered lattice.
    cone = (0.75 * hz / (1.0 + hz))[:, None] * slope / zirr_cone(params)
    cones = np.floor(cone[:, None, :] + phase).astype(np.int64)  # (S, SLOTS, 2)
    prob = np.broadcast_to(p[:, None], zp.count.shape)
    variation = float(params.zirr_size_variation)
    dynamic_range = float(params.zirr_dynamic_range)
    used = zp.patches.weight > 0.0
    sums = np.zeros_like(zp.count)
    ids = np.stack([cones[..., 0], cones[..., 1], zp.patches.hash[..., 0].astype(np.int64)],
                   axis=-1)
    h = pcg3d(ids[used]).astype(np.int64)
    m = np.ones(len(h))
    n = zp.count[used]
    if variation > 0.0:  # glint-size variation: this bin's count multiplier
        hm = pcg3d(h)
        m = 1.0 + variation * np.sqrt(0.5) * gaussian(hm[..., 0], hm[..., 1])
        m = np.where(m <= 0.0, (m - np.floor(m)) / (1.0 - m), m)
        m = np.maximum(m, 1e-12)
    expected = n * m
    drawn = np.maximum(expected, np.minimum(1.0, n))
    ratio = count_smooth(drawn, prob[used], unit24(h[..., 0]), gaussian(h[..., 1], h[..., 2]),
                         np.maximum(drawn, 1.0)) / expected
    if dynamic_range > 0.0:
        ratio = np.minimum(ratio, dynamic_range * prob[used])
    sums[used] = ratio
    total = np.sum(zp.patches.weight * sums, axis=1)
    return total / (np.pi * mu * mu * hz ** 4)


def zirr_lobes(params: SparkleParams) -> tuple[float, float]:
    """Slope widths (the record's `lobes`): the total Beckmann roughness, the microdetail's."""
    mu, atx, aty = lobe_alphas(params)
    return min(atx, aty), mu


def zirr_peak(st: np.ndarray, dsx: np.ndarray, dsy: np.ndarray, params: SparkleParams) -> float:
    """Upper bound of G2 / (4 N.V) D_glint at surface points st (the record's `bound`):
    X / N <= max(1, 1 / min N), so D <= max(1, 1 / min N) / (pi alpha_mu^2 h.N^4) with
    h.N > MIN_COS_H; G2 <= 1 and N.V >= NV_MIN."""
    mu = lobe_alphas(params)[0]
    counts = zirr_patches(st, dsx, dsy, params).count
    return (max(1.0, 1.0 / float(counts.min())) / (np.pi * mu * mu * MIN_COS_H ** 4)
            / (4.0 * NV_MIN))


def zirr_radiance(P_obj, N_obj, dPx, dPy, P, C, N, T, lights: Sequence[LightData],
                  params: SparkleParams) -> np.ndarray:
    """Glint radiance (S, 3): object-space point, normal and footprint for the patches, world
    P, C, N, T for the lights of the record's `light_kinds` (all but domes, at their
    representative direction)."""
    zp = zirr_patches(*surface_coords(P_obj, N_obj, dPx, dPy), params)
    _, atx, aty = lobe_alphas(params)

    def ndf(mask, slope, hz):
        sub = ZirrPatches(zp.patches.subset(mask), zp.count[mask])
        return glint_ndf(sub, slope, hz, params)

    return delta_light_sum(ndf, atx, aty, P, C, N, T, lights, params)
