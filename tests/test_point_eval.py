"""The GLSL shader files and the float64 reference at chosen extreme points (N.V and N.L of
1e-6, 1e-4, 1e-2; t.t down to 1e-14; tangents of length 1e-3 and 1e3; roughness 1e-6), for
every method: tests/point_eval.py."""
import shutil
from pathlib import Path

import numpy as np
import pytest

from usdsparkle.core.params import METHODS, SparkleParams
from point_eval import PointEvaluator, compare_points, extreme_points

SHADERS = Path(__file__).resolve().parents[1] / "shaders"
SPARKLE_METHODS = [m for m in METHODS if m != "none"]
# A flake's intensity near its edge, ((tau - delta) / tau)^falloff, turns the shader's own
# float32 steps (the jitter multiplies the noise's rounding by p_n = 100) into a few percent:
# at most this fraction of the resolvable points may fall outside the reference's range.
# Ward's s has no such edge: it must agree at every resolvable point.
MAX_EDGE_FRACTION = 0.05
MATERIALS = {
    # Anisotropic, so that the tangent frame the guards choose changes the answer.
    "anisotropic": dict(roughness_x=0.2, roughness_y=0.5),
    "roughness-1e-6": dict(roughness_x=1e-6, roughness_y=1e-6),
}


@pytest.fixture(scope="module")
def evaluator():
    return PointEvaluator()


@pytest.fixture(scope="module")
def points():
    return extreme_points()


def _labels(comparison, wanted):
    return [p.label for p, ok, r in zip(comparison.points, comparison.resolvable,
                                          comparison.ref.max(axis=-1))
            if ok and r > 0 and wanted in p.label]


@pytest.mark.parametrize("material", sorted(MATERIALS))
@pytest.mark.parametrize("method", SPARKLE_METHODS)
def test_glsl_and_reference_agree_at_the_extremes(evaluator, points, method, material):
    params = SparkleParams(method=method, **MATERIALS[material])
    c = compare_points(evaluator, params, points)
    assert c.finite, "NaN or Inf at a chosen point"
    assert not c.ward_disagreeing(), c.ward_disagreeing()
    if not (method == "chermain2020" and material == "roughness-1e-6"):
        assert c.lit() > 0  # (chermain2020's glints are 4e-8 wide in slope there: float32 noise)
    compared = int(c.resolvable.sum())
    assert len(c.disagreeing()) <= MAX_EDGE_FRACTION * compared, (c.disagreeing(), compared)
    if material == "anisotropic":
        # The comparison reaches every named extreme with a lit, resolvable point.
        for extreme in ("nv=1e-06", "nl=0.0001", "tt=1e-14", "|T|=0.001", "|T|=1000"):
            if extreme == "nv=1e-06" and method not in ("multigrid", "wang2016", "hybrid"):
                continue  # the glint methods' clamp is their own (their tests)
            assert _labels(c, extreme), (method, extreme)
    else:
        # Roughness 1e-6 leaves only the mirror direction lit: its peak must still agree.
        if method != "chermain2020":
            assert _labels(c, "H=N"), method


def _mutated_shaders(tmp_path, file, old, new):
    folder = tmp_path / "shaders"
    shutil.copytree(SHADERS, folder)
    text = (folder / file).read_text()
    assert old in text
    (folder / file).write_text(text.replace(old, new))
    return folder


@pytest.mark.parametrize("bug", ["no N.V clamp", "absolute tangent test"])
def test_the_comparison_catches_a_guard_that_differs(tmp_path, points, bug):
    """A shader without Ward's N.V clamp (as it once was), or with the absolute tangent test,
    must fail at the points made for it."""
    if bug == "no N.V clamp":
        folder = _mutated_shaders(tmp_path, "sparkle.glsl", "log(max(NV, SPARKLE_NV_MIN))",
                                  "log(NV)")
        expected = "nv=1e-06"
    else:
        folder = _mutated_shaders(tmp_path, "common.glsl",
                                  "tt > 1e-12 * dot(candidate, candidate) && tt > 1e-36",
                                  "tt > 1e-12")
        expected = "|T|=0.001"
    params = SparkleParams(method="multigrid", **MATERIALS["anisotropic"])
    c = compare_points(PointEvaluator(search_dir=folder), params, points)
    bad = c.ward_disagreeing()  # the agreement test above allows none
    assert any(expected in label for label in bad), bad


def test_point_set_covers_the_issue_extremes(points):
    labels = " ".join(p.label for p in points)
    for cosine in ("1e-06", "0.0001", "0.01"):
        assert f"nv={cosine}" in labels and f"nl={cosine}" in labels
    assert "tt=1e-14" in labels and "|T|=0.001" in labels and "|T|=1000" in labels
    # The N.V of the points is the one named (the float64 construction).
    for p in points:
        if "nv=1e-06" in p.label:
            assert float(np.dot(p.N, p.V)) == pytest.approx(1e-6, rel=1e-6)
