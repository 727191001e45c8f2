"""Float64 reference of the multi-grid flake intensity I_total (canonical steps 1-6).

Implements docs/model.md Part 1 (the canonical reading, "For each seed") plus what its Part 2 adds
(size, falloff, peak, per-flake colour variation, distance fade, r_s from pcg3d), written
independently of the GLSL shader so that tests can compare two implementations of one function.
Inputs P, C, N are in sparkle space, metres; everything is vectorised over points (..., 3).

With the paper's parameters (size 1, falloff 1, peak 20, no colour variation, no fade, 3 seeds,
3 instances) the result is exactly the canonical reading: the additions only generalise it.

Stiff and extreme cases (the list at the end of docs/model.md Part 1) and how this code survives
them. No NaN or Inf leaves for finite inputs and parameters in their PARAMETERS ranges;
`I_total <= peak * seeds * instances` (x (1 + colorVariation) per RGB component):

| case | what could break | what the reference does |
|---|---|---|
| camera on the surface, dist -> 0 | Vdir = 0/0 | z = floor(log2 3 / log2 1.3) = 4, zeta = 0.08561, l finite; P == C gives Vdir = 0 (zero vector kept zero), so v = 0 and t = 0 (rho = dp) |
| camera very far (1e6 m and beyond) | 1.3^z overflow | z = 48 at 1e6 m; dist is clamped to 1e300 m so 1.3^z <= ~1e300 stays finite; fract wraps v |
| normal incidence, t -> 0 | (dp.t) t / (t.t) = 0/0 | rho = dp when t.t <= 1e-12; the stretch term tends to 0 there (its size is about \\|dp\\| t.t / 2), so the switch is continuous to 1e-12 |
| grazing view, N.V -> 0 | none in I_total | no division by N.V in steps 1-6 (\\|Vdir.N\\| - 1 -> -1 removes dp's t-component) |
| \\|v + r_s\\| = 0 | 0/0 | the view term p_v (v + r_s)/\\|v + r_s\\| is taken as 0 |
| tau >= 1 (large p_s or size) | none | every point within sqrt(tau) of a flake centre sparkles; tau = inf (p_s > ~1e154) gives I = peak without inf/inf |
| tau -> 0 (small p_s) | (tau - delta)/tau with tau = 0 | delta < tau never holds, I = 0, no division |
| p_n, p_d huge (1e8 ...) | fract of huge numbers, noise at huge points | float64 fract is exact; noise coordinates are clamped to +-2^60, which changes no noise value (from 2^60 on every float64 is a multiple of 256: lattice index 0, fraction 0, for perlin3 and for the texture) and keeps inf and 0*inf from forming |
| P far from the origin (1e5, 1e6 m) | fract(p) loses digits | float64 keeps ~1e-7 cell units at p ~ 5e8 (P = 1e6 m); \\|p\\| beyond 2^62 (no fractional digit left anyway) is clamped so inf never forms |
| zero-length normal, zero-area triangle | N/\\|N\\| = 0/0 | N is normalised with a zero vector kept zero: Vdir.N = 0, t = Vdir, rho = dp - (dp.Vdir) Vdir |
| grazing view in Ward (ward.py) | alpha = sqrt(k_s N.L / N.V) -> inf | s = 0 for N.V <= 0; alpha uses max(N.V, 1e-4) |
| grazing light (ward.py) | none | s = 0 for N.L <= 0; s -> 0 like (N.L)^1.5 as N.L -> 0+ |
| H.N -> -1 (ward.py) | 1 / (1 + H.N) | 1 + H.N is clamped to >= 1e-6 (never active for lit unit vectors, where H.N > 0); L = -V gives H = 0 |
| roughness -> 0 (ward.py) | beta -> inf times gamma -> 0 = NaN | log s = log alpha + log beta - 2 (t1^2 + t2^2)/(1 + H.N), then exp; t^2 = inf gives s = 0; a_x, a_y >= 1e-6; log s capped at 40 (s <= 2.4e17, as the shader) |
| degenerate tangents: T = 0, T parallel to N, no UVs (ward.py) | B = N x T = 0 | T is made orthogonal to N and unit; when \\|T - (T.N) N\\| <= 1e-6 \\|T\\| the tangent of the Duff et al. 2017 orthonormal basis of N is used (with a_x = a_y the choice does not matter) |
"""
from __future__ import annotations

import numpy as np

from ..core.params import FOOTPRINT_QUALITIES, SMOOTH_QUALITIES, SparkleParams, tau_of
from ..core import methods, pcg
from ..core.perlin import perlin3, texture_noise
from ..core.vec import as_vectors, dot, safe_normalize

