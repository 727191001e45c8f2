"""Every USD file of the shared usd-wg assets loads: a Scene, or a SceneError for a file that
is genuinely broken, never another exception."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import usdsparkle  # noqa: F401
from usdsparkle.scene import SceneError, StageScene

ASSETS = Path(__file__).resolve().parents[2] / "shared" / "assets" / "usd-wg"
FILES = sorted(p for p in ASSETS.rglob("*") if p.suffix in (".usd", ".usda", ".usdc", ".usdz"))
needs_assets = pytest.mark.skipif(not FILES, reason=f"shared usd-wg assets not found at {ASSETS}")


@needs_assets
def test_every_asset_loads_or_is_a_scene_error():
    broken = []
    for path in FILES:
        try:
            scene = StageScene(str(path)).frame()
        except SceneError as exc:
            broken.append(f"{path.relative_to(ASSETS)}: {exc}")
            continue
        textures = sum(len(m.textures) for m in scene.materials.values())
        print(f"{path.relative_to(ASSETS)}: {scene.triangle_count} triangles, "
              f"{len(scene.meshes)} items, {len(scene.materials)} materials, {textures} textures, "
              f"{len(scene.warnings)} warnings")
        for m in scene.meshes:
            assert np.isfinite(m.positions).all() and np.isfinite(m.tangents).all()
            assert m.indices.size == 0 or int(m.indices.max()) < len(m.positions)
        assert np.all(np.array(scene.bounds_max) >= np.array(scene.bounds_min))
    print("\n".join(["SceneError:"] + broken) if broken else "no SceneError")
    assert len(broken) < len(FILES)


@needs_assets
def test_teapot_textures_and_camera():
    # Its camera is not named main_cam: usdrecord's rule frames the stage unless it is named.
    assert StageScene(str(ASSETS / "full_assets/Teapot/DrawModes.usd")).camera_path is None
    scene = StageScene(str(ASSETS / "full_assets/Teapot/DrawModes.usd"),
                       camera="Camera").frame()
    assert scene.camera.prim_path == "/World/Camera"
    files = {t.file for m in scene.materials.values() for t in m.textures.values()}
    assert files and all(Path(f).is_file() for f in files)
    assert any(t.output == "g" for m in scene.materials.values() for t in m.textures.values())


@needs_assets
def test_missing_lfs_reference_is_reported_not_fatal():
    scene = StageScene(str(ASSETS / "intent-vfx/scenes/teapotScene.usd")).frame()
    assert scene.triangle_count > 0
    assert any("teapot_animCycle.usd" in w for w in scene.warnings)


@needs_assets
def test_point_instancers_of_the_layout_scene():
    scene = StageScene(str(ASSETS / "intent-vfx/scenes/teapotScene_layout.usd")).frame()
    instanced = [m for m in scene.meshes if m.instance_transforms is not None]
    assert instanced and all(len(m.instance_transforms) > 0 for m in instanced)
    assert scene.bounds_max[1] > scene.bounds_min[1]


@needs_assets
def test_spinning_pyramids_animate():
    stage = StageScene(str(ASSETS / "full_assets/SubdivisionSurfaces/Creases_SpinningPyramids.usda"))
    start, end = stage.frame_range
    assert end > start
    a, b = stage.frame(start), stage.frame(start + 0.25 * (end - start))
    assert any(not np.allclose(x.local_to_world, y.local_to_world)
               for x, y in zip(a.meshes, b.meshes))
