"""The paper's peer methods (docs/methods.md): deliot2023 and the hybrid, on both backends.

GL against the float64 reference, variants that contain only their method's code, every new
schema property changing the render, the light-kind rules, the energy of the glint NDF, the
stiff cases, and the author / validate paths of the namespaced inputs.
"""
from __future__ import annotations

import numpy as np
import pytest
from pxr import Usd

from usdsparkle.core.params import METHODS, PARAMETERS, SPEC_BY_NAME, SparkleParams
from usdsparkle.core.pixel_footprint import footprint, pixel_axes
from usdsparkle.reference.deliot2023 import glint_factor, glint_vertices
from usdsparkle.reference.glints import hybrid_near_weight
from usdsparkle.gl_reference import reference_sparkle
from usdsparkle.render import Renderer, VariantKey
from testscenes import sparkle_quad_scene
from usdsparkle.resources import shaders_dir
from usdsparkle.render.preprocess import preprocess
from usdsparkle.scene.types import LightData

PEER_INPUTS = ("deliot:screenSpaceScale", "deliot:logMicrofacetDensity",
               "deliot:microfacetRoughness", "deliot:densityRandomization",
               "hybrid:transitionDistance")
SIZE = 48


def _rel_l1(a, b):
    return float(np.abs(a - b).sum() / max(np.abs(b).sum(), 1e-12))


@pytest.fixture(scope="module")
def renderer():
    return Renderer(SIZE, SIZE)


def _sparkle(renderer, params, **kw):
    return renderer.render(sparkle_quad_scene(params, **kw), aovs=("sparkle",))["sparkle"]


def test_methods_are_registered():
    assert {"deliot2023", "hybrid"} <= set(METHODS)
    for name in PEER_INPUTS:
        assert SPEC_BY_NAME[name].attr_name == f"inputs:sparkle:{name}"
    names = [p.name for p in PARAMETERS]
    assert names.index("hybrid:transitionDistance") < names.index("space")


