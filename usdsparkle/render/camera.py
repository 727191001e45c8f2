"""Camera matrices in float64: the view rotation and the projection, camera-relative.

The view translation is never put in a float32 matrix: geometry is drawn relative to the camera
(see `camera_relative`). The aperture is conformed to the image aspect by keeping the vertical
aperture (usdrecord's `CameraUtilMatchVertically`); apertures and their offsets are in metres.
"""
from __future__ import annotations

import numpy as np

from ..scene.types import CameraData


def view_rotation(camera: CameraData) -> np.ndarray:
    """(3, 3) world axes -> camera axes (the inverse of camera_to_world's linear part)."""
    return np.linalg.inv(np.asarray(camera.camera_to_world, dtype=np.float64)[:3, :3])


def camera_relative(camera: CameraData, world_from_local: np.ndarray) -> np.ndarray:
    """translate(-C) @ world_from_local, composed in float64 (cast to float32 only after)."""
    m = np.array(world_from_local, dtype=np.float64, copy=True)
    m[:3, 3] -= camera.position
    return m


def projection(camera: CameraData, width: int, height: int, near: float, far: float) -> np.ndarray:
    """(4, 4) OpenGL clip-from-camera matrix with the aperture conformed to the image's
    aspect (width x pixel aspect / height)."""
    aspect = width * float(camera.pixel_aspect) / height
    vap = float(camera.vertical_aperture)
    hap = vap * aspect
    hoff, voff = float(camera.horizontal_aperture_offset), float(camera.vertical_aperture_offset)
    m = np.zeros((4, 4))
    if camera.projection == "orthographic":
        l, r = -hap / 2 + hoff, hap / 2 + hoff
        b, t = -vap / 2 + voff, vap / 2 + voff
        m[0, 0], m[1, 1] = 2 / (r - l), 2 / (t - b)
        m[0, 3], m[1, 3] = -(r + l) / (r - l), -(t + b) / (t - b)
        m[2, 2], m[2, 3] = -2 / (far - near), -(far + near) / (far - near)
        m[3, 3] = 1.0
        return m
    f = float(camera.focal_length)
    l, r = (-hap / 2 + hoff) * near / f, (hap / 2 + hoff) * near / f
    b, t = (-vap / 2 + voff) * near / f, (vap / 2 + voff) * near / f
    m[0, 0], m[1, 1] = 2 * near / (r - l), 2 * near / (t - b)
    m[0, 2], m[1, 2] = (r + l) / (r - l), (t + b) / (t - b)
    m[2, 2], m[2, 3] = -(far + near) / (far - near), -2 * far * near / (far - near)
    m[3, 2] = -1.0
    return m


def clip_range(camera: CameraData, lo: np.ndarray, hi: np.ndarray) -> tuple[float, float]:
    """Near and far planes: the camera's near, and a far plane just beyond the scene's bounds
    (clamped to the camera's far) so the depth buffer keeps its precision."""
    near = max(float(camera.near), 1e-6)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])], dtype=np.float64)
    reach = float(np.max(np.linalg.norm(corners - camera.position, axis=1))) if len(corners) else 1.0
    far = min(float(camera.far), max(reach * 1.01 + near, near * 2.0))
    return near, far
