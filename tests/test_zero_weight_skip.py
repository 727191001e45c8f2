"""The footprint modes' exact skip: where an instance's point-sample weight alpha' is 0, its
noise and cell (X) are not evaluated. alpha' X is then exactly 0, so turning the skip off must
give the same image bit for bit; and the paper mode's program does not contain the skip."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from usdsparkle.core.params import SparkleParams
from usdsparkle.core import footprint as fp
from usdsparkle.render.renderer import Renderer
from testscenes import sparkle_quad_scene

W, H = 160, 90
PLANE = Path(__file__).resolve().parents[1] / "samples" / "paper" / "plane_1light.usda"


def _point_weights_at_the_centre(params: SparkleParams, rows: int) -> dict[int, float]:
    """alpha' of each grid instance at the image centre of sparkle_quad_scene (camera 1.5 m in
    front of the quad, vertical aperture 36 mm, focal length 50 mm, `rows` rows): the
    docs/quality.md footprint of a pixel-sized square facing the camera (c = 1)."""
    dist = 1.5
    pixel = dist * 0.036 / 0.05 / rows  # metres per pixel on the quad
    z = math.floor(math.log2(0.3 * dist + 3.0) / math.log2(1.3))
    out = {}
    for inst in (0, -1, 1):
        k = params.scale * (1.2 + 5.0 * inst) / (1.3 ** z - 2.0)
        area = (k * pixel) ** 2
        out[inst] = float(fp.point_weight(np.array(area), np.array(1.0), params.tau))
    return out


def _sparkle(scene, size=(W, H), **options):
    renderer = Renderer(*size, **options)
    try:
        image = renderer.render(scene, aovs=("sparkle",))["sparkle"]
        return image, renderer.stats.variant_keys
    finally:
        renderer.release()


def test_the_skip_changes_no_pixel_of_the_default_mode():
    params = SparkleParams(quality="footprint")
    size = (480, 270)
    weights = _point_weights_at_the_centre(params, size[1])
    assert weights[1] == 0.0 < weights[0]  # both regimes are in the image
    scene = sparkle_quad_scene(params)
    skipped, keys_on = _sparkle(scene, size)
    evaluated, keys_off = _sparkle(scene, size, zero_weight_skip=False)
    assert [k.zero_weight_skip for k in keys_on] == [True]
    assert [k.zero_weight_skip for k in keys_off] == [False]
    assert skipped.max() > 0.0
    np.testing.assert_array_equal(skipped, evaluated)


@pytest.mark.parametrize("size", [(W, H), (960, 540)])
def test_the_skip_changes_no_pixel_of_the_paper_plane_in_the_default_mode(size):
    # The paper's plane at grazing angles holds many footprint sizes. At 160x90 the skip
    # leaves no instance with its flakes; at 960x540 instance +1 is skipped everywhere and
    # -1 in some pixels only, so blocks of pixels leave the instance loop at different
    # counts (the shader's per-pixel trip count).
    from usdsparkle.bench.quality import with_sparkle_params
    from usdsparkle.scene import StageScene

    stage = StageScene(str(PLANE))
    scene = with_sparkle_params(stage.frame(stage.frame_range[0]), quality="footprint")
    skipped, _ = _sparkle(scene, size=size)
    evaluated, _ = _sparkle(scene, size=size, zero_weight_skip=False)
    assert skipped.max() > 0.0
    np.testing.assert_array_equal(skipped, evaluated)


def test_the_paper_mode_has_no_skip_and_is_unchanged():
    scene = sparkle_quad_scene(SparkleParams(quality="paper"))
    on = Renderer(W, H)
    off = Renderer(W, H, zero_weight_skip=False)
    try:
        a = on.render(scene, aovs=("sparkle",))["sparkle"]
        b = off.render(scene, aovs=("sparkle",))["sparkle"]
        (key_on,), (key_off,) = on.stats.variant_keys, off.stats.variant_keys
        assert key_on == key_off and key_on.quality == "paper"
        source = on.programs.get(key_on).fragment.text
        assert "QUALITY_SKIP_ZERO_WEIGHT != 0" not in source and "spLevel" not in source
    finally:
        on.release()
        off.release()
    assert a.max() > 0.0
    np.testing.assert_array_equal(a, b)
