"""The stiff and extreme cases of the sparkle model, as small numpy scenes.

Each case is one plane (or a deliberately broken mesh) under one light, seen by one camera, with
the material's params changed where the case is about a parameter. The list follows the end of
the canonical model page: camera on the surface and very far, normal incidence, grazing view
and light, roughness -> 0, tau >= 1 and tau tiny, huge jitter and noise density, far from the
origin in object and world space, degenerate tangents, zero-area triangles, zero-length
normals. Both backends render every case (`usdsparkle stability`, tests/test_stability.py).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .core.params import ROUGHNESS_MIN, TAU_DIVISOR, SparkleParams
from .scene.types import CameraData, LightData, MaterialData, MeshItem, Scene, look_at

MATERIAL = "/Looks/Sparkle"


@dataclass(frozen=True)
class StiffCase:
    """One case: a name, what it stresses, and how to build its scene from base params."""

    name: str
    what: str
    build: Callable[[SparkleParams], Scene]
    # How GL is compared with the float64 reference: "pixels" (relative L1 error of the
    # images, at most `tolerance`) or "statistics" where the answer at each pixel depends on
    # bits float32 does not have, so only the mean sparkle can agree (within a few standard
    # errors, stability.Z_LIMIT).
    compare: str = "pixels"
    tolerance: float = 0.02
    # The regime the case is named for, as (extreme, "<=" or ">=", limit) on the extremes its
    # samples reach (stability.reached_extremes): a case that does not reach it tests nothing.
    regime: tuple[tuple[str, str, float], ...] = ()
    # Adjusts the scene to the render size (e.g. puts a pixel centre on the optical axis).
    fit: Callable[[Scene, int, int], None] | None = None
    # Where the case must draw sparkle: by default both backends light at least one pixel (a
    # black image would agree with anything). A case meant to be black gives
    # `expected_lit(params, reached) -> float | None`, the expected number of lit flake
    # evaluations over its samples, derived analytically (None: not black for this method,
    # e.g. a glint method that has no flakes of size tau); stability then requires that
    # number to be negligible and both images to be black.
    expected_lit: Callable[[SparkleParams, dict], float | None] | None = None

    def scene(self, params: SparkleParams, width: int, height: int) -> Scene:
        """The case's scene for `params`, fitted to a width x height render."""
        scene = self.build(params)
        if self.fit is not None:
            self.fit(scene, width, height)
        return scene


def grid_plane(size: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """An (n x n)-quad plane of side `size` metres in local XZ, normal +Y: (positions, indices)."""
    t = np.linspace(-size / 2, size / 2, n + 1)
    x, z = np.meshgrid(t, t, indexing="xy")
    positions = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1)
    i = np.arange(n)
    a = (i[None, :] + (n + 1) * i[:, None]).ravel()
    b, c, d = a + 1, a + n + 1, a + n + 2
    # Counter-clockwise seen from +Y.
    indices = np.concatenate([np.stack([a, c, b], 1), np.stack([b, c, d], 1)]).astype(np.uint32)
    return positions, indices


