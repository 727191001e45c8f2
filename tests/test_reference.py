"""The float64 reference of the sparkle model: pcg3d, Perlin noise, I_total, Ward, lights.

Expected values are worked out by hand (or by an independent scalar transcription of the
canonical reading) so that each test can fail on a wrong formula, not only on a crash.
Numpy warnings are errors here: an overflow or 0/0 inside the reference must not happen even
where its result would be discarded.
"""
from __future__ import annotations

import math

import numpy as np
import pytest

from usdsparkle.core.params import ROUGHNESS_MIN, SparkleParams
from usdsparkle.core.pcg import pcg3d, seed_vectors
from usdsparkle.core.perlin import (NOISE_TEXTURE_PERIOD, NOISE_TEXTURE_RESOLUTION, PERMUTATION,
                                    fade, grad, make_noise_texture, perlin3, texture_noise)
from usdsparkle.reference import (
    INSTANCE_ORDER, fade_factor, flake_intensity, flake_tint, grid_level, instance_level,
    remapped_view, sparkle_intensity, sparkle_radiance, tangent_frame, ward)
from usdsparkle.core.lights import light_irradiance
from usdsparkle.reference.ward import NV_MIN, S_MAX
from usdsparkle.scene.types import LightData

pytestmark = pytest.mark.filterwarnings("error")

Z = np.array([0.0, 0.0, 1.0])
X = np.array([1.0, 0.0, 0.0])
ZETA0 = (1.3 ** 4 - 2.0) / 10.0  # level of every distance below 2.376 m: z = 4


# ---------------------------------------------------------------------------------------- pcg3d

def _pcg3d_by_hand(x: int, y: int, z: int) -> tuple[int, int, int]:
    """The JCGT 2020 listing in Python integers, masked to 32 bits after every operation."""
    m = 0xFFFFFFFF
    x, y, z = ((c * 1664525 + 1013904223) & m for c in (x, y, z))
    x = (x + y * z) & m
    y = (y + z * x) & m
    z = (z + x * y) & m
    x, y, z = x ^ (x >> 16), y ^ (y >> 16), z ^ (z >> 16)
    x = (x + y * z) & m
    y = (y + z * x) & m
    z = (z + x * y) & m
    return x, y, z


def test_pcg3d_literal_values():
    # Worked out with _pcg3d_by_hand (Python integers); literal so a change to both shows.
    assert _pcg3d_by_hand(0, 0, 0) == (2611992518, 2833812075, 1058359340)
    assert _pcg3d_by_hand(1, 2, 3) == (4204755366, 1223881804, 1500469937)
    assert tuple(int(c) for c in pcg3d(np.array([0, 0, 0]))) == (2611992518, 2833812075, 1058359340)
    assert tuple(int(c) for c in pcg3d(np.array([1, 2, 3]))) == (4204755366, 1223881804, 1500469937)


@pytest.mark.parametrize("v", [(1, 2, 3), (0, 1, 0), (123456, 7, 0), (2 ** 32 - 1, 2 ** 31, 5),
                               (2 ** 31 - 1, 15, 0)])
def test_pcg3d_matches_the_listing(v):
    assert tuple(int(c) for c in pcg3d(np.array(v, dtype=np.int64))) == _pcg3d_by_hand(*v)


def test_pcg3d_is_vectorised_and_keeps_shape():
    keys = np.arange(2 * 4 * 3).reshape(2, 4, 3)
    out = pcg3d(keys)
    assert out.shape == keys.shape and out.dtype == np.uint32
    assert tuple(int(c) for c in out[1, 2]) == _pcg3d_by_hand(*(int(c) for c in keys[1, 2]))


def test_seed_vectors_follow_the_formula():
    r = seed_vectors(42, 5)
    assert r.shape == (5, 3) and r.dtype == np.float64
    for s in range(5):
        expected = np.array(_pcg3d_by_hand(42, s, 0)) / 2.0 ** 32 - 0.5
        np.testing.assert_array_equal(r[s], expected)
    assert np.all((r >= -0.5) & (r < 0.5))
    assert not np.allclose(seed_vectors(43, 5), r)
    np.testing.assert_array_equal(seed_vectors(42, 2), r[:2])


# ------------------------------------------------------------------------------------- perlin3

def test_permutation_is_perlins():
    assert sorted(PERMUTATION.tolist()) == list(range(256))
    assert PERMUTATION[:6].tolist() == [151, 160, 137, 91, 90, 15]
    assert PERMUTATION[-4:].tolist() == [215, 61, 156, 180]


def test_perlin_matches_the_published_java_values():
    # Perlin's reference ImprovedNoise.java gives these (quoted by many ports, e.g. Rosetta Code).
    assert perlin3(np.array([3.14, 42.0, 7.0])) == 0.13691995878400012
    assert perlin3(np.array([-4.2, 10.0, 6.0])) == 0.14208000000000043


def test_perlin_hand_computed_on_an_edge():
    # (0.25, 0, 0): cell (0,0,0); y = z = 0 so only the x edge counts: fade(v) = fade(w) = 0.
    # A = p[0] = 151, AA = p[151] = 17, hash p[17] = 36, 36 & 15 = 4: grad = +x = 0.25.
    # B = p[1] = 160, BA = p[160] = 119, hash p[119] = 86, 86 & 15 = 6: grad = +x = -0.75.
    # fade(0.25) = 0.25^3 (0.25 (1.5 - 15) + 10) = 0.103515625.
    # noise = 0.25 + 0.103515625 (-0.75 - 0.25) = 0.146484375.
    assert [PERMUTATION[k] for k in (151, 17, 160, 119)] == [17, 36, 119, 86]
    assert fade(np.float64(0.25)) == 0.103515625
    assert perlin3(np.array([0.25, 0.0, 0.0])) == 0.146484375
    # Midway the two edge gradients (+0.5 and -0.5) cancel.
    assert perlin3(np.array([0.5, 0.0, 0.0])) == 0.0


def test_fade_is_quintic_and_flat_at_the_lattice():
    assert fade(np.float64(0.0)) == 0.0 and fade(np.float64(1.0)) == 1.0
    assert fade(np.float64(0.5)) == 0.5
    h = 1e-6
    # Flat to third order: fade(h) = 10 h^3 + O(h^4); near 1 the float64 rounding dominates.
    assert fade(np.float64(h)) == pytest.approx(10 * h ** 3, rel=1e-4)
    assert abs(1.0 - fade(np.float64(1.0 - h))) < 1e-14


