"""The float64 reference image at the GL renderer's sample points: the one place where the GL
visibility pass (which triangle each sample sees, `usdsparkle.render.visibility`) is joined to
the reference evaluator (`usdsparkle.reference.image.sparkle_at_samples`), so that the
reference itself imports nothing from the renderer (tests/test_layers.py). Tools (the bench,
stability, batch renders with `--backend reference`, the figures) and tests call this.
"""
from __future__ import annotations

import numpy as np

from .core.params import SparkleParams
from .reference.image import sparkle_at_samples
from .scene.types import Scene


def reference_sparkle(scene: Scene, width: int, height: int, ssaa: int = 1, *,
                      method_override: str | None = None, noise: str = "perlin",
                      visibility: dict[str, np.ndarray] | None = None,
                      per_sample: bool = False, seed_vectors: np.ndarray | None = None,
                      params_override: SparkleParams | None = None) -> np.ndarray:
    """The sparkle AOV (H, W, 3) float64 at the GL renderer's sample positions.

    `visibility` is `usdsparkle.render.visibility.render_visibility(scene, width, height,
    ssaa)`; it is rendered here when not given. The other arguments are
    `sparkle_at_samples`'."""
    if visibility is None:
        from .render.visibility import render_visibility
        visibility = render_visibility(scene, width, height, ssaa)
    return sparkle_at_samples(scene, visibility, width, height, ssaa,
                              method_override=method_override, noise=noise,
                              per_sample=per_sample, seed_vectors=seed_vectors,
                              params_override=params_override)
