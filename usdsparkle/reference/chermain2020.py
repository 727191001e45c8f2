"""Float64 reference of the Chermain et al. (2020) procedural glint BRDF as usdsparkle reads it.

Chermain, Sauvage, Dischler and Dachsbacher, "Procedural Physically based BRDF for Real-Time
Rendering of Glints" (CGF 39(7), 2020), Algorithms 1-3; docs/methods.md fixes the reading that
this module and shaders/chermain2020.glsl implement. Deterministic: the cell hashes are pcg3d
and the dictionary is the same float32 texels (`usdsparkle.core.slope_dictionary`), so the two
backends differ by float32 rounding only.

Alg. 1 (footprint and LOD). The footprint vectors dsx, dsy (metres per output pixel, metric
triplanar coordinates) are ordered so that |d0| >= |d1|; d1 is stretched so that
|d0| <= MAX_ANISOTROPY |d1|. Cells of level l are squares of side 2^(l - TOP) metres
(TOP = LEVELS - 1: level 0 cells are 2^-15 m = 31 um); l = clamp(TOP + log2 |d1|, 0, LEVEL_MAX),
and the P-SDF is the lerp of the levels floor(l) and floor(l) + 1.
Alg. 2 (one level). The cells whose centres lie inside the EWA ellipse x^T S^-1 x < 1,
S = d0 d0^T + d1 d1^T + I (in cells), weighted by exp(-2 r^2) - exp(-2) and normalised, at most
MAX_CELLS per level in row order (the paper: 100 cells of the bounding box).
Alg. 3 (one cell (i, j) of level l). Coherent index (i 2^l, j 2^l) (mod 2^32): h = pcg3d(index,
pcg3d(64, SALT, seed).x), h2 = pcg3d(h). The cell is glinty when unit24(h.x) < a (relative
area). Its microfacet count n = 4^(l - TOP) e^(logDensity) gives the dictionary level
log4 n + zeta g (g a normal draw from h.y, h2.z), rounded and clamped to [0, LEVELS]; level
LEVELS is the Beckmann P22 itself. Otherwise the slope is scaled by alpha_dict / alpha and
rotated by 2 pi unit24(h.z); P22 = P_i(|x|) P_j(|y|) alpha_dict^2 / (alpha_x alpha_y) with the
marginals i, j = floor(unit24(h2.x, h2.y) DISTRIBUTIONS) of that level, 0 past SLOPE_MAX.
BRDF: D = P22 / cos^4(theta_h), slope = -(h.T, h.B) / h.N; V-cavity masking-shadowing
G = min(1, 2 h.N N.V / V.h) min(1, 2 h.N N.L / L.h); no Fresnel term (the sparkle colour is the
reflectance); radiance = color intensity sum_l E_l G D / (4 N.V), N.V >= 1e-4, over point,
sphere, distant, rect and disk lights (beyond the paper's point lights: rect and disk lights
from their centre, as the multi-grid model has them); domes give no glints
(the record's `light_kinds`, which `delta_light_sum` reads).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..core.params import SparkleParams
from ..core.slope_dictionary import (ALPHA_DICT, DISTRIBUTIONS, LEVELS, LOBE_SIGMA, SLOPE_MAX,
                                     TEXELS, dictionary)
from ..core.pixel_footprint import surface_coords
from ..scene.types import LightData
from .patches import MIN_COS_H, NV_MIN, delta_light_sum
from ..core.pcg import gaussian, pcg3d, unit24

SALT = 2
TOP = LEVELS - 1
MAX_ANISOTROPY = 8.0
MAX_CELLS = 128
LEVEL_MAX = 28.0     # cells up to 2^13 m; keeps the coherent index shift below 32 bits
WRAP = 16777216      # cell indices wrap mod 2^24 (exact in float32)
MAX_ROWS = 40        # row guard of the shader's loop (S_yy <= 1 + 2 * 16^2 -> <= 33 rows)
LN4 = np.log(4.0)
EWA_ALPHA = 2.0


def footprint_axes(dsx: np.ndarray, dsy: np.ndarray):
    """Alg. 1: (d0, d1, minor) with |d0| >= |d1| and |d0| <= MAX_ANISOTROPY |d1|."""
    lx, ly = np.sum(dsx * dsx, -1), np.sum(dsy * dsy, -1)
    swap = (lx < ly)[:, None]
    d0, d1 = np.where(swap, dsy, dsx), np.where(swap, dsx, dsy)
    major, minor = np.sqrt(np.maximum(lx, ly)), np.sqrt(np.minimum(lx, ly))
    stretch = (minor * MAX_ANISOTROPY < major) & (minor > 0.0)
    scale = np.where(stretch, major / np.where(stretch, minor * MAX_ANISOTROPY, 1.0), 1.0)
    return d0, d1 * scale[:, None], minor * scale


@dataclass
class ChermainCells:
    """The cells of every point's footprint (flat records), light-independent (Alg. 2-3)."""

    point: np.ndarray    # (R,) index of the point
    weight: np.ndarray   # (R,) level weight x EWA weight / sum of the level's EWA weights
    level: np.ndarray    # (R,) dictionary level 0..LEVELS (LEVELS: Beckmann)
    row_x: np.ndarray    # (R,) dictionary rows of the two marginals
    row_y: np.ndarray
    cos: np.ndarray      # (R,) rotation of the cell's slope space
    sin: np.ndarray
    points: int          # S

    def subset(self, mask: np.ndarray) -> "ChermainCells":
        """The records of the points where `mask` (S,) is set, renumbered."""
        keep = mask[self.point]
        renumber = np.cumsum(mask) - 1
        return ChermainCells(renumber[self.point[keep]], self.weight[keep], self.level[keep],
                             self.row_x[keep], self.row_y[keep], self.cos[keep],
                             self.sin[keep], int(mask.sum()))


