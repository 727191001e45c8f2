"""The bench's studies besides the default one (`usdsparkle bench --study NAME`).

- `methods`: every method timed on each scene (the paper's Tables II-III layout, from the
  bench's own frame-time table), each sparkle method's GL sparkle AOV against the converged
  float64 references of other methods (`--cross-references`: a method's error against the
  look of another), and a side-by-side figure of the methods' beauty images (`--plot`).
- `quality`: the multigrid quality modes at SSAA 1 and the paper mode at the other
  `--error-ssaa` levels, against the converged paper reference, on the whole view (the
  bench's error study) and on a 1:1 crop of the timed view; their frame times; their
  frame-to-frame change over the bench's moving camera beside the converged sequence; and a
  figure of the error against time with the crops (`--plot`).
- `materialx`: the usd-wg MaterialXTest teapot (`--assets`) drawn with its MaterialX programs
  against the same materials through their UsdPreviewSurface mapping, and a textured
  DomeLight against an untextured one; the figure beside the authors' screenshots (`--plot`).

The first two run inside `bench_scene`, the third on the stages it builds. In all three the
timing is `time_variants` (interleaved, warm-up and settling renders untimed, compile counted
apart) and the error `core.metrics.relative_rmse`.
"""
from __future__ import annotations

import dataclasses
import tempfile
import time
from pathlib import Path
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


# ------------------------------------------------------------------------------ materialx

TEAPOT = Path("test_assets/MaterialXTest/basicTextured.usda")  # under the usd-wg assets
# The teapot's material variants: (its MaterialX material, the authors' usdview screenshot).
TEAPOT_VARIANTS = {"BrassTiled": ("Tiled_Brass", "basicTextured_brasstiled.png"),
                   "Plastic": ("USD_Plastic", "basicTextured_plastic.png")}
SHADINGS = {"materialx": True, "usdpreviewsurface": False}  # Renderer(materialx=...)
# The study's scenes: (teapot variant, dome: None none, "" untextured, "sky" the sky texture).
MATERIALX_SCENES = {"teapot BrassTiled": ("BrassTiled", None),
                    "teapot Plastic": ("Plastic", None),
                    "teapot Plastic, uniform dome": ("Plastic", ""),
                    "teapot Plastic, textured dome": ("Plastic", "sky")}


def teapot_stage(assets: Path, variant: str, sparkle: bool = False, dome: str | None = None):
    """The teapot with its `variant` material, in an in-memory layer over the asset (no file
    is touched): with SparkleMaterialAPI authored over that MaterialX material (`sparkle`),
    or lit by a DomeLight (`dome`: "" untextured, else its texture file) instead of the
    default lights (the asset has no light)."""
    from pxr import Sdf, Usd, UsdLux

    from ..core.params import SparkleParams
    from ..material import apply_sparkle
    from ..scene import StageScene
    from ..scene.usd_diagnostics import usd_warnings_captured
    root = Sdf.Layer.CreateAnonymous("teapot.usda")
    root.subLayerPaths.append(str(assets / TEAPOT))
    with usd_warnings_captured():  # usd-core's "cannot open .mtlx": StageScene composes them
        stage = Usd.Stage.Open(root)
    stage.GetPrimAtPath("/Teapot").GetVariantSet("materialvariants").SetVariantSelection(variant)
    if sparkle:
        StageScene(stage)  # composes the .mtlx (session layer) so the material prim exists
        prim = stage.GetPrimAtPath(f"/MaterialX/Materials/{TEAPOT_VARIANTS[variant][0]}")
        apply_sparkle(prim, SparkleParams(scale=300.0, size=0.05, color=(1.0, 0.9, 0.6)))
    if dome is not None:
        light = UsdLux.DomeLight.Define(stage, "/Sky")
        light.CreateIntensityAttr(1.0)
        if dome:
            light.CreateTextureFileAttr(dome)
    return stage


