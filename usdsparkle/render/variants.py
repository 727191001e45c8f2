"""Shader variants: a key derived from what a draw uses, its #defines, and a program cache.

Like Filament's material variants, a scene compiles only the programs it needs and each
program is cached per `VariantKey` (a frozen dataclass, so it is a dict key). Two kinds of
define come out of a key:

- *block switches* `WITH_*`, `NOISE_TEXTURE`, `UBER` (integer literals): the preprocessor
  (`preprocess.py`) drops the code they turn off, so e.g. the `none` variant's source contains
  no sparkle code and the jitter-off variant no noise code;
- *value macros* (`GRID_COUNT`, `N_SPHERE`, `ANISOTROPIC`, `USE_TEX_ROUGHNESS`, ...): literals in
  a specialised variant (the compiler folds them), uniforms in the uber variant (runtime
  branches), so the bench can show what specialisation buys.
"""
from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from pathlib import Path

import moderngl

from ..core import methods
from ..core.params import FOOTPRINT_QUALITIES, SMOOTH_QUALITIES
from ..resources import shaders_dir
from ..scene.images import TEXTURE_INPUTS
from ..scene.light_reach import LIGHT_NODE_ROWS, NODE_ROWS  # the tiled draws' node block
from ..scene.primvar_inputs import PRIMVAR_INPUTS, offsets, slot_count
from .preprocess import ShaderCompileError, ShaderSource, preprocess, translate_log

# Light groups of the shader, in array order; "point" shares the sphere formula.
LIGHT_GROUPS = ("sphere", "distant", "rect", "disk", "dome")
# The switches the uber program reads from uniforms (define -> uniform; shaders/uber.glsl):
# a specialised program has their values as literals (VariantKey.switch_values).
UBER_SWITCHES = {
    "SPARKLE": "u_sparkleOn", "GRID_COUNT": "u_gridCount", "SEED_COUNT": "u_seedCount",
    **{f"N_{g.upper()}": f"u_n{g.capitalize()}" for g in LIGHT_GROUPS},
    "ANISOTROPIC": "u_anisotropic", "JITTER": "u_jitterOn",
    "COLOR_VARIATION": "u_colorVariationOn", "FADE": "u_fadeOn", "SPACE_WORLD": "u_spaceWorld",
    "NORMAL_MAP": "u_normalMapOn", "QUALITY_FOOTPRINT": "u_qualityFootprint",
    "QUALITY_SMOOTHLOD": "u_qualitySmoothLod", "QUALITY_HARMONICS": "u_qualityHarmonics",
    "CUTOUT": "u_cutoutOn",
    "VERTEX_COLORS": "u_vertexColorsOn", "STRETCH": "u_stretchOn", "WANG_VIEW": "u_wangViewOn",
    "UNLIT": "u_unlitOn", "ENV_MAP": "u_envMapOn",
}
UBER_LIGHT_SLOTS = 256 # per-kind counts are uniforms in the uber shader, up to this many lights
# shaders/glints.glsl's light-kind switches: each is on when the method's record takes every
# kind of its group (the glint term sees a group as one kind: GLINT_LIGHT_POINT, _AREA).
GLINT_LIGHT_SWITCHES = {"GLINT_POINT_LIGHTS": methods.POINT_LIGHT_KINDS,
                        "GLINT_AREA_LIGHTS": methods.AREA_LIGHT_KINDS}


def glint_light_switches(method: methods.Method) -> dict[str, int]:
    """The light-kind switches of a method's glint term, from its record's `light_kinds`."""
    switches = {}
    for switch, kinds in GLINT_LIGHT_SWITCHES.items():
        taken = [kind in method.light_kinds for kind in kinds]
        if any(taken) and not all(taken):
            raise ValueError(f"method {method.name!r}: light_kinds must take all of "
                             f"{', '.join(kinds)} or none (the shader draws them as one kind)")
        switches[switch] = int(all(taken))
    return switches


