"""The markdown report of a bench run (docs/benchmarks.md is this, generated)."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from ..core import methods as registry


def generated_at() -> str:
    """The UTC minute a report is made, as its "Generated on" line prints it."""
    import time
    return time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime())


def _ms(v: float | None) -> str:
    return "-" if v is None else (f"{v:.1f}" if v >= 10 else f"{v:.2f}")


def _x(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f}x"


def _num(v: float | None, digits: int = 3) -> str:
    return "-" if v is None else f"{v:.{digits}g}"


def _res(values: Sequence[int] | None) -> str:
    return "x".join(str(v) for v in values) if values else "-"


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return out + [""]


def compile_note(options: dict) -> str:
    """Where the shader compile went: an untimed render before the first timed one paid it,
    unless there was none (`--warmup 0 --settle 0`)."""
    if options.get("warmup", 1) or options.get("settle", 0):
        payer = "warm-up" if options.get("warmup", 1) else "settling"
        return ("Shader compile (preprocess, compile, link of every program of the method) is "
                f"not in the frame times: the {payer} render before the first timed one paid "
                "it. It is listed apart.")
    return ("Shader compile (preprocess, compile, link of every program of the method) and "
            "first-use uploads are **in** the first timed frame of each method: this run had "
            "no warm-up or settling render (`--warmup 0 --settle 0`). Compile is also listed "
            "apart.")


def frame_time_section(scenes: Sequence[dict], options: dict | None = None) -> list[str]:
    lines = ["## Frame time per method", "",
             "Mean, min, max and p95 over every timed frame (the paper's Table IV columns), "
             "interleaved A B A B across methods, each frame bracketed by `ctx.finish()` and "
             "preceded by the settling render(s) of its method (`--settle`).", ""]
    rows = []
    for s in scenes:
        for name, e in {**s["methods"], **s.get("variants", {})}.items():
            f = e["frame_ms"]
            rows.append([s["name"], name, _ms(f["mean"]), _ms(f["min"]), _ms(f["max"]),
                         _ms(f["p95"]), _ms(f["median"]), str(f["samples"]),
                         str(e["variants_compiled"]), _ms(e.get("compile_ms")),
                         _ms(e.get("setup_ms"))])
    lines += [compile_note(options or {}) + " The one-off build of the 3D noise texture "
              "(`noise=texture`) is never in a frame time; it is the setup column.", ""]
    return lines + _table(["scene", "method", "mean ms", "min ms", "max ms", "p95 ms",
                           "median ms", "renders timed", "shader variants", "compile ms",
                           "setup ms"], rows)


def _trips(n: int | None) -> str:
    return "-" if n is None else f"{n / 1e6:.2f}M"


# The light study's goal: the fastest setting within LIGHT_CUTOFF_MAX_ERROR at least this many
# times the uncut flat frame.
LIGHT_SPEEDUP_GOAL = 3.0


def light_culling_section(scenes: Sequence[dict]) -> list[str]:
    """Per scene with a light study: frame time and beauty error of each light cutoff."""
    studied = [s for s in scenes if s.get("light_culling")]
    if not studied:
        return []
    lines = ["## Light culling", "",
             "A light is left out of a draw whose bounds it cannot reach, and per pixel "
             "beyond its reach: the distance where its irradiance falls below the cutoff "
             "times the brightest irradiance a light gives a drawn box's centre "
             "(`usdsparkle/scene/light_reach.py`). Loop `flat`: every light of a draw in one "
             "array, skipped per pixel beyond its reach. Loop `tiled`: a draw reached by many "
             "lights is one pass in which each pixel loops over its screen tile's own list, "
             "where far lights merge into representatives when a group's spread (the rms "
             "distance of its lights from their power-weighted centroid) is at most "
             "`merge` times its distance to the tile's cell, times min(1, (alpha / 0.5)^2) of "
             "the draw's narrowest lobe (GGX alpha), so shiny surfaces merge less "
             "(`usdsparkle/render/light_clusters.py`; list = mean entries per tile). Pass "
             "`deferred` (the renderer's default): the tiled draws without a sparkle write a "
             "G-buffer and one screen pass after the opaque draws runs each visible pixel's "
             "tile loop once (`shaders/deferred_lights.frag.glsl`); `forward`: in each draw's "
             "own pass, where llvmpipe shades a whole fragment block for each of the animated "
             "sample's sub-pixel triangles (deferred = draws shaded so; programs counts the "
             "surface programs, and a frame with deferred draws runs the pass's one more). Each "
             "render is compared with the uncut flat one (cutoff 0) of the same "
             "method, GL against GL at the timing resolution: relative L1 = sum |cut - uncut| "
             "/ sum |uncut| of the beauty RGB. Frame times are medians of interleaved renders, "
             "speed-up = uncut flat / this. Loop trips: the local-light loop iterations summed "
             "over the shaded fragments (counted in one more, untimed render), a cost that "
             "does not depend on the machine's load; fewer = uncut flat / this. Loop `floor`: "
             "the same frame with the scene's local lights left out (its distant and dome "
             "lights kept), timed interleaved with the others: what no culling of local lights "
             "can remove, so its speed-up (uncut flat / floor) bounds every setting's.", ""]
    for s in studied:
        study = s["light_culling"]
        lines += [f"### {s['name']} ({study['lights']} lights, {_res(study['resolution'])}, "
                  f"time code {study['time_code']:g})", ""]
        floors = study.get("floor") or {}
        rows = []
        for method in dict.fromkeys(e["method"] for e in study["entries"]):
            rows += [[e["method"], "tiled" if e.get("tiled") else "flat",
                      (f"deferred ({e['deferred_draws']})" if e.get("deferred") else "forward"),
                      f"{e['cutoff']:g}", "-" if e.get("merge") is None else f"{e['merge']:g}",
                      "-" if not e.get("tiled") else f"{e['tile_mean_lights']:.1f}",
                      str(e["lights_after_culling"]),
                      str(e["programs"]), _trips(e.get("light_iterations")),
                      _x(e.get("iterations_ratio")), _ms(e["frame_ms"]), _x(e["speedup"]),
                      *_error_cells(e)]
                     for e in study["entries"] if e["method"] == method]
            f = floors.get(method)
            if f:
                rows.append([method, "floor", "no local light", "-", "-", "-",
                             str(f["lights_after_culling"]), str(f["programs"]),
                             _trips(f["light_iterations"]), "-", _ms(f["frame_ms"]),
                             _x(f["speedup_bound"]), *_error_cells(f)])
        lines += _table(["method", "loop", "pass", "cutoff", "merge", "list", "light-draw pairs",
                         "programs", "loop trips", "fewer", "frame ms",
                         "speed-up", "rel. L1", "rel. RMSE", "max / peak"], rows)
        from ..render.lights import LIGHT_CUTOFF_MAX_ERROR
        for method in dict.fromkeys(e["method"] for e in study["entries"]):
            best = _fastest_within(study["entries"], method, LIGHT_CUTOFF_MAX_ERROR)
            if best:
                setting = (f"cutoff {best['cutoff']:g}" + (
                    f", merge {best['merge']:g} (tiled, "
                    f"{'deferred' if best.get('deferred') else 'forward'})"
                    if best.get("tiled") else " (flat)"))
                verdict = "met" if best["speedup"] >= LIGHT_SPEEDUP_GOAL else "**not met**"
                lines += [f"{method}: the fastest setting within "
                          f"{100 * LIGHT_CUTOFF_MAX_ERROR:g}% relative L1 is {setting}, "
                          f"{_x(best['speedup'])} the uncut flat frame at "
                          f"{100 * best['relative_l1']:.3f}% ({_x(best.get('iterations_ratio'))} "
                          f"fewer loop trips); the goal (>= {LIGHT_SPEEDUP_GOAL:g}x at <= "
                          f"{100 * LIGHT_CUTOFF_MAX_ERROR:g}%) is {verdict} in this run.", ""]
        lines += _time_goes(study, LIGHT_CUTOFF_MAX_ERROR)
    return lines


def _error_cells(e: dict) -> list[str]:
    """A light-study row's error columns: rel. L1, rel. RMSE, max / peak."""
    return [f"{100 * e['relative_l1']:.3f}%", f"{100 * e['relative_rmse']:.3f}%",
            f"{100 * e['max_relative']:.2f}%"]


