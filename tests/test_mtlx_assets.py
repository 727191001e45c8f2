"""The usd-wg MaterialXTest assets render with their authors' colours: the plastic sphere and
teapot against the authors' usdview screenshots beside them (chromaticity of the lit surface:
usdview lit them with a bright outdoor dome, usdsparkle with its default headlight, so only
the colour, not the brightness, can agree). A material that fell back to displayColor grey
(r = g = b) is 0.13 away; the bound is 0.02."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

MTLX_TEST = Path(__file__).resolve().parents[2] / "shared/assets/usd-wg/test_assets/MaterialXTest"
pytestmark = [pytest.mark.gl, pytest.mark.skipif(
    not MTLX_TEST.is_dir(), reason=f"shared MaterialXTest assets not found at {MTLX_TEST}")]
MAX_CHROMA_ERROR = 0.02


def _srgb(c: np.ndarray) -> np.ndarray:
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * c ** (1 / 2.4) - 0.055)


def _chroma(rgb: np.ndarray) -> np.ndarray:
    m = np.asarray(rgb, np.float64).reshape(-1, 3).mean(axis=0)
    return m / m.sum()


def _screenshot_patch(name: str, rows: slice, cols: slice) -> np.ndarray:
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(str(MTLX_TEST / "screenshots" / name))
    return np.asarray(buf.get_pixels(oiio.FLOAT))[rows, cols, :3]


@pytest.mark.parametrize("usda, variant, screenshot, rows, cols", [
    # a patch of the sphere's body, clear of its highlights (viewport 913x830 window grab)
    ("basic.usda", None, "basic.png", slice(330, 370), slice(580, 620)),
    # the teapot's belly (785x451 viewport)
    ("basicTextured.usda", "Plastic", "basicTextured_plastic.png", slice(270, 315),
     slice(353, 432)),
])
def test_plastic_has_the_colour_of_the_authors_screenshot(usda, variant, screenshot, rows, cols):
    from pxr import Usd

    from usdsparkle.render.renderer import Renderer
    from usdsparkle.scene import StageScene
    stage = Usd.Stage.Open(str(MTLX_TEST / usda))
    if variant:  # chosen in the session layer: the asset's own layers stay as on disk
        with Usd.EditContext(stage, stage.GetSessionLayer()):
            stage.GetPrimAtPath("/Teapot").GetVariantSet("materialvariants").SetVariantSelection(
                variant)
    renderer = Renderer(96, 72)
    try:
        image = renderer.render(StageScene(stage).frame())["beauty"]
        assert "MaterialXGenGlsl program" in renderer.stats.shading[
            "/MaterialX/Materials/USD_Plastic"]
    finally:
        renderer.release()
    covered = _srgb(image[..., :3][image[..., 3] > 0.99])
    brightness = covered.sum(axis=-1)
    lit = covered[brightness > np.percentile(brightness, 40)]  # the side the headlight lights
    theirs = _chroma(_screenshot_patch(screenshot, rows, cols))
    ours = _chroma(lit)
    assert np.abs(ours - theirs).max() <= MAX_CHROMA_ERROR, (ours, theirs)
    assert np.abs(theirs - 1.0 / 3.0).max() > 5 * MAX_CHROMA_ERROR  # the check can fail