def _cell_records(c: np.ndarray, sxx, syy, sxy, level: np.ndarray, level_w: np.ndarray,
                  params: SparkleParams, seed_hash: int):
    """Alg. 2-3 on one level per point: c (S, 2) the point in cells (minus 1/2), S the EWA
    matrix entries. Returns flat arrays (point, W, level, row_x, row_y, cos, sin) with W not
    yet normalised, and the per-point weight sums."""
    n = c.shape[0]
    base = np.floor(c)
    local = c - base
    wrapped = np.mod(base, WRAP).astype(np.int64)
    det = sxx * syy - sxy * sxy
    half_t = np.sqrt(syy)
    t_lo = np.ceil(local[:, 1] - half_t)
    t_hi = np.floor(local[:, 1] + half_t)
    rows = np.minimum(t_hi - t_lo + 1.0, MAX_ROWS)
    visited = np.zeros(n)
    out = []
    for k in range(int(rows.max()) if n else 0):
        row_ok = k < rows
        dt = t_lo + k
        tt = dt - local[:, 1]
        qb = -2.0 * sxy * tt
        qc = sxx * tt * tt - det
        disc = qb * qb - 4.0 * syy * qc
        row_ok &= disc > 0.0
        root = np.sqrt(np.maximum(disc, 0.0))
        s_lo = np.ceil(local[:, 0] + (-qb - root) / (2.0 * syy))
        s_hi = np.floor(local[:, 0] + (-qb + root) / (2.0 * syy))
        width = np.where(row_ok, s_hi - s_lo + 1.0, 0.0)
        for j in range(int(width.max()) if width.size else 0):
            ok = (j < width) & (visited < MAX_CELLS)
            if not ok.any():
                continue
            idx = np.nonzero(ok)[0]
            ds = s_lo[idx] + j
            ss = ds - local[idx, 0]
            r2 = (syy[idx] * ss * ss - 2.0 * sxy[idx] * ss * tt[idx]
                  + sxx[idx] * tt[idx] * tt[idx]) / det[idx]
            inside = r2 < 1.0
            idx, ds, r2 = idx[inside], ds[inside], r2[inside]
            visited[idx] += 1.0
            w = np.exp(-EWA_ALPHA * r2) - np.exp(-EWA_ALPHA)
            ci = (wrapped[idx, 0] + ds.astype(np.int64)) % WRAP
            cj = (wrapped[idx, 1] + dt[idx].astype(np.int64)) % WRAP
            out.append((idx, w, ci, cj))
    if not out:
        empty = np.zeros(0)
        return (empty.astype(np.int64), empty, empty.astype(np.int64), empty.astype(np.int64),
                empty.astype(np.int64), empty, empty), np.zeros(n)
    idx = np.concatenate([o[0] for o in out])
    w = np.concatenate([o[1] for o in out])
    ci = np.concatenate([o[2] for o in out])
    cj = np.concatenate([o[3] for o in out])
    sums = np.bincount(idx, weights=w, minlength=n)
    lv = level[idx].astype(np.int64)
    shift = np.left_shift(np.int64(1), lv)
    coherent = np.stack([(ci * shift) % 2 ** 32, (cj * shift) % 2 ** 32,
                         np.full(idx.size, seed_hash, np.int64)], axis=-1)
    h = pcg3d(coherent)
    h2 = pcg3d(h.astype(np.int64))
    glinty = unit24(h[:, 0]) < float(params.chermain_microfacet_relative_area)
    l_dist = ((lv - TOP) + float(params.chermain_log_microfacet_density) / LN4
              + float(params.chermain_density_randomization) * gaussian(h[:, 1], h2[:, 2]))
    dict_level = np.clip(np.floor(l_dist + 0.5), 0, LEVELS).astype(np.int64)
    angle = 2.0 * np.pi * unit24(h[:, 2])
    i = np.floor(unit24(h2[:, 0]) * DISTRIBUTIONS).astype(np.int64)
    j = np.floor(unit24(h2[:, 1]) * DISTRIBUTIONS).astype(np.int64)
    base_row = np.minimum(dict_level, LEVELS - 1) * DISTRIBUTIONS
    weight = np.where(glinty, w * level_w[idx], 0.0)
    return (idx, weight, dict_level, base_row + i, base_row + j, np.cos(angle),
            np.sin(angle)), sums