def test_grad_has_sixteen_cases_of_twelve_cube_edges():
    h = np.arange(16)
    vectors = np.stack([grad(h, 1.0, 0.0, 0.0), grad(h, 0.0, 1.0, 0.0), grad(h, 0.0, 0.0, 1.0)],
                       axis=-1)
    # Every gradient has two components +-1 and one 0: a cube-edge midpoint direction.
    assert np.all(np.sort(np.abs(vectors), axis=-1) == [0.0, 1.0, 1.0])
    edges = {tuple(v) for v in vectors.astype(int).tolist()}
    assert len(edges) == 12
    # Perlin's padding: 12..15 repeat (1,1,0), (-1,1,0), (0,-1,1), (0,-1,-1).
    assert vectors[12:].astype(int).tolist() == [[1, 1, 0], [0, -1, 1], [-1, 1, 0], [0, -1, -1]]
    rng = np.random.default_rng(3)
    x, y, z = rng.normal(size=(3, 16))
    np.testing.assert_array_equal(grad(h, -x, -y, -z), -grad(h, x, y, z))  # odd
    dotted = np.einsum("hk,kh->h", vectors, np.array([x, y, z]))
    np.testing.assert_allclose(grad(h, x, y, z), dotted,
                               rtol=1e-15)  # linear: the dot product with its gradient


def test_perlin_is_zero_on_the_lattice_and_periodic():
    rng = np.random.default_rng(4)
    lattice = rng.integers(-100000, 100000, size=(1000, 3)).astype(np.float64)
    np.testing.assert_array_equal(perlin3(lattice), 0.0)
    q = rng.uniform(-300, 300, size=(1000, 3))
    shift = 256.0 * rng.integers(-5, 5, size=(1000, 3))
    np.testing.assert_allclose(perlin3(q + shift), perlin3(q), atol=1e-9)
    # Huge coordinates are integers in float64: the noise is exactly zero there.
    assert perlin3(np.array([2.0 ** 60, -2.0 ** 55, 1e300])) == 0.0


def test_perlin_range_and_continuity():
    rng = np.random.default_rng(5)
    q = rng.uniform(-50, 50, size=(200000, 3))
    n = perlin3(q)
    assert np.all(np.abs(n) <= 1.0) and n.min() < -0.6 and n.max() > 0.6
    assert abs(n.mean()) < 0.01
    # Lipschitz across cell faces: steps of 1e-9 move the value by far less than 1e-6.
    faces = q.copy()
    faces[:, 0] = np.round(q[:, 0])  # on a cell face x = integer
    eps = np.array([1e-9, 0.0, 0.0])
    assert np.max(np.abs(perlin3(faces + eps) - perlin3(faces - eps))) < 1e-7


def test_perlin_refuses_non_finite_input():
    with pytest.raises(ValueError, match="finite"):
        perlin3(np.array([np.inf, 0.0, 0.0]))


# ---------------------------------------------------------------------------------- texture noise

def test_texture_noise_is_exact_at_texel_centres():
    tex = make_noise_texture(8, 4)
    assert tex.shape == (8, 8, 8) and tex.dtype == np.float32 and not tex.flags.writeable
    i, j, k = 3, 5, 1
    centre = (np.array([i, j, k]) + 0.5) * 4 / 8  # (1.75, 2.75, 0.75)
    assert texture_noise(centre, tex, 4) == np.float64(tex[k, j, i])  # [z, y, x] layout
    # Inside [0, period - 1]^3 it is Perlin's own noise, at the float16 precision uploaded.
    assert tex[k, j, i] == np.float32(np.float16(perlin3(centre)))
    assert np.std(tex) > 0.1
    default = make_noise_texture()
    assert default.shape == (NOISE_TEXTURE_RESOLUTION,) * 3 and NOISE_TEXTURE_PERIOD == 16
    centre = (np.array([100, 7, 127]) + 0.5) * NOISE_TEXTURE_PERIOD / NOISE_TEXTURE_RESOLUTION
    assert texture_noise(centre, default) == np.float64(default[127, 7, 100])
    assert default[127, 7, 100] == np.float32(np.float16(perlin3(centre, NOISE_TEXTURE_PERIOD)))


def test_noise_texture_refuses_an_all_zero_sampling():
    # 8 texels over 32 lattice units: centres at 2, 6, 10, ... all on the lattice.
    with pytest.raises(ValueError, match="lattice point"):
        make_noise_texture(8, 32)


def test_tiled_perlin_is_perlin_inside_one_period_and_seamless():
    rng = np.random.default_rng(28)
    q = rng.uniform(0.0, 15.0, size=(5000, 3))
    np.testing.assert_array_equal(perlin3(q, 16), perlin3(q))
    shift = 16.0 * rng.integers(-3, 4, size=(5000, 3))
    np.testing.assert_allclose(perlin3(q + shift, 16), perlin3(q, 16), atol=1e-12)
    edge = np.array([[16.0 - 1e-9, 3.3, 4.4], [16.0 + 1e-9, 3.3, 4.4]])
    a, b = perlin3(edge, 16)
    assert abs(a - b) < 1e-7  # no seam at the wrap


def test_texture_noise_filters_trilinearly_with_repeat():
    # A 2-texel ramp along x (y, z constant): the filter interpolates between texel centres
    # s = 0.25 and 0.75 and wraps from the last texel to the first.
    tex = np.zeros((1, 1, 2))
    tex[0, 0, 1] = 1.0
    period = 4.0  # q = 1 is texel 0's centre, q = 3 texel 1's
    def at(qx):
        return float(texture_noise(np.array([qx, 0.7, 2.9]), tex, period))
    assert at(1.0) == 0.0 and at(3.0) == 1.0
    assert at(2.0) == 0.5 and at(1.5) == 0.25
    assert at(4.0) == 0.5  # halfway between texel 1 (q=3) and texel 0 repeated (q=5)
    assert at(1.0 + 4.0 * 7) == 0.0 and at(-1.0) == 1.0  # repeat
    # The layout is [z, y, x]: a ramp stored on the first axis varies with q_z.
    tex_z = np.zeros((2, 1, 1))
    tex_z[1, 0, 0] = 1.0
    assert float(texture_noise(np.array([0.1, 0.2, 2.0]), tex_z, period)) == 0.5


def test_noise_texture_approximates_perlin():
    # 4 texels per lattice unit over a 16-unit tile: the trilinear texture stays close to perlin3
    # (a mean error of about 10 % of the noise's spread: a different function, but near).
    period = 16.0
    tex = make_noise_texture(64, period)
    rng = np.random.default_rng(6)
    q = rng.uniform(1.0, 15.0, size=(20000, 3))
    err = np.abs(texture_noise(q, tex, period) - perlin3(q))
    assert err.max() < 0.2 and err.mean() < 0.04
    # A half-texel slip of the mapping would show: the error grows several times.
    slipped = np.abs(texture_noise(q + 0.5 * period / 64, tex, period) - perlin3(q))
    assert slipped.mean() > 3 * err.mean()


