"""Light culling against its error: frame time and beauty error of each light setting.

A setting is a cutoff alone (the flat light loop, culled per draw and per pixel) or a cutoff
and a merge ratio (tiled light lists with merged far lights, render/light_clusters.py). A
tiled setting is measured twice: with its base-shading draws' tile lights in the deferred
screen pass (the renderer's default) and in each draw's own pass (forward), so the report
shows what the lists and what the deferring buy. For one frame, every (method, setting, pass)
gets its own renderer; they are timed interleaved
(A B A B, each after its settling renders) and each render is compared with the uncut flat
render (cutoff 0, no tiles: the renderer before any culling) of the same method at the same resolution: GL
against GL, so the error is that of the cut and the merging alone. One more, untimed render per
pair counts its light-loop trips (loop_trips): the light work, independent of the load. The relative errors are
`core.metrics`' relative L1 and relative RMSE of the beauty's RGB.
"""
from __future__ import annotations

from typing import Callable, Sequence

import numpy as np

from ..core.metrics import relative_l1, relative_rmse
from ..render.renderer import Renderer
from ..scene.types import Scene
from .pool import RendererPool
from .stats import frame_time_stats
from .timing import TimingVariant, time_variants

DEFAULT_STUDY_CUTOFFS = (0.0, 1e-3, 3e-3, 1e-2, 3e-2)
Setting = tuple  # (cutoff, merge or None): None is the flat loop


def setting_name(cutoff: float, merge: float | None, deferred: bool = True) -> str:
    if merge is None:
        return f"{cutoff:g}"
    return f"{cutoff:g}:{merge:g}" + ("" if deferred else ":forward")


def relative_error(image: np.ndarray, reference: np.ndarray) -> dict:
    """Relative L1 and RMSE (core.metrics, the bench's one definition each) of `image`
    against `reference` (beauty RGB), and the largest absolute difference over the
    reference's largest value."""
    a = np.asarray(image, np.float64)[..., :3]
    b = np.asarray(reference, np.float64)[..., :3]
    return {"relative_l1": relative_l1(a, b), "relative_rmse": relative_rmse(a, b),
            "max_relative": float(np.abs(a - b).max() / (float(b.max()) or 1.0))}


def loop_trips(frame: Scene, method: str, cutoff: float, merge: float | None,
               resolution: tuple[int, int], deferred: bool = True) -> int:
    """The local-light loop trips summed over the shaded fragments of one untimed render
    (Renderer(count_light_iterations=True)): the light work, whatever the machine's load."""
    extra = {"light_tiles": False} if merge is None else {"light_merge": merge,
                                                          "deferred_lights": deferred}
    counter = Renderer(*resolution, method_override=method, light_cutoff=cutoff,
                       count_light_iterations=True, **extra)
    try:
        counter.render(frame)
        return int(counter.stats.light_iterations)
    finally:
        counter.release()


def light_cull_study(frame: Scene, methods: Sequence[str], settings: Sequence,
                     resolution: tuple[int, int], warmup: int = 1, repeat: int = 3,
                     settle: int = 1, tick: Callable[[int], None] = lambda n: None) -> dict:
    """Time and measure each setting, a cutoff or a (cutoff, merge) pair (the flat uncut
    render is added: cutoff 0), per method (module doc)."""
    pairs = [(float(s), None) if not isinstance(s, tuple) else
             (float(s[0]), None if s[1] is None else float(s[1])) for s in settings]
    flat = sorted({0.0, *(c for c, m in pairs if m is None)})
    tiled = sorted({(c, m) for c, m in pairs if m is not None})
    runs = [(c, None, False) for c in flat] + [(c, g, p) for c, g in tiled for p in (True, False)]
    w, h = resolution
    entries = []
    with RendererPool() as pool:
        variants = [TimingVariant(f"{m}@{setting_name(c, g, p)}",
                                  pool.get(w, h, method=m, light_cutoff=c, light_merge=g,
                                           light_tiles=g is not None,
                                           deferred_lights=g is None or p))
                    for m in methods for c, g, p in runs]
        images = {v.name: v.renderer.render(frame)["beauty"] for v in variants}
        trips = {f"{m}@{setting_name(c, g, p)}": loop_trips(frame, m, c, g, resolution, p)
                 for m in methods for c, g, p in runs}
        time_variants([frame], variants, warmup, repeat, tick=tick, settle=settle)
        medians = {v.name: frame_time_stats(v.times_ms)["median"] for v in variants}
        for method in methods:
            uncut = f"{method}@0"
            for c, g, p in runs:
                name = f"{method}@{setting_name(c, g, p)}"
                v = next(x for x in variants if x.name == name)
                entries.append({
                    "method": method, "cutoff": c, "merge": g, "tiled": g is not None,
                    "deferred": p, "deferred_draws": v.renderer.stats.deferred_draws,
                    "tile_mean_lights": v.renderer.stats.tile_mean_lights,
                    "tile_draws": v.renderer.stats.tile_draws,
                    "frame_ms": medians[name],
                    "frame_ms_stats": frame_time_stats(v.times_ms),
                    "speedup": medians[uncut] / medians[name] if medians[name] else None,
                    "lights_after_culling": v.renderer.stats.lights_after_culling,
                    "light_iterations": trips[name],
                    "iterations_ratio": trips[uncut] / trips[name] if trips[name] else None,
                    "programs": len(v.renderer.programs),
                    **relative_error(images[name], images[uncut]),
                })
    return {"resolution": [w, h], "time_code": frame.time, "lights": len(frame.lights),
            "cutoffs": flat, "tiled": [list(p) for p in tiled], "entries": entries}
