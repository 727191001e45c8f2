"""The real-time preview renderer: forward shading of a `Scene` into linear HDR float targets.

`Renderer(width, height, ssaa=1, method_override=None, uber=False, noise="runtime")`
`.render(scene, aovs=("beauty",))` returns {aov: (H, W, C) float32}: beauty (RGBA,
premultiplied alpha), sparkle (RGB, the sparkle radiance alone), normal (RGB, world shading
normal), depth (1 channel, camera distance in metres, 0 where nothing was hit).

Sampling is reproducible: each target pixel is the box average of ssaa x ssaa samples taken at
the pixel centres of the ssaa-times larger image (ssaa = 1: the pixel centre), averaged in float.
Depth averages over the covered samples only. No other antialiasing is applied.

`.render_rows(scene, y0, y1)` draws and reads only output rows [y0, y1) (a scissor on the
same supersampled target): the viewer refines a still image strip by strip, and the strips
together are exactly the image `render` gives, pixel for pixel.
"""
from __future__ import annotations

import dataclasses
import math
import os
import time
from dataclasses import dataclass, field

import moderngl
import numpy as np

from ..core.params import FOOTPRINT_QUALITIES, SparkleParams, sparkle_bound
from ..core import methods
from ..peers.uniforms import footprint_uniforms, glint_uniforms
from ..scene.images import texture_without_uvs_message, unreadable_texture_message
from ..scene.light_reach import (LIGHT_CUTOFF, LIGHT_NODE_ROWS, MAX_LIGHTS, NODE_ROWS,
                                 cutoff_irradiance, lights_reaching, reach_table, reaches_at,
                                 tiles_lights, too_many_lights_message)
from ..scene.types import MaterialData, MeshItem, Scene
from .camera import clip_range, projection, view_rotation
from .context import gl_context
from .environment import (MATERIALX_FROM_DOME, EnvironmentTextures, MaterialXEnvironment,
                          dome_from_world, textured_dome)
from .gpu_mesh import GpuMesh, GpuMeshCache
from .light_clusters import (LIGHT_MERGE, LightTree, TileGrid, build_tree, camera_frame, frame_tile_lists,
                             frame_tiles, lobe_merge_scale, merge_problem, narrowest_lobe,
                             tile_size, tree_key)
from .lights import (default_camera_light, light_cutoff_problem, light_group, pack_lights,
                     pad_lights, padded_counts, strongest_lights)
from .mtlx_draw import (MAX_MTLX_LIGHTS, EnvironmentMaps, MtlxProgram, MtlxPrograms, bind_images,
                        light_data, object_from_world, set_lights)
from .noise_texture import RESOLUTION, noise_texture_data
from .phases import PhaseClock
from ..scene import primvar_inputs as primvars
from ..core.pcg import seed_vectors
# the one uniform writer (renderer, point harness, MaterialX draws) and its record
from .uniforms import UnwrittenUniformError, unwritten_uniforms
from .uniforms import write_uniform as _write, written as _written
from .textures import (CHANNEL_CODES, WRAP_CODES, TextureCache, TextureReadError, resolve_wrap,
                       transform_rows)
from .variants import (LIGHT_GROUPS, TEXTURE_INPUTS, UBER_LIGHT_SLOTS, CompiledProgram,
                       ProgramCache, VariantKey, compile_program, has_clearcoat)

AOVS = ("beauty", "sparkle", "normal", "depth")
NOISE_MODES = ("runtime", "texture")
SPARKLE_SKIP_BELOW = 1e-6   # default early-out threshold (absolute sparkle radiance)
SPARKLE_LEVELS = 96
NOISE_UNIT = 15             # texture unit of the noise texture; inputs use units 0..9
DICTIONARY_UNIT = 14        # texture unit of the chermain2020 dictionary
ENV_RADIANCE_UNIT = 10      # a textured dome's prefiltered radiance and irradiance maps
ENV_IRRADIANCE_UNIT = 11
GBUFFER_UNIT = 4            # the deferred pass's four G-buffer targets: units 4..7
DEFERRED_SLOTS = 256        # deferred draws in one frame (more are shaded forward)

# UsdPreviewSurface fallbacks (spec) for inputs a MaterialData leaves out.
PREVIEW_FALLBACKS: dict[str, object] = {
    "diffuseColor": (0.18, 0.18, 0.18), "emissiveColor": (0.0, 0.0, 0.0),
    "useSpecularWorkflow": 0, "specularColor": (0.0, 0.0, 0.0), "metallic": 0.0,
    "roughness": 0.5, "clearcoat": 0.0, "clearcoatRoughness": 0.01, "opacity": 1.0,
    "opacityThreshold": 0.0, "ior": 1.5, "occlusion": 1.0,
}
_COLOR_INPUTS = ("diffuseColor", "emissiveColor", "specularColor")


@dataclass
class RenderStats:
    """What the last frame drew (the bench and tests read these)."""

    triangles: int = 0
    draw_calls: int = 0
    lights_after_culling: int = 0      # sum over draws of the lights uploaded to each
    lights_per_draw: list[int] = field(default_factory=list)
    sparkle_materials: int = 0         # distinct materials drawn with a sparkle method
    variants_compiled: int = 0         # programs in the cache (all frames)
    variant_keys: list[VariantKey] = field(default_factory=list)  # used by this frame
    compile_ms: float = 0.0            # shader compile + link time inside this frame
    tile_draws: int = 0                # screen tiles of tiled draws (each its light list)
    tile_mean_lights: float = 0.0      # their mean light-list length (lights + merged)
    merged_lights: bool = False        # some tile's list held a merged representative
    deferred_draws: int = 0            # tiled draws whose tile lights the deferred pass shaded
    light_iterations: int | None = None  # local-light loop trips summed over the shaded
                                       # fragments (count_light_iterations only)
    phase_ms: dict[str, float] | None = None  # ms per phase of render/phases.PHASES
                                       # (time_phases only)
    warnings: list[str] = field(default_factory=list)
    # material path -> the shading it was drawn with this frame (MaterialX, UsdPreviewSurface)
    shading: dict[str, str] = field(default_factory=dict)


class FrameLights:
    """The frame's lights packed once (pack_lights); a draw's culled subset is then a gather
    of their rows, the same rows pack_lights gives that subset (each light's rows depend on
    the light, the camera and its reach alone), without packing every light once per draw."""

    def __init__(self, lights: list, camera_position, reaches: list[float]):
        group = [LIGHT_GROUPS.index(light_group(x)) for x in lights]
        order = sorted(range(len(lights)), key=group.__getitem__)  # pack_lights' order
        _, packed = pack_lights([lights[k] for k in order], camera_position,
                                [reaches[k] for k in order])
        self._blocks = packed.reshape(-1, 3, 4)
        self._block_of = {id(lights[k]): (group[k], i) for i, k in enumerate(order)}

    def pack(self, subset: list) -> tuple[tuple[int, ...], np.ndarray]:
        """pack_lights(subset, camera, their reaches): counts per group and (n*3, 4) rows."""
        found = sorted((self._block_of[id(x)] for x in subset), key=lambda gb: gb[0])
        counts = tuple(sum(g == k for g, _ in found) for k in range(len(LIGHT_GROUPS)))
        rows = self._blocks[[b for _, b in found]].reshape(-1, 4) if found else \
            np.zeros((0, 4), np.float32)
        return counts, rows


@dataclass
class _Draw:
    item: MeshItem
    mesh: GpuMesh
    key: VariantKey
    material: MaterialData | None
    sparkle: SparkleParams | None
    lights: np.ndarray                 # packed (n*3, 4) float32
    inputs: dict[str, object]          # preview surface values after texture fallbacks
    textures: dict[str, tuple]         # input -> (GpuTexture, TextureRef, wrap_s, wrap_t)
    blended: bool
    sort_distance: float
    bounds: tuple[np.ndarray, np.ndarray]  # world box (lo, hi), metres
    primvar_layout: tuple[tuple[str, str], ...] = ()  # (input, primvar) fed per vertex
    mtlx: MtlxProgram | None = None    # MaterialX surface program; `key` is then the additive
    mtlx_pass: bool = False            # sparkle/AOV pass drawn after it (when mtlx_pass)
    light_count: int = 0               # lights in `lights` (the rest is null padding)
    environment: tuple | None = None   # (textured dome LightData, GpuEnvironment)
    tiled: bool = False                # per-pixel tile light lists (render/light_clusters.py)
    far_distance: float = 0.0          # camera to the box's farthest corner (opaque order)


