"""Quality modes of the multigrid method (docs/quality.md): footprint, smoothlod, filtered.

The paper mode is the canonical model (tests/test_reference.py and test_render_*.py); here:
the expected-value table, the footprint axes, the reduction of every mode to the paper's
method where it must, the LOD blend's continuity, and GL against the float64 reference.
"""
import re

import numpy as np
import pytest

from usdsparkle.core.params import QUALITIES, SparkleParams
from usdsparkle.core import footprint as fp
from usdsparkle.reference.sparkle import LOG2_1_3, lod_levels, sparkle_intensity
from usdsparkle.resources import shaders_dir
from usdsparkle.core.metrics import relative_l1
from usdsparkle.stability import run_all
from usdsparkle.stiff_cases import CASE_BY_NAME, plane_scene

NEW_MODES = tuple(q for q in QUALITIES if q != "paper")


def test_qualities_are_the_schema_tokens():
    from usdsparkle.core.params import SPEC_BY_NAME
    assert QUALITIES[0] == "paper"
    assert SPEC_BY_NAME["quality"].tokens == QUALITIES
    with pytest.raises(ValueError, match="quality"):
        SparkleParams(quality="best")


def test_shader_constants_match_the_python_table():
    text = (shaders_dir() / "sparkle_quality.glsl").read_text()
    defines = dict(re.findall(r"#define (SP_\w+) ([\d.]+)", text))
    assert int(defines["SP_C_NODES"]) == fp.C_NODES
    assert int(defines["SP_HARMONICS"]) == fp.HARMONICS
    assert float(defines["SP_SIGMA_MAX"]) == fp.SIGMA_MAX
    assert float(defines["SP_C_MIN"]) == fp.C_MIN
    assert float(defines["SP_KAPPA"]) == fp.KAPPA
    assert float(re.search(r"#define SP_AREA_MIN (\S+)", text).group(1)) == fp.AREA_MIN
    assert (float(defines["SP_ALPHA_LO"]), float(defines["SP_ALPHA_HI"])) == fp.ALPHA_CUT


@pytest.mark.parametrize("falloff", [1.0, 3.0])
def test_table_volume_mean_matches_the_analytic_ball(falloff):
    # scale 40: R = sqrt(tau) = 0.146 < 0.25, the flake never leaves its cell; c = 1: no stretch.
    params = SparkleParams(scale=40.0, falloff=falloff)
    table = fp.mean_table(params)
    assert table[-1, -1] == pytest.approx(fp.flake_mean_analytic(params.tau, falloff), rel=0.01)
    # The stretch 1/c makes the unclipped flake 1/c times bigger: c = 0.5 doubles its mean.
    assert table[8, -1] == pytest.approx(2.0 * table[-1, -1], rel=0.02)


def test_layer_mean_depends_on_where_the_plane_cuts_the_cell():
    table = fp.mean_table(SparkleParams())
    layer = np.diff(table[16]) * fp.H_BINS  # H(h) per bin at c = 1
    volume = table[16, -1]
    assert layer[0] < 0.01 * volume  # the cell's walls: flake centres lie in [0.25, 0.75]
    assert layer[15] > 1.8 * volume  # mid-cell: about twice the volume mean
    # The Fourier form: a wide box over h gives the volume mean; a one-bin box the bin's mean
    # (6 harmonics keep it to 1% of the volume mean), and it is never negative.
    fourier = fp.fourier_table(SparkleParams())
    assert fp.layer_box_mean(fourier, 0.3, 500.0, 1.0) == pytest.approx(volume, rel=1e-3)
    centres = (np.arange(fp.H_BINS) + 0.5) / fp.H_BINS
    binned = fp.layer_box_mean(fourier, centres, 1.0 / fp.H_BINS, 1.0)
    np.testing.assert_allclose(binned, layer, atol=0.01 * volume)
    assert fp.layer_box_mean(fourier, np.linspace(0, 1, 101), 0.0, 0.5).min() >= 0.0


def _plane_points(n, normal, rng):
    """n random points of the plane through 0 with `normal`, 1 m around."""
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    a = np.cross(normal, [0.3, 0.5, 0.8])
    a /= np.linalg.norm(a)
    b = np.cross(normal, a)
    u, v = rng.uniform(-1.0, 1.0, (2, n))
    return u[:, None] * a + v[:, None] * b, normal, a