LOG2_1_3 = 0.37851162325  # the paper's constant for log2(1.3) (eq 2)
INSTANCE_ORDER = (0, -1, 1)  # grid instances i, in the order gridCount takes them
NOISES = ("perlin", "texture")
# Guards (see the module docstring).
DIST_MAX = 1.0e300  # metres; keeps 1.3^z finite
STRETCH_MIN_TT = 1.0e-12  # t.t at or below this counts as normal incidence: rho = dp
GRID_LIMIT = 2.0 ** 62  # |p| clamp: float64 has no fractional digit left far below this
NOISE_LIMIT = 2.0 ** 60  # |q| clamp: changes no noise value (see the module docstring)
COEFF_LIMIT = 1.0e300  # clamp of scalar coefficients so that 0 * coefficient is never 0 * inf


def grid_level(dist: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Level (eq 2): `z = floor(log2(0.3 dist + 3) / log2 1.3)`, `zeta = (1.3^z - 2) / 10`.

    `dist` in metres (>= 0). Returns (z, zeta), float64 arrays of dist's shape; z >= 4.
    """
    d = np.minimum(np.asarray(dist, dtype=np.float64), DIST_MAX)
    z = np.floor(np.log2(0.3 * d + 3.0) / LOG2_1_3)
    return z, (1.3 ** z - 2.0) / 10.0


def instance_level(zeta: np.ndarray, instance: int) -> np.ndarray:
    """`l_i = (1.2 + 5 i) / (10 zeta)` (eq 2); negative for i = -1, as the paper has it."""
    return (1.2 + 5.0 * instance) / (10.0 * np.asarray(zeta, dtype=np.float64))


def remapped_view(vdir: np.ndarray, zeta: np.ndarray) -> np.ndarray:
    """Eq 3: `v = zeta Vdir`, then `v = sign(v) fract(|v|)` per component."""
    v = np.asarray(zeta)[..., None] * vdir
    a = np.abs(v)
    return np.sign(v) * (a - np.floor(a))


def fade_factor(dist: np.ndarray, fade_distance: float) -> np.ndarray:
    """Distance fade (docs/model.md): `exp2(-dist / f)` for f > 0, else 1."""
    d = np.asarray(dist, dtype=np.float64)
    if fade_distance <= 0.0:
        return np.ones_like(d)
    with np.errstate(over="ignore"):  # dist / f -> inf gives the correct limit exp2(-inf) = 0
        return np.exp2(-(d / np.float64(fade_distance)))


def flake_tint(cell: np.ndarray, seed_index: int, instance: int, seed: int,
               variation: float) -> np.ndarray:
    """Per-flake colour factor `mix((1,1,1), 2u, v)` (docs/model.md), shape (..., 3).

    `u = pcg3d(m + (1013 s, 7919 (i + 1), seed)) / 2^32` with `m = cell mod 65536` per
    component; the mean of 2u is 1, so the mean tint is 1 for every v.
    """
    cell = np.asarray(cell, dtype=np.float64)
    if variation == 0.0:
        return np.ones(cell.shape, dtype=np.float64)
    m = np.mod(cell, 65536.0).astype(np.int64)
    key = m + np.array([1013 * seed_index, 7919 * (instance + 1), seed], dtype=np.int64)
    u = pcg.pcg3d(key).astype(np.float64) / pcg.TWO_POW_32
    return (1.0 - variation) + 2.0 * u * variation


class _View:
    """Per-point terms that do not depend on the seed or the instance."""

    def __init__(self, P, C, N, dist):
        P = as_vectors(P, "P")
        C = as_vectors(C, "C")
        N = as_vectors(N, "N")
        shape = np.broadcast_shapes(P.shape, C.shape, N.shape)
        self.P = np.broadcast_to(P, shape)
        self.vdir, length = safe_normalize(self.P - C)
        if dist is None:
            self.dist = length
        else:
            d = np.asarray(dist, dtype=np.float64)
            if not np.all(np.isfinite(d)) or np.any(d < 0):
                raise ValueError("dist must be finite and >= 0")
            self.dist = np.broadcast_to(d, shape[:-1])
        _, self.zeta = grid_level(self.dist)
        self.v = remapped_view(self.vdir, self.zeta)
        n, _ = safe_normalize(np.broadcast_to(N, shape))
        self.n = n
        self.vn = dot(self.vdir, n)
        self.t = self.vdir - self.vn[..., None] * n
        self.tt = dot(self.t, self.t)


def grid_position(view: _View, r_s: np.ndarray, instance: int, params: SparkleParams
                  ) -> np.ndarray:
    """Eq 4: `p = p_s l P + p_v (v + r_s) / |v + r_s|`; a zero |v + r_s| drops the view term.
    wang2016 uses Wang & Bowles' view term `p_v v / |v|`, without the per-seed r_s."""
    p_s = np.float64(params.scale)
    level = instance_level(view.zeta, instance)
    offset = 0.0 if methods.get(params.method).wang_view else np.asarray(r_s, dtype=np.float64)
    w, _ = safe_normalize(view.v + offset)
    with np.errstate(over="ignore"):  # overflow to inf is clamped on the next lines
        spatial = np.clip(p_s * level, -COEFF_LIMIT, COEFF_LIMIT)[..., None] * view.P
        viewed = np.float64(params.view_influence) * w
    return np.clip(np.clip(spatial, -GRID_LIMIT, GRID_LIMIT)
                   + np.clip(viewed, -GRID_LIMIT, GRID_LIMIT), -GRID_LIMIT, GRID_LIMIT)


def _noise(q: np.ndarray, noise: str, noise_texels: np.ndarray | None) -> np.ndarray:
    if noise == "perlin":
        return perlin3(q)
    return texture_noise(q, noise_texels)


def _flake(view: _View, r_s: np.ndarray, instance: int, params: SparkleParams, noise: str,
           noise_texels: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """Canonical steps 3-6 for one seed vector and one instance: (I, cell floor(p))."""
    r_s = np.asarray(r_s, dtype=np.float64)
    p_s = np.float64(params.scale)
    p = grid_position(view, r_s, instance, params)
    cell = np.floor(p)
    # Eqs 5-7: q = (p_d / p_s) floor(p) r_s; dp = fract(p) + 0.5 fract(p_n eta + 0.5) - 0.75.
    if params.jitter == 0.0:
        eta = np.zeros(p.shape[:-1])  # p_n eta = 0 for any eta: the noise is not needed
    else:
        with np.errstate(over="ignore"):
            coeff = np.clip((np.float64(params.noise_density) / p_s) * r_s,
                            -COEFF_LIMIT, COEFF_LIMIT)
            q = np.clip(cell * coeff, -NOISE_LIMIT, NOISE_LIMIT)
        eta = _noise(q, noise, noise_texels)
    jitter_arg = np.float64(params.jitter) * eta + 0.5
    jitter = 0.5 * (jitter_arg - np.floor(jitter_arg))
    dp = (p - cell) + jitter[..., None] - 0.75
    # Eq 8, normalised reading: rho = dp + (|Vdir.N| - 1) (dp.t) t / (t.t).
    stretched = (view.tt > STRETCH_MIN_TT) & (params.grazing_stretch == "on")
    tt_safe = np.where(stretched, view.tt, 1.0)
    along = (np.abs(view.vn) - 1.0) * dot(dp, view.t) / tt_safe
    rho = np.where(stretched[..., None], dp + along[..., None] * view.t, dp)
    # Eqs 9-10 with size, peak and falloff.
    delta = dot(rho, rho)
    with np.errstate(over="ignore"):
        tau = tau_of(p_s, np.float64(params.size))
    if np.isinf(tau):
        return np.full(delta.shape, np.float64(params.peak)), cell
    inside = delta < tau
    ratio = np.where(inside, (tau - delta) / (tau if tau > 0 else 1.0), 0.0)
    intensity = np.where(inside, np.float64(params.peak) * ratio ** np.float64(params.falloff), 0.0)
    return intensity, cell


def _check_noise(noise: str, noise_texels: np.ndarray | None) -> None:
    if noise not in NOISES:
        raise ValueError(f"noise must be one of {', '.join(NOISES)}, got {noise!r}")
    if noise == "texture" and noise_texels is None:
        raise ValueError("noise='texture' needs noise_texels (see make_noise_texture)")


def _seed_vectors(params: SparkleParams, override: np.ndarray | None) -> np.ndarray:
    if override is None:
        return pcg.seed_vectors(params.seed, params.seed_count)
    r = np.asarray(override, dtype=np.float64)
    if r.ndim != 2 or r.shape[1] != 3 or not np.all(np.isfinite(r)):
        raise ValueError(f"seed_vectors must be a finite (S, 3) array, got shape {r.shape}")
    return r


def flake_intensity(P: np.ndarray, C: np.ndarray, N: np.ndarray, r_s: np.ndarray,
                    instance: int, params: SparkleParams, *, dist: np.ndarray | None = None,
                    noise: str = "perlin", noise_texels: np.ndarray | None = None
                    ) -> tuple[np.ndarray, np.ndarray]:
    """One term of the sum: I for seed vector `r_s` (3,) and grid instance `instance`.

    Returns (I of shape (...), the flake's cell floor(p) of shape (..., 3)); no colour
    variation and no fade (those apply to the sum, see `sparkle_intensity`).
    """
    _check_noise(noise, noise_texels)
    if instance not in INSTANCE_ORDER:
        raise ValueError(f"instance must be one of -1, 0, 1, got {instance!r}")
    return _flake(_View(P, C, N, dist), r_s, instance, params, noise, noise_texels)


def sparkle_intensity(P: np.ndarray, C: np.ndarray, N: np.ndarray, params: SparkleParams, *,
                      seed_vectors: np.ndarray | None = None, dist: np.ndarray | None = None,
                      noise: str = "perlin", noise_texels: np.ndarray | None = None,
                      return_rgb: bool = False,
                      footprint: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
    """I_total: the flake intensity summed over seeds and grid instances, with the fade.

    P (..., 3) shading points, C (3,) or (..., 3) camera, N (..., 3) normal (normalised here;
    a zero normal stays zero), all in sparkle space, metres. Seeds s = 0..seed_count-1 with
    `r_s = pcg3d(seed, s, 0)/2^32 - 0.5`, instances (0, -1, +1)[:grid_count].
    - `seed_vectors` (S, 3) replaces the r_s; its S rows are the seeds (seed_count is unused).
    - `dist` (scalar or (...)) replaces the LOD distance |P - C|, e.g. with the world-space
      distance in metres when sparkle space is object space; the fade uses the same distance.
    - `noise`: "perlin" (perlin3) or "texture" (`texture_noise` of `noise_texels`).
    - `return_rgb=False`: shape (...), the sum of I without colour variation (for
      colorVariation 0 this is the canonical I_total). `return_rgb=True`: shape (..., 3), the
      sum of I times each flake's tint (docs/model.md), not yet times params.color (the
      radiance applies the colour once, see `sparkle_radiance`); all three components equal
      the scalar when colorVariation is 0.
    - `footprint` (dP/dx, dP/dy), each (..., 3) in sparkle space: the sample's footprint axes
      (`footprint.py`), read by the footprint-aware quality modes; None is a zero footprint
      (the point sample). `params.quality` other than paper: see `quality_intensity`.
    `params.space` is the caller's business: this evaluates the multigrid model in the space
    its inputs are given in (`params.method` wang2016 changes only the view term, see
    `grid_position`; `params.grazing_stretch` off drops eq 8's stretch).
    """
    _check_noise(noise, noise_texels)
    view = _View(P, C, N, dist)
    r = _seed_vectors(params, seed_vectors)
    if params.quality != "paper":
        return quality_intensity(view, r, params, footprint, noise, noise_texels, return_rgb)
    shape = view.dist.shape + ((3,) if return_rgb else ())
    total = np.zeros(shape, dtype=np.float64)
    for s, r_s in enumerate(r):
        for instance in INSTANCE_ORDER[:params.grid_count]:
            intensity, cell = _flake(view, r_s, instance, params, noise, noise_texels)
            if return_rgb:
                total += intensity[..., None] * flake_tint(cell, s, instance, params.seed,
                                                           params.color_variation)
            else:
                total += intensity
    fade = fade_factor(view.dist, params.fade_distance)
    return total * (fade[..., None] if return_rgb else fade)


def lod_levels(dist: np.ndarray, smooth: bool) -> list[tuple[np.ndarray, np.ndarray]]:
    """The LOD levels a point blends, as (z, weight) pairs (docs/quality.md).

    Paper: one level `z = floor(x)`, `x = log2(0.3 dist + 3) / log2 1.3`, weight 1. Smooth:
    `z0 = floor(x)` with weight `1 - w` and `z0 + 1` with weight `w = fract(x)`, so that the
    blend is continuous in dist (at x = z0 + 1 it is level z0 + 1 alone on both sides).
    """
    d = np.minimum(np.asarray(dist, dtype=np.float64), DIST_MAX)
    x = np.log2(0.3 * d + 3.0) / LOG2_1_3
    z0 = np.floor(x)
    if not smooth:
        return [(z0, np.ones_like(z0))]
    w = x - z0
    return [(z0, 1.0 - w), (z0 + 1.0, w)]


def _view_at_level(view: _View, z: np.ndarray) -> _View:
    """A copy of `view` whose LOD level (zeta, and the remapped view vector v) is `z`."""
    other = object.__new__(_View)
    other.__dict__.update(view.__dict__)
    other.zeta = (1.3 ** z - 2.0) / 10.0
    other.v = remapped_view(view.vdir, other.zeta)
    return other


def quality_intensity(view: _View, r: np.ndarray, params: SparkleParams,
                      footprint: tuple[np.ndarray, np.ndarray] | None, noise: str,
                      noise_texels: np.ndarray | None, return_rgb: bool) -> np.ndarray:
    """I_total of the quality modes footprint, smoothlod and filtered (docs/quality.md).

    Each (level, seed, instance) term is `alpha' X + (1 - alpha') E`: X the paper's flake
    intensity, E = peak x the footprint's expected I/peak (`footprint.layer_box_series` over the
    dominant axis a of N, at h = fract(p_a), spread sigma = |k| (|dP/dx_a| + |dP/dy_a|)), and
    alpha' = `footprint.point_weight(k^2 |dP/dx x dP/dy|, |Vdir.N|, tau)` (1 without
    footprint awareness). The smooth LOD sums the levels of `lod_levels` with their weights.
    """
    from ..core import footprint as fp
    aware = params.quality in FOOTPRINT_QUALITIES
    smooth = params.quality in SMOOTH_QUALITIES
    shape = view.dist.shape
    if footprint is None:
        dx = dy = np.zeros(shape + (3,))
    else:
        dx = np.broadcast_to(as_vectors(footprint[0], "dP/dx"), shape + (3,))
        dy = np.broadcast_to(as_vectors(footprint[1], "dP/dy"), shape + (3,))
    with np.errstate(over="ignore"):
        sqrt_area = np.sqrt(np.minimum(np.linalg.norm(np.cross(dx, dy), axis=-1), 1e300))
    n_abs = np.abs(view.n)
    axis = np.argmax(n_abs, axis=-1)  # the first of equal components, as the shader does
    pick = lambda a: np.take_along_axis(a, axis[..., None], -1)[..., 0]  # noqa: E731
    spread = np.minimum(np.abs(pick(dx)) + np.abs(pick(dy)), 1e300)
    # c of eq 8; 1 (no stretch) with grazingStretch off.
    cos_view = np.abs(view.vn) if params.grazing_stretch == "on" else np.ones_like(view.vn)
    table = fp.fourier_table(params) if aware else None
    peak = np.float64(params.peak)
    total = np.zeros(shape + ((3,) if return_rgb else ()), dtype=np.float64)
    for z, level_weight in lod_levels(view.dist, smooth):
        lview = _view_at_level(view, z)
        lw = level_weight[..., None] if return_rgb else level_weight
        alphas = {}
        for instance in INSTANCE_ORDER[:params.grid_count]:
            if aware:
                with np.errstate(over="ignore"):
                    k = np.minimum(np.abs(np.float64(params.scale)
                                          * instance_level(lview.zeta, instance)), 1e150)
                    area = np.square(np.minimum(k * sqrt_area, 1e150))
                    sigma = np.minimum(k * spread, 1e300)
                alpha = fp.point_weight(area, cos_view, params.tau)
                # E of the instance: its seeds' layer means summed, then clamped at 0 (the
                # shader sums the seeds' harmonics first: sparkle_quality.glsl)
                series = sum(fp.layer_box_series(table, p_a - np.floor(p_a), sigma, cos_view)
                             for p_a in (pick(grid_position(lview, r_s, instance, params))
                                         for r_s in r))
                expected = (1.0 - alpha) * peak * np.maximum(series, 0.0)
                if return_rgb:
                    alpha, expected = alpha[..., None], expected[..., None]
                alphas[instance] = alpha
                total += lw * expected
        # X in the paper's order (seed, then instance): where alpha' = 1 (no footprint) E is
        # 0 and the sum is the paper's bit for bit
        for s, r_s in enumerate(r):
            for instance in INSTANCE_ORDER[:params.grid_count]:
                intensity, cell = _flake(lview, r_s, instance, params, noise, noise_texels)
                if return_rgb:
                    intensity = intensity[..., None] * flake_tint(
                        cell, s, instance, params.seed, params.color_variation)
                total += lw * (alphas[instance] * intensity if aware else intensity)
    fade = fade_factor(view.dist, params.fade_distance)
    return total * (fade[..., None] if return_rgb else fade)
