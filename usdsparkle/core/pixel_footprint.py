"""The pixel footprint on the tangent plane: ray differentials (Igehy 1999), one definition for
the shader and the float64 reference.

Footprint-based glint methods (Deliot & Belcour 2023) need, at each shading point P, how far P
moves on the surface when the camera ray moves by one *output* pixel (ssaa samples of one pixel
share that pixel's footprint, so supersampling averages one function and converges). Both
backends use the same closed form instead of the GPU's dFdx (whose 2x2-quad differences a
reference could not reproduce):

- perspective: a ray is `C + t d(x, y)` with `d = F + x k R - y k U` (F, R, U: the camera's
  forward, right and up axes, k = vertical aperture / (focal length * height) per pixel). With
  `rel = P - C` and depth `a = rel . F / (F . F)` (so `rel = a d`), the point hit on the plane
  through P with normal N moves by `dP = e - rel (e . N) / (rel . N)` with `e = a k R` (x) and
  `e = -a k U` (y);
- orthographic: rays `O(x, y) + t F` with `O` moving by `e = (vertical aperture / height) R`
  per pixel: `dP = e - F (e . N) / (F . N)`.
The formula is affine-invariant, so the shader evaluates it in object space (e, rel, F mapped by
the object-from-world matrix, N the object-space normal). Grazing incidence is clamped:
`|w . N| >= FOOTPRINT_MIN_COS |w| |N|` (w = rel or F), so the footprint stays finite.
"""
from __future__ import annotations

import numpy as np


FOOTPRINT_MIN_COS = 1.0e-3


def pixel_axes(camera, width: int, height: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World vectors (ex, ey, depth_axis) of one output pixel of a width x height image.

    Perspective: ex = k R, ey = -k U (per unit depth), depth_axis = F / (F . F).
    Orthographic: ex, ey are the ray-origin steps per pixel (scene units), depth_axis = F.
    `camera` is a scene.types.CameraData (camera_to_world, projection, focal_length,
    vertical_aperture, pixel_aspect), read by duck typing: the core imports no scene module.
    """
    m = np.asarray(camera.camera_to_world, np.float64)
    rot = m[:3, :3]
    right, up, forward = rot[:, 0], rot[:, 1], -rot[:, 2]
    vap = float(camera.vertical_aperture)
    aspect = float(camera.pixel_aspect)  # a pixel is `aspect` times wider than tall
    if camera.projection == "orthographic":
        step = vap / height
        return step * aspect * right, -step * up, forward
    k = vap / (float(camera.focal_length) * height)
    return k * aspect * right, -k * up, forward / float(np.dot(forward, forward))


def footprint(rel: np.ndarray, normal: np.ndarray, ex: np.ndarray, ey: np.ndarray,
              depth: np.ndarray | None, ortho_axis: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """(dPx, dPy) (..., 3) on the plane through P with normal `normal` (any length), float64.

    All vectors in one space (world, or object space after the object-from-world matrix).
    Perspective: `rel = P - C`, `depth = rel_world . depth_axis` (invariant under the mapping),
    ex, ey per unit depth. Orthographic: `ortho_axis` = the ray direction, `depth` unused.
    """
    rel = np.asarray(rel, np.float64)
    normal = np.asarray(normal, np.float64)
    if ortho_axis is not None:
        w = np.broadcast_to(np.asarray(ortho_axis, np.float64), rel.shape)
        scale = np.ones(rel.shape[:-1])
    else:
        w = rel
        scale = np.asarray(depth, np.float64)
    wn = np.sum(w * normal, axis=-1)
    limit = FOOTPRINT_MIN_COS * np.linalg.norm(w, axis=-1) * np.linalg.norm(normal, axis=-1)
    wn = np.where(wn >= 0.0, 1.0, -1.0) * np.maximum(np.abs(wn), limit)
    safe = wn != 0.0
    out = []
    for e in (ex, ey):
        e = scale[..., None] * np.asarray(e, np.float64)
        en = np.sum(e * normal, axis=-1)
        ratio = np.divide(en, wn, out=np.zeros_like(en), where=safe)
        out.append(e - w * ratio[..., None])
    return out[0], out[1]


def surface_coords(P: np.ndarray, normal: np.ndarray, dPx: np.ndarray, dPy: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Metric 2D surface coordinates st (..., 2) and their footprint (dsx, dsy).

    Triplanar: the axis a of the largest |normal| component (ties: x before y before z) is
    dropped and st = (P[a+1], P[a+2]) (indices mod 3), likewise dsx, dsy. Where the axis
    switches both projections shrink areas by the same cosine, so the flake density is
    continuous across the seam.
    """
    a = np.abs(normal)
    axis = np.where((a[..., 0] >= a[..., 1]) & (a[..., 0] >= a[..., 2]), 0,
                    np.where(a[..., 1] >= a[..., 2], 1, 2))
    first = (axis + 1) % 3
    second = (axis + 2) % 3

    def pick(v):
        v = np.asarray(v, np.float64)
        return np.stack([np.take_along_axis(v, first[..., None], -1)[..., 0],
                         np.take_along_axis(v, second[..., None], -1)[..., 0]], axis=-1)

    return pick(P), pick(dPx), pick(dPy)