# ----------------------------------------------------------------------------- sparkle helpers

def test_grid_level_by_hand():
    z, zeta = grid_level(np.array([0.0, 1.0, 2.37, 2.38, 1e6]))
    # z = floor(log2(0.3 d + 3) / log2 1.3): log2 3 / 0.3785 = 4.19; the step to 5 is at
    # d = (1.3^5 - 3) / 0.3 = 2.3764 m; at 1e6 m log2(300003) / 0.3785 = 48.07.
    np.testing.assert_array_equal(z, [4, 4, 4, 5, 48])
    np.testing.assert_allclose(zeta[0], 0.08561, rtol=1e-14)
    np.testing.assert_allclose(zeta[3], (1.3 ** 5 - 2) / 10, rtol=1e-14)
    np.testing.assert_allclose(instance_level(zeta[0], 0), 1.2 / 0.8561, rtol=1e-14)
    np.testing.assert_allclose(instance_level(zeta[0], -1), -3.8 / 0.8561, rtol=1e-14)
    np.testing.assert_allclose(instance_level(zeta[0], 1), 6.2 / 0.8561, rtol=1e-14)


def test_remapped_view_wraps_only_beyond_one():
    vdir = np.array([0.6, -0.8, 0.0])
    np.testing.assert_array_equal(remapped_view(vdir, np.float64(0.5)), 0.5 * vdir)
    np.testing.assert_allclose(remapped_view(vdir, np.float64(10.0)), [0.0, -0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(remapped_view(vdir, np.float64(2.5)), [0.5, -0.0, 0.0], atol=1e-15)
    np.testing.assert_allclose(remapped_view(vdir, np.float64(3.0)), [0.8, -0.4, 0.0], atol=1e-14)


def _place(offset_in_cell, vdir, r, params, cell=(3.0, -2.0, 7.0), zeta=ZETA0, depth=2.0):
    """P and C so that instance 0 lands at `cell + 0.5 + offset` with LOD distance override 0.

    p = p_s l_0 P + p_v (v + r)/|v + r| is solved for P, with v = zeta Vdir (no wrap: zeta < 1).
    """
    vdir = np.asarray(vdir, dtype=np.float64)
    a = zeta * vdir + r
    target = np.asarray(cell) + 0.5 + np.asarray(offset_in_cell)
    level = 1.2 / (10.0 * zeta)
    P = (target - params.view_influence * a / np.linalg.norm(a)) / (params.scale * level)
    return P, P - depth * vdir


FLAT = dict(jitter=0.0, grid_count=1, seed_count=1)
R0 = np.array([[0.1, 0.2, -0.3]])


@pytest.mark.parametrize("size,falloff,peak", [(1.0, 1.0, 20.0), (1.5, 2.0, 7.0), (0.3, 0.5, 1.0)])
def test_flake_profile_at_normal_incidence(size, falloff, peak):
    # jitter 0: 0.5 fract(0 + 0.5) = 0.25, so dp = fract(p) - 0.5 (flake at the cell centre);
    # view along -N: t = 0, rho = dp, I = peak ((tau - |dp|^2) / tau)^falloff.
    params = SparkleParams(size=size, falloff=falloff, peak=peak, **FLAT)
    tau = size * 75.0 ** 2 / 75000.0
    radius = math.sqrt(tau)
    offsets = np.array([[0, 0, 0], [0.5 * radius, 0, 0], [0, -0.3 * radius, 0.6 * radius],
                        [0.9 * radius, 0, 0], [1.1 * radius, 0, 0], [0, 0, -1.01 * radius]])
    offsets = np.minimum(offsets, 0.49)  # stay in the cell for the large flakes
    for off in offsets:
        P, C = _place(off, -Z, R0[0], params)
        got = sparkle_intensity(P, C, Z, params, seed_vectors=R0, dist=0.0)
        d2 = float(np.dot(off, off))
        expected = peak * ((tau - d2) / tau) ** falloff if d2 < tau else 0.0
        assert got == pytest.approx(expected, rel=1e-9, abs=1e-9)


def test_flake_is_stretched_along_the_view_at_grazing_angles():
    # Vdir = (sin 60, 0, -cos 60), N = z: t = (sin 60, 0, 0), rho_x = cos 60 dp_x = dp_x / 2.
    params = SparkleParams(**FLAT)
    tau = 75.0 ** 2 / 75000.0
    vdir = np.array([math.sin(math.pi / 3), 0.0, -0.5])
    a = 1.5 * math.sqrt(tau)
    P, C = _place([a, 0, 0], vdir, R0[0], params)
    got = sparkle_intensity(P, C, Z, params, seed_vectors=R0, dist=0.0)
    assert got == pytest.approx(20.0 * (1.0 - 0.25 * a * a / tau), rel=1e-9)
    P, C = _place([0, a, 0], vdir, R0[0], params)  # across the view: not stretched
    assert sparkle_intensity(P, C, Z, params, seed_vectors=R0, dist=0.0) == 0.0


def test_jitter_zero_puts_every_flake_at_the_cell_centre():
    # With tau >= 0.75 (> max |fract(p) - 0.5|^2) every point at normal incidence sparkles.
    params = SparkleParams(scale=300.0, **FLAT)  # tau = 1.2
    rng = np.random.default_rng(7)
    P = rng.uniform(-1, 1, size=(2000, 3))
    P[:, 2] = 0.0
    C = P + 1.5 * Z
    got = sparkle_intensity(P, C, np.broadcast_to(Z, P.shape), params, seed_vectors=R0)
    assert np.all(got > 20.0 * (1.0 - 0.75 / 1.2) - 1e-9)


def test_seed_and_instance_counts_add_up():
    rng = np.random.default_rng(8)
    P = rng.uniform(-0.5, 0.5, size=(4000, 3))
    C = np.array([0.3, -0.2, 1.7])
    N = np.broadcast_to(Z, P.shape)
    base = SparkleParams()
    r = seed_vectors(base.seed, 3)
    parts = {(s, i): flake_intensity(P, C, N, r[s], i, base)[0]
             for s in range(3) for i in (-1, 0, 1)}
    total = sparkle_intensity(P, C, N, base)
    np.testing.assert_allclose(total, sum(parts.values()), rtol=1e-12)
    assert total.max() > 0.0
    # gridCount takes the instances in the order 0, -1, +1.
    assert INSTANCE_ORDER == (0, -1, 1)
    one = sparkle_intensity(P, C, N, base.replace(grid_count=1, seed_count=1))
    two = sparkle_intensity(P, C, N, base.replace(grid_count=2, seed_count=1))
    np.testing.assert_allclose(one, parts[0, 0], rtol=1e-12)
    np.testing.assert_allclose(two - one, parts[0, -1], atol=1e-12)
    # Two identical seed vectors give twice one.
    twice = sparkle_intensity(P, C, N, base, seed_vectors=np.vstack([r[1], r[1]]))
    once = sparkle_intensity(P, C, N, base, seed_vectors=r[1:2])
    np.testing.assert_allclose(twice, 2.0 * once, rtol=1e-12)


def test_seed_vectors_override_and_material_seed():
    rng = np.random.default_rng(9)
    P = rng.uniform(-0.5, 0.5, size=(3000, 3))
    C = np.array([0.0, 0.0, 2.0])
    N = np.broadcast_to(Z, P.shape)
    params = SparkleParams(seed=1234)
    default = sparkle_intensity(P, C, N, params)
    explicit = sparkle_intensity(P, C, N, params, seed_vectors=seed_vectors(1234, 3))
    np.testing.assert_array_equal(default, explicit)
    other = sparkle_intensity(P, C, N, params.replace(seed=1235))
    assert np.mean(np.abs(other - default) > 1e-6) > 0.2


def test_dist_override_sets_the_level():
    rng = np.random.default_rng(10)
    P = rng.uniform(-0.5, 0.5, size=(3000, 3))
    P[:, 2] = 0.0
    N = np.broadcast_to(Z, P.shape)
    direction = np.array([0.3, 0.1, 1.0]) / math.sqrt(1.1)
    far = sparkle_intensity(P, P + 100.0 * direction, N, SparkleParams(), dist=0.0)
    near = sparkle_intensity(P, P + 1.0 * direction, N, SparkleParams())  # 1 m: same z = 4
    np.testing.assert_allclose(far, near, atol=1e-9)
    far_default = sparkle_intensity(P, P + 100.0 * direction, N, SparkleParams())
    assert np.mean(np.abs(far_default - near) > 1e-6) > 0.2


def test_fade_halves_every_fade_distance():
    rng = np.random.default_rng(11)
    P = rng.uniform(-0.5, 0.5, size=(3000, 3))
    C = np.array([0.0, 0.0, 2.0])
    N = np.broadcast_to(Z, P.shape)
    plain = sparkle_intensity(P, C, N, SparkleParams(), dist=5.0)
    half = sparkle_intensity(P, C, N, SparkleParams(fade_distance=5.0), dist=5.0)
    quarter = sparkle_intensity(P, C, N, SparkleParams(fade_distance=2.5), dist=5.0)
    assert plain.max() > 0
    np.testing.assert_allclose(half, 0.5 * plain, rtol=1e-15)
    np.testing.assert_allclose(quarter, 0.25 * plain, rtol=1e-15)
    assert fade_factor(np.array([0.0, 3.0]), 0.0).tolist() == [1.0, 1.0]
    assert fade_factor(np.array([1e300]), 1e-300)[0] == 0.0


def test_colour_variation_keeps_the_mean():
    rng = np.random.default_rng(12)
    cells = np.floor(rng.uniform(-1e6, 1e6, size=(200000, 3)))
    tint = flake_tint(cells, 2, -1, 77, 1.0)
    assert np.all((tint >= 0.0) & (tint < 2.0))
    np.testing.assert_allclose(tint.mean(axis=0), 1.0, atol=0.01)
    half = flake_tint(cells, 2, -1, 77, 0.5)
    np.testing.assert_allclose(half, 0.5 + 0.5 * tint, rtol=1e-15)
    np.testing.assert_array_equal(flake_tint(cells, 0, 0, 0, 0.0), 1.0)
    # By hand for one cell: m = cell mod 65536, key = m + (1013 s, 7919 (i + 1), seed).
    cell = np.array([-3.0, 70000.0, 12.0])  # m = (65533, 4464, 12)
    u = np.array(_pcg3d_by_hand(65533 + 1013 * 2, 4464 + 7919 * 0, 12 + 77)) / 2.0 ** 32
    np.testing.assert_allclose(flake_tint(cell, 2, -1, 77, 0.6), 0.4 + 0.6 * 2 * u, rtol=1e-15)
    u = np.array(_pcg3d_by_hand(65533 + 1013 * 5, 4464 + 7919 * 2, 12 + 9)) / 2.0 ** 32
    np.testing.assert_allclose(flake_tint(cell, 5, 1, 9, 1.0), 2 * u, rtol=1e-15)
    # The cell hash wraps at 65536 per component.
    np.testing.assert_array_equal(flake_tint(cells + 65536.0 * 3, 2, -1, 77, 1.0), tint)


def test_rgb_intensity():
    rng = np.random.default_rng(13)
    P = rng.uniform(-0.5, 0.5, size=(20000, 3))
    C = np.array([0.0, 0.0, 2.0])
    N = np.broadcast_to(Z, P.shape)
    plain = SparkleParams()
    scalar = sparkle_intensity(P, C, N, plain)
    rgb = sparkle_intensity(P, C, N, plain, return_rgb=True)
    assert rgb.shape == P.shape
    np.testing.assert_array_equal(rgb, np.repeat(scalar[:, None], 3, axis=1))
    varied = plain.replace(color_variation=0.8)
    np.testing.assert_array_equal(sparkle_intensity(P, C, N, varied), scalar)
    rgb_varied = sparkle_intensity(P, C, N, varied, return_rgb=True)
    assert np.all(rgb_varied <= 1.8 * scalar[:, None] + 1e-12)
    assert not np.allclose(rgb_varied, rgb)
    np.testing.assert_allclose(rgb_varied.sum(axis=0) / scalar.sum(), 1.0, atol=0.05)


def _canonical_i_total(P, C, N, seed):
    """Scalar transcription of docs/model.md Part 1, steps 1-6, with the paper's parameters."""
    rs_all = [tuple(float(c) for c in row) for row in seed_vectors(seed, 3)]
    dist = math.dist(P, C)
    z = math.floor(math.log2(0.3 * dist + 3) / 0.37851162325)
    zeta = (1.3 ** z - 2) / 10
    vdir = [(P[k] - C[k]) / dist for k in range(3)]
    v = [math.copysign(abs(zeta * c) % 1.0, zeta * c) for c in vdir]
    vn = sum(vdir[k] * N[k] for k in range(3))
    t = [vdir[k] - vn * N[k] for k in range(3)]
    tt = sum(c * c for c in t)
    tau = 75 ** 2 / 75000
    total = 0.0
    for rs in rs_all:
        for i in (-1, 0, 1):
            level = (1.2 + 5 * i) / (10 * zeta)
            a = [v[k] + rs[k] for k in range(3)]
            na = math.sqrt(sum(c * c for c in a))
            p = [75 * level * P[k] + 8 * a[k] / na for k in range(3)]
            fl = [math.floor(c) for c in p]
            q = np.array([7.5 / 75 * rs[k] * fl[k] for k in range(3)])
            j = 100 * float(perlin3(q)) + 0.5
            jit = 0.5 * (j - math.floor(j))
            dp = [p[k] - fl[k] + jit - 0.75 for k in range(3)]
            dpt = sum(dp[k] * t[k] for k in range(3))
            rho = [dp[k] + (abs(vn) - 1) * dpt * t[k] / tt for k in range(3)]
            delta = sum(c * c for c in rho)
            total += 20 * (tau - delta) / tau if tau > delta else 0.0
    return total


def test_paper_parameters_give_exactly_the_canonical_reading():
    rng = np.random.default_rng(14)
    P = rng.uniform(-2, 2, size=(300, 3))
    C = np.array([0.4, 3.0, 1.0])
    N = rng.normal(size=(300, 3))
    N /= np.linalg.norm(N, axis=1, keepdims=True)
    got = sparkle_intensity(P, C, N, SparkleParams(seed=5))
    expected = [_canonical_i_total(tuple(P[k]), tuple(C), tuple(N[k]), 5) for k in range(300)]
    assert np.count_nonzero(expected) > 30
    np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-9)


def test_texture_noise_mode_uses_the_texels():
    rng = np.random.default_rng(15)
    P = rng.uniform(-0.5, 0.5, size=(3000, 3))
    C = np.array([0.0, 0.0, 2.0])
    N = np.broadcast_to(Z, P.shape)
    tex = make_noise_texture()
    a = sparkle_intensity(P, C, N, SparkleParams(), noise="texture", noise_texels=tex)
    flat = sparkle_intensity(P, C, N, SparkleParams(), noise="texture",
                             noise_texels=np.zeros((4, 4, 4)))
    no_jitter = sparkle_intensity(P, C, N, SparkleParams(jitter=0.0))
    np.testing.assert_allclose(flat, no_jitter, atol=1e-12)  # eta = 0: fract(0.5) again
    assert np.mean(np.abs(a - flat) > 1e-6) > 0.1
    with pytest.raises(ValueError, match="noise_texels"):
        sparkle_intensity(P, C, N, SparkleParams(), noise="texture")
    with pytest.raises(ValueError, match="noise must be"):
        sparkle_intensity(P, C, N, SparkleParams(), noise="simplex")


# ------------------------------------------------------------------------------------------ Ward

def _ward_textbook(n, t, l, v, ax, ay, ks):
    """Eq 11 written out with math, no guards (for lit, well-conditioned inputs only)."""
    b = np.cross(n, t)
    h = (l + v) / np.linalg.norm(l + v)
    nl, nv, hn = float(n @ l), float(n @ v), float(h @ n)
    alpha = math.sqrt(ks * nl / nv)
    beta = nl / (4 * math.pi * ax * ay)
    gamma = math.exp(-2 * ((float(h @ t) / ax) ** 2 + (float(h @ b) / ay) ** 2) / (1 + hn))
    return alpha * beta * gamma


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


def test_ward_closed_form_at_h_equal_n():
    params = SparkleParams(roughness_x=0.3, roughness_y=0.7, specular=0.05)
    peak = math.sqrt(0.05) / (4 * math.pi * 0.21)
    assert ward(Z, X, Z, Z, params) == pytest.approx(peak, rel=1e-14)
    c, s = math.cos(math.pi / 6), math.sin(math.pi / 6)  # mirror pair at 30 degrees: H = N
    L, V = np.array([s, 0, c]), np.array([-s, 0, c])
    assert ward(Z, X, L, V, params) == pytest.approx(math.sqrt(0.05) * c / (4 * math.pi * 0.21),
                                                     rel=1e-13)


def test_ward_matches_the_formula_and_its_symmetries():
    rng = np.random.default_rng(16)
    params = SparkleParams(roughness_x=0.2, roughness_y=0.6, specular=0.045)
    for _ in range(50):
        L = _unit(rng.normal(size=3) * [1, 1, 0.3] + [0, 0, 1.0])
        V = _unit(rng.normal(size=3) * [1, 1, 0.3] + [0, 0, 1.0])
        T = _unit(np.cross(Z, rng.normal(size=3)))
        expected = _ward_textbook(Z, T, L, V, 0.2, 0.6, 0.045)
        assert ward(Z, T, L, V, params) == pytest.approx(expected, rel=1e-12)
        assert ward(Z, -T, L, V, params) == pytest.approx(expected, rel=1e-12)
        B = np.cross(Z, T)  # swap the axes with the roughnesses
        swapped = params.replace(roughness_x=0.6, roughness_y=0.2)
        assert ward(Z, B, L, V, swapped) == pytest.approx(expected, rel=1e-12)
        # The paper's alpha beta is not reciprocal: s(L, V) / s(V, L) = (N.L / N.V)^2.
        assert ward(Z, T, V, L, params) * (L[2] / V[2]) ** 2 == pytest.approx(expected, rel=1e-12)
    iso = SparkleParams(roughness_x=0.4, roughness_y=0.4)
    L, V = _unit([0.3, 0.2, 1.0]), _unit([-0.5, 0.1, 0.8])
    values = [ward(Z, np.array([math.cos(a), math.sin(a), 0]), L, V, iso)
              for a in np.linspace(0, 3, 7)]
    np.testing.assert_allclose(values, values[0], rtol=1e-13)


def test_ward_is_zero_below_the_horizon():
    params = SparkleParams()
    L, V = _unit([0.2, 0, 1]), _unit([-0.3, 0.1, 1])
    below = np.array([L[0], L[1], -L[2]])
    assert ward(Z, X, below, V, params) == 0.0
    assert ward(Z, X, L, np.array([V[0], V[1], -V[2]]), params) == 0.0
    assert ward(Z, X, X, V, params) == 0.0  # N.L = 0
    assert ward(Z, X, L, -L, params) == 0.0  # L = -V: H undefined, unlit anyway


def test_tangent_frame_fallbacks():
    for t in (np.zeros(3), Z, -3.0 * Z, np.array([0.0, 0.0, 1.0 + 1e-12])):
        n, tt, b = tangent_frame(Z, t)
        np.testing.assert_allclose([n @ n, tt @ tt, b @ b], 1.0, rtol=1e-12)
        np.testing.assert_allclose([n @ tt, n @ b, tt @ b], 0.0, atol=1e-12)
    n, tt, b = tangent_frame(_unit([1, 1, 0]), np.array([2.0, 0.0, 0.0]))
    np.testing.assert_allclose(tt, _unit([1, -1, 0]), atol=1e-15)
    for nz in (-1.0, -0.0, 1e-300):  # the orthonormal-basis branch on both hemispheres
        n, tt, b = tangent_frame(np.array([0.0, 0.0, nz]) if nz != 0 else -Z, np.zeros(3))
        assert np.all(np.isfinite(tt)) and abs(tt @ tt - 1.0) < 1e-12


# ---------------------------------------------------------------------------------------- lights

def test_sphere_and_point_lights():
    le = (2.0, 3.0, 4.0)
    light = LightData("/World/Sphere", "sphere", le, position=(0.0, 0.0, 5.0), radius=0.5)
    P = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 4.8], [0.0, 0.0, 5.0]])
    E, L = light_irradiance(light, P)
    np.testing.assert_allclose(E[0], np.array(le) * math.pi * 0.25 / 16.0, rtol=1e-14)
    np.testing.assert_allclose(E[1], np.array(le) * math.pi, rtol=1e-14)  # inside: d < r
    np.testing.assert_allclose(L[:2], [Z, Z], rtol=1e-15)
    np.testing.assert_array_equal(L[2], 0.0)  # at the centre: no direction
    point = LightData("/World/Point", "point", le, position=(0.0, 0.0, 5.0), radius=0.0)
    E, L = light_irradiance(point, P)
    np.testing.assert_array_equal(E, 0.0)  # no radius, no power
    assert np.all(np.isfinite(L))


