"""`usdsparkle bench`: frame times per sparkle method, error against run time, temporal
stability, as JSON, a markdown report and a figure."""
from __future__ import annotations

import json
import shlex
import sys
from pathlib import Path

import click

from usdsparkle.bench.options import DEFAULT_CROSS_REFERENCES, SHADER_CACHES, STUDIES
from usdsparkle.core import methods as registry
from usdsparkle.core.params import METHODS

from .errors import InputError, ProblemsFound, checked
from .outputs import ensure_parent
from .render import parse_frames, parse_resolution

DEFAULT_METHODS = tuple(m.name for m in registry.all_methods() if m.bench_default)


def parse_methods(text: str, option: str = "--methods") -> tuple[str, ...]:
    methods = tuple(dict.fromkeys(m.strip() for m in text.split(",") if m.strip()))
    unknown = [m for m in methods if m not in METHODS]
    if unknown or not methods:
        raise InputError(f"{option} {text!r}: unknown method(s) {', '.join(unknown) or '(none)'}"
                         f"; choose from {', '.join(METHODS)}")
    return methods


def parse_int_list(text: str, option: str, low: int, high: int, example: str
                   ) -> tuple[int, ...]:
    """Comma-separated integers in [low, high], sorted, each once (--error-ssaa, --workers)."""
    try:
        values = tuple(sorted({int(v) for v in text.split(",") if v.strip()}))
    except ValueError:
        values = ()
    if not values or any(not low <= v <= high for v in values):
        raise InputError(f"{option} {text!r}: expected comma-separated integers {low}..{high}, "
                         f"e.g. {example}")
    return values


def parse_cutoffs(text: str) -> tuple:
    """--light-study: CUTOFF (the flat loop) or CUTOFF:MERGE (tiled light lists) items."""
    from usdsparkle.render.light_clusters import merge_problem
    from usdsparkle.render.lights import light_cutoff_problem
    values: list = []
    try:
        for item in (v.strip() for v in text.split(",")):
            if item:
                cutoff, _, merge = item.partition(":")
                values.append(float(cutoff) if not merge else (float(cutoff), float(merge)))
    except ValueError:
        values = [-1.0]
    if any(light_cutoff_problem(v if not isinstance(v, tuple) else v[0])
           or (isinstance(v, tuple) and merge_problem(v[1])) for v in values):
        raise InputError(f"--light-study {text!r}: expected comma-separated fractions in [0, 1), "
                         "each alone (flat light loop) or as CUTOFF:MERGE (tiled light lists, "
                         "merge ratio in [0, 1)), e.g. 0.001,0.001:0.2")
    return tuple(values)


def _patterns(text: str) -> tuple[str, ...]:
    return tuple(p.strip() for p in text.split(",") if p.strip()) or ("*",)


class _BarProgress:
    """Progress hooks on a click progress bar (stderr, only on a terminal)."""

    def __init__(self, enabled: bool):
        self.enabled = enabled
        self.bar = None
        self.planned = 0

    def __enter__(self):
        if self.enabled:
            self.bar = click.progressbar(length=1, label="bench", file=sys.stderr,
                                         show_pos=True, show_eta=False)
            self.bar.__enter__()
        return self

    def __exit__(self, *exc):
        if self.bar is not None:
            self.bar.__exit__(*exc)

    def plan(self, n: int) -> None:
        self.planned += n
        if self.bar is not None:
            self.bar.length = max(self.planned, 1)

    def tick(self, n: int = 1) -> None:
        if self.bar is not None:
            self.bar.update(n)

    def note(self, text: str) -> None:
        if self.bar is not None:
            self.bar.label = text


def _default_methods() -> str:
    return ",".join(m for m in DEFAULT_METHODS if m in METHODS)


@click.command("bench")
@click.argument("scenes", nargs=-1, type=click.Path(dir_okay=False))
@click.option("--frames", "frame_spec", help="FrameSpec of the frames to time, e.g. 1:24 "
              "(default: the stage's whole range).")
