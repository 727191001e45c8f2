"""Footprint-aware sparkle: the expected flake intensity table and per-sample footprint axes.

Both backends of the non-paper quality modes (docs/quality.md) use two things defined here:

1. `mean_table(params)`: the expected value of one grid instance's flake intensity `I / peak`
   over the surface, for the material's `tau`, `falloff` and jitter distribution, as a table
   `T[c, n]` (17 view cosines `c = |Vdir.N| = 0, 1/16, .., 1` x 33 layer nodes `h = n / 32`).
   `T[c, n]` is the integral over `h' in [0, h]` of the *layer mean* `H(h'; c)`: the mean of
   I / peak over the plane `u_y = h'` of one cell (u in [0, 1)^3), averaged over the cell's
   jitter and four in-plane view azimuths. `T[c, 32]` is the volume mean of the cell.
   `fourier_table` turns it into 6 Fourier harmonics per row, which the renderer uploads
   (computed once per material on the CPU, like 1.3^z): a box filter of a harmonic is a sinc
   factor, so the shader and `sparkle.py` evaluate the same `layer_box_mean` cheaply.
2. `plane_hits` / `footprint_axes`: the sample's footprint axes dP/dx, dP/dy, defined as GLSL's
   fine derivatives of the sparkle-space position: within each 2x2 quad of the sample grid,
   dP/dx = P(x_odd) - P(x_even) of the sample's row, dP/dy likewise between the quad's two
   GL rows (GL row 0 at the bottom), where P at a neighbouring sample is the hit of that
   sample's camera ray with the plane of the sample's own triangle (the helper invocations'
   extrapolated attribute).

Why a layer mean and not just the volume mean: on an axis-aligned plane (the paper's plane,
cube) the surface cuts every cell at the same height `h = fract(p_y)`, and the flakes it meets
depend on h (almost none at h = 0, about twice the volume mean at h = 0.5). The footprint's
spread sigma along the normal's dominant axis, in cells, box-filters H over
[h - sigma/2, h + sigma/2]; a generic tilted footprint (large sigma) gets the volume mean.
"""
from __future__ import annotations

import threading
from collections import OrderedDict
from functools import lru_cache

import numpy as np

from .perlin import perlin3

C_NODES = 17  # view cosines c = |Vdir.N| at i / 16
H_BINS = 32  # layer bins over one cell: nodes h = n / 32, n = 0 .. 32
HARMONICS = 6  # Fourier harmonics of the layer mean the shader sums
SIGMA_MAX = 1024.0  # the box over h is clamped to this many cells (sinc < 3e-4 beyond)
C_MIN = 1.0 / 16.0  # flake-area stretch 1/c is capped at 16 (the cell clips it anyway)
# Point-sample weight alpha = 1 / (1 + A / (KAPPA a_f)): A the footprint area in cells^2,
# a_f the flake's area; below ALPHA_CUT the point sample is faded out and not evaluated.
# The cut (0.3, 0.4), not the earlier (0.05, 0.1): measured on the paper's plane at 960x540
# against the converged reference it errs less (docs/quality.md, "The weight curve"), and
# instances whose alpha is below 0.3 skip their noise and cell.
KAPPA = 1.0
AREA_MIN = 1e-30  # floor of the flake area a_f (tau -> 0), so that A / a_f is never 0 / 0
ALPHA_CUT = (0.3, 0.4)
# The harmonics a material's layer mean keeps: FEW_HARMONICS when the others' amplitudes sum
# to at most HARMONIC_TOL of the volume mean M in every row (H moves by at most 1% of M:
# small jittered flakes, whose layers are smooth), else all HARMONICS. Two counts only,
# since the count is a literal of the shader variant (a program per count).
HARMONIC_TOL = 0.01
FEW_HARMONICS = 3
_XZ = 32  # quadrature points per in-plane axis of the table integral
_JITTER_BINS = 24
_AZIMUTHS = np.pi * (np.arange(4) + 0.5) / 4.0  # in-plane view directions t, averaged


