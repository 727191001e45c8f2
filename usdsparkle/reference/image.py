"""Float64 reference images of the sparkle AOV, at given sample points.

The sample points say only *which* triangle each sample sees (mesh item, instance, triangle;
the GL visibility pass makes them, joined to this module only by usdsparkle/gl_reference.py). Everything else is rebuilt here in float64 from the scene arrays: the sample's
camera ray through the centre of its cell of the (W*ssaa x H*ssaa) sample grid, its exact
intersection with that triangle (Moller-Trumbore), the interpolated normal and tangent, and the
sparkle radiance of `radiance.sparkle_radiance`. So the reference and the GL image are
evaluated at the same points, and the reference carries none of the shader's float32 error.
`ssaa = K` gives K x K regularly stratified samples per pixel, box-filtered: with K = 16 it is
the converged image that error figures are measured against.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.params import SparkleParams
from ..core import methods
from ..scene.types import CameraData, MeshItem, Scene
from ..core.footprint import plane_hits, quad_neighbours
from .radiance import sparkle_radiance

# Samples shaded per batch: bounds the memory of the vectorised evaluation.
_BATCH = 1 << 16


@dataclass
class SampleGeometry:
    """Float64 surface data of the samples that hit a sparkle surface."""

    rows: np.ndarray  # (S,) sample row in the sample grid
    cols: np.ndarray  # (S,) sample column
    item: np.ndarray  # (S,) index into scene.meshes
    instance: np.ndarray  # (S,) instance index
    P: np.ndarray  # (S, 3) world position, metres
    N: np.ndarray  # (S, 3) world normal (unit; towards the camera where the mesh normal is zero)
    T: np.ndarray  # (S, 3) world tangent
    # Footprint axes (S, 3), world metres: GLSL's fine derivatives dP/dx, dP/dy of the position
    # (footprint.py), the quality modes' pixel footprint.
    dPdx: np.ndarray | None = None
    dPdy: np.ndarray | None = None
    normal_length: np.ndarray | None = None  # (S,) |interpolated world normal| before the guard
    triangle: np.ndarray | None = None  # (S,) triangle index into the item's indices


def effective_params(scene: Scene, item: MeshItem, method_override: str | None
                     ) -> SparkleParams | None:
    """The sparkle params a draw is shaded with, or None when it has no sparkle.

    A method with fixed counts (wang2016, the single-grid method as the paper describes it:
    instance 0 only, one seed) draws those, in the paper's quality.
    """
    material = scene.materials.get(item.material_path) if item.material_path else None
    if material is None or material.sparkle is None:
        return None
    params = material.sparkle
    method = methods.get(method_override or params.method)
    if not method.sparkles:
        return None
    if method.glint:  # peers (docs/methods.md): the method travels with the params
        return params.replace(method=method.name)
    if method.layers is not None:
        grids, seeds = method.layers
        return params.replace(method=method.name, grid_count=grids, seed_count=seeds,
                              quality="paper")
    # an override is the method the GL draws too (a wang2016 material drawn as multigrid)
    return params if params.method == method.name else params.replace(method=method.name)


def rays_through(camera: CameraData, width: int, height: int, cols: np.ndarray,
                 rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World origins and unit directions (S, 3) of the rays through sample centres (cols,
    rows) of a width x height grid, row 0 at the top, indices possibly outside it (a quad's
    helper samples). The aperture is conformed to the grid's aspect by keeping the vertical
    aperture (usdrecord's default), as the GL projection does."""
    vap = float(camera.vertical_aperture)
    hap = vap * width * float(camera.pixel_aspect) / height
    sx = (-hap / 2 + camera.horizontal_aperture_offset) + (cols + 0.5) / width * hap
    sy = (vap / 2 + camera.vertical_aperture_offset) - (rows + 0.5) / height * vap
    m = np.asarray(camera.camera_to_world, np.float64)
    rot, eye = m[:3, :3], m[:3, 3]
    if camera.projection == "orthographic":
        origins = np.stack([sx, sy, np.zeros_like(sx)], axis=-1) @ rot.T + eye
        d = np.broadcast_to(-rot[:, 2], origins.shape)
    else:
        f = float(camera.focal_length)
        d = np.stack([sx / f, sy / f, -np.ones_like(sx)], axis=-1) @ rot.T
        origins = np.broadcast_to(eye, d.shape)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    return np.ascontiguousarray(origins, dtype=np.float64), np.ascontiguousarray(d)


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def intersect(origins: np.ndarray, dirs: np.ndarray, v0: np.ndarray, v1: np.ndarray,
              v2: np.ndarray, fallback_bary: np.ndarray) -> np.ndarray:
    """Barycentrics (S, 3) of each ray's hit with its triangle (Moller-Trumbore, float64).

    Rays that run parallel to their (possibly degenerate) triangle keep the rasteriser's
    barycentrics; all weights are clamped into the triangle, since a sample on an edge may
    belong to its neighbour by a rounding error.
    """
    e1, e2 = v1 - v0, v2 - v0
    h = np.cross(dirs, e2)
    det = np.einsum("ij,ij->i", e1, h)
    ok = np.abs(det) > 1e-300
    inv = np.divide(1.0, det, out=np.zeros_like(det), where=ok)
    s = origins - v0
    b1 = np.einsum("ij,ij->i", s, h) * inv
    q = np.cross(s, e1)
    b2 = np.einsum("ij,ij->i", dirs, q) * inv
    bary = np.stack([1.0 - b1 - b2, b1, b2], axis=1)
    bary = np.where(ok[:, None], bary, np.asarray(fallback_bary, np.float64))
    bary = np.clip(bary, 0.0, 1.0)
    total = bary.sum(axis=1, keepdims=True)
    return np.divide(bary, total, out=np.full_like(bary, 1.0 / 3.0), where=total > 0)


