"""Reference sparkle radiance: `color * intensity * I_total * sum over lights (s * E)`
(wang2016 with `wang:lighting` unlit: `color * intensity * I_total`, whatever the lights).

The float64 counterpart of the shader's sparkle term, for comparison tests and reference
images. I_total comes from `sparkle_intensity` (in sparkle space), s from `ward` and E, L from
`light_irradiance` (world space).
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..core import methods
from ..core.params import SparkleParams
from ..scene.types import LightData
from ..core.lights import light_irradiance
from ..core.vec import as_vectors, safe_normalize
from ..scene.environment import alpha_level, environment_map, sample_level
from .sparkle import sparkle_intensity
from .ward import ward


def dome_texture(light: LightData, env_alpha: float):
    """A textured dome's texture as a function of world directions (None for other lights):
    the prefiltered chain scene/environment.py builds, at the level of `env_alpha` (the
    sparkle's Ward roughness), trilinear as the shader's textureLod, in the dome's frame."""
    if light.kind != "dome" or not light.texture_file:
        return None
    env = environment_map(light.texture_file)
    frame = np.stack([np.asarray(light.axis_u, np.float64), np.asarray(light.axis_v, np.float64),
                      -np.asarray(light.direction, np.float64)], axis=1)
    return lambda mirror: sample_level(env, mirror @ frame, alpha_level(env_alpha, env.levels))


def _transform_points(m: np.ndarray, p: np.ndarray) -> np.ndarray:
    return p @ m[:3, :3].T + m[:3, 3]


def sparkle_radiance(P: np.ndarray, C: np.ndarray, N: np.ndarray, T: np.ndarray,
                     lights: Sequence[LightData], params: SparkleParams, *,
                     sparkle_from_world: np.ndarray | None = None,
                     seed_vectors: np.ndarray | None = None, dist: np.ndarray | None = None,
                     noise: str = "perlin", noise_texels: np.ndarray | None = None,
                     footprint: tuple[np.ndarray, np.ndarray] | None = None,
                     light_term=None, mean_intensity: np.ndarray | None = None) -> np.ndarray:
    """Sparkle radiance (..., 3) RGB at world points P with world camera C, normal N, tangent T.

    `sparkle_from_world` (4, 4), column-vector convention (p_s = M @ [p_w, 1]), maps world
    metres to sparkle space (object space in metres); None means sparkle space = world. The
    grid lookup runs on the transformed P, C and N (normals by the inverse transpose), the LOD
    distance and the fade use the world distance |P - C| unless `dist` is given, and the Ward
    term and the lights use the world vectors. No lights give zero radiance (the default
    camera light is the scene loader's business). `footprint` (dP/dx, dP/dy) in world metres
    is taken into sparkle space for the quality modes (docs/quality.md).
    `light_term(N, T, L, V)` replaces Ward's s per light, and `mean_intensity` (17 values of
    E[I_total] at c = |Vdir.N| = i / 16, in sparkle space) divides I_total (the hybrid's
    brightness-matched far parent, `usdsparkle.reference.glints`).
    """
    P = as_vectors(P, "P")
    C = as_vectors(C, "C")
    N = as_vectors(N, "N")
    T = as_vectors(T, "T")
    V, length = safe_normalize(C - P)
    if sparkle_from_world is None:
        grid_P, grid_C, grid_N = P, C, N
    else:
        m = np.asarray(sparkle_from_world, dtype=np.float64)
        if m.shape != (4, 4) or not np.all(np.isfinite(m)):
            raise ValueError("sparkle_from_world must be a finite (4, 4) matrix")
        grid_P, grid_C = _transform_points(m, P), _transform_points(m, C)
        grid_N = N @ np.linalg.inv(m[:3, :3])  # (M^-T n) for row vectors
        if footprint is not None:
            footprint = tuple(as_vectors(a, "footprint") @ m[:3, :3].T for a in footprint)
    intensity = sparkle_intensity(grid_P, grid_C, grid_N, params, seed_vectors=seed_vectors,
                                  dist=length if dist is None else dist, noise=noise,
                                  noise_texels=noise_texels, return_rgb=True,
                                  footprint=footprint)
    shape = intensity.shape
    if mean_intensity is not None:
        vdir, _ = safe_normalize(grid_P - grid_C)
        n_unit, _ = safe_normalize(grid_N)
        c = (np.abs(np.sum(vdir * n_unit, axis=-1)) if params.grazing_stretch == "on"
             else np.ones(shape[:-1]))
        ci = np.clip(c, 0.0, 1.0) * 16.0
        i0 = np.minimum(np.floor(ci), 15).astype(np.int64)
        table = np.asarray(mean_intensity, np.float64)
        mean = table[i0] * (1.0 - (ci - i0)) + table[i0 + 1] * (ci - i0)
        scale = np.divide(1.0, mean, out=np.zeros_like(mean), where=mean > 1e-30)
        intensity = intensity * scale[..., None]
    if methods.get(params.method).wang_view and params.wang_lighting == "unlit":
        # Wang & Bowles 2016: the sparkle is added independently of the lights.
        color = np.asarray(params.color, dtype=np.float64)
        return color * np.float64(params.intensity) * intensity
    env_alpha = params.env_alpha  # a textured dome is read at the Ward lobe's roughness
    lit = np.zeros(shape, dtype=np.float64)
    for light in lights:
        E, L = light_irradiance(light, P, N=N, V=V, texture=dome_texture(light, env_alpha))
        factor = ward(N, T, L, V, params) if light_term is None else light_term(N, T, L, V)
        lit += factor[..., None] * E
    color = np.asarray(params.color, dtype=np.float64)
    return color * np.float64(params.intensity) * intensity * lit
