"""`usdsparkle render`: render USD frames with the sparkle preview renderer (usdrecord style)."""
from __future__ import annotations

import re
import sys
from pathlib import Path

import click

from usdsparkle.batch import RenderJob, frame_metadata, scene_mtime_ns
from usdsparkle.core.params import METHODS

from . import render_checks
from .errors import InputError, ProblemsFound, checked, located_warning
from .outputs import ensure_parent

AOV_CHOICES = ("beauty", "sparkle", "normal", "depth")
EXTENSIONS = (".exr", ".png")


def parse_resolution(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not m or int(m.group(1)) < 1 or int(m.group(2)) < 1:
        raise InputError(f"--resolution {text!r}: expected WIDTHxHEIGHT, e.g. 960x540")
    return int(m.group(1)), int(m.group(2))


def parse_frames(spec: str) -> list[float]:
    """Time codes of a usdrecord FrameSpec (`101`, `1:24`, `1:24x2`, `1,5,9:12`), parsed and
    bounded by usdsparkle.framespec (never by UsdUtils, which crashes on `1:` and `inf`)."""
    from usdsparkle.framespec import FrameSpecError, parse_frame_spec

    try:
        return parse_frame_spec(spec)
    except FrameSpecError as exc:
        raise InputError(f"--frames {spec!r}: {exc}") from None


def check_extension(output: str) -> None:
    ext = Path(output).suffix.lower()
    if ext not in EXTENSIONS:
        raise InputError(f"-o {output}: unsupported image extension {ext or '(none)'!r}; "
                         f"use {' or '.join(EXTENSIONS)}")


def parse_aovs(text: str) -> tuple[str, ...]:
    """`beauty` or `beauty,sparkle,depth`: known names, each once."""
    names = tuple(a.strip() for a in text.split(","))
    unknown = [a for a in names if a not in AOV_CHOICES]
    if unknown or not names:
        raise InputError(f"--aov {text!r}: unknown AOV {', '.join(map(repr, unknown))}; choose "
                         f"from {', '.join(AOV_CHOICES)} (comma-separated for several)")
    if len(set(names)) != len(names):
        raise InputError(f"--aov {text!r}: an AOV is named twice")
    return names


def check_aovs(aovs: tuple[str, ...], backend: str, output: str) -> None:
    """Several AOVs need EXR (named layers); the reference backend renders sparkle only."""
    if backend == "reference" and aovs != ("sparkle",):
        raise InputError(f"--backend reference renders the sparkle AOV only (got --aov "
                         f"{','.join(aovs)}); pass --aov sparkle")
    if len(aovs) > 1 and Path(output).suffix.lower() != ".exr":
        raise InputError(f"-o {output}: {len(aovs)} AOVs ({','.join(aovs)}) go into one "
                         "multi-layer EXR; use a .exr output")


def _render_settings(stage_scene, requested: str | None) -> tuple[str | None, tuple]:
    """(the RenderSettings prim to apply: --settings, else the stage's renderSettingsPrimPath;
    its products), or (None, one product that sets nothing) when there is none."""
    from usdsparkle.rendersettings import (ProductData, RenderSettingsError,
                                           read_render_settings, settings_prim_path)

    path = settings_prim_path(stage_scene.stage, requested)
    if path is None:
        return None, (ProductData(path=None),)
    try:
        rs = read_render_settings(stage_scene.stage, path, stage_scene.source)
    except RenderSettingsError as exc:
        raise InputError(str(exc)) from None
    return rs.prim, rs.products


def frame_names(output: str, times: list[float]) -> list[str]:
    """The file of each time code: OUTPUT with its placeholder (usdrecord's `####` for whole
    frames, `###.###` for fractional ones) replaced by the frame number. A placeholder that
    cannot name the frames (none for several frames, too few decimals, two placeholders) is
    exit 2."""
    from usdsparkle.placeholders import PlaceholderError, check, frame_name

    try:
        placeholder = check(output, times)
    except PlaceholderError as exc:
        raise InputError(f"-o {output}: {exc}") from None
    return [frame_name(output, placeholder, t) for t in times]


@click.command("render")
@click.argument("scene", type=click.Path(dir_okay=False))
@click.option("-o", "--output",
              help="Image path (.exr scene-linear, .png sRGB); #### in it is the frame number, "
                   "###.### a fractional one (usdrecord's placeholders). Default: the "
                   "RenderProduct's productName of the render settings.")
@click.option("--frames", "frame_spec", help="FrameSpec, e.g. 1:24 or 1:24x2 (default: the "
              "stage's start time code).")
@click.option("--camera", help="Camera prim path or name (a name is searched for on the "
              "stage). Default, as usdrecord: the RenderSettings' camera, else the camera named "
              "main_cam, else a camera framing the stage's bounds (other cameras are only "
              "listed in a warning).")
@click.option("--resolution", help="WIDTHxHEIGHT (default: the render settings', else 960x540).")
@click.option("--purposes", default="proxy", show_default=True,
              help="Comma-separated purposes drawn besides default (render, proxy, guide).")
@click.option("--method", type=click.Choice(METHODS), help="Override the materials' sparkle method.")
@click.option("--aov", help="AOV, or comma-separated AOVs written as the layers of one EXR: "
              f"{', '.join(AOV_CHOICES)} (default: the render product's RenderVars, else "
              "beauty).")
@click.option("--settings", "settings_prim", metavar="PRIM",
              help="UsdRender RenderSettings prim to read resolution, camera, pixel aspect "
                   "ratio and the RenderProduct (output, AOVs) from (default: the stage's "
                   "renderSettingsPrimPath); options given here override it.")
@click.option("--ssaa", type=click.IntRange(1, 32), default=1, show_default=True,
              help="Supersampling: N x N samples per pixel, box-filtered (GL: up to 8; the "
                   "reference: up to 32, e.g. 16 for a converged image).")
@click.option("--backend", type=click.Choice(("gl", "reference")), default="gl",
              show_default=True,
              help="gl: the real-time renderer. reference: the float64 evaluation of the "
                   "sparkle AOV at the same sample positions (--aov sparkle only).")
@click.option("--noise", type=click.Choice(("runtime", "texture")), default="runtime",
              show_default=True, help="Perlin noise evaluated at run time or from a 3D texture.")
@click.option("--exposure", type=float, default=0.0, show_default=True,
              help="Exposure in stops applied to beauty and sparkle before writing.")
@click.option("--light-cutoff", type=float, default=None,
              help="Light culling: a light is left out where its irradiance is below this "
              "fraction of the brightest light's (0: every light everywhere; default: "
              "the renderer's, see README's performance section).")
@click.option("--light-merge", type=float, default=None,
              help="Many lights: far lights merge into one representative per group whose "
              "spread (rms distance of its lights from their centroid) is at most this "
              "times its distance, on surfaces whose lobes are all "
              "rough (GGX alpha 0.5 up); shinier ones scale it by (alpha / 0.5)^2 (0: no "
              "merging; default: the renderer's, see README's performance section).")
@click.option("--half", is_flag=True, help="EXR: write half floats instead of float.")
@click.option("--resume", is_flag=True, help="Keep frames whose file exists and was rendered "
              "with the same scene file (and modification time), camera and settings; render "
              "the others.")
@click.option("--workers", type=click.IntRange(1), help="Render on a local Dask cluster of N "
              "worker processes (needs usdsparkle[farm]).")
@click.option("--scheduler", metavar="ADDRESS", help="Render on the Dask cluster whose "
              "scheduler is at ADDRESS (e.g. tcp://farm:8786); SCENE and OUTPUT must be paths "
              "every worker can read and write.")
@click.option("--chunk-size", type=click.IntRange(1), default=1, show_default=True,
              help="Frames per farm task.")
@click.option("--retries", type=click.IntRange(0), default=2, show_default=True,
              help="Farm: times a failed task is retried before its frames are reported.")
@click.option("--mkdir", is_flag=True,
              help="Create the output folder when it does not exist (otherwise exit 2).")
@click.option("-v", "--verbose", is_flag=True,
              help="Say how each material was drawn, one line per material (by default: one "
                   "summary line, and the materials that fell back).")
def render(scene: str, output: str, frame_spec: str | None, camera: str | None, resolution: str,
           purposes: str, method: str | None, aov: str, ssaa: int, backend: str, noise: str,
           exposure: float, light_cutoff: float | None, light_merge: float | None, half: bool,
           resume: bool,
           workers: int | None, scheduler: str | None, chunk_size: int, retries: int,
           settings_prim: str | None, mkdir: bool, verbose: bool) -> None:
    """Render SCENE to OUTPUT with the real-time sparkle preview renderer.

    Follows usdrecord: --frames FrameSpec, # in OUTPUT for the frame number, the primary
    camera by default. Images are written atomically (no partial files).

    With --workers or --scheduler the frames are rendered on a Dask cluster
    (usdsparkle.farm); each worker writes the frames it rendered.

    Exit codes: 0 ok, 1 rendering failed (a frame whose image would hold NaN or Inf is not
    written), 2 bad usage or unreadable scene.
    """
    from usdsparkle.render.light_clusters import merge_problem
    from usdsparkle.render.lights import light_cutoff_problem
    checked(light_cutoff, "--light-cutoff", light_cutoff_problem)
    checked(light_merge, "--light-merge", merge_problem)
    if workers and scheduler:
        raise InputError("--workers and --scheduler: give one (a local cluster of N workers, "
                         "or an existing scheduler)")
    if output:
        check_extension(output)
    size = parse_resolution(resolution) if resolution else None
    render_checks.check_exposure(exposure)
    aovs = parse_aovs(aov) if aov else None
    if aovs and output:
        check_aovs(aovs, backend, output)
    if backend == "gl" and ssaa > 8:
        raise InputError(f"--ssaa {ssaa}: the GL backend supersamples up to 8 x 8; "
                         "use --backend reference for a converged image")
    times = parse_frames(frame_spec) if frame_spec else None
    if times is not None and output:
        frame_names(output, times)  # a placeholder that cannot name them is exit 2 up front
    purpose_list = tuple(p.strip() for p in purposes.split(",") if p.strip())

    from usdsparkle.scene import PURPOSES, SceneError, StageScene

    bad = [p for p in purpose_list if p not in PURPOSES]
    if bad:
        raise InputError(f"--purposes: unknown {', '.join(bad)}; choose from {', '.join(PURPOSES)}")
    scene_modified = scene_mtime_ns(scene)  # before opening: a later edit is noticed
    try:
        stage_scene = StageScene(scene, purposes=purpose_list, camera=camera)
    except SceneError as exc:
        raise InputError(str(exc)) from None
    if times is None:
        times = [stage_scene.frame_range[0]]
    settings, products = _render_settings(stage_scene, settings_prim)
    if output and len(products) > 1:
        raise InputError(f"-o {output}: {settings} has {len(products)} RenderProducts "
                         f"({', '.join(p.path for p in products)}) and -o names one file: "
                         "drop -o to write each product's productName")
    scenes = {camera: stage_scene}  # one StageScene per camera the products look through
    work = []                       # (job, its stage scene, its (time, path) frames)
    for product in products:
        where = product.path or settings
        target = output or product.output
        if not target:
            raise InputError("-o/--output: missing" + (
                f" (the RenderProduct {where} has no productName)" if where else ""))
        check_extension(target)
        width, height = size or product.resolution or (960, 540)
        target_aovs = aovs or product.aovs or ("beauty",)
        check_aovs(target_aovs, backend, target)
        target_camera = camera or product.camera
        if target_camera not in scenes:
            try:
                scenes[target_camera] = StageScene(stage_scene.stage, purposes=purpose_list,
                                                   camera=target_camera)
            except SceneError as exc:
                raise InputError(f"{scene}: {where}.camera: {exc}") from None
        job = RenderJob(scene=str(Path(scene).resolve()), scene_mtime_ns=scene_modified,
                        width=width, height=height, ssaa=ssaa, method=method,
                        aovs=target_aovs, backend=backend, noise=noise, exposure=exposure,
                        half=half, purposes=purpose_list, camera=target_camera,
                        pixel_aspect=product.pixel_aspect or 1.0,
                        light_cutoff=light_cutoff, light_merge=light_merge)
        todo = list(zip(times, frame_names(target, times)))
        if resume:
            from usdsparkle.resume import plan

            chosen = scenes[target_camera]
            resumed = plan(todo, lambda t, job=job, chosen=chosen: frame_metadata(
                job, chosen.camera_path, chosen.purposes, t))
            click.echo(resumed.summary(where if len(products) > 1 else None), err=True)
            todo = resumed.todo
        work.append((job, scenes[target_camera], todo))
    every_path = [p for _, _, todo in work for _, p in todo]
    for path in {Path(p).parent: p for p in reversed(every_path)}.values():
        ensure_parent(path, "-o", mkdir)
    total = sum(len(todo) for _, _, todo in work)
    if workers or scheduler:
        farm_work = [(job, [(t, str(Path(p).resolve())) for t, p in todo])
                     for job, _, todo in work]
        done, failed = _render_on_farm(farm_work, total, workers, scheduler, chunk_size,
                                       retries)
    else:
        done, failed = _render_here(work, total)
    for line in shading_lines(done, verbose):
        click.echo(line, err=True)
    _report(done, failed, total, str(scene), said=set(stage_scene.mtlx.warnings))


def _render_here(work: list, total: int) -> tuple[list, list]:
    """The single in-process render, frame by frame, job after job (one renderer per
    resolution and settings, shared by the jobs that agree on them)."""
    from usdsparkle.batch import (FrameDone, FrameError, FrameFailed, make_renderer, render_frame,
                                  render_size_problem, shading_notes)
    from usdsparkle.render.context import GLUnavailable

    renderers: dict[tuple, object] = {}
    done, failed = [], []
    with _FrameLog(total) as log:
        for job, stage_scene, todo in work:
            try:
                if job.renderer_key() not in renderers:
                    renderers[job.renderer_key()] = make_renderer(job)
            except GLUnavailable as exc:
                raise ProblemsFound(str(exc)) from None
            renderer = renderers[job.renderer_key()]
            too_large = render_size_problem(job, renderer)
            if too_large:
                raise InputError(too_large)
            for time, path in todo:
                try:
                    ms = render_frame(job, stage_scene, renderer, time, path)
                except FrameError as exc:
                    # Listed, and the other frames still rendered, as on the farm; _report
                    # exits 2 when every failure is the scene's own (bad input), else 1.
                    failed.append(FrameFailed(time, path, str(exc), bad_input=exc.bad_input))
                    log.failed(failed[-1])
                    continue
                done.append(FrameDone(time, path, ms, "local", tuple(renderer.stats.warnings),
                                      shading=shading_notes(job, renderer)))
                log.done(done[-1])
    return done, failed


def _render_on_farm(work: list, total: int, workers: int | None, scheduler: str | None,
                    chunk_size: int, retries: int) -> tuple[list, list]:
    from usdsparkle import farm

    try:
        with farm.farm_client(workers=workers, scheduler=scheduler) as client, \
                _FrameLog(total) as log:
            return farm.run_many_on_cluster(client, work, chunk_size=chunk_size,
                                            retries=retries, on_done=log.done,
                                            on_failed=log.failed)
    except farm.FarmUnavailable as exc:
        raise InputError(str(exc)) from None
    finally:
        farm.remove_stale_temporaries([p for _, todo in work for _, p in todo])


# How a material was drawn -> the kind the summary counts, and whether that is a fallback.
def shading_kind(label: str) -> tuple[str, bool]:
    if "MaterialXGenGlsl program" in label:
        return "MaterialX", False
    if "through its UsdPreviewSurface mapping" in label:
        return "MaterialX through its UsdPreviewSurface mapping", True
    if label == "displayColor":
        return "displayColor", True
    return label.split(" ", 1)[0], False


SHADING_LISTED = 8  # fallback materials named per kind without --verbose


def shading_lines(done: list, verbose: bool) -> list[str]:
    """What `render` says about the materials' shading, once per material (the first frame
    that drew it): one summary line, then one line per fallback kind naming its materials (at
    most SHADING_LISTED); with `verbose`, one line per material instead of the lists."""
    first: dict[str, str] = {}
    for d in done:
        for material, label in d.shading:
            first.setdefault(material, label)
    if not first:
        return []
    kinds: dict[str, list[str]] = {}
    fallback: set[str] = set()
    for material, label in first.items():
        kind, is_fallback = shading_kind(label)
        kinds.setdefault(kind, []).append(material)
        if is_fallback:
            fallback.add(kind)
    count = len(first)
    lines = [f"shading: {count} material{'s' if count != 1 else ''}: "
             + ", ".join(f"{len(paths)} {kind}" for kind, paths in kinds.items())]
    if verbose:
        lines += [f"material {material}: {label}" for material, label in first.items()]
        return lines
    for kind in (k for k in kinds if k in fallback):
        paths = kinds[kind]
        more = len(paths) - SHADING_LISTED
        lines.append(f"shading: fell back to {kind}: {', '.join(paths[:SHADING_LISTED])}"
                     + (f" and {more} more (--verbose lists every material)" if more > 0
                        else ""))
    return lines


def _report(done: list, failed: list, total: int, scene: str, said: set[str] = frozenset()
            ) -> None:
    """Warnings once each, naming the scene file (but those in `said`, printed already);
    failed frames listed with their errors; exit 1 (2 for bad input)."""
    first_time: dict[str, float] = {}
    for d in sorted(done, key=lambda d: d.time):
        for message in d.warnings:
            first_time.setdefault(message, d.time)
    for message, time in first_time.items():
        if message not in said:
            click.echo(f"warning: {located_warning(message, scene, time)}", err=True)
    if not failed:
        return
    failed = sorted(failed, key=lambda f: f.time)
    for f in failed:
        click.echo(f"failed: frame {f.time:.12g} ({f.path}): {f.error}", err=True)
    message = (f"{len(failed)} of {total} frames failed: "
               + ", ".join(f"{f.time:.12g}" for f in failed))
    if all(f.bad_input for f in failed):
        raise InputError(message)
    raise ProblemsFound(message)


class _FrameLog:
    """What the user sees while frames finish: a progress bar on a terminal, else one line per
    frame (frame, file, ms, worker) as a farm's log collector expects."""

    def __init__(self, total: int):
        self.total = total
        self.tty = sys.stdout.isatty()
        self._bar = None

    def __enter__(self) -> "_FrameLog":
        if self.tty and self.total > 1:
            self._bar = click.progressbar(length=self.total, label="rendering", show_pos=True)
            self._bar.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        if self._bar is not None:
            self._bar.__exit__(*exc)

    def done(self, d) -> None:
        self._frame(f"frame {d.time:.12g} {d.path} {d.ms:.1f} ms worker {d.worker}")

    def failed(self, f) -> None:
        self._frame(f"frame {f.time:.12g} {f.path} FAILED: {f.error}")

    def _frame(self, line: str) -> None:
        if self._bar is not None:
            self._bar.update(1)
        elif not self.tty:
            click.echo(line)