@click.option("--max-frames", type=click.IntRange(1), help="Thin each scene's frames evenly "
              "to at most this many.")
@click.option("--resolution", help="WIDTHxHEIGHT of the timed frames (default 960x540; "
              "--study contact-sheet: of each tile, default 128x96).")
@click.option("--study", type=click.Choice(STUDIES), default="scenes", show_default=True,
              help="scenes: the default bench. methods: every method's frame time per scene, "
              "each method's error against other methods' converged references "
              "(--cross-references) and a side-by-side figure (--plot). quality: the multigrid "
              "quality modes (and paper at the other --error-ssaa levels) against the converged "
              "paper reference, on the view and on a 1:1 crop of the timed view, their frame "
              "times and temporal change, and a figure with the crops (--plot). materialx: "
              "the usd-wg MaterialXTest teapot (--assets, no SCENES) drawn with its MaterialX "
              "programs against their UsdPreviewSurface mapping, a textured DomeLight against "
              "an untextured one, and the figure beside the authors' screenshots (--plot). "
              "farm: frames per second of `usdsparkle render` of one SCENE's --frames, "
              "serial and on Dask LocalClusters (--workers), with Mesa's shader cache off "
              "and on (--shader-cache), --repeat runs each, interleaved. contact-sheet: "
              "every USD file under --assets (no SCENES) drawn as `usdsparkle render` opens "
              "it into one sheet (--plot), the black renders counted and explained, "
              "compared file by file with an earlier run's --json (--before). viewer: "
              "`usdsparkle view SCENE --script FILE --stats` run --repeat times in a real "
              "window (the current DISPLAY, else xvfb-run), the viewer's frame figures per "
              "run (--screenshot: the last run also writes the window).")
@click.option("--workers", "workers_text", default="1,2", show_default=True,
              help="--study farm: comma-separated Dask LocalCluster sizes.")
@click.option("--shader-cache", "cache_text", default=",".join(SHADER_CACHES),
              show_default=True, help="--study farm: comma-separated Mesa shader cache "
              "settings: off (MESA_SHADER_CACHE_DISABLE=true, every process compiles), on.")
@click.option("--assets", "assets", default="../shared/assets/usd-wg", show_default=True,
              type=click.Path(file_okay=False), help="--study materialx: the usd-wg assets "
              "folder (test_assets/MaterialXTest/basicTextured.usda in it); --study "
              "contact-sheet: the folder whose USD files are drawn.")
@click.option("--script", "script_path", type=click.Path(dir_okay=False),
              help="--study viewer: the `usdsparkle view --script` steps of every run "
              "(docs/viewer.md; no save step).")
@click.option("--screenshot", "screenshot_path", type=click.Path(dir_okay=False),
              help="--study viewer: write the whole window, panel included, as PNG at the end "
              "of the last run's script.")
@click.option("--before", "before_path", type=click.Path(dir_okay=False),
              help="--study contact-sheet: an earlier run's --json to compare with.")
@click.option("--methods", "methods_text", default=None,
              help="Comma-separated sparkle methods to compare (default: "
              f"{_default_methods()}; with --study methods every method; with --study "
              f"quality {registry.PAPER.name}).")
@click.option("--cross-references", "cross_text", default=",".join(DEFAULT_CROSS_REFERENCES),
              show_default=True, help="--study methods: the methods whose converged references "
              "every method is measured against.")
@click.option("--warmup", type=click.IntRange(0), default=1, show_default=True,
              help="Untimed renders per method before each frame is timed.")
@click.option("--repeat", type=click.IntRange(1), default=3, show_default=True,
              help="Timed renders per method and frame (--study farm: runs per "
              "configuration; --study viewer: runs of the window).")
@click.option("--settle", type=click.IntRange(0), default=1, show_default=True,
              help="Untimed renders of the same method right before each timed one, so a "
              "program the driver evicted while others ran recompiles untimed (Mesa "
              "llvmpipe's JIT cache); 0: plain interleaving.")
