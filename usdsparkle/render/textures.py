"""UsdUVTexture images on the GPU: OpenImageIO reading, colour space, mipmaps, wrap modes.

- `sourceColorSpace` auto: 8-bit images are sRGB, others raw. sRGB 8-bit images upload as
  SRGB8_ALPHA8 so the GPU decodes before filtering; sRGB float images are decoded here.
- Alpha is read unassociated (scene/images.py): rgb keeps its colour where alpha < 1; the
  shader premultiplies its output for the blend.
- Channels expand to RGBA as UsdUVTexture reads them: 1 -> (r, r, r, 1), 2 -> (r, r, r, g),
  3 -> (r, g, b, 1). Rows are flipped so st (0, 0) is the image's bottom-left corner.
- Wrap `useMetadata` reads the file's `wrapmodes` attribute (e.g. "periodic,clamp") and falls
  back to `black`, as the UsdPreviewSurface spec says.
- An unreadable file leaves the input at the texture's `fallback` (the renderer records a
  warning); a normal map that cannot be read is dropped.
"""
from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np
import OpenImageIO as oiio

from ..scene.images import open_texture
from ..scene.types import TextureRef

GL_SRGB8_ALPHA8 = 0x8C43
WRAP_CODES = {"repeat": 0, "mirror": 1, "clamp": 2, "black": 3}
CHANNEL_CODES = {"rgb": 0, "r": 1, "g": 2, "b": 3, "a": 4}
_OIIO_WRAP = {"periodic": "repeat", "mirror": "mirror", "clamp": "clamp", "black": "black",
              "default": "black"}


class TextureReadError(OSError):
    """An image file could not be read."""


@dataclass
class GpuTexture:
    texture: moderngl.Texture
    wrap_metadata: tuple[str, str]  # wrap modes the file's metadata asks for


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def linear_to_srgb(linear: np.ndarray) -> np.ndarray:
    """The sRGB encoding of linear values (negative ones as 0; above 1 stays above 1)."""
    c = np.clip(linear, 0.0, None)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1.0 / 2.4) - 0.055)


def _expand_rgba(pixels: np.ndarray) -> np.ndarray:
    h, w, n = pixels.shape
    if n == 1:
        return np.concatenate([pixels.repeat(3, axis=2), np.ones((h, w, 1), pixels.dtype)
                               * (255 if pixels.dtype == np.uint8 else 1)], axis=2)
    if n == 2:
        return np.concatenate([pixels[..., :1].repeat(3, axis=2), pixels[..., 1:2]], axis=2)
    if n == 3:
        alpha = np.full((h, w, 1), 255 if pixels.dtype == np.uint8 else 1, pixels.dtype)
        return np.concatenate([pixels, alpha], axis=2)
    return pixels[..., :4]


def load_texture(ctx: moderngl.Context, path: str, color_space: str) -> GpuTexture:
    """Read `path` with OpenImageIO and upload it with mipmaps (trilinear, anisotropic)."""
    buf = open_texture(path)
    if buf.has_error:
        raise TextureReadError(f"{path}: {buf.geterror()}")
    spec = buf.spec()
    eight_bit = spec.format.basetype in (oiio.UINT8, oiio.INT8)
    srgb = color_space == "sRGB" or (color_space == "auto" and eight_bit)
    wraps = str(spec.getattribute("wrapmodes") or "").split(",")
    wrap_meta = tuple(_OIIO_WRAP.get(w.strip(), "black") for w in (wraps + wraps)[:2]) \
        if wraps != [""] else ("black", "black")
    if eight_bit:
        pixels = buf.get_pixels(oiio.UINT8)
    else:
        pixels = buf.get_pixels(oiio.FLOAT)
    if pixels is None or buf.has_error:
        raise TextureReadError(f"{path}: {buf.geterror() or 'no pixels'}")
    pixels = np.asarray(pixels)
    if pixels.ndim == 2:
        pixels = pixels[..., None]
    pixels = _expand_rgba(pixels)[::-1]  # bottom row first: st (0, 0) is bottom-left
    h, w = pixels.shape[:2]
    if eight_bit:
        tex = ctx.texture((w, h), 4, np.ascontiguousarray(pixels, np.uint8).tobytes(), dtype="f1",
                          internal_format=GL_SRGB8_ALPHA8 if srgb else None)
    else:
        data = pixels.astype(np.float32)
        if srgb:
            data[..., :3] = srgb_to_linear(np.clip(data[..., :3], 0.0, None))
        tex = ctx.texture((w, h), 4, np.ascontiguousarray(data).tobytes(), dtype="f4")
    tex.build_mipmaps()
    tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    tex.anisotropy = 8.0
    return GpuTexture(tex, wrap_meta)


def resolve_wrap(ref_mode: str, metadata_mode: str) -> str:
    return metadata_mode if ref_mode == "useMetadata" else ref_mode


def transform_rows(ref: TextureRef) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """UsdTransform2d (scale, then rotation in degrees, then translation) as a 2x3 matrix."""
    a = np.radians(ref.st_rotation)
    c, s = float(np.cos(a)), float(np.sin(a))
    sx, sy = ref.st_scale
    tx, ty = ref.st_translation
    return (c * sx, -s * sy, tx), (s * sx, c * sy, ty)


class TextureCache:
    """Textures keyed by (file, colour space); failures are remembered, not retried."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._textures: dict[tuple[str, str], GpuTexture | TextureReadError] = {}
        self._samplers: dict[tuple[int, str, str], moderngl.Sampler] = {}
        self.uploads = 0  # textures loaded onto the GPU so far

    def get(self, ref: TextureRef) -> GpuTexture:
        key = (ref.file, ref.color_space)
        found = self._textures.get(key)
        if found is None:
            try:
                found = load_texture(self.ctx, ref.file, ref.color_space)
                self.uploads += 1
            except TextureReadError as exc:
                found = exc
            self._textures[key] = found
        if isinstance(found, TextureReadError):
            raise found
        return found

    def release(self) -> None:
        """Free every sampler and texture now."""
        for sampler in self._samplers.values():
            sampler.release()
        for found in self._textures.values():
            if not isinstance(found, TextureReadError):
                found.texture.release()
        self._samplers.clear()
        self._textures.clear()

    def sampler(self, gpu: GpuTexture, wrap_s: str, wrap_t: str) -> moderngl.Sampler:
        key = (id(gpu.texture), wrap_s, wrap_t)
        found = self._samplers.get(key)
        if found is None:
            found = self.ctx.sampler(
                repeat_x=wrap_s == "repeat", repeat_y=wrap_t == "repeat",
                filter=(moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR), anisotropy=8.0,
                texture=gpu.texture)
            self._samplers[key] = found
        return found