def _fastest_within(entries: Sequence[dict], method: str, max_error: float) -> dict | None:
    """`method`'s fastest light setting within `max_error` relative L1, or None."""
    ok = [e for e in entries if e["method"] == method
          and e["relative_l1"] <= max_error and e["speedup"]]
    return max(ok, key=lambda e: e["speedup"]) if ok else None


_PHASE_COLUMNS = (("prepare", "prepare ms"), ("tile_lists", "tile lists ms"),
                  ("draws", "draws ms"), ("deferred", "deferred pass ms"))


def _time_goes(study: dict, max_error: float) -> list[str]:
    """The light study's "where the time goes" table: the phases of the uncut flat frame, of
    each tiled deferred setting and of the floor, and per method what is left to the goal."""
    floors = study.get("floor") or {}
    shown = [e for e in study["entries"] if "phase_ms" in e
             and (e.get("deferred") if e.get("tiled") else e["cutoff"] == 0)]
    if not shown:
        return []
    rows = []
    for method in dict.fromkeys(e["method"] for e in shown):
        for e in (x for x in shown if x["method"] == method):
            setting = ("uncut flat" if not e.get("tiled") else
                       f"{e['cutoff']:g}:{e['merge']:g} deferred")
            rows.append([method, setting, *(_ms(e["phase_ms"][k]) for k, _ in _PHASE_COLUMNS),
                         _ms(e["phase_frame_ms"]), _ms(e["frame_ms"]), _x(e["speedup"])])
        f = floors.get(method)
        if f and "phase_ms" in f:
            rows.append([method, "floor", *(_ms(f["phase_ms"][k]) for k, _ in _PHASE_COLUMNS),
                         _ms(f["phase_frame_ms"]), _ms(f["frame_ms"]), _x(f["speedup_bound"])])
    lines = ["#### Where the time goes", "",
             "Each renderer's phases, timed apart after the timed renders (render/phases.py: "
             "a ctx.finish() between phases, so a phased frame is a little slower than a timed "
             f"one; medians of {study.get('phase_renders', 'a few')} phased renders each, "
             "after a settling one): prepare = the CPU preparation "
             "(`Renderer._prepare`: variants, culled lights, instance uploads), tile lists = "
             "`Renderer._tile_lists` (CPU + upload), draws = every draw call (the G-pass of "
             "the deferred draws included), deferred pass = the screen pass of their tile "
             "lights; phased frame = the median whole phased frame, frame ms = the timed "
             "median of the table above.", ""]
    lines += _table(["method", "setting (cutoff:merge)", *(h for _, h in _PHASE_COLUMNS), "phased frame ms",
                     "frame ms", "speed-up"], rows)
    for method, f in floors.items():
        uncut = next((e for e in study["entries"] if e["method"] == method
                      and not e.get("tiled") and e["cutoff"] == 0), None)
        if uncut is None or not f.get("frame_ms"):
            continue
        best = _fastest_within(study["entries"], method, max_error)
        text = (f"{method}: the floor takes {_ms(f['frame_ms'])} ms, so no light setting can "
                f"run this frame more than {_x(f['speedup_bound'])} faster than uncut flat "
                f"({_ms(uncut['frame_ms'])} ms); {LIGHT_SPEEDUP_GOAL:g}x needs "
                f"{_ms(uncut['frame_ms'] / LIGHT_SPEEDUP_GOAL)} ms")
        if best:
            gap = best["frame_ms"] - uncut["frame_ms"] / LIGHT_SPEEDUP_GOAL
            text += (f", the fastest setting within {100 * max_error:g}% takes "
                     f"{_ms(best['frame_ms'])} ms ("
                     + (f"{_ms(gap)} ms more" if gap > 0 else f"{_ms(-gap)} ms less") + ")")
        lines += [text + ".", ""]
    return lines