@click.option("--uber", is_flag=True, help="Also time the one everything-on uber shader with "
              "runtime branches, to show what specialisation buys.")
@click.option("--error/--no-error", "error", default=True, show_default=True,
              help="Measure error against run time (float64 reference).")
@click.option("--error-resolution", default="128x72", show_default=True,
              help="WIDTHxHEIGHT where errors are measured against the reference.")
@click.option("--reference-ssaa", type=click.IntRange(1, 32), default=8, show_default=True,
              help="Samples per pixel (K x K) of the converged reference.")
@click.option("--error-ssaa", default="1,2,4", show_default=True,
              help="SSAA levels of the quality configs.")
@click.option("--error-scenes", default="*", show_default=True,
              help="Comma-separated file-name patterns: scenes that get the error study.")
@click.option("--temporal/--no-temporal", "temporal", default=True, show_default=True,
              help="Measure flicker and LOD pops over a moving camera.")
@click.option("--temporal-frames", type=click.IntRange(1), default=8, show_default=True,
              help="Frame pairs of the temporal measure.")
@click.option("--temporal-resolution", default="96x54", show_default=True,
              help="WIDTHxHEIGHT of the temporal measure.")
@click.option("--temporal-reference-ssaa", type=click.IntRange(1, 32), default=4,
              show_default=True, help="Samples per pixel (K x K) of the temporal reference.")
@click.option("--temporal-scenes", default="*", show_default=True,
              help="Comma-separated file-name patterns: scenes that get the temporal measure.")
@click.option("--camera", help="Camera prim path or name (default: the primary camera).")
@click.option("--sparkle-all", is_flag=True, help="Give every surface the paper's default "
              "sparkle (for assets authored without SparkleMaterialAPI).")
@click.option("--materials", type=click.IntRange(0), default=0, show_default=True,
              help="Also time a generated stage of this many distinct sparkle materials "
              "against the same stage with one material, shader compile apart (0: off).")
@click.option("--materials-resolution", default="480x270", show_default=True,
              help="WIDTHxHEIGHT of the --materials study.")
@click.option("--light-cutoff", type=float, default=None,
              help="Light culling of every renderer: a light is left out where its irradiance "
              "is below this fraction of the brightest light's (0: no culling; default: "
              "the renderer's, docs/benchmarks.md).")
@click.option("--light-merge", type=float, default=None,
              help="Merge ratio of every renderer's tiled light lists (0: no merging; "
              "default: the renderer's, docs/benchmarks.md).")
@click.option("--light-study", "light_study_text", default="",
              help="Comma-separated light settings to time and measure against the uncut "
              "render (beauty error): a cutoff (the flat light loop) or CUTOFF:MERGE (the "
              "tiled light lists with that merge ratio), e.g. 0.001,0:0,0.001:0.2; "
              "empty: no study.")
@click.option("--light-scenes", default="*", show_default=True,
              help="Comma-separated file-name patterns: scenes that get the light study.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False),
              help="Write the results as JSON.")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False),
              help="Write the error-against-time figure (PNG).")
@click.option("--markdown", "markdown_path", type=click.Path(dir_okay=False),
              help="Write the markdown report.")
@click.option("--mkdir", is_flag=True,
              help="Create the folders of --json, --plot and --markdown when they do not exist.")
