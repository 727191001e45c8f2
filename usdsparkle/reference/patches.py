"""Float64 twin of shaders/patches.glsl: the multiscale patch lattice and the Beckmann shadowing
of zirr2016, and the light loop (`delta_light_sum`) that zirr2016 and chermain2020 share
(docs/methods.md).

Patches are squares of side 2^level metres in the metric triplanar coordinates st
(`usdsparkle.core.pixel_footprint.surface_coords`), sized by the footprint's short axis and marched
along its long axis, as Zirr & Kaplanyan's design (the weights are ours):
1. The footprint ellipse of J = [dsx dsy]: long axis u (the major eigenvector of J J^T, angle
   theta = atan2(2b, a - c) / 2, 0 where J J^T is isotropic) of radius
   A = sqrt(lambda_max), short radius x = max(|det J| / A, A / 16) (anisotropy <= 16, the
   authors' limit).
2. lod = clamp(log2 x, -40, 40); the levels floor(lod) and floor(lod) + 1 get weights 1 - f, f.
3. Per level (side L, march step S = 2 L): the box half-length a = (A - x) / S steps beyond
   the tent; with c = st.u / S, the march takes the lattice positions q_k = st + (k - c) S u
   for the integers k with |k - c| < a + 1, weighted by the box of half-length a convolved
   with the unit tent, / 2a (`march_weight`; the weights of all k sum to 1), times
   s = min(a, 1); the point st itself takes 1 - s (the march fades out near an isotropic
   footprint, where u is ill-defined). Each sample's bilinear patches reach one patch side
   either way, so steps of 2 L leave no gap.
4. Each sample q: the bilinear weights of its 4 nearest patch centres; patch (i, j) (indices
   mod 2^24) hashes its coherent multilevel index (`coherent_key`):
   pcg3d(key.xy, pcg3d(key.z, salt, seed).x).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core import methods
from ..core.lights import light_irradiance
from ..core.pcg import pcg3d
from ..core.vec import dot, safe_normalize
from .ward import tangent_frame

LOD_RANGE = (-40.0, 40.0)
WRAP = 16777216.0
LN4 = 1.38629436112
NV_MIN = 1.0e-4
MIN_COS_H = 0.01  # no glint where h.N <= this (GLINT_MIN_COS_H)
MAX_ANISOTROPY = 16.0  # the authors' limit
MARCH_MAX = 33  # 2 a + 3 with a = (A - x) / (2 L) <= 15
MARCH_STEP = 2.0  # march step in patch sides (each sample's bilinear patches reach one side)


@dataclass
class PatchSet:
    """Patches of S points: weights, ln(area m^2) and hashes per slot (unused slots weigh 0)."""

    weight: np.ndarray    # (S, SLOTS)
    log_area: np.ndarray  # (S, SLOTS)
    hash: np.ndarray      # (S, SLOTS, 3) uint32

    def subset(self, mask: np.ndarray) -> "PatchSet":
        return PatchSet(self.weight[mask], self.log_area[mask], self.hash[mask])


def coherent_key(ids: np.ndarray, level: np.ndarray) -> np.ndarray:
    """(S, 3) multilevel index of patch corners `ids` (S, 2) (24-bit) of `level` (S,):
    (i >> k, j >> k, level + 64 + k) with k the common trailing zero bits, and (0, 0, 255)
    for the corner (0, 0), the same point at every level (Zirr & Kaplanyan's coherent
    indices: the levels that share a corner share its random numbers)."""
    ids = ids.astype(np.int64)
    low = ids & -ids  # lowest set bit (0 for 0)
    tz = np.where(ids == 0, 24, np.round(np.log2(np.maximum(low, 1))).astype(np.int64))
    k = np.minimum(tz[:, 0], tz[:, 1])
    zero = k >= 24
    k = np.where(zero, 0, k)
    out = np.stack([ids[:, 0] >> k, ids[:, 1] >> k, level.astype(np.int64) + 64 + k], axis=-1)
    return np.where(zero[:, None], np.array([0, 0, 255]), out)


def footprint_axes(dsx: np.ndarray, dsy: np.ndarray):
    """Step 1: (unit long axis u (S, 2), long radius A, short radius x) of J = [dsx dsy]."""
    a = dsx[:, 0] ** 2 + dsy[:, 0] ** 2
    b = dsx[:, 0] * dsx[:, 1] + dsy[:, 0] * dsy[:, 1]
    c = dsx[:, 1] ** 2 + dsy[:, 1] ** 2
    half = 0.5 * (a - c)
    major = np.maximum(np.sqrt(0.5 * (a + c) + np.sqrt(half * half + b * b)), 1e-30)
    det = np.abs(dsx[:, 0] * dsy[:, 1] - dsx[:, 1] * dsy[:, 0])
    minor = np.maximum(det / major, major / MAX_ANISOTROPY)
    theta = np.where((np.abs(b) + np.abs(half)) == 0.0, 0.0, 0.5 * np.arctan2(2.0 * b, a - c))
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1), major, minor


def _tent_integral(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, -1.0, 1.0)
    return np.where(x <= 0.0, 0.5 * (x + 1.0) ** 2, 1.0 - 0.5 * (1.0 - x) ** 2)


def march_weight(tau: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Step 3's weight at tau patch sides from the point: the box of half-length a convolved
    with the unit tent, / 2a (the tent itself for a < 1e-3)."""
    safe = np.maximum(a, 1e-3)
    box = (_tent_integral(tau + a) - _tent_integral(tau - a)) / (2.0 * safe)
    return np.where(a < 1e-3, np.maximum(0.0, 1.0 - np.abs(tau)), box)