def sky_texture(path: Path) -> str:
    """A procedural 512x256 latlong sky (blue gradient, a warm sun) written as an EXR: the
    textured dome of the study (the asset has no DomeLight of its own)."""
    import OpenImageIO as oiio

    from ..scene.environment import latlong_directions
    d = latlong_directions(256, 512)
    image = (0.15 + 0.85 * np.clip(d[..., 1:2], 0.0, 1.0)) * np.array([0.35, 0.55, 1.0]) + 0.05
    sun = np.array([0.5, 0.6, 0.62]) / np.linalg.norm([0.5, 0.6, 0.62])
    image += (d @ sun > np.cos(np.radians(3.0)))[..., None] * np.array([400.0, 350.0, 300.0])
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(512, 256, 3, oiio.FLOAT))
    out.write_image(np.ascontiguousarray(image, np.float32))
    out.close()
    return str(path)


def materialx_study(assets: Path, options, progress) -> list[dict]:
    """The materialx study's scene entries (MATERIALX_SCENES, started by the runner's
    `scene_entry` as every study's): each scene drawn by one
    renderer per shading (SHADINGS), all timed in one interleaved loop (`time_variants`);
    per scene the relative RMSE of the MaterialX beauty against the UsdPreviewSurface one at
    the timing resolution; for the two variants the figure's panels (usdsparkle, the authors'
    screenshot, usdsparkle with a sparkle material over it, at the screenshot's size)."""
    from ..scene import StageScene
    from ..scene.environment import environment_map
    from .runner import scene_entry
    from .timing import TimingVariant, time_variants

    given, assets = Path(assets), Path(assets).resolve()  # anonymous layers resolve no ../
    w, h = options.resolution
    scenes, load_ms, prefilter_ms = {}, {}, None
    with tempfile.TemporaryDirectory(prefix="usdsparkle_sky_") as folder:
        sky = sky_texture(Path(folder) / "sky.exr")
        start = time.perf_counter()
        environment_map(sky)  # the one-off prefilter, cached for every renderer below
        prefilter_ms = (time.perf_counter() - start) * 1000.0
        for name, (variant, dome) in MATERIALX_SCENES.items():
            start = time.perf_counter()
            stage = teapot_stage(assets, variant, dome=sky if dome == "sky" else dome)
            scenes[name] = StageScene(stage).frame()
            load_ms[name] = (time.perf_counter() - start) * 1000.0
        progress.note("MaterialX against UsdPreviewSurface")
        progress.plan(len(scenes) * len(SHADINGS) * (options.warmup + options.repeat
                                                     * (1 + options.settle)))
        entries = []
        with RendererPool(options.light_cutoff, options.light_merge) as pool:
            variants = {(name, arm): TimingVariant(f"{name}: {arm}", pool.get(
                w, h, materialx=flag, tag=name), prepare=lambda _, s=scene: s)
                for name, scene in scenes.items() for arm, flag in SHADINGS.items()}
            time_variants([None], list(variants.values()), options.warmup, options.repeat,
                          tick=progress.tick, settle=options.settle)
            for name, scene in scenes.items():
                arms = {arm: variants[name, arm] for arm in SHADINGS}
                beauty = {arm: v.renderer.render(scene, ("beauty",))["beauty"][..., :3]
                          for arm, v in arms.items()}
                variant, dome = MATERIALX_SCENES[name]
                entry = scene_entry(given / TEAPOT, name, scene, [scene.time], load_ms[name],
                                    (w, h), arms, list(SHADINGS))
                entry["stats"]["shading"] = {arm: dict(v.renderer.stats.shading)
                                             for arm, v in arms.items()}
                entry["materialx"] = {
                    "variant": variant,
                    "dome": {"": "uniform", "sky": "textured"}.get(dome),
                    "relative_rmse": relative_rmse(beauty["materialx"],
                                                   beauty["usdpreviewsurface"]),
                    "prefilter_ms": prefilter_ms if dome == "sky" else None}
                entries.append(entry)
    by_name = {e["name"]: e for e in entries}
    for variant, (_, screenshot) in TEAPOT_VARIANTS.items():
        by_name[f"teapot {variant}"]["panels"] = teapot_panels(assets, variant, screenshot)
    return entries


