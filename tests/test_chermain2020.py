"""chermain2020 (docs/methods.md): the generated dictionary, Alg. 1-3 of the paper in the float64
reference (footprint cells, coherent levels, relative area, density randomisation) and the GL
shader against it."""
from __future__ import annotations

import numpy as np
import pytest

from usdsparkle.core.params import SparkleParams
from usdsparkle.core import slope_dictionary as dic
from usdsparkle.reference.chermain2020 import (MAX_ANISOTROPY, MAX_CELLS, chermain_cells,
                                               footprint_axes, glint_ndf)
from usdsparkle.gl_reference import reference_sparkle
from usdsparkle.render import Renderer
from testscenes import sparkle_quad_scene

SIZE = 48
N_POINTS = 20000
SLOPE = (0.1, 0.05)
PARAMS = SparkleParams(method="chermain2020", roughness_x=0.4, roughness_y=0.25)


def _random_points(n, rng, footprint=1e-3):
    st = rng.uniform(-5.0, 5.0, (n, 2))
    return st, np.tile([footprint, 0.0], (n, 1)), np.tile([0.0, footprint], (n, 1))


def _beckmann_case(n):
    slope = np.tile(SLOPE, (n, 1))
    hz = np.full(n, 1.0 / np.sqrt(1.0 + SLOPE[0] ** 2 + SLOPE[1] ** 2))
    ax, ay = PARAMS.roughness_x, PARAMS.roughness_y
    beckmann = (np.exp(-(SLOPE[0] / ax) ** 2 - (SLOPE[1] / ay) ** 2)
                / (np.pi * ax * ay * hz[0] ** 4))
    return slope, hz, beckmann


@pytest.fixture(scope="module")
def points():
    return _random_points(N_POINTS, np.random.default_rng(6))


def test_dictionary_has_the_papers_shape_and_is_normalised():
    table = dic.dictionary()
    assert table.shape == (dic.LEVELS * dic.DISTRIBUTIONS, dic.TEXELS) == (16 * 192, 64)
    assert table.dtype == np.float32 and not table.flags.writeable and table.min() >= 0.0
    np.testing.assert_allclose(dic.interpolant_integral(table.astype(np.float64)), 1.0,
                               rtol=1e-5)


def test_binned_dictionary_equals_the_direct_sum_over_lobes():
    rows = dic.binned_rows()
    for i in (0, 91, dic.DISTRIBUTIONS - 1):
        direct = dic.direct_rows(i)
        error = np.abs(rows[:, i] - direct) / direct.max(axis=1, keepdims=True)
        assert error.max() < 1e-4, (i, error.max())


def test_dictionary_levels_are_nested_and_converge_to_the_target_marginal():
    # Level k + 1 adds lobes to level k's: its unnormalised sum never drops below level k's.
    direct = dic.direct_rows(5) * (2.0 * 2.0 ** np.arange(dic.LEVELS))[:, None]
    assert np.all(np.diff(direct, axis=0) >= -1e-9)
    x = dic.texel_slopes()
    target = (np.exp(-0.5 * (x / dic.SIGMA_DICT) ** 2)
              / (dic.SIGMA_DICT * np.sqrt(2.0 * np.pi)))
    levels = dic.dictionary().reshape(dic.LEVELS, dic.DISTRIBUTIONS, dic.TEXELS)
    errors = [np.abs(levels[k].mean(0) - target).max() / target.max() for k in range(dic.LEVELS)]
    assert errors[-1] < 0.01 < errors[0] and errors[-1] < errors[4] < errors[0]
    # One distribution at a coarse level is a few sharp lobes, nothing like the target.
    assert np.abs(levels[1, 0] - target).max() > target.max()


def test_footprint_axes_are_ordered_and_clamped():
    dsx = np.array([[1e-4, 0.0], [1e-3, 0.0]])
    dsy = np.array([[0.0, 1e-2], [0.0, 1e-3]])
    d0, d1, minor = footprint_axes(dsx, dsy)
    np.testing.assert_allclose(d0, [[0.0, 1e-2], [1e-3, 0.0]])
    # Ratio 100 -> 8: the minor axis is stretched to major / 8.
    np.testing.assert_allclose(minor, [1e-2 / MAX_ANISOTROPY, 1e-3])
    np.testing.assert_allclose(d1[0], [1e-2 / MAX_ANISOTROPY, 0.0])


