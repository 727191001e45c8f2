"""Light culling by bounded contribution: each light's reach, culling per draw by bounds and
per pixel by reach, and the beauty error of the default cutoff on the animated sample."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from usdsparkle.render.lights import LIGHT_CUTOFF_MAX_ERROR, pack_lights
from usdsparkle.render.renderer import Renderer
from usdsparkle.core.lights import light_irradiance
from usdsparkle.scene.light_reach import LIGHT_CUTOFF, cutoff_irradiance, light_reaches
from testscenes import quad, scene_with, sparkle_material, translate
from usdsparkle.scene.types import LightData
from usdsparkle.stability import relative_l1

REPO = Path(__file__).resolve().parents[1]
ANIMATED = REPO / "samples" / "paper" / "animated.usda"


def _sphere(path, le, position, radius=0.05):
    return LightData(path, "sphere", (le, le, le), position=position, radius=radius)


def test_reach_is_where_the_irradiance_falls_to_the_cutoff_of_the_brightest():
    box = (np.array([-0.5, -0.5, 0.0]), np.array([0.5, 0.5, 0.0]))  # centre at the origin
    bright = _sphere("/A", 100.0, (0.0, 0.0, 1.0))       # E at the centre: P / 1
    dim = _sphere("/B", 1.0, (5.0, 0.0, 0.0))
    sun = LightData("/Sun", "distant", (0.01, 0.01, 0.01), angle=1.0)
    lights = [bright, dim, sun]
    reaches = light_reaches(lights, [box], 0.01)
    # E_ref: the bright light's irradiance at the box's centre (core/lights, the formula the
    # reference and the shader's packed lights share)
    e_ref = float(light_irradiance(bright, np.zeros(3))[0].max())
    assert cutoff_irradiance(lights, [box], 0.01) == pytest.approx(0.01 * e_ref, rel=1e-12)
    for light, reach in zip((bright, dim), reaches):
        # at its reach (beyond its radius), the light's irradiance is the cutoff's share of E_ref
        at = np.asarray(light.position) + (0.0, reach, 0.0)
        assert reach > light.radius
        assert light_irradiance(light, at)[0].max() == pytest.approx(0.01 * e_ref, rel=1e-12)
    assert math.isinf(reaches[2])
    assert all(math.isinf(r) for r in light_reaches([bright, dim], [box], 0.0))
    assert cutoff_irradiance([bright, dim], [box], 0.0) == 0.0


def test_pack_lights_puts_each_reach_squared_in_the_axis_row():
    lights = [_sphere("/A", 1.0, (0.0, 0.0, 1.0)), _sphere("/B", 1.0, (0.0, 0.0, 2.0))]
    _, packed = pack_lights(lights, np.zeros(3), [3.0, math.inf])
    assert packed[2, 3] == pytest.approx(9.0)
    assert packed[5, 3] == np.finfo(np.float32).max
    _, uncut = pack_lights(lights, np.zeros(3))
    assert uncut[2, 3] == uncut[5, 3] == np.finfo(np.float32).max


def test_frame_lights_gather_each_draws_rows_as_pack_lights_packs_them():
    """The renderer packs the frame's lights once and gathers a draw's rows: the same
    float32 rows as packing that draw's lights alone, whatever order they come in."""
    from usdsparkle.render.renderer import FrameLights

    rng = np.random.default_rng(3)
    lights = [_sphere(f"/S{k}", 1.0 + k, tuple(rng.normal(size=3)), radius=0.01 * (k + 1))
              for k in range(9)]
    lights += [LightData("/Sun", "distant", (2.0, 1.0, 0.5), direction=(0.3, -1.0, 0.2),
                         angle=0.53),
               LightData("/R", "rect", (1.0, 1.0, 1.0), position=(0.0, 2.0, 0.0), width=0.5,
                         height=0.25),
               LightData("/D", "disk", (1.0, 2.0, 1.0), position=(1.0, 2.0, 0.0), radius=0.2),
               LightData("/Dome", "dome", (0.1, 0.2, 0.3))]
    reaches = list(rng.uniform(1.0, 9.0, size=len(lights)))
    reaches[3] = math.inf
    camera = np.array([0.5, -1.0, 7.0])
    frame = FrameLights(lights, camera, reaches)
    reach_of = {id(x): r for x, r in zip(lights, reaches)}
    for subset in (lights, lights[::-1], [lights[k] for k in rng.permutation(len(lights))[:6]],
                   [lights[9]], []):
        counts, rows = frame.pack(subset)
        want_counts, want = pack_lights(subset, camera, [reach_of[id(x)] for x in subset])
        assert counts == want_counts
        assert rows.dtype == want.dtype == np.float32
        np.testing.assert_array_equal(rows, want)


