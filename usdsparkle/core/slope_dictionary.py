"""The multiscale dictionary of 1D marginal slope distributions of chermain2020, generated here.

Chermain, Sauvage, Dischler and Dachsbacher (2020), Sec. 4-5 and their dictionary generator:
a marginal distribution is a sum of Gaussian lobes of standard deviation LOBE_SIGMA whose
centres are drawn from the target marginal, a normal of standard deviation
sigma_d = ALPHA_DICT / sqrt(2) (the slope marginal of Beckmann(ALPHA_DICT)). Each lobe has a
twin at the opposite slope, so the marginals are even and tabulated over |slope| only.
Distribution i at level k holds the first 2^k centres of its sequence (and their twins):
levels are nested, a finer level refines the coarser one instead of drawing a new pattern, and
level k has 2^(k+1) lobes. The paper's dictionary has DISTRIBUTIONS = 192, LEVELS = 16,
TEXELS = 64, ALPHA_DICT = 0.5 and LOBE_SIGMA = 0.02; these are the values used here.

Generated with numpy the first time it is needed (no download, no file; 3072 x 64 float32,
768 KiB; about a second, then cached in memory):

- centres: numpy's PCG64 with DICTIONARY_SEED, normal(0, sigma_d), (DISTRIBUTIONS, 2^15);
- texel t of a row holds the distribution at |slope| = t * 4 sigma_d / TEXELS (t = 0..63), the
  value the runtime interpolates linearly from (the last interval is flat, and |slope| >=
  4 sigma_d reads 0): the mean over the row's lobes and twins of the normal densities;
- each row is then renormalised so that this interpolant integrates to 1 over the slopes
  (-4 sigma_d, 4 sigma_d), as the generator does numerically; here the integral is exact;
- the sum over up to 2^16 lobes per texel is evaluated by binning the centres (and twins) into
  bins of width BIN = (texel spacing) / 32 and multiplying the counts with the lobe sampled at
  the bin centres: moving a centre by at most BIN/2 = 0.017 LOBE_SIGMA changes a texel by less
  than 1e-4 of its value (tests/test_chermain2020.py checks rows against the direct sum);
- rounded to float32: the shader reads these values with texelFetch and interpolates itself,
  and the reference reads the same float32 values as float64, so both use the same texels.

Layout: TEXELS wide, LEVELS * DISTRIBUTIONS rows, row = level * DISTRIBUTIONS + i.
"""
from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

DISTRIBUTIONS = 192
LEVELS = 16             # level k: 2^k centres and their twins; level LEVELS is Beckmann itself
TEXELS = 64
ALPHA_DICT = 0.5        # Beckmann roughness the dictionary reproduces
SIGMA_DICT = ALPHA_DICT / math.sqrt(2.0)
SLOPE_MAX = 4.0 * SIGMA_DICT  # tabulated |slope| range [0, SLOPE_MAX)
LOBE_SIGMA = 0.02       # standard deviation of one lobe (the angular size of a glint)
DICTIONARY_SEED = 2020
BIN = SLOPE_MAX / TEXELS / 32.0
EXACT_LEVELS = 8       # levels with at most 128 centres: summed directly


def texel_slopes() -> np.ndarray:
    """|slope| of every texel (TEXELS,), float64."""
    return np.arange(TEXELS) * (SLOPE_MAX / TEXELS)


def lobe_centres() -> np.ndarray:
    """(DISTRIBUTIONS, 2^(LEVELS-1)) lobe centres; level k uses the first 2^k of each row."""
    rng = np.random.default_rng(DICTIONARY_SEED)
    return rng.normal(0.0, SIGMA_DICT, (DISTRIBUTIONS, 2 ** (LEVELS - 1)))


def interpolant_integral(rows: np.ndarray) -> np.ndarray:
    """Integral over (-SLOPE_MAX, SLOPE_MAX) of each row's runtime interpolant (rows (..., TEXELS)):
    trapezoids between texels, the last interval flat, doubled for the even distribution."""
    dx = SLOPE_MAX / TEXELS
    inner = 0.5 * (rows[..., :-1] + rows[..., 1:]).sum(axis=-1)
    return 2.0 * dx * (inner + rows[..., -1])


def direct_rows(distribution: int) -> np.ndarray:
    """Unnormalised rows (LEVELS, TEXELS) of one distribution by the direct sum over its lobes
    (float64, no binning): the check of `dictionary`'s binned sum."""
    x = texel_slopes()
    centres = lobe_centres()[distribution]
    return np.stack([_pair_kernel(x, centres[:2 ** level, None]).sum(axis=0) / (2.0 * 2 ** level)
                     for level in range(LEVELS)])


def _pair_kernel(x: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """A lobe at mu and its twin at -mu, sampled at slopes x (broadcasting)."""
    norm = 1.0 / (LOBE_SIGMA * math.sqrt(2.0 * math.pi))
    return norm * (np.exp(-0.5 * ((x - mu) / LOBE_SIGMA) ** 2)
                   + np.exp(-0.5 * ((x + mu) / LOBE_SIGMA) ** 2))


def binned_rows() -> np.ndarray:
    """Unnormalised rows (LEVELS, DISTRIBUTIONS, TEXELS) (module docstring): levels below
    EXACT_LEVELS by the direct sum, the others from |centres| binned linearly (each centre
    split between its two nearest bins, so the binning error is of second order)."""
    x = texel_slopes()
    centres = lobe_centres()
    out = np.zeros((LEVELS, DISTRIBUTIONS, TEXELS))
    exact = 2 ** (EXACT_LEVELS - 1)
    pairs = np.cumsum(_pair_kernel(x[None, None, :], centres[:, :exact, None]), axis=1)
    for level in range(EXACT_LEVELS):
        out[level] = pairs[:, 2 ** level - 1]
    reach = SLOPE_MAX + 10.0 * LOBE_SIGMA  # lobes centred further out add < e^-50 to a texel
    bins = int(math.ceil(reach / BIN)) + 1
    kernel = _pair_kernel(x[:, None], (np.arange(bins) * BIN)[None, :])  # (TEXELS, bins)
    position = np.minimum(np.abs(centres) / BIN, bins - 1.0)
    lower = np.minimum(np.floor(position).astype(np.int64), bins - 2)
    frac = position - lower
    offsets = np.arange(DISTRIBUTIONS)[:, None] * bins
    counts = np.zeros(DISTRIBUTIONS * bins)
    start = 0
    for level in range(LEVELS):
        stop = 2 ** level
        if level >= EXACT_LEVELS - 1:  # bin the level's new centres (the last exact level: all)
            first = 0 if level == EXACT_LEVELS - 1 else start
            idx = (lower[:, first:stop] + offsets).ravel()
            f = frac[:, first:stop].ravel()
            counts += np.bincount(idx, weights=1.0 - f, minlength=counts.size)
            counts += np.bincount(idx + 1, weights=f, minlength=counts.size)
        if level >= EXACT_LEVELS:
            out[level] = counts.reshape(DISTRIBUTIONS, bins) @ kernel.T
        start = stop
    lobes_per_level = 2.0 * 2.0 ** np.arange(LEVELS)
    return out / lobes_per_level[:, None, None]


@lru_cache(maxsize=1)
def dictionary() -> np.ndarray:
    """The dictionary texels (LEVELS * DISTRIBUTIONS, TEXELS) float32 (module docstring).

    Made on first use and cached; treat the array as read-only."""
    rows = binned_rows()
    rows = rows / interpolant_integral(rows)[..., None]
    table = rows.reshape(LEVELS * DISTRIBUTIONS, TEXELS).astype(np.float32)
    table.setflags(write=False)
    return table