def materials_section(report: dict) -> list[str]:
    """The N-material stage against the 1-material stage (usdsparkle.bench.materials)."""
    m = report.get("materials")
    if not m:
        return []
    many, one = m["stages"]["many"], m["stages"]["one"]
    lines = ["## Many materials", "",
             f"A generated stage of {m['count']} quads, each with its own sparkle material "
             f"({m['distinct_scales']} distinct scales, so as many expected-value tables; "
             "distinct seeds, colours, intensities), against the same stage with all quads "
             f"bound to one material, at {_res(m['resolution'])}. Cold: a fresh renderer with "
             "the table caches emptied (median of "
             f"{len(many['cold_frame_ms'])}); compile (preprocess, compile, link) is measured "
             "apart. Warm: median of "
             f"{len(many['warm_ms'])} interleaved frames of one renderer per stage.", ""]
    rows = [[name, str(e["materials"]), str(e["draw_calls"]), str(e["programs"]),
             _ms(e["cold_median_ms"]), _ms(e["compile_median_ms"]),
             _ms(e["cold_less_compile_median_ms"]), _ms(e["warm_median_ms"])]
            for name, e in ((f"{m['count']} materials", many), ("1 material", one))]
    lines += _table(["stage", "materials", "draw calls", "programs", "cold frame ms",
                     "compile ms", "cold less compile ms", "warm frame ms"], rows)
    verdict = "holds" if m["within_claim"] else "does not hold"
    lines += [f"Ratio {m['count']} / 1: cold less compile {_x(m['ratio_cold_less_compile'])}, "
              f"warm {_x(m['ratio_warm'])}. The claim (cold frame of {m['count']} materials "
              f"<= 2 x the 1-material frame + its compile) {verdict} in this run.", ""]
    return lines