def test_rect_and_disk_lights_have_the_emitter_cosine():
    rect = LightData("/World/Rect", "rect", (1.0, 1.0, 1.0), position=(0.0, 0.0, 2.0),
                     direction=(0.0, 0.0, -1.0), width=0.5, height=0.4)
    c = math.cos(math.radians(40))
    P = np.array([[0.0, 0.0, 0.0], [2.0 * math.tan(math.radians(40)), 0.0, 0.0], [0, 0, 3.0],
                  [0.0, 0.0, 1.99]])
    E, L = light_irradiance(rect, P)
    d2 = 4.0 / c ** 2
    np.testing.assert_allclose(E[:, 0], [0.2 / 4.0, 0.2 * c / d2, 0.0, 0.2 / (0.2 / math.pi)],
                               rtol=1e-12)
    disk = LightData("/World/Disk", "disk", (1.0, 1.0, 1.0), position=(0.0, 0.0, 2.0),
                     direction=(0.0, 0.0, -1.0), radius=0.1)
    E, _ = light_irradiance(disk, P[:1])
    np.testing.assert_allclose(E[0], math.pi * 0.01 / 4.0, rtol=1e-14)


def test_distant_and_dome_lights():
    sun = LightData("/World/Sun", "distant", (1.0, 2.0, 3.0), direction=tuple(-_unit([1, 0, 1])),
                    angle=0.53)
    P = np.zeros((4, 3))
    E, L = light_irradiance(sun, P)
    theta = math.radians(0.53)
    np.testing.assert_allclose(E, np.tile([1.0, 2.0, 3.0], (4, 1)) * 2 * math.pi
                               * (1 - math.cos(theta / 2)), rtol=1e-10)
    np.testing.assert_allclose(L, np.tile(_unit([1, 0, 1]), (4, 1)), rtol=1e-15)
    E, _ = light_irradiance(LightData("/S", "distant", (1.0, 2.0, 3.0), angle=0.0), P)
    np.testing.assert_array_equal(E, np.tile([1.0, 2.0, 3.0], (4, 1)))
    dome = LightData("/World/Dome", "dome", (0.5, 0.5, 0.5))
    V = _unit([0.3, 0.0, 1.0])
    E, L = light_irradiance(dome, P[:1], N=Z, V=V)
    np.testing.assert_allclose(E[0], 0.5 * math.pi, rtol=1e-15)
    np.testing.assert_allclose(L[0], [-V[0], 0.0, V[2]], rtol=1e-15)
    with pytest.raises(ValueError, match="/World/Dome"):
        light_irradiance(dome, P)
    with pytest.raises(ValueError, match="/World/Cyl.*unknown light kind"):
        light_irradiance(LightData("/World/Cyl", "cylinder", (1, 1, 1)), P)