@lru_cache(maxsize=1)
def _noise_values() -> np.ndarray:
    """20000 values of perlin3 at fixed uniform points: its value distribution."""
    rng = np.random.default_rng(20250117)
    return perlin3(rng.uniform(0.0, 256.0, size=(20000, 3)))


def jitter_distribution(jitter: float, noise_density: float) -> tuple[np.ndarray, np.ndarray]:
    """Values and weights of a cell's jitter fract(p_n eta + 0.5) (eq 6), eta = perlin3.

    Without jitter (p_n or p_d = 0) every cell has 0.5. Otherwise the histogram of the jitter
    of 20000 noise values over 24 bins, each bin at its centre (read-only arrays, cached).
    """
    return _jitter_histogram(float(jitter) if noise_density != 0.0 else 0.0)


@lru_cache(maxsize=1024)
def _jitter_histogram(jitter: float) -> tuple[np.ndarray, np.ndarray]:
    if jitter == 0.0:
        values, weights = np.array([0.5]), np.array([1.0])
    else:
        arg = np.float64(jitter) * _noise_values() + 0.5
        j = arg - np.floor(arg)
        counts, _ = np.histogram(j, bins=_JITTER_BINS, range=(0.0, 1.0))
        keep = counts > 0
        centres = (np.arange(_JITTER_BINS) + 0.5) / _JITTER_BINS
        values, weights = centres[keep], counts[keep] / counts.sum()
    values.setflags(write=False)
    weights.setflags(write=False)
    return values, weights


def layer_means_direct(tau: float, falloff: float, jitter_values: np.ndarray,
                       jitter_weights: np.ndarray) -> np.ndarray:
    """H(h_b; c_i) / peak at the 32 bin centres h_b and 17 cosines c_i: (17, 32), by the plain
    quadrature over every point (0.3 s a call). The specification `_layer_means` computes
    faster; tests/test_footprint_table.py checks that the two agree."""
    g = (np.arange(_XZ) + 0.5) / _XZ
    x, z = np.meshgrid(g, g, indexing="ij")
    x, z = x.ravel(), z.ravel()
    h = (np.arange(H_BINS) + 0.5) / H_BINS
    out = np.zeros((C_NODES, H_BINS))
    centre = 0.75 - 0.5 * jitter_values  # dp = u + 0.5 j - 0.75 = u - centre
    dy2 = (h[:, None] - centre[None, :]) ** 2  # (h, j)
    dx = x[None, :] - centre[:, None]  # (j, xz)
    dz = z[None, :] - centre[:, None]
    for i in range(C_NODES):
        c = i / (C_NODES - 1)
        acc = np.zeros((H_BINS, len(centre)))
        for phi in _AZIMUTHS:
            tx, tz = np.cos(phi), np.sin(phi)
            along = dx * tx + dz * tz  # the view-tangent component, scaled by c (eq 8)
            across2 = dx * dx + dz * dz - along * along
            inplane = across2 + (c * along) ** 2  # (j, xz)
            delta = dy2[:, :, None] + inplane[None, :, :]  # (h, j, xz)
            ratio = np.clip(1.0 - delta / tau, 0.0, None)
            acc += (ratio ** falloff).mean(axis=-1)
        out[i] = (acc / len(_AZIMUTHS)) @ jitter_weights
    return out


# The fast path: every jitter centre a table can use is one of 25 (the 24 histogram bins of
# `jitter_distribution`, or 0.5 without jitter), and the squared in-plane distances of the
# quadrature points to a centre depend on nothing else. They are computed and sorted once.
_CENTRE_JITTERS = np.append((np.arange(_JITTER_BINS) + 0.5) / _JITTER_BINS, 0.5)
_CENTRE_INDEX = {float(v): i for i, v in enumerate(_CENTRE_JITTERS)}
FAST_FALLOFF_MAX = 8  # integer falloffs up to this take the prefix-sum path