def plane_scene(params: SparkleParams, *, eye=(0.0, 1.2, 2.0), target=(0.0, 0.0, 0.0),
                light_pos=(0.0, 3.0, 0.0), offset=(0.0, 0.0, 0.0), size: float = 4.0,
                normals: np.ndarray | None = None, tangents: np.ndarray | None = None,
                positions: np.ndarray | None = None, indices: np.ndarray | None = None,
                near: float = 0.01, far: float = 1.0e4, light_kind: str = "sphere",
                focal_length: float | None = None) -> Scene:
    """A sparkle plane under one light. `offset` moves plane, camera and light together (the
    image must not change); the other keywords break the mesh on purpose."""
    offset = np.asarray(offset, np.float64)
    if positions is None:
        positions, indices = grid_plane(size, 8)
    n_vert = len(positions)
    if normals is None:
        normals = np.tile(np.array([0.0, 1.0, 0.0], np.float32), (n_vert, 1))
    if tangents is None:
        tangents = np.tile(np.array([1.0, 0.0, 0.0], np.float32), (n_vert, 1))
    local_to_world = np.eye(4)
    local_to_world[:3, 3] = offset
    mesh = MeshItem(prim_path="/World/Plane", positions=np.asarray(positions, np.float64),
                    normals=np.asarray(normals, np.float32),
                    tangents=np.asarray(tangents, np.float32),
                    indices=np.asarray(indices, np.uint32), local_to_world=local_to_world,
                    material_path=MATERIAL)
    material = MaterialData(path=MATERIAL, inputs={"diffuseColor": (0.05, 0.05, 0.06),
                                                   "roughness": 0.4, "metallic": 0.0},
                            sparkle=params)
    eye_w = np.asarray(eye, np.float64) + offset
    camera = CameraData(prim_path="/World/Cam",
                        camera_to_world=look_at(eye_w, np.asarray(target) + offset),
                        near=near, far=far)
    if focal_length is not None:
        camera.focal_length = focal_length
    light_w = tuple(float(v) for v in np.asarray(light_pos) + offset)
    if light_kind == "distant":
        d = -np.asarray(light_pos, np.float64)
        d /= np.linalg.norm(d)
        light = LightData(prim_path="/World/Sun", kind="distant", radiance=(3.0, 3.0, 3.0),
                          direction=tuple(d), angle=0.53)
    else:
        # A small sphere light giving E = 2 at the target: E = Le pi r^2 / d^2.
        d2 = float(np.sum((np.asarray(light_pos, np.float64) - np.asarray(target)) ** 2))
        light = LightData(prim_path="/World/Light", kind="point",
                          radiance=(2.0 * d2 / (np.pi * 0.01),) * 3, position=light_w, radius=0.1)
    half = size / 2
    return Scene(source="<stiff case>", time=0.0, meters_per_unit=1.0, up_axis="Y",
                 camera=camera, meshes=[mesh], materials={MATERIAL: material}, lights=[light],
                 bounds_min=tuple(offset + (-half, 0.0, -half)),
                 bounds_max=tuple(offset + (half, 0.0, half)))


def _zero_area_scene(params: SparkleParams) -> Scene:
    """The plane plus triangles collapsed to a point, to a repeated edge, and to a line, and
    the vertex beside the centre moved onto the centre (the two triangles on that edge lose
    their area; their neighbours, in view, share its vertices)."""
    positions, indices = grid_plane(4.0, 8)
    centre = len(positions) // 2  # (0, 0, 0) of the 9 x 9 vertex grid
    positions[centre + 1] = positions[centre]
    degenerate = np.array([[centre, centre, centre], [centre, centre + 1, centre + 1],
                           [centre - 1, centre, centre + 1]], np.uint32)
    return plane_scene(params, positions=positions, indices=np.concatenate([indices, degenerate]))


def _zero_normals(positions: np.ndarray) -> np.ndarray:
    """Every other vertex normal (0, 0, 0), and every normal of the strip -1 <= x <= -0.5 m
    (in view): samples there interpolate an exactly zero normal."""
    n_vert = len(positions)
    zero = (np.arange(n_vert) % 2 == 0) | ((positions[:, 0] >= -1.0) & (positions[:, 0] <= -0.5))
    return np.where(zero[:, None], np.zeros(3, np.float32), np.array([0.0, 1.0, 0.0], np.float32))


# The narrow-lobe cases look straight down at a plane lit by a distant light straight down:
# at the pixel on the optical axis H = N exactly, and `fit_lobe` sets the lens so that H moves
# by LOBE_STEP alpha from one pixel to the next, so the lobe spans about 8 / LOBE_STEP pixels
# whatever the render size. Flakes cover every point there (tau > max rho.rho = 3 (3/4)^2),
# so the lobe alone shapes the image; the glint methods' densities are raised likewise.
LOBE_STEP = 0.25
LOBE_CENTRE = (0.0137, 0.0, 0.0291)  # metres, where the optical axis meets the plane
TAU_EVERYWHERE = 1.75