# -------------------------------------------------------------------------------------- radiance

def _scene(n=3000, seed=17):
    rng = np.random.default_rng(seed)
    P = rng.uniform(-0.5, 0.5, size=(n, 3))
    P[:, 2] = 0.0
    N = np.broadcast_to(Z, P.shape)
    T = np.broadcast_to(X, P.shape)
    C = np.array([0.2, -0.1, 1.5])
    lights = [LightData("/A", "sphere", (3.0, 3.0, 3.0), position=(0.1, 0.4, 2.0), radius=0.2),
              LightData("/B", "distant", (1.0, 0.5, 0.2), direction=tuple(-_unit([0.2, 0, 1])))]
    return P, C, N, T, lights


def test_sparkle_radiance_composes_the_terms():
    P, C, N, T, lights = _scene()
    params = SparkleParams(color=(1.0, 0.5, 0.25), intensity=2.0, color_variation=0.3)
    got = sparkle_radiance(P, C, N, T, lights, params)
    V = (C - P) / np.linalg.norm(C - P, axis=1, keepdims=True)
    lit = 0.0
    for light in lights:
        E, L = light_irradiance(light, P)
        lit = lit + ward(N, T, L, V, params)[:, None] * E
    expected = (np.array([1.0, 0.5, 0.25]) * 2.0
                * sparkle_intensity(P, C, N, params, return_rgb=True) * lit)
    np.testing.assert_allclose(got, expected, rtol=1e-12)
    assert got.max() > 0
    np.testing.assert_array_equal(sparkle_radiance(P, C, N, T, [], params), 0.0)