@lru_cache(maxsize=1)
def _sorted_inplane() -> np.ndarray:
    """Squared in-plane distances of the 4 x 1024 quadrature points (azimuths x points) to
    the flake centre of each of the 25 jitters, per cosine c_i, sorted: (17, 25, 4096)."""
    g = (np.arange(_XZ) + 0.5) / _XZ
    x, z = np.meshgrid(g, g, indexing="ij")
    x, z = x.ravel(), z.ravel()
    centre = 0.75 - 0.5 * _CENTRE_JITTERS
    dx = x[None, :] - centre[:, None]  # (j, xz)
    dz = z[None, :] - centre[:, None]
    rows = np.empty((C_NODES, len(centre), len(_AZIMUTHS), _XZ * _XZ))
    for i in range(C_NODES):
        c = i / (C_NODES - 1)
        for a, phi in enumerate(_AZIMUTHS):
            tx, tz = np.cos(phi), np.sin(phi)
            along = dx * tx + dz * tz  # the same float operations as layer_means_direct
            across2 = dx * dx + dz * dz - along * along
            rows[i, :, a] = across2 + (c * along) ** 2
    rows = np.sort(rows.reshape(C_NODES, len(centre), -1), axis=-1)
    rows.setflags(write=False)
    return rows


@lru_cache(maxsize=FAST_FALLOFF_MAX + 1)
def _power_prefix(k: int) -> np.ndarray:
    """Prefix sums of v^k along each sorted row, with a leading 0: (17, 25, 4097)."""
    rows = _sorted_inplane()
    out = np.zeros(rows.shape[:-1] + (rows.shape[-1] + 1,))
    np.cumsum(rows ** k if k else np.ones_like(rows), axis=-1, out=out[..., 1:])
    out.setflags(write=False)
    return out


def _count_below(rows: np.ndarray, row: np.ndarray, needle: np.ndarray) -> np.ndarray:
    """How many values of sorted `rows[row]` are < `needle`, elementwise (row and needle
    broadcast; rows hold a power of two of values): a branchless bisection over all needles
    at once, one gather per halving (a searchsorted call per row costs more in overhead)."""
    width = rows.shape[1]
    assert width & (width - 1) == 0
    row, needle = np.broadcast_arrays(row, needle)
    flat = rows.ravel()
    base = (row * width - 1).ravel()
    needle = needle.ravel()
    pos = np.zeros(needle.shape, np.int64)
    step = width
    while step > 1:
        step //= 2
        pos += step * (flat[base + pos + step] < needle)
    return (pos + (flat[base + pos + 1] < needle)).reshape(row.shape)


def _layer_means(tau: float, falloff: float, jitter_values: np.ndarray,
                 jitter_weights: np.ndarray) -> np.ndarray:
    """`layer_means_direct`, by prefix sums for an integer falloff F <= 8 (else the direct sum).

    A point adds (1 - (dy^2 + v) / tau)^F = ((s - v) / tau)^F with s = tau - dy^2 when v < s,
    else 0. With the in-plane distances v sorted, the points of layer h are a prefix of the
    row (one searchsorted), and the binomial expansion sum_k C(F, k) s^(F-k) (-v)^k turns
    their sum into prefix sums of v^k: O(F) a layer instead of 4096 powers. Exact algebra;
    the floats differ from the direct sum by rounding only (to about 1e-13 of the peak).
    """
    jitter_values = np.asarray(jitter_values, np.float64)
    cols = [_CENTRE_INDEX.get(float(v)) for v in jitter_values]
    fall = int(falloff) if float(falloff).is_integer() else 0
    if not 1 <= fall <= FAST_FALLOFF_MAX or None in cols:
        return layer_means_direct(tau, falloff, jitter_values, jitter_weights)
    cols = np.array(cols)
    rows = _sorted_inplane()
    n_c, n_all, width = rows.shape
    h = (np.arange(H_BINS) + 0.5) / H_BINS
    centre = 0.75 - 0.5 * jitter_values
    budget = np.float64(tau) - (h[None, :] - centre[:, None]) ** 2  # s at (j, h)
    # Only layers the flake reaches (s > 0) have points to sum: the rest stay 0.
    jj, hh = np.nonzero(budget > 0.0)
    total = np.zeros((n_c, len(cols), H_BINS))
    if len(jj):
        s = budget[jj, hh][None, :]  # (1, active)
        row = np.arange(n_c)[:, None] * n_all + cols[jj][None, :]  # (c, active)
        count = _count_below(rows.reshape(-1, width), row, s)
        at = row * (width + 1) + count  # index into the flattened prefix tables
        ratio = s / tau
        acc = np.zeros(count.shape)
        binom = 1.0
        for k in range(fall + 1):
            prefix = count if k == 0 else _power_prefix(k).ravel()[at]
            acc += binom * ratio ** (fall - k) * prefix / np.float64(tau) ** k
            binom *= -(fall - k) / (k + 1.0)
        total[:, jj, hh] = acc
    means = total / width  # the mean over azimuths and points
    return np.einsum("ijh,j->ih", means, np.asarray(jitter_weights, np.float64))