# The pixel footprint of the narrow-lobe cases is about alpha x alpha m^2 (2 m away, a pixel
# spans 2 LOBE_STEP alpha rad): the glint methods get at least this many microfacets in it, so
# that their images are not black by chance (p of a facet is up to r_m or 1).
LOBE_FACETS_PER_PIXEL = 1.0e4


def _lobe_scene(params: SparkleParams, ax: float, ay: float) -> Scene:
    alpha = max(min(ax, ay), ROUGHNESS_MIN)  # the lobe's alpha, as SparkleParams.alphas
    # the size whose tau (core/params.tau_of) is TAU_EVERYWHERE
    size = max(float(params.size), TAU_EVERYWHERE * TAU_DIVISOR / float(params.scale) ** 2)
    log_density = float(np.log(LOBE_FACETS_PER_PIXEL / alpha ** 2))
    params = params.replace(
        deliot_log_microfacet_density=max(params.deliot_log_microfacet_density, log_density),
        zirr_log_microdetail_density=max(params.zirr_log_microdetail_density, log_density),
        chermain_log_microfacet_density=max(params.chermain_log_microfacet_density, log_density))
    # The plane covers the image (half width 3/4 h alpha at 2 m for h rows, aspect 3:2) up to
    # 2600 rows and is small, so float32 interpolation of P - C moves the view far less than
    # alpha.
    # Off the origin: there wang2016's grid position (no r_s) is a lattice point exactly,
    # and float32 and float64 would split the axis pixel between cells.
    centre = np.array(LOBE_CENTRE)
    positions, indices = grid_plane(4.0e3 * alpha, 8)
    return plane_scene(params.replace(roughness_x=ax, roughness_y=ay, size=size),
                       eye=tuple(centre + (0.0, 2.0, 0.0)), target=tuple(centre),
                       light_pos=(0.0, 3.0, 0.0), light_kind="distant",
                       positions=positions + centre, indices=indices)


def fit_lobe(scene: Scene, width: int, height: int) -> None:
    """Centre a pixel on the optical axis and choose the focal length so that the half vector
    moves LOBE_STEP x the narrower roughness per pixel (half the ray's angle per pixel)."""
    centre_a_pixel(scene, width, height)
    params = scene.materials[MATERIAL].sparkle
    alpha = min(params.alphas)
    cam = scene.camera
    cam.focal_length = float(cam.vertical_aperture) / (2.0 * LOBE_STEP * alpha * height)


def _tau_tiny_lit(params: SparkleParams, reached: dict) -> float | None:
    """Expected lit flake evaluations of tau-tiny: a flake lights a sample when rho.rho < tau;
    eq 8 shrinks rho's view-tangent part by c = |Vdir.N| only, so dp must lie in an
    ellipsoid of volume (4/3) pi tau^(3/2) / c of its unit cell, at most that fraction of
    the evaluations (seeds x instances per sample). None for the glint methods (no tau)."""
    from .core import methods
    if methods.get(params.method).glint:  # the hybrid's near parent is Deliot's glints
        return None
    per_eval = 4.0 / 3.0 * np.pi * params.tau ** 1.5 / max(reached.get("min_nv", 1.0), 1e-6)
    evaluations = reached.get("samples", 0.0) * params.seed_count * params.grid_count
    return float(per_eval * evaluations)


def centre_a_pixel(scene: Scene, width: int, height: int) -> None:
    """Shift the aperture by half a pixel so that one pixel centre lies on the optical axis
    (with an even size the axis otherwise runs between four pixels): at normal incidence that
    sample sees the surface exactly along its normal, t = 0."""
    cam = scene.camera
    half_pixel = float(cam.vertical_aperture) / (2.0 * height)  # the aperture is conformed
    cam.horizontal_aperture_offset = half_pixel                  # vertically, so hap / w = vap / h
    cam.vertical_aperture_offset = -half_pixel


# The grazing-view camera: at eye height h a ray meets a plane at N.V = sin(its angle below the
# horizon), so the smallest N.V is set by the pixel nearest the horizon, not by h. A 240 m lens
# (vertical field 1e-4 rad) puts those rays 1e-6 rad below it (0.8e-6 at 64 rows), on a plane
# 2 to 130 m away; the light on the far side puts H near N there so the flakes are lit.
GRAZING_FOCAL_LENGTH = 240.0