def test_object_space_flakes_move_with_the_object():
    # Moving object, camera and lights rigidly, with sparkle space following the object,
    # leaves the radiance unchanged: the flakes stick to the object.
    P, C, N, T, lights = _scene(2000, 18)
    params = SparkleParams()
    a = 0.7
    k = _unit([1.0, 1.0, 0.0])  # Rodrigues rotation about a tilted axis: N = z moves too
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    rot = np.eye(3) + math.sin(a) * K + (1 - math.cos(a)) * K @ K
    move = np.eye(4)
    move[:3, :3] = rot
    move[:3, 3] = [12.0, -3.0, 0.5]
    moved_lights = [
        LightData("/A", "sphere", (3.0, 3.0, 3.0),
                  position=tuple(rot @ lights[0].position + move[:3, 3]), radius=0.2),
        LightData("/B", "distant", (1.0, 0.5, 0.2), direction=tuple(rot @ lights[1].direction))]
    before = sparkle_radiance(P, C, N, T, lights, params, sparkle_from_world=np.eye(4))
    after = sparkle_radiance(P @ rot.T + move[:3, 3], rot @ C + move[:3, 3], N @ rot.T, T @ rot.T,
                             moved_lights, params, sparkle_from_world=np.linalg.inv(move))
    assert before.max() > 0
    np.testing.assert_allclose(after, before, rtol=1e-6, atol=1e-9)
    world = sparkle_radiance(P @ rot.T + move[:3, 3], rot @ C + move[:3, 3], N @ rot.T, T @ rot.T,
                             moved_lights, params)
    assert not np.allclose(world, before, rtol=1e-3)  # world space: the pattern changes