def _layer_means_many(taus, fall: int, jitter_values: np.ndarray,
                      jitter_weights: np.ndarray) -> list[np.ndarray]:
    """`_layer_means` of several taus that share an integer falloff 1 <= F <= 8 and a jitter
    distribution, together: the same values bit for bit (the same float operations on each
    element; tests/test_footprint_table.py checks it), at a fraction of the cost per table.
    A jitter at a time: its needles s (every table's layers) sorted once; only those the flake
    reaches (s > 0, the sorted suffix) are counted, by one searchsorted per quadrature row,
    and summed there. Working a jitter at a time keeps the temporaries small (a few hundred
    KB, reused from the heap): one pass over all layers at once needed ~70 MB of fresh memory
    a call, whose page faults cost more than the arithmetic on this machine."""
    jitter_values = np.asarray(jitter_values, np.float64)
    cols = np.array([_CENTRE_INDEX[float(v)] for v in jitter_values])
    rows = _sorted_inplane()
    n_c, n_all, width = rows.shape
    n_t, n_j = len(taus), len(cols)
    h = (np.arange(H_BINS) + 0.5) / H_BINS
    centre = 0.75 - 0.5 * jitter_values
    budget = np.stack([np.float64(tau) - (h[None, :] - centre[:, None]) ** 2 for tau in taus])
    tau_of_needle = np.repeat(np.asarray(taus, np.float64), H_BINS)
    tau_powers = [np.repeat([np.float64(tau) ** k for tau in taus], H_BINS)
                  for k in range(fall + 1)]
    prefixes = [None] + [_power_prefix(k).ravel() for k in range(1, fall + 1)]
    row_base = np.arange(n_c)[:, None] * n_all
    means = np.zeros((n_t, n_c, n_j, H_BINS))
    for j, col in enumerate(cols):
        needles = budget[:, j, :].ravel()  # (tau, h) row-major
        order = np.argsort(needles, kind="stable")
        first = int(np.searchsorted(needles[order], 0.0, side="right"))
        if first == needles.size:  # the flake reaches no layer of this jitter
            continue
        live = order[first:]
        s = needles[live]  # sorted, > 0
        count = np.empty((n_c, live.size), np.int64)  # values of row (c, j) below s
        for c in range(n_c):
            count[c] = np.searchsorted(rows[c, col], s, side="left")
        at = (row_base + col) * (width + 1) + count  # into the flattened prefix tables
        ratio = s / tau_of_needle[live]
        acc = np.zeros(count.shape)
        binom = 1.0
        for k in range(fall + 1):
            prefix = count if k == 0 else prefixes[k][at]
            acc += binom * ratio ** (fall - k) * prefix / tau_powers[k][live]
            binom *= -(fall - k) / (k + 1.0)
        tt, hh = np.divmod(live, H_BINS)
        means[tt, :, j, hh] = (acc / width).T  # the mean over azimuths and points
    weights = np.asarray(jitter_weights, np.float64)
    return [np.einsum("ijh,j->ih", means[t], weights) for t in range(n_t)]


