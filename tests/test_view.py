"""`usdsparkle view`: a real GLFW window under Xvfb driven by --script, and the session logic
(the same functions the window calls) for edits, undo, save and the live link."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from pxr import Sdf

from imagecompare import assert_images_close

REPO = Path(__file__).resolve().parents[1]
SHOWROOM = REPO / "samples" / "showroom.usda"
CAR_PAINT = "/World/Looks/CarPaint"
RESOLUTION = "320x180"
XVFB = shutil.which("xvfb-run")

needs_extra = pytest.mark.skipif(
    __import__("importlib").util.find_spec("moderngl_window") is None
    or __import__("importlib").util.find_spec("imgui_bundle") is None,
    reason="the view extra is not installed (pip install '.[view]')")
needs_xvfb = pytest.mark.skipif(XVFB is None, reason="xvfb-run not found (Debian: apt-get "
                                "install xvfb; .ci/run installs it)")


def _cli(*args: str, display: bool = True, timeout: float = 300) -> subprocess.CompletedProcess:
    command = [sys.executable, "-m", "usdsparkle_cli.main", *args]
    if display:
        command = [XVFB, "-a", "-s", "-screen 0 1280x800x24", *command]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, cwd=REPO)


@pytest.fixture
def showroom(tmp_path) -> Path:
    """A copy of the showroom sample (its geometry layer beside it) that tests may edit."""
    for name in ("showroom.usda", "showroom_geometry.usdc"):
        shutil.copy(SHOWROOM.parent / name, tmp_path / name)
    return tmp_path / "showroom.usda"


def _script(tmp_path: Path, steps: list) -> Path:
    path = tmp_path / "steps.json"
    path.write_text(json.dumps(steps))
    return path


def _read_exr(path: Path) -> np.ndarray:
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(str(path))
    assert not buf.has_error, buf.geterror()
    return buf.get_pixels(oiio.FLOAT)


@needs_extra
@needs_xvfb
@pytest.mark.gl
@pytest.mark.slow
def test_scripted_session_saves_expected_opinions_and_matches_render(showroom, tmp_path):
    original = Sdf.Layer.OpenAsAnonymous(str(showroom))
    shot = tmp_path / "shot.exr"
    stats = tmp_path / "stats.json"
    steps = [
        {"wait": 1},
        {"set": {"material": CAR_PAINT, "input": "scale", "value": 120}},
        {"set": {"material": CAR_PAINT, "input": "color", "value": [0.9, 0.5, 0.2]}},
        {"undo": 1},
        {"save": True},
        {"converge": True},
        {"screenshot": str(shot)},
        {"quit": True},
    ]
    result = _cli("view", str(showroom), "--resolution", RESOLUTION,
                  "--script", str(_script(tmp_path, steps)), "--stats", str(stats))
    assert result.returncode == 0, result.stderr

    # The saved layer is the original with exactly one opinion changed.
    expected = Sdf.Layer.CreateAnonymous(".usda")
    expected.TransferContent(original)
    expected.GetAttributeAtPath(f"{CAR_PAINT}.inputs:sparkle:scale").default = 120.0
    saved = Sdf.Layer.OpenAsAnonymous(str(showroom))
    assert saved.ExportToString() == expected.ExportToString()
    assert _cli("validate", str(showroom), display=False).returncode == 0

    # The converged screenshot is what `render --ssaa 4` writes for the same camera and time.
    reference = tmp_path / "render.exr"
    rendered = _cli("render", str(showroom), "-o", str(reference), "--ssaa", "4",
                    "--resolution", RESOLUTION, display=False)
    assert rendered.returncode == 0, rendered.stderr
    actual, wanted = _read_exr(shot), _read_exr(reference)
    relative_l1 = np.abs(actual - wanted).sum() / np.abs(wanted).sum()
    assert relative_l1 <= 1e-2, relative_l1
    assert_images_close(actual, wanted, "view_converged_vs_render", threshold=1e-3,
                        relative=True, max_fraction=1e-3)

    report = json.loads(stats.read_text())
    assert report["frames"] >= 1 + 4 * 4  # one 1-sample frame, then 16 strips
    assert report["gpu_uploads_after_first_frame"] == 0
    assert len(report["edit_to_frame_ms"]) == 3  # two sets and the undo, each drawn
    assert report["peak_rss_mib"] > 0


@needs_extra
@needs_xvfb
@pytest.mark.gl
def test_invalid_value_fails_the_step_and_changes_nothing(showroom, tmp_path):
    before = showroom.read_bytes()
    steps = [{"set": {"material": CAR_PAINT, "input": "scale", "value": 90}}, {"save": True},
             {"set": {"material": CAR_PAINT, "input": "scale", "value": -3}}]
    result = _cli("view", str(showroom), "--resolution", "64x36",
                  "--script", str(_script(tmp_path, steps)))
    assert result.returncode == 1
    assert "step 2 (set)" in result.stderr and "scale='-3' is out of range" in result.stderr
    assert showroom.read_bytes() == before


@pytest.mark.parametrize("steps, message", [
    ({"wait": 1}, "expected a JSON list of steps"),
    ([{"wait": 1}, {"spin": 3}], "step 1: unknown step 'spin'"),
    ([{"orbit": [10]}], "step 0 (orbit): expected [DEGREES_X, DEGREES_Y]"),
    ([{"wait": 1, "save": True}], "step 0: expected an object with exactly one key"),
    ([{"screenshot": "shot.tif"}], "step 0 (screenshot): expected an image path"),
])
def test_bad_script_exits_2_naming_the_step(cli_runner, showroom, tmp_path, steps, message):
    from usdsparkle_cli.main import cli
    result = cli_runner.invoke(cli, ["view", str(showroom), "--script",
                                     str(_script(tmp_path, steps))])
    if "the viewer extra" in result.output:
        pytest.skip("the view extra is not installed")
    assert result.exit_code == 2, result.output
    assert message in result.output


@pytest.mark.parametrize("args, message", [
    (["--time", "nan"], "--time nan: a time code must be a finite number"),
    (["--time", "1e30"], "--time 1e+30: time code 1e+30 is outside +-1e+09"),
    (["--stats", "missing-folder/s.json"], "does not exist"),
])
def test_bad_options_exit_2_before_a_window_opens(cli_runner, showroom, tmp_path, monkeypatch,
                                                  args, message):
    from usdsparkle_cli.main import cli
    monkeypatch.chdir(tmp_path)
    result = cli_runner.invoke(cli, ["view", str(showroom), *args])
    if "the viewer extra" in result.output:
        pytest.skip("the view extra is not installed")
    assert result.exit_code == 2, result.output
    assert message in result.output and not (tmp_path / "missing-folder").exists()


@needs_extra
@needs_xvfb
@pytest.mark.gl
def test_limits_and_missing_folders_are_messages_not_tracebacks(showroom, tmp_path):
    huge = _cli("view", str(showroom), "--resolution", "5000x5000",
                "--script", str(_script(tmp_path, [{"wait": 1}])))
    assert huge.returncode == 2 and "GL_MAX" in huge.stderr, huge.stderr
    assert "Traceback" not in huge.stderr
    shot = tmp_path / "no" / "such" / "shot.png"
    missing = _cli("view", str(showroom), "--resolution", "64x36",
                   "--script", str(_script(tmp_path, [{"screenshot": str(shot)}])))
    assert missing.returncode == 1 and "does not exist" in missing.stderr, missing.stderr
    assert not (tmp_path / "no").exists() and "Traceback" not in missing.stderr


def test_without_the_extra_exits_2_with_the_install_line(cli_runner, showroom, monkeypatch):
    from usdsparkle.view import app
    from usdsparkle_cli.main import cli
    monkeypatch.setattr(app, "missing_extra", lambda: "No module named 'imgui_bundle'")
    result = cli_runner.invoke(cli, ["view", str(showroom)])
    assert result.exit_code == 2
    assert "pip install 'usdsparkle[view]'" in result.output


@needs_extra
@needs_xvfb
@pytest.mark.gl
def test_stage_without_sparkle_material_opens_and_says_so(tmp_path):
    stage_file = tmp_path / "plain.usda"
    stage_file.write_text('#usda 1.0\n(metersPerUnit = 1\nupAxis = "Y")\n'
                          'def Cube "box" {\n    double size = 1\n}\n')
    shot = tmp_path / "plain.png"
    result = _cli("view", str(stage_file), "--resolution", "64x36",
                  "--script", str(_script(tmp_path, [{"wait": 2}, {"screenshot": str(shot)}])))
    assert result.returncode == 0, result.stderr
    assert "no material with SparkleMaterialAPI" in result.stderr
    assert shot.is_file()


# -- the session logic the window drives (headless: the EGL context) ---------------------------

@pytest.fixture
def session(showroom):
    from usdsparkle.view.session import ViewerSession
    s = ViewerSession(str(showroom), resolution=(96, 54), ssaa=2)
    yield s
    s.close()


@pytest.mark.gl
def test_save_without_edits_leaves_the_file_alone(session, showroom):
    """Saving rewrites the user's layer only when they changed it (QA: a save with no edit
    re-exported a read-only asset and moved its metadata)."""
    before, mtime = showroom.read_bytes(), showroom.stat().st_mtime_ns
    assert session.save() is False
    assert showroom.read_bytes() == before and showroom.stat().st_mtime_ns == mtime
    session.set_input(CAR_PAINT, "scale", 90)
    assert session.save() is True and showroom.read_bytes() != before


def test_a_usdz_package_is_refused_before_anything_is_written(tmp_path):
    from pxr import Usd

    from usdsparkle.atomic import save_layer_atomically
    package = tmp_path / "asset.usdz"
    stage = Usd.Stage.CreateInMemory()
    stage.DefinePrim("/Root", "Xform")
    stage.GetRootLayer().Export(str(tmp_path / "asset.usda"))
    from pxr import UsdUtils
    assert UsdUtils.CreateNewUsdzPackage(str(tmp_path / "asset.usda"), str(package))
    before = package.read_bytes()
    layer = Sdf.Layer.FindOrOpen(str(package))
    layer.GetPrimAtPath("/Root").SetInfo("documentation", "edited")
    with pytest.raises(OSError, match="usdz package is read-only"):
        save_layer_atomically(layer)
    assert package.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == \
        ["asset.usda", "asset.usdz"]


@pytest.mark.gl
def test_edit_undo_redo_and_refused_value(session, showroom):
    from usdsparkle.view.session import EditError
    attr = session.stage.GetAttributeAtPath(f"{CAR_PAINT}.inputs:sparkle:scale")
    session.draw()
    session.set_input(CAR_PAINT, "scale", 100)
    session.set_input(CAR_PAINT, "scale", 90, coalesce=True)  # one drag, one undo step
    assert attr.Get() == 90 and len(session.undo_stack) == 1 and session.dirty
    session.undo()
    assert attr.Get() == 150
    session.redo()
    assert attr.Get() == 90
    with pytest.raises(EditError, match="scale='0' is out of range"):
        session.set_input(CAR_PAINT, "scale", 0)
    with pytest.raises(EditError, match="no prim /World/Looks/Nope"):
        session.set_input("/World/Looks/Nope", "scale", 1)
    assert attr.Get() == 90 and len(session.undo_stack) == 1


@pytest.mark.gl
def test_new_opinion_undone_leaves_no_spec(session):
    """A method edit applies the method's API on the edit layer (as `author` does), a peer
    input is refused until the method reads it, and undo takes each opinion off again."""
    from usdsparkle.view.session import EditError
    layer = session.stage.GetRootLayer()
    path = f"{CAR_PAINT}.inputs:sparkle:zirr:microRoughness"
    prim = session.stage.GetPrimAtPath(CAR_PAINT)
    assert layer.GetAttributeAtPath(path) is None  # a paper-method material: no peer knobs
    assert "zirr:microRoughness" not in session.method_inputs(CAR_PAINT)
    with pytest.raises(EditError, match="zirr:microRoughness is an input of zirr2016 "
                                        r"\(SparkleZirr2016API\), not of the material's "
                                        "method multigrid"):
        session.set_input(CAR_PAINT, "zirr:microRoughness", 0.2)
    session.set_input(CAR_PAINT, "method", "zirr2016")
    assert prim.HasAPI("SparkleZirr2016API")
    assert "zirr:microRoughness" in session.method_inputs(CAR_PAINT)
    session.set_input(CAR_PAINT, "zirr:microRoughness", 0.2)
    assert layer.GetAttributeAtPath(path).default == pytest.approx(0.2)
    session.undo()
    assert layer.GetAttributeAtPath(path) is None
    session.undo()
    assert not prim.HasAPI("SparkleZirr2016API")
    assert layer.GetPrimAtPath(CAR_PAINT).GetInfo("apiSchemas").prependedItems == [
        "SparkleMaterialAPI"]
    session.redo()
    assert prim.HasAPI("SparkleZirr2016API") and session.input_value(CAR_PAINT, "method") == \
        "zirr2016"


@pytest.mark.gl
def test_time_sampled_input_is_edited_at_the_current_time(session):
    mat = session.stage.GetPrimAtPath(CAR_PAINT)
    attr = mat.GetAttribute("inputs:sparkle:intensity")
    attr.Set(0.5, 1.0)
    attr.Set(1.5, 10.0)
    session.set_time(10.0)
    assert session.is_time_sampled(CAR_PAINT, "intensity")
    edit = session.set_input(CAR_PAINT, "intensity", 2.0)
    assert edit.time == 10.0 and attr.Get(10.0) == 2.0 and attr.Get(1.0) == 0.5
    session.undo()
    assert attr.Get(10.0) == 1.5


@pytest.mark.gl
def test_sparkle_edit_keeps_gpu_geometry_and_changes_the_image(session):
    first = session.converge().copy()
    uploads = session.still.meshes.uploads
    source = session.scene_source
    session.set_input(CAR_PAINT, "intensity", 4.0)
    after = session.converge()
    assert session.scene_source is source          # no rebuild for a value change
    assert session.still.meshes.uploads == uploads  # no geometry uploaded again
    assert not np.array_equal(first, after)


@pytest.mark.gl
def test_external_edit_on_disk_is_reloaded_keeping_the_camera(session, showroom):
    session.orbit(20.0, 5.0)
    camera = session.scene().camera.camera_to_world.copy()
    before = session.converge().copy()
    text = showroom.read_text().replace("float inputs:sparkle:intensity = 0.5",
                                        "float inputs:sparkle:intensity = 3")
    assert text != showroom.read_text()
    time.sleep(0.01)
    showroom.write_text(text)
    os.utime(showroom, None)
    assert session.poll_files() == [str(showroom.resolve())]
    attr = session.stage.GetAttributeAtPath(f"{CAR_PAINT}.inputs:sparkle:intensity")
    assert attr.Get() == 3
    np.testing.assert_array_equal(session.scene().camera.camera_to_world, camera)
    assert not np.array_equal(session.converge(), before)


@needs_extra
@needs_xvfb
@pytest.mark.gl
def test_window_shows_the_viewport_image(tmp_path):
    """The window's own pixels, read back from its framebuffer, are the viewport screenshot."""
    import OpenImageIO as oiio
    viewport, window = tmp_path / "viewport.png", tmp_path / "window.png"
    steps = [{"converge": True}, {"screenshot": str(viewport)},
             {"window_screenshot": str(window)}]
    result = _cli("view", str(SHOWROOM), "--resolution", "160x90", "--ssaa", "2",
                  "--script", str(_script(tmp_path, steps)))
    assert result.returncode == 0, result.stderr
    shown = oiio.ImageBuf(str(window)).get_pixels(oiio.UINT8).astype(int)
    wanted = oiio.ImageBuf(str(viewport)).get_pixels(oiio.UINT8).astype(int)
    assert shown.shape[0] == 90 and shown.shape[1] > 160  # the panel is right of the view
    opaque = wanted[..., 3] == 255  # PNG colour of partly covered pixels is un-premultiplied
    assert opaque.mean() > 0.5
    difference = np.abs(shown[:, :160, :3] - wanted[..., :3]).max(axis=-1)
    assert difference[opaque].max() <= 1  # 8-bit rounding of the same sRGB curve


