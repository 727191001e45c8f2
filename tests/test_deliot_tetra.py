"""Deliot's tetrahedral interpolation over (rotation, ratio, lod) (reference `tetra_grids`).

Weights are a partition of unity, the closed-form prism split is the barycentric solve of the
point's tetrahedron, and the {grid: weight} map is continuous in theta, ratio and lod, across
rotation bins, ratio levels (the isotropic special case included) and lod levels.
"""
from __future__ import annotations

import numpy as np
import pytest

from usdsparkle.core.params import SparkleParams
from usdsparkle.reference.deliot2023 import MAX_ANISOTROPY, prism_weights, tetra_grids
from usdsparkle.gl_reference import reference_sparkle
from usdsparkle.render import Renderer
from testscenes import quad, scene_with, sparkle_material
from usdsparkle.scene.types import LightData

RNG_SEED = 11
SIZE = 48


def _rel_l1(a, b):
    return float(np.abs(a - b).sum() / max(np.abs(b).sum(), 1e-12))


def _random_points(rng, n):
    theta = rng.uniform(0.0, 180.0, n)
    ratio = np.exp2(rng.uniform(0.0, np.log2(MAX_ANISOTROPY), n))
    lod = rng.uniform(-6.0, 6.0, n)
    return theta, ratio, lod


def _grid_map_l1(a, b):
    """Per point, the L1 distance of the maps {(level, e, bin): summed weight} of two
    tetra_grids results (grids missing from one side count with weight 0)."""
    def keyed(result):
        levels, es, bins, weights = result
        keys = [np.stack([levels[k], es[k], bins[k]], axis=-1) for k in range(4)]
        return keys, weights

    def weight_of(keys, weights, key):
        return sum(np.where(np.all(keys[i] == key, axis=-1), weights[i], 0.0) for i in range(4))

    def first_occurrence(keys, k):  # count a repeated key once
        seen = np.zeros(keys[k].shape[0], bool)
        for i in range(k):
            seen |= np.all(keys[i] == keys[k], axis=-1)
        return ~seen

    ka, wa = keyed(a)
    kb, wb = keyed(b)
    total = np.zeros(ka[0].shape[0])
    for k in range(4):
        first = first_occurrence(ka, k)
        total += np.where(first, np.abs(weight_of(ka, wa, ka[k]) - weight_of(kb, wb, ka[k])), 0.0)
        in_a = weight_of(ka, np.ones_like(wa), kb[k]) > 0.0
        total += np.where(first_occurrence(kb, k) & ~in_a, weight_of(kb, wb, kb[k]), 0.0)
    return total


def test_weights_are_a_partition_of_unity():
    theta, ratio, lod = _random_points(np.random.default_rng(RNG_SEED), 50000)
    ratio[:50] = 1.0          # isotropic footprints
    ratio[50:100] = MAX_ANISOTROPY
    levels, es, bins, weights = tetra_grids(theta, ratio, lod)
    w = np.stack(weights)
    assert w.min() >= 0.0
    np.testing.assert_allclose(w.sum(axis=0), 1.0, atol=1e-12)
    e = np.stack(es)
    rho = np.exp2(e)
    b = np.stack(bins)
    # Grids are real: e is the point's level or the next, bins in [0, 2 rho), integral, and
    # the isotropic level has its one unrotated grid.
    e0 = np.floor(np.log2(ratio))
    assert np.all((e == e0) | (e == e0 + 1)) and np.all(b == np.floor(b))
    assert np.all((b >= 0) & (b < 2.0 * rho)) and np.all(b[e == 0] == 0)
    lod0 = np.floor(lod)
    assert np.all((np.stack(levels) == lod0) | (np.stack(levels) == lod0 + 1))
    # Exactly at a lattice vertex the weight sits on the vertex's grid alone.
    one = tetra_grids(np.array([45.0]), np.array([4.0]), np.array([2.0]))
    top = int(np.argmax(np.stack(one[3])[:, 0]))
    assert one[3][top][0] == 1.0 and (one[0][top][0], one[1][top][0], one[2][top][0]) == (2, 2, 2)


def test_closed_form_matches_a_barycentric_solve():
    # The prism over a generic triangle a, b, c: solve each tetrahedron's 4 x 4 system, keep
    # the one with non-negative weights, compare with prism_weights' slots.
    rng = np.random.default_rng(RNG_SEED)
    n = 4000
    corners = rng.normal(size=(n, 3, 2))
    tri = rng.dirichlet((1.0, 1.0, 1.0), n)
    z = rng.uniform(0.0, 1.0, n)
    z[:20] = tri[:20, 2]                   # on the split planes
    z[20:40] = tri[20:40, 1] + tri[20:40, 2]
    point = np.concatenate([np.einsum("nk,nkd->nd", tri, corners), z[:, None]], axis=1)
    vertex, level, weight = prism_weights(tri[:, 0], tri[:, 1], tri[:, 2], z)
    closed = np.zeros((n, 3, 2))
    rows = np.arange(n)
    for k in range(4):
        np.add.at(closed, (rows, vertex[k].astype(int), level[k].astype(int)), weight[k])
    tetrahedra = [((0, 0), (1, 0), (2, 0), (2, 1)), ((0, 0), (1, 0), (1, 1), (2, 1)),
                  ((0, 0), (0, 1), (1, 1), (2, 1))]
    solved = np.full((n, 3, 2), np.nan)
    for tet in tetrahedra:
        m = np.ones((n, 4, 4))
        for col, (v, zz) in enumerate(tet):
            m[:, :2, col] = corners[:, v]
            m[:, 2, col] = zz
        rhs = np.concatenate([point, np.ones((n, 1))], axis=1)
        lam = np.linalg.solve(m, rhs[..., None])[..., 0]
        inside = np.all(lam >= -1e-9, axis=1) & np.isnan(solved[:, 0, 0])
        found = np.zeros((n, 3, 2))
        for col, (v, zz) in enumerate(tet):
            found[:, v, zz] = lam[:, col]
        solved[inside] = found[inside]
    assert not np.isnan(solved).any()
    np.testing.assert_allclose(closed, solved, atol=1e-9)
    # The solve is a real check: a wrong split (z 0/1 swapped) is far from it.
    assert np.abs(closed[:, :, ::-1] - solved).max() > 0.5