# The grazing plane lies at this height in its own space: at height 0 the grid's y coordinate
# p_y = p_s l P_y + p_v w_y would be the same at every LOD level, one layer of every cell, and
# wang2016 (one seed, one grid) missed every flake there. Its pixels are this many times wider
# than tall (RenderSettings' pixel aspect; the vertical field, which sets N.V, is unchanged):
# the 240 m lens alone saw a strip 2 cm wide, about one column of cells, which a one-seed
# method lit in a few pixels or none depending on the seed (now 55-93 of 768 at 32x24 for
# seeds 0-7).
GRAZING_HEIGHT = 0.37
GRAZING_PIXEL_ASPECT = 20.0


def _grazing_view_scene(params: SparkleParams) -> Scene:
    y = GRAZING_HEIGHT
    positions, indices = grid_plane(300.0, 8)
    scene = plane_scene(params, eye=(0.0, y + 1.0e-4, 2.0), target=(0.0, y + 1.0e-4, -100.0),
                        light_pos=(0.0, y + 20.0, -200.0), positions=positions + (0.0, y, 0.0),
                        indices=indices, focal_length=GRAZING_FOCAL_LENGTH)
    scene.camera.pixel_aspect = GRAZING_PIXEL_ASPECT
    return scene


def _scaled_tangents(n_vert: int) -> np.ndarray:
    """Tangents of a scaled instance: length 1e-3, leaning 1e-4 rad off the normal towards +Z
    (usable: |t| = 1e-4 |T|; an absolute t.t > 1e-12 test would call it degenerate)."""
    t = np.array([0.0, 1.0, 1.0e-4])
    return np.tile((1.0e-3 * t / np.linalg.norm(t)).astype(np.float32), (n_vert, 1))


