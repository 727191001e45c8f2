"""Golden images of a small corpus (issue 15): usd-wg test assets (skipped where ../shared is
absent) and stages the tests generate, each rendered as `usdsparkle render` would (its camera
or the framing camera, the default light where it has none) and compared with a committed
golden per pixel. tests/goldens/README.md says what each golden shows and, where usd-wg ships
the authors' screenshot, how close the render comes to it.

Goldens are this renderer's own images, checked by eye when made; regenerate them after an
intended change of the look with

    USDSPARKLE_UPDATE_GOLDENS=1 python -m pytest tests/test_asset_corpus.py

(those runs skip every case, naming the files written).
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

import usdsparkle  # noqa: F401  (registers the schema before any other USD use)

from conftest import USD_WG
from imagecompare import assert_images_close
from usdsparkle.render import Renderer
from usdsparkle.scene import StageScene

pytestmark = pytest.mark.gl
GOLDENS = Path(__file__).resolve().parent / "goldens"
WIDTH, HEIGHT = 96, 72
# Per-pixel tolerance (linear radiance, any channel, alpha included) and the fraction of
# pixels allowed beyond it: rasterisation may move an edge by a pixel between drivers.
THRESHOLD = 0.02
MAX_FRACTION = 0.01

# (golden name, file under usd-wg, time code or None for the start)
# NormalsTextureBiasAndScale is drawn through its own camera (`render --camera Camera`), as
# the authors' screenshot is: by default, like usdrecord, a stage without `main_cam` is framed.
ASSET_CAMERAS = {"normal_map_bias_scale": "Camera"}
USD_WG_CASES = [
    ("teapot_green", "full_assets/Teapot/Teapot.usd", None),
    ("common_teapot", "test_assets/_common/teapot.usda", None),
    ("common_axis", "test_assets/_common/axis.usda", None),
    ("alpha_blend_modes", "test_assets/AlphaBlendModeTest/AlphaBlendModeTest.usd", None),
    ("texture_coordinates", "test_assets/TextureCoordinateTest/TextureCoordinateTest.usda", None),
    ("normal_map_bias_scale",
     "test_assets/NormalsTextureBiasAndScale/NormalsTextureBiasAndScale.usda", None),
    ("rigged_simple_f20", "test_assets/USDZ/RiggedSimple/RiggedSimple.usdz", 20),
    ("rigged_figure_f15", "test_assets/USDZ/RiggedFigure/RiggedFigure.usdz", 15),
    ("cesium_man_f24", "test_assets/USDZ/CesiumMan/CesiumMan.usdz", 24),
]


def render(source, time=None, camera=None) -> np.ndarray:
    renderer = Renderer(WIDTH, HEIGHT)
    try:
        return renderer.render(StageScene(source, camera=camera).frame(time))["beauty"]
    finally:
        renderer.release()


def _read(path: Path) -> np.ndarray:
    buf = oiio.ImageBuf(str(path))
    pixels = buf.get_pixels(oiio.FLOAT)
    assert pixels is not None and not buf.has_error, f"{path}: {buf.geterror()}"
    return np.asarray(pixels, np.float32).reshape(HEIGHT, WIDTH, 4)


def _write(path: Path, image: np.ndarray) -> None:
    spec = oiio.ImageSpec(WIDTH, HEIGHT, 4, oiio.HALF)
    spec.attribute("compression", "zip")
    buf = oiio.ImageBuf(spec)
    buf.set_pixels(oiio.ROI(0, WIDTH, 0, HEIGHT, 0, 1, 0, 4), np.ascontiguousarray(image))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.exr")
    assert buf.write(str(tmp)), buf.geterror()
    os.replace(tmp, path)


def check_golden(name: str, image: np.ndarray) -> None:
    assert np.isfinite(image).all()
    golden = GOLDENS / f"{name}.exr"
    if os.environ.get("USDSPARKLE_UPDATE_GOLDENS"):
        _write(golden, image)
        pytest.skip(f"golden written: {golden}")
    assert golden.is_file(), f"{golden} missing (USDSPARKLE_UPDATE_GOLDENS=1 makes it)"
    # The golden is stored as half floats: compare against what it can hold.
    assert_images_close(image, _read(golden), f"golden_{name}", threshold=THRESHOLD,
                        max_fraction=MAX_FRACTION)


@pytest.mark.parametrize("name, relative, time", USD_WG_CASES, ids=[c[0] for c in USD_WG_CASES])
def test_usd_wg_asset_matches_its_golden(usd_wg_assets, name, relative, time):
    image = render(str(usd_wg_assets / relative), time, ASSET_CAMERAS.get(name))
    assert (image[..., 3] > 0.5).mean() > 0.01  # something is in view
    check_golden(name, image)


def test_teapot_shows_its_green_display_color(usd_wg_assets):
    """Independent of the golden: the Teapot's Ceramic material reads displayColor through a
    UsdPrimvarReader_float3, and its default shading variant makes that lime green."""
    image = render(str(usd_wg_assets / "full_assets/Teapot/Teapot.usd"))
    covered = image[..., 3] > 0.5
    r, g, b = np.median(image[covered][:, :3], axis=0)
    assert g > 1.5 * r and g > 10 * b


def test_generated_skinned_bar_matches_its_golden(tmp_path):
    from test_skinning import skinned_bar_stage
    from pxr import Gf, UsdGeom

    stage = skinned_bar_stage(tmp_path / "bar.usda")
    cam = UsdGeom.Camera.Define(stage, "/main_cam")
    cam.AddTranslateOp().Set(Gf.Vec3d(0.0, 2.5, 16.0))
    cam.CreateClippingRangeAttr(Gf.Vec2f(0.5, 100.0))
    stage.GetRootLayer().Save()
    check_golden("generated_skinned_bar_f10", render(str(tmp_path / "bar.usda"), 10))


def test_generated_cm_stage_matches_its_golden():
    from test_asset_look import ball_stage

    check_golden("generated_cm_balls", render(ball_stage(0.01, 1.0, camera=False)))