PAPER_OBJECTS = ("plane", "cube", "sphere", "model")


def paper_tables_section(scenes: Sequence[dict]) -> list[str]:
    """The paper's Tables II and III (mean frame ms, a row per method, a column per object,
    one and three lights) and Table IV (mean, max, min on the animated scene), from the
    scenes named like samples/paper/*: whatever of them this run measured."""
    by_name = {s["name"]: s for s in scenes}
    lines: list[str] = []
    for lights, table in (("1light", "II"), ("3light", "III")):
        present = [o for o in PAPER_OBJECTS if f"{o}_{lights}" in by_name]
        if not present:
            continue
        methods = list(dict.fromkeys(m for o in present
                                     for m in by_name[f"{o}_{lights}"]["methods"]))
        rows = [[m] + [_ms(by_name[f"{o}_{lights}"]["methods"].get(m, {})
                           .get("frame_ms", {}).get("mean")) for o in present]
                for m in methods]
        count = "one point light" if lights == "1light" else "three point lights"
        lines += [f"### Table {table} layout: mean frame ms, {count}", ""]
        lines += _table(["method"] + present, rows)
    animated = by_name.get("animated")
    if animated is not None:
        rows = [[m, _ms(e["frame_ms"]["mean"]), _ms(e["frame_ms"]["max"]),
                 _ms(e["frame_ms"]["min"])] for m, e in animated["methods"].items()]
        rows += [[name, _ms(e["frame_ms"]["mean"]), _ms(e["frame_ms"]["max"]),
                  _ms(e["frame_ms"]["min"])] for name, e in animated.get("variants", {}).items()]
        lines += ["### Table IV layout: the animated scene, frame ms", ""]
        lines += _table(["method", "average", "max", "min"], rows)
    if lines:
        lines = ["## The paper's tables", "",
                 "The layout of the paper's Tables II-IV, from the frame times below (same "
                 "run, same machine).", ""] + lines
    return lines