# A table is 17 x 33 floats: thousands of materials' tables fit in a few MB.
TABLE_CACHE_SIZE = 4096


def _table_inputs(params) -> tuple[float, float, float]:
    """What a table depends on: tau, falloff and the jitter distribution, which depends on
    p_n alone once p_d is not 0 (so materials differing in p_d share one table)."""
    jitter = float(params.jitter) if float(params.noise_density) != 0.0 else 0.0
    return float(params.tau), float(params.falloff), jitter


_TABLES: OrderedDict[tuple[float, float, float], np.ndarray] = OrderedDict()  # LRU
_TABLES_LOCK = threading.Lock()  # the reference and a renderer may share the cache


def _cumulative(means: np.ndarray) -> np.ndarray:
    table = np.zeros((C_NODES, H_BINS + 1))
    table[:, 1:] = np.cumsum(means, axis=1) / H_BINS
    table.setflags(write=False)
    return table


def _store(key: tuple[float, float, float], table: np.ndarray) -> np.ndarray:
    with _TABLES_LOCK:
        _TABLES[key] = table
        while len(_TABLES) > TABLE_CACHE_SIZE:
            _TABLES.popitem(last=False)
    return table


def _cached(key: tuple[float, float, float]) -> np.ndarray | None:
    with _TABLES_LOCK:
        found = _TABLES.get(key)
        if found is not None:
            _TABLES.move_to_end(key)
        return found


def _mean_table_cached(tau: float, falloff: float, jitter: float) -> np.ndarray:
    key = (tau, falloff, jitter)
    found = _cached(key)
    if found is not None:
        return found
    if not tau > 0.0:
        return _store(key, np.zeros((C_NODES, H_BINS + 1)))
    if np.isinf(tau):
        means = np.ones((C_NODES, H_BINS))  # every point sits at a flake's peak
    else:
        values, weights = jitter_distribution(jitter, 1.0)
        means = _layer_means(tau, falloff, values, weights)
    return _store(key, _cumulative(means))


def prefetch_tables(params_list) -> int:
    """Compute the tables of every params in `params_list` not cached yet, those that share
    a falloff and jitter in one `_layer_means_many` pass (a renderer calls this once a frame
    with its materials, so that a stage of many materials does not pay a table at a time).
    The tables are those `mean_table` computes alone, bit for bit. Returns how many."""
    groups: dict[tuple[float, float], list[float]] = {}
    for params in params_list:
        tau, falloff, jitter = _table_inputs(params)
        fall = int(falloff) if float(falloff).is_integer() else 0
        if (_cached((tau, falloff, jitter)) is not None or not 0.0 < tau < np.inf
                or not 1 <= fall <= FAST_FALLOFF_MAX):
            continue
        taus = groups.setdefault((falloff, jitter), [])
        if tau not in taus:
            taus.append(tau)
    done = 0
    for (falloff, jitter), taus in groups.items():
        if len(taus) < 2:  # one table: `_layer_means` alone is cheaper
            continue
        values, weights = jitter_distribution(jitter, 1.0)
        if any(float(v) not in _CENTRE_INDEX for v in values):
            continue
        for tau, means in zip(taus, _layer_means_many(taus, int(falloff), values, weights)):
            _store((tau, falloff, jitter), _cumulative(means))
            done += 1
    return done


def clear_table_caches() -> None:
    """Forget every computed table (the bench's cold frames compute them again)."""
    with _TABLES_LOCK:
        _TABLES.clear()
    _fourier_cached.cache_clear()


