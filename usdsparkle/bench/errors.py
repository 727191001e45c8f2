"""Error against run time: each quality config's sparkle AOV against the converged float64
reference of the same method and params, and its frame time.

GL frames are timed at the bench resolution, but errors are measured at a smaller *error
resolution*, where the converged reference (reference_ssaa x reference_ssaa stratified samples
per pixel, box filtered, float64 numpy) is affordable; the GL image compared with it is rendered
at that same error resolution with the config's own SSAA. The error is the relative RMSE of the
sparkle AOV; where the `flip-evaluator` package is installed, also FLIP (HDR) of the beauty
image against a reference beauty = GL base shading (method none, reference SSAA) + the float64
sparkle reference.
"""
from __future__ import annotations

import importlib.util
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from ..gl_reference import reference_sparkle
from ..render.visibility import render_visibility
from ..scene.types import Scene
from ..core import methods as registry
from ..core.metrics import relative_rmse
from .pool import RendererPool
from .quality import QualityConfig, authored_params, with_sparkle_params


def flip_available() -> bool:
    return importlib.util.find_spec("flip_evaluator") is not None


def flip_error(test_rgb: np.ndarray, reference_rgb: np.ndarray) -> float:
    """Mean HDR-FLIP of two linear RGB images (flip-evaluator, default 67 pixels/degree)."""
    import flip_evaluator

    ref = np.ascontiguousarray(np.maximum(reference_rgb, 0.0), np.float32)
    test = np.ascontiguousarray(np.maximum(test_rgb, 0.0), np.float32)
    _, mean, _ = flip_evaluator.evaluate(ref, test, "HDR", applyMagma=False)
    return float(mean)


@dataclass
class ReferenceCache:
    """Converged references of one scene frame at the error resolution: the visibility
    buffer once, one float64 sparkle image per (method, reference config)."""

    scene: Scene
    width: int
    height: int
    ssaa: int
    tick: Callable[[int], None] = lambda n: None
    _visibility: dict | None = None
    _images: dict = field(default_factory=dict)

    def visibility(self) -> dict:
        if self._visibility is None:
            self._visibility = render_visibility(self.scene, self.width, self.height, self.ssaa)
        return self._visibility

    def sparkle(self, config: QualityConfig) -> np.ndarray:
        key = config.reference_config()
        found = self._images.get(key)
        if found is None:
            scene = with_sparkle_params(self.scene, **key.param_changes())
            found = reference_sparkle(scene, self.width, self.height, self.ssaa,
                                      method_override=config.method,
                                      noise=config.reference_noise,
                                      visibility=self.visibility())
            self._images[key] = found
            self.tick(1)
        return found


def config_scene(scene: Scene, config: QualityConfig) -> Scene:
    return with_sparkle_params(scene, **config.param_changes())


def measure_errors(scene: Scene, configs: list[QualityConfig], pool: RendererPool,
                   references: ReferenceCache, use_flip: bool,
                   tick: Callable[[int], None] = lambda n: None) -> list[dict]:
    """Per config: relative RMSE of the GL sparkle AOV (error resolution, the config's SSAA)
    against its converged reference, and FLIP of the beauty when `use_flip`."""
    w, h = references.width, references.height
    base_rgb = None
    if use_flip:
        base = pool.get(w, h, ssaa=references.ssaa, method=registry.NONE.name).render(
            scene, ("beauty",))
        base_rgb = base["beauty"][..., :3].astype(np.float64)
    authored = authored_params(scene)
    out = []
    for config in configs:
        renderer = pool.get(w, h, ssaa=config.ssaa, method=config.method,
                            noise=config.renderer_noise)
        images = renderer.render(config_scene(scene, config), ("beauty", "sparkle"))
        reference = references.sparkle(config)
        entry = {"method": config.method, "config": config.as_json(authored),
                 "label": config.label(),
                 "error": relative_rmse(images["sparkle"], reference), "flip": None}
        if base_rgb is not None:
            entry["flip"] = flip_error(images["beauty"][..., :3], base_rgb + reference)
        out.append(entry)
        tick(1)
    return out
