"""One frame of a batch render: the job's settings, and render-and-write of a frame.

The in-process `usdsparkle render` and the farm's workers (`usdsparkle.farm`) both go through
`render_frame`, so a frame is the same bits wherever it was rendered. A `RenderJob` holds only
plain values (it travels to Dask workers by pickle); the stage and the renderer are opened from
it by `open_scene` and `make_renderer`, which a farm worker caches between chunks.
"""
from __future__ import annotations

import dataclasses
import json
import os
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass(frozen=True)
class RenderJob:
    """Everything a frame's pixels and metadata depend on, besides its time code and path."""

    scene: str                   # absolute path of the stage file
    scene_mtime_ns: int          # its modification time when the render started
    width: int
    height: int
    ssaa: int = 1
    method: str | None = None
    aovs: tuple[str, ...] = ("beauty",)
    backend: str = "gl"
    noise: str = "runtime"
    exposure: float = 0.0
    half: bool = False
    purposes: tuple[str, ...] = ("proxy",)
    camera: str | None = None
    pixel_aspect: float = 1.0    # pixel width / height (RenderSettings pixelAspectRatio)
    light_cutoff: float | None = None  # None: the renderer's default (scene/light_reach.py)
    light_merge: float | None = None   # None: the renderer's default (render/light_clusters.py)

    def scene_key(self) -> tuple:
        """What an opened stage depends on: the file (and its modification time), purposes and
        camera. A worker reuses its opened stage while this key stays the same."""
        return (self.scene, self.scene_mtime_ns, self.purposes, self.camera)

    def renderer_key(self) -> tuple:
        """What a Renderer (GL context objects, compiled programs, GPU caches) depends on."""
        return (self.width, self.height, min(self.ssaa, 8), self.method, self.noise,
                self.light_cutoff, self.light_merge)

    def settings(self, stage_purposes: tuple[str, ...]) -> dict:
        """The `usdsparkle:renderSettings` metadata written into each image."""
        return {"resolution": [self.width, self.height], "ssaa": self.ssaa,
                "method": self.method, "aov": ",".join(self.aovs), "backend": self.backend,
                "noise": self.noise, "exposure": self.exposure, "half": self.half,
                "pixelAspect": self.pixel_aspect, "purposes": list(stage_purposes),
                "light_cutoff": self.effective_light_cutoff(),
                "light_merge": self.effective_light_merge()}

    def effective_light_cutoff(self) -> float:
        from .scene.light_reach import LIGHT_CUTOFF
        return LIGHT_CUTOFF if self.light_cutoff is None else float(self.light_cutoff)

    def effective_light_merge(self) -> float:
        from .render.light_clusters import LIGHT_MERGE
        return LIGHT_MERGE if self.light_merge is None else float(self.light_merge)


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


def frame_metadata(job: RenderJob, camera_path: str | None, purposes: tuple[str, ...],
                   time: float) -> dict[str, str]:
    """The metadata every image carries (EXR header attributes, PNG text chunks): enough to
    tell, on --resume, whether an existing file was rendered with the same settings."""
    return {
        "usdsparkle:camera": camera_path or "<framing camera>",
        "usdsparkle:timeCode": json.dumps(time),
        "usdsparkle:renderSettings": json.dumps(job.settings(purposes), sort_keys=True),
        "usdsparkle:scene": job.scene,
        "usdsparkle:sceneModified": str(job.scene_mtime_ns),
    }


def open_scene(job: RenderJob):
    """The job's stage, prepared for rendering (raises usdsparkle.scene.SceneError, and
    FrameError when the file changed since the render started: its frames would mix two
    versions of the scene)."""
    from .scene import StageScene

    scene = StageScene(job.scene, purposes=job.purposes, camera=job.camera)
    if scene_mtime_ns(job.scene) != job.scene_mtime_ns:
        raise FrameError(f"{job.scene}: the scene file changed after the render started; "
                         "render again to use the new version")
    return scene


def make_renderer(job: RenderJob):
    """A Renderer for the job (raises render.context.GLUnavailable without EGL)."""
    from .render import Renderer

    return Renderer(job.width, job.height, ssaa=min(job.ssaa, 8), method_override=job.method,
                    noise=job.noise, light_cutoff=job.effective_light_cutoff(),
                    light_merge=job.effective_light_merge())


def render_size_problem(job: RenderJob, renderer) -> str | None:
    """Why `renderer`'s GL context cannot render the job's frames (a sample grid above its
    GL_MAX_* limits, or too much memory: render/limits.py), as render's --resolution message;
    None when it can. The serial render and each farm worker check their own context."""
    from .render.limits import render_size_problem as problem
    why = problem(renderer.ctx, job.width, job.height, min(job.ssaa, 8),
                  1 if job.aovs == ("beauty",) else 4)
    return f"--resolution {job.width}x{job.height}: {why}" if why else None


