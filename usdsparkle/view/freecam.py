"""The viewer's free camera: tumble, pan and dolly about a centre of interest (usdview's
model), frame-all, and the CameraData the renderer draws with.

Angles are kept in the stage's up-axis frame (Y or Z up) as yaw about the up axis and pitch
about the camera's right axis; the camera looks at `centre` from `distance` metres. The lens
(focal length, apertures, near) comes from the camera it started from.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..scene.types import CameraData

# Y-up coordinates -> the stage's axes (Z up: x stays, y-up becomes z, z becomes -y).
_FROM_Y_UP = {"Y": np.eye(3), "Z": np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])}
MAX_PITCH = 89.9  # degrees; the view never flips over the pole


def _rotation(yaw: float, pitch: float) -> np.ndarray:
    y, p = math.radians(yaw), math.radians(pitch)
    ry = np.array([[math.cos(y), 0.0, math.sin(y)], [0.0, 1.0, 0.0], [-math.sin(y), 0.0, math.cos(y)]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, math.cos(p), -math.sin(p)], [0.0, math.sin(p), math.cos(p)]])
    return ry @ rx


@dataclass
class FreeCamera:
    lens: CameraData          # focal length, apertures, near/far, projection
    up_axis: str
    centre: np.ndarray        # world, metres
    distance: float           # metres from the centre
    yaw: float = 0.0          # degrees
    pitch: float = 0.0

    @classmethod
    def from_camera(cls, camera: CameraData, up_axis: str, bounds_min, bounds_max) -> "FreeCamera":
        """A free camera that sees exactly what `camera` sees, centred on the scene bounds'
        depth along its view axis."""
        frame = _FROM_Y_UP["Z" if up_axis == "Z" else "Y"]
        c2w = np.asarray(camera.camera_to_world, float)
        back = frame.T @ (c2w[:3, 2] / (np.linalg.norm(c2w[:3, 2]) or 1.0))
        pitch = -math.degrees(math.asin(max(-1.0, min(1.0, back[1]))))
        yaw = math.degrees(math.atan2(back[0], back[2]))
        centre_bounds = 0.5 * (np.asarray(bounds_min, float) + np.asarray(bounds_max, float))
        forward = -(frame @ back)
        depth = float(np.dot(centre_bounds - camera.position, forward))
        radius = 0.5 * float(np.linalg.norm(np.asarray(bounds_max, float) - bounds_min))
        distance = depth if depth > 1e-6 else max(radius, 1.0)
        return cls(camera, up_axis, camera.position + forward * distance, distance, yaw,
                   max(-MAX_PITCH, min(MAX_PITCH, pitch)))

    # -- moves (the UI's drags and the script's steps call these) --------------------------
    def orbit(self, degrees_x: float, degrees_y: float) -> None:
        """Tumble about the centre: degrees_x about the up axis, degrees_y about the right axis."""
        self.yaw = (self.yaw - degrees_x) % 360.0
        self.pitch = max(-MAX_PITCH, min(MAX_PITCH, self.pitch - degrees_y))

    def dolly(self, factor: float) -> None:
        """Multiply the distance to the centre by `factor` (< 1 moves closer)."""
        if not (factor > 0.0 and math.isfinite(factor)):
            raise ValueError(f"dolly factor must be a positive number, got {factor!r}")
        self.distance = max(self.distance * factor, 1e-6)

    def pan(self, dx_pixels: float, dy_pixels: float, viewport_height: int) -> None:
        """Track the camera and its centre so the scene follows the mouse (pixels, y down)."""
        rot = self.rotation()
        metres_per_pixel = self.distance * self.lens.vertical_aperture / (
            self.lens.focal_length * max(viewport_height, 1))
        self.centre = (self.centre - rot[:, 0] * dx_pixels * metres_per_pixel
                       + rot[:, 1] * dy_pixels * metres_per_pixel)

    def frame(self, bounds_min, bounds_max) -> None:
        """Centre on the box and back off until its bounding sphere fits the vertical view."""
        lo, hi = np.asarray(bounds_min, float), np.asarray(bounds_max, float)
        self.centre = 0.5 * (lo + hi)
        radius = max(0.5 * float(np.linalg.norm(hi - lo)), 1e-3)
        half_fov = math.atan(0.5 * self.lens.vertical_aperture / self.lens.focal_length)
        self.distance = 1.05 * radius / math.sin(half_fov)

    # -- to the renderer -------------------------------------------------------------------
    def rotation(self) -> np.ndarray:
        return _FROM_Y_UP["Z" if self.up_axis == "Z" else "Y"] @ _rotation(self.yaw, self.pitch)

    def camera(self) -> CameraData:
        rot = self.rotation()
        m = np.eye(4)
        m[:3, :3] = rot
        m[:3, 3] = self.centre + rot[:, 2] * self.distance
        near = min(self.lens.near, max(self.distance * 1e-3, 1e-5))
        return CameraData(prim_path=None, camera_to_world=m, projection=self.lens.projection,
                          focal_length=self.lens.focal_length,
                          horizontal_aperture=self.lens.horizontal_aperture,
                          vertical_aperture=self.lens.vertical_aperture,
                          near=near, far=max(self.lens.far, self.distance * 10.0))