# Debug check (the test suite turns it on through this variable, tests/conftest.py): after a
# draw's uniforms are set, every uniform its program declares must have been written, so a
# uniform renamed on one side only fails loudly instead of silently keeping its zero default.
# The uber program declares every uniform and reads each behind a runtime switch: its draws
# write the switched-off ones too (neutral values: no dome, no sparkle, no layer table), so the
# same check holds for it.
CHECK_UNIFORMS_ENV = "USDSPARKLE_CHECK_UNIFORMS"


def shading_label(material: MaterialData, mtlx: MtlxProgram | None) -> str:
    """How a material is drawn, for `render`'s once-per-material line."""
    if mtlx is not None:
        return (f"{material.shading} ({material.mtlx_shader}), MaterialXGenGlsl program "
                f"{mtlx.surface.digest[:10]}")
    if material.mtlx_shader is not None:
        return f"{material.shading} ({material.mtlx_shader}), through its UsdPreviewSurface mapping"
    return material.shading


def sparkle_env_alpha(params: SparkleParams | None) -> float:
    """The roughness at which the sparkle reads a textured dome (SparkleParams.env_alpha); 0
    without a sparkle."""
    return 0.0 if params is None else params.env_alpha


def finish_aov(aov: str, mean: np.ndarray) -> np.ndarray:
    """The AOV image from the per-pixel mean of its raw RGBA samples: beauty as is, depth
    divided by the covered fraction (kept in alpha), the others' RGB."""
    if aov == "beauty":
        img = mean
    elif aov == "depth":
        coverage = mean[..., 3:4]
        img = np.divide(mean[..., 0:1], coverage, out=np.zeros_like(coverage), where=coverage > 0)
    else:
        img = mean[..., :3]
    return np.ascontiguousarray(img, dtype=np.float32)


def effective_method(material: MaterialData | None, override: str | None) -> str:
    """The sparkle method a draw uses: the material's, replaced by the override (which only
    applies to materials that have SparkleMaterialAPI)."""
    if material is None or material.sparkle is None:
        return methods.NONE.name
    return override if override is not None else material.sparkle.method


def sparkle_variant_fields(params: SparkleParams, method: str) -> dict:
    """The VariantKey fields a sparkle material contributes (the method's fixed counts, e.g.
    wang2016's one grid and one seed, replace the authored ones)."""
    spec = methods.get(method)
    if not spec.sparkles:
        return {}
    if spec.pure_glint:  # no multi-grid code: only what the glint shader reads
        return dict(method=method, anisotropic=params.roughness_x != params.roughness_y)
    grid_count, seed_count = spec.drawn_layers(params.grid_count, params.seed_count)
    quality = params.quality if spec.qualities else "paper"
    harmonics = 0
    if quality in FOOTPRINT_QUALITIES:  # the loop bound of the layer-mean harmonics
        from ..core.footprint import fourier_table, harmonic_count
        harmonics = harmonic_count(fourier_table(params))
    return dict(
        method=method,
        anisotropic=params.roughness_x != params.roughness_y,
        jitter=params.jitter != 0.0 and params.noise_density != 0.0,
        grid_count=grid_count,
        seed_count=seed_count,
        color_variation=params.color_variation > 0.0,
        fade=params.fade_distance > 0.0,
        space=params.space,
        quality=quality,
        harmonics=harmonics,
        stretch=params.grazing_stretch == "on",
        wang_view=spec.wang_view,
        unlit=spec.wang_view and params.wang_lighting == "unlit",
    )


def _covered_rect(grids: list[TileGrid], size: int, samples: tuple[int, int],
                  scissor) -> tuple[int, int, int, int] | None:
    """The rectangle (x, y, w, h in samples) of the screen tiles these tile grids cover,
    within `scissor` (None: the whole target); None when it is empty. Outside it no pixel
    shows one of their draws (each such pixel lies in a tile with its draw's cell), so the
    deferred pass needs no fragment there: on the animated sample the sky is a third of the
    screen."""
    if not grids:
        return None
    width, height = samples
    x0 = min(g.column for g in grids) * size
    y0 = min(g.row for g in grids) * size
    x1 = min(max(g.column + g.columns for g in grids) * size, width)
    y1 = min(max(g.row + g.rows for g in grids) * size, height)
    if scissor is not None:
        sx, sy, sw, sh = scissor
        x0, y0, x1, y1 = max(x0, sx), max(y0, sy), min(x1, sx + sw), min(y1, sy + sh)
    if x1 <= x0 or y1 <= y0:
        return None
    return (x0, y0, x1 - x0, y1 - y0)


def _view_direction_uniforms(camera) -> list[tuple[str, object, str]]:
    """The uniforms from which a fragment finds V (shaders/view.glsl's viewDirection):
    u_ortho, and u_orthoToCamera, the world direction towards an orthographic camera."""
    to_camera = np.asarray(camera.camera_to_world, float)[:3, 2]
    return [("u_ortho", int(camera.projection == "orthographic"), "i4"),
            ("u_orthoToCamera", to_camera / (np.linalg.norm(to_camera) or 1.0), "f4")]


def _write_view_direction(program: moderngl.Program, camera) -> None:
    for name, value, dtype in _view_direction_uniforms(camera):
        _write(program, name, value, dtype)


# The texture uniforms of a draw without textures: identity transform rows, unit scale,
# zero bias and modes (read-only; a textured draw fills a copy).
_TEXTURE_SAMPLERS = tuple(f"u_tex_{name}" for name in TEXTURE_INPUTS)
_UNTEXTURED = (np.tile([1.0, 0.0, 0.0], (len(TEXTURE_INPUTS), 1)),
               np.tile([0.0, 1.0, 0.0], (len(TEXTURE_INPUTS), 1)),
               np.ones((len(TEXTURE_INPUTS), 4)), np.zeros((len(TEXTURE_INPUTS), 4)),
               np.zeros((len(TEXTURE_INPUTS), 4), np.int32))
for _rows in _UNTEXTURED:
    _rows.flags.writeable = False


def _tiled_key(key: VariantKey, merged: bool, deferred: bool) -> VariantKey:
    """A tiled draw's key: its tile lists merged or not; deferred, its lights are the
    deferred pass's (no tile loop of its own)."""
    if deferred:
        return VariantKey(**{**key.__dict__, "light_tiles": False, "merged_lights": False,
                             "deferred_lights": True})
    return VariantKey(**{**key.__dict__, "merged_lights": merged})


def _release_cache(cache: dict, gl_objects) -> None:
    """Release the GL objects `gl_objects(entry)` names for each entry of `cache` (None
    skipped), then empty it - Renderer.release's one loop over its per-size caches."""
    for entry in cache.values():
        for obj in gl_objects(entry):
            if obj is not None:
                obj.release()
    cache.clear()


