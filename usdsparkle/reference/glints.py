"""Float64 reference radiance of the glint (peer) methods at world sample points.

`glint_radiance` maps the samples to the material's object space (as the shader does: the
point, the normal by the inverse transpose, the pixel footprint of
`usdsparkle.core.pixel_footprint`) and evaluates `deliot2023` or the `hybrid`:
    hybrid = w_near * deliot(the lights of its record's light_kinds: point and distant)
             + (1 - w_near) * I_total / E[I_total] * E[deliot](the same lights)
             + multigrid(the other lights),
(the far parent brightness-matched: the flakes normalised to mean 1 carry Deliot's expected
value (N.L) Vis D_GGX(h), so the band's mean is continuous; E[I_total] from
`usdsparkle.peers.uniforms.hybrid_mean_intensity` at c = |Vdir.N|),
    w_near = 1 - smoothstep(0, 1, log2(dist / D) + 1/2),  D = hybrid:transitionDistance,
so the hand-over runs over one octave of camera distance, [D / sqrt 2, D sqrt 2].
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from ..core.params import SparkleParams, flake_sum_bound
from ..core.pixel_footprint import footprint, pixel_axes, surface_coords
from ..core import methods
from ..scene.types import CameraData, LightData
from .deliot2023 import (DEBIAS_RANGE, NV_MIN, d_max, deliot_mean_term, deliot_peak,
                         deliot_radiance)
from ..core.lights import light_irradiance
from .radiance import sparkle_radiance


def hybrid_near_weight(dist: np.ndarray, transition: float) -> np.ndarray:
    """w_near of the hybrid (module docstring) at camera distances `dist` (metres)."""
    x = np.log2(np.maximum(np.asarray(dist, np.float64), 1e-30) / transition) + 0.5
    t = np.clip(x, 0.0, 1.0)
    return 1.0 - t * t * (3.0 - 2.0 * t)


def object_space_footprint(camera: CameraData, width: int, height: int,
                           world_from_object: np.ndarray, P: np.ndarray, N: np.ndarray):
    """(P_obj, N_obj, dPx, dPy) of world samples: object-space point, normal direction and the
    output pixel's footprint (width x height image)."""
    from_world = np.linalg.inv(np.asarray(world_from_object, np.float64))
    lin = from_world[:3, :3]
    C = np.asarray(camera.position, np.float64)
    P_obj = P @ lin.T + from_world[:3, 3]
    N_obj = N @ np.asarray(world_from_object, np.float64)[:3, :3]  # (M^-T n) as rows
    rel_world = P - C
    ex, ey, depth_axis = pixel_axes(camera, width, height)
    if camera.projection == "orthographic":
        to_camera = np.asarray(camera.camera_to_world, np.float64)[:3, 2]
        to_camera = to_camera / (np.linalg.norm(to_camera) or 1.0)
        dPx, dPy = footprint(rel_world @ lin.T, N_obj, lin @ ex, lin @ ey, None,
                             ortho_axis=lin @ to_camera)
    else:
        dPx, dPy = footprint(rel_world @ lin.T, N_obj, lin @ ex, lin @ ey,
                             rel_world @ depth_axis)
    return P_obj, N_obj, dPx, dPy


def glint_radiance(camera: CameraData, width: int, height: int, world_from_object: np.ndarray,
                   P: np.ndarray, N: np.ndarray, T: np.ndarray, lights: Sequence[LightData],
                   params: SparkleParams, multigrid_kwargs: dict[str, Any] | None = None
                   ) -> np.ndarray:
    """Sparkle radiance (S, 3) of the glint method `params.method` at world samples: the
    registry's `reference` function, given the samples' object-space footprint.
    `multigrid_kwargs` go to `sparkle_radiance` for a multi-grid part (the hybrid's)."""
    method = methods.get(params.method)
    if method.reference is None:
        raise ValueError(f"glint_radiance does not implement method {params.method!r}")
    C = np.asarray(camera.position, np.float64)
    P_obj, N_obj, dPx, dPy = object_space_footprint(camera, width, height, world_from_object,
                                                    P, N)
    reference = methods.resolve(method.reference)
    if method.multigrid:
        return reference(P_obj, N_obj, dPx, dPy, P, C, N, T, lights, params,
                         world_from_object=world_from_object, multigrid_kwargs=multigrid_kwargs)
    return reference(P_obj, N_obj, dPx, dPy, P, C, N, T, lights, params)