def _two_quads_two_lights():
    """Two 6 m quads 40 m apart, each with a light 1 m in front of its centre."""
    left, right = quad(size=6.0, prim_path="/L"), quad(size=6.0, prim_path="/R")
    left.local_to_world = translate((-20.0, 0.0, 0.0))
    right.local_to_world = translate((20.0, 0.0, 0.0))
    lights = [_sphere("/LL", 30.0, (-20.0, 0.0, 1.0)), _sphere("/LR", 30.0, (20.0, 0.0, 1.0))]
    return scene_with([left, right], [sparkle_material(sparkle=None)], lights,
                      eye=(0.0, 0.0, 30.0), focal_length=0.015)


def test_a_light_that_cannot_reach_a_draw_is_culled_from_it():
    scene = _two_quads_two_lights()
    uncut = Renderer(128, 72, light_cutoff=0.0)
    cut = Renderer(128, 72, light_cutoff=0.01)  # reach 10 m: each light keeps its own quad
    try:
        a, b = uncut.render(scene)["beauty"], cut.render(scene)["beauty"]
        assert (a[..., 3] > 0).sum() > 40
        assert uncut.stats.lights_per_draw == [2, 2]
        assert cut.stats.lights_per_draw == [1, 1]
        assert relative_l1(b[..., :3], a[..., :3]) < 1e-3  # the far light adds ~1/1600
        assert not np.array_equal(a, b)
    finally:
        uncut.release()
        cut.release()


def test_pixels_beyond_a_lights_reach_do_not_get_it():
    # One 12 m quad under three equal lights 0.3 m above it at x = -5, 0, 5. The middle one
    # sets E_ref (P / 0.09 at the quad's centre), so at cutoff 0.005 each reaches
    # 0.3 sqrt(200) = 4.2 m: the quad's far left sees light A alone, and its pixels there are
    # exactly those of the quad lit by A alone.
    lights = [_sphere("/A", 30.0, (-5.0, 0.0, 0.3)), _sphere("/C", 30.0, (0.0, 0.0, 0.3)),
              _sphere("/B", 30.0, (5.0, 0.0, 0.3))]
    box = (np.array([-6.0, -6.0, 0.0]), np.array([6.0, 6.0, 0.0]))
    reaches = light_reaches(lights, [box], 0.005)
    assert reaches == pytest.approx([0.3 * math.sqrt(200.0)] * 3)
    material = [sparkle_material(sparkle=None)]
    view = dict(eye=(0.0, 0.0, 12.0), focal_length=0.03)
    all_three = scene_with([quad(size=12.0, prim_path="/Floor")], material, lights, **view)
    only_a = scene_with([quad(size=12.0, prim_path="/Floor")], material, [lights[0]], **view)
    cut, alone = Renderer(96, 54, light_cutoff=0.005), Renderer(96, 54, light_cutoff=0.0)
    try:
        image = cut.render(all_three)["beauty"]
        assert cut.stats.lights_per_draw == [3]  # all three reach the quad's bounds
        ref = alone.render(only_a)["beauty"]
    finally:
        cut.release()
        alone.release()
    # Pixel centres' x on the quad (the vertical aperture spans 54 rows: 1.2 x 12 m).
    pixel = 0.036 / 0.03 * 12.0 / 54.0
    x = ((np.arange(96) + 0.5 - 48.0) * pixel)[None, :]
    y = ((27.0 - np.arange(54) - 0.5) * pixel)[:, None]
    covered = ref[..., 3] > 0
    # more than 4.2 m from C and from B, well within A's reach
    far_left = covered & (x < -4.6) & ((x + 5.0) ** 2 + y ** 2 < 3.5 ** 2)
    assert far_left.sum() > 100
    np.testing.assert_array_equal(image[far_left], ref[far_left])
    middle = covered & (np.abs(x) < 0.5) & (np.abs(y) < 0.5)  # C's patch: there when cut
    assert middle.sum() > 10
    assert np.all(image[middle][:, :3] > ref[middle][:, :3])


