"""The MaterialX figure and frame-time comparison of docs/materialx.md.

    flock /work/bench.lock python docs/materialx_figures.py [--assets ../shared/assets/usd-wg]

Renders the usd-wg MaterialXTest teapot (basicTextured.usda, its default BrassTiled variant:
a MaterialX standard_surface from a referenced .mtlx) with the default lights (the asset has no
DomeLight), the same teapot with a SparkleMaterialAPI authored over its brass in an in-memory
layer, and puts them beside the authors' usdview screenshot (docs/images/materialx_teapot.png).
Then times frames of the teapot drawn with its MaterialX program against the same material
drawn through its UsdPreviewSurface mapping (Renderer(materialx=False)), interleaved, then the
cost of a textured DomeLight (image-based lighting) against an untextured one, and prints the
figures docs/materialx.md and docs/benchmarks.md quote (docs/materialx_timing.json).
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent


VARIANTS = {"BrassTiled": ("Tiled_Brass", "basicTextured_brasstiled.png"),
            "Plastic": ("USD_Plastic", "basicTextured_plastic.png")}


def _teapot(assets: Path, sparkle: bool, variant: str = "BrassTiled"):
    from pxr import Sdf, Usd

    from usdsparkle.material import apply_sparkle
    from usdsparkle.core.params import SparkleParams

    root = Sdf.Layer.CreateAnonymous("teapot.usda")
    root.subLayerPaths.append(str(assets / "test_assets/MaterialXTest/basicTextured.usda"))
    stage = Usd.Stage.Open(root)
    stage.GetPrimAtPath("/Teapot").GetVariantSet("materialvariants").SetVariantSelection(variant)
    if sparkle:
        from usdsparkle.scene import StageScene
        StageScene(stage)  # composes the .mtlx (session layer) so the material prim exists
        prim = stage.GetPrimAtPath(f"/MaterialX/Materials/{VARIANTS[variant][0]}")
        apply_sparkle(prim, SparkleParams(scale=300.0, size=0.05, color=(1.0, 0.9, 0.6)))
    return stage


def _sky(path: Path) -> str:
    """A procedural latlong sky (blue gradient, a warm sun) written as an EXR: the dome
    texture of the image-based-lighting timing (the asset has no DomeLight of its own)."""
    import OpenImageIO as oiio

    from usdsparkle.scene.environment import latlong_directions
    d = latlong_directions(256, 512)
    up = np.clip(d[..., 1:2], 0.0, 1.0)
    image = (0.15 + 0.85 * up) * np.array([0.35, 0.55, 1.0]) + 0.05
    sun = np.array([0.5, 0.6, 0.62]) / np.linalg.norm([0.5, 0.6, 0.62])
    image += (d @ sun > np.cos(np.radians(3.0)))[..., None] * np.array([400.0, 350.0, 300.0])
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(512, 256, 3, oiio.FLOAT))
    out.write_image(np.ascontiguousarray(image, np.float32))
    out.close()
    return str(path)


def _dome_timing(assets: Path, size, frames: int) -> dict:
    """Frame ms of the Plastic teapot (MaterialX program and UsdPreviewSurface) lit by an
    untextured dome and by a textured one (image-based lighting), interleaved; and the
    one-off cost of prefiltering the texture (scene/environment.py, numpy)."""
    import tempfile
    import time

    from pxr import UsdLux

    from usdsparkle.render.renderer import Renderer
    from usdsparkle.scene import StageScene
    from usdsparkle.scene.environment import build_environment, read_latlong

    folder = Path(tempfile.mkdtemp(prefix="usdsparkle_sky_"))
    sky = _sky(folder / "sky.exr")
    start = time.perf_counter()
    build_environment(read_latlong(sky), sky)
    prefilter_s = time.perf_counter() - start
    frames_of = {}
    for textured in (False, True):
        stage = _teapot(assets, False, "Plastic")
        dome = UsdLux.DomeLight.Define(stage, "/Sky")
        dome.CreateIntensityAttr(1.0)
        if textured:
            dome.CreateTextureFileAttr(sky)
        frames_of[textured] = StageScene(stage).frame()
    renderers = {"materialx": Renderer(*size), "usdpreviewsurface": Renderer(*size,
                                                                               materialx=False)}
    times = {f"{name} {'textured' if t else 'uniform'} dome": []
             for name in renderers for t in (False, True)}
    for name, r in renderers.items():
        for t in (False, True):
            r.time_frame(frames_of[t])  # compile, upload, prefilter (cached)
            r.time_frame(frames_of[t])
    for _ in range(frames):
        for name, r in renderers.items():
            for t in (False, True):
                times[f"{name} {'textured' if t else 'uniform'} dome"].append(
                    r.time_frame(frames_of[t]))
    for r in renderers.values():
        r.release()
    medians = {k: statistics.median(v) for k, v in times.items()}
    return {"scene": "MaterialXTest/basicTextured.usda (Plastic) + a DomeLight",
            "texture": "procedural 512x256 sky (docs/materialx_figures.py _sky)",
            "prefilter_once_s": prefilter_s, "median_ms": medians,
            "ratio_textured_over_uniform": {
                name: medians[f"{name} textured dome"] / medians[f"{name} uniform dome"]
                for name in renderers}}


def benchmarks_section(report: dict) -> str:
    """The MaterialX section of docs/benchmarks.md from this script's report."""
    w, h = report["resolution"]
    lines = ["## MaterialX against UsdPreviewSurface", "",
             f"Written by `docs/materialx_figures.py` (under `flock /work/bench.lock`), not by "
             f"`usdsparkle bench`: the usd-wg MaterialXTest teapot (basicTextured.usda) at "
             f"{w}x{h}, {report['frames']} interleaved frames per configuration, medians; "
             f"{report['machine']}. The MaterialX program against the same material drawn "
             "through its UsdPreviewSurface mapping (`Renderer(materialx=False)`).", "",
             "| teapot material | MaterialX program ms | UsdPreviewSurface ms | ratio |",
             "|---|---|---|---|"]
    labels = {"Plastic": "Plastic (UsdPreviewSurface's MaterialX node: the same material)",
              "BrassTiled": "BrassTiled (standard_surface; its mapping is approximate)"}
    for name, row in report["scenes"].items():
        variant = name.rsplit("(", 1)[-1].rstrip(")")
        m = row["median_ms"]
        lines.append(f"| {labels.get(variant, variant)} | {m['materialx']:.1f} | "
                     f"{m['usdpreviewsurface']:.1f} | "
                     f"{row['ratio_materialx_over_usdpreviewsurface']:.2f}x |")
    dome = report.get("dome")
    if dome:
        m = dome["median_ms"]
        lines += ["", "A textured DomeLight (image-based lighting: prefiltered radiance and "
                  "irradiance maps) against an untextured one, on the Plastic teapot "
                  f"({dome['texture']}); the maps are computed once per texture file "
                  f"({dome['prefilter_once_s']:.1f} s here, numpy) and cached.", "",
                  "| shading | uniform dome ms | textured dome ms | ratio |", "|---|---|---|---|"]
        for name in ("materialx", "usdpreviewsurface"):
            label = "MaterialX program" if name == "materialx" else "UsdPreviewSurface"
            lines.append(f"| {label} | {m[f'{name} uniform dome']:.1f} | "
                         f"{m[f'{name} textured dome']:.1f} | "
                         f"{dome['ratio_textured_over_uniform'][name]:.2f}x |")
    return "\n".join(lines) + "\n"