def bench(scenes, frame_spec, max_frames, resolution, study, workers_text, cache_text, assets,
          script_path, screenshot_path, before_path, methods_text, cross_text, warmup, repeat,
          settle, uber,
          error, error_resolution, reference_ssaa, error_ssaa, error_scenes, temporal, temporal_frames,
          temporal_resolution, temporal_reference_ssaa, temporal_scenes, camera, sparkle_all, materials,
          materials_resolution, light_cutoff, light_merge, light_study_text, light_scenes, json_path, plot_path,
          markdown_path, mkdir) -> None:
    """Benchmark the sparkle methods on one or more USD SCENES.

    Times every frame per method (interleaved A B A B), measures each quality config's error
    against the converged float64 reference (at --error-resolution) and the flicker over a
    moving camera, and prints a summary. --json, --markdown and --plot write the results.

    Exit codes: 0 ok, 1 a render failed or an output could not be written, 2 bad usage or
    an unreadable scene.
    """
    from usdsparkle.bench import BenchOptions
    from usdsparkle.render.light_clusters import merge_problem
    from usdsparkle.render.lights import light_cutoff_problem

    if study == "contact-sheet":
        return _contact_sheet(assets, scenes, parse_resolution(resolution or "128x96"),
                              before_path, json_path, plot_path, markdown_path, mkdir)
    resolution = resolution or "960x540"
    if study == "viewer":
        return _viewer(scenes, parse_resolution(resolution), repeat, script_path,
                       screenshot_path, json_path, markdown_path, mkdir)
    if study == "farm":
        return _farm(scenes, frame_spec, parse_resolution(resolution), repeat,
                     parse_int_list(workers_text, "--workers", 1, 64, "1,2"),
                     _caches(cache_text), json_path, markdown_path, mkdir)
    if methods_text is None:
        methods_text = {"methods": ",".join(METHODS),
                        "quality": registry.PAPER.name}.get(study, _default_methods())
    options = BenchOptions(
        resolution=parse_resolution(resolution), methods=parse_methods(methods_text),
        study=study, cross_references=parse_methods(cross_text, "--cross-references"),
        frames=parse_frames(frame_spec) if frame_spec else None, max_frames=max_frames,
        warmup=warmup, repeat=repeat, settle=settle, uber=uber, error=error,
        error_resolution=parse_resolution(error_resolution), reference_ssaa=reference_ssaa,
        error_ssaa=parse_int_list(error_ssaa, "--error-ssaa", 1, 8, "1,2,4"), error_scenes=_patterns(error_scenes),
        temporal=temporal, temporal_frames=temporal_frames,
        temporal_resolution=parse_resolution(temporal_resolution),
        temporal_reference_ssaa=temporal_reference_ssaa,
        temporal_scenes=_patterns(temporal_scenes), camera=camera, sparkle_all=sparkle_all,
        materials=materials, materials_resolution=parse_resolution(materials_resolution),
        light_cutoff=checked(light_cutoff, "--light-cutoff", light_cutoff_problem),
        light_merge=checked(light_merge, "--light-merge", merge_problem),
        light_study=parse_cutoffs(light_study_text), light_scenes=_patterns(light_scenes),
        assets=assets, command=_command_line(tuple(scenes)))
    if study == "materialx":
        _check_materialx_assets(assets, scenes)
    elif not scenes and not materials:
        raise InputError("no SCENES given (and no --materials study): nothing to benchmark")
    if error and reference_ssaa <= max(options.error_ssaa):
        raise InputError(f"--reference-ssaa {reference_ssaa}: must exceed every --error-ssaa "
                         f"level ({max(options.error_ssaa)}), or the reference is no better "
                         "converged than the images it measures")
    _check_outputs(mkdir, ("--plot", plot_path), ("--markdown", markdown_path),
                   ("--json", json_path))
    if plot_path:
        from usdsparkle.bench.plot import PlotUnavailable, require_pyplot
        try:
            require_pyplot()
        except PlotUnavailable as exc:
            raise InputError(f"--plot {plot_path}: {exc}") from None
    missing = [s for s in scenes if not Path(s).is_file()]
    if missing:
        raise InputError(f"{missing[0]}: no such scene file")

    from usdsparkle.bench.runner import bench_scenes
    from usdsparkle.render.context import GLUnavailable
    from usdsparkle.scene import SceneError

    try:
        with _BarProgress(sys.stderr.isatty()) as progress:
            report = bench_scenes(list(scenes), options, progress)
    except SceneError as exc:
        raise InputError(str(exc)) from None
    except GLUnavailable as exc:
        raise ProblemsFound(str(exc)) from None
    _write_outputs(report, json_path, plot_path, markdown_path)
    _print_summary(report)


