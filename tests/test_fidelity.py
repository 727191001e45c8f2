"""The peers as their authors published them (issue 14): for each changed method, a test of
the property the change is for."""
import dataclasses

import numpy as np
import pytest

from usdsparkle.core.params import SparkleParams


# ---------------------------------------------------------------- deliot2023
def _deliot_contrast(vertices, slope, params):
    from usdsparkle.reference.deliot2023 import glint_factor
    n = vertices.bary.shape[0]
    p = np.full(n, params.deliot_microfacet_roughness * 0.8)
    G = glint_factor(vertices, np.broadcast_to(slope, (n, 2)), p, params)
    return float(G.std() / G.mean())


@pytest.fixture(scope="module")
def deliot_surface():
    """Glint vertices of 20000 random points of a plane seen with a fixed pixel footprint of
    0.5 m (cells of ~10^4 microfacets, so the spread of G is measured with little noise)."""
    from usdsparkle.reference.deliot2023 import glint_vertices
    params = SparkleParams(method="deliot2023")
    rng = np.random.default_rng(14)
    st = rng.uniform(-200.0, 200.0, (20000, 2))
    dsx = np.broadcast_to([0.5, 0.0], st.shape)
    dsy = np.broadcast_to([0.0, 0.5], st.shape)
    return params, glint_vertices(st, dsx, dsy, params)


def _lattice_sweep(r):
    """Half-vector slopes from a node of the slope lattice (r_m spacing) across its cell."""
    return [np.array([3.0 + f, 2.0 + f]) * r for f in (0.0, 0.25, 0.5, 0.75)]


def test_deliot_surface_contrast_is_steady_as_the_half_vector_moves(deliot_surface):
    """Each vertex has its own slope-lattice phase (the authors' code), so the surface-wide
    relative spread of the glint factor G stays within 10% as h crosses a lattice cell."""
    params, vertices = deliot_surface
    contrast = [_deliot_contrast(vertices, s, params)
                for s in _lattice_sweep(params.deliot_microfacet_roughness)]
    assert max(contrast) / min(contrast) < 1.10, contrast


def test_deliot_one_shared_lattice_would_pulse(deliot_surface):
    """The check can fail: with every vertex on one lattice (phase 0, as before) the contrast
    at a lattice node is far above mid-cell."""
    params, vertices = deliot_surface
    shared = dataclasses.replace(vertices, offset=np.zeros_like(vertices.offset))
    contrast = [_deliot_contrast(shared, s, params)
                for s in _lattice_sweep(params.deliot_microfacet_roughness)]
    assert max(contrast) / min(contrast) > 1.3, contrast


# ---------------------------------------------------------------- wang2016
def _pattern_speed(params, dist, r_s):
    """Grid cells per radian the flake pattern moves at a surface point as the camera turns
    about it at distance `dist` (the view term of eq 4 moves; the spatial term does not)."""
    from usdsparkle.reference.sparkle import _View, grid_position
    P = np.zeros(3)
    N = np.array([0.0, 0.0, 1.0])

    def direction(a):  # a camera path over the hemisphere, not along an axis
        c = np.array([np.sin(a), 0.3 * np.cos(a), np.cos(a)])
        return c / np.linalg.norm(c)
    speeds = []
    for theta in np.linspace(0.2, 1.0, 9):
        h = 1e-4
        u0, u1 = direction(theta - h), direction(theta + h)
        p0, p1 = (grid_position(_View(P, dist * u, N, None), r_s, 0, params) for u in (u0, u1))
        speeds.append(np.linalg.norm(p1 - p0) / np.linalg.norm(u1 - u0))  # per radian
    return float(np.median(speeds))


@pytest.mark.parametrize("dist", [1.0, 3.0, 10.0, 30.0])
def test_wang_pattern_moves_with_the_camera_as_theirs(dist):
    """Wang & Bowles' view term p_v normalize(zeta Vdir) turns with the view direction: the
    pattern moves p_v cells per radian of camera rotation (here 8), within 10%, at every
    distance; the multi-grid view term p_v normalize(v + r_s) moves it more slowly."""
    from usdsparkle.core.pcg import seed_vectors
    r0 = seed_vectors(0, 1)[0]
    wang = SparkleParams(method="wang2016")
    speed = _pattern_speed(wang, dist, r0)
    assert speed == pytest.approx(wang.view_influence, rel=0.10), speed
    multigrid = _pattern_speed(SparkleParams(), dist, r0)
    assert multigrid < 0.9 * speed, (multigrid, speed)


