"""The bench's two studies besides the default one (`usdsparkle bench --study NAME`).

- `methods`: every method timed on each scene (the paper's Tables II-III layout, from the
  bench's own frame-time table), each sparkle method's GL sparkle AOV against the converged
  float64 references of other methods (`--cross-references`: a method's error against the
  look of another), and a side-by-side figure of the methods' beauty images (`--plot`).
- `quality`: the multigrid quality modes at SSAA 1 and the paper mode at the other
  `--error-ssaa` levels, against the converged paper reference, on the whole view (the
  bench's error study) and on a 1:1 crop of the timed view; their frame times; their
  frame-to-frame change over the bench's moving camera beside the converged sequence; and a
  figure of the error against time with the crops (`--plot`).

Both run inside `bench_scene`: the timing is `time_variants` (interleaved, warm-up and
settling renders untimed, compile counted apart), the error `core.metrics.relative_rmse`.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from ..core import methods as registry
from ..core.metrics import relative_rmse
from ..gl_reference import reference_sparkle
from ..render.visibility import render_visibility
from ..scene.types import Scene
from .errors import ReferenceCache, measure_errors
from .pool import RendererPool
from .quality import QualityConfig, quality_tokens, with_sparkle_params

PANEL_SSAA = 2          # supersampling of the methods figure's panels
PANEL_BACKGROUND = 0.05  # linear grey under the panels' transparent pixels


# ------------------------------------------------------------------------------ methods

def cross_reference_study(scene: Scene, methods: list[str], references: list[str],
                          width: int, height: int, ssaa: int, pool: RendererPool,
                          tick: Callable[[int], None] = lambda n: None) -> dict:
    """Relative RMSE of each method's GL sparkle AOV (SSAA 1) against the converged
    reference (`ssaa` x `ssaa` samples) of each method in `references`, at width x height."""
    visibility = render_visibility(scene, width, height, ssaa)
    refs = {}
    for name in references:
        refs[name] = reference_sparkle(scene, width, height, ssaa, method_override=name,
                                       visibility=visibility)
        tick(1)
    entries = []
    for method in methods:
        sparkle = pool.get(width, height, method=method).render(scene, ("sparkle",))["sparkle"]
        entries.append({"method": method,
                        "errors": {r: relative_rmse(sparkle, refs[r]) for r in references}})
        tick(1)
    return {"resolution": [width, height], "reference_ssaa": ssaa,
            "references": list(references), "entries": entries}


def method_panels(scene: Scene, methods: list[str], width: int, height: int,
                  pool: RendererPool) -> dict[str, np.ndarray]:
    """{method: (H, W, 3) linear beauty over a dark grey} at PANEL_SSAA supersampling."""
    out = {}
    for method in methods:
        rgba = pool.get(width, height, ssaa=PANEL_SSAA, method=method).render(
            scene, ("beauty",))["beauty"].astype(np.float64)
        out[method] = rgba[..., :3] + (1.0 - rgba[..., 3:4]) * PANEL_BACKGROUND
    return out


# ------------------------------------------------------------------------------ quality

def quality_configs(ssaa_levels: tuple[int, ...]) -> list[QualityConfig]:
    """Every quality mode of the paper's method at SSAA 1, then `paper` at each higher level."""
    paper = registry.PAPER.name
    return ([QualityConfig(paper, ssaa=1, quality=q) for q in quality_tokens()]
            + [QualityConfig(paper, ssaa=s, quality="paper") for s in ssaa_levels if s > 1])


def crop_camera(scene: Scene, width: int, height: int,
                window: tuple[int, int, int, int]) -> Scene:
    """The scene seen through the pixel window (x0, y0, w, h) of its width x height view: the
    camera's aperture shrunk and offset to the window, so a w x h render of the result has
    the full view's sample positions there (a 1:1 crop)."""
    x0, y0, w, h = window
    cam = scene.camera
    vap = cam.vertical_aperture
    hap = vap * width / height
    new_vap = vap * h / height
    new_hap = new_vap * w / h
    camera = dataclasses.replace(
        cam, vertical_aperture=new_vap, horizontal_aperture=new_hap,
        horizontal_aperture_offset=cam.horizontal_aperture_offset - hap / 2 + new_hap / 2
        + x0 * hap / width,
        vertical_aperture_offset=cam.vertical_aperture_offset + vap / 2 - new_vap / 2
        - y0 * vap / height)
    return dataclasses.replace(scene, camera=camera)


def crop_study(scene: Scene, configs: list[QualityConfig], view: tuple[int, int],
               size: tuple[int, int], reference_ssaa: int, pool: RendererPool,
               tick: Callable[[int], None] = lambda n: None) -> tuple[dict, dict]:
    """Errors of `configs` on the size-sized window at the centre of the `view`-sized image,
    against the converged reference there; and the crop images of the SSAA-1 configs and of
    the reference, all at one exposure (the figure's panels)."""
    (vw, vh), (cw, ch) = view, size
    window = ((vw - cw) // 2, (vh - ch) // 2, min(cw, vw), min(ch, vh))
    crop = crop_camera(scene, vw, vh, window)
    cache = ReferenceCache(crop, window[2], window[3], reference_ssaa, tick=tick)
    entries = measure_errors(crop, configs, pool, cache, False, tick=tick)
    reference = cache.sparkle(configs[0])
    exposure = 0.25 / max(float(reference.mean()), 1e-12)
    panels = {}
    for config in configs:
        if config.ssaa == 1:
            image = pool.get(window[2], window[3], method=config.method).render(
                with_sparkle_params(crop, **config.param_changes()), ("sparkle",))["sparkle"]
            panels[config.quality or config.label()] = image.astype(np.float64) * exposure
    panels["converged reference"] = reference * exposure
    study = {"view": [vw, vh], "window": list(window), "reference_ssaa": reference_ssaa,
             "entries": [{"label": e["label"], "error": e["error"]} for e in entries]}
    return study, panels