def _caches(text: str) -> tuple[str, ...]:
    caches = tuple(dict.fromkeys(v.strip() for v in text.split(",") if v.strip()))
    if not caches or set(caches) - set(SHADER_CACHES):
        raise InputError(f"--shader-cache {text!r}: expected a comma-separated choice of "
                         f"{', '.join(SHADER_CACHES)}")
    return caches


def _farm(scenes, frame_spec, resolution, repeat, workers, caches, json_path, markdown_path,
          mkdir) -> None:
    """--study farm: one scene rendered serially and on Dask (usdsparkle/bench/farm.py)."""
    import os

    from usdsparkle.farm import FarmUnavailable

    _one_scene(scenes, "farm")
    _check_outputs(mkdir, ("--markdown", markdown_path), ("--json", json_path))
    if frame_spec is None:
        from usdsparkle.bench.runner import frame_times
        from usdsparkle.scene import SceneError, StageScene
        try:
            times = frame_times(StageScene(scenes[0]), None, None)
        except SceneError as exc:
            raise InputError(str(exc)) from None
        frame_spec = f"{times[0]:g}:{times[-1]:g}"
    else:
        times = parse_frames(frame_spec)
    from usdsparkle.bench.farm import FarmRunFailed, farm_study, markdown

    command = (f"LP_NUM_THREADS={os.environ.get('LP_NUM_THREADS', 'unset')} "
               + _command_line(tuple(scenes)))
    try:
        report = farm_study(scenes[0], frame_spec, times, resolution, repeat, workers, caches,
                            command, on_run=lambda r: click.echo(
                                f"cache {r['cache']}, {r['label']}: {r['fps']:.3f} frames/s, "
                                f"steady {r['steady_fps']:.3f}"))
    except FarmUnavailable as exc:
        raise InputError(str(exc)) from None
    except FarmRunFailed as exc:
        raise ProblemsFound(str(exc)) from None
    _write_texts((json_path, json.dumps(report, indent=1) + "\n"),
                 (markdown_path, markdown(report)))
    click.echo(markdown(report))


def _one_scene(scenes, study: str) -> None:
    """The studies of one SCENE (farm, viewer): exactly one, and an existing file."""
    if len(scenes) != 1:
        raise InputError(f"--study {study}: expected one SCENE, got {len(scenes)}")
    if not Path(scenes[0]).is_file():
        raise InputError(f"{scenes[0]}: no such scene file")


def _check_outputs(mkdir: bool, *outputs: tuple[str, str | None]) -> None:
    """Each (option, path) with a path, before any work: a file path, not a folder, whose
    folder exists (or --mkdir creates it); --plot and --screenshot write PNG images."""
    for option, path in outputs:
        if path and Path(path).is_dir():
            raise InputError(f"{path}: is a folder, expected a file path")
        if path:
            ensure_parent(path, option, mkdir)
        if path and option in ("--plot", "--screenshot") and Path(path).suffix.lower() != ".png":
            raise InputError(f"{option} {path}: the image is written as PNG (use a .png path)")


def _write_texts(*outputs: tuple[str | None, str]) -> None:
    """Each (path, text) with a path, written atomically; a failed write is exit 1."""
    from usdsparkle.atomic import atomic_path
    try:
        for path, text in outputs:
            if path:
                with atomic_path(path) as tmp:
                    tmp.write_text(text)
    except OSError as exc:
        raise ProblemsFound(f"cannot write the bench output: {exc}") from None


