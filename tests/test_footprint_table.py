"""The footprint mean table's fast path (prefix sums over sorted in-plane distances) against
the plain quadrature it replaces, and the cache key of the table."""
import numpy as np
import pytest

from usdsparkle.core.params import SparkleParams
from usdsparkle.core import footprint as fp


@pytest.mark.parametrize("tau, falloff, jitter, noise_density", [
    (0.075, 1.0, 100.0, 7.5),   # the defaults (scale 75)
    (0.0107, 3.0, 0.0, 7.5),    # no jitter: the single centre 0.5, sharp layers
    (0.5, 2.0, 3.0, 1.0),       # a flake wider than half a cell, clipped by the cell
    (2.0, 1.0, 100.0, 7.5),     # tau beyond every point's distance: all points count
    (0.3, 8.0, 0.4, 7.5),       # the highest falloff of the fast path, a narrow jitter
    (1e-7, 1.0, 100.0, 7.5),    # a flake smaller than the quadrature's spacing
    (3e4, 2.0, 100.0, 7.5),     # huge tau: (s / tau) -> 1, the v^k terms vanish
])
def test_fast_layer_means_match_the_direct_quadrature(tau, falloff, jitter, noise_density):
    values, weights = fp.jitter_distribution(jitter, noise_density)
    direct = fp.layer_means_direct(tau, falloff, values, weights)
    fast = fp._layer_means(tau, falloff, values, weights)
    assert fast.shape == direct.shape == (fp.C_NODES, fp.H_BINS)
    assert np.all(np.isfinite(fast))
    np.testing.assert_allclose(fast, direct, rtol=1e-10, atol=1e-12 * max(direct.max(), 1e-300))


def test_non_integer_falloff_takes_the_direct_quadrature():
    values, weights = fp.jitter_distribution(100.0, 7.5)
    np.testing.assert_array_equal(fp._layer_means(0.02, 1.5, values, weights),
                                  fp.layer_means_direct(0.02, 1.5, values, weights))


def test_materials_that_differ_only_in_noise_density_share_one_table():
    a = fp.fourier_table(SparkleParams(noise_density=7.5))
    b = fp.fourier_table(SparkleParams(noise_density=3.0))
    assert a is b  # p_d != 0 does not enter the jitter distribution
    off = fp.fourier_table(SparkleParams(noise_density=0.0))
    assert off is fp.fourier_table(SparkleParams(jitter=0.0))
    assert not np.allclose(off, a)


def test_fourier_table_is_the_old_fourier_series_of_the_direct_quadrature():
    params = SparkleParams(scale=60.0, falloff=2.0)
    values, weights = fp.jitter_distribution(params.jitter, params.noise_density)
    means = fp.layer_means_direct(params.tau, params.falloff, values, weights)
    centres = (np.arange(fp.H_BINS) + 0.5) / fp.H_BINS
    n = np.arange(1, fp.HARMONICS + 1)[:, None]
    sinc = np.sinc(n[:, 0] / fp.H_BINS)
    a = 2.0 * (means[:, None, :] * np.cos(2 * np.pi * n * centres)).mean(-1) / sinc
    b = 2.0 * (means[:, None, :] * np.sin(2 * np.pi * n * centres)).mean(-1) / sinc
    table = fp.fourier_table(params)
    kept = fp.harmonic_count(table)
    assert kept == fp.FEW_HARMONICS  # jittered flakes: the highest harmonics are dropped
    np.testing.assert_allclose(table[:, 0], means.mean(axis=1), rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(table[:, 1:2 * kept:2], a[:, :kept], rtol=1e-9, atol=1e-13)
    np.testing.assert_allclose(table[:, 2:2 * kept + 1:2], b[:, :kept], rtol=1e-9, atol=1e-13)
    assert not table[:, 1 + 2 * kept:].any()
    # what is dropped moves H by at most HARMONIC_TOL of the volume mean in every row
    tail = np.hypot(a, b)[:, kept:].sum(axis=1)
    assert np.all(tail <= fp.HARMONIC_TOL * table[:, 0])


def test_sharp_layers_keep_every_harmonic():
    # without jitter every flake sits at the cell's centre: the layers are sharp
    assert fp.harmonic_count(fp.fourier_table(SparkleParams(jitter=0.0))) == fp.HARMONICS


# The taus of the cases above that take the fast path, with others between them: tables of
# one batch share a falloff and jitter and differ in tau (the bench's many-material stage).
BATCH_TAUS = [0.075, 0.0107, 0.5, 2.0, 0.3, 1e-7, 3e4, 0.033, 0.0331, 0.132]


@pytest.mark.parametrize("falloff, jitter, noise_density", [
    (1.0, 100.0, 7.5), (3.0, 0.0, 7.5), (2.0, 3.0, 1.0), (8.0, 0.4, 7.5)])
def test_a_batch_of_tables_is_each_table_alone_bit_for_bit(falloff, jitter, noise_density):
    values, weights = fp.jitter_distribution(jitter, noise_density)
    batch = fp._layer_means_many(BATCH_TAUS, int(falloff), values, weights)
    assert len(batch) == len(BATCH_TAUS)
    for tau, means in zip(BATCH_TAUS, batch):
        np.testing.assert_array_equal(means, fp._layer_means(tau, falloff, values, weights))


def test_prefetch_computes_each_missing_table_once_and_the_same_tables():
    params = [SparkleParams(scale=50.0 + 0.5 * k) for k in range(6)]
    params += [SparkleParams(scale=50.0, falloff=2.0), SparkleParams(scale=55.0, falloff=2.0),
               SparkleParams(scale=50.0, falloff=1.5)]  # 1.5: no batch (direct quadrature)
    fp.clear_table_caches()
    alone = [fp.mean_table(p) for p in params]
    fp.clear_table_caches()
    assert fp.prefetch_tables(params + params[:2]) == 8  # the duplicates are computed once
    assert fp.prefetch_tables(params) == 0  # all cached now (1.5 is computed on first use)
    for p, table in zip(params, alone):
        np.testing.assert_array_equal(fp.mean_table(p), table)


def test_a_frame_of_many_materials_fills_the_tables_in_one_batch(monkeypatch):
    from usdsparkle.bench.materials import material_grid_stage, material_params
    from usdsparkle.render.renderer import Renderer
    from usdsparkle.scene import StageScene

    scene = StageScene(material_grid_stage(6)).frame(0.0)
    fp.clear_table_caches()
    batches = []
    many = fp._layer_means_many
    monkeypatch.setattr(fp, "_layer_means_many",
                        lambda taus, *a: batches.append(list(taus)) or many(taus, *a))
    renderer = Renderer(32, 18)
    try:
        renderer.render(scene)
    finally:
        renderer.release()
    taus = sorted(fp._table_inputs(material_params(k))[0] for k in range(6))
    assert [sorted(b) for b in batches] == [taus]