def stats_section(scenes: Sequence[dict]) -> list[str]:
    rows = []
    for s in scenes:
        st = s["stats"]
        rows.append([s["name"], f"{st['triangles']:,}", str(st["draw_calls"]), str(st["lights"]),
                     str(st["lights_after_culling"]), str(st["sparkle_materials"]),
                     _ms(s["load_ms"]), str(len(s["frames"]))])
    return ["## Scenes", ""] + _table(
        ["scene", "triangles", "draw calls", "lights", "lights after culling (sum over draws)",
         "sparkle materials", "load ms", "frames"], rows)


def targets_section(report: dict) -> list[str]:
    rows = []
    for t in report.get("targets", []):
        met = "-" if t["met"] is None else ("yes" if t["met"] else "**no**")
        rows.append([t["label"], t["scene"], _x(t["measured"]),
                     "-" if t["target"] is None else f"<= {t['target']}",
                     "-" if t["paper"] is None else f"{t['paper']}", met])
    lines = ["## Targets", "",
             "Ratios of median frame times, each from renders interleaved in one timing loop "
             "(3 lights / 1 light: the two scenes timed against each other on their first "
             "frame). The paper's figures are whole frames on a GPU.", ""]
    lines += _table(["ratio", "scene", "measured", "target", "paper", "met"], rows)
    light = report.get("light_ratios") or {}
    if light:
        methods = sorted({m for v in light.values() for m in v})
        lines += ["3 lights / 1 light (the pair timed interleaved), per scene and method:", ""]
        lines += _table(["scene"] + methods,
                        [[name] + [_x(v.get(m)) for m in methods] for name, v in light.items()])
    rows = []
    paper, wang, none = registry.PAPER.name, registry.WANG.name, registry.NONE.name
    for s in report["scenes"]:
        r = s["ratios"]
        rows.append([s["name"], _x(r.get(f"{paper}/{wang}")), _x(r.get(f"{paper}/{none}")),
                     _x(r.get("noise_on/noise_off")), _x(r.get("noise_texture/noise_runtime")),
                     _x(r.get("uber/specialised"))])
    lines += ["The same ratios on every scene:", ""]
    lines += _table(["scene", f"{paper} / {wang}", f"{paper} / {none}",
                     "noise on / off", "texture / runtime noise", "uber / specialised"], rows)
    return lines


def error_section(scenes: Sequence[dict], plot: str | None) -> list[str]:
    measured = [s for s in scenes if s.get("error_vs_time")]
    lines = ["## Error against run time", ""]
    if not measured:
        return lines + ["Not measured in this run.", ""]
    study = measured[0]["error_study"]
    lines += [
        f"Errors are measured at **{_res(study['error_resolution'])}** (GL rendered at that "
        f"resolution with the config's SSAA) against the converged float64 reference of the "
        f"same method and params ({study['reference_ssaa']} x {study['reference_ssaa']} "
        f"stratified samples per pixel, box filtered, `usdsparkle.reference`): relative RMSE "
        f"of the sparkle AOV. Frame times of the same configs are taken at "
        f"**{_res(study['timing_resolution'])}** (median of the timed renders). FLIP: {study['flip']}. Noise `off` is "
        f"jitter 0 (its reference too); noise `texture` is measured against the reference of "
        f"the same texture noise. Filled markers: the Pareto front of all methods.", ""]
    lines += ["Each method is measured against its own converged reference, so the front "
              "compares how cheaply each method gets close to its own converged look, not "
              "which look is right.", ""]
    if study.get("shared_sample_ssaa"):
        lines += [f"Caution: SSAA {study['shared_sample_ssaa']} shares its sample positions "
                  "with the reference; its error there is float32 against float64 only.", ""]
    if plot:
        lines += [f"![error against frame time]({plot})", ""]
    for s in measured:
        lines += [f"### {s['name']}: Pareto front", ""]
        rows = [[e["method"], e["label"], _ms(e["frame_ms"]), _num(e["error"]),
                 _num(e.get("flip"))]
                for e in sorted(s["error_vs_time"], key=lambda e: e["frame_ms"]) if e["pareto"]]
        lines += _table(["method", "config", "frame ms", "relative RMSE", "FLIP"], rows)
        lines += ["<details><summary>every config</summary>", ""]
        rows = [[e["method"], e["label"], _ms(e["frame_ms"]), _num(e["error"]),
                 _num(e.get("flip")), "yes" if e["pareto_method"] else ""]
                for e in sorted(s["error_vs_time"], key=lambda e: (e["method"], e["frame_ms"]))]
        lines += _table(["method", "config", "frame ms", "relative RMSE", "FLIP",
                         "on its method's front"], rows)
        lines += ["</details>", ""]
    return lines


