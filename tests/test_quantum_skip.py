"""The quantisation-skip study (usdsparkle/bench/quantum_skip.py, docs/quality.md "The
quantisation skip"): the term probe leaves the image alone and its factors bound the sparkle;
the quanta are those of the files `render` writes; the shares count what a tail skip drops."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from usdsparkle.bench import quantum_skip as qs
from usdsparkle.render.imagefile import write_image
from usdsparkle.render.renderer import Renderer
from usdsparkle.render.textures import srgb_to_linear
from usdsparkle.scene.loader import load_scene

W, H = 240, 135  # instance 0 live in part of the plane, 1 and 2 nowhere (alpha' 0)
PLANE = Path(__file__).resolve().parents[1] / "samples" / "paper" / "plane_1light.usda"


def _plane(quality: str):
    return qs.with_sparkle_params(load_scene(PLANE, aspect=W / H), quality=quality)


def test_the_probe_keeps_the_beauty_and_its_factors_bound_the_sparkle():
    probe = qs.probe_frame(_plane("footprint"), W, H)  # raises if the beauty changed
    on = probe.probed
    assert on.all()  # the plane fills the view
    alpha, cell = probe.alpha[on], probe.cell[on]
    assert np.all((alpha >= 0) & (alpha <= 1)) and np.all((cell >= 0) & (cell <= 1))
    assert (alpha[:, 0] > 0.0).any() and (alpha[:, 0] == 0.0).any()  # live and skipped terms
    assert probe.noise[on].any() and not probe.noise[on].all()
    # I_total <= peak tint fade (sum_g alpha'_g sum_s cell_gs + (1 - alpha'_g) seeds): the
    # sparkle must stay under F times that (a missing factor of F would break it)
    seeds = 3
    terms = (alpha[:, :, None] * cell).sum(axis=(1, 2)) + ((1.0 - alpha) * seeds).sum(axis=1)
    assert np.all(probe.sparkle[on] <= probe.factor[on] * terms[:, None] * (1 + 1e-4) + 1e-12)
    shares = qs.skip_shares(probe, "png8")
    for key, value in shares.items():
        if key.startswith("share_"):
            assert 0.0 <= value <= 1.0, key
    assert shares["live_seed_terms"] == 3 * shares["live_instances"]


def test_the_probe_leaves_paper_mode_alone():
    scene = _plane("paper")
    images = []
    for probe in (0, 1):
        renderer = Renderer(W, H, term_probe=probe)
        try:
            images.append(renderer.render(scene, aovs=qs.PROBE_AOVS))
            assert not any(k.term_probe for k in renderer.stats.variant_keys)
        finally:
            renderer.release()
    for aov in qs.PROBE_AOVS:
        np.testing.assert_array_equal(images[0][aov], images[1][aov])
    with pytest.raises(ValueError, match="term_probe"):
        Renderer(W, H, term_probe=3)
    with pytest.raises(ValueError, match="term_probe"):  # the uber program would ignore it
        Renderer(W, H, uber=True, term_probe=1)


def test_the_png_quantum_is_that_of_the_written_png(tmp_path):
    # values at the centre of their 8-bit code: a drop of 0.99 radius keeps the code, 2.01
    # radii (one whole step) changes it, in the PNG write_image makes
    codes = np.array([3.0, 10.0, 40.0, 128.0, 200.0, 250.0])
    centre = srgb_to_linear(codes / 255.0)
    alpha = np.ones_like(centre)
    radius = qs.png_half_step(centre, alpha)
    rows = np.stack([centre, centre - 0.99 * radius, centre - 2.01 * radius])
    image = np.repeat(rows[:, :, None], 3, axis=2).astype(np.float32)
    path = tmp_path / "steps.png"
    write_image(path, image)
    written = oiio.ImageBuf(str(path)).get_pixels(oiio.UINT8)[..., 0]
    np.testing.assert_array_equal(written[0], codes)
    np.testing.assert_array_equal(written[1], codes)
    assert np.all(written[2] < codes)


def test_the_half_quantum_is_the_float16_rounding_radius():
    values = np.array([1e-3, 0.1, 0.75, 1.0, 3.5, 100.0]).astype(np.float16).astype(np.float64)
    radius = qs.half_float_radius(values)
    np.testing.assert_array_equal((values - 0.99 * radius).astype(np.float16), values)
    assert np.all((values - 2.01 * radius).astype(np.float16) < values)


def _probe(beauty, sparkle, factor, alpha, cell, noise):
    one = lambda a: np.asarray(a, np.float64)[None, None]  # noqa: E731 - a 1x1 image
    return qs.TermProbe(one(beauty), one(sparkle), np.ones((1, 1), bool), one(factor),
                        one(alpha), np.zeros((1, 1)), one(cell), one(noise).astype(bool))


def test_the_shares_count_the_tail_whose_bound_fits_the_budget():
    # value 1.5 (alpha 1): half float radius 2^-11 = 4.9e-4; F = 2e-3 in every channel, so
    # the budget on sum alpha' cell is 0.244: instance 2 (alpha' 0) is no trip; instance 1's
    # three seeds (alpha' 0.05 each, 0.15) fit, instance 0's (0.8) do not
    cell = np.array([[1.0, 1.0, 1.0], [1.0, 0.2, 1.0], [0.0, 0.0, 0.0]])
    noise = np.array([[1, 1, 1], [0, 1, 1], [0, 0, 0]])
    probe = _probe([1.5, 1.5, 1.5, 1.0], [0.0, 0.0, 0.0], [2e-3] * 3, [0.8, 0.05, 0.0], cell,
                   noise)
    shares = qs.skip_shares(probe, "exr_half", block=1)
    assert shares["live_instances"] == 2 and shares["live_seed_terms"] == 6
    assert shares["share_instances"] == 0.5
    assert shares["share_seed_terms"] == 3 / 6
    assert shares["share_noise_peak_bound"] == 2 / 5  # noise runs in 5 terms, 2 of them skipped
    assert shares["share_trips_1x1_blocks"] == 0.5
    # a budget too small for instance 1's last seed alone: nothing is skipped
    small = _probe([1.5, 1.5, 1.5, 1.0], [0.0] * 3, [1.0] * 3, [0.8, 0.05, 0.0], cell, noise)
    assert qs.skip_shares(small, "exr_half", block=1)["share_seed_terms"] == 0.0
    # at the pre-sparkle value (1.5 - 0.75: radius 2^-12) the budget halves to 0.122: 2 seeds
    pre = _probe([1.5, 1.5, 1.5, 1.0], [0.75] * 3, [2e-3] * 3, [0.8, 0.05, 0.0], cell, noise)
    at_pre = qs.skip_shares(pre, "exr_half", "pre", block=1)
    assert at_pre["share_seed_terms"] == 2 / 6
    # the cell bound (0.05 + 0.01 + 0.05 = 0.11 <= 0.122) drops all three of instance 1
    assert at_pre["share_trips_1x1_blocks"] == pytest.approx(2 / 6)
    assert at_pre["share_trips_1x1_blocks_cell_bound"] == pytest.approx(3 / 6)


@pytest.mark.parametrize("args, says", [
    (["nosuch.usda"], "nosuch.usda: no such file"),
    ([str(PLANE), "--size", "abc"], "--size: 'abc': expected WIDTHxHEIGHT"),
    ([str(PLANE), "--size", "0x0"], "--size: '0x0': width and height must be above 0"),
    ([str(PLANE), "--quality", "paper"], "--quality: invalid choice: 'paper'"),
    ([str(PLANE), "--size", "16x9", "--quality", "filtered"], "smooth LOD"),
])
def test_the_command_names_what_it_cannot_measure_and_exits_2(args, says, capsys):
    with pytest.raises(SystemExit) as exit_:
        qs.main(args)
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert says in err and "Traceback" not in err