# ----------------------------------------------------------------------------- stiff cases

def _bound(params, seeds=None, instances=None):
    seeds = params.seed_count if seeds is None else seeds
    instances = params.grid_count if instances is None else instances
    return params.peak * seeds * instances * (1.0 + params.color_variation)


def _check_finite_bounded(I, params, seeds=None):
    assert np.all(np.isfinite(I)) and np.all(I >= 0.0)
    assert np.all(I <= _bound(params, seeds) * (1 + 1e-12))


def test_camera_on_the_surface():
    params = SparkleParams()
    rng = np.random.default_rng(19)
    P = rng.uniform(-0.5, 0.5, size=(500, 3))
    N = np.broadcast_to(Z, P.shape)
    for C in (P, P + 1e-12 * Z, P + 1e-300 * Z):
        I = sparkle_intensity(P, C, N, params)
        _check_finite_bounded(I, params)
    I = sparkle_intensity(P, P + 2.0 * Z, N, params, dist=0.0)
    _check_finite_bounded(I, params)
    R = sparkle_radiance(P, P, N, np.broadcast_to(X, P.shape), _scene()[4], params)
    np.testing.assert_array_equal(R, 0.0)  # V = 0: N.V = 0, no specular


@pytest.mark.parametrize("distance", [1e4, 1e6, 1e12])
def test_camera_very_far(distance):
    params = SparkleParams()
    rng = np.random.default_rng(20)
    P = rng.uniform(-0.5, 0.5, size=(2000, 3))
    C = np.array([0.3, 0.2, 1.0]) * distance
    I = sparkle_intensity(P, C, np.broadcast_to(Z, P.shape), params)
    _check_finite_bounded(I, params)
    I = sparkle_intensity(P, np.array([0, 0, 2.0]), np.broadcast_to(Z, P.shape), params,
                          dist=np.full(2000, distance * 1e288))
    _check_finite_bounded(I, params)


def test_normal_incidence_is_continuous():
    params = SparkleParams(**FLAT)
    rng = np.random.default_rng(21)
    P = rng.uniform(-0.5, 0.5, size=(3000, 3))
    exact = sparkle_intensity(P, P + Z, np.broadcast_to(Z, P.shape), params, seed_vectors=R0,
                              dist=0.0)
    for tilt in (1e-7, 1e-5):  # t.t = 1e-14 (the switch) and 1e-10 (the stretch formula)
        C = P + _unit([tilt, 0.0, 1.0])
        near = sparkle_intensity(P, C, np.broadcast_to(Z, P.shape), params, seed_vectors=R0,
                                 dist=0.0)
        # Only the view term of p moves (by p_v * tilt), so I changes by O(tilt) at most.
        assert np.max(np.abs(near - exact)) < 2000 * tilt * params.peak + 1e-9


def test_grazing_view_and_light():
    params = SparkleParams()
    rng = np.random.default_rng(22)
    P = rng.uniform(-0.5, 0.5, size=(2000, 3))
    P[:, 2] = 0.0
    N = np.broadcast_to(Z, P.shape)
    C = P + np.array([3.0, 0.0, 0.0])  # view exactly in the tangent plane: N.V = 0
    _check_finite_bounded(sparkle_intensity(P, C, N, params), params)
    L = _unit([1.0, 0.0, 1.0])
    for nv in (0.0, 1e-12, 1e-6, NV_MIN / 2):
        V = np.array([math.sqrt(1 - nv * nv), 0.0, nv])
        s = ward(Z, X, L, V, params)
        assert math.isfinite(s) and s >= 0.0
        if nv > 0:  # alpha uses max(N.V, 1e-4): below, the value is the one at 1e-4
            assert NV_MIN == 1e-4
            clamped = _ward_textbook(Z, X, L, V, 0.5, 0.5, 0.045) * math.sqrt(nv / 1e-4)
            assert s == pytest.approx(clamped, rel=1e-9)
    for nl in (1e-300, 1e-12):
        s = ward(Z, X, np.array([math.sqrt(1 - nl * nl), 0.0, nl]), _unit([-0.3, 0, 1]), params)
        assert math.isfinite(s) and 0.0 <= s < 1e-15


@pytest.mark.parametrize("roughness", [1e-4, 1e-12, 1e-200, 5e-324])
def test_tiny_roughness(roughness):
    params = SparkleParams(roughness_x=roughness, roughness_y=roughness)
    peak = ward(Z, X, Z, Z, params)  # H = N: gamma = 1, beta = 1 / (4 pi a^2)
    a = max(roughness, ROUGHNESS_MIN)  # the renderer's clamp, and the reference's
    expected = min(math.sqrt(0.045) / (4 * math.pi) / a / a, S_MAX)
    assert peak == pytest.approx(expected, rel=1e-12)
    L, V = _unit([0.3, 0.0, 1.0]), _unit([-0.1, 0.2, 1.0])
    off = ward(Z, X, L, V, params)
    assert math.isfinite(off) and off == 0.0  # gamma underflows before beta overflows


@pytest.mark.parametrize("scale,expect_all", [(300.0, True), (1e200, True), (1e-3, False),
                                              (1e-160, False)])
def test_flake_size_extremes(scale, expect_all):
    params = SparkleParams(scale=scale)
    rng = np.random.default_rng(23)
    P = rng.uniform(-0.5, 0.5, size=(1000, 3))
    I = sparkle_intensity(P, np.array([0.0, 0.0, 2.0]), np.broadcast_to(Z, P.shape), params)
    _check_finite_bounded(I, params)
    if scale == 1e200:  # tau = inf: every term is the peak
        np.testing.assert_array_equal(I, 9 * 20.0)
    if expect_all:
        assert np.all(I > 0)
    else:
        assert np.mean(I > 0) < 0.01


@pytest.mark.parametrize("jitter,density", [(1e8, 7.5), (100.0, 1e8), (1e8, 1e8), (1e300, 1e300)])
def test_huge_jitter_and_noise_density(jitter, density):
    params = SparkleParams(jitter=jitter, noise_density=density)
    rng = np.random.default_rng(24)
    P = rng.uniform(-0.5, 0.5, size=(2000, 3))
    I = sparkle_intensity(P, np.array([0.0, 0.0, 2.0]), np.broadcast_to(Z, P.shape), params)
    _check_finite_bounded(I, params)
    assert 0.1 < np.mean(I > 0) < 0.95


