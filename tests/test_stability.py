"""Stiff and extreme cases: both backends finite and bounded, GL agrees with the reference."""
import numpy as np
import pytest

from usdsparkle.core.params import SparkleParams
from usdsparkle.core.metrics import relative_l1
from usdsparkle.stability import run_all, run_case
from usdsparkle.stiff_cases import CASE_BY_NAME, STIFF_CASES

# Every case the canonical model page lists must be here (names checked, not just counted).
REQUIRED = {"camera-on-surface", "camera-1e6m", "normal-incidence", "grazing-view",
            "grazing-light", "roughness-1e-4", "tau-above-1", "tau-tiny", "huge-jitter",
            "far-origin-object", "far-origin-world", "degenerate-tangents",
            "zero-area-triangles", "zero-length-normals"}


def test_every_listed_case_exists():
    assert REQUIRED <= set(CASE_BY_NAME)


@pytest.fixture(scope="module")
def results():
    return {r.name: r for r in run_all(SparkleParams())}


@pytest.mark.parametrize("name", [c.name for c in STIFF_CASES])
def test_case_passes_on_both_backends(results, name):
    r = results[name]
    assert r.nan_count == 0 and r.inf_count == 0
    assert r.max_value <= r.bound * (1 + 1e-3) + 1e-12
    assert r.passed, r.why
    if CASE_BY_NAME[name].compare == "pixels":
        assert r.max_rel_error <= CASE_BY_NAME[name].tolerance


def test_cases_actually_sparkle_where_they_should(results):
    # A case whose image is black everywhere tests nothing about the flakes: every case but
    # tau-tiny lights pixels on both backends (the narrow lobes at their mirror direction).
    for name, r in results.items():
        if name == "tau-tiny":
            continue
        assert r.lit_pixels > 0 and r.lit_pixels_reference > 0, name
    for name in ("paper-defaults", "camera-on-surface", "camera-1e6m", "normal-incidence",
                 "grazing-view", "tau-above-1", "far-origin-object", "far-origin-world",
                 "roughness-1e-4", "roughness-1e-6", "anisotropic-extreme",
                 "zero-area-triangles", "zero-length-normals"):
        assert results[name].max_value > 0.1, name
    # tau-tiny is black by its expected lit count (stiff_cases._tau_tiny_lit), not by luck.
    assert results["tau-tiny"].max_value == 0.0
    expected = CASE_BY_NAME["tau-tiny"].expected_lit(
        SparkleParams().replace(scale=1e-3), results["tau-tiny"].reached)
    assert 0.0 < expected < 1e-3


def test_the_narrow_lobes_are_lit_at_their_mirror_pixel(results):
    """At the pixel on the optical axis H = N: the lobe's peak. It must be the brightest part
    of the image, and the lit region spans a few pixels (the lens follows alpha)."""
    from usdsparkle.render.renderer import Renderer
    renderer = Renderer(96, 64)
    for name in ("roughness-1e-4", "roughness-1e-6", "anisotropic-extreme"):
        assert results[name].reached["min_lobe_z"] <= 0.5, name
        image = renderer.render(CASE_BY_NAME[name].scene(SparkleParams(), 96, 64),
                                aovs=("sparkle",))["sparkle"].max(axis=-1)
        lit = image > 1e-3 * image.max()
        rows, cols = np.nonzero(lit)
        assert lit.sum() >= 9, name
        assert abs(rows.mean() - 32) <= 1.5 and abs(cols.mean() - 48) <= 1.5, name
    # anisotropic: narrow along T (image x), wide along B: a stripe over every row.
    image = renderer.render(CASE_BY_NAME["anisotropic-extreme"].scene(SparkleParams(), 96, 64),
                            aovs=("sparkle",))["sparkle"].max(axis=-1)
    lit = image > 1e-3 * image.max()
    assert lit.any(axis=1).all() and lit.any(axis=0).sum() < 48


