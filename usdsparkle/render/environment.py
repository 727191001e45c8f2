"""A textured DomeLight's maps on the GPU (scene/environment.py computes them, once per file).

`EnvironmentTextures.get(path)` uploads the prefiltered radiance chain as one mipmapped
texture (level k of the chain is mip level k; the texture stops at the chain's last level) and
the irradiance map, cached per file; a file that cannot be read raises EnvironmentError once
and is remembered. `MaterialXEnvironment` makes the maps MaterialX's prefiltered environment
functions read: the same chain scaled by the dome's colour, plus the radiance of the uniform
domes (both maps are linear in the environment, and a constant prefilters to itself).
"""
from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from ..scene.environment import EnvironmentError, EnvironmentMap, environment_map
from ..scene.types import LightData

# OpenEXR latlong (ours) -> MaterialX's mx_latlong_projection (u = atan(x, -z) / 2 pi + 0.5):
# a half turn about +Y maps one onto the other.
MATERIALX_FROM_DOME = np.diag([-1.0, 1.0, -1.0])


@dataclass
class GpuEnvironment:
    radiance: moderngl.Texture
    irradiance: moderngl.Texture
    levels: int
    data: EnvironmentMap


def dome_from_world(light: LightData) -> np.ndarray:
    """(3, 3) rotation taking world directions into the dome's frame (scene/lights.py)."""
    frame = np.stack([np.asarray(light.axis_u, np.float64), np.asarray(light.axis_v, np.float64),
                      -np.asarray(light.direction, np.float64)], axis=1)
    return frame.T


def textured_dome(lights: list[LightData]) -> LightData | None:
    """The scene's textured dome (the loader keeps at most one)."""
    return next((x for x in lights if x.kind == "dome" and x.texture_file), None)


def _rgba(image: np.ndarray) -> bytes:
    """RGBA float32 bytes (llvmpipe filters 4-channel float textures much faster than RGB)."""
    h, w = image.shape[:2]
    out = np.ones((h, w, 4), np.float32)
    out[..., :3] = image
    return out.tobytes()


def upload_chain(ctx: moderngl.Context, levels: list[np.ndarray]) -> moderngl.Texture:
    """A mipmapped RGBA float texture whose mip k is levels[k] (periodic u, clamped v)."""
    h, w = levels[0].shape[:2]
    tex = ctx.texture((w, h), 4, _rgba(levels[0]), dtype="f4")
    tex.build_mipmaps(0, len(levels) - 1)
    for k, image in enumerate(levels[1:], start=1):
        tex.write(_rgba(image), level=k)
    tex.filter = (moderngl.LINEAR_MIPMAP_LINEAR, moderngl.LINEAR)
    tex.repeat_x, tex.repeat_y = True, False
    return tex


def upload_map(ctx: moderngl.Context, image: np.ndarray) -> moderngl.Texture:
    h, w = image.shape[:2]
    tex = ctx.texture((w, h), 4, _rgba(image), dtype="f4")
    tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
    tex.repeat_x, tex.repeat_y = True, False
    return tex


class EnvironmentTextures:
    """GPU maps per dome texture file; failures remembered, not retried."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._maps: dict[str, GpuEnvironment | EnvironmentError] = {}

    def get(self, path: str) -> GpuEnvironment:
        found = self._maps.get(path)
        if found is None:
            try:
                data = environment_map(path)
                found = GpuEnvironment(upload_chain(self.ctx, list(data.radiance)),
                                       upload_map(self.ctx, data.irradiance), data.levels, data)
            except EnvironmentError as exc:
                found = exc
            self._maps[path] = found
        if isinstance(found, EnvironmentError):
            raise found
        return found

    def release(self) -> None:
        for found in self._maps.values():
            if isinstance(found, GpuEnvironment):
                found.radiance.release()
                found.irradiance.release()
        self._maps.clear()


class MaterialXEnvironment:
    """MaterialX's environment maps for a scene with a textured dome: scale x chain + the
    uniform domes' radiance, cached for the last few (file, scale, constant) keys."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._maps: dict[tuple, tuple[moderngl.Texture, moderngl.Texture]] = {}

    def get(self, env: GpuEnvironment, scale, constant) -> tuple[moderngl.Texture,
                                                                 moderngl.Texture]:
        key = (env.data.path, tuple(float(c) for c in scale), tuple(float(c) for c in constant))
        found = self._maps.get(key)
        if found is None:
            s = np.asarray(key[1], np.float32)
            c = np.asarray(key[2], np.float32)
            found = (upload_chain(self.ctx, [x * s + c for x in env.data.radiance]),
                     upload_map(self.ctx, env.data.irradiance * s + c))
            if len(self._maps) >= 4:  # animated light colours: keep the newest few
                old = self._maps.pop(next(iter(self._maps)))
                for tex in old:
                    tex.release()
            self._maps[key] = found
        return found

    def release(self) -> None:
        for pair in self._maps.values():
            for tex in pair:
                tex.release()
        self._maps.clear()