@pytest.mark.gl
def test_deliot_gl_matches_float64_reference(renderer):
    params = SparkleParams(method="deliot2023")
    scene = sparkle_quad_scene(params)
    gl = renderer.render(scene, aovs=("beauty", "sparkle"))
    ref = reference_sparkle(scene, SIZE, SIZE)
    assert np.isfinite(gl["beauty"]).all() and np.isfinite(gl["sparkle"]).all()
    lit = (ref.max(-1) > 0).mean()
    assert 0.05 < lit < 0.99, lit  # glints, not all or nothing
    assert _rel_l1(gl["sparkle"], ref) < 1e-3
    # The same sample positions with the footprint of pixels twice as large (2 x 2 samples of
    # a SIZE/2 image) give other glints: the comparison can fail.
    wrong = reference_sparkle(scene, SIZE // 2, SIZE // 2, ssaa=2, per_sample=True)
    assert wrong.shape == ref.shape and _rel_l1(gl["sparkle"], wrong) > 0.05


@pytest.mark.gl
def test_hybrid_gl_matches_reference_inside_the_transition(renderer):
    # The quad is 1.5 m away: with D = 1.5 m both parents contribute (w_near = 0.5 at D).
    params = SparkleParams(method="hybrid", hybrid_transition_distance=1.5)
    scene = sparkle_quad_scene(params)
    gl = renderer.render(scene, aovs=("sparkle",))["sparkle"]
    ref = reference_sparkle(scene, SIZE, SIZE)
    assert ref.max() > 0 and _rel_l1(gl, ref) < 2e-3
    deliot = reference_sparkle(sparkle_quad_scene(params.replace(method="deliot2023")), SIZE, SIZE)
    grid = reference_sparkle(sparkle_quad_scene(params.replace(method="multigrid")), SIZE, SIZE)
    assert _rel_l1(ref, deliot) > 0.05 and _rel_l1(ref, grid) > 0.05


@pytest.mark.gl
def test_hybrid_is_its_parents_outside_the_transition(renderer):
    near = _sparkle(renderer, SparkleParams(method="hybrid", hybrid_transition_distance=100.0,
                                                 quality="paper"))
    far = _sparkle(renderer, SparkleParams(method="hybrid", hybrid_transition_distance=0.01,
                                                quality="paper"))
    deliot = _sparkle(renderer, SparkleParams(method="deliot2023"))
    grid = _sparkle(renderer, SparkleParams(method="multigrid", quality="paper"))
    # Near, Deliot's glints with each vertex's counts divided by their expectation (its
    # 1 + floor(normal) count sits up to ~6% above N_b p; with few microfacets per cell, as
    # here, the factor is near 1): the same glints, their brightness moved a little.
    lit = deliot.max(-1) > 1e-6
    assert lit.any() and np.array_equal(lit, near.max(-1) > 1e-6)
    ratio = near[lit].sum() / deliot[lit].sum()
    assert 0.85 < ratio < 1.15 and np.abs(near - deliot).max() > 1e-5, ratio
    assert np.all(near[lit] <= 2.0 * deliot[lit] + 1e-6)
    near_scene = sparkle_quad_scene(SparkleParams(method="hybrid", hybrid_transition_distance=100.0,
                                                  quality="paper"))
    assert _rel_l1(near, reference_sparkle(near_scene, SIZE, SIZE)) < 2e-3
    # Far, the multi-grid flakes brightness-matched to Deliot's mean (docs/methods.md): the
    # same flakes, lit by the GGX lobe instead of Ward's; the reference agrees.
    assert far.max() > 0 and np.mean((far.max(-1) > 0) != (grid.max(-1) > 0)) < 0.005
    assert _rel_l1(far, grid) > 0.05
    scene = sparkle_quad_scene(SparkleParams(method="hybrid", hybrid_transition_distance=0.01,
                                             quality="paper"))
    assert _rel_l1(far, reference_sparkle(scene, SIZE, SIZE)) < 2e-3


def test_hybrid_weight_is_seamless():
    d = np.geomspace(0.1, 100.0, 4001)
    w = hybrid_near_weight(d, 5.0)
    assert w[d <= 5.0 / np.sqrt(2)].min() == 1.0 and w[d >= 5.0 * np.sqrt(2)].max() == 0.0
    step = np.log2(d[1] / d[0])  # smoothstep's slope is at most 1.5 per octave: no jump
    assert np.all(np.diff(w) <= 0) and np.abs(np.diff(w)).max() <= 1.5 * step * 1.001
    assert hybrid_near_weight(np.array([5.0]), 5.0)[0] == pytest.approx(0.5)


def _source(key: VariantKey) -> str:
    return preprocess("surface.frag.glsl", key.defines(), shaders_dir()).text


def test_each_method_compiles_only_its_own_code():
    light = (1, 0, 0, 0, 0)
    deliot = _source(VariantKey(method="deliot2023", lights=light))
    assert "deliotSetup" in deliot
    for marker in ("sparkleIntensity", "sparkleWard", "perlin3", "u_spScale"):
        assert marker not in deliot
    grid = _source(VariantKey(method="multigrid", lights=light, grid_count=3, seed_count=3,
                              jitter=True))
    assert "sparkleIntensity" in grid and "deliotSetup" not in grid and "u_fpPixelX" not in grid
    hybrid = _source(VariantKey(method="hybrid", lights=light, grid_count=3, seed_count=3))
    assert "deliotSetup" in hybrid and "sparkleIntensity" in hybrid and "hybridFarWeight" in hybrid
    assert "hybridFarWeight" not in deliot


@pytest.mark.gl
@pytest.mark.parametrize("name, value", [
    ("deliot:screenSpaceScale", 4.0), ("deliot:logMicrofacetDensity", 14.0),
    ("deliot:microfacetRoughness", 0.2), ("deliot:densityRandomization", 0.0),
    ("hybrid:transitionDistance", 1.2)])
def test_every_peer_property_changes_the_render(renderer, name, value):
    method = "hybrid" if name.startswith("hybrid:") else "deliot2023"
    base = SparkleParams(method=method, hybrid_transition_distance=1.8)
    changed = base.replace(**{SPEC_BY_NAME[name].field: value})
    a, b = _sparkle(renderer, base), _sparkle(renderer, changed)
    assert a.max() > 0 and _rel_l1(b, a) > 0.01, name


@pytest.mark.gl
def test_deliot_glints_only_under_delta_lights(renderer):
    dome = [LightData("/Dome", "dome", (1.0, 1.0, 1.0))]
    rect = [LightData("/Rect", "rect", (30.0, 30.0, 30.0), position=(0.0, 0.0, 1.4),
                      direction=(0.0, 0.0, -1.0), width=0.2, height=0.2)]
    distant = [LightData("/Sun", "distant", (3.0, 3.0, 3.0), direction=(-0.2, -0.3, -1.0))]
    assert _sparkle(renderer, SparkleParams(method="deliot2023"), lights=dome).max() == 0.0
    assert _sparkle(renderer, SparkleParams(method="deliot2023"), lights=rect).max() == 0.0
    assert _sparkle(renderer, SparkleParams(method="deliot2023"), lights=distant).max() > 0.0
    # Under the hybrid the multi-grid flakes take the lights Deliot cannot.
    hybrid = _sparkle(renderer, SparkleParams(method="hybrid", hybrid_transition_distance=100.0,
                                                quality="paper"),
                      lights=dome)
    grid = _sparkle(renderer, SparkleParams(method="multigrid", quality="paper"), lights=dome)
    assert grid.max() > 0
    np.testing.assert_allclose(hybrid, grid, rtol=1e-5, atol=1e-6)


def test_glint_ndf_mean_converges_to_the_smooth_lobe():
    # E[G] = p: with many microfacets per cell the mean of G over random points is p, up to
    # the bias of the binomial's normal approximation (1 + floor(N(mean, sd)), a few percent).
    rng = np.random.default_rng(3)
    S = 20000
    st = rng.uniform(-5.0, 5.0, (S, 2))
    dsx, dsy = np.tile([2e-3, 0.0], (S, 1)), np.tile([0.0, 2e-3], (S, 1))
    slope = rng.uniform(-0.5, 0.5, (S, 2))
    dense = SparkleParams(deliot_log_microfacet_density=20.0)
    G = glint_factor(glint_vertices(st, dsx, dsy, dense), slope, np.full(S, 0.02), dense)
    assert abs(G.mean() / 0.02 - 1.0) < 0.06
    sparse = SparkleParams(deliot_log_microfacet_density=8.0)
    vertices = glint_vertices(st, dsx, dsy, sparse)
    G = glint_factor(vertices, slope, np.full(S, 0.02), sparse)
    # Few, bright glints; a vertex counts at most max(N_b, 1) of its N microfacets.
    assert 0 < (G > 0).mean() < 0.1
    assert G.max() <= max(1.0, 1.0 / vertices.count.min()) and G.max() > 1.0


def test_footprint_is_the_pixel_step_on_a_facing_plane():
    from usdsparkle.scene.types import CameraData, look_at
    camera = CameraData("/C", look_at((0.0, 0.0, 2.0), (0.0, 0.0, 0.0)), focal_length=0.05,
                        horizontal_aperture=0.036, vertical_aperture=0.036)
    ex, ey, depth_axis = pixel_axes(camera, 100, 100)
    rel = np.array([[0.0, 0.0, -2.0]])
    dPx, dPy = footprint(rel, np.array([[0.0, 0.0, 1.0]]), ex, ey, rel @ depth_axis)
    step = 2.0 * 0.036 / 0.05 / 100  # depth * aperture / focal / pixels
    np.testing.assert_allclose(dPx, [[step, 0.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(dPy, [[0.0, -step, 0.0]], atol=1e-12)
    # Tilting the plane by 60 degrees about Y stretches x by 1 / cos 60 = 2.
    n = np.array([[np.sin(np.pi / 3), 0.0, np.cos(np.pi / 3)]])
    dPx, _ = footprint(rel, n, ex, ey, rel @ depth_axis)
    assert np.linalg.norm(dPx) == pytest.approx(2.0 * step)


def test_author_sets_a_namespaced_input(cli_runner, tmp_path):
    from usdsparkle.material import read_sparkle_params
    from usdsparkle_cli.main import cli
    target = tmp_path / "glints.usda"
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Glints", "--create",
                                "--set", "method=deliot2023",
                                "--set", "deliot:screenSpaceScale=2"])
    assert r.exit_code == 0, r.output
    stage = Usd.Stage.Open(str(target))
    prim = stage.GetPrimAtPath("/Looks/Glints")
    assert prim.GetAttribute("inputs:sparkle:deliot:screenSpaceScale").Get() == 2.0
    params = read_sparkle_params(prim)
    assert params.method == "deliot2023" and params.deliot_screen_space_scale == 2.0
    bad = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Glints",
                                  "--set", "deliot:microfacetRoughness=0"])
    assert bad.exit_code == 2 and "deliot:microfacetRoughness" in bad.output


