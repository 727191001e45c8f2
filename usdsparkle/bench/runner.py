"""One bench run: load a scene, time every method interleaved, measure error against time and
temporal stability, and gather it all in one JSON-ready dict (schema in docs/benchmarks.md)."""
from __future__ import annotations

import re
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from ..core import methods as registry
from ..scene import StageScene
from ..scene.types import Scene
from .device import device_info
from .errors import ReferenceCache, flip_available, measure_errors
from .options import BenchOptions
from .pool import RendererPool
from .quality import (QualityConfig, authored_params, configs_for, default_quality,
                      has_sparkle, with_default_sparkle, with_sparkle_params)
from .stats import frame_time_stats, pareto_front, ratio
from .temporal import DOLLY_STEP, camera_is_animated, dolly, measure_temporal
from .timing import TimingVariant, time_variants

# The targets of issue 5, measured on samples/paper/plane_1light.usda (and its 3-light twin).
TARGET_SCENE = "plane_1light"
# the methods the targets compare, by the registry's names (the report's keys are built of them)
PAPER, WANG, NONE = registry.PAPER.name, registry.WANG.name, registry.NONE.name
TARGETS = (
    # key, label, target (<=), the paper's figure (whole frames on a GPU)
    (f"{PAPER}/{WANG}", f"{PAPER} / {WANG}", 1.5, 1.33),
    (f"{PAPER}/{NONE}", f"{PAPER} / {NONE}", 2.5, None),
    ("noise_on/noise_off", f"noise on / noise off ({PAPER})", 1.1, 1.77),
    ("3light/1light", f"plane_3light / plane_1light ({PAPER})", 1.1, 1.72),
    ("uber/specialised", f"uber / specialised ({PAPER})", None, None),
    ("noise_texture/noise_runtime", f"texture noise / runtime Perlin ({PAPER})", None, None),
    # issue 17: the default quality mode against the paper's, and what its exact skip saves
    ("default/paper", f"quality {default_quality()} / paper ({PAPER})", 0.8, None),
    (f"default/{WANG}", f"{PAPER} (quality {default_quality()}) / {WANG}", None, 1.33),
    ("skip/no_skip", f"zero-weight skip on / off ({PAPER}, default quality)", None, None),
)


class Progress:
    """Progress hooks: `plan(n)` announces n more steps, `tick(n)` marks n done."""

    def plan(self, n: int) -> None:  # noqa: D102 - hooks
        pass

    def tick(self, n: int = 1) -> None:  # noqa: D102
        pass

    def note(self, text: str) -> None:  # noqa: D102 - the current step, in words
        pass


def frame_times(stage: StageScene, frames: list[float] | None, max_frames: int | None
                ) -> list[float]:
    """The time codes to render: `frames`, else every whole time code of the stage's range;
    thinned evenly (first and last kept) to at most `max_frames`."""
    if frames is None:
        start, end = stage.frame_range
        frames = [float(t) for t in np.arange(start, end + 0.5)] if end > start else [start]
    if max_frames is not None and len(frames) > max_frames:
        picks = np.unique(np.round(np.linspace(0, len(frames) - 1, max_frames)).astype(int))
        frames = [frames[i] for i in picks]
    return list(frames)


def _renders_per_frame(options: BenchOptions) -> int:
    """Renders of one variant per frame: warm-up, then each timed one after its settling ones."""
    return options.warmup + options.repeat * (1 + options.settle)


def _method_entry(variant: TimingVariant) -> dict:
    stats = variant.renderer.stats
    return {
        "frame_ms": frame_time_stats(variant.times_ms),
        "per_frame_mean_ms": [float(np.mean(f)) for f in variant.per_frame_ms],
        "draw_calls": stats.draw_calls,
        "lights_after_culling": stats.lights_after_culling,
        "sparkle_materials": stats.sparkle_materials,
        "variants_compiled": stats.variants_compiled + len(variant.renderer.mtlx_programs),
        # preprocess + compile + link of its programs (MaterialX: generation too), all
        # frames: paid by the first untimed
        # (warm-up or settling) render when there is one, else inside the first timed frame
        # (llvmpipe may JIT more at a program's first draw)
        "compile_ms": variant.renderer.programs.compile_ms
        + variant.renderer.mtlx_programs.compile_ms,
        # one-off resource builds (the 3D noise texture): never in frame_ms (time_frame)
        "setup_ms": (variant.renderer._owner or variant.renderer).setup_ms,
        "variants": [key.label() for key in stats.variant_keys],
    }