def temporal_section(scenes: Sequence[dict]) -> list[str]:
    measured = [s for s in scenes if s.get("temporal")]
    lines = ["## Temporal stability", ""]
    if not measured:
        return lines + ["Not measured in this run.", ""]
    lines += [
        "Flicker = mean over frame pairs of the mean |frame(t+1) - frame(t)| of the sparkle "
        "AOV (linear radiance; relative = divided by the mean sparkle level). GL at SSAA 1 "
        "beside the float64 reference of the same frames. LOD pops: on the pixels that change "
        "eq 2 level at some frame pair (and stay covered), their mean change in the pairs "
        "where the level changed against the pairs where it stayed (each pixel its own "
        "control); and the largest frame pair's mean change against the median pair's.", ""]
    rows = []
    for s in measured:
        t = s["temporal"]
        for method, m in t["methods"].items():
            for side in ("gl", "reference"):
                f = m[side]
                rows.append([s["name"], method, "GL" if side == "gl" else
                             f"reference ({t['reference_ssaa']}x{t['reference_ssaa']} spp)",
                             _num(f["flicker"]), _num(f["relative_flicker"]),
                             _num(f["lod_changed_change"]), _num(f["lod_steady_change"]),
                             _x(f["lod_pop_ratio"]), _x(f["largest_over_median"])])
    lines += _table(["scene", "method", "images", "flicker", "relative flicker",
                     "change at a level change", "change otherwise", "LOD pop ratio",
                     "largest / median pair"], rows)
    for s in measured:
        t = s["temporal"]
        lines.append(f"- {s['name']}: {t['source']}; {t['frames']} frames at "
                     f"{_res(t['resolution'])}.")
    return lines + [""]


def cross_reference_section(scenes: Sequence[dict], plot: str | None) -> list[str]:
    """The methods study: each method's error against other methods' converged references."""
    studied = [s for s in scenes if s.get("cross_reference")]
    if not studied:
        return []
    first = studied[0]["cross_reference"]
    refs = first["references"]
    lines = ["## Methods against each other's references", "",
             f"Relative RMSE (`usdsparkle.core.metrics.relative_rmse`) of each method's GL "
             f"sparkle AOV (SSAA 1, {_res(first['resolution'])}) against the converged float64 "
             f"reference ({first['reference_ssaa']} x {first['reference_ssaa']} samples per "
             "pixel) of each reference method; frame ms is the method's median frame time "
             "at the timing resolution in this run. Different methods are different models, "
             "so a GL image is closest to its own method's reference.", ""]
    rows = []
    for s in studied:
        for e in s["cross_reference"]["entries"]:
            ms = s["methods"].get(e["method"], {}).get("frame_ms", {}).get("median")
            rows.append([s["name"], e["method"], _ms(ms)] + [_num(e["errors"][r]) for r in refs])
    lines += _table(["scene", "method", "frame ms"] + [f"vs {r} reference" for r in refs], rows)
    if plot:
        lines += [f"![every method side by side]({plot})", "",
                  "The figure: the beauty of each method at the timing resolution with 2x2 "
                  "supersampling, one row per scene above.", ""]
    return lines