class Renderer:
    """Forward renderer of Scene frames into float32 numpy images (see module doc)."""

    def __init__(self, width: int, height: int, ssaa: int = 1, method_override: str | None = None,
                 uber: bool = False, noise: str = "runtime",
                 sparkle_skip_below: float = SPARKLE_SKIP_BELOW, share: "Renderer | None" = None,
                 materialx: bool = True, light_cutoff: float = LIGHT_CUTOFF,
                 zero_weight_skip: bool = True, light_merge: float = LIGHT_MERGE,
                 light_tiles: bool = True, count_light_iterations: bool = False,
                 deferred_lights: bool = True, time_phases: bool = False,
                 term_probe: int = 0):
        """`share`: use that renderer's programs, GPU geometry and textures instead of making
        new ones (the viewer draws interaction frames and still strips at other sizes).
        `materialx`: draw MaterialX materials with MaterialXGenGlsl programs (else through
        their UsdPreviewSurface mapping).
        `light_cutoff`: light culling by bounded contribution (scene/light_reach.py); 0: none.
        `zero_weight_skip`: False only to measure the footprint modes' exact skip.
        `light_tiles`: draws reached by many local lights loop, per pixel, over their screen
        tile's light list (render/light_clusters.py), where far lights merge into
        representatives by `light_merge` (0: none).
        `count_light_iterations`: measurement only: each frame counts the local-light loop
        trips of its shaded fragments (stats.light_iterations), a load-independent cost.
        `deferred_lights`: opaque tiled draws without sparkle write a G-buffer and one screen
        pass shades their tile lights once per visible pixel (shaders/deferred_lights.frag.glsl;
        False: in each draw's own pass, e.g. to measure what deferring buys).
        `time_phases`: measurement only: each frame records the milliseconds of its phases
        (stats.phase_ms, render/phases.py), with a ctx.finish() between phases, which slows
        the frame a little; programs do not depend on it, so it may be switched between
        frames.
        `term_probe`: measurement only (usdsparkle/bench/quantum_skip.py): 1 or 2 makes the
        footprint draws write their terms' bounds to the AOV targets in place of the AOVs
        (not with `uber`: the uber program has no probe)."""
        if width < 1 or height < 1 or ssaa < 1:
            raise ValueError(f"bad render size {width}x{height} ssaa {ssaa}")
        if noise not in NOISE_MODES:
            raise ValueError(f"noise must be one of {NOISE_MODES}, got {noise!r}")
        if method_override is not None and method_override not in methods.names():
            raise ValueError(f"unknown sparkle method {method_override!r}")
        self.width, self.height, self.ssaa = int(width), int(height), int(ssaa)
        self.method_override = method_override
        self.uber = bool(uber)
        self.noise = noise
        self.sparkle_skip_below = float(sparkle_skip_below)
        self.check_uniforms = os.environ.get(CHECK_UNIFORMS_ENV) == "1"
        if light_cutoff_problem(light_cutoff):  # the CLI's check, here for library callers
            raise ValueError(f"light cutoff {light_cutoff!r}: {light_cutoff_problem(light_cutoff)}")
        self.light_cutoff = float(light_cutoff)  # 0: no light is culled by its contribution
        if merge_problem(light_merge):
            raise ValueError(f"light merge {light_merge!r}: {merge_problem(light_merge)}")
        self.light_merge = float(light_merge)
        self.light_tiles = bool(light_tiles)
        self.count_light_iterations = bool(count_light_iterations)
        self.deferred_lights = bool(deferred_lights)
        self.time_phases = bool(time_phases)
        # per target framebuffer: its G-buffer framebuffer, the light pass's, the 4 targets
        self._gbuffers: dict[int, tuple] = {}
        self._deferred_programs: dict[tuple, CompiledProgram] = {}
        self._screen_vaos: dict[int, moderngl.VertexArray] = {}
        self._tree: LightTree | None = None  # the light tree, kept while the lights stay
        # the frame's tree nodes (a uniform block), tile lists and trip counter (storage)
        self._light_buffers: dict[str, moderngl.Buffer] = {}
        # False only to measure the footprint modes' exact skip (X where alpha' = 0)
        self.zero_weight_skip = bool(zero_weight_skip)
        if term_probe not in (0, 1, 2):
            raise ValueError(f"term_probe must be 0, 1 or 2, got {term_probe!r}")
        if term_probe and self.uber:  # VariantKey.as_uber drops the switch: no probe drawn
            raise ValueError("term_probe needs the specialised programs, not uber=True")
        self.term_probe = int(term_probe)
        self.ctx = gl_context()
        self._owner = share
        if share is None:
            self.programs = ProgramCache(self.ctx)
            self.meshes = GpuMeshCache(self.ctx)
            self.textures = TextureCache(self.ctx)
            self.mtlx_programs = MtlxPrograms(self.ctx)
            self.environment = EnvironmentMaps(self.ctx)
            self.env_textures = EnvironmentTextures(self.ctx)
            self.mtlx_environment = MaterialXEnvironment(self.ctx)
        else:
            self.programs, self.meshes, self.textures = share.programs, share.meshes, share.textures
            self.mtlx_programs, self.environment = share.mtlx_programs, share.environment
            self.env_textures, self.mtlx_environment = share.env_textures, share.mtlx_environment
        # MaterialX materials: MaterialXGenGlsl programs (not in the uber mode, which draws
        # every material with one program), else their UsdPreviewSurface mapping.
        self.materialx = bool(materialx) and not self.uber
        self._beauty_only: dict[int, moderngl.Framebuffer] = {}
        self.stats = RenderStats()
        self._framebuffers: dict[bool, tuple[moderngl.Framebuffer, list[moderngl.Texture]]] = {}
        self._noise_texture: moderngl.Texture | None = None
        self._dictionary_texture: moderngl.Texture | None = None
        # one-off builds of shared resources (the 3D noise texture) in milliseconds, all
        # frames: time_frame leaves them out of a frame's time, the bench lists them apart
        self.setup_ms = 0.0

    # ---------------------------------------------------------------- public API
    @property
    def sample_size(self) -> tuple[int, int]:
        return self.width * self.ssaa, self.height * self.ssaa

    def render(self, scene: Scene, aovs=("beauty",)) -> dict[str, np.ndarray]:
        """Render one frame; returns the requested AOVs as (H, W, C) float32 arrays."""
        aovs = self._check_aovs(aovs)
        fbo, targets = self._framebuffer(aovs != ("beauty",))
        self._draw_frame(scene, aovs, fbo)
        return self._read(targets, aovs)

    def render_rows(self, scene: Scene, y0: int, y1: int, aovs=("beauty",)
                    ) -> dict[str, np.ndarray]:
        """Render only output rows [y0, y1) (0 = top): every draw runs as in `render`, the
        scissor keeps the samples outside those rows from being shaded. Returns each AOV's
        (y1 - y0, W, C) float32 rows, equal to the same rows of `render`'s image."""
        aovs = self._check_aovs(aovs)
        if not 0 <= y0 < y1 <= self.height:
            raise ValueError(f"rows {y0}:{y1} outside the image's {self.height} rows")
        s = self.ssaa
        fbo, _ = self._framebuffer(aovs != ("beauty",))
        region = (0, (self.height - y1) * s, self.width * s, (y1 - y0) * s)  # GL: bottom-up
        self._draw_frame(scene, aovs, fbo, scissor=region)
        out = {}
        for aov in aovs:
            data = fbo.read(viewport=region, components=4, dtype="f4",
                            attachment=AOVS.index(aov))
            raw = np.frombuffer(data, dtype=np.float32).reshape(region[3], region[2], 4)[::-1]
            blocks = raw.reshape(y1 - y0, s, self.width, s, 4).astype(np.float64)
            out[aov] = finish_aov(aov, blocks.mean(axis=(1, 3)))
        return out

    def time_frame(self, scene: Scene, aovs=("beauty",)) -> float:
        """Draw one frame and return its milliseconds (CPU preparation + GPU work, bracketed
        by ctx.finish(), no read-back). The bench interleaves these calls across renderers;
        the first call of a renderer includes shader compilation and uploads, but not the
        one-off build of the 3D noise texture (`setup_ms` counts it apart)."""
        aovs = self._check_aovs(aovs)
        fbo, _ = self._framebuffer(aovs != ("beauty",))
        self.ctx.finish()
        owner = self._owner or self  # a sharing renderer's noise texture is its owner's
        setup_before = owner.setup_ms
        start = time.perf_counter()
        self._draw_frame(scene, aovs, fbo)
        self.ctx.finish()
        return (time.perf_counter() - start) * 1000.0 - (owner.setup_ms - setup_before)

    def release(self) -> None:
        """Free this renderer's GL objects (targets, meshes, textures, programs). moderngl
        does not free them on garbage collection, so a process that makes many renderers
        (the bench) releases each one when done with it."""
        _release_cache(self._framebuffers,
                       lambda entry: (*entry[0].color_attachments, entry[0].depth_attachment, entry[0]))
        _release_cache(self._beauty_only, lambda fbo: (fbo,))
        _release_cache(self._light_buffers, lambda buffer: (buffer,))
        _release_cache(self._gbuffers, lambda entry: (entry[0], entry[1], *entry[2]))
        _release_cache(self._screen_vaos, lambda vao: (vao,))
        _release_cache(self._deferred_programs, lambda compiled: (compiled.program,))
        if self._owner is not None:
            return  # the caches are the owner's to release
        self.mtlx_programs.release()
        self.environment.release()
        self.env_textures.release()
        self.mtlx_environment.release()
        self.meshes.release()
        self.textures.release()
        self.programs.release()
        if self._noise_texture is not None:
            self._noise_texture.release()
            self._noise_texture = None
        if self._dictionary_texture is not None:
            self._dictionary_texture.release()
            self._dictionary_texture = None

    def variant_keys(self, scene: Scene) -> list[VariantKey]:
        """The keys the scene's draws would use (no drawing)."""
        return [d.key for d in self._prepare(scene, aovs_on=False)]

    def variant_key_of(self, scene: Scene, index: int) -> VariantKey | None:
        """The key scene.meshes[index] is drawn with (None: it is not drawn)."""
        item = scene.meshes[index]
        return next((d.key for d in self._prepare(scene, aovs_on=False) if d.item is item), None)

    # ---------------------------------------------------------------- frame setup
    @staticmethod
    def _check_aovs(aovs) -> tuple[str, ...]:
        aovs = (aovs,) if isinstance(aovs, str) else tuple(aovs)
        unknown = [a for a in aovs if a not in AOVS]
        if unknown or not aovs:
            raise ValueError(f"unknown AOV(s) {unknown}; choose from {AOVS}")
        return aovs

    def _framebuffer(self, with_aovs: bool):
        found = self._framebuffers.get(with_aovs)
        if found is None:
            size = self.sample_size
            targets = [self.ctx.texture(size, 4, dtype="f4") for _ in range(4 if with_aovs else 1)]
            depth = self.ctx.depth_renderbuffer(size)
            found = (self.ctx.framebuffer(color_attachments=targets, depth_attachment=depth), targets)
            self._framebuffers[with_aovs] = found
        return found

    def _noise(self) -> moderngl.Texture:
        if self._owner is not None:
            return self._owner._noise()
        if self._noise_texture is None:
            self.ctx.finish()
            start = time.perf_counter()
            data = noise_texture_data()
            tex = self.ctx.texture3d((RESOLUTION,) * 3, 1, data.tobytes(), dtype="f2")
            tex.filter = (moderngl.LINEAR, moderngl.LINEAR)
            tex.repeat_x = tex.repeat_y = tex.repeat_z = True
            self.ctx.finish()
            self.setup_ms += (time.perf_counter() - start) * 1000.0
            self._noise_texture = tex
        return self._noise_texture

    def _dictionary(self) -> moderngl.Texture:
        """The chermain2020 dictionary (usdsparkle/core/slope_dictionary.py) as an R32F texture,
        read with texelFetch (the shader interpolates itself, like the reference)."""
        if self._owner is not None:
            return self._owner._dictionary()
        if self._dictionary_texture is None:
            from ..core.slope_dictionary import dictionary
            table = dictionary()
            tex = self.ctx.texture((table.shape[1], table.shape[0]), 1, table.tobytes(),
                                   dtype="f4")
            tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            self._dictionary_texture = tex
        return self._dictionary_texture

    @staticmethod
    def _primvar_inputs(item: MeshItem, material: MaterialData, values: dict,
                        warnings: list[str] | None = None) -> tuple[tuple[str, str], ...]:
        """Inputs fed by primvar readers (scene/primvar_inputs.primvar_layout)."""
        return primvars.primvar_layout(item, material, values, warnings)

    def _material_inputs(self, item: MeshItem, material: MaterialData | None,
                         warnings: list[str], with_textures: bool = True) -> tuple[dict, dict]:
        """Preview surface values and usable textures (unusable ones fall back).
        `with_textures` False: values only (a MaterialX program binds its own images)."""
        values = dict(PREVIEW_FALLBACKS)
        textures: dict[str, tuple] = {}
        if material is None:
            return values, textures
        values.update({k: v for k, v in material.inputs.items() if k in values})
        for name, ref in (material.textures.items() if with_textures else ()):
            if name not in TEXTURE_INPUTS:
                continue
            gpu = None
            if item.uvs is None:
                warnings.append(texture_without_uvs_message(item.prim_path, name))
            else:
                try:
                    gpu = self.textures.get(ref)
                except TextureReadError as exc:
                    warnings.append(unreadable_texture_message(material.path, name, exc))
            if gpu is None:
                if name != "normal" and name in values:
                    fb = ref.fallback
                    if name in _COLOR_INPUTS:
                        values[name] = tuple(fb[:3]) if ref.output == "rgb" else \
                            (fb[CHANNEL_CODES[ref.output] - 1],) * 3
                    else:
                        values[name] = fb[max(CHANNEL_CODES.get(ref.output, 1), 1) - 1]
                continue
            wrap_s = resolve_wrap(ref.wrap_s, gpu.wrap_metadata[0])
            wrap_t = resolve_wrap(ref.wrap_t, gpu.wrap_metadata[1])
            textures[name] = (gpu, ref, wrap_s, wrap_t)
        return values, textures

    def _prepare(self, scene: Scene, aovs_on: bool) -> list[_Draw]:
        """CPU work of a frame: per item its variant, culled lights and instance matrices."""
        warnings: list[str] = []
        lights = list(scene.lights) or [default_camera_light(scene)]
        lights, environment = self._environment(lights, warnings)
        cam = scene.camera.position
        draws = []
        self.meshes.begin_frame()
        boxes = {}
        for item in scene.meshes:
            if len(item.indices) == 0:
                continue
            mesh = self.meshes.get(item)
            boxes[id(item)] = (mesh, *mesh.update_instances(item, scene.camera))
        threshold = cutoff_irradiance(lights, [b[1:] for b in boxes.values()],
                                      self.light_cutoff)
        reaches = reaches_at(lights, threshold)  # light_reaches, its threshold kept
        table = reach_table(lights, reaches)
        groups = [light_group(x) for x in lights]
        in_scene = tuple(groups.count(g) for g in LIGHT_GROUPS)
        sphere = np.array([g == "sphere" for g in groups], bool)
        local = [(x, r) for x, r, s in zip(lights, reaches, sphere.tolist()) if s]
        frame_lights = FrameLights(lights, cam, reaches)
        tree = None
        # The frame's expected-value tables in one batch, before the draws' variant keys
        # (which hold each table's harmonic count): a stage of many materials does not pay
        # a table at a time.
        from ..core.footprint import prefetch_tables
        drawn = (scene.materials.get(item.material_path) for item in scene.meshes
                 if id(item) in boxes and item.material_path)
        prefetch_tables(m.sparkle for m in drawn if m is not None and m.sparkle is not None
                        and m.sparkle.quality in FOOTPRINT_QUALITIES)
        for item in scene.meshes:
            if id(item) not in boxes:
                continue
            mesh, lo, hi = boxes[id(item)]
            material = scene.materials.get(item.material_path) if item.material_path else None
            mtlx = self._mtlx_program(material, warnings)
            values, textures = self._material_inputs(item, material, warnings,
                                                     with_textures=mtlx is None)
            layout = self._primvar_inputs(item, material, values, warnings) if material else ()
            fed = tuple(name for name, _ in layout)
            method = effective_method(material, self.method_override)
            sparkle = material.sparkle if methods.get(method).sparkles else None
            reached = lights_reaching(table, lo, hi)  # cull_lights' mask
            # many local lights: the sphere group from the pixel's tile list (the tree of
            # the scene's local lights must fit the node block; validate decides alike)
            tiled = (self.light_tiles and not self.uber
                     and tiles_lights(len(local), int(np.count_nonzero(reached & sphere)),
                                      mtlx is not None))
            reaching = int(np.count_nonzero(reached))
            if tiled:
                reached &= ~sphere
                tree = tree or self._light_tree(local, threshold)
            culled = [lights[k] for k in np.flatnonzero(reached).tolist()]
            limit = UBER_LIGHT_SLOTS if self.uber else MAX_LIGHTS
            if len(culled) > limit:
                warnings.append(too_many_lights_message(item.prim_path, len(culled), limit))
                culled = strongest_lights(culled, lo, hi, limit)
            counts, packed = frame_lights.pack(culled)
            if mtlx is not None:  # the MaterialX program shades; the variant adds the sparkle
                if sum(counts) - counts[-1] > MAX_MTLX_LIGHTS:
                    warnings.append(f"{item.prim_path}: MaterialX shading uses the first "
                                    f"{MAX_MTLX_LIGHTS} of its {sum(counts)} lights")
            target = padded_counts(counts, (0, *in_scene[1:]) if tiled else in_scene)
            if (self.light_cutoff > 0.0 and not self.uber and mtlx is None
                    and sum(target) <= limit):
                # culled draws: counts padded to powers of two share a few programs
                packed, counts = pad_lights(counts, packed, target), target
            # A per-vertex threshold cuts the whole mesh out (where it is 0 nothing is cut).
            cutout = (float(values["opacityThreshold"]) > 0.0 or "opacityThreshold" in fed) \
                and mtlx is None
            rest = bool(sparkle is not None and item.rest_positions is not None
                        and item.rest_rotations is not None
                        and (sparkle.space == "object" or self.uber))
            if rest and primvars.rest_pose_problem(item.prim_path, fed):  # 16 attributes
                warnings.append(primvars.rest_pose_problem(item.prim_path, fed))
                rest = False
            blended = mtlx is None and not cutout and ("opacity" in textures or "opacity" in fed
                                                       or float(values["opacity"]) < 1.0)
            coat = mtlx is None and has_clearcoat(values, set(textures) | set(fed))
            if not coat and "clearcoatRoughness" in textures:
                # without a coat nothing reads its roughness: the texture is not bound or
                # sampled (and needs no UVs)
                textures = {n: t for n, t in textures.items() if n != "clearcoatRoughness"}
            key = VariantKey(
                lights=counts,
                textures=tuple(n for n in TEXTURE_INPUTS if n in textures and n != "normal"),
                normal_map="normal" in textures,
                uvs=bool(textures),
                vertex_colors=material is None and item.colors is not None,
                clearcoat=coat,
                primvars=fed,
                # Object-space sparkle on a skinned mesh: the grid on the rest pose.
                rest_positions=rest, light_tiles=tiled,
                count_iterations=self.count_light_iterations,
                noise=self.noise, cutout=cutout, aovs=aovs_on, sparkle_only=mtlx is not None,
                environment=environment is not None,
                **sparkle_variant_fields(sparkle, method) if sparkle else {},
            )
            if key.sparkle and not key.jitter:
                key = VariantKey(**{**key.__dict__, "noise": "runtime"})
            if not self.zero_weight_skip and key.quality in FOOTPRINT_QUALITIES:
                key = VariantKey(**{**key.__dict__, "zero_weight_skip": False})
            if self.term_probe and key.quality in FOOTPRINT_QUALITIES:
                key = VariantKey(**{**key.__dict__, "term_probe": self.term_probe})
            centre = 0.5 * (lo + hi)
            far = np.maximum(np.abs(lo - cam), np.abs(hi - cam))  # the box's farthest corner
            draws.append(_Draw(item, mesh, key, material, sparkle, packed, values, textures,
                               blended, float(np.linalg.norm(centre - cam)), (lo, hi), layout,
                               far_distance=float(np.linalg.norm(far)),
                               mtlx=mtlx, mtlx_pass=mtlx is not None and (aovs_on or key.sparkle),
                               light_count=reaching, environment=environment,
                               tiled=tiled))
        # Opaque draws nearest far extent first: a ground or backdrop reaching behind what
        # stands on it is shaded last, so the early depth test skips its hidden fragments
        # (the image is the same in any order, but for exact depth ties).
        opaque = sorted((d for d in draws if not d.blended), key=lambda d: d.far_distance)
        blended = sorted((d for d in draws if d.blended), key=lambda d: -d.sort_distance)
        self.stats.warnings = warnings
        return opaque + blended

    def _environment(self, lights: list, warnings: list[str]) -> tuple[list, tuple | None]:
        """The textured dome's GPU maps ((light, GpuEnvironment), or None without one). A
        texture that cannot be read leaves its dome uniform, with a warning."""
        light = textured_dome(lights)
        if light is None:
            return lights, None
        try:
            return lights, (light, self.env_textures.get(light.texture_file))
        except OSError as exc:
            warnings.append(f"{light.prim_path}.inputs:texture:file: unreadable ({exc}); "
                            "uniform dome used")
            plain = dataclasses.replace(light, texture_file=None)
            return [plain if x is light else x for x in lights], None

    def _light_tree(self, local: list, threshold: float) -> LightTree:
        """The light tree of the scene's local lights (with their reaches, and the cutoff
        irradiance they came from), rebuilt only when they change."""
        lights, reaches = [x for x, _ in local], [r for _, r in local]
        if self._tree is None or self._tree.key != tree_key(lights, reaches, threshold):
            self._tree = build_tree(lights, reaches, threshold)
        return self._tree

    @staticmethod
    def _narrowest_lobe(d: _Draw) -> float:
        """The GGX alpha of the narrowest lobe `d` shades with (light_clusters.narrowest_lobe)."""
        varying = set(d.textures) | {name for name, _ in d.primvar_layout}
        sparkle = sparkle_env_alpha(d.sparkle) if d.sparkle is not None and d.key.multigrid \
            else None
        return narrowest_lobe(d.inputs, varying, sparkle, d.key.glints)

    def _tile_lists(self, draws: list[_Draw], frame: dict, scissor) -> dict[int, TileGrid]:
        """The frame's per-pixel light lists for its tiled draws, uploaded (the node block
        and the lists' storage buffer): per draw (by id) its TileGrid. Each tile the draw's
        box covers is a cell (frame_tiles: all draws at once); every cell is cut in one
        call."""
        tiled = [d for d in draws if d.tiled]
        if not tiled:
            return {}
        camera = frame["camera"]
        cells = frame_tiles(camera, frame["proj"], frame["view"], self.sample_size,
                            [d.bounds for d in tiled])
        if scissor is not None:  # render_rows: only the tiles inside the rows
            x, y, w, h = scissor
            cells = [[t for t in tiles if t.rect[0] < x + w and x < t.rect[0] + t.rect[2]
                      and t.rect[1] < y + h and y < t.rect[1] + t.rect[3]] for tiles in cells]
        merges = [self.light_merge * lobe_merge_scale(self._narrowest_lobe(d)) for d in tiled]
        tree = self._tree
        data, grids = frame_tile_lists(tree, cells, camera_frame(camera),
                                       np.asarray(camera.position, np.float64), merges)
        nodes = tree.node_rows(camera.position)
        self._light_buffer("nodes", LIGHT_NODE_ROWS * 16).write(nodes.tobytes())
        lists = self._light_buffer("lists", data.nbytes)
        lists.write(data.tobytes())
        return {id(d): g for d, g in zip(tiled, grids)}

    def _deferred(self, draws: list[_Draw], grids: dict[int, TileGrid]) -> list[_Draw]:
        """The frame's deferred draws, in draw order: opaque tiled base shading (a sparkle or
        glint draw sums its lights with its own terms: it stays forward), at most
        DEFERRED_SLOTS."""
        if not self.deferred_lights:
            return []
        chosen = [d for d in draws if id(d) in grids and d.mtlx is None and not d.blended
                  and not d.key.sparkle and not d.key.glints]
        return chosen[:DEFERRED_SLOTS]

    def _gbuffer(self, fbo: moderngl.Framebuffer) -> tuple:
        """(G-buffer framebuffer: `fbo`'s targets, then the four G-buffer targets, and its
        depth; the light pass's framebuffer: the beauty target alone; the four targets)."""
        found = self._gbuffers.get(id(fbo))
        if found is None:
            size = self.sample_size
            gtargets = [self.ctx.texture(size, 4, dtype="f4") for _ in range(4)]
            for tex in gtargets:
                tex.filter = (moderngl.NEAREST, moderngl.NEAREST)
            gfbo = self.ctx.framebuffer(color_attachments=[*fbo.color_attachments, *gtargets],
                                        depth_attachment=fbo.depth_attachment)
            light_fbo = self.ctx.framebuffer(color_attachments=[fbo.color_attachments[0]])
            found = (gfbo, light_fbo, gtargets)
            self._gbuffers[id(fbo)] = found
        return found

    def _deferred_program(self, merged: bool, clearcoat: bool) -> moderngl.Program:
        """The deferred pass's program, with the merged loop and the clearcoat lobe only when
        some deferred draw needs them (compile time counted with the surface programs')."""
        key = (merged, clearcoat, self.count_light_iterations)
        found = self._deferred_programs.get(key)
        if found is None:
            start = time.perf_counter()
            found = compile_program(self.ctx, "fullscreen.vert.glsl",
                                    "deferred_lights.frag.glsl", {
                                        "LIGHT_MERGED": int(merged), "LIGHT_SLOTS": 1,
                                        "WITH_CLEARCOAT": int(clearcoat),
                                        "LIGHT_NODE_ROWS": LIGHT_NODE_ROWS,
                                        "NODE_ROWS": NODE_ROWS,
                                        "DEFERRED_SLOTS": DEFERRED_SLOTS,
                                        "COUNT_LIGHT_ITERATIONS":
                                            int(self.count_light_iterations)})
            self.programs.compile_ms += (time.perf_counter() - start) * 1000.0
            self._deferred_programs[key] = found
        return found.program

    def _deferred_pass(self, deferred: list[_Draw], grids: dict[int, TileGrid], frame: dict,
                       fbo: moderngl.Framebuffer, scissor) -> None:
        """One screen pass adding the deferred draws' tile lights to the beauty target
        (shaders/deferred_lights.frag.glsl), inside `scissor`."""
        ctx = self.ctx
        _, light_fbo, gtargets = self._gbuffer(fbo)
        tiled = [grids[id(d)] for d in deferred]
        size = tile_size(self.sample_size[0])
        rect = _covered_rect([g for g in tiled if g.tiles], size, self.sample_size, scissor)
        if rect is None:  # no deferred draw is seen: no pixel to light, no program needed
            return
        program = self._deferred_program(any(g.merged for g in tiled),
                                         any(d.key.clearcoat for d in deferred))
        _write(program, "u_drawGrids", [[g.base, g.column, g.row, g.columns] for g in tiled],
               "i4")
        _write(program, "u_drawRows", [g.rows for g in tiled], "i4")
        _write(program, "u_tileSize", [size, 0], "i4")
        _write_view_direction(program, frame["camera"])
        for k, (name, tex) in enumerate(zip(("u_gPosition", "u_gNormal", "u_gDiffuse", "u_gF0"),
                                            gtargets)):
            tex.use(GBUFFER_UNIT + k)
            _write(program, name, GBUFFER_UNIT + k, "i4")
        self._light_buffers["nodes"].bind_to_uniform_block(0)
        self._light_buffers["lists"].bind_to_storage_buffer(0)
        light_fbo.use()
        light_fbo.viewport = (0, 0, *self.sample_size)
        light_fbo.scissor = rect
        ctx.disable(moderngl.DEPTH_TEST)
        ctx.enable(moderngl.BLEND)
        ctx.blend_func = moderngl.ONE, moderngl.ONE
        ctx.disable(moderngl.CULL_FACE)
        vao = self._screen_vaos.get(program.glo)
        if vao is None:
            vao = self._screen_vaos[program.glo] = ctx.vertex_array(program, [])
        vao.render(moderngl.TRIANGLES, vertices=3)
        ctx.blend_func = moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA
        ctx.enable(moderngl.DEPTH_TEST)
        fbo.use()

    def _light_buffer(self, name: str, size: int) -> moderngl.Buffer:
        """One of the frame's light buffers, of at least `size` bytes (grown in steps)."""
        buffer = self._light_buffers.get(name)
        if buffer is None or buffer.size < size:
            grown = max(size, 2 * buffer.size if buffer is not None else 0, 16)
            if buffer is not None:
                buffer.release()
            buffer = self.ctx.buffer(reserve=grown)
            self._light_buffers[name] = buffer
        return buffer

    def _mtlx_program(self, material: MaterialData | None, warnings: list[str]
                      ) -> MtlxProgram | None:
        """The MaterialX program of a material (None: not MaterialX, or it failed: the
        UsdPreviewSurface mapping is drawn, with a warning)."""
        if not self.materialx or material is None or material.mtlx is None:
            return None
        from ..mtlx.from_usd import MtlxNetworkError
        from .preprocess import ShaderCompileError
        try:
            return self.mtlx_programs.get(material.mtlx)
        except (MtlxNetworkError, ShaderCompileError) as exc:
            warnings.append(f"{material.path}: {exc}; drawn through its UsdPreviewSurface "
                            "mapping")
            return None

    def _draw_mtlx(self, d: _Draw, frame: dict, fbo: moderngl.Framebuffer) -> None:
        """The MaterialX surface of a draw, into the beauty target only (its program writes
        one colour output); depth is written for the sparkle pass that may follow."""
        target = self._beauty_only.get(id(fbo))
        if target is None:
            target = self.ctx.framebuffer(color_attachments=[fbo.color_attachments[0]],
                                          depth_attachment=fbo.depth_attachment)
            self._beauty_only[id(fbo)] = target
        target.use()
        target.viewport = (0, 0, *self.sample_size)
        ctx = self.ctx
        program = d.mtlx.program
        _write(program, "u_projection", frame["proj"].T)
        _write(program, "u_viewRotation", frame["view"].T)
        _write(program, "u_centre", d.mesh.centre)
        # MaterialX's object-space view direction multiplies P - C by this matrix: the
        # world-to-object linear map (of the first instance; instances share the network).
        _write(program, "u_worldInverseTransposeMatrix", object_from_world(d.item).T)
        entries, dome, scale = light_data(d.key.lights, d.lights)
        set_lights(program, entries)
        textured = None
        if scale is not None and d.environment is not None:
            light, env = d.environment
            radiance, irradiance = self.mtlx_environment.get(env, scale, dome)
            matrix = np.eye(4)
            matrix[:3, :3] = MATERIALX_FROM_DOME @ dome_from_world(light)
            textured = (radiance, irradiance, env.levels, matrix)
        self.environment.bind(program, dome, textured)
        bind_images(d.mtlx, d.material.mtlx, self.textures, self.environment,
                    self.stats.warnings, d.material.path)
        ctx.disable(moderngl.BLEND)
        target.depth_mask = True
        d.mesh.set_culling(d.item.double_sided)
        vao = d.mesh.vertex_array(program, tangents=True, uvs=True, colors=False)
        vao.render(moderngl.TRIANGLES, instances=d.mesh.instance_count)
        fbo.use()

    # ---------------------------------------------------------------- drawing
    def _draw_frame(self, scene: Scene, aovs: tuple[str, ...], fbo: moderngl.Framebuffer,
                    scissor: tuple[int, int, int, int] | None = None) -> None:
        """Draw every item; `scissor` (x, y, w, h in samples) limits clearing and shading."""
        aovs_on = aovs != ("beauty",)
        compiled_before = self.programs.compile_ms
        owner = self._owner or self  # a sharing renderer's noise texture is its owner's
        clock = PhaseClock(self.ctx, lambda: owner.setup_ms) if self.time_phases else None
        draws = self._prepare(scene, aovs_on)
        if clock:
            clock.mark("prepare")
        ctx = self.ctx
        lo, hi = np.asarray(scene.bounds_min, float), np.asarray(scene.bounds_max, float)
        if draws:  # the scene's bounds may be unset: the drawn items' bounds count too
            lo = np.minimum(lo, np.min([d.bounds[0] for d in draws], axis=0))
            hi = np.maximum(hi, np.max([d.bounds[1] for d in draws], axis=0))
        near, far = clip_range(scene.camera, lo, hi)
        frame = {
            "proj": projection(scene.camera, *self.sample_size, near, far),
            "view": view_rotation(scene.camera),
            "camera": scene.camera,
        }
        grids = self._tile_lists(draws, frame, scissor)
        if clock:
            clock.mark("tile_lists")
        deferred = self._deferred(draws, grids)
        target = self._gbuffer(fbo)[0] if deferred else fbo  # cleared with its G-buffer
        for f in {target, fbo}:
            f.use()
            f.viewport = (0, 0, *self.sample_size)
            f.depth_mask = True
            f.scissor = scissor  # None: the whole target
        target.clear(0.0, 0.0, 0.0, 0.0, depth=1.0, viewport=scissor)
        fbo.use()
        if deferred:  # the others' opaque draws first, then the deferred ones, so that no
            # later draw can hide a deferred pixel without clearing its G-buffer slot
            chosen = {id(d) for d in deferred}
            draws = ([d for d in draws if not d.blended and id(d) not in chosen] + deferred
                     + [d for d in draws if d.blended])
        slots = {id(d): k for k, d in enumerate(deferred)}
        if self.count_light_iterations:
            counter = self._light_buffer("iterations", 4)
            counter.write(np.zeros(1, np.uint32).tobytes())
            counter.bind_to_storage_buffer(1)
        stats = RenderStats()
        tiled_keys: dict[tuple, VariantKey] = {}
        sparkle_materials = set()
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.blend_func = moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA
        for d in draws:
            if deferred and d.blended and slots:  # the opaque draws are done
                self._timed_deferred_pass(clock, deferred, grids, frame, fbo, scissor)
                stats.deferred_draws, slots = len(deferred), {}
            if d.mtlx is not None:
                self._draw_mtlx(d, frame, fbo)
                stats.shading[d.material.path] = shading_label(d.material, d.mtlx)
                if not d.mtlx_pass:
                    stats.draw_calls += 1
                    stats.triangles += d.item.triangle_count
                    continue
            grid = grids.get(id(d))
            key = d.key
            slot = slots.get(id(d))
            if grid is not None:  # the frame's draws share a few tiled keys: made once each
                which = (key, grid.merged, slot is not None)
                key = tiled_keys.get(which) or tiled_keys.setdefault(which, _tiled_key(*which))
                stats.tile_draws += grid.tiles
                stats.tile_mean_lights += grid.tiles * grid.mean_length
                stats.merged_lights |= grid.merged
            compiled = self.programs.get(key.as_uber() if self.uber else key)
            if slot is not None:
                self._draw_pass(d, key, compiled.program, None, scissor, frame, scene,
                                self._gbuffer(fbo)[0], slot)
            else:
                self._draw_pass(d, key, compiled.program, grid, scissor, frame, scene, fbo)
            if key not in stats.variant_keys:
                stats.variant_keys.append(key)
            stats.draw_calls += 1
            stats.triangles += d.item.triangle_count
            n_lights = d.light_count
            stats.lights_per_draw.append(n_lights)
            stats.lights_after_culling += n_lights
            if d.key.sparkle and d.material is not None:
                sparkle_materials.add(d.material.path)
            if d.material is not None:
                stats.shading[d.material.path] = shading_label(d.material, d.mtlx)
        if slots:  # no blended draw came after the deferred ones
            self._timed_deferred_pass(clock, deferred, grids, frame, fbo, scissor)
            stats.deferred_draws = len(deferred)
        if clock:
            clock.mark("draws")
            stats.phase_ms = clock.ms
        fbo.use()
        ctx.disable(moderngl.BLEND)
        ctx.disable(moderngl.CULL_FACE)
        ctx.front_face = "ccw"
        fbo.depth_mask = True
        fbo.scissor = None
        if stats.tile_draws:
            stats.tile_mean_lights /= stats.tile_draws
        if self.count_light_iterations:
            ctx.memory_barrier()  # the shaders' atomic adds, before the read
            stats.light_iterations = int(np.frombuffer(
                self._light_buffers["iterations"].read(4), np.uint32)[0])
        stats.sparkle_materials = len(sparkle_materials)
        stats.variants_compiled = len(self.programs)
        stats.compile_ms = self.programs.compile_ms - compiled_before
        stats.warnings = self.stats.warnings
        self.stats = stats

    def _timed_deferred_pass(self, clock: PhaseClock | None, *args) -> None:
        """_deferred_pass, its time apart from the draws' when phases are timed."""
        if clock:
            clock.mark("draws")
        self._deferred_pass(*args)
        if clock:
            clock.mark("deferred")

    def _draw_pass(self, d: _Draw, key: VariantKey, program: moderngl.Program,
                   grid: TileGrid | None, rect, frame: dict, scene: Scene,
                   fbo: moderngl.Framebuffer, slot: int | None = None) -> None:
        """The draw call of `d` with `key`'s program (and its place in the frame's tile
        lists, when tiled; its G-buffer slot, when deferred) inside the scissor `rect`
        (None: the whole target)."""
        ctx = self.ctx
        fbo.use()
        _written[program.glo] = set()
        self._set_frame_uniforms(program, frame)
        self._set_draw_uniforms(program, d, scene)
        if slot is not None:
            _write(program, "u_deferredSlot", slot, "i4")
        if grid is not None:
            _write(program, "u_tileGrid", [grid.base, grid.column, grid.row, grid.columns],
                   "i4")
            _write(program, "u_tileSize", [tile_size(self.sample_size[0]), grid.rows], "i4")
            self._light_buffers["nodes"].bind_to_uniform_block(0)
            self._light_buffers["lists"].bind_to_storage_buffer(0)
        if self.check_uniforms:
            missing = unwritten_uniforms(program)
            if missing:
                raise UnwrittenUniformError(
                    f"{d.item.prim_path} ({key.label()}): the program declares "
                    f"uniform(s) {', '.join(missing)} that the renderer never writes")
        fbo.scissor = rect
        if d.blended:
            ctx.enable(moderngl.BLEND)
            fbo.depth_mask = False
        else:
            ctx.disable(moderngl.BLEND)
            fbo.depth_mask = True
        if d.mtlx is not None:  # sparkle and AOVs added over the MaterialX surface
            ctx.enable(moderngl.BLEND)
            ctx.blend_func = moderngl.ONE, moderngl.ONE
            ctx.depth_func = "<="
            fbo.depth_mask = False
        d.mesh.set_culling(d.item.double_sided)
        vao = d.mesh.vertex_array(program, tangents=key.tangents, uvs=key.uvs or self.uber,
                                  colors=key.vertex_colors or self.uber,
                                  primvar_layout=d.primvar_layout,
                                  rest=key.rest_positions)
        vao.render(moderngl.TRIANGLES, instances=d.mesh.instance_count)
        if d.mtlx is not None:
            ctx.blend_func = moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA
            ctx.depth_func = "<"

    def _set_frame_uniforms(self, program: moderngl.Program, frame: dict) -> None:
        """The camera's uniforms, the same for every draw of `frame`: computed once a frame
        (frame["uniforms"]) and written once per program (frame["given"]), since a program
        keeps its values between draws; a later draw of that program records them in
        `_written` again, truthfully (they hold this frame's values)."""
        values = frame.get("uniforms")
        if values is None:
            camera = frame["camera"]
            values = frame["uniforms"] = [
                ("u_projection", frame["proj"].T, "f4"),
                ("u_viewRotation", frame["view"].T, "f4"),
                *_view_direction_uniforms(camera),
                ("u_cameraWorld", camera.position, "f8"),
                *((name, value, dtype) for name, (value, dtype)
                  in footprint_uniforms(camera, self.width, self.height).items())]
        given = frame.setdefault("given", set())
        if program.glo in given:
            _written.setdefault(program.glo, set()).update(name for name, _, _ in values)
            return
        for name, value, dtype in values:
            _write(program, name, value, dtype)
        given.add(program.glo)

    def _set_draw_uniforms(self, program: moderngl.Program, d: _Draw, scene: Scene,
                           lights: np.ndarray | None = None) -> None:
        """`lights`: the light rows of this pass (None: the draw's)."""
        key = d.key
        lights = d.lights if lights is None else lights
        if self.uber:
            for name, value in key.uber_uniforms().items():
                _write(program, name, value, "i4")
            _write(program, "u_useTex", [int(n in d.textures) for n in TEXTURE_INPUTS], "i4")
        _write(program, "u_centre", d.mesh.centre)
        _write(program, "u_lights", lights if len(lights) else np.zeros((3, 4)))
        v = d.inputs
        for name in ("diffuseColor", "emissiveColor", "specularColor"):
            _write(program, f"u_{name}", v[name])
        for name in ("roughness", "metallic", "clearcoat", "clearcoatRoughness", "opacity",
                     "opacityThreshold", "ior", "occlusion"):
            _write(program, f"u_{name}", float(v[name]))
        _write(program, "u_useSpecularWorkflow", int(bool(v["useSpecularWorkflow"])), "i4")
        self._bind_textures(program, d)
        if key.environment or self.uber:
            self._bind_environment(program, d)
        self._set_sparkle_uniforms(program, d.sparkle, key)

    def _bind_environment(self, program: moderngl.Program, d: _Draw) -> None:
        """The textured dome's maps (shaders/environment.glsl); the uber program without one
        switches the lookups off."""
        if self.uber:
            _write(program, "u_envMapOn", int(d.environment is not None), "i4")
        _written.setdefault(program.glo, set()).update(("u_envRadiance", "u_envIrradiance"))
        if d.environment is None:  # uber without a dome: its lookups are switched off
            _write(program, "u_envFromWorld", np.eye(3))
            _write(program, "u_envLevels", 1.0)
            _write(program, "u_spEnvAlpha", 0.0)
            return
        light, env = d.environment
        for name, unit, tex in (("u_envRadiance", ENV_RADIANCE_UNIT, env.radiance),
                                ("u_envIrradiance", ENV_IRRADIANCE_UNIT, env.irradiance)):
            if program.get(name, None) is not None:
                tex.use(unit)
                program[name].value = unit
        _write(program, "u_envFromWorld", dome_from_world(light).T)
        _write(program, "u_envLevels", float(env.levels))
        _write(program, "u_spEnvAlpha", sparkle_env_alpha(d.sparkle))

    def _bind_textures(self, program: moderngl.Program, d: _Draw) -> None:
        """The draw's textures and their transform rows (a draw without textures: the rows
        made once, _UNTEXTURED), the noise and dictionary textures."""
        _written.setdefault(program.glo, set()).update(_TEXTURE_SAMPLERS)
        row0, row1, scale, bias, modes = (tuple(a.copy() for a in _UNTEXTURED) if d.textures
                                          else _UNTEXTURED)
        for slot, name in enumerate(TEXTURE_INPUTS if d.textures else ()):
            entry = d.textures.get(name)
            if entry is None:
                continue  # uber: the unused sampler stays on unit 0 and is never read
            uniform = program.get(_TEXTURE_SAMPLERS[slot], None)
            gpu, ref, wrap_s, wrap_t = entry
            row0[slot], row1[slot] = transform_rows(ref)
            scale[slot], bias[slot] = ref.scale, ref.bias
            modes[slot] = (WRAP_CODES[wrap_s], WRAP_CODES[wrap_t], CHANNEL_CODES[ref.output], 0)
            if uniform is not None:
                self.textures.sampler(gpu, wrap_s, wrap_t).use(slot)
                uniform.value = slot
        _write(program, "u_texRow0", row0)
        _write(program, "u_texRow1", row1)
        _write(program, "u_texScale", scale)
        _write(program, "u_texBias", bias)
        _write(program, "u_texModes", modes, "i4")
        _written.setdefault(program.glo, set()).update(("u_noiseTexture", "u_chDictionary"))
        if program.get("u_noiseTexture", None) is not None:
            self._noise().use(NOISE_UNIT)
            program["u_noiseTexture"].value = NOISE_UNIT
        if program.get("u_chDictionary", None) is not None:
            self._dictionary().use(DICTIONARY_UNIT)
            program["u_chDictionary"].value = DICTIONARY_UNIT

    def _set_sparkle_uniforms(self, program: moderngl.Program, params: SparkleParams | None,
                              key: VariantKey) -> None:
        if params is None:
            if not self.uber:
                return
            # uber: u_sparkleOn = 0 switches the sparkle off; its uniforms get the defaults
            # (the bound 0 below), so that every declared uniform is written
            params, switched_off = SparkleParams(), True
        else:
            switched_off = False
        ps = float(params.scale)
        ax, ay = params.alphas
        rs = seed_vectors(params.seed, 16)
        pow13 = 1.3 ** np.arange(SPARKLE_LEVELS, dtype=np.float64)
        colour = np.asarray(params.color, float) * float(params.intensity)
        bound = 0.0 if switched_off else sparkle_bound(params, (key.grid_count, key.seed_count))
        _write(program, "u_spScale", ps)
        _write(program, "u_spViewInfluence", float(params.view_influence))
        _write(program, "u_spJitter", float(params.jitter))
        _write(program, "u_spNoiseRatio", float(params.noise_density) / ps)
        _write(program, "u_spTau", params.tau)
        _write(program, "u_spPeak", float(params.peak))
        _write(program, "u_spFalloff", float(params.falloff))
        _write(program, "u_spColorVariation", float(params.color_variation))
        _write(program, "u_spFadeDistance", max(float(params.fade_distance), 1e-30))
        _write(program, "u_spRs", rs)
        _write(program, "u_spSeed", int(params.seed), "u4")
        _write(program, "u_spPow13", pow13)
        ks = float(params.specular)
        _write(program, "u_spLogKs", math.log(ks) if ks > 0 else -1.0e4)
        _write(program, "u_spInvAx", 1.0 / ax)
        _write(program, "u_spInvAy", 1.0 / ay)
        _write(program, "u_spLog4PiAxAy", math.log(4 * math.pi) + math.log(ax) + math.log(ay))
        _write(program, "u_spColor", colour)
        _write(program, "u_spBound", bound)
        _write(program, "u_spSkipBelow", self.sparkle_skip_below)
        _write(program, "u_spScaleD", ps, "f8")
        _write(program, "u_spNoiseRatioD", float(params.noise_density) / ps, "f8")
        _write(program, "u_spRsD", rs, "f8")
        _write(program, "u_spPow13D", pow13, "f8")
        if key.glints:
            for name, (value, dtype) in glint_uniforms(params).items():
                _write(program, name, value, dtype)
        extra = methods.get(key.method).uniforms
        if extra is not None:
            for name, (value, dtype) in methods.resolve(extra)(params).items():
                _write(program, name, value, dtype)
        if key.quality in FOOTPRINT_QUALITIES:
            from ..core.footprint import fourier_table  # CPU table, like 1.3^z above
            _write(program, "u_spLayerFourier", fourier_table(params))
        elif self.uber:  # its quality switches leave the table unread
            _write(program, "u_spLayerFourier", 0.0)

    # ---------------------------------------------------------------- read-back
    def _read(self, targets: list[moderngl.Texture], aovs: tuple[str, ...]) -> dict[str, np.ndarray]:
        s = self.ssaa
        out = {}
        for aov in aovs:
            raw = self._raw(targets, aov)
            blocks = raw.reshape(self.height, s, self.width, s, 4).astype(np.float64)
            out[aov] = finish_aov(aov, blocks.mean(axis=(1, 3)))
        return out

    def _raw(self, targets: list[moderngl.Texture], aov: str) -> np.ndarray:
        """The AOV's target at sample resolution, (h, w, 4) float32, top row first."""
        w, h = self.sample_size
        data = targets[AOVS.index(aov)].read()
        return np.frombuffer(data, dtype=np.float32).reshape(h, w, 4)[::-1]