def _corners(q: np.ndarray, level: np.ndarray, salt: int, seed: int):
    """Step 4 at samples q (S, 2) of `level` (S,): [(weight (S,), hash (S, 3))] x 4."""
    n = q.shape[0]
    uv = q / np.exp2(level)[:, None] - 0.5
    base = np.floor(uv)
    f = uv - base
    wrapped = (base - WRAP * np.floor(base / WRAP)).astype(np.int64)
    out = []
    for corner in range(4):
        cx, cy = corner & 1, corner >> 1
        ids = (wrapped + np.array([cx, cy])) & 0xFFFFFF
        weight = (f[:, 0] if cx else 1.0 - f[:, 0]) * (f[:, 1] if cy else 1.0 - f[:, 1])
        key = coherent_key(ids, level)
        level_seed = pcg3d(np.stack([key[:, 2], np.full(n, salt), np.full(n, seed)],
                                    axis=-1).astype(np.int64))[:, 0]
        out.append((weight, pcg3d(np.stack([key[:, 0], key[:, 1],
                                            level_seed.astype(np.int64)], axis=-1))))
    return out


def patch_set(st: np.ndarray, dsx: np.ndarray, dsy: np.ndarray, salt: int, seed: int
              ) -> PatchSet:
    """The patch slots (module docstring) of points st (S, 2) with footprint dsx, dsy: 4
    bilinear corners per sample, the point and the marched samples of both levels."""
    axis, major, minor = footprint_axes(dsx, dsy)
    lod = np.clip(np.log2(minor), *LOD_RANGE)
    lod0 = np.floor(lod)
    lod_f = lod - lod0
    weights, log_areas, hashes = [], [], []
    for lv in (0, 1):
        level = lod0 + lv
        w_level = 1.0 - lod_f if lv == 0 else lod_f
        step = MARCH_STEP * np.exp2(level)
        a = np.maximum(major - minor, 0.0) / step
        c = np.sum(st * axis, axis=-1) / step
        k_min = np.ceil(c - a - 1.0)
        count = np.where(a > 0.0, np.minimum(np.floor(c + a + 1.0) - k_min + 1, MARCH_MAX), 0)
        s = np.minimum(a, 1.0)
        samples = [(st, w_level * (1.0 - s))]
        for j in range(int(count.max(initial=0))):
            tau = k_min + j - c
            w = np.where(j < count, w_level * s * march_weight(tau, a), 0.0)
            samples.append((st + (tau * step)[:, None] * axis, w))
        for q, w in samples:
            for weight, h in _corners(q, level, salt, seed):
                weights.append(w * weight)
                log_areas.append(LN4 * level)
                hashes.append(h)
    return PatchSet(np.stack(weights, axis=1), np.stack(log_areas, axis=1),
                    np.stack(hashes, axis=1).astype(np.uint32))


def _lambda(cosine: np.ndarray, projected_alpha: np.ndarray) -> np.ndarray:
    a = cosine / np.maximum(projected_alpha, 1e-30)
    return np.where(a >= 1.6, 0.0, (1.0 - 1.259 * a + 0.396 * a * a) / (3.535 * a + 2.181 * a * a))


def beckmann_shadowing(t, b, V, L, nv, nl, ax: float, ay: float) -> np.ndarray:
    """Height-correlated Smith G2 of anisotropic Beckmann (Walter et al. 2007 rational Lambda)
    over 4 N.V (N.V >= NV_MIN): the factor (N.L) Vis of a delta light."""
    nv_c = np.maximum(nv, NV_MIN)
    av = np.hypot(ax * dot(V, t), ay * dot(V, b))
    al = np.hypot(ax * dot(L, t), ay * dot(L, b))
    g2 = 1.0 / (1.0 + _lambda(nv_c, av) + _lambda(np.maximum(nl, 1e-30), al))
    return g2 / (4.0 * nv_c)


def delta_light_sum(ndf, ax: float, ay: float, P, C, N, T, lights, params,
                    shadowing=None) -> np.ndarray:
    """color intensity sum_l E_l G2/(4 N.V) D over the lights that `params.method`'s record
    takes (its `light_kinds`; `light_irradiance` gives each kind's direction and irradiance), where
    `ndf(mask, slope (M, 2), hz (M,))` gives the glint NDF D at the points `mask` that are lit
    (N.L > 0, N.V > 0, h.N > MIN_COS_H); G2 is Beckmann(ax, ay)'s, or
    `shadowing(V, L, h, nv, nl, hz)` (the factor G2 / (4 N.V)) where given."""
    n, t, b = tangent_frame(N, T)
    V, _ = safe_normalize(np.asarray(C, np.float64) - P)
    out = np.zeros(P.shape)
    for light in methods.get(params.method).split_lights(lights)[0]:
        E, L = light_irradiance(light, P, N=n, V=V)
        nl, nv = dot(n, L), dot(n, V)
        h, _ = safe_normalize(L + V)
        hz = dot(h, n)
        lit = (nl > 0.0) & (nv > 0.0) & (hz > MIN_COS_H)
        if not lit.any():
            continue
        hz_l = hz[lit]
        slope = np.stack([dot(h, t)[lit], dot(h, b)[lit]], axis=-1) / hz_l[:, None]
        factor = np.zeros(len(P))
        if shadowing is None:
            g = beckmann_shadowing(t[lit], b[lit], V[lit], L[lit], nv[lit], nl[lit], ax, ay)
        else:
            g = shadowing(V[lit], L[lit], h[lit], nv[lit], nl[lit], hz_l)
        factor[lit] = g * ndf(lit, slope, hz_l)
        out += factor[:, None] * E
    colour = np.asarray(params.color, np.float64) * float(params.intensity)
    return colour * out
