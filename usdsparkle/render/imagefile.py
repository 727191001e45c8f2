"""Writing rendered images: scene-linear EXR (float or half, with metadata) and sRGB PNG.

PNG goes through OpenImageIO's colour management, `colorconvert(buf, "lin_rec709_scene",
"srgb_rec709_scene")`, then UINT8 (clamped). Both are written to a temporary file and renamed
(`usdsparkle.atomic.atomic_path`), so a failed write leaves no partial image.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from ..atomic import atomic_path

IMAGE_EXTENSIONS = (".exr", ".png")


class ImageWriteError(OSError):
    """OpenImageIO could not write the image."""


def _buffer(image: np.ndarray, channel_names: tuple[str, ...] | None = None) -> oiio.ImageBuf:
    image = np.ascontiguousarray(image, dtype=np.float32)
    if image.ndim == 2:
        image = image[..., None]
    h, w, c = image.shape
    spec = oiio.ImageSpec(w, h, c, oiio.FLOAT)
    if channel_names is not None:
        if len(channel_names) != c:
            raise ValueError(f"{len(channel_names)} channel names for {c} channels")
        spec.channelnames = tuple(channel_names)
        if "A" in channel_names:
            spec.alpha_channel = channel_names.index("A")
    elif c == 1:  # (3 and 4 channels: ImageSpec's own R, G, B and A, alpha_channel 3)
        spec.channelnames = ("Z",)
    buf = oiio.ImageBuf(spec)
    buf.set_pixels(oiio.ROI(0, w, 0, h, 0, 1, 0, c), image)
    return buf


def write_image(path: str | os.PathLike, image: np.ndarray, *, half: bool = False,
                metadata: dict | None = None, world_to_camera: np.ndarray | None = None,
                channel_names: tuple[str, ...] | None = None, pixel_aspect: float = 1.0) -> None:
    """Write (H, W, C) float32 scene-linear pixels as EXR or PNG (by the extension). String
    `metadata` goes into the EXR header or PNG text chunks; the camera matrix into EXR only.
    `channel_names` (EXR only) names the channels, e.g. R G B A sparkle.R ... depth.Z for a
    multi-layer EXR. `pixel_aspect` (pixel width / height) goes into the standard
    PixelAspectRatio attribute, which compositors and viewers read to show anamorphic frames."""
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in IMAGE_EXTENSIONS:
        raise ValueError(f"{path}: unsupported image extension {ext!r} "
                         f"(use {', '.join(IMAGE_EXTENSIONS)})")
    if channel_names is not None and ext != ".exr":
        raise ValueError(f"{path}: named channel layers need EXR")
    buf = _buffer(image, channel_names)
    if ext == ".png":
        if buf.nchannels == 1:
            buf = oiio.ImageBufAlgo.channels(buf, (0, 0, 0), ("R", "G", "B"))
        converted = oiio.ImageBufAlgo.colorconvert(buf, "lin_rec709_scene", "srgb_rec709_scene")
        if converted.has_error:
            raise ImageWriteError(f"{path}: colour conversion failed: {converted.geterror()}")
        buf = converted
        buf.set_write_format(oiio.UINT8)
    else:
        buf.set_write_format(oiio.HALF if half else oiio.FLOAT)
        buf.specmod().attribute("compression", "zip")
    for key, value in (metadata or {}).items():  # EXR header attributes, PNG text chunks
        text = value if isinstance(value, str) else json.dumps(value, sort_keys=True)
        buf.specmod().attribute(key, text)
    if ext == ".exr":
        buf.specmod().attribute("PixelAspectRatio", float(pixel_aspect))
    if ext == ".exr" and world_to_camera is not None:
        # EXR stores row-vector matrices (the transpose of our column-vector convention).
        m = np.asarray(world_to_camera, dtype=np.float32).T.ravel()
        buf.specmod().attribute("worldtocamera", oiio.TypeMatrix, tuple(float(x) for x in m))
    with atomic_path(path) as tmp:
        if not buf.write(str(tmp), fileformat=ext.lstrip(".") if ext != ".exr" else "openexr"):
            raise ImageWriteError(f"{path}: {buf.geterror()}")