def mean_table(params) -> np.ndarray:
    """The cumulative layer-mean table T (17, 33) of I / peak for `params` (see module doc)."""
    return _mean_table_cached(*_table_inputs(params))


def flake_mean_analytic(tau: float, falloff: float) -> float:
    """Volume mean of I / peak over a cell for an unclipped, unstretched flake (c = 1):
    4 pi R^3 B(3/2, f + 1) / 2 with R^2 = tau (valid while R < 0.25, the ball stays inside)."""
    from math import gamma, pi
    beta = gamma(1.5) * gamma(falloff + 1.0) / gamma(falloff + 2.5)
    return 4.0 * pi * tau ** 1.5 * beta / 2.0


def fourier_table(params) -> np.ndarray:
    """The layer mean H(h; c) / peak as a Fourier series, (17, 1 + 2 HARMONICS):
    row i (c = i / 16) holds [M, a_1, b_1, .., a_6, b_6] with
    H(h) = M + sum_n a_n cos(2 pi n h) + b_n sin(2 pi n h), from the 32 bin means of
    `mean_table` (each harmonic divided by the bin average's sinc(n / 32)). M is the volume
    mean exactly; 6 harmonics keep H to about 1% of M (5% without jitter, where the layers
    are sharp). The highest harmonics whose amplitudes sum to at most HARMONIC_TOL M are
    set to 0 (`harmonic_count` is what is left: the shader sums only those)."""
    return _fourier_cached(*_table_inputs(params))


@lru_cache(maxsize=1)
def _fourier_basis() -> tuple[np.ndarray, np.ndarray]:
    """(HARMONICS, 32) rows 2 cos(2 pi n h_b) / (32 sinc(n / 32)) and the same with sin: the
    bin means times these give a_n, b_n."""
    centres = (np.arange(H_BINS) + 0.5) / H_BINS
    n = np.arange(1, HARMONICS + 1)[:, None]
    scale = 2.0 / (H_BINS * np.sinc(n / H_BINS))
    return scale * np.cos(2 * np.pi * n * centres), scale * np.sin(2 * np.pi * n * centres)


@lru_cache(maxsize=TABLE_CACHE_SIZE)
def _fourier_cached(tau: float, falloff: float, jitter: float) -> np.ndarray:
    means = np.diff(_mean_table_cached(tau, falloff, jitter), axis=1) * H_BINS
    cos_basis, sin_basis = _fourier_basis()
    a, b = means @ cos_basis.T, means @ sin_basis.T
    table = np.empty((C_NODES, 1 + 2 * HARMONICS))
    table[:, 0] = means.mean(axis=1)
    table[:, 1::2], table[:, 2::2] = a, b
    table[:, 1 + 2 * _kept_harmonics(table):] = 0.0
    table.setflags(write=False)
    return table


def _kept_harmonics(table: np.ndarray) -> int:
    """FEW_HARMONICS if the dropped tail, sum over n > FEW_HARMONICS of |(a_n, b_n)|, is at
    most HARMONIC_TOL M in every row, else HARMONICS."""
    amplitude = np.hypot(table[:, 1::2], table[:, 2::2])  # (rows, HARMONICS)
    tail = amplitude[:, FEW_HARMONICS:].sum(axis=1)
    return FEW_HARMONICS if np.all(tail <= HARMONIC_TOL * np.abs(table[:, 0])) else HARMONICS


def harmonic_count(table: np.ndarray) -> int:
    """How many leading harmonics of a `fourier_table` are not all zero: the shader's loop
    bound (the rest add exactly 0)."""
    nonzero = np.any(table[:, 1::2] != 0.0, axis=0) | np.any(table[:, 2::2] != 0.0, axis=0)
    return int(np.nonzero(nonzero)[0].max() + 1) if nonzero.any() else 0


def layer_box_mean(table: np.ndarray, h: np.ndarray, sigma: np.ndarray, c: np.ndarray
                   ) -> np.ndarray:
    """Expected I / peak over a footprint: `layer_box_series` clamped at >= 0."""
    return np.maximum(layer_box_series(table, h, sigma, c), 0.0)