@pytest.mark.skipif(not ANIMATED.is_file(), reason="samples/paper/animated.usda not generated")
def test_default_cutoff_on_the_animated_scene_stays_within_its_stated_error():
    """The default cutoff and merge ratio (tiled lists, far lights merged) against the
    uncut flat loop on the first frame, with the scene's sparkle (multigrid) and with base
    shading alone: within the stated relative L1."""
    from usdsparkle.render.light_clusters import LIGHT_MERGE
    from usdsparkle.scene import StageScene

    stage = StageScene(str(ANIMATED))
    frame = stage.frame(stage.frame_range[0])
    for method in (None, "none"):
        uncut = Renderer(160, 90, method_override=method, light_cutoff=0.0, light_tiles=False)
        cut = Renderer(160, 90, method_override=method)
        try:
            assert cut.light_cutoff == LIGHT_CUTOFF > 0.0 and cut.light_merge == LIGHT_MERGE > 0.0
            a = uncut.render(frame)["beauty"]
            b = cut.render(frame)["beauty"]
            assert cut.stats.tile_draws > len(frame.meshes)  # the ground has tile lists
            assert cut.stats.merged_lights
            assert cut.stats.draw_calls == uncut.stats.draw_calls  # one pass per draw
            # the tile lights of every base-shading draw in the deferred pass: all of them
            # without the sparkle, the ground alone with it
            assert cut.stats.deferred_draws == (len(frame.meshes) if method else 1)
        finally:
            uncut.release()
            cut.release()
        assert np.all(np.isfinite(b))
        assert not np.array_equal(a, b)  # the cut is active: some pixels lose far lights
        assert relative_l1(b[..., :3], a[..., :3]) <= LIGHT_CUTOFF_MAX_ERROR, method


def test_bench_light_study_reports_time_and_error_per_cutoff(tmp_path):
    import json

    from click.testing import CliRunner

    from usdsparkle_cli.main import cli

    out, md = tmp_path / "b.json", tmp_path / "b.md"
    scene = REPO / "samples" / "paper" / "plane_3light.usda"
    result = CliRunner().invoke(cli, [
        "bench", str(scene), "--methods", "none", "--resolution", "48x27", "--repeat", "1",
        "--no-error", "--no-temporal", "--light-study", "0.01,0.3,0:0.2", "--light-cutoff", "0",
        "--json", str(out), "--markdown", str(md)])
    assert result.exit_code == 0, result.output
    study = json.loads(out.read_text())["light_culling"]
    # a tiled setting twice: its tile lights deferred to the screen pass, and forward
    assert [(e["cutoff"], e["merge"], e["deferred"]) for e in study["entries"]] == [
        (0.0, None, False), (0.01, None, False), (0.3, None, False), (0.0, 0.2, True),
        (0.0, 0.2, False)]
    assert [e["tiled"] for e in study["entries"]] == [False, False, False, True, True]
    uncut = study["entries"][0]
    assert uncut["relative_l1"] == 0.0 and uncut["speedup"] == pytest.approx(1.0)
    assert all(e["frame_ms"] > 0 for e in study["entries"])
    # the load-independent cost: loop trips, counted in an untimed render per setting
    assert uncut["light_iterations"] > 0 and uncut["iterations_ratio"] == 1.0
    assert all(0 < e["light_iterations"] <= uncut["light_iterations"]
               for e in study["entries"])
    assert "## Light culling" in md.read_text() and "loop trips" in md.read_text()
    # where the time goes: each entry's phases (from phased renders apart from the timed ones)
    from usdsparkle.render.phases import PHASES
    for e in study["entries"]:
        assert set(e["phase_ms"]) == set(PHASES) and min(e["phase_ms"].values()) >= 0.0
        assert e["phase_frame_ms"] > 0.0
        if not e["deferred_draws"]:
            assert e["phase_ms"]["deferred"] == 0.0
    # the floor: the frame without its local lights (plane_3light has only those), so no loop
    # trip and another image; the bound is uncut / floor
    floor = study["floor"]["none"]
    assert floor["lights"] == 0 and floor["light_iterations"] == 0
    assert floor["relative_l1"] > 0.5 and floor["phase_ms"]["tile_lists"] >= 0.0
    assert floor["speedup_bound"] == pytest.approx(uncut["frame_ms"] / floor["frame_ms"])
    text = md.read_text()
    assert "| none | floor | no local light |" in text
    assert "#### Where the time goes" in text and "| none | uncut flat |" in text
    assert f"medians of {study['phase_renders']} phased renders" in text
    assert "none: the floor takes" in text
    bad = CliRunner().invoke(cli, ["bench", str(scene), "--light-study", "0.01,-1"])
    assert bad.exit_code == 2 and "--light-study" in bad.output
    # QA F18: a cutoff of 1 or more (it would cull the brightest light) is refused everywhere
    for option, value in (("--light-study", "0.01,2"), ("--light-study", "1"),
                          ("--light-cutoff", "1"), ("--light-cutoff", "2")):
        bad = CliRunner().invoke(cli, ["bench", str(scene), option, value])
        assert bad.exit_code == 2 and option in bad.output, (option, value)
    for value in (1.0, 2.0, -0.5, float("nan")):
        with pytest.raises(ValueError, match="light cutoff"):
            Renderer(8, 8, light_cutoff=value)


