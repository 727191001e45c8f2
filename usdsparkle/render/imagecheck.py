"""Checks on a rendered image before it is written: non-finite pixels (refused, with the prims
responsible where they can be found) and an empty image (nothing in view: a warning)."""
from __future__ import annotations

import dataclasses
import numpy as np

from ..params import FLOAT32_MAX, sparkle_bound, sparkle_overflow
from ..scene.types import Scene

# Meshes rendered one by one to find the ones whose pixels are not finite.
MAX_SOLO_RENDERS = 32


def nonfinite_count(image: np.ndarray) -> int:
    """Number of pixels with a NaN or Inf in any channel."""
    return int(np.count_nonzero(~np.isfinite(image).all(axis=-1)))


def is_empty(image: np.ndarray, aov: str) -> bool:
    """True when nothing was drawn: the beauty alpha (or every channel of another AOV) is 0."""
    if aov == "beauty" and image.shape[-1] == 4:
        return not np.any(image[..., 3] > 0)
    return not np.any(image != 0)


def suspects(scene: Scene) -> list[str]:
    """What in the frame can make pixels non-finite: lights whose radiance is not a finite
    float32, sparkle materials that overflow, meshes with non-finite positions or normals."""
    found = []
    for light in scene.lights:
        le = np.asarray(light.radiance, dtype=np.float64)
        if not np.isfinite(le).all() or float(np.max(np.abs(le))) > FLOAT32_MAX:
            found.append(f"light {light.prim_path} (radiance {tuple(float(c) for c in le)})")
    for path, material in scene.materials.items():
        if material.sparkle is not None and sparkle_overflow(path, material.sparkle):
            found.append(f"material {path} (sparkle bound {sparkle_bound(material.sparkle):.3g})")
    for mesh in scene.meshes:
        arrays = [mesh.positions, mesh.normals, mesh.local_to_world]
        if any(a is not None and not np.isfinite(a).all() for a in arrays):
            found.append(f"mesh {mesh.prim_path} (non-finite positions, normals or transform)")
    return found


def nonfinite_prims(render_one, scene: Scene) -> list[str]:
    """Meshes whose own pixels are not finite, found by rendering each one alone with the
    frame's lights (`render_one(scene) -> image`); at most MAX_SOLO_RENDERS meshes."""
    found = []
    for mesh in scene.meshes[:MAX_SOLO_RENDERS]:
        solo = dataclasses.replace(scene, meshes=[mesh])
        if nonfinite_count(render_one(solo)):
            found.append(mesh.prim_path)
    return found
