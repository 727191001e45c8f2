"""One frame of a batch render: the job's settings, and render-and-write of a frame.

The in-process `usdsparkle render` and the farm's workers (`usdsparkle.farm`) both go through
`render_frame`, so a frame is the same bits wherever it was rendered. A `RenderJob` holds only
plain values (it travels to Dask workers by pickle); the stage and the renderer are opened from
it by `open_scene` and `make_renderer`, which a farm worker caches between chunks.
"""
from __future__ import annotations

import json
import os
import time as _time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class RenderJob:
    """Everything a frame's pixels and metadata depend on, besides its time code and path."""

    scene: str                   # absolute path of the stage file
    width: int
    height: int
    ssaa: int = 1
    method: str | None = None
    aov: str = "beauty"
    backend: str = "gl"
    noise: str = "runtime"
    exposure: float = 0.0
    half: bool = False
    purposes: tuple[str, ...] = ("proxy",)
    camera: str | None = None

    def scene_key(self) -> tuple:
        """What an opened stage depends on: the file (and its modification time), purposes and
        camera. A worker reuses its opened stage while this key stays the same."""
        return (self.scene, scene_mtime_ns(self.scene), self.purposes, self.camera)

    def renderer_key(self) -> tuple:
        """What a Renderer (GL context objects, compiled programs, GPU caches) depends on."""
        return (self.width, self.height, min(self.ssaa, 8), self.method, self.noise)

    def settings(self, stage_purposes: tuple[str, ...]) -> dict:
        """The `usdsparkle:renderSettings` metadata written into each image."""
        return {"resolution": [self.width, self.height], "ssaa": self.ssaa,
                "method": self.method, "aov": self.aov, "backend": self.backend,
                "noise": self.noise, "exposure": self.exposure,
                "purposes": list(stage_purposes)}

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class FrameDone:
    """A frame written: its time code, file, milliseconds (render + write) and who rendered it.
    `setup_ms`: what opening the stage and creating the renderer cost before this frame (0 when
    the worker had them cached)."""

    time: float
    path: str
    ms: float
    worker: str
    warnings: tuple[str, ...] = ()
    setup_ms: float = 0.0
    shading: tuple[tuple[str, str], ...] = ()  # (material, the shading it was drawn with)


@dataclass(frozen=True)
class FrameFailed:
    """A frame that could not be rendered or written. `bad_input`: the scene itself is
    unusable at that time (exit 2) rather than the render or the write failing (exit 1)."""

    time: float
    path: str
    error: str
    bad_input: bool = False


class FrameError(Exception):
    """Rendering or writing one frame failed; the message names the file and the cause."""

    def __init__(self, message: str, bad_input: bool = False):
        super().__init__(message)
        self.bad_input = bad_input


def scene_mtime_ns(path: str) -> int:
    try:
        return os.stat(path).st_mtime_ns
    except OSError:
        return -1


def open_scene(job: RenderJob):
    """The job's stage, prepared for rendering (raises usdsparkle.scene.SceneError)."""
    from .scene import StageScene

    return StageScene(job.scene, purposes=job.purposes, camera=job.camera)


def make_renderer(job: RenderJob):
    """A Renderer for the job (raises render.context.GLUnavailable without EGL)."""
    from .render import Renderer

    return Renderer(job.width, job.height, ssaa=min(job.ssaa, 8), method_override=job.method,
                    noise=job.noise)


def aov_pixels(images: dict, aov: str, exposure: float) -> np.ndarray:
    """The image to write: beauty and sparkle scaled by 2^exposure (alpha kept)."""
    img = images[aov]
    if aov in ("beauty", "sparkle") and exposure:
        img = img.copy()
        img[..., :3] *= 2.0 ** exposure
    return img


def shading_notes(job: RenderJob, renderer) -> tuple[tuple[str, str], ...]:
    """(material, shading) of the frame the renderer last drew (GL backend only: the reference
    draws the sparkle alone)."""
    if job.backend != "gl":
        return ()
    return tuple(renderer.stats.shading.items())


def render_frame(job: RenderJob, stage_scene, renderer, time: float, path: str | Path) -> float:
    """Render the frame at `time` and write it atomically to `path`; returns its milliseconds.

    Raises FrameError (bad_input for a scene that cannot be read at that time)."""
    from .render.imagefile import ImageWriteError, write_image
    from .scene import SceneError

    start = _time.perf_counter()
    try:
        frame = stage_scene.frame(time)
    except SceneError as exc:
        raise FrameError(str(exc), bad_input=True) from None
    if job.backend == "reference":
        from .reference.image import reference_sparkle
        images = {"sparkle": reference_sparkle(
            frame, job.width, job.height, job.ssaa, method_override=job.method,
            noise="texture" if job.noise == "texture" else "perlin").astype(np.float32)}
    else:
        images = renderer.render(frame, aovs=(job.aov,))
    world_to_camera = np.linalg.inv(frame.camera.camera_to_world)
    metadata = {
        "usdsparkle:camera": stage_scene.camera_path or "<framing camera>",
        "usdsparkle:timeCode": json.dumps(time),
        "usdsparkle:renderSettings": json.dumps(job.settings(stage_scene.purposes),
                                                sort_keys=True),
        "usdsparkle:scene": job.scene,
    }
    try:
        write_image(path, aov_pixels(images, job.aov, job.exposure), half=job.half,
                    metadata=metadata, world_to_camera=world_to_camera)
    except (ImageWriteError, OSError) as exc:
        raise FrameError(f"{path}: cannot write the image ({exc})") from None
    return (_time.perf_counter() - start) * 1000.0