def _srgb(image: np.ndarray) -> np.ndarray:
    c = np.clip(image[..., :3], 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--assets", default=str(REPO.parent / "shared/assets/usd-wg"))
    parser.add_argument("--frames", type=int, default=15)
    args = parser.parse_args(argv)
    assets = Path(args.assets)
    import OpenImageIO as oiio

    from usdsparkle.render.renderer import Renderer
    from usdsparkle.scene import StageScene

    shots = assets / "test_assets/MaterialXTest/screenshots"
    rows, shading = [], {}
    for variant, (_material, screenshot) in VARIANTS.items():
        shot = oiio.ImageBuf(str(shots / screenshot))
        spec = shot.spec()
        authors = np.asarray(shot.get_pixels(oiio.FLOAT))[..., :3]
        renderer = Renderer(spec.width, spec.height, ssaa=2)
        panels = []
        for sparkle in (False, True):
            scene = StageScene(_teapot(assets, sparkle, variant))
            panels.append(_srgb(renderer.render(scene.frame())["beauty"]))
            shading.update(renderer.stats.shading)
        renderer.release()
        rows.append(np.concatenate([panels[0], authors, panels[1]], axis=1))
    width = min(r.shape[1] for r in rows)
    figure = np.concatenate([r[:, :width] for r in rows], axis=0)
    out = HERE / "images/materialx_teapot.png"
    buf = oiio.ImageBuf(oiio.ImageSpec(figure.shape[1], figure.shape[0], 3, oiio.UINT8))
    buf.set_pixels(oiio.ROI(0, figure.shape[1], 0, figure.shape[0]),
                   np.ascontiguousarray(figure, np.float32))
    tmp = out.with_suffix(".tmp.png")
    buf.write(str(tmp))
    tmp.replace(out)
    print(f"wrote {out} ({figure.shape[1]}x{figure.shape[0]})")

    # Frame times: MaterialX program against the UsdPreviewSurface mapping, interleaved.
    # Plastic is the exact equivalent (the UsdPreviewSurface node, same inputs); brass is
    # standard_surface against its approximate mapping.
    size = (960, 540)
    report = {"resolution": size, "frames": args.frames, "shading": shading,
              "machine": "Mesa llvmpipe (EGL), 2 cores, shared with other work", "scenes": {}}
    for variant in VARIANTS:
        frame = StageScene(_teapot(assets, False, variant)).frame()
        mtlx, preview = Renderer(*size), Renderer(*size, materialx=False)
        for r in (mtlx, preview):
            r.time_frame(frame)  # compile and upload
            r.time_frame(frame)
        times = {"materialx": [], "usdpreviewsurface": []}
        for _ in range(args.frames):
            times["materialx"].append(mtlx.time_frame(frame))
            times["usdpreviewsurface"].append(preview.time_frame(frame))
        mtlx.release()
        preview.release()
        medians = {k: statistics.median(v) for k, v in times.items()}
        report["scenes"][f"MaterialXTest/basicTextured.usda ({variant})"] = {
            "median_ms": medians,
            "ratio_materialx_over_usdpreviewsurface": medians["materialx"]
            / medians["usdpreviewsurface"]}
    report["dome"] = _dome_timing(assets, size, args.frames)
    (HERE / "materialx_timing.json").write_text(json.dumps(report, indent=2) + "\n")
    from usdsparkle.atomic import atomic_path
    from usdsparkle.bench.report import replace_kept_section
    bench = HERE / "benchmarks.md"
    text = replace_kept_section(bench.read_text(), "materialx", "docs/materialx_figures.py",
                                benchmarks_section(report))
    with atomic_path(bench) as tmp:
        tmp.write_text(text)
    print(f"updated {bench}")
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