@pytest.mark.parametrize("normal", [(0.0, 1.0, 0.0), (0.31, 0.87, 0.42)])
def test_expected_value_is_the_mean_of_the_paper_point_samples(normal):
    # A wide footprint replaces each flake term by its expected value: over the plane it must
    # average what the paper's point samples average (axis-aligned: the layer mean at
    # h = fract(p_y); tilted: the volume mean).
    rng = np.random.default_rng(4)
    P, n, tangent = _plane_points(40000, normal, rng)
    C = 1.2 * n + 2.0 * tangent  # about 30 degrees above the plane, as the paper's scenes
    params = SparkleParams(quality="paper")
    paper = sparkle_intensity(P, C, n, params)
    wide = (np.tile(np.cross(n, [0.0, 0.0, 1.0]) * 0.5, (len(P), 1)),
            np.tile(np.cross(n, [1.0, 0.0, 0.0]) * 0.5, (len(P), 1)))
    aware = sparkle_intensity(P, C, n, params.replace(quality="footprint"), footprint=wide)
    assert aware.std() < 0.5 * paper.std()  # a smoother sheen ...
    assert aware.mean() == pytest.approx(paper.mean(), rel=0.03)  # ... of the same brightness


@pytest.mark.parametrize("quality", ["footprint", "filtered"])
def test_zero_footprint_is_the_point_sample(quality):
    rng = np.random.default_rng(1)
    P = np.c_[rng.uniform(-1, 1, 3000), np.zeros(3000), rng.uniform(-1, 1, 3000)]
    C, N = np.array([0.0, 1.2, 2.0]), np.array([0.0, 1.0, 0.0])
    params = SparkleParams(color_variation=0.5)
    point = sparkle_intensity(P, C, N, params.replace(quality="smoothlod" if quality == "filtered"
                                                      else "paper"), return_rgb=True)
    aware = sparkle_intensity(P, C, N, params.replace(quality=quality), return_rgb=True)
    np.testing.assert_array_equal(aware, point)


def test_lod_blend_is_continuous_where_the_paper_pops():
    # Level boundary x = 5: dist = (2^(5 log2 1.3) - 3) / 0.3, approached from both sides.
    boundary = (2.0 ** (5 * LOG2_1_3) - 3.0) / 0.3
    rng = np.random.default_rng(2)
    P = np.c_[rng.uniform(-1, 1, 4000), np.zeros(4000), rng.uniform(-1, 1, 4000)]
    C, N = np.array([0.0, 1.2, 2.0]), np.array([0.0, 1.0, 0.0])
    jumps = {}
    for quality in ("paper", "smoothlod"):
        params = SparkleParams(quality=quality)
        below = sparkle_intensity(P, C, N, params, dist=np.full(4000, boundary * (1 - 1e-9)))
        above = sparkle_intensity(P, C, N, params, dist=np.full(4000, boundary * (1 + 1e-9)))
        jumps[quality] = np.abs(above - below).mean() / below.mean()
    assert jumps["paper"] > 0.5  # the whole pattern changes at once
    assert jumps["smoothlod"] < 1e-3
    (z0, w0), (z1, w1) = lod_levels(np.array([boundary * (1 + 1e-9)]), smooth=True)
    assert z0[0] == 5 and z1[0] == 6 and w0[0] == pytest.approx(1.0)


def test_footprint_axes_of_an_orthographic_view_are_the_sample_spacing():
    from usdsparkle.reference.image import sample_geometry
    from usdsparkle.render.visibility import render_visibility
    from usdsparkle.scene.types import look_at
    scene = plane_scene(SparkleParams(), eye=(0.0, 3.0, 0.0), target=(0.0, 0.0, 0.0))
    scene.camera.projection = "orthographic"
    scene.camera.camera_to_world = look_at((0.0, 3.0, 0.0), (0.0, 0.0, 0.0), up=(0.0, 0.0, -1.0))
    w, h = 40, 20
    geo = sample_geometry(scene, render_visibility(scene, w, h, 1), 0)
    spacing = scene.camera.vertical_aperture / h  # square samples: the vertical aperture rules
    np.testing.assert_allclose(np.abs(geo.dPdx), np.tile([spacing, 0, 0], (len(geo.P), 1)),
                               atol=1e-12)
    np.testing.assert_allclose(np.abs(geo.dPdy), np.tile([0, 0, spacing], (len(geo.P), 1)),
                               atol=1e-12)