def chermain_cells(st: np.ndarray, dsx: np.ndarray, dsy: np.ndarray, params: SparkleParams
                   ) -> ChermainCells:
    """Alg. 1-3 at points st (S, 2) with footprint dsx, dsy (metres per output pixel)."""
    n = st.shape[0]
    d0, d1, minor = footprint_axes(dsx, dsy)
    lod = np.clip(TOP + np.log2(np.maximum(minor, 1e-30)), 0.0, LEVEL_MAX)
    lod0 = np.floor(lod)
    frac = lod - lod0
    seed_hash = int(pcg3d(np.array([[64, SALT, int(params.seed)]], np.int64))[0, 0])
    parts = []
    for step in (0, 1):
        level = lod0 + step
        level_w = 1.0 - frac if step == 0 else frac
        active = level_w > 0.0
        scale = np.exp2(TOP - level)
        c = st * scale[:, None] - 0.5
        a0, a1 = d0 * scale[:, None], d1 * scale[:, None]
        sxx = a0[:, 0] ** 2 + a1[:, 0] ** 2 + 1.0
        syy = a0[:, 1] ** 2 + a1[:, 1] ** 2 + 1.0
        sxy = a0[:, 0] * a0[:, 1] + a1[:, 0] * a1[:, 1]
        sub = np.nonzero(active)[0]
        rec, sums = _cell_records(c[sub], sxx[sub], syy[sub], sxy[sub], level[sub],
                                  level_w[sub], params, seed_hash)
        idx, weight = rec[0], rec[1]
        weight = weight / sums[idx]
        parts.append((sub[idx], weight) + rec[2:])
    fields = [np.concatenate([p[k] for p in parts]) for k in range(7)]
    return ChermainCells(*fields, points=n)


