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

Where the time goes: after the timed renders, each renderer draws `settle` untimed frames and
then PHASE_RENDERS frames with its phases timed (Renderer.time_phases: CPU preparation, tile
lists, draws, deferred pass, a ctx.finish() between them); an entry holds each phase's median
(`phase_ms`) and the median of those renders' whole frames (`phase_frame_ms`). The floor
(`floor`, one per method): the same frame with the scene's local lights left out (its distant
and dome lights kept; with none left the renderer's headlight), timed interleaved with the
entries: what no culling of local lights can remove, so uncut / floor (`speedup_bound`)
bounds the speed-up any light setting can reach.
"""
from __future__ import annotations

import dataclasses
from typing import Callable, Sequence

import numpy as np

from ..core.lights import LOCAL_LIGHT_KINDS
from ..core.metrics import relative_l1, relative_rmse
from ..render.renderer import Renderer
from ..scene.types import Scene
from .pool import RendererPool
from .stats import frame_time_stats
from .timing import TimingVariant, time_variants

DEFAULT_STUDY_CUTOFFS = (0.0, 1e-3, 3e-3, 1e-2, 3e-2)
PHASE_RENDERS = 3  # phased renders per entry (their medians: module doc)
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


def without_local_lights(frame: Scene) -> Scene:
    """`frame` with its local lights (core.lights.LOCAL_LIGHT_KINDS) left out: the floor."""
    return dataclasses.replace(frame, lights=[x for x in frame.lights
                                              if x.kind not in LOCAL_LIGHT_KINDS])


def phase_times(variants: Sequence[TimingVariant], frame: Scene, renders: int = PHASE_RENDERS,
                settle: int = 1, tick: Callable[[int], None] = lambda n: None) -> dict:
    """Per variant name: {"phase_ms": each phase's median over `renders` phased frames,
    "phase_frame_ms": their whole frames' median}, each variant's phased frames after `settle`
    untimed ones (module doc). Every renderer's time_phases is restored."""
    out = {}
    for v in variants:
        scene = v.prepare(frame)
        for _ in range(settle):
            v.renderer.time_frame(scene)
            tick(1)
        was, v.renderer.time_phases = v.renderer.time_phases, True
        try:
            runs = []
            for _ in range(renders):
                runs.append((v.renderer.time_frame(scene), dict(v.renderer.stats.phase_ms)))
                tick(1)
        finally:
            v.renderer.time_phases = was
        out[v.name] = {"phase_ms": {k: float(np.median([p[k] for _, p in runs]))
                                    for k in runs[0][1]},
                       "phase_frame_ms": float(np.median([ms for ms, _ in runs]))}
    return out


def light_cull_study(frame: Scene, methods: Sequence[str], settings: Sequence,
                     resolution: tuple[int, int], warmup: int = 1, repeat: int = 3,
                     settle: int = 1, tick: Callable[[int], None] = lambda n: None,
                     phase_renders: int = PHASE_RENDERS) -> dict:
    """Time and measure each setting, a cutoff or a (cutoff, merge) pair (the flat uncut
    render is added: cutoff 0), per method, and each method's floor (module doc)."""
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
        floor = without_local_lights(frame)
        variants += [TimingVariant(f"{m}@floor", pool.get(w, h, method=m, tag="floor"),
                                   prepare=without_local_lights) for m in methods]
        images = {v.name: v.renderer.render(v.prepare(frame))["beauty"] for v in variants}
        trips = {f"{m}@{setting_name(c, g, p)}": loop_trips(frame, m, c, g, resolution, p)
                 for m in methods for c, g, p in runs}
        trips.update({f"{m}@floor": loop_trips(floor, m, 0.0, None, resolution)
                      for m in methods})
        time_variants([frame], variants, warmup, repeat, tick=tick, settle=settle)
        by_name = {v.name: v for v in variants}
        medians = {v.name: frame_time_stats(v.times_ms)["median"] for v in variants}
        phases = phase_times(variants, frame, phase_renders, settle, tick)
        for method in methods:
            uncut = f"{method}@0"
            for c, g, p in runs:
                name = f"{method}@{setting_name(c, g, p)}"
                v = by_name[name]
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
                    **phases[name],
                    **relative_error(images[name], images[uncut]),
                })
        floors = {}
        for method in methods:
            name, uncut = f"{method}@floor", f"{method}@0"
            v = by_name[name]
            floors[method] = {
                "lights": len(floor.lights), "frame_ms": medians[name],
                "frame_ms_stats": frame_time_stats(v.times_ms),
                "speedup_bound": medians[uncut] / medians[name] if medians[name] else None,
                "lights_after_culling": v.renderer.stats.lights_after_culling,
                "light_iterations": trips[name], "programs": len(v.renderer.programs),
                **phases[name], **relative_error(images[name], images[uncut])}
    return {"resolution": [w, h], "time_code": frame.time, "lights": len(frame.lights),
            "cutoffs": flat, "tiled": [list(p) for p in tiled], "entries": entries,
            "floor": floors, "phase_renders": phase_renders}
