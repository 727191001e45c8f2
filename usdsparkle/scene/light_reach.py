"""Which lights reach a drawn box: light culling by bounded contribution (issue 17).

It lives below render and validate so both count the lights of a draw the same way: the
renderer to cull and to cap a draw's list (render/renderer.py), validate to report, in the
renderer's words, a draw that more lights reach than a program holds (validation/render_rules).
"""
from __future__ import annotations

import math

import numpy as np

from ..core.lights import INFINITE_LIGHT_KINDS, SHADER_D2_FLOOR, floor_d2, power_factor
from .types import LightData, MeshItem

# Light culling by bounded contribution (issue 17): a light is left out wherever its
# irradiance is below LIGHT_CUTOFF times E_ref (light_reaches). The default is the largest
# cutoff of the bench's light study (docs/benchmarks.md) whose beauty error on the animated
# sample stays far below LIGHT_CUTOFF_MAX_ERROR (relative L1 against the uncut render) for
# base shading and multigrid alike; tests/test_light_culling.py checks that bound.
LIGHT_CUTOFF = 0.001
NO_REACH = float("inf")
MAX_LIGHTS = 256       # a specialised variant's light array holds all lights of a draw
TILED_MIN_LIGHTS = 16  # a draw reached by more local lights than this is tiled
# The lights a tiled draw takes from its tile lists: the shader's sphere group (a point light
# shares the sphere formula, render/lights.py).
TILED_LIGHT_KINDS = ("point", "sphere")
# The tiled draws' light-tree nodes sit in one uniform block (render/light_clusters.py,
# shaders/light_tiles.glsl, merged_lights.glsl): NODE_ROWS vec4 rows per node, LIGHT_NODE_ROWS
# rows in all (64 KiB, the GL 4.5 floor of GL_MAX_UNIFORM_BLOCK_SIZE, in whole nodes). A tree
# over n lights has 2n - 1 nodes, so a scene with more local lights than TILED_MAX_LIGHTS
# keeps the flat loop.
NODE_ROWS = 4  # a leaf's first two rows of lights.glsl's three (and its axis row), a representative's four
LIGHT_NODE_ROWS = 65536 // 16 // NODE_ROWS * NODE_ROWS
TILED_MAX_LIGHTS = (LIGHT_NODE_ROWS // NODE_ROWS + 1) // 2


def tiles_lights(scene_local: int, reaching_local: int, materialx: bool) -> bool:
    """Whether a draw takes its local lights (TILED_LIGHT_KINDS) from per-pixel tile lists
    instead of its own light array: when more than TILED_MIN_LIGHTS of them reach it, the
    tree of the scene's `scene_local` ones fits the node block, and its program is not a
    MaterialX one (which has no tile loop). The renderer's decision at its default settings
    (it also keeps the flat loop with tiles turned off or in the uber program), and the one
    validate counts a draw's lights with."""
    return (not materialx and scene_local <= TILED_MAX_LIGHTS
            and reaching_local > TILED_MIN_LIGHTS)


def _far_field(lights: list[LightData]) -> tuple[list[float], list[bool]]:
    """Per light, the far-field numerator of its irradiance, brightest channel (E = power / d^2
    for sphere/point, rect and disk lights: Le x core/lights' power factor, times the emitter
    cosine <= 1; a distant light's E, a dome's Le pi), and whether it reaches everywhere."""
    brightest = np.max(np.array([light.radiance for light in lights], float).reshape(-1, 3),
                       1).tolist()
    return ([b * power_factor(x) for b, x in zip(brightest, lights)],
            [light.kind in INFINITE_LIGHT_KINDS for light in lights])


def cutoff_irradiance(lights: list[LightData], boxes: list[tuple[np.ndarray, np.ndarray]],
                      cutoff: float) -> float:
    """The irradiance below which a light is left out (issue 17): `cutoff` x E_ref; 0 when
    none is (cutoff <= 0, nothing drawn, no light with a finite E_ref).

    E_ref is the brightest irradiance a single light gives at the centre of a drawn box: a
    local light's far-field power / max(d^2, its floor), a distant light's E, a dome's Le pi.
    A box centre stands for the surface the box holds; the box's nearest point would let a
    light that touches a surface set E_ref."""
    if cutoff <= 0.0 or not boxes or not lights:
        return 0.0
    centres = np.array([0.5 * (np.asarray(lo, float) + np.asarray(hi, float))
                        for lo, hi in boxes])
    # every light's nearest squared distance to a centre at once (the same sums and minima,
    # light by light, as one light at a time)
    positions = np.array([light.position for light in lights], float).reshape(-1, 3)
    d2s = np.min(np.sum((centres - positions[:, None]) ** 2, -1), 1).tolist()
    power, infinite = _far_field(lights)
    e_ref = 0.0
    for light, p, d2, inf in zip(lights, power, d2s, infinite):
        e_ref = max(e_ref, p if inf else p / max(d2, floor_d2(light), SHADER_D2_FLOOR))
    if not e_ref > 0.0 or not math.isfinite(e_ref):
        return 0.0
    return cutoff * e_ref


def reach_of(power: float, threshold: float) -> float:
    """The distance beyond which a far-field numerator `power` (E = power / d^2) gives less
    than the irradiance `threshold`: sqrt(power / threshold); NO_REACH when `threshold` is 0.
    A light's reach (reaches_at) and a light-tree node's (render/light_clusters.build_tree)."""
    return math.sqrt(power / threshold) if threshold > 0.0 else NO_REACH


def reaches_at(lights: list[LightData], threshold: float) -> list[float]:
    """Per light, the distance beyond which its far-field irradiance is below `threshold`
    (cutoff_irradiance): reach_of its power; distant and dome lights, and every light
    when `threshold` is 0, reach everywhere."""
    if not threshold > 0.0:
        return [NO_REACH] * len(lights)
    power, infinite = _far_field(lights)
    return [NO_REACH if inf else reach_of(p, threshold) for p, inf in zip(power, infinite)]


def light_reaches(lights: list[LightData], boxes: list[tuple[np.ndarray, np.ndarray]],
                  cutoff: float) -> list[float]:
    """Per light, the distance beyond which its irradiance is below `cutoff` x E_ref:
    reaches_at(lights, cutoff_irradiance(lights, boxes, cutoff))."""
    return reaches_at(lights, cutoff_irradiance(lights, boxes, cutoff))


def aabb_distance(point: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> float:
    """Distance from `point` to the box [lo, hi] (0 inside)."""
    d = np.maximum(np.maximum(lo - point, 0.0), point - hi)
    return float(np.sqrt(np.dot(d, d)))


def reach_table(lights: list[LightData], reaches: list[float] | None = None
                ) -> tuple[np.ndarray, np.ndarray]:
    """(positions (n, 3), reach (n,)) of the lights for cull_lights: each light's `range`
    and reach (one per light from light_reaches), whichever is shorter; inf for those that
    reach everywhere (distant, dome, unbounded). A frame's draws share one table."""
    positions = np.zeros((len(lights), 3))
    reach = np.full(len(lights), np.inf)
    for k, light in enumerate(lights):
        if light.kind in INFINITE_LIGHT_KINDS:
            continue
        r = min(light.range, reaches[k]) if reaches is not None else light.range
        if math.isfinite(r):
            positions[k] = np.asarray(light.position, float)
            reach[k] = r
    return positions, reach


def cull_lights(lights: list[LightData], lo: np.ndarray, hi: np.ndarray,
                reaches: list[float] | None = None,
                table: tuple[np.ndarray, np.ndarray] | None = None) -> list[LightData]:
    """The lights whose `range` (and reach, one per light from light_reaches) reaches the
    world box [lo, hi] (distant and dome always do); `table`: their reach_table, made once
    for many boxes."""
    keep = lights_reaching(table if table is not None else reach_table(lights, reaches), lo, hi)
    return [light for light, kept in zip(lights, keep) if kept]


def lights_reaching(table: tuple[np.ndarray, np.ndarray], lo: np.ndarray, hi: np.ndarray
             ) -> np.ndarray:
    """Per light of `table` (reach_table), whether it reaches the world box [lo, hi]: the
    mask cull_lights keeps."""
    positions, reach = table
    gap = np.maximum(np.maximum(np.asarray(lo, float) - positions, 0.0),
                     positions - np.asarray(hi, float))
    return ~np.isfinite(reach) | (np.sqrt(np.einsum("ij,ij->i", gap, gap)) <= reach)


def draw_bounds(item: MeshItem) -> tuple[np.ndarray, np.ndarray]:
    """World bounds (lo, hi) of a draw: its local box's corners through the item's
    local-to-world and each instance's transform."""
    positions = np.asarray(item.positions, dtype=np.float64).reshape(-1, 3)
    local_min, local_max = ((positions.min(axis=0), positions.max(axis=0)) if len(positions)
                            else (np.zeros(3), np.zeros(3)))
    return box_through(item.world_from_instances(), local_min, local_max)


def box_through(world: np.ndarray, local_min: np.ndarray, local_max: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """World bounds of the box [local_min, local_max] under each (K, 4, 4) matrix."""
    corners = np.array([[x, y, z, 1.0] for x in (local_min[0], local_max[0])
                        for y in (local_min[1], local_max[1])
                        for z in (local_min[2], local_max[2])])
    pts = (world @ corners.T).transpose(0, 2, 1)[..., :3].reshape(-1, 3)
    return pts.min(axis=0), pts.max(axis=0)


def too_many_lights_message(prim_path: str, reaching: int, limit: int) -> str:
    """The renderer's words for a draw reached by more lights than its program holds."""
    return f"{prim_path}: {reaching} lights reach it, only the {limit} strongest are used"