def marginal(row: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Dictionary row `row` at |slope| x >= 0: linear from texel floor(t), the last interval
    flat, 0 from SLOPE_MAX on (t = x TEXELS / SLOPE_MAX)."""
    table = dictionary()
    t = x * (TEXELS / SLOPE_MAX)
    inside = t < TEXELS
    t0 = np.floor(np.where(inside, t, 0.0))
    f = np.where(inside, t, 0.0) - t0
    i0 = t0.astype(np.int64)
    a = table[row, i0].astype(np.float64)
    b = table[row, np.minimum(i0 + 1, TEXELS - 1)].astype(np.float64)
    return np.where(inside, a + f * (b - a), 0.0)


def cell_p22(cells: ChermainCells, slope: np.ndarray, params: SparkleParams) -> np.ndarray:
    """Alg. 3 lines 10-19: P22 (R,) of every cell record at its point's slope (S, 2)."""
    ax, ay = params.alphas
    sx, sy = slope[cells.point, 0], slope[cells.point, 1]
    beckmann = np.exp(-(sx / ax) ** 2 - (sy / ay) ** 2) / (np.pi * ax * ay)
    u, v = sx * (ALPHA_DICT / ax), sy * (ALPHA_DICT / ay)
    x = np.abs(u * cells.cos + v * cells.sin)
    y = np.abs(-u * cells.sin + v * cells.cos)
    tabulated = (marginal(cells.row_x, x) * marginal(cells.row_y, y)
                 * (ALPHA_DICT * ALPHA_DICT / (ax * ay)))
    return np.where(cells.level >= LEVELS, beckmann, tabulated)


def glint_ndf(cells: ChermainCells, slope: np.ndarray, hz: np.ndarray, params: SparkleParams
              ) -> np.ndarray:
    """D (S,) at the points' half-vector slopes (S, 2) (the paper's sign: -(h.T, h.B) / h.N)."""
    p22 = np.bincount(cells.point, weights=cells.weight * cell_p22(cells, slope, params),
                      minlength=cells.points)
    return p22 / hz ** 4


def vcavity_shadowing(V, L, h, nv, nl, hz) -> np.ndarray:
    """G / (4 N.V) of the V-cavity model (the paper's masking-shadowing), N.V >= NV_MIN."""
    nv_c = np.maximum(nv, NV_MIN)
    vh = np.maximum(np.sum(V * h, -1), 1e-30)
    lh = np.maximum(np.sum(L * h, -1), 1e-30)
    g = np.minimum(1.0, 2.0 * hz * nv_c / vh) * np.minimum(1.0, 2.0 * hz * nl / lh)
    return g / (4.0 * nv_c)


def chermain_lobes(params: SparkleParams) -> tuple[float, float]:
    """Slope widths (the record's `lobes`): no smooth lobe of its own, a dictionary lobe."""
    return np.inf, min(params.alphas) * LOBE_SIGMA / ALPHA_DICT


def chermain_peak(st: np.ndarray, dsx: np.ndarray, dsy: np.ndarray,
                  params: SparkleParams) -> float:
    """Upper bound of G D_glint / (4 N.V) at surface points (the record's `bound`): a cell's
    P22 <= max(table)^2 alpha_d^2 / (alpha_x alpha_y), or Beckmann's 1 / (pi alpha_x alpha_y),
    and the cells' weights sum to at most 1, so D <= the larger of the two / h.N^4 with
    h.N > MIN_COS_H; G <= 1 and N.V >= NV_MIN."""
    ax, ay = params.alphas
    peak = max(float(dictionary().max()) ** 2 * ALPHA_DICT ** 2, 1.0 / np.pi) / (ax * ay)
    return peak / MIN_COS_H ** 4 / (4.0 * NV_MIN)


def chermain_radiance(P_obj, N_obj, dPx, dPy, P, C, N, T, lights: Sequence[LightData],
                      params: SparkleParams) -> np.ndarray:
    """Glint radiance (S, 3): object-space point, normal and footprint for the cells, world
    P, C, N, T for the lights of the record's `light_kinds` (all but domes, at their
    representative direction)."""
    cells = chermain_cells(*surface_coords(P_obj, N_obj, dPx, dPy), params)
    ax, ay = params.alphas
    return delta_light_sum(lambda mask, slope, hz: glint_ndf(cells.subset(mask), -slope, hz,
                                                             params),
                           ax, ay, P, C, N, T, lights, params, shadowing=vcavity_shadowing)