def scene_entry(path, name: str, first: Scene, times: list, load_ms: float,
                resolution: tuple[int, int], timed: dict[str, TimingVariant],
                chosen: Sequence[str]) -> dict:
    """A scene's report as every study starts it: what was drawn, one `_method_entry` per
    timed configuration (label -> TimingVariant), those named in `chosen` under "methods"
    and the others under "variants"; the error, temporal and study parts empty."""
    entries = {label: _method_entry(v) for label, v in timed.items()}
    methods = {label: entries[label] for label in chosen}
    drawn = list(methods.values())
    return {
        "scene": str(path), "name": name, "resolution": list(resolution), "frames": times,
        "load_ms": load_ms,
        "stats": {
            "triangles": first.triangle_count,
            "meshes": len(first.meshes),
            "draw_calls": max((e["draw_calls"] for e in drawn), default=0),
            "lights": len(first.lights),
            "lights_after_culling": max((e["lights_after_culling"] for e in drawn), default=0),
            "sparkle_materials": max((e["sparkle_materials"] for e in drawn), default=0),
            "shader_variants_compiled": {label: e["variants_compiled"]
                                         for label, e in entries.items()},
        },
        "methods": methods,
        "variants": {label: e for label, e in entries.items() if label not in methods},
        "error_vs_time": [], "error_study": None, "temporal": None,
    }


def _timing_variants(pool: RendererPool, options: BenchOptions, sparkle: bool
                     ) -> list[TimingVariant]:
    w, h = options.resolution
    variants = [TimingVariant(m, pool.get(w, h, method=m)) for m in options.methods]
    if options.study != "scenes":  # a study times its own configs
        return variants
    if sparkle and PAPER in options.methods:
        variants.append(TimingVariant(
            f"{PAPER}:noise=off", pool.get(w, h, method=PAPER, tag="noise=off"),
            prepare=lambda scene: with_sparkle_params(scene, jitter=0.0)))
        variants.append(TimingVariant(f"{PAPER}:noise=texture",
                                      pool.get(w, h, method=PAPER, noise="texture")))
        # the default quality mode against the paper mode, and without its exact skip
        default = default_quality()
        if default != "paper":
            for quality, skip in (("paper", True), (default, True), (default, False)):
                name = f"{PAPER}:quality={quality}" + ("" if skip else ":skip=off")
                variants.append(TimingVariant(
                    name, pool.get(w, h, method=PAPER, tag=name, zero_weight_skip=skip),
                    prepare=lambda scene, q=quality: with_sparkle_params(scene, quality=q)))
    if options.uber:
        variants += [TimingVariant(f"{m}:uber", pool.get(w, h, method=m, uber=True))
                     for m in options.methods]
    return variants


def scene_ratios(methods: dict, variants: dict) -> dict:
    """The single-scene ratios of the targets (median frame times, interleaved runs)."""
    def mean(table, name):
        entry = table.get(name)
        return entry["frame_ms"]["median"] if entry else None

    out = {
        f"{PAPER}/{WANG}": ratio(mean(methods, PAPER), mean(methods, WANG)),
        f"{PAPER}/{NONE}": ratio(mean(methods, PAPER), mean(methods, NONE)),
        "noise_on/noise_off": ratio(mean(methods, PAPER),
                                    mean(variants, f"{PAPER}:noise=off")),
        "noise_texture/noise_runtime": ratio(mean(variants, f"{PAPER}:noise=texture"),
                                             mean(methods, PAPER)),
        "uber/specialised": ratio(mean(variants, f"{PAPER}:uber"), mean(methods, PAPER)),
        "default/paper": ratio(mean(variants, f"{PAPER}:quality={default_quality()}"),
                               mean(variants, f"{PAPER}:quality=paper")),
        f"default/{WANG}": ratio(mean(variants, f"{PAPER}:quality={default_quality()}"),
                                  mean(methods, WANG)),
        "skip/no_skip": ratio(mean(variants, f"{PAPER}:quality={default_quality()}"),
                              mean(variants, f"{PAPER}:quality={default_quality()}:skip=off")),
    }
    for name in methods:
        out[f"uber/specialised:{name}"] = ratio(mean(variants, f"{name}:uber"),
                                                mean(methods, name))
    return out