def test_without_local_lights_keeps_the_infinite_ones():
    from usdsparkle.bench.lightcull import without_local_lights

    lights = [_sphere("/S", 1.0, (0.0, 0.0, 1.0)),
              LightData("/R", "rect", (1.0, 1.0, 1.0), position=(0.0, 2.0, 0.0), width=0.5,
                        height=0.25),
              LightData("/D", "disk", (1.0, 1.0, 1.0), position=(1.0, 2.0, 0.0), radius=0.2),
              LightData("/Sun", "distant", (1.0, 1.0, 1.0), angle=1.0),
              LightData("/Dome", "dome", (0.1, 0.2, 0.3))]
    scene = scene_with([quad()], [sparkle_material(sparkle=None)], lights)
    assert [x.prim_path for x in without_local_lights(scene).lights] == ["/Sun", "/Dome"]
    assert len(scene.lights) == 5  # the frame itself is left as it was


def _tiled_scene_with_a_blended_quad():
    """A floor under TILED_MIN_LIGHTS + 8 sphere lights and a sun (tiled, deferred) and a
    half transparent quad in front (drawn after the deferred pass)."""
    from usdsparkle.scene.light_reach import TILED_MIN_LIGHTS

    floor = quad(12.0, prim_path="/Floor", material="/Floor")
    glass = quad(1.5, prim_path="/Glass", material="/Glass")
    glass.local_to_world = translate((-0.3, -1.5, 1.2))
    rng = np.random.default_rng(5)
    lights = [_sphere(f"/L{k}", 5.0 + 20.0 * rng.random(),
                      (*((rng.random(2) - 0.5) * 8.0), 0.3 + 0.3 * rng.random()), radius=0.02)
              for k in range(TILED_MIN_LIGHTS + 8)]
    lights.append(LightData("/Sun", "distant", (0.5, 0.5, 0.4), direction=(0.3, 0.4, -1.0),
                            angle=1.0))
    return scene_with([floor, glass], [sparkle_material("/Floor", sparkle=None, roughness=0.6),
                                       sparkle_material("/Glass", sparkle=None, opacity=0.5)],
                      lights, eye=(0.0, -5.0, 4.0))


def test_phase_figures_say_where_a_frame_goes():
    """Renderer(time_phases=True): per phase the ms of the last frame, together at most the
    frame's measured time; the deferred pass's share only where it ran; nothing recorded
    (None) when off; the image the same either way."""
    from usdsparkle.render.phases import PHASES

    scene = _tiled_scene_with_a_blended_quad()
    phased = Renderer(64, 36, light_merge=0.3, time_phases=True)
    plain = Renderer(64, 36, light_merge=0.3)
    forward = Renderer(64, 36, light_merge=0.3, deferred_lights=False, time_phases=True)
    try:
        image = phased.render(scene)["beauty"]
        ms = phased.time_frame(scene)
        p = phased.stats.phase_ms
        assert phased.stats.deferred_draws == 1 and phased.stats.tile_draws > 0
        assert list(p) == list(PHASES)
        assert all(v > 0.0 for v in p.values()), p  # every phase ran
        assert sum(p.values()) <= ms
        np.testing.assert_array_equal(image, plain.render(scene)["beauty"])
        assert plain.stats.phase_ms is None
        phased.time_phases = False  # switched between frames: no figures
        phased.render(scene)
        assert phased.stats.phase_ms is None
        ms = forward.time_frame(scene)
        p = forward.stats.phase_ms
        assert forward.stats.deferred_draws == 0 and p["deferred"] == 0.0
        assert p["tile_lists"] > 0.0 and sum(p.values()) <= ms
    finally:
        for r in (phased, plain, forward):
            r.release()


def test_render_light_cutoff_is_an_input_and_bad_values_are_usage_errors(tmp_path):
    from click.testing import CliRunner

    from usdsparkle_cli.main import cli

    scene = str(REPO / "samples" / "paper" / "plane_3light.usda")
    out = tmp_path / "f.exr"
    for value in ("-0.1", "1", "2", "nan"):  # 1 or more would cull even the brightest light
        bad = CliRunner().invoke(cli, ["render", scene, "-o", str(out), "--light-cutoff", value])
        assert bad.exit_code == 2 and "--light-cutoff" in bad.output and not out.exists(), value
    ok = CliRunner().invoke(cli, ["render", scene, "-o", str(out), "--resolution", "32x18",
                                  "--light-cutoff", "0"])
    assert ok.exit_code == 0, ok.output
    assert out.exists()