def quality_section(scenes: Sequence[dict], plot: str | None) -> list[str]:
    """The quality study: per mode, frame time, errors (whole view, 1:1 crop), temporal."""
    studied = [s for s in scenes if s.get("quality_crop")]
    temporal = [s for s in scenes if s.get("temporal")]
    lines = ["## Quality modes", ""]
    for s in studied:
        study, crop = s["error_study"], s["quality_crop"]
        entries = s["error_vs_time"]
        base = next((e["frame_ms"] for e in entries if e["label"] == "ssaa 1, quality paper"),
                    None)
        crop_error = {e["label"]: e["error"] for e in crop["entries"]}
        sampled = s.get("quality_sampled") or {"entries": [], "windows": 0}
        sampled_error = {e["label"]: e["error"] for e in sampled["entries"]}
        lines += [f"### {s['name']}", "",
                  f"Relative RMSE of the sparkle AOV against the converged float64 reference "
                  f"of the paper mode ({study['reference_ssaa']} x {study['reference_ssaa']} "
                  f"samples per pixel) on the whole view at {_res(study['error_resolution'])} "
                  f"and on the 1:1 crop {_res(crop['window'][2:])} at the centre of the "
                  f"{_res(crop['view'])} view"
                  + (f", and on {sampled['windows']} windows of {sampled['window']} x "
                     f"{sampled['window']} pixels spread over the timed "
                     f"{_res(sampled['view'])} view ({sampled['pixels']} pixels, SSAA-1 "
                     f"modes)" if sampled["entries"] else "")
                  + f"; frame ms: median at "
                  f"{_res(study['timing_resolution'])}, ratio to the paper mode at SSAA 1.", ""]
        rows = [[e["label"], _ms(e["frame_ms"]), _x(None if base is None else e["frame_ms"] / base),
                 _num(e["error"]), _num(crop_error.get(e["label"])),
                 _num(sampled_error.get(e["label"])),
                 "yes" if e["pareto"] else ""] for e in entries]
        lines += _table(["config", "frame ms", "time ratio", "rel. RMSE (view)",
                         "rel. RMSE (crop)", "rel. RMSE (timed view, sampled)", "Pareto front"],
                        rows)
    for s in temporal:
        t = s["temporal"]
        lines += [f"Temporal, {s['name']}: {t['source']}; {t['frames']} frames at "
                  f"{_res(t['resolution'])}; the converged sequence is the float64 reference "
                  f"of the paper mode at {t['reference_ssaa']} x {t['reference_ssaa']}.", ""]
        rows = [[name, _num(m["gl"]["relative_flicker"]), _num(m["gl"]["largest_jump"]),
                 _num(m["gl"]["lod_changed_change"]), _x(m["gl"]["lod_pop_ratio"])]
                for name, m in t["methods"].items()]
        ref = next(iter(t["methods"].values()))["reference"] if t["methods"] else None
        if ref:
            rows.append(["converged", _num(ref["relative_flicker"]), _num(ref["largest_jump"]),
                         _num(ref["lod_changed_change"]), _x(ref["lod_pop_ratio"])])
        lines += _table(["mode", "relative flicker", "largest pair change",
                         "change at a level change", "LOD pop ratio"], rows)
    if plot:
        lines += [f"![error against time, and the crops]({plot})", ""]
    return lines


