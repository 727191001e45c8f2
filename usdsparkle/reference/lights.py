"""Light irradiance E at shading points for the sparkle term (docs/model.md, UsdLux conventions).

Each light gives, per point P (..., 3) in world space, metres: `E` (..., 3) RGB, the
irradiance on a plane facing the light, and `L` (..., 3), the unit vector towards the light.
`LightData.radiance` already holds Le = intensity x 2^exposure x color (/ area when normalize);
the power factors and floors are core/light_power.py's.
- point / sphere (radius r): `E = Le pi r^2 / max(d^2, r^2)`, L towards the centre. A point
  light is a SphereLight with treatAsPoint: the same power from its centre, so the same formula
  (a radius of 0 carries no power: E = 0).
- rect (w x h) and disk (radius r), a point at the centre with the emitter's cosine:
  `E = Le A max(0, cos theta_e) / max(d^2, A / pi)`, cos theta_e = direction . (-L).
- distant (angular diameter theta): `E = Le 2 pi (1 - cos(theta/2))`, `E = Le` for theta = 0;
  L = -direction.
- dome: a light from the mirror direction `L = reflect(-V, N) = 2 (N.V) N - V`, `E = Le pi`;
  a textured dome multiplies Le by its texture in that direction, in the dome's frame, read
  from the prefiltered chain scene/environment.py builds at the level of `env_alpha` (the
  sparkle's Ward roughness), trilinear as the shader's textureLod.
A point at the light's centre (d = 0) gets L = 0, hence no sparkle (N.L = 0). `range` is
ignored: culling by range is an optimisation of the renderer.
"""
from __future__ import annotations

import numpy as np

from ..core.light_power import floor_d2, power_factor
from ..scene.environment import alpha_level, environment_map, sample_level
from ..scene.types import LightData
from .vec import as_vectors, dot, safe_normalize

LIGHT_KINDS = ("point", "sphere", "rect", "disk", "distant", "dome")
_TINY = 1.0e-300  # floor of squared distances: turns 0/0 (no power at d = 0) into 0


def light_irradiance(light: LightData, P: np.ndarray, *, N: np.ndarray | None = None,
                     V: np.ndarray | None = None, env_alpha: float = 0.0
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(E rgb (..., 3), L unit (..., 3)) of `light` at world points P (..., 3).

    A dome light needs the unit normal N and view vector V (towards the camera) for its
    mirror direction; the other kinds ignore them.
    """
    P = as_vectors(P, "P")
    le = np.asarray(light.radiance, dtype=np.float64)
    if le.shape != (3,) or not np.all(np.isfinite(le)):
        raise ValueError(f"{light.prim_path}: radiance must be 3 finite numbers, "
                         f"got {light.radiance!r}")
    kind = light.kind
    if kind in ("point", "sphere", "rect", "disk"):
        to_light, d = safe_normalize(np.asarray(light.position, dtype=np.float64) - P)
        floor = np.maximum(np.maximum(d * d, floor_d2(light)), _TINY)
        if kind in ("point", "sphere"):
            return (power_factor(light) / floor)[..., None] * le, to_light
        axis, _ = safe_normalize(np.asarray(light.direction, dtype=np.float64))
        cos_e = np.maximum(0.0, -dot(to_light, axis))
        return (power_factor(light) * cos_e / floor)[..., None] * le, to_light
    if kind == "distant":
        axis, _ = safe_normalize(np.asarray(light.direction, dtype=np.float64))
        shape = P.shape
        return (np.broadcast_to(power_factor(light) * le, shape).copy(),
                np.broadcast_to(-axis, shape).copy())
    if kind == "dome":
        if N is None or V is None:
            raise ValueError(f"{light.prim_path}: a dome light needs N and V for its mirror "
                             "direction")
        n, _ = safe_normalize(as_vectors(N, "N"))
        v, _ = safe_normalize(as_vectors(V, "V"))
        n, v = np.broadcast_arrays(n, v)
        mirror = 2.0 * dot(n, v)[..., None] * n - v
        shape = np.broadcast_shapes(P.shape, mirror.shape)
        mirror = np.broadcast_to(mirror, shape).copy()
        if light.texture_file:
            env = environment_map(light.texture_file)
            frame = np.stack([np.asarray(light.axis_u, np.float64),
                              np.asarray(light.axis_v, np.float64),
                              -np.asarray(light.direction, np.float64)], axis=1)
            texture = sample_level(env, mirror @ frame,  # frame^T m, row vectors
                                   alpha_level(env_alpha, env.levels))
            return power_factor(light) * le * texture, mirror
        return np.broadcast_to(power_factor(light) * le, shape).copy(), mirror
    raise ValueError(f"{light.prim_path}: unknown light kind {kind!r} "
                     f"(expected one of {', '.join(LIGHT_KINDS)})")