def _contact_sheet(assets, scenes, size, before_path, json_path, plot_path, markdown_path,
                   mkdir) -> None:
    """--study contact-sheet: every USD file under --assets into one sheet
    (usdsparkle/bench/contact_sheet.py)."""
    from usdsparkle.bench.contact_sheet import contact_sheet, markdown, state
    from usdsparkle.bench.report import relative_link
    from usdsparkle.render.context import GLUnavailable
    from usdsparkle.render.imagefile import write_image

    if scenes:
        raise InputError(f"--study contact-sheet: draws every USD file under --assets, it "
                         f"takes no SCENES (got {scenes[0]})")
    if not Path(assets).is_dir():
        raise InputError(f"--assets {assets}: no such folder")
    before = None
    if before_path:
        try:
            before = json.loads(Path(before_path).read_text())
            ok = {"black", "errors", "records"} <= set(before) and all(
                {"file", "black", "error"} <= set(r) for r in before["records"])
        except OSError as exc:
            raise InputError(f"--before {before_path}: cannot read ({exc.strerror})") from None
        except (ValueError, TypeError):
            ok = False
        if not ok:
            raise InputError(f"--before {before_path}: not a contact-sheet report (the --json "
                             "of --study contact-sheet)")
    _check_outputs(mkdir, ("--plot", plot_path), ("--markdown", markdown_path),
                   ("--json", json_path))

    def on_file(record, total):
        click.echo(f"{record['index']:3d}/{total} {state(record):5s} "
                   f"{record['seconds']:6.2f}s {record['file']}", err=True)

    try:
        report, image = contact_sheet(Path(assets), size, _command_line(()), on_file)
    except GLUnavailable as exc:
        raise ProblemsFound(str(exc)) from None
    report["before"] = before_path
    try:
        if plot_path:
            write_image(plot_path, image)
    except OSError as exc:
        raise ProblemsFound(f"cannot write the bench output: {exc}") from None
    link = relative_link(Path(plot_path), Path(markdown_path)) if plot_path and markdown_path \
        else None
    _write_texts((json_path, json.dumps(report, indent=1) + "\n"),
                 (markdown_path, markdown(report, before, link)))
    click.echo(f"{report['black']} black renders of {report['files']} files "
               f"({report['errors']} could not be rendered)")


def _viewer(scenes, resolution, repeat, script_path, screenshot_path, json_path, markdown_path,
            mkdir) -> None:
    """--study viewer: the viewer window's --stats over --repeat runs
    (usdsparkle/bench/viewer.py)."""
    from .view import read_script, require_viewer_extra

    _one_scene(scenes, "viewer")
    require_viewer_extra("--study viewer")
    if script_path is None:
        raise InputError("--study viewer: needs --script FILE, the steps every run performs "
                         "(e.g. docs/viewer_bench.json)")
    parsed = read_script(script_path)
    saves = [i for i, (kind, _) in enumerate(parsed) if kind == "save"]
    if saves:
        raise InputError(f"--script {script_path}: step {saves[0]}: a benchmark does not save "
                         "the scene's layers; remove the save step")
    _check_outputs(mkdir, ("--screenshot", screenshot_path), ("--markdown", markdown_path),
                   ("--json", json_path))
    steps = [{kind: arg} for kind, arg in parsed]  # each step is a one-key object
    from usdsparkle.bench.viewer import (ViewerRunFailed, ViewerUnavailable, markdown,
                                         viewer_study)
    try:
        report = viewer_study(scenes[0], script_path, steps, resolution, repeat,
                              _command_line(tuple(scenes)), screenshot_path,
                              on_run=lambda r: click.echo(
                                  f"run {r['run']}: {r['stats']['frames']} frames", err=True))
    except ViewerUnavailable as exc:
        raise InputError(str(exc)) from None
    except ViewerRunFailed as exc:
        raise (InputError if exc.exit_code == 2 else ProblemsFound)(str(exc)) from None
    _write_texts((json_path, json.dumps(report, indent=1) + "\n"),
                 (markdown_path, markdown(report)))
    click.echo(markdown(report))