def test_the_narrow_lobes_flakes_cover_every_point():
    """The narrow-lobe cases raise the flake size so that tau (core/params.tau_of) is
    TAU_EVERYWHERE, above max rho.rho = 3 (3/4)^2, whatever the scale; a larger size stays."""
    from usdsparkle.stiff_cases import TAU_EVERYWHERE
    for params in (SparkleParams(), SparkleParams(scale=40.0), SparkleParams(size=100.0)):
        scene = CASE_BY_NAME["roughness-1e-4"].build(params)
        (material,) = scene.materials.values()
        assert material.sparkle.tau == pytest.approx(max(TAU_EVERYWHERE, params.tau),
                                                     rel=1e-12)
        assert material.sparkle.tau > 3 * 0.75 ** 2


def test_a_black_case_that_lights_fails_and_a_lit_case_that_is_black_fails():
    """The judge of where a case must sparkle can fail both ways."""
    from usdsparkle.stability import lit_problems
    tiny = CASE_BY_NAME["tau-tiny"]
    reached = {"samples": 6144.0, "min_nv": 0.5}
    params = SparkleParams(scale=1e-3)
    assert lit_problems(tiny, params, reached, 0, 0) == []
    assert "expected black" in lit_problems(tiny, params, reached, 3, 0)[0]
    # At the paper's scale the same count predicts lit flakes: not a black case any more.
    assert "meant to be black" in lit_problems(tiny, SparkleParams(), reached, 0, 0)[0]
    lobe = CASE_BY_NAME["roughness-1e-6"]
    assert "draws no sparkle" in lit_problems(lobe, params, reached, 0, 0)[0]
    assert "draws no sparkle" in lit_problems(lobe, params, reached, 12, 0)[0]
    assert lit_problems(lobe, params, reached, 12, 15) == []


def test_the_lobe_cases_fail_when_they_miss_the_mirror_direction():
    """The old roughness case (the paper's camera, the light above: H far from N in units
    of 1e-6) draws nothing and misses its lobe: it must fail on both counts."""
    from dataclasses import replace

    from usdsparkle.render.renderer import Renderer
    from usdsparkle.stiff_cases import plane_scene
    old = replace(CASE_BY_NAME["roughness-1e-6"], fit=None,
                  build=lambda p: plane_scene(p.replace(roughness_x=1e-6, roughness_y=1e-6)))
    r = run_case(old, SparkleParams(), Renderer(96, 64), 96, 64)
    assert not r.passed
    assert "did not reach its regime: min_lobe_z" in r.why and "draws no sparkle" in r.why


def test_zero_normals_face_the_camera_on_both_backends(results):
    """Samples inside the strip of zero normals interpolate an exactly zero normal; both
    backends turn it towards the camera (the reference once kept it zero: rel L1 0.063)."""
    r = results["zero-length-normals"]
    assert r.reached["min_normal_length"] == 0.0 and r.passed, r.why
    z = results["zero-area-triangles"].reached
    assert z["zero_area_triangles"] >= 3 and z["samples_beside_zero_area"] > 0


# The extreme each named case exists for: its samples must reach it (stability.regime_problems).
NAMED_REGIMES = {"grazing-view": "min_nv", "normal-incidence": "min_tt", "grazing-light": "min_nl",
                 "camera-on-surface": "min_dist", "camera-1e6m": "min_dist",
                 "degenerate-tangents": "min_tangent_ratio", "scaled-tangents": "max_tangent_length",
                 "roughness-1e-4": "min_lobe_z", "roughness-1e-6": "min_lobe_z",
                 "anisotropic-extreme": "min_lobe_z", "tau-tiny": "max_tau",
                 "zero-area-triangles": "samples_beside_zero_area",
                 "zero-length-normals": "min_normal_length", "far-origin-object": "min_origin_dist",
                 "far-origin-world": "min_origin_dist", "tau-above-1": "max_tau",
                 "huge-jitter": "max_jitter"}