def has_clearcoat(values: dict, varying: set) -> bool:
    """Whether a surface may shade a clearcoat lobe: its coat is above 0, or fed per texel or
    vertex (`varying`: its texture- and primvar-fed inputs). Without one the lobe adds exactly
    nothing (brdf.glsl shades it where the coat is above 0), so its program leaves it out."""
    return "clearcoat" in varying or float(values["clearcoat"]) > 0.0


@dataclass(frozen=True)
class VariantKey:
    """Everything that selects a program. Fields irrelevant to a draw hold neutral values
    (e.g. a `none` draw has grid_count 0), so keys differ only by what the scene uses."""

    method: str = methods.NONE.name               # a registered method (core/methods.py)
    lights: tuple[int, int, int, int, int] = (0, 0, 0, 0, 0)  # per LIGHT_GROUPS
    textures: tuple[str, ...] = ()                # texture-fed inputs (normal: see normal_map)
    normal_map: bool = False
    anisotropic: bool = False                     # sparkle roughnessX != roughnessY
    jitter: bool = False                          # p_n != 0 and p_d != 0
    grid_count: int = 0
    seed_count: int = 0
    color_variation: bool = False
    fade: bool = False
    space: str = "object"                         # object | world
    quality: str = "paper"                        # multigrid quality mode (docs/quality.md)
    harmonics: int = 0                            # footprint modes: layer-mean harmonics summed
    stretch: bool = True                          # eq 8's grazing stretch (grazingStretch)
    wang_view: bool = False                       # wang2016's view term p_v normalize(v), no r_s
    unlit: bool = False                           # wang2016 unlit: sparkle whatever the lights
    zero_weight_skip: bool = True                 # footprint modes: X skipped where alpha' = 0
    light_tiles: bool = False                     # per-pixel tile light lists (light_clusters.py)
    merged_lights: bool = False                   # ... listing merged far lights
    deferred_lights: bool = False                 # ... shaded by the deferred pass (G-buffer)
    count_iterations: bool = False                # measurement: light-loop trips counted
    term_probe: int = 0                           # measurement: footprint terms' bounds (1, 2)
    uvs: bool = False                             # UVs uploaded (some texture needs them)
    vertex_colors: bool = False                   # displayColor drives the diffuse colour
    clearcoat: bool = False                       # the clearcoat lobe (has_clearcoat)
    primvars: tuple[str, ...] = ()                # inputs fed per vertex by primvar readers
    rest_positions: bool = False                  # skinned: the sparkle grid reads rest pose
    noise: str = "runtime"                        # runtime | texture (only with jitter)
    cutout: bool = False                          # opacityThreshold > 0: discard
    aovs: bool = False                            # sparkle/normal/depth targets written
    sparkle_only: bool = False                    # additive sparkle + AOV pass over MaterialX
    environment: bool = False                     # a textured dome (shaders/environment.glsl)
    uber: bool = False

    @property
    def sparkle(self) -> bool:
        return methods.get(self.method).sparkles

    @property
    def multigrid(self) -> bool:
        """Whether the multi-grid flake code (sparkle.glsl) runs (the registry's `multigrid`)."""
        return methods.get(self.method).multigrid

    @property
    def glints(self) -> bool:
        """Whether a glint (peer) method's code runs (docs/methods.md)."""
        return methods.get(self.method).glint

    @property
    def tangents(self) -> bool:
        """Whether the tangent buffer is uploaded and read (glint methods always read T: the
        slope lattice lies in the tangent frame)."""
        return (self.uber or self.normal_map or (self.sparkle and self.anisotropic)
                or self.glints)

    def defines(self) -> dict[str, object]:
        """The #define block of this variant (block switches first, then value macros)."""
        sparkle = self.multigrid or self.uber
        noise = (self.jitter and self.sparkle) or self.uber
        d: dict[str, object] = {
            "UBER": int(self.uber),
            "WITH_SPARKLE": int(sparkle),
            "WITH_NOISE": int(noise),
            "NOISE_TEXTURE": int(noise and self.noise == "texture"),
            "WITH_COLOR_VARIATION": int(self.uber or (self.sparkle and self.color_variation)),
            "WITH_WORLD_SPACE": int(self.uber or (self.sparkle and self.space == "world")),
            "WITH_QUALITY": int(self.uber or (self.sparkle and self.quality != "paper")),
            "WITH_UV": int(self.uber or self.uvs),
            "WITH_COLORS": int(self.uber or self.vertex_colors),
            "WITH_CLEARCOAT": int(self.uber or self.clearcoat),
            "WITH_PRIMVARS": int(bool(self.primvars)),
            "WITH_REST_POSITIONS": int(self.rest_positions),
            "PV_SLOTS": slot_count(self.primvars),
            "WITH_TANGENTS": int(self.tangents),
            "WITH_AOVS": int(self.aovs),
            "WITH_ENV_MAP": int(self.uber or self.environment),
            "LIGHT_TILED": int(self.light_tiles and not self.uber),
            "LIGHT_MERGED": int(self.light_tiles and self.merged_lights and not self.uber),
            "LIGHT_DEFERRED": int(self.deferred_lights and not self.uber),
            "LIGHT_NODE_ROWS": LIGHT_NODE_ROWS,
            "NODE_ROWS": NODE_ROWS,
            "COUNT_LIGHT_ITERATIONS": int(self.count_iterations),
            "QUALITY_TERM_PROBE": int(self.term_probe),
            "SPARKLE_ONLY": int(self.sparkle_only and not self.uber),
            "WITH_GLINTS": int(self.glints),
            **{switch: int(switch in methods.get(self.method).shader_defines)
               for switch in methods.shader_switches()},
        }
        spec = methods.get(self.method)
        d.update(glint_light_switches(spec))
        if methods.METHOD_SLOT in spec.shader_defines:  # a registered method's own file
            d["METHOD_FILE"] = f'"{spec.shader}"'  # a string: #include only, not emitted
        for name in TEXTURE_INPUTS:
            used = name in self.textures or (name == "normal" and self.normal_map)
            d[f"WITH_TEX_{name.upper()}"] = int(self.uber or used)
        at = offsets(self.primvars)
        for name in PRIMVAR_INPUTS:  # block switches too: the uber program keeps its layout
            d[f"PV_{name.upper()}"] = at.get(name, -1)
        if self.uber:
            d["LIGHT_SLOTS"] = UBER_LIGHT_SLOTS
            d["QUALITY_SKIP_ZERO_WEIGHT"] = 1
            d.update(UBER_SWITCHES)
            for i, name in enumerate(TEXTURE_INPUTS):
                d[f"USE_TEX_{name.upper()}"] = f"u_useTex[{i}]"
            return d
        d["LIGHT_SLOTS"] = max(1, sum(self.lights))
        d.update(self.switch_values())
        for name in TEXTURE_INPUTS:
            d[f"USE_TEX_{name.upper()}"] = int(name in self.textures
                                               or (name == "normal" and self.normal_map))
        return d

    def switch_values(self) -> dict[str, int]:
        """The value of each UBER_SWITCHES switch for a draw described by this key: a #define
        of its specialised program, a uniform of the uber one (and QUALITY_SKIP_ZERO_WEIGHT,
        which the uber program defines as 1)."""
        return {
            "SPARKLE": int(self.multigrid), "GRID_COUNT": self.grid_count,
            "SEED_COUNT": self.seed_count,
            **{f"N_{g.upper()}": n for g, n in zip(LIGHT_GROUPS, self.lights)},
            "ANISOTROPIC": int(self.anisotropic), "JITTER": int(self.jitter),
            "COLOR_VARIATION": int(self.color_variation), "FADE": int(self.fade),
            "SPACE_WORLD": int(self.space == "world"), "NORMAL_MAP": int(self.normal_map),
            "CUTOUT": int(self.cutout), "VERTEX_COLORS": int(self.vertex_colors),
            "STRETCH": int(self.stretch), "WANG_VIEW": int(self.wang_view),
            "UNLIT": int(self.unlit), "ENV_MAP": int(self.environment),
            "QUALITY_FOOTPRINT": int(self.quality in FOOTPRINT_QUALITIES),
            "QUALITY_SMOOTHLOD": int(self.quality in SMOOTH_QUALITIES),
            "QUALITY_SKIP_ZERO_WEIGHT": int(self.zero_weight_skip),
            "QUALITY_HARMONICS": self.harmonics,
        }

    def uber_uniforms(self) -> dict[str, int]:
        """Values of the uber shader's switch uniforms for a draw described by this key
        (u_envMapOn, which says whether a textured dome is bound, the renderer writes)."""
        return {UBER_SWITCHES[k]: v for k, v in self.switch_values().items()
                if k in UBER_SWITCHES and k != "ENV_MAP"}

    def as_uber(self) -> "VariantKey":
        """The key of the one uber program that can draw what this key describes."""
        # Glint methods keep their own block switches: one uber program per glint method.
        # Primvar-fed inputs read vertex attributes: the uber program keeps their layout.
        method = self.method if self.glints else methods.NONE.name
        return VariantKey(method=method, noise=self.noise, aovs=self.aovs, uber=True,
                          primvars=self.primvars, rest_positions=self.rest_positions)

    def label(self) -> str:
        """A short human-readable name (bench output, stats)."""
        if self.uber:
            return f"uber(noise={self.noise}, aovs={int(self.aovs)})"
        fields = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        default = VariantKey()
        return ", ".join(f"{k}={v}" for k, v in fields.items() if v != getattr(default, k)) \
            or "none"