def _check_materialx_assets(assets: str, scenes) -> None:
    """--study materialx draws the teapot of the usd-wg assets folder, not SCENES."""
    from usdsparkle.bench.studies import TEAPOT
    if scenes:
        raise InputError(f"--study materialx: draws the MaterialXTest teapot from --assets, it "
                         f"takes no SCENES (got {scenes[0]})")
    if not (Path(assets) / TEAPOT).is_file():
        raise InputError(f"--assets {assets}: no {TEAPOT} there; --study materialx needs the "
                         "usd-wg assets folder (https://github.com/usd-wg/assets)")


def _command_line(scenes: tuple[str, ...]) -> str:
    """The command as typed, with the program name `usdsparkle` (quoted in the report). Scene
    arguments that are exactly one folder's `*.usda` files (a shell glob) are written back as
    that glob, so the report names the command that regenerates it."""
    args = sys.argv[1:]
    if "bench" not in args:  # called from Python (tests): rebuild from the scenes alone
        args = ["bench", *scenes]
    folders = {str(Path(s).parent) for s in scenes}
    if len(scenes) > 1 and len(folders) == 1:
        folder = Path(scenes[0]).parent
        if sorted(str(p) for p in folder.glob("*.usda")) == sorted(str(Path(s)) for s in scenes):
            first = args.index(scenes[0])
            args = [a for a in args if a not in scenes]
            args.insert(first, str(folder / "*.usda"))
            return "usdsparkle " + " ".join(a if a.endswith("*.usda") else shlex.quote(a)
                                            for a in args)
    return "usdsparkle " + " ".join(shlex.quote(a) for a in args)


def _write_outputs(report: dict, json_path, plot_path, markdown_path) -> None:
    from usdsparkle.atomic import atomic_path
    from usdsparkle.bench import error_plot, markdown_report
    from usdsparkle.bench.report import relative_link

    try:
        written_plot = None
        if plot_path:
            written_plot = error_plot(report["scenes"], plot_path, report["options"]["methods"])
            if written_plot is None:
                click.echo(f"note: {plot_path} not written: no scene has error measurements "
                           "or study images",
                           err=True)
        if json_path:
            # the study figures' image panels go to --plot only
            report = dict(report, scenes=[{k: v for k, v in s.items() if k != "panels"}
                                          for s in report["scenes"]])
            payload = report if len(report["scenes"]) != 1 else single_scene_json(report)
            with atomic_path(json_path) as tmp:
                tmp.write_text(json.dumps(payload, indent=1, default=_json_default) + "\n")
        if markdown_path:
            link = relative_link(Path(written_plot), Path(markdown_path)) if written_plot else None
            with atomic_path(markdown_path) as tmp:
                tmp.write_text(markdown_report(report, plot=link))
    except OSError as exc:
        raise ProblemsFound(f"cannot write the bench output: {exc}") from None


def single_scene_json(report: dict) -> dict:
    """One scene's JSON: the scene's dict with the run's device, options and targets."""
    scene = dict(report["scenes"][0])
    scene.update({"device_info": report["device_info"], "options": report["options"],
                  "command": report["command"], "targets": report["targets"]})
    if "materials" in report:
        scene["materials"] = report["materials"]
    return scene


def _json_default(value):
    import numpy as np

    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _print_summary(report: dict) -> None:
    click.echo(f"device: {report['device']}")
    for scene in report["scenes"]:
        parts = [f"{name} {entry['frame_ms']['mean']:.1f} ms"
                 for name, entry in scene["methods"].items()]
        click.echo(f"{scene['name']}: " + ", ".join(parts))
    for t in report["targets"]:
        if t["measured"] is None:
            continue
        verdict = "" if t["met"] is None else (" (target met)" if t["met"] else
                                               f" (target <= {t['target']} missed)")
        click.echo(f"{t['label']}: {t['measured']:.2f}x{verdict}")
    m = report.get("materials")
    if m:
        click.echo(f"{m['count']} materials / 1: cold frame less compile "
                   f"{m['ratio_cold_less_compile']:.2f}x, warm {m['ratio_warm']:.2f}x "
                   f"({m['stages']['many']['programs']} program(s))")