def sample_geometry(scene: Scene, visibility: dict[str, np.ndarray], item_index: int
                    ) -> SampleGeometry | None:
    """Rebuild in float64 the samples of one mesh item from the visibility buffer."""
    rows, cols = np.nonzero(visibility["item"] == item_index)
    if len(rows) == 0:
        return None
    item = scene.meshes[item_index]
    h, w = visibility["item"].shape
    origins, dirs = rays_through(scene.camera, w, h, cols, rows)
    inst = visibility["instance"][rows, cols].astype(np.int64)
    tri = np.asarray(item.indices, np.int64)[visibility["triangle"][rows, cols]]
    world = item.world_from_instances()[inst]  # (S, 4, 4)
    local = np.asarray(item.positions, np.float64)
    corners = [np.einsum("sij,sj->si", world[:, :3, :3], local[tri[:, k]]) + world[:, :3, 3]
               for k in range(3)]
    bary = intersect(origins, dirs, *corners, visibility["barycentrics"][rows, cols])
    P = sum(bary[:, k:k + 1] * corners[k] for k in range(3))
    normals = np.asarray(item.normals, np.float64)
    tangents = np.asarray(item.tangents, np.float64)
    n_local = sum(bary[:, k:k + 1] * normals[tri[:, k]] for k in range(3))
    t_local = sum(bary[:, k:k + 1] * tangents[tri[:, k]] for k in range(3))
    linear = world[:, :3, :3]
    normal_matrix = np.linalg.inv(linear).transpose(0, 2, 1)
    n_world = np.einsum("sij,sj->si", normal_matrix, n_local)
    normal_length = np.linalg.norm(n_world, axis=-1)
    # A (near) zero-length normal faces the camera, as the shader's
    # safeNormalize(v_normal, V) (|n|^2 <= 1e-30): docs/model.md "Guards".
    N = np.where((normal_length ** 2 > 1e-30)[:, None], _unit(n_world), -dirs)
    if item.double_sided:
        # Two-sided surfaces are shaded from the side the camera sees.
        facing = np.einsum("ij,ij->i", N, scene.camera.position - P)
        N = np.where(facing[:, None] < 0, -N, N)
    T = np.einsum("sij,sj->si", linear, t_local)
    x_lo, x_hi, y_lo, y_hi = quad_neighbours(rows, cols, h)
    hits = [plane_hits(*rays_through(scene.camera, w, h, c, r), *corners, P)
            for c, r in ((x_lo, rows), (x_hi, rows), (cols, y_lo), (cols, y_hi))]
    return SampleGeometry(rows, cols, np.full(len(rows), item_index), inst, P, N, T,
                          dPdx=hits[1] - hits[0], dPdy=hits[3] - hits[2],
                          normal_length=normal_length, triangle=visibility["triangle"][rows, cols])