def teapot_panels(assets: Path, variant: str, screenshot: str) -> dict[str, np.ndarray]:
    """{title: (H, W, 3) linear RGB}: usdsparkle's teapot, the authors' usdview screenshot
    (where the asset has it) and the teapot with a sparkle material, at the screenshot's size
    (else 785x451, its size in usd-wg), 2x2 supersampled."""
    import OpenImageIO as oiio

    from ..render.renderer import Renderer
    from ..render.textures import srgb_to_linear
    from ..scene import StageScene
    path = assets / TEAPOT.parent / "screenshots" / screenshot
    shot = None
    if path.is_file():
        shot = srgb_to_linear(np.asarray(oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT)
                                         )[..., :3].astype(np.float64))
    h, w = shot.shape[:2] if shot is not None else (451, 785)
    renderer = Renderer(w, h, ssaa=2)
    try:
        images = [renderer.render(StageScene(teapot_stage(assets, variant, sparkle)).frame(),
                                  ("beauty",))["beauty"][..., :3].astype(np.float64)
                  for sparkle in (False, True)]
    finally:
        renderer.release()
    panels = {"usdsparkle": images[0]}
    if shot is not None:
        panels["the authors' screenshot (usdview)"] = shot
    panels["usdsparkle, with a sparkle material"] = images[1]
    return panels


# Sampled windows of the timed view: the quality modes' error where their weights are those
# of the frame that is timed (at 960x540 no grid instance of the paper's plane has weight 0
# under the earlier weight curve, at the error study's 160x90 two of three do), against a
# converged reference that stays affordable on a few thousand pixels.
SAMPLED_WINDOW = 16        # pixels per side of a window
SAMPLED_GRID = (8, 6)      # windows across and down the view: 48 x 256 = 12288 pixels


def window_grid(view: tuple[int, int], size: int = SAMPLED_WINDOW,
                grid: tuple[int, int] = SAMPLED_GRID) -> list[tuple[int, int, int, int]]:
    """(x0, y0, size, size) windows on an even columns x rows grid over the view (fewer
    where the view holds fewer than two windows' width per column), at even offsets (a
    window's 2x2 quads, and so its footprint axes, are those of the full view)."""
    vw, vh = view
    size = min(size, vw, vh)
    nx = max(1, min(grid[0], vw // (2 * size)))
    ny = max(1, min(grid[1], vh // (2 * size)))
    xs = (np.linspace(0, vw - size, nx).astype(int) // 2) * 2
    ys = (np.linspace(0, vh - size, ny).astype(int) // 2) * 2
    return [(int(x), int(y), size, size) for y in ys for x in xs]


def sampled_reference(scene: Scene, view: tuple[int, int],
                      windows: list[tuple[int, int, int, int]], reference_ssaa: int,
                      tick: Callable[[int], None] = lambda n: None, **reference) -> np.ndarray:
    """(pixels, 3) the float64 reference on `windows` of the view, window after window
    (each through `crop_camera`); `reference`: reference_sparkle's keywords."""
    out = []
    for window in windows:
        crop = crop_camera(scene, view[0], view[1], window)
        out.append(reference_sparkle(crop, window[2], window[3], reference_ssaa,
                                     **reference).reshape(-1, 3))
        tick(1)
    return np.concatenate(out)


def window_pixels(image: np.ndarray, windows: list[tuple[int, int, int, int]]) -> np.ndarray:
    """(pixels, 3) of a full-view image on `windows`, in sampled_reference's order."""
    return np.concatenate([image[y:y + h, x:x + w, :3].reshape(-1, 3)
                           for x, y, w, h in windows])


def sampled_study(scene: Scene, configs: list[QualityConfig], view: tuple[int, int],
                  reference_ssaa: int, pool: RendererPool,
                  tick: Callable[[int], None] = lambda n: None) -> dict:
    """Relative RMSE of each SSAA-1 config's GL sparkle AOV, rendered at the full `view`,
    against the converged paper reference on the `window_grid` windows of that view."""
    windows = window_grid(view)
    config = configs[0].reference_config()
    reference = sampled_reference(with_sparkle_params(scene, **config.param_changes()), view,
                                  windows, reference_ssaa, tick=tick,
                                  method_override=config.method,
                                  noise=config.reference_noise)
    entries = []
    for config in configs:
        if config.ssaa != 1:
            continue
        image = pool.get(*view, method=config.method, noise=config.renderer_noise).render(
            with_sparkle_params(scene, **config.param_changes()), ("sparkle",))["sparkle"]
        entries.append({"label": config.label(),
                        "error": relative_rmse(window_pixels(image, windows)[None],
                                               reference[None])})
        tick(1)
    return {"view": list(view), "window": SAMPLED_WINDOW, "windows": len(windows),
            "pixels": len(reference), "reference_ssaa": reference_ssaa, "entries": entries}
