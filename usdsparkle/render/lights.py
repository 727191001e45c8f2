"""Light culling and packing for the shader (three vec4 per light, see shaders/lights.glsl).

Irradiance follows docs/model.md: sphere/point `Le pi r^2 / max(d^2, r^2)`, rect/disk
`Le A cos(theta_e) / max(d^2, A/pi)`, distant `Le 2 pi (1 - cos(theta/2))` (`Le` for theta 0),
dome `Le` (ambient) and `Le pi` for the sparkle. Positions are packed camera-relative, computed
in float64, so a light 1e5 m from the origin is as precise as one at the origin.
"""
from __future__ import annotations

import math

import numpy as np

from ..scene.lights import default_camera_light as scene_default_light
from ..scene.types import LightData, Scene
from .variants import LIGHT_GROUPS

_GROUP_OF_KIND = {"point": "sphere", "sphere": "sphere", "distant": "distant", "rect": "rect",
                  "disk": "disk", "dome": "dome"}


def light_group(light: LightData) -> str:
    group = _GROUP_OF_KIND.get(light.kind)
    if group is None:
        raise ValueError(f"{light.prim_path}: unknown light kind {light.kind!r}")
    return group


def default_camera_light(scene: Scene) -> LightData:
    """docs/model.md: with no light in the scene, the camera's headlight (as the loader
    makes it): a distant light along the viewing axis with unit irradiance."""
    return scene_default_light(scene.camera.camera_to_world)


def aabb_distance(point: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Distance from `point` to the box [lo, hi] (0 inside)."""
    d = np.maximum(np.maximum(lo - point, 0.0), point - hi)
    return float(np.sqrt(np.dot(d, d)))


def cull_lights(lights: list[LightData], lo: np.ndarray, hi: np.ndarray) -> list[LightData]:
    """The lights whose `range` reaches the world box [lo, hi] (distant and dome always do)."""
    kept = []
    for light in lights:
        if light.kind in ("distant", "dome") or not math.isfinite(light.range):
            kept.append(light)
        elif aabb_distance(np.asarray(light.position, float), lo, hi) <= light.range:
            kept.append(light)
    return kept


def strongest_lights(lights: list[LightData], lo: np.ndarray, hi: np.ndarray, limit: int
                     ) -> list[LightData]:
    """At most `limit` lights, the ones that light the box [lo, hi] most (brightest channel of
    the far-field irradiance at the box's nearest point; distant and dome lights first)."""
    if len(lights) <= limit:
        return lights

    def strength(light: LightData) -> float:
        if light.kind in ("distant", "dome") or not math.isfinite(light.range):
            return math.inf
        # range is where the irradiance falls to a fixed threshold, so range^2 / d^2 ranks
        # the lights by irradiance at distance d.
        d = max(aabb_distance(np.asarray(light.position, float), lo, hi), 1e-6)
        return light.range ** 2 / d ** 2

    return sorted(lights, key=strength, reverse=True)[:limit]


def _unit(v) -> np.ndarray:
    v = np.asarray(v, dtype=np.float64)
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else np.array([0.0, 0.0, -1.0])


def pack_lights(lights: list[LightData], camera_position: np.ndarray
                ) -> tuple[tuple[int, int, int, int, int], np.ndarray]:
    """Sort by shader group and pack; returns (count per LIGHT_GROUPS, (n*3, 4) float32)."""
    by_group: dict[str, list[LightData]] = {g: [] for g in LIGHT_GROUPS}
    for light in lights:
        by_group[light_group(light)].append(light)
    rows = []
    for group in LIGHT_GROUPS:
        for light in by_group[group]:
            le = np.asarray(light.radiance, dtype=np.float64)
            rel = np.asarray(light.position, dtype=np.float64) - camera_position
            axis = _unit(light.direction)
            floor_d2 = 0.0
            if group == "sphere":
                r2 = float(light.radius) ** 2
                power = le * math.pi * r2
                floor_d2 = r2
            elif group in ("rect", "disk"):
                area = (float(light.width) * float(light.height) if group == "rect"
                        else math.pi * float(light.radius) ** 2)
                power = le * area
                floor_d2 = area / math.pi
            elif group == "distant":
                theta = math.radians(float(light.angle))
                power = le * (2.0 * math.pi * (1.0 - math.cos(theta / 2.0)) if theta > 0 else 1.0)
            else:  # dome
                power = le
            rows += [[*rel, floor_d2], [*power, 0.0], [*axis, 0.0]]
    counts = tuple(len(by_group[g]) for g in LIGHT_GROUPS)
    data = np.asarray(rows, dtype=np.float32).reshape(-1, 4) if rows else np.zeros((0, 4), np.float32)
    return counts, data