def _cases() -> list[StiffCase]:
    n_vert = len(grid_plane(4.0, 8)[0])
    return [
        StiffCase("paper-defaults", "plane at 30 degrees, one light above",
                  lambda p: plane_scene(p)),
        StiffCase("camera-on-surface", "camera 0.1 mm above the plane, near plane 10 um: dist -> 0",
                  lambda p: plane_scene(p, eye=(0.0, 1.0e-4, 0.0), target=(0.0, 0.0, -1.0),
                                        near=1.0e-5, light_pos=(0.0, 3.0, -2.0)),
                  regime=(("min_dist", "<=", 1.0e-3),)),
        # zeta ~ 3e4 at 1e6 m multiplies float32's 6e-8 error of Vdir to ~2e-3 in eq 3's
        # remapped view vector: the flake pattern per pixel is float32 noise (the remap is
        # meant to be random per pixel there), so only its statistics can agree.
        StiffCase("camera-1e6m", "camera 1e6 m away, LOD levels far out",
                  lambda p: plane_scene(p, eye=(0.0, 6.0e5, 8.0e5), near=1.0e3, far=2.0e6,
                                        size=2.0e6, light_pos=(0.0, 1.0e6, -1.0e6)),
                  compare="statistics", regime=(("min_dist", ">=", 5.0e5),)),
        StiffCase("normal-incidence", "view straight down the normal (t -> 0) with H = N",
                  lambda p: plane_scene(p, eye=(0.0, 2.0, 0.0), target=(0.0, 0.0, 0.0),
                                        light_pos=(0.0, 3.0, 0.0)),
                  regime=(("min_tt", "<=", 1.0e-12),), fit=centre_a_pixel),
        StiffCase("grazing-view", "rays 1e-6 rad above the plane's horizon (N.V -> 0)",
                  _grazing_view_scene,
                  regime=(("min_nv", "<=", 1.0e-5),)),
        StiffCase("grazing-light", "light on the horizon (N.L -> 0, H.N -> -1 behind)",
                  lambda p: plane_scene(p, light_pos=(0.0, 1.0e-4, -3.0)),
                  regime=(("min_nl", "<=", 1.0e-4),)),
        StiffCase("roughness-1e-4", "Ward lobe with a_x = a_y = 1e-4 (beta overflows, gamma "
                  "underflows), seen at the mirror direction",
                  lambda p: _lobe_scene(p, 1e-4, 1e-4), fit=fit_lobe,
                  regime=(("min_roughness", "<=", 1.0e-4), ("min_lobe_z", "<=", 0.5))),
        StiffCase("roughness-1e-6", "a_x = a_y = 1e-6, the clamp of both backends, seen at "
                  "the mirror direction",
                  lambda p: _lobe_scene(p, 1e-6, 1e-6), fit=fit_lobe,
                  regime=(("min_roughness", "<=", 1.0e-6), ("min_lobe_z", "<=", 0.5))),
        StiffCase("anisotropic-extreme", "a_x = 1e-4, a_y = 1, seen at the mirror direction",
                  lambda p: _lobe_scene(p, 1e-4, 1.0), fit=fit_lobe,
                  regime=(("min_roughness", "<=", 1.0e-4), ("min_lobe_z", "<=", 0.5))),
        StiffCase("tau-above-1", "scale 300: tau = 1.2, every pixel sparkles",
                  lambda p: plane_scene(p.replace(scale=300.0, size=max(p.size, 1.0))),
                  regime=(("max_tau", ">=", 1.0),)),
        StiffCase("tau-tiny", "scale 1e-3: flakes vanish (tau = 1.3e-11: black by its "
                  "expected lit count)",
                  lambda p: plane_scene(p.replace(scale=1e-3)),
                  regime=(("max_tau", "<=", 1.0e-9),), expected_lit=_tau_tiny_lit),
        # fract(p_n * eta) with p_n = 1e8 turns the last bits of eta into the answer: the
        # float32 shader and the float64 reference legitimately draw different flakes.
        StiffCase("huge-jitter", "jitter and noise density 1e8",
                  lambda p: plane_scene(p.replace(jitter=1e8, noise_density=1e8)),
                  compare="statistics", regime=(("max_jitter", ">=", 1e8),)),
        StiffCase("far-origin-object", "scene 1e5 m from the origin, object-space grid",
                  lambda p: plane_scene(p.replace(space="object"), offset=(1.0e5, 0.0, 1.0e5)),
                  regime=(("min_origin_dist", ">=", 1.0e5),)),
        # The shader keeps world-space grid lookups in GLSL doubles (P = C + (P - C)), so the
        # case compares like any other.
        StiffCase("far-origin-world", "scene 1e5 m from the origin, world-space grid",
                  lambda p: plane_scene(p.replace(space="world"), offset=(1.0e5, 0.0, 1.0e5)),
                  regime=(("min_origin_dist", ">=", 1.0e5),)),
        StiffCase("degenerate-tangents", "tangents parallel to the normal, and zero",
                  lambda p: plane_scene(p, tangents=np.where(
                      (np.arange(n_vert) % 2 == 0)[:, None],
                      np.array([0.0, 1.0, 0.0], np.float32), np.zeros(3, np.float32))),
                  regime=(("min_tangent_ratio", "<=", 1.0e-6),)),
        StiffCase("scaled-tangents", "tangents of length 1e-3, 1e-4 rad off the normal, "
                  "anisotropic lobe (a scaled instance)",
                  lambda p: plane_scene(p.replace(roughness_x=0.15, roughness_y=0.6),
                                        tangents=_scaled_tangents(n_vert)),
                  regime=(("max_tangent_length", "<=", 1.0e-2),
                          ("min_tangent_ratio", "<=", 1.0e-3))),
        StiffCase("zero-area-triangles", "triangles collapsed to a line and to a point",
                  _zero_area_scene,
                  regime=(("zero_area_triangles", ">=", 1), ("samples_beside_zero_area", ">=", 1))),
        StiffCase("zero-length-normals", "every other normal (0, 0, 0), and a strip of them",
                  lambda p: plane_scene(p, normals=_zero_normals(grid_plane(4.0, 8)[0])),
                  regime=(("min_normal_length", "<=", 0.0),)),
    ]


STIFF_CASES: tuple[StiffCase, ...] = tuple(_cases())
CASE_BY_NAME = {c.name: c for c in STIFF_CASES}
