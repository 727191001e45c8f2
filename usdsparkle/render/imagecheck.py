"""Checks on a rendered image before it is written: non-finite pixels (refused, with the prims
responsible where they can be found) and an empty image (nothing in view: a warning)."""
from __future__ import annotations

import dataclasses
import warnings
from contextlib import contextmanager

import numpy as np

from ..core.params import FLOAT32_MAX, sparkle_bound, sparkle_overflow
from ..scene.types import Scene

HALF_MAX = 65504.0  # largest finite half float (EXR --half)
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


@contextmanager
def numpy_warnings_recorded(into: list[str]):
    """Keep numpy's RuntimeWarnings (overflow, invalid value) from reaching the user as raw
    text: their causes are reported by prim (the loader's warnings, `image_problem`); the
    texts go to `into`."""
    with warnings.catch_warnings(record=True) as caught, np.errstate(all="warn"):
        warnings.simplefilter("always", RuntimeWarning)
        yield
    for w in caught:
        if issubclass(w.category, RuntimeWarning):
            into.append(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def image_problem(pixels: np.ndarray, *, half: bool, time: float, path, frame: Scene,
                  aov: str, render_one) -> tuple[str | None, list[str]]:
    """(why the image must not be written, warnings): an image with NaN or Inf pixels (or,
    with `half`, beyond the half-float range) is refused, naming the prims responsible where
    `suspects` or solo renders (`render_one(scene) -> image`, None to skip) find them; an
    empty image (nothing drawn) is a warning."""
    bad = nonfinite_count(pixels)
    overflow_half = 0
    if half and not bad:
        overflow_half = int(np.count_nonzero((np.abs(pixels) > HALF_MAX).any(axis=-1)))
    if bad or overflow_half:
        total = pixels.shape[0] * pixels.shape[1]
        causes = suspects(frame)
        if bad and not causes and render_one is not None:
            causes = [f"mesh {p}" for p in nonfinite_prims(render_one, frame)]
        what = (f"{bad} of {total} pixels are NaN or Inf" if bad else
                f"{overflow_half} of {total} pixels exceed the half-float maximum "
                f"{HALF_MAX:g} and would be written as Inf (drop --half or lower --exposure)")
        cause = ("; responsible: " + ", ".join(causes)) if causes else (
            "; the prims responsible could not be identified" if bad else "")
        return (f"{path}: at time {time:g}: {what}{cause}; nothing written for this frame",
                [])
    if is_empty(pixels, aov):
        camera = frame.camera.prim_path or "the framing camera"
        return None, [f"{path}: at time {time:g}: the image is empty (nothing drawn in view "
                      f"of {camera})"]
    return None, []