def test_cell_weights_are_normalised_and_bounded(points):
    st, dsx, dsy = points
    cells = chermain_cells(st, dsx, dsy, PARAMS)
    per_point = np.bincount(cells.point, weights=cells.weight, minlength=N_POINTS)
    np.testing.assert_allclose(per_point, 1.0, rtol=1e-12)
    counts = np.bincount(cells.point, minlength=N_POINTS)
    assert counts.min() >= 2 and counts.max() <= 2 * MAX_CELLS
    # A very anisotropic footprint reaches the cap of cells per level.
    long = chermain_cells(st[:50], np.tile([1e-2, 1e-2], (50, 1)),
                          np.tile([1e-5, -1e-5], (50, 1)), PARAMS)
    assert np.bincount(long.point).max() > 40


def test_ndf_mean_is_the_beckmann_lobe(points):
    st, dsx, dsy = points
    slope, hz, beckmann = _beckmann_case(N_POINTS)
    # At a huge density every cell's level is past the dictionary: Beckmann exactly.
    limit = PARAMS.replace(chermain_log_microfacet_density=50.0)
    np.testing.assert_allclose(glint_ndf(chermain_cells(st, dsx, dsy, limit), slope, hz, limit),
                               beckmann, rtol=1e-9)
    spreads = {}
    for density in (11.0, 16.0, 20.0):
        p = PARAMS.replace(chermain_log_microfacet_density=density)
        d = glint_ndf(chermain_cells(st, dsx, dsy, p), slope, hz, p)
        assert abs(d.mean() / beckmann - 1.0) < 0.06, (density, d.mean() / beckmann)
        spreads[density] = d.std() / d.mean()
    # Fewer microfacets per cell: a coarser dictionary level, brighter and sparser glints.
    assert spreads[11.0] > spreads[16.0] > spreads[20.0] > 0.2


def test_relative_area_darkens_and_randomisation_mixes(points):
    st, dsx, dsy = points
    slope, hz, beckmann = _beckmann_case(N_POINTS)
    dense = PARAMS.replace(chermain_log_microfacet_density=20.0)
    quarter = dense.replace(chermain_microfacet_relative_area=0.25)
    cells = chermain_cells(st, dsx, dsy, quarter)
    assert 0.7 < (cells.weight == 0).mean() < 0.8
    # The paper drops the other cells: the mean is a quarter of the lobe.
    d = glint_ndf(cells, slope, hz, quarter)
    assert abs(d.mean() / (0.25 * beckmann) - 1.0) < 0.1
    fixed = dense.replace(chermain_density_randomization=0.0)
    d_fixed = glint_ndf(chermain_cells(st, dsx, dsy, fixed), slope, hz, fixed)
    d_mixed = glint_ndf(chermain_cells(st, dsx, dsy, dense), slope, hz, dense)
    assert d_mixed.std() > 1.3 * d_fixed.std()


def test_ndf_is_continuous_across_a_level_of_detail(points):
    # The footprint that puts the level at exactly 5 (cells of 2^-10 m), just below and above.
    st = points[0][:2000]
    slope, hz, _ = _beckmann_case(2000)
    p = PARAMS.replace(chermain_log_microfacet_density=11.0)
    values = []
    for minor in (2.0 ** -10 * (1 - 1e-6), 2.0 ** -10 * (1 + 1e-6), 2.0 ** -10 * 1.2):
        dsx, dsy = np.tile([minor, 0.0], (2000, 1)), np.tile([0.0, minor], (2000, 1))
        values.append(glint_ndf(chermain_cells(st, dsx, dsy, p), slope, hz, p))
    jump = np.abs(values[0] - values[1]).sum() / values[0].sum()
    change = np.abs(values[0] - values[2]).sum() / values[0].sum()
    assert jump < 1e-3 < 0.1 < change, (jump, change)


@pytest.mark.gl
@pytest.mark.parametrize("overrides", [dict(chermain_microfacet_relative_area=0.3),
                                       dict(chermain_log_microfacet_density=16.0,
                                            chermain_density_randomization=0.0)])
def test_gl_matches_reference_for_other_inputs(overrides):
    scene = sparkle_quad_scene(SparkleParams(method="chermain2020", **overrides))
    gl = Renderer(SIZE, SIZE).render(scene, aovs=("sparkle",))["sparkle"]
    ref = reference_sparkle(scene, SIZE, SIZE)
    assert ref.max() > 0 and np.isfinite(gl).all()
    assert np.abs(gl - ref).sum() / np.abs(ref).sum() < 1e-3