@pytest.mark.parametrize("lighting", ["ward", "unlit"])
def test_wang_unlit_sparkles_in_shadow_and_ward_does_not(lighting):
    """With the only light below the surface, Wang & Bowles' unlit sparkle still shows (both
    backends, the same image); the 2025 paper's Ward-lit baseline is black."""
    from usdsparkle.gl_reference import reference_sparkle
    from usdsparkle.render.renderer import Renderer
    from usdsparkle.render.visibility import render_visibility
    from usdsparkle.stability import relative_l1
    from usdsparkle.stiff_cases import plane_scene
    scene = plane_scene(SparkleParams(method="wang2016", wang_lighting=lighting),
                        light_pos=(0.0, -3.0, 0.0))
    gl = Renderer(96, 64).render(scene, aovs=("sparkle",))["sparkle"]
    ref = reference_sparkle(scene, 96, 64, 1, visibility=render_visibility(scene, 96, 64, 1))
    if lighting == "ward":
        assert gl.max() == 0.0 and ref.max() == 0.0
    else:
        assert ref.max() > 1.0 and np.mean(ref.max(axis=-1) > 0) > 0.01
        assert relative_l1(gl, ref) < 0.01


# ---------------------------------------------------------------- multigrid
def _sparkling_fraction(params, view_cos):
    from usdsparkle.reference.sparkle import sparkle_intensity
    rng = np.random.default_rng(8)
    P = rng.uniform(-1.0, 1.0, (40000, 3))  # a volume: every depth of the cell lattice
    N = np.array([0.0, 0.0, 1.0])
    C = 2.0 * np.array([np.sqrt(1.0 - view_cos ** 2), 0.0, view_cos])
    return float(np.mean(sparkle_intensity(P, C, np.broadcast_to(N, P.shape), params) > 0))


def test_grazing_stretch_off_keeps_flakes_round():
    """Eq 8 stretches a flake by 1 / |V.N| along the view: at 2 degrees above the surface far
    more points of a volume sparkle than at normal incidence. grazingStretch off (the
    authors' HDRP default) keeps the flakes round: the fraction stays that of normal
    incidence."""
    on = SparkleParams(seed_count=1, grid_count=1)  # one layer: the fraction does not saturate
    off = on.replace(grazing_stretch="off")
    grazing = np.sin(np.radians(2.0))
    normal_fraction = _sparkling_fraction(off, 1.0)
    assert _sparkling_fraction(off, grazing) == pytest.approx(normal_fraction, rel=0.15)
    assert _sparkling_fraction(on, grazing) > 2.0 * normal_fraction


@pytest.mark.parametrize("quality", ["paper", "footprint"])
def test_grazing_stretch_off_agrees_on_both_backends(quality):
    from usdsparkle.render.renderer import Renderer
    from usdsparkle.stability import run_case
    from usdsparkle.stiff_cases import CASE_BY_NAME
    params = SparkleParams(grazing_stretch="off", quality=quality)
    on = run_case(CASE_BY_NAME["grazing-view"], params.replace(grazing_stretch="on"),
                  Renderer(96, 64), 96, 64)
    r = run_case(CASE_BY_NAME["grazing-view"], params, Renderer(96, 64), 96, 64)
    assert r.passed, r.why
    assert r.max_value > 0.1 and abs(r.max_value - on.max_value) > 1e-3 * on.max_value


# ---------------------------------------------------------------- hybrid
@pytest.mark.parametrize("light, view", [((0.0, 0.0), (0.0, 0.0)), ((0.6, 0.0), (-0.6, 0.0)),
                                         ((0.0, 0.0), (0.7, 0.2)), ((0.5, 0.3), (0.2, -0.6))])
