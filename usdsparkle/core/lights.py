"""Light irradiance E at shading points (docs/model.md, UsdLux conventions): the one copy that
the float64 reference, the renderer's packed lights (render/lights.py) and the light culling
(scene/light_reach.py) read. A light is anything with LightData's fields (scene/types.py);
`radiance` holds Le = intensity x 2^exposure x color (/ area when normalize).
- point / sphere (radius r): `E = Le pi r^2 / max(d^2, r^2)`, L towards the centre. A point
  light is a SphereLight with treatAsPoint: the same power from its centre, so the same formula
  (a radius of 0 carries no power: E = 0).
- rect (w x h) and disk (radius r), a point at the centre with the emitter's cosine:
  `E = Le A max(0, cos theta_e) / max(d^2, A / pi)`, cos theta_e = direction . (-L).
- distant (angular diameter theta): `E = Le 2 pi (1 - cos(theta/2))`, `E = Le` for theta = 0;
  L = -direction.
- dome: a light from the mirror direction `L = reflect(-V, N) = 2 (N.V) N - V`, `E = Le pi`,
  times its texture in that direction where it has one (reference/radiance.py reads it).
So a local light's `E = Le power_factor cos_e / max(d^2, floor_d2)`. A point at the light's
centre (d = 0) gets L = 0, hence no sparkle (N.L = 0). `range` is ignored: culling by range is
an optimisation of the renderer.
"""
import math
from typing import Callable

import numpy as np

from .methods import ALL_LIGHT_KINDS, AREA_LIGHT_KINDS
from .vec import as_vectors, dot, safe_normalize

# Lights with no position (no d^2 falloff: they reach everywhere) and those with one.
INFINITE_LIGHT_KINDS = ("distant", "dome")
LOCAL_LIGHT_KINDS = tuple(k for k in ALL_LIGHT_KINDS if k not in INFINITE_LIGHT_KINDS)
# Floors of d^2. This float64 formula (the reference's: the converged truth the shader is
# measured against) floors d^2 by the light's own floor_d2 only, and by _TINY, which just
# turns 0/0 (a light of no size carries no power, at d = 0) into 0. The shaders
# (shaders/irradiance.glsl) floor it at SHADER_D2_FLOOR as well: 1e-300 is 0 in float32, and
# there a d^2 below 1e-12 m^2 is rounding (camera-relative float32 positions are good to about
# 1e-7 of their size, 1e-6 m at 10 m). So the two differ on purpose, and only within 1e-6 m of
# a light whose own floor_d2 is below 1e-12 (radius under 1e-6 m), where the shader's E is
# the smaller; light culling (scene/light_reach.py) sets E_ref with the shader's floor.
_TINY = 1.0e-300
SHADER_D2_FLOOR = 1.0e-12


def distant_solid_angle(angle: float) -> float:
    """2 pi (1 - cos(theta / 2)) of a distant light of angular diameter `angle` (degrees), as
    4 pi sin^2(theta / 4), which does not cancel for a small sun."""
    return 4.0 * math.pi * math.sin(math.radians(float(angle)) / 4.0) ** 2


def power_factor(light) -> float:
    """E / Le at d^2 = 1: pi r^2 (point, sphere, disk), w h (rect), see the module docstring."""
    if light.kind in ("point", "sphere", "disk"):
        return math.pi * float(light.radius) ** 2
    if light.kind == "rect":
        return float(light.width) * float(light.height)
    if light.kind == "distant":
        return distant_solid_angle(light.angle) if light.angle > 0 else 1.0
    return math.pi  # dome


def floor_d2(light) -> float:
    """A local light's floor of d^2 (r^2 for spheres, A / pi for rect and disk), else 0."""
    if light.kind in ("point", "sphere"):
        return float(light.radius) ** 2
    return power_factor(light) / math.pi if light.kind in AREA_LIGHT_KINDS else 0.0


def light_irradiance(light, P: np.ndarray, *, N: np.ndarray | None = None,
                     V: np.ndarray | None = None,
                     texture: Callable[[np.ndarray], np.ndarray] | None = None
                     ) -> tuple[np.ndarray, np.ndarray]:
    """(E rgb (..., 3), L unit (..., 3)) of `light` at world points P (..., 3).

    A dome light needs the unit normal N and view vector V (towards the camera) for its
    mirror direction, and multiplies by `texture(mirror)` (..., 3) where given; the other
    kinds ignore them.
    """
    P = as_vectors(P, "P")
    le = np.asarray(light.radiance, dtype=np.float64)
    if le.shape != (3,) or not np.all(np.isfinite(le)):
        raise ValueError(f"{light.prim_path}: radiance must be 3 finite numbers, "
                         f"got {light.radiance!r}")
    kind = light.kind
    if kind in LOCAL_LIGHT_KINDS:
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
        if texture is not None:
            return power_factor(light) * le * texture(mirror), mirror
        return np.broadcast_to(power_factor(light) * le, shape).copy(), mirror
    raise ValueError(f"{light.prim_path}: unknown light kind {kind!r} "
                     f"(expected one of {', '.join(ALL_LIGHT_KINDS)})")