@pytest.mark.gl
def test_pick_names_prim_material_method_and_variant(session):
    session.draw()
    picked = session.pick(48, 27)
    assert picked.prim_path == "/World/Car/Body" and picked.material == CAR_PAINT
    assert picked.method == "multigrid" and "quality=footprint" in picked.variant
    lo, hi = picked.bounds
    assert np.all(hi > lo)
    session.frame_box(picked.bounds)
    assert session.free is not None
    np.testing.assert_allclose(session.free.centre, 0.5 * (lo + hi))


@pytest.mark.gl
def test_compare_split_draws_the_other_method_right_of_the_divider(session):
    from usdsparkle.render import Renderer
    from usdsparkle.view.session import EditError
    session.set_compare("method", "none", divider=0.5)
    split = session.converge().copy()
    scene = session.scene()
    authored = Renderer(96, 54, ssaa=2).render(scene)["beauty"]
    plain = Renderer(96, 54, ssaa=2).render(session._compared(scene))["beauty"]
    np.testing.assert_array_equal(split[:, :48], authored[:, :48])
    np.testing.assert_array_equal(split[:, 48:], plain[:, 48:])
    assert not np.array_equal(authored[:, 48:], plain[:, 48:])  # the sparkle is there
    with pytest.raises(EditError, match="choose from"):
        session.set_compare("quality", "sharp")


