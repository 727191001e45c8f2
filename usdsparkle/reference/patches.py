"""Float64 twin of shaders/patches.glsl: the multiscale patch lattice and the Beckmann shadowing
of zirr2016, and the light loop (`delta_light_sum`) that zirr2016 and chermain2020 share
(docs/methods.md).

Patches are squares of side 2^level metres in the metric triplanar coordinates st
(`usdsparkle.peers.footprint.surface_coords`). The footprint's area-equivalent side
w = sqrt(max(|det J|, rms^2 / 256)) (rms^2 = (|dsx|^2 + |dsy|^2) / 2) gives
lod = clamp(log2 w, -40, 40); the levels floor(lod) and floor(lod) + 1 get weights 1 - f, f
(f = lod - floor(lod)) and each the bilinear weights of its 4 nearest patch centres. Patch
(i, j) of a level (indices mod 2^24) hashes to pcg3d(i, j, pcg3d(level + 64, salt, seed).x).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..peers.methods import POINT_LIGHT_KINDS
from .lights import light_irradiance
from .pcg import pcg3d
from .vec import dot, safe_normalize
from .ward import tangent_frame

SLOTS = 8
LOD_RANGE = (-40.0, 40.0)
WRAP = 16777216.0
LN4 = 1.38629436112
NV_MIN = 1.0e-4
MIN_COS_H = 0.01  # no glint where h.N <= this (GLINT_MIN_COS_H)


@dataclass
class PatchSet:
    """Patches of S points: weights, ln(area m^2) and hashes per slot."""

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


def patch_set(st: np.ndarray, dsx: np.ndarray, dsy: np.ndarray, salt: int, seed: int
              ) -> PatchSet:
    """The 8 patch slots (module docstring) of points st (S, 2) with footprint dsx, dsy."""
    det = np.abs(dsx[:, 0] * dsy[:, 1] - dsx[:, 1] * dsy[:, 0])
    rms2 = 0.5 * (np.sum(dsx * dsx, -1) + np.sum(dsy * dsy, -1))
    width = np.sqrt(np.maximum(det, rms2 / 256.0))
    lod = np.clip(np.log2(np.maximum(width, 1e-30)), *LOD_RANGE)
    lod0 = np.floor(lod)
    lod_f = lod - lod0
    n = st.shape[0]
    weight = np.zeros((n, SLOTS))
    log_area = np.zeros((n, SLOTS))
    hashes = np.zeros((n, SLOTS, 3), np.uint32)
    for lv in (0, 1):
        level = lod0 + lv
        w_level = 1.0 - lod_f if lv == 0 else lod_f
        uv = st / np.exp2(level)[:, None] - 0.5
        base = np.floor(uv)
        f = uv - base
        wrapped = (base - WRAP * np.floor(base / WRAP)).astype(np.int64)
        for c in range(4):
            cx, cy = c & 1, c >> 1
            slot = 4 * lv + c
            ids = (wrapped + np.array([cx, cy])) & 0xFFFFFF
            weight[:, slot] = (w_level * (f[:, 0] if cx else 1.0 - f[:, 0])
                               * (f[:, 1] if cy else 1.0 - f[:, 1]))
            log_area[:, slot] = LN4 * level
            key = coherent_key(ids, level)
            level_seed = pcg3d(np.stack([key[:, 2], np.full(n, salt), np.full(n, seed)],
                                        axis=-1).astype(np.int64))[:, 0]
            hashes[:, slot] = pcg3d(np.stack([key[:, 0], key[:, 1],
                                              level_seed.astype(np.int64)], axis=-1))
    return PatchSet(weight, log_area, hashes)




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
                    shadowing=None, kinds=POINT_LIGHT_KINDS) -> np.ndarray:
    """color intensity sum_l E_l G2/(4 N.V) D over the lights of `kinds` (by default point,
    sphere and distant; `light_irradiance` gives each kind's direction and irradiance), where
    `ndf(mask, slope (M, 2), hz (M,))` gives the glint NDF D at the points `mask` that are lit
    (N.L > 0, N.V > 0, h.N > MIN_COS_H); G2 is Beckmann(ax, ay)'s, or
    `shadowing(V, L, h, nv, nl, hz)` (the factor G2 / (4 N.V)) where given."""
    n, t, b = tangent_frame(N, T)
    V, _ = safe_normalize(np.asarray(C, np.float64) - P)
    out = np.zeros(P.shape)
    for light in lights:
        if light.kind not in kinds:
            continue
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
