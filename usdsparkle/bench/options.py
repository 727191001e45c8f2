"""What a bench run measures and at which sizes (the CLI's options, as one value)."""
from __future__ import annotations

import fnmatch
from dataclasses import dataclass
from pathlib import Path

from ..core import methods as registry

# Converged reference: K x K stratified samples per pixel, box filtered (usdsparkle.reference).
DEFAULT_REFERENCE_SSAA = 8
# The temporal reference is one image per frame: fewer samples keep it affordable.
DEFAULT_TEMPORAL_REFERENCE_SSAA = 4
# `--study`: the default bench, or one of the studies of usdsparkle/bench/studies.py.
STUDIES = ("scenes", "methods", "quality", "materialx", "farm", "contact-sheet", "viewer")
# `--study farm --shader-cache`: Mesa's on-disk shader cache off (every process compiles) or on.
SHADER_CACHES = ("off", "on")
# The methods study's default cross references: the hybrid's two parents.
DEFAULT_CROSS_REFERENCES = (registry.DELIOT.name, registry.PAPER.name)


@dataclass
class BenchOptions:
    """Settings of one bench run. Frame times are taken at `resolution`; errors and the
    temporal figures at their own (smaller) resolutions, where the float64 reference is
    affordable (it shades ~1e5 samples/s in numpy)."""

    resolution: tuple[int, int] = (960, 540)
    methods: tuple[str, ...] = tuple(m.name for m in registry.all_methods() if m.bench_default)
    frames: list[float] | None = None        # time codes; None: the stage's whole range
    max_frames: int | None = None            # evenly thin the range to at most this many
    warmup: int = 1                          # untimed renders per variant and frame
    repeat: int = 3                          # timed renders per variant and frame
    settle: int = 1                          # untimed renders right before each timed one
    uber: bool = False                       # also time the everything-on uber shader
    error: bool = True
    error_resolution: tuple[int, int] = (128, 72)
    reference_ssaa: int = DEFAULT_REFERENCE_SSAA
    error_ssaa: tuple[int, ...] = (1, 2, 4)
    temporal: bool = True
    temporal_frames: int = 8                 # frame-to-frame pairs (frames + 1 images)
    temporal_resolution: tuple[int, int] = (96, 54)
    temporal_reference_ssaa: int = DEFAULT_TEMPORAL_REFERENCE_SSAA
    # fnmatch patterns on the scene's file name: which scenes get the costly parts.
    error_scenes: tuple[str, ...] = ("*",)
    temporal_scenes: tuple[str, ...] = ("*",)
    purposes: tuple[str, ...] = ("proxy",)
    camera: str | None = None
    sparkle_all: bool = False                # every surface gets the paper's sparkle
    materials: int = 0                       # >0: the N-material vs 1-material study
    materials_resolution: tuple[int, int] = (480, 270)
    light_cutoff: float | None = None        # every renderer's light cutoff (None: default)
    light_merge: float | None = None         # every renderer's light merge ratio (None: default)
    light_study: tuple = ()                  # cutoffs or (cutoff, merge) pairs of the light study
    light_scenes: tuple[str, ...] = ("*",)
    study: str = "scenes"                    # one of STUDIES
    cross_references: tuple[str, ...] = DEFAULT_CROSS_REFERENCES  # the methods study's
    assets: str | None = None                # the materialx study's usd-wg assets folder
    command: str = ""                        # the command line, quoted in the report

    def wants_error(self, scene_path: str) -> bool:
        return self.error and _matches(scene_path, self.error_scenes)

    def wants_light_study(self, scene_path: str) -> bool:
        return bool(self.light_study) and _matches(scene_path, self.light_scenes)

    def wants_temporal(self, scene_path: str) -> bool:
        return self.temporal and _matches(scene_path, self.temporal_scenes)

    def as_json(self) -> dict:
        return {
            "resolution": list(self.resolution), "methods": list(self.methods),
            "frames": self.frames, "max_frames": self.max_frames, "warmup": self.warmup,
            "repeat": self.repeat, "settle": self.settle, "uber": self.uber, "error": self.error,
            "error_resolution": list(self.error_resolution),
            "reference_ssaa": self.reference_ssaa, "error_ssaa": list(self.error_ssaa),
            "temporal": self.temporal, "temporal_frames": self.temporal_frames,
            "temporal_resolution": list(self.temporal_resolution),
            "temporal_reference_ssaa": self.temporal_reference_ssaa,
            "error_scenes": list(self.error_scenes),
            "temporal_scenes": list(self.temporal_scenes), "sparkle_all": self.sparkle_all,
            "materials": self.materials,
            "materials_resolution": list(self.materials_resolution),
            "light_cutoff": self.light_cutoff,
            "light_merge": self.light_merge,
            "light_study": [list(v) if isinstance(v, tuple) else v for v in self.light_study],
            "light_scenes": list(self.light_scenes),
            "study": self.study, "cross_references": list(self.cross_references),
            "assets": self.assets,
        }


def _matches(scene_path: str, patterns: tuple[str, ...]) -> bool:
    name = Path(scene_path).name
    return any(fnmatch.fnmatch(name, p) or fnmatch.fnmatch(str(scene_path), p) for p in patterns)