def test_hybrid_parents_have_one_mean(light, view):
    """Across the transition band the hybrid blends Deliot's glints with the multi-grid
    flakes. The flakes are scaled to Deliot's expected value, the smooth GGX lobe: over a
    surface (40000 points of a tilted plane, so that the cells are cut at every depth) their
    mean must be that lobe's within 4% (sampling and the mean table's quadrature), and the
    near parent's within 5% of the far parent's: Deliot's count 1 + floor(normal) sits 1-6%
    above the binomial mean it approximates, so the hybrid divides each vertex's counts by
    their expectation (without any match the parents differed by 0.88-1.75x). Light and view
    are given by their
    tangential components (sines); the same camera and points are seen with the band beyond
    them (Deliot alone), with its middle at them (both blended) and with it before them (the
    flakes alone)."""
    from usdsparkle.reference.glints import glint_radiance, hybrid_near_weight
    from usdsparkle.scene.types import CameraData, LightData, look_at
    rng = np.random.default_rng(5)
    n = _unit3([0.2, 1.0, 0.3])
    t = _unit3(np.cross(n, [0.0, 0.0, 1.0]))
    b = np.cross(n, t)
    uv = rng.uniform(-1.0, 1.0, (40000, 2))
    P = uv[:, :1] * t + uv[:, 1:] * b
    N = np.broadcast_to(n, P.shape)
    T = np.broadcast_to(t, P.shape)

    def direction(s):
        return _unit3(s[0] * t + s[1] * b + np.sqrt(1 - s[0] ** 2 - s[1] ** 2) * n)
    dist = 30.0  # the points' directions from the camera differ by at most 2 degrees
    camera = CameraData(prim_path="/C", camera_to_world=look_at(dist * direction(view),
                                                                  np.zeros(3)))
    sun = LightData(prim_path="/L", kind="distant", radiance=(1.0, 1.0, 1.0),
                    direction=tuple(-direction(light)), angle=0.0)
    means = {}
    weights = {"near": 1.0, "band": 0.5, "far": 0.0}
    for side, transition in (("near", 4.0 * dist), ("band", dist), ("far", dist / 4.0)):
        assert hybrid_near_weight(dist, transition) == weights[side]
        params = SparkleParams(method="hybrid", hybrid_transition_distance=transition)
        out = glint_radiance(camera, 64, 64, np.eye(4), P, N, T, [sun], params)
        means[side] = float(out[:, 0].mean())
    from usdsparkle.reference.deliot2023 import deliot_mean_term
    V = camera.position - P
    V /= np.linalg.norm(V, axis=-1, keepdims=True)
    smooth = float(deliot_mean_term(N, T, np.broadcast_to(direction(light), P.shape), V,
                                    SparkleParams()).mean())
    assert means["near"] > 0
    assert means["far"] == pytest.approx(smooth, rel=0.04), (means, smooth)
    assert means["far"] == pytest.approx(means["near"], rel=0.05), means
    # Mid-band (weight 1/2, both parents drawn): the same mean within 5%, no step.
    for side in ("near", "far"):
        assert means["band"] == pytest.approx(means[side], rel=0.05), means
    # Without the near parent's debiasing Deliot's own mean sits above the lobe (measured
    # 1-6%): the hybrid's near side must be closer to the lobe than that.
    plain = float(deliot_radiance_mean(camera, P, N, T, sun))
    assert abs(means["near"] / smooth - 1.0) < abs(plain / smooth - 1.0) + 0.01, (means, plain)


def deliot_radiance_mean(camera, P, N, T, sun):
    from usdsparkle.reference.glints import glint_radiance
    out = glint_radiance(camera, 64, 64, np.eye(4), P, N, T, [sun],
                         SparkleParams(method="deliot2023"))
    return out[:, 0].mean()