@dataclass
class CompiledProgram:
    """A linked program with the preprocessed sources it came from."""

    program: moderngl.Program
    vertex: ShaderSource
    fragment: ShaderSource
    geometry: ShaderSource | None = None


def compile_program(ctx: moderngl.Context, vertex: str, fragment: str, defines: dict,
                    geometry: str | None = None, search_dir: Path | None = None) -> CompiledProgram:
    """Preprocess and link a program; a compile error raises ShaderCompileError naming the
    original file:line of each message."""
    folder = Path(search_dir) if search_dir is not None else shaders_dir()
    vs = preprocess(vertex, defines, folder)
    fs = preprocess(fragment, defines, folder)
    gs = preprocess(geometry, defines, folder) if geometry else None
    try:
        program = ctx.program(vertex_shader=vs.text, fragment_shader=fs.text,
                              geometry_shader=gs.text if gs else None)
    except moderngl.Error as exc:
        sources = {"vertex_shader": vs, "fragment_shader": fs}
        if gs:
            sources["geometry_shader"] = gs
        raise ShaderCompileError("shader compilation failed:\n"
                                 + translate_log(str(exc), sources)) from None
    return CompiledProgram(program, vs, fs, gs)


class ProgramCache:
    """Surface programs compiled on first use and kept per VariantKey: every draw whose key
    is equal shares one program (material values are uniforms, not part of the key).
    `compile_ms` sums the wall time of preprocessing, compiling and linking, so that the
    bench can report it apart from frame time."""

    def __init__(self, ctx: moderngl.Context):
        self.ctx = ctx
        self._programs: dict[VariantKey, CompiledProgram] = {}
        self.compile_count = 0
        self.compile_ms = 0.0

    def get(self, key: VariantKey) -> CompiledProgram:
        found = self._programs.get(key)
        if found is None:
            start = time.perf_counter()
            found = compile_program(self.ctx, "surface.vert.glsl", "surface.frag.glsl",
                                    key.defines())
            self.compile_ms += (time.perf_counter() - start) * 1000.0
            self._programs[key] = found
            self.compile_count += 1
        return found

    def release(self) -> None:
        """Free every compiled program now."""
        for compiled in self._programs.values():
            compiled.program.release()
        self._programs.clear()

    def __contains__(self, key: VariantKey) -> bool:
        return key in self._programs

    def __len__(self) -> int:
        return len(self._programs)

    def keys(self) -> list[VariantKey]:
        return list(self._programs)