def sparkle_at_samples(scene: Scene, visibility: dict[str, np.ndarray], width: int,
                       height: int, ssaa: int = 1, *, method_override: str | None = None,
                       noise: str = "perlin", per_sample: bool = False,
                       seed_vectors: np.ndarray | None = None,
                       params_override: SparkleParams | None = None) -> np.ndarray:
    """The sparkle AOV (H, W, 3) float64 at the given sample points.

    `visibility` holds, per sample of the (W*ssaa x H*ssaa) grid, the mesh item, instance and
    triangle it sees and the rasteriser's barycentrics (arrays "item", "instance",
    "triangle", "barycentrics"; the GL pass `usdsparkle.render.visibility` makes them, and
    `usdsparkle.gl_reference.reference_sparkle` joins the two). `per_sample=True` returns the
    (H*ssaa, W*ssaa, 3) samples before the box filter. `seed_vectors` and `params_override`
    replace every sparkle material's r_s and params (tests use them to show what a bug would
    cost).
    """
    sh, sw = visibility["item"].shape
    if (sh, sw) != (height * ssaa, width * ssaa):
        raise ValueError(f"visibility buffer is {sw}x{sh}, expected "
                         f"{width * ssaa}x{height * ssaa}")
    texels = None
    if noise == "texture":
        from ..core.perlin import make_noise_texture
        texels = make_noise_texture()
    samples = np.zeros((sh, sw, 3), np.float64)
    C = np.asarray(scene.camera.position, np.float64)
    for index, item in enumerate(scene.meshes):
        params = effective_params(scene, item, method_override)
        if params is None:
            continue
        params = params_override or params
        geo = sample_geometry(scene, visibility, index)
        if geo is None:
            continue
        world = item.world_from_instances()
        for start in range(0, len(geo.rows), _BATCH):
            sl = slice(start, start + _BATCH)
            radiance = np.zeros((len(geo.rows[sl]), 3))
            for k in np.unique(geo.instance[sl]):
                sel = geo.instance[sl] == k
                if methods.get(params.method).glint:
                    from .glints import glint_radiance
                    radiance[sel] = glint_radiance(
                        scene.camera, width, height, world[k], geo.P[sl][sel], geo.N[sl][sel],
                        geo.T[sl][sel], scene.lights, params,
                        multigrid_kwargs=dict(noise=noise, noise_texels=texels,
                                              seed_vectors=seed_vectors))
                    continue
                from_world = None if params.space == "world" else np.linalg.inv(world[k])
                radiance[sel] = sparkle_radiance(
                    geo.P[sl][sel], C, geo.N[sl][sel], geo.T[sl][sel], scene.lights, params,
                    sparkle_from_world=from_world, noise=noise, noise_texels=texels,
                    seed_vectors=seed_vectors,
                    footprint=(geo.dPdx[sl][sel], geo.dPdy[sl][sel]))
            samples[geo.rows[sl], geo.cols[sl]] = radiance
    if per_sample or ssaa == 1:
        return samples
    return samples.reshape(height, ssaa, width, ssaa, 3).mean(axis=(1, 3))