def test_the_expected_corner_count_is_deliots_mean():
    """expected_corner_count (the hybrid's debiasing) is the mean of Deliot's corner count
    over its random numbers: checked against 200 000 draws at 40 (N_b, p), within 3.5
    standard errors; Deliot's count itself sits above N_b p there (up to ~6%)."""
    from usdsparkle.reference.deliot2023 import corner_count, expected_corner_count
    rng = np.random.default_rng(1)
    m = 200000
    u, g = rng.uniform(size=m), rng.standard_normal(m)
    above = []
    for blended in (0.3, 1.0, 1.7, 3.0, 8.5, 20.0, 77.7, 5000.0):
        for p in (1e-4, 0.02, 0.05, 0.2, 0.6):
            k = corner_count(u, g, np.full(m, blended), np.full(m, p))
            expected = float(expected_corner_count(blended, p))
            assert abs(k.mean() - expected) <= 3.5 * k.std() / np.sqrt(m) + 1e-12, (blended, p)
            above.append(expected / (blended * p))
    assert max(above) > 1.03


def _unit3(v):
    v = np.asarray(v, np.float64)
    return v / np.linalg.norm(v)


# ---------------------------------------------------------------- presets
def test_deliot_authors_preset_authors_their_defaults(cli_runner, tmp_path):
    from pxr import Usd

    from usdsparkle.material import read_sparkle_params
    from usdsparkle_cli.main import cli
    target = tmp_path / "look.usda"
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Glint", "--create",
                                "--preset", "deliot2023-authors", "--set", "seed=7"])
    assert r.exit_code == 0, r.output
    stage = Usd.Stage.Open(str(target))  # kept: a prim of a freed stage is invalid
    p = read_sparkle_params(stage.GetPrimAtPath("/Looks/Glint"))
    assert p.method == "deliot2023" and p.deliot_microfacet_roughness == pytest.approx(0.005)
    assert p.deliot_log_microfacet_density == 16.0 and p.seed == 7
    assert SparkleParams().deliot_microfacet_roughness == 0.05  # ours stays beside theirs
    bad = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Glint",
                                  "--preset", "nonesuch"])
    assert bad.exit_code == 2 and "unknown preset" in bad.output and "Traceback" not in bad.output


# ---------------------------------------------------------------- zirr2016
@pytest.fixture(scope="module")
def zirr_surface():
    from usdsparkle.reference.zirr2016 import zirr_patches
    params = SparkleParams(method="zirr2016")
    rng = np.random.default_rng(16)
    st = rng.uniform(-200.0, 200.0, (20000, 2))
    dsx = np.broadcast_to([0.03, 0.0], st.shape)  # ~37 microdetails per patch
    dsy = np.broadcast_to([0.0, 0.03], st.shape)
    return params, zirr_patches(st, dsx, dsy, params)


def _zirr_contrast(zp, slope, params):
    from usdsparkle.reference.zirr2016 import glint_ndf
    n = zp.count.shape[0]
    D = glint_ndf(zp, np.broadcast_to(slope, (n, 2)), np.full(n, 0.95), params)
    return float(D.std() / D.mean())


def test_zirr_surface_contrast_is_steady_as_the_half_vector_moves(zirr_surface):
    """Each patch takes the half vector's nearest cone on a lattice jittered by its own phase
    (the authors jitter their cones per cell): the surface-wide relative spread of D stays
    within 10% as h crosses a cone, and every quarter of a cone re-draws about a quarter of
    the patches; with one lattice for every patch the surface froze inside a cone and
    re-drew everywhere at once at its edge (checked below)."""
    import dataclasses
    from usdsparkle.reference.zirr2016 import glint_ndf
    from usdsparkle.peers.uniforms import zirr_cone
    params, zp = zirr_surface
    params = params.replace(roughness_x=2.0, roughness_y=2.0)  # p steady (< 2%) over a cone
    # From the lobe's peak across one cone of the paraboloid map 0.75 h.xy / (1 + h.z)
    # (h.N = 0.95 in _zirr_contrast): the slope that moves h by one cone.
    width = zirr_cone(params) / (0.75 * 0.95 / 1.95)
    sweep = [np.array([f, 0.0]) * width for f in (0.0, 0.25, 0.5, 0.75, 1.0)]
    contrast = [_zirr_contrast(zp, s, params) for s in sweep]
    assert max(contrast) / min(contrast) < 1.10, contrast

    def redrawn(patches):
        n = patches.count.shape[0]
        D = [glint_ndf(patches, np.broadcast_to(s, (n, 2)), np.full(n, 0.95), params)
             for s in sweep]
        # Points whose D changed by half or more: a patch drew another count (p's own drift
        # over the sweep moves the interpolated counts far less).
        return [float(np.mean(np.abs(a - b) > 0.5 * np.maximum(a, b))) for a, b in zip(D, D[1:])]

    steps = redrawn(zp)
    assert min(steps) > 0.1 and max(steps) / min(steps) < 1.3, steps
    hashes = zp.patches.hash.copy()
    hashes[..., 1:] = 0  # phase 0 for every patch: one shared lattice
    shared = redrawn(dataclasses.replace(zp, patches=dataclasses.replace(zp.patches,
                                                                         hash=hashes)))
    mean = float(np.mean(steps))
    assert min(shared) < 0.25 * mean and max(shared) > 2.5 * mean, (shared, steps)