def _boundary_points(rng, n):
    """Points on rotation-bin, ratio-level (ratio = 2 included) and lod boundaries, on all
    three at once, and on the cell's inner triangle edges y = 2x and y = 2 (1 - x)."""
    theta, ratio, lod = _random_points(rng, n)
    q = n // 5
    e = rng.integers(0, 5, q).astype(float)
    theta[:q] = rng.integers(0, 2 * 2 ** e.astype(int)) * (90.0 / 2.0 ** e)
    ratio[q:2 * q] = 2.0 ** rng.integers(1, 4, q)
    ratio[q:q + q // 3] = 2.0                        # the isotropic level's upper edge
    lod[2 * q:3 * q] = rng.integers(-5, 6, q)
    theta[3 * q:4 * q] = rng.integers(0, 8, q) * 22.5
    ratio[3 * q:4 * q] = 2.0 ** rng.integers(1, 4, q)
    lod[3 * q:4 * q] = rng.integers(-5, 6, q)
    e0 = rng.integers(1, 4, q).astype(float)
    x = rng.uniform(0.0, 0.5, q)
    x[q // 2:] = 1.0 - x[q // 2:]
    y = np.where(x <= 0.5, 2.0 * x, 2.0 * (1.0 - x))
    theta[4 * q:5 * q] = (rng.integers(0, 2 * 2 ** e0.astype(int)) + x) * (90.0 / 2.0 ** e0)
    ratio[4 * q:5 * q] = 2.0 ** e0 * (1.0 + y)
    return theta, ratio, lod


def _moved(theta, ratio, lod, axis, eps):
    theta, ratio, lod = theta.copy(), ratio.copy(), lod.copy()
    if axis == 0:
        theta = np.mod(theta + eps, 180.0)  # degrees
    elif axis == 1:
        ratio = np.clip(ratio * (1.0 + eps), 1.0, MAX_ANISOTROPY)
    else:
        lod = lod + eps
    return theta, ratio, lod


def test_grid_weights_are_continuous():
    rng = np.random.default_rng(RNG_SEED)
    random = _random_points(rng, 20000)
    edges = _boundary_points(rng, 20000)
    eps = 1e-7
    for points in (random, edges):
        for axis in range(3):
            before = _moved(*points, axis, -eps)
            after = _moved(*points, axis, eps)
            jump = _grid_map_l1(tetra_grids(*before), tetra_grids(*after))
            # weights move at most ~ (a few) x (the coordinate's change in cell units)
            assert jump.max() < 50.0 * eps, (axis, jump.max())
    # The metric sees grid identities: moving the upper level's weight to the neighbouring
    # bins (a wrong bin mapping) is a jump of about that weight.
    theta = np.full(8, 30.0) + np.arange(8) * 22.5
    ratio, lod = np.full(8, 3.0), np.zeros(8)
    a = tetra_grids(theta - 1e-5, ratio, lod)
    wrong = (a[0], a[1], [np.where(e > 1, b + 1.0, b) for e, b in zip(a[1], a[2])], a[3])
    assert _grid_map_l1(a, wrong).max() > 0.1


def test_the_isotropic_special_case_is_the_anisotropic_limit():
    # Just below ratio 2 the weights are those of level 1's bins at 45 degree spacing, as the
    # e0 = 1 cell has at its bottom edge; at ratio 1 the one unrotated grid holds everything.
    rng = np.random.default_rng(RNG_SEED)
    theta = rng.uniform(0.0, 180.0, 2000)
    lod = rng.uniform(-3.0, 3.0, 2000)
    below = tetra_grids(theta, np.full(2000, 2.0 - 1e-12), lod)
    at = tetra_grids(theta, np.full(2000, 2.0), lod)
    assert _grid_map_l1(below, at).max() < 1e-9
    iso = tetra_grids(theta, np.ones(2000), lod)
    for e, b, w in zip(iso[1], iso[2], iso[3]):
        assert np.all((w == 0.0) | ((e == 0.0) & (b == 0.0)))


@pytest.mark.gl
def test_gl_matches_the_reference_across_ratio_levels():
    # A quad seen at about 80 degrees from its normal: footprint ratios span the levels
    # e0 = 1 .. 3 and the major axis turns over ~40 degrees, so the GL shader's tetrahedra
    # (not just the isotropic special case of a facing quad) meet the float64 reference's.
    params = SparkleParams(method="deliot2023")
    light = LightData("/Light", "sphere", (60.0, 60.0, 60.0), position=(-0.6, 1.0, 0.3),
                      radius=0.05)
    scene = scene_with([quad()], [sparkle_material(sparkle=params)], [light],
                       eye=(0.6, -1.0, 0.2))
    gl = Renderer(SIZE, SIZE).render(scene, aovs=("sparkle",))["sparkle"]
    ref = reference_sparkle(scene, SIZE, SIZE)
    assert 0.05 < (ref.max(-1) > 0).mean() < 0.99
    assert _rel_l1(gl, ref) < 1e-3
    reseeded = params.replace(seed=params.seed + 1)
    other = reference_sparkle(scene, SIZE, SIZE, params_override=reseeded)
    assert _rel_l1(gl, other) > 0.05