def hybrid_radiance(P_obj: np.ndarray, N_obj: np.ndarray, dPx: np.ndarray, dPy: np.ndarray,
                    P: np.ndarray, C: np.ndarray, N: np.ndarray, T: np.ndarray,
                    lights: Sequence[LightData], params: SparkleParams, *,
                    world_from_object: np.ndarray,
                    multigrid_kwargs: dict[str, Any] | None = None) -> np.ndarray:
    """The hybrid: Deliot glints near the camera, the brightness-matched multi-grid flakes
    far away and under the lights the glints do not take (docs/methods.md)."""
    dist = np.linalg.norm(P - C, axis=-1)
    near = hybrid_near_weight(dist, float(params.hybrid_transition_distance))
    out = deliot_radiance(P_obj, N_obj, dPx, dPy, P, C, N, T, lights, params, weight=near,
                          debias=True)
    kwargs = dict(multigrid_kwargs or {})
    if params.space != "world":
        kwargs["sparkle_from_world"] = np.linalg.inv(np.asarray(world_from_object, np.float64))
    grid_params = params.replace(method=methods.PAPER.name, quality="paper")
    # the lights the glints take (the record's `light_kinds`) and those they leave to the
    # multi-grid term at full weight (shaders/surface.frag.glsl's MULTIGRID_*_TERM alike)
    taken, other = methods.get(params.method).split_lights(lights)
    if taken:
        from ..peers.uniforms import hybrid_mean_intensity
        out += (1.0 - near)[:, None] * sparkle_radiance(
            P, C, N, T, taken, grid_params, light_term=lambda n, t, l, v: deliot_mean_term(
                n, t, l, v, params),
            mean_intensity=hybrid_mean_intensity(grid_params), **kwargs)
    if other:
        out += sparkle_radiance(P, C, N, T, other, grid_params, **kwargs)
    return out


def hybrid_peak(st: np.ndarray, dsx: np.ndarray, dsy: np.ndarray,
                params: SparkleParams) -> float:
    """The hybrid's peak under the lights its glints take (its record's `bound`; w_near +
    w_far = 1, so the larger part's): near, Deliot's, the debiased counts being at most
    DEBIAS_RANGE[1] times the plain ones; far, the brightness-matched flakes, I_total /
    E[I_total] <= max I / min E, times (N.L) Vis D_GGX(h) <= D(n) / (4 NV_MIN)."""
    from ..peers.uniforms import hybrid_mean_intensity
    flakes = flake_sum_bound(params)
    mean = float(np.min(hybrid_mean_intensity(params.replace(method=methods.PAPER.name))))
    far = flakes / mean * d_max(params) / (4 * NV_MIN) if mean > 1e-30 else 0.0
    return max(DEBIAS_RANGE[1] * deliot_peak(st, dsx, dsy, params), far)


def glint_bound(params: SparkleParams, camera: CameraData, width: int, height: int,
                world_from_object: np.ndarray, P: np.ndarray, N: np.ndarray,
                lights: Sequence[LightData]) -> float:
    """Upper bound of the glint radiance of `params.method` at world samples P, N of one
    instance: colour x intensity x its record's `bound` (the peak of its (N.L) Vis D_glint over
    the samples' footprint) x the largest summed irradiance of the lights it takes."""
    method = methods.get(params.method)
    taken = method.split_lights(lights)[0]
    if not taken or len(P) == 0:
        return 0.0
    if method.bound is None:
        raise ValueError(f"method {method.name!r} has no `bound` in its record")
    P_obj, N_obj, dPx, dPy = object_space_footprint(camera, width, height, world_from_object,
                                                    P, N)
    peak = methods.resolve(method.bound)(*surface_coords(P_obj, N_obj, dPx, dPy), params)
    irradiance = sum(light_irradiance(light, P, N=N)[0].max(axis=-1) for light in taken)
    return float(max(params.color) * params.intensity * peak * np.max(irradiance))