def _error_vs_time(frame: Scene, options: BenchOptions, progress: Progress) -> dict:
    """Errors at the error resolution, then frame times of the same configs at the bench
    resolution (interleaved within each SSAA level, whose renderers are freed after it)."""
    sparkle_methods = [m for m in options.methods if m != NONE]
    configs: list[QualityConfig] = []
    seen = set()
    if options.study == "quality":
        from .studies import quality_configs
        configs = quality_configs(tuple(options.error_ssaa))
        sparkle_methods = []
    for method in sparkle_methods:
        for config in configs_for(method, tuple(options.error_ssaa)):
            key = repr(sorted(config.as_json(authored_params(frame)).items()))
            if key not in seen:
                seen.add(key)
                configs.append(config)
    ew, eh = options.error_resolution
    use_flip = flip_available()
    references = {c.reference_config() for c in configs}
    progress.plan(len(configs) + len(references) + 1
                  + len(configs) * (_renders_per_frame(options)))
    progress.note("reference images")
    cache = ReferenceCache(frame, ew, eh, options.reference_ssaa, tick=progress.tick)
    with RendererPool(options.light_cutoff, options.light_merge) as pool:
        entries = measure_errors(frame, configs, pool, cache, use_flip, tick=progress.tick)
    progress.tick(1)
    progress.note("timing quality configs")
    w, h = options.resolution
    for ssaa in sorted({c.ssaa for c in configs}):
        group = [(i, c) for i, c in enumerate(configs) if c.ssaa == ssaa]
        with RendererPool(options.light_cutoff, options.light_merge) as pool:
            variants = [TimingVariant(
                f"{i}", pool.get(w, h, ssaa=ssaa, method=c.method, noise=c.renderer_noise),
                prepare=lambda scene, c=c: with_sparkle_params(scene, **c.param_changes()))
                for i, c in group]
            time_variants([frame], variants, options.warmup, options.repeat,
                          tick=progress.tick, settle=options.settle)
            for (i, _), v in zip(group, variants):
                entries[i]["frame_ms_stats"] = frame_time_stats(v.times_ms)
                entries[i]["frame_ms"] = entries[i]["frame_ms_stats"]["median"]
    mark_pareto(entries)
    return {
        "entries": entries,
        "error_resolution": [ew, eh],
        "reference_ssaa": options.reference_ssaa,
        "timing_resolution": [w, h],
        "time_code": frame.time,
        # GL SSAA levels whose sample positions are among the reference's (R = K x odd):
        # their error is float32 against float64 only, not sampling error.
        "shared_sample_ssaa": [k for k in options.error_ssaa
                               if options.reference_ssaa % k == 0
                               and (options.reference_ssaa // k) % 2 == 1],
        "flip": "FLIP (HDR) of the beauty" if use_flip else
                "not measured: the flip-evaluator package is not installed",
    }


def mark_pareto(entries: list[dict]) -> None:
    """Set `pareto` (on the front of all methods) and `pareto_method` (on its method's front)."""
    points = [(e["frame_ms"], e["error"]) for e in entries]
    front = set(pareto_front(points))
    for i, e in enumerate(entries):
        e["pareto"] = i in front
        e["pareto_method"] = False
    for method in {e["method"] for e in entries}:
        idx = [i for i, e in enumerate(entries) if e["method"] == method]
        for k in pareto_front([points[i] for i in idx]):
            entries[idx[k]]["pareto_method"] = True


def _temporal(stage: StageScene, first: Scene, options: BenchOptions, progress: Progress
              ) -> dict:
    count = options.temporal_frames + 1
    start, end = stage.frame_range
    frames: list[Scene] = []
    if end > start:
        later = [stage.frame(start + k) for k in range(1, min(count, int(end - start) + 1))]
        if options.sparkle_all:
            later = [with_default_sparkle(f) for f in later]
        frames = [first] + later
    if len(frames) >= 2 and camera_is_animated(frames):
        source = f"camera animation, time codes {frames[0].time:g} to {frames[-1].time:g}"
    else:
        frames = dolly(first, count)
        source = (f"dolly: the camera backs away by {DOLLY_STEP:.0%} of its distance to the "
                  f"scene centre per frame, {count} frames")
    methods = [m for m in options.methods if m != NONE]
    progress.plan(len(methods) * len(frames))
    progress.note("temporal")
    tw, th = options.temporal_resolution
    with RendererPool(options.light_cutoff, options.light_merge) as pool:
        if options.study == "quality":  # every mode beside the converged paper model
            from .studies import quality_configs
            modes = [c for c in quality_configs(tuple(options.error_ssaa)) if c.ssaa == 1]
            progress.plan(len(modes) * len(frames) - len(methods) * len(frames))
            return measure_temporal(
                frames, source, [(f"{c.method} {c.quality}", c.method, c.param_changes())
                                 for c in modes], pool, tw, th,
                options.temporal_reference_ssaa, tick=progress.tick,
                shared_reference={"quality": "paper"})
        return measure_temporal(frames, source, [(m, m, {}) for m in methods], pool, tw, th,
                                options.temporal_reference_ssaa, tick=progress.tick)


def _methods_study(frame: Scene, options: BenchOptions, progress: Progress) -> dict:
    """The methods study's parts of one scene (usdsparkle/bench/studies.py)."""
    from .studies import cross_reference_study, method_panels
    sparkle_methods = [m for m in options.methods if registry.get(m).sparkles]
    ew, eh = options.error_resolution
    progress.plan(len(options.cross_references) + len(sparkle_methods))
    with RendererPool(options.light_cutoff, options.light_merge) as pool:
        cross = cross_reference_study(frame, sparkle_methods, list(options.cross_references),
                                      ew, eh, options.reference_ssaa, pool, tick=progress.tick)
        w, h = options.resolution
        panels = method_panels(frame, sparkle_methods, w, h, pool)
    return {"cross_reference": cross, "panels": panels}


def _quality_crop(frame: Scene, options: BenchOptions, progress: Progress) -> dict:
    """The quality study's 1:1 crop of the timed view (usdsparkle/bench/studies.py)."""
    from .studies import crop_study, quality_configs, sampled_study, window_grid
    configs = quality_configs(tuple(options.error_ssaa))
    progress.plan(2 * len(configs) + 1 + len(window_grid(options.resolution)))
    progress.note("errors on a 1:1 crop and on windows of the timed view")
    with RendererPool(options.light_cutoff, options.light_merge) as pool:
        crop, panels = crop_study(frame, configs, options.resolution, options.error_resolution,
                                  options.reference_ssaa, pool, tick=progress.tick)
        sampled = sampled_study(frame, configs, options.resolution, options.reference_ssaa,
                                pool, tick=progress.tick)
    return {"quality_crop": crop, "quality_sampled": sampled, "panels": panels}


def bench_scene(path: str, options: BenchOptions, progress: Progress | None = None,
                device: dict | None = None) -> dict:
    """Measure one scene (see the module doc); raises SceneError for an unreadable scene."""
    progress = progress or Progress()
    start = time.perf_counter()
    stage = StageScene(path, purposes=options.purposes, camera=options.camera)
    times = frame_times(stage, options.frames, options.max_frames)
    first = stage.frame(times[0])
    load_ms = (time.perf_counter() - start) * 1000.0
    frames = [first] + [stage.frame(t) for t in times[1:]]
    if options.sparkle_all:
        frames = [with_default_sparkle(f) for f in frames]
        first = frames[0]
    sparkle = has_sparkle(first)
    device = device or device_info()
    progress.note(f"{Path(path).name}: timing")
    with RendererPool(options.light_cutoff, options.light_merge) as pool:
        variants = _timing_variants(pool, options, sparkle)
        progress.plan(len(frames) * len(variants) * (_renders_per_frame(options)))
        time_variants(frames, variants, options.warmup, options.repeat, tick=progress.tick,
                      settle=options.settle)
        result = scene_entry(path, Path(path).stem, first, times, load_ms, options.resolution,
                             {v.name: v for v in variants}, options.methods)
    result["device"] = device["description"]
    result["stats"]["camera"] = stage.camera_path or "<framing camera>"
    result["stats"]["warnings"] = list(dict.fromkeys(stage.warnings))
    result["ratios"] = scene_ratios(result["methods"], result["variants"])
    if not sparkle:
        result["notes"] = ["no material with SparkleMaterialAPI: the sparkle methods draw base "
                           "shading only here, the ratios are not sparkle costs, and the error "
                           "and temporal parts were skipped (--sparkle-all gives every surface "
                           "the paper's sparkle)"]
    if options.sparkle_all:
        result["notes"] = result.get("notes", []) + [
            "--sparkle-all: every surface drawn with the paper's default sparkle params"]
    if sparkle and options.wants_error(path) and options.study == "methods":
        progress.note(f"{Path(path).name}: methods against each other's references")
        result.update(_methods_study(first, options, progress))
    elif sparkle and options.wants_error(path) and any(m != NONE for m in options.methods):
        progress.note(f"{Path(path).name}: error vs time")
        study = _error_vs_time(first, options, progress)
        result["error_vs_time"] = study.pop("entries")
        result["error_study"] = study
        if options.study == "quality":
            result.update(_quality_crop(first, options, progress))
    result["light_culling"] = None
    if options.wants_light_study(path) and len(first.lights) > 1:
        from .lightcull import light_cull_study
        progress.note(f"{Path(path).name}: light culling")
        methods = [m for m in options.methods if m in (NONE, PAPER)] or [NONE]
        result["light_culling"] = light_cull_study(
            first, methods, options.light_study, options.resolution, options.warmup,
            options.repeat, options.settle, tick=progress.tick)
    if sparkle and options.wants_temporal(path) and any(m != NONE for m in options.methods):
        progress.note(f"{Path(path).name}: temporal")
        result["temporal"] = _temporal(stage, first, options, progress)
    return result


def light_pairs(paths: Sequence[str]) -> list[tuple[str, str, str]]:
    """(stem, X_1light path, X_3light path) for every such pair among `paths`."""
    by_name = {Path(p).stem: p for p in paths}
    out = []
    for name, path in by_name.items():
        m = re.fullmatch(r"(.+)_3light", name)
        if m and f"{m.group(1)}_1light" in by_name:
            out.append((m.group(1), by_name[f"{m.group(1)}_1light"], path))
    return out


def paired_light_ratios(paths: Sequence[str], options: BenchOptions,
                        progress: Progress | None = None) -> dict:
    """X_3light / X_1light median frame time per method, with the two scenes timed
    interleaved (1-light A, 3-light B, A, B ...) on their first frame, so that the machine's
    drift between two scenes' runs does not enter the ratio."""
    progress = progress or Progress()
    pairs = light_pairs(paths)
    out: dict = {}
    w, h = options.resolution
    for stem, one_path, three_path in pairs:
        scenes = {}
        for key, path in (("1light", one_path), ("3light", three_path)):
            stage = StageScene(path, purposes=options.purposes, camera=options.camera)
            scene = stage.frame(frame_times(stage, options.frames, 1)[0])
            scenes[key] = with_default_sparkle(scene) if options.sparkle_all else scene
        progress.note(f"{stem}: 3 lights / 1 light")
        progress.plan(2 * len(options.methods) * (_renders_per_frame(options)))
        with RendererPool(options.light_cutoff, options.light_merge) as pool:
            variants = [TimingVariant(f"{method}:{key}",
                                      pool.get(w, h, method=method, tag=key),
                                      prepare=lambda _, s=scene: s)
                        for method in options.methods for key, scene in scenes.items()]
            time_variants([None], variants, options.warmup, options.repeat, tick=progress.tick,
                          settle=options.settle)
        medians = {v.name: float(np.median(v.times_ms)) for v in variants}
        out[stem] = {m: ratio(medians[f"{m}:3light"], medians[f"{m}:1light"])
                     for m in options.methods}
    return out


def targets(scenes: Sequence[dict], lights: dict) -> list[dict]:
    """The issue's target ratios, from plane_1light (first scene when it is absent);
    `lights` from paired_light_ratios."""
    if not scenes:
        return []
    base = next((s for s in scenes if s["name"] == TARGET_SCENE), scenes[0])
    stem = base["name"].rsplit("_1light", 1)[0] if base["name"].endswith("_1light") else None
    values = dict(base["ratios"])
    values["3light/1light"] = (lights.get(stem, {}).get(PAPER) if stem else None)
    out = []
    for key, label, target, paper in TARGETS:
        measured = values.get(key)
        out.append({"key": key, "label": label, "scene": base["name"], "measured": measured,
                    "target": target, "paper": paper,
                    "met": None if measured is None or target is None else measured <= target})
    return out


def bench_scenes(paths: Sequence[str], options: BenchOptions,
                 progress: Progress | None = None) -> dict:
    """Several scenes in one run, with the ratios between them and the targets."""
    device = device_info()
    if options.study == "materialx":  # its scenes are the stages it builds
        from .studies import materialx_study
        scenes = materialx_study(Path(options.assets), options, progress or Progress())
        for scene in scenes:
            scene["device"] = device["description"]
    else:
        scenes = [bench_scene(p, options, progress, device=device) for p in paths]
    lights = paired_light_ratios(paths, options, progress) if options.study == "scenes" else {}
    report = {"device": device["description"], "device_info": device,
              "options": options.as_json(), "command": options.command, "scenes": scenes,
              "light_ratios": lights,
              "targets": targets(scenes, lights) if options.study == "scenes" else []}
    if options.materials:
        from .materials import materials_study
        progress.note(f"{options.materials} materials against 1")
        report["materials"] = materials_study(options.materials, options.materials_resolution,
                                              repeat=options.repeat, settle=options.settle)
    return report

