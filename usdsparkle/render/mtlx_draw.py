"""Drawing MaterialX materials: programs from MaterialXGenGlsl, the renderer's lights packed
into MaterialX's LightData, the dome as MaterialX's environment maps, image samplers bound.

A MaterialX draw renders the surface into the beauty target only; the sparkle of a
SparkleMaterialAPI material (and the sparkle/normal/depth AOVs) come from a second, additive
pass of the renderer's own surface program in its `sparkle_only` variant, so the sparkle
pixels are those of the UsdPreviewSurface path (renderer.py).
"""
from __future__ import annotations

import time

import moderngl
import numpy as np

from ..mtlx.from_usd import MtlxNetwork, MtlxNetworkError
from ..mtlx.glsl import LIGHT_TYPES, MAX_MTLX_LIGHTS, GeneratedSurface, generate_surface
from .preprocess import ShaderCompileError, preprocess
from .textures import TextureCache, TextureReadError
from .uniforms import write_uniform
from .variants import LIGHT_GROUPS
from ..resources import shaders_dir

MTLX_TEXTURE_UNIT0 = 0   # image samplers use units 0.. ; the environment maps the last two
ENV_RADIANCE_UNIT = 12
ENV_IRRADIANCE_UNIT = 13
_GROUP_TYPE = {"sphere": LIGHT_TYPES["sphere"], "distant": LIGHT_TYPES["distant"],
               "rect": LIGHT_TYPES["area"], "disk": LIGHT_TYPES["area"]}


class MtlxProgram:
    """A linked MaterialX program and the generated surface it came from."""

    def __init__(self, program: moderngl.Program, surface: GeneratedSurface):
        self.program = program
        self.surface = surface


class MtlxPrograms:
    """Programs per network hash (identical networks share one), failures remembered."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._programs: dict[str, MtlxProgram | Exception] = {}
        self.compile_count = 0
        self.compile_ms = 0.0  # generation + compile + link, all programs (the bench's)

    def get(self, network: MtlxNetwork) -> MtlxProgram:
        """The program of `network`; raises MtlxNetworkError or ShaderCompileError (each
        only once per network: later calls raise the remembered error)."""
        found = self._programs.get(network.digest)
        if found is None:
            try:
                found = self._compile(network)
            except (MtlxNetworkError, ShaderCompileError) as exc:
                found = exc
            self._programs[network.digest] = found
        if isinstance(found, Exception):
            raise found
        return found

    def _compile(self, network: MtlxNetwork) -> MtlxProgram:
        start = time.perf_counter()
        surface = generate_surface(network)
        vertex = preprocess("mtlx/mtlx.vert.glsl", surface.vertex_defines(), shaders_dir())
        try:
            program = self.ctx.program(vertex_shader=vertex.text, fragment_shader=surface.pixel)
        except moderngl.Error as exc:
            first = " ".join(str(exc).split())[:400]
            raise ShaderCompileError(f"MaterialX program for {network.surface_nodedef} did "
                                     f"not compile: {first}") from None
        self.compile_count += 1
        self.compile_ms += (time.perf_counter() - start) * 1000.0
        return MtlxProgram(program, surface)

    def __len__(self) -> int:
        return sum(1 for p in self._programs.values() if isinstance(p, MtlxProgram))

    def release(self) -> None:
        for found in self._programs.values():
            if isinstance(found, MtlxProgram):
                found.program.release()
        self._programs.clear()


def light_data(counts: tuple[int, ...], packed: np.ndarray
               ) -> tuple[list[dict], np.ndarray, np.ndarray | None]:
    """The renderer's packed lights (lights.py) as MaterialX LightData entries (at most
    MAX_MTLX_LIGHTS, in the packed order), the summed radiance of the uniform domes, and the
    radiance scale of the textured dome (None without one)."""
    entries: list[dict] = []
    dome = np.zeros(3)
    textured = None
    index = 0
    for group, count in zip(LIGHT_GROUPS, counts):
        for _ in range(count):
            row0, row1, row2 = packed[3 * index: 3 * index + 3]
            index += 1
            if group == "dome":
                if row0[3] > 0.5:  # the textured dome (lights.py packs the flag)
                    textured = np.asarray(row1[:3], np.float64)
                else:
                    dome += row1[:3]
                continue
            entries.append({"type": _GROUP_TYPE[group], "position": row0[:3],
                            "direction": row2[:3], "color": row1[:3], "intensity": 1.0,
                            "decay_rate": float(row0[3])})
    return entries[:MAX_MTLX_LIGHTS], dome, textured


def object_from_world(item) -> np.ndarray:
    """(4, 4) world-to-object linear map of a MeshItem's first instance (no translation)."""
    world = np.asarray(item.local_to_world, np.float64)
    if item.instance_transforms is not None and len(item.instance_transforms):
        world = world @ np.asarray(item.instance_transforms[0], np.float64)
    out = np.eye(4)
    try:
        out[:3, :3] = np.linalg.inv(world[:3, :3])
    except np.linalg.LinAlgError:
        out[:3, :3] = np.linalg.pinv(world[:3, :3])
    return out


