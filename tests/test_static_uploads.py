"""Static geometry is uploaded once per frame range (issue 17): a batch render of a range
(the serial path `usdsparkle render` takes: batch.open_scene, make_renderer, render_frame) and
the viewer moving through time both re-upload only the mesh whose points are time-sampled;
the static mesh keeps its GPU buffers from the first frame."""
from __future__ import annotations

from pathlib import Path

import pytest
from pxr import Gf, Usd, UsdGeom, UsdLux

import usdsparkle  # noqa: F401  (registers the schema before any other USD use)

pytestmark = pytest.mark.gl
FRAMES = (1.0, 2.0, 3.0)


def _stage(path: Path, wave_animated: bool) -> Path:
    """A static box and a quad whose points move per frame (or are not time-sampled)."""
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    stage.SetStartTimeCode(FRAMES[0])
    stage.SetEndTimeCode(FRAMES[-1])
    UsdGeom.Cube.Define(stage, "/World/Static").CreateSizeAttr(1.0)
    wave = UsdGeom.Mesh.Define(stage, "/World/Wave")
    wave.CreateFaceVertexCountsAttr([4])
    wave.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    points = wave.CreatePointsAttr()
    for t in (FRAMES if wave_animated else (Usd.TimeCode.Default(),)):
        lift = 0.2 * t if wave_animated else 0.0
        points.Set([Gf.Vec3f(-2, 0, -2), Gf.Vec3f(-2, lift, 2), Gf.Vec3f(2, 0, 2),
                    Gf.Vec3f(2, lift, -2)], t)
    UsdGeom.Xformable(stage.DefinePrim("/World/Wave")).AddTranslateOp().Set((0, -0.6, 0))
    camera = UsdGeom.Camera.Define(stage, "/World/main_cam")
    camera.AddTranslateOp().Set((0.0, 1.0, 6.0))
    camera.AddRotateXOp().Set(-10.0)
    light = UsdLux.SphereLight.Define(stage, "/World/Key")
    light.CreateIntensityAttr(200.0)
    light.AddTranslateOp().Set((1.0, 3.0, 2.0))
    stage.GetRootLayer().Save()
    return path


def _batch_uploads(scene: Path, out: Path) -> list[int]:
    """The renderer's geometry upload count after each frame of a batch render."""
    from usdsparkle.batch import RenderJob, make_renderer, open_scene, render_frame

    job = RenderJob(scene=str(scene), scene_mtime_ns=scene.stat().st_mtime_ns, width=32,
                    height=18)
    stage_scene = open_scene(job)
    renderer = make_renderer(job)
    counts = []
    try:
        for t in FRAMES:
            render_frame(job, stage_scene, renderer, t, out / f"frame.{int(t)}.exr")
            assert (out / f"frame.{int(t)}.exr").is_file()
            counts.append(renderer.meshes.uploads)
    finally:
        renderer.release()
    return counts


def test_batch_render_uploads_static_geometry_once_per_range(tmp_path):
    still = _batch_uploads(_stage(tmp_path / "still.usda", wave_animated=False), tmp_path)
    moving = _batch_uploads(_stage(tmp_path / "moving.usda", wave_animated=True), tmp_path)
    assert still[0] > 0 and still[1:] == [still[0]] * (len(FRAMES) - 1)  # nothing again
    # only the moving quad is uploaded again, the same buffers each frame; the box is not
    per_frame = moving[1] - moving[0]
    assert 0 < per_frame < moving[0] and moving[2] - moving[1] == per_frame
    assert moving[0] == still[0]


def test_viewer_moving_through_time_uploads_only_the_moving_mesh(tmp_path):
    from usdsparkle.view.session import ViewerSession

    counts = {}
    for animated in (False, True):
        scene = _stage(tmp_path / f"view_{int(animated)}.usda", wave_animated=animated)
        session = ViewerSession(str(scene), resolution=(32, 18), ssaa=1)
        try:
            seen = []
            for t in FRAMES:
                session.set_time(t)
                session.converge()
                seen.append(session.still.meshes.uploads)
            counts[animated] = seen
        finally:
            session.close()
    still, moving = counts[False], counts[True]
    assert still[1:] == [still[0]] * (len(FRAMES) - 1)
    per_frame = moving[1] - moving[0]
    assert 0 < per_frame < moving[0] and moving[2] - moving[1] == per_frame
