"""`usdsparkle render` end to end through the USD loader: frames, # padding, EXR metadata,
PNG output, --resume, and exit 2 with no output for every bad input."""
from __future__ import annotations

import json

import numpy as np
import OpenImageIO as oiio
import pytest

from usdsparkle_cli.main import cli

pytestmark = pytest.mark.gl

STAGE = """#usda 1.0
(
    startTimeCode = 1
    endTimeCode = 3
    metersPerUnit = 1
    upAxis = "Y"
)
def Xform "World" {
    def Camera "main_cam" {
        double3 xformOp:translate.timeSamples = { 1: (0, 0, 3), 3: (0, 0, 2.5) }
        uniform token[] xformOpOrder = ["xformOp:translate"]
        float focalLength = 500
        float horizontalAperture = 360
        float verticalAperture = 240
    }
    def Sphere "ball" (prepend apiSchemas = ["MaterialBindingAPI"]) {
        double radius = 0.5
        rel material:binding = </World/Mat>
    }
    def Material "Mat" (prepend apiSchemas = ["SparkleMaterialAPI"]) {
        token outputs:surface.connect = </World/Mat/PS.outputs:surface>
        def Shader "PS" {
            uniform token info:id = "UsdPreviewSurface"
            color3f inputs:diffuseColor = (0.1, 0.1, 0.3)
            token outputs:surface
        }
    }
    def SphereLight "key" {
        float radius = 0.1
        float intensity = 300
        double3 xformOp:translate = (1, 1, 2)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
}
"""


@pytest.fixture
def stage_file(tmp_path):
    path = tmp_path / "scene.usda"
    path.write_text(STAGE)
    return path


def run(cli_runner, *args):
    return cli_runner.invoke(cli, ["render", *map(str, args)], catch_exceptions=False)


def test_frames_with_padding_and_exr_metadata(cli_runner, stage_file, tmp_path):
    out = tmp_path / "out" / "img.###.exr"
    result = run(cli_runner, stage_file, "-o", out, "--frames", "1:3x2", "--resolution", "40x24",
                 "--mkdir")
    assert result.exit_code == 0, result.output
    files = sorted(p.name for p in (tmp_path / "out").iterdir())
    assert files == ["img.001.exr", "img.003.exr"]  # no temporary files left
    buf = oiio.ImageBuf(str(tmp_path / "out" / "img.003.exr"))
    spec = buf.spec()
    assert (spec.width, spec.height, spec.nchannels) == (40, 24, 4)
    assert spec.format == oiio.FLOAT
    assert spec.getattribute("usdsparkle:camera") == "/World/main_cam"
    assert json.loads(spec.getattribute("usdsparkle:timeCode")) == 3.0
    settings = json.loads(spec.getattribute("usdsparkle:renderSettings"))
    assert settings["resolution"] == [40, 24] and settings["aov"] == "beauty"
    w2c = np.array(spec.getattribute("worldtocamera")).reshape(4, 4)
    assert w2c[3, 2] == pytest.approx(-2.5)  # row-vector matrix: translation in the last row
    pixels = buf.get_pixels(oiio.FLOAT)
    assert np.isfinite(pixels).all() and pixels[12, 20, 3] == 1.0 and pixels[0, 0, 3] == 0.0


def test_png_half_aovs_and_resume(cli_runner, stage_file, tmp_path):
    png = tmp_path / "beauty.png"
    assert run(cli_runner, stage_file, "-o", png, "--resolution", "32x18",
               "--ssaa", "2").exit_code == 0
    spec = oiio.ImageInput.open(str(png)).spec()
    assert (spec.width, spec.height, spec.format) == (32, 18, oiio.UINT8)
    depth = tmp_path / "depth.exr"
    assert run(cli_runner, stage_file, "-o", depth, "--aov", "depth", "--half",
               "--resolution", "32x18", "--method", "none").exit_code == 0
    buf = oiio.ImageBuf(str(depth))
    assert buf.spec().format == oiio.HALF and buf.spec().nchannels == 1
    assert buf.get_pixels(oiio.FLOAT)[9, 16, 0] == pytest.approx(2.5, abs=0.02)
    # --resume leaves an existing frame of the same settings untouched.
    before = png.stat().st_mtime_ns
    assert run(cli_runner, stage_file, "-o", png, "--resolution", "32x18", "--ssaa", "2",
               "--resume").exit_code == 0
    assert png.stat().st_mtime_ns == before


@pytest.mark.parametrize("args, message", [
    (["{missing}", "-o", "{out}.png"], "no such file"),
    (["{stage}", "-o", "{out}.png", "--camera", "nope"], "nope"),
    (["{stage}", "-o", "{out}.png", "--frames", "a:b"], "not a frame spec"),
    (["{stage}", "-o", "{out}.jpg"], "unsupported image extension"),
    (["{stage}", "-o", "{out}.png", "--frames", "1:3"], "needs a # run"),
    (["{stage}", "-o", "{out}.png", "--resolution", "wide"], "WIDTHxHEIGHT"),
])
def test_bad_input_exits_2_without_output(cli_runner, stage_file, tmp_path, args, message):
    out_dir = tmp_path / "o"
    subs = {"stage": stage_file, "missing": tmp_path / "missing.usda", "out": out_dir / "img"}
    result = run(cli_runner, *(a.format(**subs) for a in args))
    assert result.exit_code == 2
    assert message in result.output and "Traceback" not in result.output
    assert not out_dir.exists() or not any(out_dir.iterdir())


def test_a_frame_invalid_at_its_time_is_listed_and_the_others_are_written(cli_runner, tmp_path):
    """Serial renders treat a bad frame as the farm does: every other frame is written, the bad
    one listed with its time, exit 2 (the scene's own fault)."""
    stage = tmp_path / "scene.usda"
    stage.write_text(STAGE.replace(
        'token outputs:surface.connect = </World/Mat/PS.outputs:surface>',
        'token outputs:surface.connect = </World/Mat/PS.outputs:surface>\n'
        '        float inputs:sparkle:scale.timeSamples = { 1: 75, 2: -5, 3: 75 }'))
    result = run(cli_runner, stage, "-o", tmp_path / "f.#.png", "--frames", "1:3",
                 "--resolution", "32x18")
    assert result.exit_code == 2, result.output
    assert sorted(p.name for p in tmp_path.glob("f.*.png")) == ["f.1.png", "f.3.png"]
    assert "frame 2" in result.output and "inputs:sparkle:scale" in result.output
    assert "1 of 3 frames failed: 2" in result.output