def test_zirr_levels_share_the_random_numbers_of_shared_corners():
    """Coherent indices across levels: the corner (2i, 2j) of level l is the corner (i, j) of
    level l + 1, so both draw the same numbers there; unrelated corners do not."""
    from usdsparkle.reference.patches import coherent_key
    fine = coherent_key(np.array([[4, 6], [0, 0], [5, 6]]), np.array([-3.0, -3.0, -3.0]))
    coarse = coherent_key(np.array([[2, 3], [0, 0], [5, 6]]), np.array([-2.0, 7.0, -2.0]))
    assert (fine[0] == coarse[0]).all() and (fine[1] == coarse[1]).all()
    assert not (fine[2] == coarse[2]).all()


def test_zirr_count_is_continuous_in_the_probability():
    """The count is interpolated between the powers of 0.9 around p with the same random
    numbers (the authors' quantised probabilities): as p sweeps, a patch's count moves by
    small steps, never by a whole detail at once, and its mean stays n p."""
    from usdsparkle.reference.zirr2016 import count, count_smooth
    rng = np.random.default_rng(3)
    u, g = rng.uniform(size=(500, 1)), rng.standard_normal((500, 1))
    n = np.full((500, 1), 40.0)
    p = np.linspace(0.05, 0.3, 2001)[None, :]
    smooth = count_smooth(n, p, u, g, n)
    assert np.abs(np.diff(smooth, axis=1)).max() < 0.1
    assert np.abs(np.diff(count(n, p, u, g, n), axis=1)).max() >= 1.0  # the plain count jumps
    np.testing.assert_allclose(smooth.mean(axis=0), 40.0 * p[0], rtol=0.06)


def test_zirr_count_is_binomial_with_mean_n_p():
    """The authors' binomial counts: over many draws the count of n details with probability
    p each has mean n p and variance n p (1 - p) (not the Poisson's n p); a fractional n is
    drawn, as theirs, from ceil(n) details of probability p n / ceil(n): the same mean, the
    variance of that binomial."""
    from usdsparkle.reference.zirr2016 import count
    rng = np.random.default_rng(11)
    u, g = rng.uniform(size=200000), rng.standard_normal(200000)
    for n, p in ((10.0, 0.4), (7.3, 0.5), (0.4, 0.9), (60.0, 0.05), (400.0, 0.3)):
        x = count(np.full(u.shape, n), np.full(u.shape, p), u, g, np.full(u.shape, max(n, 1.0)))
        whole = np.ceil(n)
        drawn = p * n / whole
        assert x.mean() == pytest.approx(n * p, rel=0.01), (n, p)
        assert x.var() == pytest.approx(whole * drawn * (1 - drawn), rel=0.03), (n, p)
        assert x.max() <= max(n, 1.0)


def test_zirr_size_variation_spreads_the_glints_and_the_dynamic_range_caps_them(zirr_surface):
    """The authors' glint-size variation: each bin scales its count by 1 + v g / sqrt 2, so
    glints differ in brightness (a wider spread of D over the surface); the dynamic range caps
    the count ratio at R p."""
    params, zp = zirr_surface
    slope = np.array([0.03, 0.01])
    base = _zirr_contrast(zp, slope, params)
    varied = params.replace(zirr_size_variation=100.0)
    assert _zirr_contrast(zp, slope, varied) > 2.0 * base
    from usdsparkle.reference.zirr2016 import glint_ndf
    n = zp.count.shape[0]
    args = (zp, np.broadcast_to(slope, (n, 2)), np.full(n, 0.95))
    free = glint_ndf(*args, varied)
    capped = glint_ndf(*args, varied.replace(zirr_dynamic_range=20.0))
    assert capped.max() < free.max() and np.all(capped <= free + 1e-12)


