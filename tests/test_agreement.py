"""GL against the float64 reference at identical sample positions, on the bundled samples.

The thresholds are what the code meets with margin (measured: relative L1 <= 0.005,
on/off disagreement <= 0.0005 on every sample) and each is far below what a real bug costs:
the mutation tests show a dropped grid instance, a dropped seed, a sign flip of r_s, swapped
anisotropic roughness or a lost light each move the image by many times the threshold.
"""
from pathlib import Path

import numpy as np
import pytest

from usdsparkle.gl_reference import reference_sparkle
from usdsparkle.core.metrics import onoff_disagreement, relative_l1

SAMPLES = Path(__file__).resolve().parents[1] / "samples"
WIDTH, HEIGHT = 128, 72
MAX_REL_L1 = 0.01
MAX_ONOFF = 0.005


@pytest.fixture(scope="module")
def renderer():
    from usdsparkle.render.renderer import Renderer
    return Renderer(WIDTH, HEIGHT)


def _frame(name):
    from usdsparkle.scene import StageScene
    return StageScene(SAMPLES / name).frame()


def _both(renderer, scene, **ref_kw):
    from usdsparkle.render.visibility import render_visibility
    gl = renderer.render(scene, aovs=("sparkle",))["sparkle"]
    vis = render_visibility(scene, WIDTH, HEIGHT, 1)
    ref = reference_sparkle(scene, WIDTH, HEIGHT, 1, visibility=vis)
    return gl, ref, vis


SCENES = ["paper/plane_1light.usda", "paper/plane_3light.usda", "paper/cube_1light.usda",
          "paper/cube_3light.usda", "paper/sphere_1light.usda", "paper/sphere_3light.usda",
          "paper/model_1light.usda", "paper/model_3light.usda", "showroom.usda"]


@pytest.mark.parametrize("name", SCENES)
def test_gl_matches_reference_on_sample(renderer, name, record_property):
    gl, ref, _ = _both(renderer, _frame(name))
    rel, onoff = relative_l1(gl, ref), onoff_disagreement(gl, ref)
    record_property("relative_l1", rel)
    record_property("onoff", onoff)
    assert ref.max() > 0.1, "the sample shows no sparkle: the comparison would be empty"
    assert rel <= MAX_REL_L1 and onoff <= MAX_ONOFF, (name, rel, onoff)


@pytest.mark.slow
def test_gl_matches_reference_on_the_animated_scene_with_its_135_lights(renderer):
    from usdsparkle.scene import StageScene
    stage = StageScene(SAMPLES / "paper" / "animated.usda")
    scene = stage.frame(stage.frame_range[0] + 30)
    assert len(scene.lights) >= 135
    gl, ref, _ = _both(renderer, scene)
    assert relative_l1(gl, ref) <= MAX_REL_L1 and onoff_disagreement(gl, ref) <= MAX_ONOFF


def _mutated(scene, vis, **kw):
    return reference_sparkle(scene, WIDTH, HEIGHT, 1, visibility=vis, **kw)


@pytest.mark.parametrize("bug", ["dropped instance", "dropped seed", "r_s sign flipped",
                                 "roughness swapped", "light lost"])
def test_thresholds_catch_real_bugs(renderer, bug):
    """Each bug, applied to the reference, moves it from the GL image far past the threshold."""
    from usdsparkle.core.pcg import seed_vectors
    scene = _frame("paper/plane_3light.usda")
    material = next(m for m in scene.materials.values() if m.sparkle is not None)
    if bug == "roughness swapped":
        material.sparkle = material.sparkle.replace(roughness_x=0.2, roughness_y=0.7)
    gl, ref, vis = _both(renderer, scene)
    assert relative_l1(gl, ref) <= MAX_REL_L1
    p = material.sparkle
    if bug == "dropped instance":
        wrong = _mutated(scene, vis, params_override=p.replace(grid_count=p.grid_count - 1))
    elif bug == "dropped seed":
        wrong = _mutated(scene, vis, params_override=p.replace(seed_count=p.seed_count - 1))
    elif bug == "r_s sign flipped":
        wrong = _mutated(scene, vis, seed_vectors=-seed_vectors(p.seed, p.seed_count))
    elif bug == "roughness swapped":
        wrong = _mutated(scene, vis, params_override=p.replace(roughness_x=p.roughness_y,
                                                               roughness_y=p.roughness_x))
    else:
        scene.lights = scene.lights[1:]
        wrong = _mutated(scene, vis)
    assert relative_l1(wrong, ref) > 5 * MAX_REL_L1, bug
