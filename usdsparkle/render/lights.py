"""Light culling and packing for the shader (three vec4 per light, see shaders/lights.glsl).

Each local or distant light is packed with its power Le x power_factor and its floor of d^2
(core/lights.py, docs/model.md); a dome with its Le (the shader multiplies by pi for the
sparkle). Positions are packed camera-relative, computed in float64, so a light 1e5 m from the
origin is as precise as one at the origin.
"""
from __future__ import annotations

import math
import struct

import numpy as np

from ..core.lights import INFINITE_LIGHT_KINDS, floor_d2, power_factor
from ..scene.lights import default_camera_light as scene_default_light
from ..scene.light_reach import NO_REACH, TILED_LIGHT_KINDS, aabb_distance
from ..scene.types import LightData, Scene
from .variants import LIGHT_GROUPS

# the sphere group is what a tiled draw takes from its tile lists (scene/light_reach.py)
_GROUP_OF_KIND = {**dict.fromkeys(TILED_LIGHT_KINDS, "sphere"), "distant": "distant",
                  "rect": "rect", "disk": "disk", "dome": "dome"}


def light_group(light: LightData) -> str:
    group = _GROUP_OF_KIND.get(light.kind)
    if group is None:
        raise ValueError(f"{light.prim_path}: unknown light kind {light.kind!r}")
    return group


def default_camera_light(scene: Scene) -> LightData:
    """docs/model.md: with no light in the scene, the camera's headlight (as the loader
    makes it): a distant light along the viewing axis with unit irradiance."""
    return scene_default_light(scene.camera.camera_to_world)


# Light culling by bounded contribution: scene/light_reach.py (validate counts with it too).
# LIGHT_CUTOFF_MAX_ERROR bounds the default cutoff's beauty error (relative L1 against the
# uncut render) on the animated sample; tests/test_light_culling.py checks that bound.
LIGHT_CUTOFF_MAX_ERROR = 0.005


def light_cutoff_problem(cutoff: float) -> str | None:
    """Why `cutoff` is not a usable light cutoff (None when it is): a fraction of the brightest
    light's irradiance in [0, 1); 1 or more would cull even the brightest light."""
    if not (math.isfinite(cutoff) and 0.0 <= cutoff < 1.0):
        return "expected a fraction in [0, 1) of the brightest light's irradiance (0: no culling)"
    return None


def strongest_lights(lights: list[LightData], lo: np.ndarray, hi: np.ndarray, limit: int
                     ) -> list[LightData]:
    """At most `limit` lights, the ones that light the box [lo, hi] most (brightest channel of
    the far-field irradiance at the box's nearest point; distant and dome lights first)."""
    if len(lights) <= limit:
        return lights

    def strength(light: LightData) -> float:
        if light.kind in INFINITE_LIGHT_KINDS or not math.isfinite(light.range):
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


# reach^2 of a light that reaches everywhere (float32 max: no distance^2 exceeds it)
UNBOUNDED_REACH2 = float(np.finfo(np.float32).max)


def pack_lights(lights: list[LightData], camera_position: np.ndarray,
                reaches: list[float] | None = None
                ) -> tuple[tuple[int, int, int, int, int], np.ndarray]:
    """Sort by shader group and pack; returns (count per LIGHT_GROUPS, (n*3, 4) float32).
    `reaches` (metres, one per light) sets each light's reach^2 in row 2's w, which the shader
    tests per pixel; without them every light reaches everywhere."""
    group = [LIGHT_GROUPS.index(light_group(light)) for light in lights]
    order = sorted(range(len(lights)), key=group.__getitem__)  # stable: the scene's order
    counts = tuple(group.count(g) for g in range(len(LIGHT_GROUPS)))
    if not lights:
        return counts, np.zeros((0, 4), np.float32)
    dome = LIGHT_GROUPS.index("dome")
    ordered = [lights[k] for k in order]
    rows = np.zeros((len(lights), 3, 4))
    rows[:, 0, :3] = np.array([x.position for x in ordered], np.float64) - camera_position
    le = np.array([x.radiance for x in ordered], np.float64)
    is_dome = np.array([group[k] == dome for k in order])
    # a dome: its Le, row 0's w flags a textured dome (shaders/environment.glsl); the others:
    # their power Le x power_factor and floor of d^2
    factor = np.array([1.0 if d else power_factor(x) for x, d in zip(ordered, is_dome)])
    rows[:, 1, :3] = np.where(is_dome[:, None], le, le * factor[:, None])
    rows[:, 0, 3] = [(1.0 if x.texture_file else 0.0) if d else floor_d2(x)
                     for x, d in zip(ordered, is_dome)]
    units: dict = {}  # lights share directions (a sphere's is its default)
    for k, x in enumerate(ordered):
        key = struct.pack("3d", *x.direction)  # the bits: -0.0 keeps its sign
        axis = units.get(key)
        if axis is None:
            axis = units[key] = _unit(x.direction)
        rows[k, 2, :3] = axis
    reach = [NO_REACH if reaches is None else reaches[k] for k in order]
    rows[:, 2, 3] = [min(r * r, UNBOUNDED_REACH2) if math.isfinite(r) else UNBOUNDED_REACH2
                     for r in reach]
    return counts, rows.astype(np.float32).reshape(-1, 4)


def padded_counts(counts: tuple[int, ...], limits: tuple[int, ...]) -> tuple[int, ...]:
    """Per light group, the count rounded up to a power of two but not past the group's
    `limits` (its count in the scene), so that culled draws share a few shader variants
    (counts are #define literals) instead of one per distinct count."""
    out = []
    for n, limit in zip(counts, limits):
        out.append(0 if n == 0 else min(1 << (n - 1).bit_length(), max(limit, n)))
    return tuple(out)


def pad_lights(counts: tuple[int, ...], packed: np.ndarray, target: tuple[int, ...]
               ) -> np.ndarray:
    """`packed` (pack_lights) with null lights appended to each group up to `target`: no
    power, reach^2 -1, so the shader's reach test skips them."""
    null = np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, -1.0]],
                    np.float32)
    parts, start = [], 0
    for n, m in zip(counts, target):
        parts.append(packed[3 * start:3 * (start + n)])
        parts += [null] * (m - n)
        start += n
    return np.concatenate(parts) if parts else packed