def test_zirr_authors_preset_renders_alike_on_both_backends():
    from usdsparkle.core.params import SPEC_BY_NAME
    from usdsparkle.presets import preset_values
    from usdsparkle.gl_reference import reference_sparkle
    from usdsparkle.render.renderer import Renderer
    from testscenes import sparkle_quad_scene
    values = {SPEC_BY_NAME[k].field: v for k, v in preset_values("zirr2016-authors").items()}
    params = SparkleParams(**values)
    assert params.zirr_size_variation == 100.0 and params.zirr_micro_roughness == 0.0144
    scene = sparkle_quad_scene(params)
    gl = Renderer(48, 48).render(scene, aovs=("sparkle",))["sparkle"]
    ref = reference_sparkle(scene, 48, 48)
    assert ref.max() > 0
    assert np.abs(gl - ref).sum() / np.abs(ref).sum() < 1e-3


def test_zirr_patches_follow_the_short_axis_and_march_along_the_long():
    """The authors' footprint: patches sized by the short axis, marched along the long one.
    The weights of every point sum to 1; the patches are the short axis's level; and an
    elongated (4:1, and 16:1, the authors' limit) footprint is far less sensitive to a small
    shift along its long axis than a round one (the grazing case's float32 positions err along the view: 0.077 relative L1
    before, with area-sized patches and one bilinear sample)."""
    from usdsparkle.reference.patches import MAX_ANISOTROPY
    from usdsparkle.reference.zirr2016 import glint_ndf, zirr_patches
    assert MAX_ANISOTROPY == 16.0
    params = SparkleParams(method="zirr2016")
    rng = np.random.default_rng(4)
    n, short = 1500, 0.01
    st = rng.uniform(-100.0, 100.0, (n, 2))
    angle = rng.uniform(0.0, np.pi, n)
    u = np.stack([np.cos(angle), np.sin(angle)], -1)
    v = np.stack([-u[:, 1], u[:, 0]], -1)
    slope, hz = np.broadcast_to([0.05, 0.02], (n, 2)), np.full(n, 0.95)
    change = {}
    for ratio in (1.0, 4.0, MAX_ANISOTROPY):
        dsx, dsy = u * short * ratio, v * short
        zp = zirr_patches(st, dsx, dsy, params)
        np.testing.assert_allclose(zp.patches.weight.sum(axis=1), 1.0, atol=1e-12)
        used = zp.patches.weight > 0
        levels = zp.patches.log_area[used] / np.log(4.0)
        assert set(np.round(levels)) <= {np.floor(np.log2(short)), np.floor(np.log2(short)) + 1}
        assert used.sum(axis=1).mean() > (20 if ratio > 1 else 0)
        moved = zirr_patches(st + u * (1e-2 * short), dsx, dsy, params)
        D0, D1 = glint_ndf(zp, slope, hz, params), glint_ndf(moved, slope, hz, params)
        change[ratio] = np.abs(D1 - D0).mean() / D0.mean()
    assert change[4.0] < 0.2 * change[1.0], change
    assert change[MAX_ANISOTROPY] < 0.5 * change[4.0], change


@pytest.mark.gl
def test_zirr_grazing_view_agrees_at_the_cli_size():
    """`usdsparkle stability --method zirr2016` at its default 96 x 64: the grazing view
    (N.V 7.8e-7) agrees pixel by pixel (it failed at 0.077 with area-sized patches)."""
    from usdsparkle.render.renderer import Renderer
    from usdsparkle.stability import run_case
    from usdsparkle.stiff_cases import CASE_BY_NAME
    r = run_case(CASE_BY_NAME["grazing-view"], SparkleParams(method="zirr2016"),
                 Renderer(96, 64), 96, 64)
    assert r.passed, r.why
    assert r.reached["min_nv"] <= 1e-5 and r.lit_pixels > 100