def set_lights(program: moderngl.Program, entries: list[dict]) -> None:
    for i, entry in enumerate(entries):
        prefix = f"u_lightData[{i}]."
        write_uniform(program, prefix + "type", entry["type"], "i4")
        for field in ("position", "direction", "color"):
            write_uniform(program, prefix + field, entry[field])
        write_uniform(program, prefix + "intensity", entry["intensity"])
        write_uniform(program, prefix + "decay_rate", entry["decay_rate"])
    write_uniform(program, "u_numActiveLightSources", len(entries), "i4")
    write_uniform(program, "u_viewPosition", (0.0, 0.0, 0.0))  # positions are camera-relative


class EnvironmentMaps:
    """MaterialX's prefiltered environment maps. Uniform domes: 1x1 textures holding the
    domes' radiance (a constant environment prefilters to itself; its irradiance map, which
    MaterialX stores as radiance convolved with the cosine lobe over pi, is the same constant).
    A textured dome: the maps of render/environment.py (MaterialXEnvironment)."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._textures: dict[tuple, moderngl.Texture] = {}

    def constant(self, radiance) -> moderngl.Texture:
        key = tuple(float(c) for c in radiance)
        tex = self._textures.get(key)
        if tex is None:
            data = np.array([*key, 1.0], np.float32)
            tex = self.ctx.texture((1, 1), 4, data.tobytes(), dtype="f4")
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self._textures[key] = tex
        return tex

    def bind(self, program: moderngl.Program, dome_radiance, textured=None) -> None:
        """Bind the environment of a draw: `dome_radiance` of the uniform domes alone, or with
        `textured` = (radiance map, irradiance map, levels, MaterialX's env matrix) of the
        textured dome, its scale and the uniform domes already in the maps."""
        if textured is None:
            radiance = irradiance = self.constant(dome_radiance)
            levels, matrix = 1, np.eye(4)
        else:
            radiance, irradiance, levels, matrix = textured
        for name, unit, tex in (("u_envRadiance", ENV_RADIANCE_UNIT, radiance),
                                ("u_envIrradiance", ENV_IRRADIANCE_UNIT, irradiance)):
            uniform = program.get(name, None)
            if uniform is not None:
                tex.use(unit)
                uniform.value = unit
        write_uniform(program, "u_envLightIntensity", 1.0)
        write_uniform(program, "u_envRadianceMips", levels, "i4")
        write_uniform(program, "u_envMatrix", np.asarray(matrix, np.float64).T)

    def release(self) -> None:
        for tex in self._textures.values():
            tex.release()
        self._textures.clear()


def bind_images(program: MtlxProgram, network: MtlxNetwork, textures: TextureCache,
                fallbacks: EnvironmentMaps, warnings: list[str], material: str) -> None:
    """Bind each image sampler of the network; an unreadable file binds a 1x1 texture of the
    image node's default (what MaterialX gives for a missing image)."""
    for unit, sampler in enumerate(program.surface.samplers, start=MTLX_TEXTURE_UNIT0):
        uniform = program.program.get(sampler, None)
        ref = network.textures.get(sampler)
        if uniform is None or ref is None:
            continue
        try:
            gpu = textures.get(ref)
            textures.sampler(gpu, ref.wrap_s, ref.wrap_t).use(unit)
        except TextureReadError as exc:
            warnings.append(f"{material}: MaterialX image unreadable ({exc}); using the image "
                            "node's default")
            fallbacks.constant(ref.fallback[:3]).use(unit)
        uniform.value = unit