def test_every_case_but_the_plain_ones_names_a_regime():
    plain = {"paper-defaults"}
    assert set(NAMED_REGIMES) == {c.name for c in STIFF_CASES} - plain


@pytest.mark.parametrize("name, extreme", sorted(NAMED_REGIMES.items()))
def test_cases_reach_their_named_regime(results, name, extreme):
    case = CASE_BY_NAME[name]
    assert extreme in {e for e, _, _ in case.regime}
    reached = results[name].reached
    for e, op, limit in case.regime:
        assert reached[e] <= limit if op == "<=" else reached[e] >= limit, (name, e, reached)
    if name == "grazing-view":
        assert reached["min_nv"] <= 1e-5  # the Ward clamp at 1e-4 acts there
    if name == "normal-incidence":
        assert reached["min_tt"] <= 1e-12  # eq 8's stretch switch acts there


def test_a_case_that_misses_its_regime_fails():
    """The grazing view as it once was (camera 7 mm above a plane, an ordinary lens) reaches
    N.V of only ~7e-3: named for N.V -> 0, it must fail."""
    from dataclasses import replace

    from usdsparkle.render.renderer import Renderer
    from usdsparkle.stiff_cases import plane_scene
    old = replace(CASE_BY_NAME["grazing-view"],
                  build=lambda p: plane_scene(p, eye=(0.0, 0.007, 2.0), target=(0.0, 0.0, 0.0)))
    r = run_case(old, SparkleParams(), Renderer(96, 64), 96, 64)
    assert not r.passed and "did not reach its regime: min_nv" in r.why
    assert r.reached["min_nv"] > 1e-3


def test_object_space_far_from_origin_matches_the_origin():
    from usdsparkle.render.renderer import Renderer
    renderer = Renderer(96, 64)
    near = renderer.render(CASE_BY_NAME["paper-defaults"].build(SparkleParams()),
                           aovs=("sparkle",))["sparkle"]
    far = renderer.render(CASE_BY_NAME["far-origin-object"].build(SparkleParams()),
                          aovs=("sparkle",))["sparkle"]
    assert relative_l1(far, near.astype(np.float64)) < 0.01


def test_a_broken_shader_would_fail_the_comparison(monkeypatch):
    # The judge must be able to fail: feed it a renderer that drops the sparkle of one seed.
    from usdsparkle.render.renderer import Renderer

    class DroppedSeed(Renderer):
        def render(self, scene, aovs=("beauty",)):
            mat = next(iter(scene.materials.values()))
            mat.sparkle = mat.sparkle.replace(seed_count=mat.sparkle.seed_count - 1)
            try:
                return super().render(scene, aovs)
            finally:
                mat.sparkle = mat.sparkle.replace(seed_count=mat.sparkle.seed_count + 1)
    r = run_case(CASE_BY_NAME["paper-defaults"], SparkleParams(), DroppedSeed(96, 64), 96, 64)
    assert not r.passed and "relative L1" in r.why


@pytest.mark.parametrize("seed", range(12))
def test_randomised_sweep_is_finite(seed):
    """Seeded random params (extremes included) on random cases: never NaN or Inf."""
    rng = np.random.default_rng(seed)
    log_uniform = lambda lo, hi: float(np.exp(rng.uniform(np.log(lo), np.log(hi))))  # noqa: E731
    params = SparkleParams(
        scale=log_uniform(1e-3, 1e4), view_influence=log_uniform(1e-3, 1e3),
        jitter=rng.choice([0.0, log_uniform(1e-3, 1e9)]), noise_density=log_uniform(1e-3, 1e9),
        roughness_x=log_uniform(1e-6, 10), roughness_y=log_uniform(1e-6, 10),
        specular=log_uniform(1e-4, 10), peak=log_uniform(1e-3, 1e4),
        falloff=log_uniform(1e-3, 1e3), size=log_uniform(1e-3, 1e3),
        seed_count=int(rng.integers(1, 7)), grid_count=int(rng.integers(1, 4)),
        seed=int(rng.integers(0, 2 ** 31 - 1)), color_variation=float(rng.uniform(0, 1)),
        fade_distance=float(rng.choice([0.0, log_uniform(1e-3, 1e6)])),
        space=str(rng.choice(["object", "world"])))
    cases = tuple(STIFF_CASES[i] for i in rng.choice(len(STIFF_CASES), 3, replace=False))
    for r in run_all(params, 48, 32, cases):
        assert r.nan_count == 0 and r.inf_count == 0, (r.name, params)
        assert r.max_value <= r.bound * (1 + 1e-3) + 1e-12, (r.name, params, r.why)


