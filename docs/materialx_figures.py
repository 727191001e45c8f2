"""The MaterialX figure and frame-time comparison of docs/materialx.md.

    flock /work/bench.lock python docs/materialx_figures.py [--assets ../shared/assets/usd-wg]

Renders the usd-wg MaterialXTest teapot (basicTextured.usda, its default BrassTiled variant:
a MaterialX standard_surface from a referenced .mtlx) with the default lights (the asset has no
DomeLight), the same teapot with a SparkleMaterialAPI authored over its brass in an in-memory
layer, and puts them beside the authors' usdview screenshot (docs/images/materialx_teapot.png).
Then times frames of the teapot drawn with its MaterialX program against the same material
drawn through its UsdPreviewSurface mapping (Renderer(materialx=False)), interleaved, and
prints the figures docs/materialx.md quotes (docs/materialx_timing.json).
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
    from usdsparkle.params import SparkleParams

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
    (HERE / "materialx_timing.json").write_text(json.dumps(report, indent=2) + "\n")
    print(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