@pytest.mark.parametrize("origin", [1e5, 1e6])
def test_points_far_from_the_origin(origin):
    params = SparkleParams()
    rng = np.random.default_rng(25)
    P = rng.uniform(-0.5, 0.5, size=(3000, 3)) + origin
    C = np.array([origin, origin, origin + 2.0])
    I = sparkle_intensity(P, C, np.broadcast_to(Z, P.shape), params)
    _check_finite_bounded(I, params)
    near_origin = sparkle_intensity(P - origin, C - origin, np.broadcast_to(Z, P.shape), params)
    # float64 keeps the pattern's statistics: as many points sparkle as near the origin.
    assert abs(np.mean(I > 0) - np.mean(near_origin > 0)) < 0.05


def test_degenerate_tangents_and_zero_normals():
    params = SparkleParams()
    P, C, N, T, lights = _scene(1000, 26)
    good = sparkle_radiance(P, C, N, T, lights, params)
    for bad_t in (np.zeros_like(T), N.copy(), 1e-200 * T):
        R = sparkle_radiance(P, C, N, bad_t, lights, params)
        assert np.all(np.isfinite(R))
        np.testing.assert_allclose(R, good, rtol=1e-10, atol=1e-15)  # isotropic: T irrelevant
    zero_n = np.zeros_like(N)
    I = sparkle_intensity(P, C, zero_n, params)
    _check_finite_bounded(I, params)
    np.testing.assert_array_equal(sparkle_radiance(P, C, zero_n, T, lights, params), 0.0)
    tiny_n = 1e-200 * N
    np.testing.assert_allclose(sparkle_radiance(P, C, tiny_n, T, lights, params), good,
                               rtol=1e-10, atol=1e-15)


def test_view_plus_seed_vector_zero():
    # dist 0: zeta = 0.08561; Vdir = -z gives v = (0, 0, -zeta); r_s = (0, 0, zeta) cancels it.
    params = SparkleParams(**FLAT)
    P = np.array([0.1, 0.2, 0.0])
    I = sparkle_intensity(P, P + Z, Z, params, seed_vectors=np.array([[0.0, 0.0, ZETA0]]),
                          dist=0.0)
    # Without the view term p = p_s l_0 P; cell offset by hand:
    p = 75.0 * 1.2 / (10 * ZETA0) * P
    dp = p - np.floor(p) - 0.5
    tau = 0.075
    expected = 20.0 * (tau - dp @ dp) / tau if dp @ dp < tau else 0.0
    assert I == pytest.approx(expected, abs=1e-12)


def test_randomised_sweep_stays_finite_and_bounded():
    rng = np.random.default_rng(27)
    choices = dict(
        scale=[1e-3, 0.5, 75.0, 300.0, 1e4, 1e200], view_influence=[0.0, 8.0, 1e3, 1e12],
        jitter=[0.0, 0.5, 100.0, 1e8], noise_density=[0.0, 7.5, 1e8],
        roughness_x=[1e-6, 0.05, 0.5, 1.0, 10.0], roughness_y=[1e-6, 0.05, 0.5, 1.0],
        specular=[0.0, 0.045, 1.0], peak=[0.0, 20.0, 1e3], falloff=[1e-3, 1.0, 50.0],
        size=[1e-3, 1.0, 10.0], color_variation=[0.0, 0.5, 1.0], fade_distance=[0.0, 1e-3, 10.0])
    n = 300
    for trial in range(30):
        fields = {k: float(rng.choice(v)) for k, v in choices.items()}
        params = SparkleParams(seed_count=int(rng.integers(1, 17)),
                               grid_count=int(rng.integers(1, 4)),
                               seed=int(rng.integers(0, 2 ** 31)), **fields)
        extent = float(rng.choice([1e-3, 1.0, 1e3, 1e6]))
        P = rng.uniform(-1, 1, size=(n, 3)) * extent
        C = P + rng.normal(size=(n, 3)) * float(rng.choice([0.0, 1e-9, 1.0, 1e4]))
        N = rng.normal(size=(n, 3)) * rng.choice([0.0, 1e-200, 1.0, 1e5], size=(n, 1))
        T = np.where(rng.uniform(size=(n, 1)) < 0.3, N, rng.normal(size=(n, 3)))
        I = sparkle_intensity(P, C, N, params, return_rgb=True)
        _check_finite_bounded(I, params)
        lights = [LightData("/S", "sphere", (1.0, 1.0, 1.0), position=tuple(C[0] + 1.0),
                            radius=0.1),
                  LightData("/D", "dome", (0.2, 0.2, 0.2)),
                  LightData("/R", "rect", (5.0, 5.0, 5.0), position=tuple(P[0] + 2.0),
                            direction=(0.0, 0.0, -1.0), width=1.0, height=1.0)]
        R = sparkle_radiance(P, C, N, T, lights, params)
        assert np.all(np.isfinite(R)) and np.all(R >= 0.0), (trial, params)


def test_ward_guards_are_the_renderers():
    """The log-s cap and N.V clamp are one number in both backends (the roughness clamp has one
    home, core/params.SparkleParams.alphas)."""
    import re
    from pathlib import Path

    from usdsparkle.reference.ward import LOG_S_MAX
    shader = (Path(__file__).resolve().parents[1] / "shaders" / "sparkle.glsl").read_text()
    defined = dict(re.findall(r"#define (SPARKLE_\w+) ([-+.\deE]+)", shader))
    assert float(defined["SPARKLE_LOG_S_MAX"]) == LOG_S_MAX
    assert float(defined["SPARKLE_NV_MIN"]) == NV_MIN
    # The cap acts: with k_s huge, N.L = 1 and N.V at its clamp, log s would pass 40.
    params = SparkleParams(roughness_x=1e-9, roughness_y=1e-9, specular=1e30)
    assert ward(Z, X, Z, Z, params) == pytest.approx(S_MAX, rel=1e-12)


def test_tangent_test_is_relative_to_the_tangents_length():
    """A scaled instance's tangent (length 1e-3 or 1e3) selects the same frame as a unit one."""
    from usdsparkle.reference.ward import tangent_frame
    t_unit = _unit([1.0, 0.0, 1e-4])  # leaning towards N = Z, well inside the usable range
    for length in (1e-3, 1.0, 1e3):
        _, t, _ = tangent_frame(Z, length * t_unit)
        np.testing.assert_allclose(t, [1.0, 0.0, 0.0], atol=1e-12)
    # Parallel to N within 1e-8 of its length: degenerate at every length (the basis of N).
    _, basis, _ = tangent_frame(Z, _unit([0.0, 0.0, 1.0]))
    for length in (1e-3, 1.0, 1e3):
        _, t, _ = tangent_frame(Z, length * _unit([1e-8, 0.0, 1.0]))
        np.testing.assert_allclose(t, basis, atol=1e-12)