def test_validator_range_rule_covers_the_peer_inputs(tmp_path):
    from usdsparkle.validation.sparkle_rules import check_input_ranges
    path = tmp_path / "bad.usda"
    path.write_text('#usda 1.0\n(\n    metersPerUnit = 1\n)\n\ndef Material "Glints" (\n'
                    '    prepend apiSchemas = ["SparkleMaterialAPI"]\n)\n{\n'
                    '    float inputs:sparkle:deliot:logMicrofacetDensity = 80\n'
                    '    float inputs:sparkle:hybrid:transitionDistance = -1\n}\n')
    stage = Usd.Stage.Open(str(path))
    from pxr import UsdValidation
    found = check_input_ranges(stage.GetPrimAtPath("/Glints"),
                               UsdValidation.ValidationTimeRange())
    attrs = {p.attribute for p in found}
    assert attrs == {"inputs:sparkle:deliot:logMicrofacetDensity",
                     "inputs:sparkle:hybrid:transitionDistance"}, attrs


@pytest.mark.gl
def test_uber_program_draws_the_glint_methods_like_the_specialised_one(renderer):
    scene = sparkle_quad_scene(SparkleParams(method="hybrid", hybrid_transition_distance=1.5))
    special = renderer.render(scene, aovs=("sparkle",))["sparkle"]
    uber = Renderer(SIZE, SIZE, uber=True).render(scene, aovs=("sparkle",))["sparkle"]
    assert special.max() > 0
    np.testing.assert_allclose(uber, special, rtol=1e-4, atol=1e-6)