@pytest.mark.gl
def test_interaction_frames_shrink_while_over_budget_and_grow_back(showroom):
    from usdsparkle.bench import viewer as viewer_study
    from usdsparkle.view.session import INTERACTION_BUDGET_MS, ViewerSession
    s = ViewerSession(str(showroom), resolution=(96, 54), ssaa=2)
    try:
        s._adapt_divisor(INTERACTION_BUDGET_MS * 2)
        s._adapt_divisor(INTERACTION_BUDGET_MS * 2)
        assert s.interaction_divisor == 3
        s._adapt_divisor(INTERACTION_BUDGET_MS / 10)
        assert s.interaction_divisor == 2
        # a frame drawn in the whole of a frame at the speed goal the viewer study checks
        # leaves no room for the display: over budget
        s._adapt_divisor(1000.0 / viewer_study.TARGET_FPS)
        assert s.interaction_divisor == 3
    finally:
        s.close()
    fixed = ViewerSession(str(showroom), resolution=(96, 54), ssaa=2, interactive_divisor=3)
    try:
        fixed.orbit(5, 0)
        fixed.draw()
        assert fixed.preview.shape[:2] == (54 // 3, 96 // 3)
        assert fixed.image().shape[:2] == (54, 96)  # shown enlarged
        fixed.draw()  # refinement starts: the full-size image replaces the preview
        assert fixed.preview is None and fixed.interaction_divisor == 3
    finally:
        fixed.close()


def test_free_camera_starts_where_the_stage_camera_is():
    from usdsparkle.scene import StageScene
    from usdsparkle.view.freecam import FreeCamera
    frame = StageScene(str(SHOWROOM)).frame()
    free = FreeCamera.from_camera(frame.camera, frame.up_axis, frame.bounds_min, frame.bounds_max)
    # Equal up to the stage camera's float32 roll (the free camera has none).
    np.testing.assert_allclose(free.camera().camera_to_world, frame.camera.camera_to_world,
                               atol=1e-6)
    before = free.camera().position
    free.orbit(90.0, 0.0)  # a quarter turn about the up axis keeps height and distance
    after = free.camera().position
    assert after[1] == pytest.approx(before[1])
    assert np.linalg.norm(after - free.centre) == pytest.approx(free.distance)
    horizontal = np.array([1.0, 0.0, 1.0])  # Y up: the offsets' ground-plane parts turn 90 degrees
    assert np.dot((after - free.centre) * horizontal, (before - free.centre) * horizontal) == \
        pytest.approx(0.0, abs=1e-6)
    free.dolly(0.5)
    assert np.linalg.norm(free.camera().position - free.centre) == pytest.approx(free.distance)


ANIMATED = '''#usda 1.0
(
    metersPerUnit = 1
    upAxis = "Y"
    startTimeCode = 1
    endTimeCode = 10
    timeCodesPerSecond = 24
    subLayers = [@looks.usda@]
)
def Camera "main_cam" {
    double3 xformOp:translate = (0, 0, 4)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
def Camera "side_cam" {
    double3 xformOp:translate = (4, 0, 0)
    float3 xformOp:rotateXYZ = (0, 90, 0)
    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateXYZ"]
}
def Sphere "ball" (prepend apiSchemas = ["MaterialBindingAPI"]) {
    double radius = 1
    double3 xformOp:translate.timeSamples = {1: (-1, 0, 0), 10: (1, 0, 0)}
    uniform token[] xformOpOrder = ["xformOp:translate"]
    rel material:binding = </Mat>
}
def SphereLight "key" {
    float inputs:intensity = 30
    float inputs:radius = 0.1
    double3 xformOp:translate = (2, 2, 3)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
'''
LOOKS = '''#usda 1.0
def Material "Mat" (prepend apiSchemas = ["SparkleMaterialAPI"]) {
    token outputs:surface.connect = </Mat/PS.outputs:surface>
    def Shader "PS" {
        uniform token info:id = "UsdPreviewSurface"
        color3f inputs:diffuseColor = (0.5, 0.1, 0.1)
        token outputs:surface
    }
}
'''


@pytest.fixture
def animated(tmp_path) -> Path:
    (tmp_path / "looks.usda").write_text(LOOKS)
    (tmp_path / "shot.usda").write_text(ANIMATED)
    return tmp_path / "shot.usda"


@needs_extra
@needs_xvfb
@pytest.mark.gl
def test_layer_option_edits_the_sublayer_only(animated, tmp_path):
    root_before = animated.read_bytes()
    steps = [{"set": {"material": "/Mat", "input": "intensity", "value": 2.5}}, {"save": True}]
    result = _cli("view", str(animated), "--layer", "looks.usda", "--resolution", "64x36",
                  "--script", str(_script(tmp_path, steps)))
    assert result.returncode == 0, result.stderr
    assert animated.read_bytes() == root_before
    looks = Sdf.Layer.OpenAsAnonymous(str(tmp_path / "looks.usda"))
    assert looks.GetAttributeAtPath("/Mat.inputs:sparkle:intensity").default == 2.5
    bad = _cli("view", str(animated), "--layer", "nope.usda", "--resolution", "64x36",
               "--script", str(_script(tmp_path, [{"wait": 1}])))
    assert bad.returncode == 2 and "not in the layer stack" in bad.stderr


@pytest.mark.gl
def test_timeline_and_stage_cameras(animated):
    from usdsparkle.view.session import ViewerSession
    s = ViewerSession(str(animated), resolution=(64, 36), ssaa=1)
    try:
        assert s.cameras() == ["/main_cam", "/side_cam"]
        first = s.converge().copy()
        s.set_time(10.0)
        moved = s.converge().copy()
        assert s.scene().time == 10.0 and not np.array_equal(first, moved)  # the ball moved
        s.use_stage_camera("/side_cam")
        assert s.scene().camera.prim_path == "/side_cam"
        assert not np.array_equal(s.converge(), moved)
    finally:
        s.close()


_INPUT_DRIVER = '''
import sys
import usdsparkle
from moderngl_window.context.base.keys import KeyModifiers
from usdsparkle.view.app import TUMBLE_DEGREES_PER_PIXEL, ViewerWindow
from usdsparkle.view.session import ViewerSession

path, material = sys.argv[1], sys.argv[2]
window = ViewerWindow(96, 54)
session = ViewerSession(path, resolution=(96, 54), ssaa=1)
window.attach(session)
keys, mouse = window.wnd.keys, window.wnd.mouse
attr = session.stage.GetAttributeAtPath(material + ".inputs:sparkle:scale")

def key(k, ctrl=False, shift=False):
    mods = KeyModifiers()
    mods.ctrl, mods.shift = ctrl, shift
    window._on_key(k, keys.ACTION_PRESS, mods)
    window.tick()

window.tick()
session.set_input(material, "scale", 100)
key(keys.Z, ctrl=True)
assert attr.Get() == 150, attr.Get()
key(keys.Z, ctrl=True, shift=True)
assert attr.Get() == 100, attr.Get()
key(keys.S, ctrl=True)
assert not session.dirty
window._on_press(10, 10, mouse.left)
window._on_drag(30, 10, 20, 0)
window._on_release(30, 10, mouse.left)
start_yaw = session.free.yaw
window.tick()
window._on_press(10, 10, mouse.left)
window._on_drag(14, 10, 4, 0)
window._on_release(14, 10, mouse.left)
turned = (start_yaw - session.free.yaw) % 360.0
assert abs(turned - 4 * TUMBLE_DEGREES_PER_PIXEL) < 1e-9, turned
distance = session.free.distance
window._on_scroll(0, 1)
assert session.free.distance < distance
key(keys.F)
window._on_press(48, 27, mouse.left)
window._on_release(48, 27, mouse.left)  # a click without a drag picks
assert window._picked is not None, "nothing picked"
assert window._picked.prim_path == session.pick(48, 27).prim_path
window.tick()
window.close()
print("driven")
'''


@needs_extra
@needs_xvfb
@pytest.mark.gl
def test_keys_and_mouse_drive_the_session(showroom, tmp_path):
    """The window's key and mouse handlers (what GLFW calls) undo, redo, save, tumble, dolly,
    frame and pick through the session."""
    driver = tmp_path / "driver.py"
    driver.write_text(_INPUT_DRIVER)
    result = subprocess.run([XVFB, "-a", "-s", "-screen 0 1280x800x24", sys.executable,
                             str(driver), str(showroom), CAR_PAINT],
                            capture_output=True, text=True, timeout=300, cwd=REPO)
    assert result.returncode == 0 and "driven" in result.stdout, result.stderr
    saved = Sdf.Layer.OpenAsAnonymous(str(showroom))
    assert saved.GetAttributeAtPath(f"{CAR_PAINT}.inputs:sparkle:scale").default == 100


@pytest.mark.gl
def test_undo_on_a_layer_without_the_prim_leaves_it_as_it_was(animated):
    """Editing a material defined in a sublayer from the root layer creates an over there;
    undo removes it again, so the root layer is back to its exact text."""
    from usdsparkle.view.session import ViewerSession
    s = ViewerSession(str(animated), resolution=(32, 18), ssaa=1)
    try:
        before = s.layer.ExportToString()
        s.set_input("/Mat", "peak", 12)
        assert s.layer.GetPrimAtPath("/Mat").specifier == Sdf.SpecifierOver
        s.undo()
        assert s.layer.ExportToString() == before
        s.redo()
        assert s.layer.GetAttributeAtPath("/Mat.inputs:sparkle:peak").default == 12
    finally:
        s.close()