def aov_pixels(images: dict, aov: str, exposure: float) -> np.ndarray:
    """The image to write: beauty and sparkle scaled by 2^exposure (alpha kept)."""
    img = images[aov]
    if aov in ("beauty", "sparkle") and exposure:
        img = img.copy()
        img[..., :3] *= 2.0 ** exposure
    return img


# Channel names of each AOV in a multi-AOV EXR: beauty is the unprefixed RGBA layer
# compositors show by default, the others are layers `sparkle.R`, `normal.X`, `depth.Z`.
LAYER_CHANNELS = {"beauty": ("R", "G", "B", "A"), "sparkle": ("R", "G", "B"),
                  "normal": ("X", "Y", "Z"), "depth": ("Z",)}


def layered_pixels(images: dict, aovs: tuple[str, ...], exposure: float
                   ) -> tuple[np.ndarray, tuple[str, ...] | None]:
    """(H, W, C) pixels and channel names to write: one AOV as it is (names from its channel
    count), several stacked into named layers (see LAYER_CHANNELS)."""
    if len(aovs) == 1:
        return aov_pixels(images, aovs[0], exposure), None
    parts, names = [], []
    for aov in aovs:
        img = aov_pixels(images, aov, exposure)
        img = img[..., None] if img.ndim == 2 else img
        prefix = "" if aov == "beauty" else f"{aov}."
        parts.append(img)
        names += [prefix + c for c in LAYER_CHANNELS[aov][:img.shape[2]]]
    return np.concatenate(parts, axis=2), tuple(names)


def shading_notes(job: RenderJob, renderer) -> tuple[tuple[str, str], ...]:
    """(material, shading) of the frame the renderer last drew (GL backend only: the reference
    draws the sparkle alone)."""
    if job.backend != "gl":
        return ()
    return tuple(renderer.stats.shading.items())


def render_frame(job: RenderJob, stage_scene, renderer, time: float, path: str | Path,
                 scene_warnings: list[str] | None = None) -> float:
    """Render the frame at `time` and write it atomically to `path`; returns its milliseconds.
    `scene_warnings` gets the loader's warnings of the frame (a farm worker sends them back
    with the frame; in-process they are logged as the frame loads).

    Raises FrameError (bad_input for a scene that cannot be read at that time)."""
    from .render.imagefile import ImageWriteError, write_image
    from .render.imagecheck import image_problem, numpy_warnings_recorded
    from .scene import SceneError

    start = _time.perf_counter()
    numeric: list[str] = []  # raw numpy warnings: their causes are named by prim instead
    with numpy_warnings_recorded(numeric):
        try:
            frame = stage_scene.frame(time, aspect=job.width * job.pixel_aspect / job.height)
        except SceneError as exc:
            raise FrameError(str(exc), bad_input=True) from None
        if scene_warnings is not None:
            scene_warnings.extend(frame.warnings)
        if job.pixel_aspect != 1.0:
            frame = dataclasses.replace(
                frame, camera=dataclasses.replace(frame.camera, pixel_aspect=job.pixel_aspect))
        if job.backend == "reference":
            from .gl_reference import reference_sparkle
            images = {"sparkle": reference_sparkle(
                frame, job.width, job.height, job.ssaa, method_override=job.method,
                noise="texture" if job.noise == "texture" else "perlin").astype(np.float32)}
        else:
            images = renderer.render(frame, aovs=job.aovs)
        pixels, channels = layered_pixels(images, job.aovs, job.exposure)
        refused, notes = image_problem(
            pixels, half=job.half, time=time, path=path, frame=frame,
            aov=job.aovs[0] if len(job.aovs) == 1 else "layers",
            render_one=None if job.backend == "reference" else
            (lambda solo: layered_pixels(renderer.render(solo, aovs=job.aovs), job.aovs,
                                         job.exposure)[0]))
    if refused:  # an image with NaN/Inf is never written (issue 11)
        raise FrameError(refused)
    renderer.stats.warnings.extend(notes)
    world_to_camera = np.linalg.inv(frame.camera.camera_to_world)
    metadata = frame_metadata(job, stage_scene.camera_path, stage_scene.purposes, time)
    try:
        write_image(path, pixels, half=job.half, metadata=metadata,
                    world_to_camera=world_to_camera, channel_names=channels,
                    pixel_aspect=job.pixel_aspect)
    except (ImageWriteError, OSError) as exc:
        raise FrameError(f"{path}: cannot write the image ({exc})") from None
    return (_time.perf_counter() - start) * 1000.0
