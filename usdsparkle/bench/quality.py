"""Quality settings of the error-against-run-time study, and how they change a Scene.

A `QualityConfig` is one point of the study: a method plus SSAA, seed and grid counts, the
noise (runtime Perlin, the 3D noise texture, or off = jitter 0) and the `quality` token. Settings that are sparkle params are applied by replacing each sparkle
material's params in the Scene, for the GL render and the reference alike.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from ..core.params import QUALITIES, SPEC_BY_FIELD, SparkleParams
from ..core import methods
from ..scene.types import Scene

NOISE_SETTINGS = ("runtime", "texture", "off")
SEED_COUNTS = (1, 3, 6)
GRID_COUNTS = (1, 3)


def quality_tokens() -> tuple[str, ...]:
    """The tokens of SparkleParams.quality (the parameter table's)."""
    return QUALITIES


def default_quality() -> str:
    """The schema fallback of `quality` (docs/quality.md, "Default")."""
    return str(SPEC_BY_FIELD["quality"].default)


@dataclass(frozen=True)
class QualityConfig:
    """One quality setting of one method. None for a count: as the scene authors it."""

    method: str
    ssaa: int = 1
    seed_count: int | None = None
    grid_count: int | None = None
    noise: str = "runtime"
    quality: str | None = None

    def param_changes(self) -> dict:
        """SparkleParams fields this config sets (applied with SparkleParams.replace)."""
        changes: dict = {}
        if self.seed_count is not None:
            changes["seed_count"] = self.seed_count
        if self.grid_count is not None:
            changes["grid_count"] = self.grid_count
        if self.noise == "off":
            changes["jitter"] = 0.0
        if self.quality is not None:
            changes["quality"] = self.quality
        return changes

    @property
    def renderer_noise(self) -> str:
        return "texture" if self.noise == "texture" else "runtime"

    @property
    def reference_noise(self) -> str:
        return "texture" if self.noise == "texture" else "perlin"

    def reference_config(self) -> "QualityConfig":
        """The config whose converged reference this one is measured against: the same
        params and noise function, any SSAA. A quality mode (a filtering strategy for the
        same model) is measured against the converged paper model."""
        return dataclasses.replace(self, ssaa=0, quality="paper")

    def label(self) -> str:
        parts = [f"ssaa {self.ssaa}"]
        if self.seed_count is not None:
            parts.append(f"seeds {self.seed_count}")
        if self.grid_count is not None:
            parts.append(f"grids {self.grid_count}")
        if self.noise != "runtime":
            parts.append(f"noise {self.noise}")
        if self.quality is not None:
            parts.append(f"quality {self.quality}")
        return ", ".join(parts)

    def as_json(self, authored: SparkleParams | None = None) -> dict:
        """The config dict of the JSON: every setting spelled out (authored values filled in
        from `authored`), `quality` and `ssaa` always present for multigrid."""
        seeds, grids = self.seed_count, self.grid_count
        method = methods.get(self.method)
        if method.layers is not None:  # fixed by the method itself (the registry)
            grids, seeds = method.layers
        elif method.pure_glint:
            seeds, grids = None, None  # no multi-grid flakes: the counts do not apply
        elif authored is not None:
            seeds = authored.seed_count if seeds is None else seeds
            grids = authored.grid_count if grids is None else grids
        out = {"method": self.method, "ssaa": self.ssaa, "seedCount": seeds,
               "gridCount": grids, "noise": self.noise}
        if method.qualities or self.quality is not None:
            out["quality"] = self.quality or (authored.quality if authored is not None
                                              else default_quality())
        return out


def configs_for(method: str, ssaa_levels: tuple[int, ...] = (1, 2, 4)) -> list[QualityConfig]:
    """The study's configs of one sparkle method: each SSAA level crossed with the authored
    params and one-at-a-time changes (seedCount 1/6, gridCount 1, noise texture/off), plus one
    config per quality token (multigrid, SSAA 1). Methods that fix seeds and grids get only
    the SSAA and noise changes; the glint methods without multi-grid code (deliot2023,
    zirr2016, chermain2020) only the SSAA levels: seeds, grids and noise are not theirs, and
    sweeping them would time the same image several times."""
    variants: list[dict] = [{}]
    spec = methods.get(method)
    if spec.pure_glint:
        return [QualityConfig(method, ssaa=s) for s in ssaa_levels]
    if spec.layers is None:
        variants += [{"seed_count": s} for s in SEED_COUNTS if s != 3]
        variants += [{"grid_count": g} for g in GRID_COUNTS if g != 3]
    variants += [{"noise": n} for n in NOISE_SETTINGS if n != "runtime"]
    configs = [QualityConfig(method, ssaa=s, **v) for v in variants for s in ssaa_levels]
    if spec.qualities:
        # Every mode: the one the scene authors coincides with the base config and is
        # dropped as a duplicate by the runner (which sees the authored params).
        configs += [QualityConfig(method, ssaa=1, quality=t) for t in quality_tokens()]
    return configs


def with_sparkle_params(scene: Scene, **changes) -> Scene:
    """A copy of `scene` whose every sparkle material has `changes` applied to its params
    (mesh items are shared, so GPU buffers are reused). No changes: the scene itself."""
    if not changes:
        return scene
    materials = {
        path: (dataclasses.replace(m, sparkle=m.sparkle.replace(**changes))
               if m.sparkle is not None else m)
        for path, m in scene.materials.items()}
    return dataclasses.replace(scene, materials=materials)


def authored_params(scene: Scene) -> SparkleParams | None:
    """The params of the scene's first sparkle material (for the JSON's config dicts)."""
    for material in scene.materials.values():
        if material.sparkle is not None:
            return material.sparkle
    return None


def has_sparkle(scene: Scene) -> bool:
    return authored_params(scene) is not None


BENCH_MATERIAL = "/__usdsparkle_bench_sparkle__"


def with_default_sparkle(scene: Scene) -> Scene:
    """A copy of `scene` where every surface sparkles with the paper's defaults: materials
    without SparkleMaterialAPI get SparkleParams(), unbound meshes a grey sparkle material.
    For benching assets authored without the API (the real-asset runs)."""
    materials = {path: (m if m.sparkle is not None else
                        dataclasses.replace(m, sparkle=SparkleParams()))
                 for path, m in scene.materials.items()}
    meshes = scene.meshes
    if any(item.material_path is None for item in meshes):
        from ..scene.types import MaterialData
        materials[BENCH_MATERIAL] = MaterialData(BENCH_MATERIAL, sparkle=SparkleParams())
        meshes = [item if item.material_path is not None else
                  dataclasses.replace(item, material_path=BENCH_MATERIAL) for item in meshes]
    return dataclasses.replace(scene, materials=materials, meshes=meshes)
