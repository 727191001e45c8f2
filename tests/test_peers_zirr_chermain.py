"""zirr2016 and chermain2020 (docs/methods.md): GL against the float64 reference, variants that
hold only their method's code, the convergence of each glint NDF to its smooth lobe, the
light-kind rule, the stiff cases and the uber program."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from usdsparkle.core.params import METHODS, PARAMETERS, SPEC_BY_NAME, SparkleParams
from usdsparkle.gl_reference import reference_sparkle
from usdsparkle.reference.zirr2016 import glint_ndf as zirr_ndf
from usdsparkle.reference.zirr2016 import lobe_alphas, zirr_patches
from usdsparkle.render import Renderer, VariantKey
from usdsparkle.render.preprocess import preprocess
from testscenes import sparkle_quad_scene
from usdsparkle.resources import shaders_dir
from usdsparkle.scene.types import LightData

NEW_METHODS = ("zirr2016", "chermain2020")
NEW_INPUTS = ("zirr:microRoughness", "zirr:logMicrodetailDensity",
              "chermain:logMicrofacetDensity", "chermain:microfacetRelativeArea",
              "chermain:densityRandomization")
SIZE = 48
REPO = Path(__file__).resolve().parents[1]


def _rel_l1(a, b):
    return float(np.abs(a - b).sum() / max(np.abs(b).sum(), 1e-12))


@pytest.fixture(scope="module")
def renderer():
    return Renderer(SIZE, SIZE)


def test_methods_and_inputs_are_registered():
    assert set(NEW_METHODS) <= set(METHODS)
    names = [p.name for p in PARAMETERS]
    for name in NEW_INPUTS:
        assert SPEC_BY_NAME[name].attr_name == f"inputs:sparkle:{name}"
        assert names.index(name) < names.index("space")
        # tests/test_params_effect.py runs each input under the method its prefix names.
        assert next(m for m in METHODS if m.startswith(name.split(":")[0])) in NEW_METHODS
    with pytest.raises(ValueError, match="chermain:microfacetRelativeArea"):
        SparkleParams(chermain_microfacet_relative_area=0.0)


@pytest.mark.gl
@pytest.mark.parametrize("method", NEW_METHODS)
def test_gl_matches_float64_reference(renderer, method):
    scene = sparkle_quad_scene(SparkleParams(method=method))
    gl = renderer.render(scene, aovs=("beauty", "sparkle"))
    ref = reference_sparkle(scene, SIZE, SIZE)
    assert np.isfinite(gl["beauty"]).all() and np.isfinite(gl["sparkle"]).all()
    # Glints, not a smooth lobe: far from the converged image (a huge density).
    field = SPEC_BY_NAME["zirr:logMicrodetailDensity" if method == "zirr2016"
                         else "chermain:logMicrofacetDensity"].field
    smooth = reference_sparkle(sparkle_quad_scene(SparkleParams(method=method, **{field: 40.0})),
                               SIZE, SIZE)
    assert ref.max() > 0 and _rel_l1(ref, smooth) > 0.3, _rel_l1(ref, smooth)
    assert _rel_l1(gl["sparkle"], ref) < 1e-3
    # The same samples with the footprint of pixels twice as large pick other patches.
    wrong = reference_sparkle(scene, SIZE // 2, SIZE // 2, ssaa=2, per_sample=True)
    assert wrong.shape == ref.shape and _rel_l1(gl["sparkle"], wrong) > 0.05


def _source(method: str) -> str:
    key = VariantKey(method=method, lights=(1, 0, 0, 0, 0))
    return preprocess("surface.frag.glsl", key.defines(), shaders_dir()).text


def test_each_method_compiles_only_its_own_code():
    zirr, chermain = _source("zirr2016"), _source("chermain2020")
    assert "zirrSetup" in zirr and "chermainSetup" in chermain
    for other in ("chermainSetup", "u_chDictionary", "deliotSetup", "sparkleIntensity",
                  "perlin3", "hybridFarWeight"):
        assert other not in zirr, other
    for other in ("zirrSetup", "zirrCount", "patchFootprint", "beckmannShadowing", "deliotSetup",
                  "sparkleIntensity", "perlin3"):
        assert other not in chermain, other
    deliot = _source("deliot2023")
    assert "patchFootprint" not in deliot and "zirrSetup" not in deliot


def _random_points(n, rng):
    st = rng.uniform(-5.0, 5.0, (n, 2))
    return st, np.tile([2e-3, 0.0], (n, 1)), np.tile([0.0, 2e-3], (n, 1))


def test_zirr_ndf_mean_is_the_biscale_lobe():
    # E[D_glint] = D_t(h), the Beckmann lobe of alpha_t = sqrt(alpha^2 + alpha_mu^2).
    rng = np.random.default_rng(5)
    n = 20000
    st, dsx, dsy = _random_points(n, rng)
    params = SparkleParams(method="zirr2016", roughness_x=0.3, roughness_y=0.5)
    slope = np.tile([0.2, -0.1], (n, 1))
    hz = np.full(n, 1.0 / np.sqrt(1.0 + 0.05))
    _, atx, aty = lobe_alphas(params)
    smooth = np.exp(-(0.2 / atx) ** 2 - (0.1 / aty) ** 2) / (np.pi * atx * aty * hz[0] ** 4)
    dense = zirr_ndf(zirr_patches(st, dsx, dsy, params.replace(zirr_log_microdetail_density=20.0)),
                     slope, hz, params)
    assert abs(dense.mean() / smooth - 1.0) < 0.02 and dense.std() / smooth < 0.1
    sparse = zirr_ndf(zirr_patches(st, dsx, dsy, params), slope, hz, params)
    assert abs(sparse.mean() / smooth - 1.0) < 0.1  # few details: glints, same mean
    assert sparse.std() / smooth > 1.0 and (sparse == 0).mean() > 0.2


@pytest.mark.gl
@pytest.mark.parametrize("method", NEW_METHODS)
@pytest.mark.parametrize("kind", ["rect", "disk", "dome", "distant"])
def test_glints_under_each_light_kind_match_the_reference(renderer, method, kind):
    # Beyond the papers' point lights: rect and disk lights from their centre (the multi-grid
    # model's representative direction), in both backends; a dome gives no glints.
    light = {"rect": LightData("/Rect", "rect", (30.0, 30.0, 30.0), position=(0.2, 0.3, 1.4),
                               direction=(0.0, 0.0, -1.0), width=0.3, height=0.2),
             "disk": LightData("/Disk", "disk", (30.0, 30.0, 30.0), position=(-0.2, 0.3, 1.4),
                               direction=(0.0, 0.0, -1.0), radius=0.2),
             "dome": LightData("/Dome", "dome", (1.0, 1.0, 1.0)),
             "distant": LightData("/Sun", "distant", (3.0, 3.0, 3.0),
                                  direction=(-0.2, -0.3, -1.0))}[kind]
    scene = sparkle_quad_scene(SparkleParams(method=method), lights=[light])
    gl = renderer.render(scene, aovs=("sparkle",))["sparkle"]
    ref = reference_sparkle(scene, SIZE, SIZE)
    assert np.isfinite(gl).all()
    if kind == "dome":
        assert ref.max() == 0.0 and gl.max() == 0.0
        return
    assert ref.max() > 0.0 and _rel_l1(gl, ref) < 1e-3, _rel_l1(gl, ref)


@pytest.mark.gl
@pytest.mark.parametrize("method", NEW_METHODS)
def test_uber_program_draws_like_the_specialised_one(renderer, method):
    scene = sparkle_quad_scene(SparkleParams(method=method))
    special = renderer.render(scene, aovs=("sparkle",))["sparkle"]
    uber = Renderer(SIZE, SIZE, uber=True).render(scene, aovs=("sparkle",))["sparkle"]
    assert special.max() > 0
    np.testing.assert_allclose(uber, special, rtol=1e-4, atol=1e-6)


@pytest.mark.gl
@pytest.mark.parametrize("method", NEW_METHODS)
def test_paper_sample_renders_finite(method):
    from usdsparkle.scene.loader import load_scene
    scene = load_scene(str(REPO / "samples" / "paper" / "sphere_3light.usda"))
    images = Renderer(64, 36, method_override=method).render(scene, aovs=("beauty", "sparkle"))
    assert all(np.isfinite(image).all() for image in images.values())
    assert images["sparkle"].max() > 0