def layer_box_series(table: np.ndarray, h: np.ndarray, sigma: np.ndarray, c: np.ndarray
                     ) -> np.ndarray:
    """The mean of H over the box [h - s/2, h + s/2], s = min(sigma, 1024), as its
    truncated Fourier series M + sum_n sinc(n s) (a_n cos 2 pi n h + b_n sin 2 pi n h),
    with the coefficients of `fourier_table` linear in c between rows; not clamped (a
    grid instance clamps the sum over its seeds)."""
    h = np.asarray(h, np.float64)
    s = np.minimum(np.asarray(sigma, np.float64), SIGMA_MAX)
    ci = np.clip(np.asarray(c, np.float64), 0.0, 1.0) * (C_NODES - 1)
    i0 = np.minimum(np.floor(ci), C_NODES - 2).astype(np.int64)
    fc = (ci - i0)[..., None]
    coef = table[i0] * (1.0 - fc) + table[i0 + 1] * fc
    out = coef[..., 0]
    for n in range(1, harmonic_count(table) + 1):  # the rest are 0
        angle = 2.0 * np.pi * n * h
        out = out + np.sinc(n * s) * (coef[..., 2 * n - 1] * np.cos(angle)
                                      + coef[..., 2 * n] * np.sin(angle))
    return out


def point_weight(area_cells: np.ndarray, c: np.ndarray, tau: float) -> np.ndarray:
    """Weight alpha' of the point sample against the expected value, in [0, 1].

    alpha = 1 / (1 + A / (KAPPA a_f)) with A the footprint area in cells^2 and
    a_f = min(pi tau / max(c, 1/16), 1) the (stretched) flake's area; alpha' = alpha
    smoothstep(ALPHA_CUT, alpha), so that small weights fade to exactly 0 (not evaluated);
    a_f is at least 1e-30 cells^2 (tau -> 0: no flake, any weight gives 0).
    """
    a_f = np.clip(np.pi * np.float64(min(tau, 1.0)) / np.maximum(c, C_MIN), AREA_MIN, 1.0)
    alpha = 1.0 / (1.0 + np.asarray(area_cells, np.float64) / (KAPPA * a_f))
    lo, hi = ALPHA_CUT
    t = np.clip((alpha - lo) / (hi - lo), 0.0, 1.0)
    return alpha * t * t * (3.0 - 2.0 * t)


def plane_hits(origins: np.ndarray, dirs: np.ndarray, v0: np.ndarray, v1: np.ndarray,
               v2: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    """Hits (S, 3) of rays with the (infinite) planes of their triangles; a ray (near)
    parallel to the plane, or a degenerate triangle, gives `fallback` (zero footprint)."""
    n = np.cross(v1 - v0, v2 - v0)
    nd = np.einsum("ij,ij->i", n, dirs)
    nn = np.einsum("ij,ij->i", n, n)
    ok = np.abs(nd) > 1e-12 * np.sqrt(nn)
    t = np.divide(np.einsum("ij,ij->i", n, v0 - origins), nd, out=np.zeros_like(nd), where=ok)
    hit = origins + t[:, None] * dirs
    return np.where(ok[:, None], hit, fallback)


def quad_neighbours(rows: np.ndarray, cols: np.ndarray, height: int
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sample-grid (row, col) pairs that GLSL fine derivatives difference, for image rows
    (row 0 at the top): returns x_lo, x_hi columns and y_lo, y_hi image rows (GL y = H-1-row;
    dP/dx = P(row, x_hi) - P(row, x_lo), dP/dy = P(y_hi, col) - P(y_lo, col))."""
    x_lo = cols - (cols & 1)
    gl_y = (height - 1) - rows
    gl_lo = gl_y - (gl_y & 1)
    return x_lo, x_lo + 1, (height - 1) - gl_lo, (height - 1) - (gl_lo + 1)