def materialx_section(scenes: Sequence[dict], plot: str | None) -> list[str]:
    """The materialx study: MaterialX programs against the UsdPreviewSurface mapping, and a
    textured dome against an untextured one (usdsparkle/bench/studies.py)."""
    studied = [s for s in scenes if s.get("materialx")]
    if not studied:
        return []

    def median(scene, arm):
        return scene["methods"][arm]["frame_ms"]["median"]

    lines = ["## MaterialX against UsdPreviewSurface", "",
             "Each scene drawn with its MaterialX program (MaterialXGenGlsl) and with the same "
             "material through its UsdPreviewSurface mapping (`Renderer(materialx=False)`), "
             "every configuration in the one interleaved timing loop (median frame ms; "
             "compile apart, in the frame-time table). Plastic is UsdPreviewSurface's "
             "MaterialX node, the same material as the project's UsdPreviewSurface; "
             "BrassTiled is a standard_surface, whose mapping is approximate. Relative RMSE "
             "(`core.metrics.relative_rmse`): the MaterialX beauty against the "
             "UsdPreviewSurface one at the timing resolution, how far the two drawings of "
             "the material differ (not an error against a reference).", ""]
    rows = [[s["name"], _ms(median(s, "materialx")), _ms(median(s, "usdpreviewsurface")),
             _x(median(s, "materialx") / median(s, "usdpreviewsurface")),
             _num(s["materialx"]["relative_rmse"])] for s in studied]
    lines += _table(["scene", "MaterialX program ms", "UsdPreviewSurface ms", "ratio",
                     "rel. RMSE"], rows)
    domes = {s["materialx"]["dome"]: s for s in studied if s["materialx"]["dome"]}
    if {"uniform", "textured"} <= set(domes):
        uniform, textured = domes["uniform"], domes["textured"]
        lines += ["A textured DomeLight (image-based lighting: prefiltered radiance and "
                  "irradiance maps of a procedural 512x256 sky) against an untextured one, on "
                  "the Plastic teapot; the maps are computed once per texture file "
                  f"({_ms(textured['materialx']['prefilter_ms'])} ms here, numpy) and "
                  "cached.", ""]
        rows = [[label, _ms(median(uniform, arm)), _ms(median(textured, arm)),
                 _x(median(textured, arm) / median(uniform, arm))]
                for arm, label in (("materialx", "MaterialX program"),
                                   ("usdpreviewsurface", "UsdPreviewSurface"))]
        lines += _table(["shading", "uniform dome ms", "textured dome ms", "ratio"], rows)
    if plot:
        lines += [f"![the MaterialXTest teapot: usdsparkle, the authors' screenshot, with a "
                  f"sparkle material]({plot})", ""]
    return lines


def markdown_report(report: dict, plot: str | None = None, title: str = "Benchmarks") -> str:
    """The whole report as markdown. `plot`: the figure's path relative to the markdown."""
    scenes = report["scenes"]
    options = report.get("options", {})
    res = _res(options.get("resolution"))
    if options.get("study", "scenes") != "scenes" and title == "Benchmarks":
        title = f"Benchmarks: the {options['study']} study"
    lines = [f"# {title}", "",
             "Generated by `usdsparkle bench`; do not edit by hand. Regenerate with:", "",
             "```sh", report.get("command") or "usdsparkle bench ...", "```", "",
             "(`--help` lists every option; FLIP figures need the optional extra "
             "`pip install usdsparkle[bench]`, which brings `flip-evaluator`. The JSON written "
             "with `--json` holds every number below.)", "",
             f"**Machine:** {report['device']}.", "",
             f"Frame times at **{res}** (warm-up {options.get('warmup')}, "
             f"{options.get('repeat')} timed renders per method and frame, each after "
             f"{options.get('settle', 0)} untimed render(s) of the same method, at most "
             f"{options.get('max_frames') or 'all'} frames per scene). Times on a software "
             "rasteriser are CPU times of the whole pipeline, not GPU times: compare ratios, "
             "not milliseconds, with the paper.", ""]
    lines += stats_section(scenes)
    lines += paper_tables_section(scenes)
    if options.get("study") == "quality":
        lines += quality_section(scenes, plot)
    lines += frame_time_section(scenes, options)
    if options.get("study", "scenes") == "scenes":
        lines += targets_section(report)
    lines += cross_reference_section(scenes, plot)
    lines += materialx_section(scenes, plot)
    if options.get("study") != "materialx":
        if options.get("study") != "methods":
            lines += error_section(scenes, plot if options.get("study", "scenes") == "scenes"
                                   else None)
        lines += temporal_section(scenes)
    lines += light_culling_section(scenes)
    lines += materials_section(report)
    notes = [f"- {s['name']}: {n}" for s in scenes for n in s.get("notes", [])]
    if notes:
        lines += ["## Notes", ""] + notes + [""]
    return "\n".join(lines).rstrip() + "\n"


def relative_link(target: Path, markdown: Path) -> str:
    """`target` as a link relative to the markdown file's folder."""
    import os
    return Path(os.path.relpath(target.resolve(), markdown.resolve().parent)).as_posix()