def test_statistics_comparison_catches_a_pinned_jitter():
    # float32 once rounded p_n * eta to whole numbers at p_n = 1e8, pinning every flake's
    # jitter (as if jitter were 0): the statistics comparison must see that bias.
    from usdsparkle.render.renderer import Renderer

    class PinnedJitter(Renderer):
        def render(self, scene, aovs=("beauty",)):
            mat = next(iter(scene.materials.values()))
            saved = mat.sparkle
            mat.sparkle = saved.replace(jitter=0.0)
            try:
                return super().render(scene, aovs)
            finally:
                mat.sparkle = saved
    case = CASE_BY_NAME["huge-jitter"]
    assert case.compare == "statistics"
    bad = run_case(case, SparkleParams(), PinnedJitter(96, 64), 96, 64)
    assert not bad.passed and "standard errors" in bad.why
    good = run_case(case, SparkleParams(), Renderer(96, 64), 96, 64)
    assert good.passed, good.why


def test_stability_command_on_the_showroom_paint(cli_runner, tmp_path):
    """CI runs the stability command on a sample material, every quality mode."""
    import json
    from pathlib import Path

    from usdsparkle.core.params import QUALITIES
    from usdsparkle_cli.main import cli
    showroom = Path(__file__).resolve().parents[1] / "samples" / "showroom.usda"
    out = tmp_path / "stability.json"
    r = cli_runner.invoke(cli, ["stability", "--material", f"{showroom}:/World/Looks/CarPaint",
                                "--resolution", "48x32", "--json", str(out)])
    assert r.exit_code == 0, r.output
    cases = json.loads(out.read_text())["cases"]
    assert len(cases) == len(STIFF_CASES) * len(QUALITIES)
    assert {c["quality"] for c in cases} == set(QUALITIES)
    for c in cases:
        assert {"name", "nan_count", "inf_count", "max_value", "max_rel_error", "passed",
                "reached"} <= set(c)
        assert c["passed"] and c["nan_count"] == 0 and c["inf_count"] == 0
    grazing = next(c for c in cases if c["name"] == "grazing-view")
    assert grazing["reached"]["min_nv"] <= 1e-5


def test_stability_command_refuses_bad_input(cli_runner, tmp_path):
    from usdsparkle_cli.main import cli
    r = cli_runner.invoke(cli, ["stability", "--material", str(tmp_path / "missing.usda")])
    assert r.exit_code == 2 and "no such file" in r.output and "Traceback" not in r.output


PEER_METHODS = ("wang2016", "deliot2023", "hybrid", "zirr2016", "chermain2020")


@pytest.mark.parametrize("method", PEER_METHODS)
def test_every_case_passes_for_every_peer_method(method):
    """Issue 14: the stiff cases pass on both backends for every method (multigrid above),
    each reaching its regime and lighting pixels where it should (32 x 24 here; the CLI's
    96 x 64 is `usdsparkle stability --method M`)."""
    results = run_all(SparkleParams(), 32, 24, methods=(method,))
    assert len(results) == len(STIFF_CASES)
    failed = [(r.name, r.why) for r in results if not r.passed]
    assert not failed, failed
    for r in results:
        if r.name != "tau-tiny" or method in ("deliot2023", "hybrid", "zirr2016", "chermain2020"):
            assert r.lit_pixels > 0, r.name