def test_paper_variant_carries_no_quality_code():
    from usdsparkle.render.preprocess import preprocess
    from usdsparkle.render.variants import VariantKey
    base = dict(method="multigrid", lights=(1, 0, 0, 0, 0), jitter=True, grid_count=3,
                seed_count=3)
    paper = preprocess("surface.frag.glsl", VariantKey(**base).defines(), shaders_dir()).text
    filtered = preprocess("surface.frag.glsl", VariantKey(**base, quality="filtered").defines(),
                          shaders_dir()).text
    assert "sparkleIntensityQuality" not in paper and "dFdxFine" not in paper
    assert "sparkleIntensityQuality" in filtered


@pytest.fixture(scope="module")
def quality_results():
    cases = tuple(CASE_BY_NAME[n] for n in (
        "paper-defaults", "camera-on-surface", "grazing-view", "tau-above-1",
        "far-origin-world", "zero-length-normals"))
    return run_all(SparkleParams(color_variation=0.3), cases=cases, qualities=NEW_MODES)


def test_gl_agrees_with_the_reference_in_every_new_mode(quality_results):
    assert {r.quality for r in quality_results} == set(NEW_MODES)
    for r in quality_results:
        assert r.passed, (r.quality, r.name, r.why)
        assert r.max_rel_error <= CASE_BY_NAME[r.name].tolerance, (r.quality, r.name)


def test_new_modes_differ_from_the_paper_image():
    # Guards the comparison above against a renderer that ignores the quality token.
    from usdsparkle.render.renderer import Renderer
    renderer = Renderer(96, 64)
    paper = renderer.render(plane_scene(SparkleParams(quality="paper")),
                            aovs=("sparkle",))["sparkle"]
    for quality in NEW_MODES:
        image = renderer.render(plane_scene(SparkleParams(quality=quality)),
                                aovs=("sparkle",))["sparkle"]
        assert relative_l1(image, paper.astype(np.float64)) > 0.2, quality


def test_uber_shader_draws_the_filtered_mode_like_its_variant():
    from usdsparkle.render.renderer import Renderer
    scene = plane_scene(SparkleParams(quality="filtered"))
    special = Renderer(64, 48).render(scene, aovs=("sparkle",))["sparkle"]
    uber = Renderer(64, 48, uber=True).render(scene, aovs=("sparkle",))["sparkle"]
    assert relative_l1(uber, special.astype(np.float64)) < 2e-3


@pytest.mark.gl
def test_the_default_weight_curve_errs_no_more_than_the_earlier_one_at_960x540(monkeypatch):
    # The paper's plane at 960x540, where the earlier cut (0.05, 0.1) left every instance
    # with weight > 0: the mode's float64 image at 1 sample per pixel on the bench's 48
    # sampled windows, against the converged paper reference there (8 x 8 samples here).
    from pathlib import Path

    from usdsparkle.bench.quality import with_sparkle_params
    from usdsparkle.bench.studies import sampled_reference, window_grid
    from usdsparkle.core.metrics import relative_rmse
    from usdsparkle.scene.loader import load_scene

    view = (960, 540)
    plane = Path(__file__).resolve().parents[1] / "samples" / "paper" / "plane_1light.usda"
    scene = load_scene(str(plane), aspect=view[0] / view[1])
    windows = window_grid(view)
    converged = sampled_reference(with_sparkle_params(scene, quality="paper"), view, windows, 8)
    footprint = with_sparkle_params(scene, quality="footprint")
    default = sampled_reference(footprint, view, windows, 1)
    monkeypatch.setattr(fp, "ALPHA_CUT", (0.05, 0.1))
    earlier = sampled_reference(footprint, view, windows, 1)
    assert np.all(np.isfinite(default)) and not np.allclose(default, earlier)
    assert relative_rmse(default[None], converged[None]) <= relative_rmse(earlier[None],
                                                                          converged[None])
