"""UsdRender RenderSettings (--settings and renderSettingsPrimPath: resolution, camera, pixel
aspect, the RenderProduct's name and RenderVars; command-line options override), and the
multi-AOV EXR whose named layers read back in OpenImageIO."""
from __future__ import annotations

import numpy as np
import OpenImageIO as oiio
import pytest

from usdsparkle_cli.main import cli

from test_render_cli import STAGE

pytestmark = pytest.mark.gl

# The test stage with a second camera and render settings (appended as extra root prims).
RENDER = """
def Camera "side_cam" {
    double3 xformOp:translate = (0, 0, 6)
    uniform token[] xformOpOrder = ["xformOp:translate"]
    float focalLength = 500
    float horizontalAperture = 360
    float verticalAperture = 240
}
def Scope "Render" {
    def RenderSettings "Settings" {
        uniform int2 resolution = (48, 24)
        uniform float pixelAspectRatio = 1
        rel camera = </side_cam>
        rel products = </Render/Product>
    }
    def RenderSettings "Wide" {
        uniform int2 resolution = (24, 24)
        uniform float pixelAspectRatio = 2
        rel camera = </World/main_cam>
        rel products = </Render/Product>
    }
    def RenderSettings "Square" {
        uniform int2 resolution = (24, 24)
        rel camera = </World/main_cam>
        rel products = </Render/Product>
    }
    def RenderSettings "Two" {
        uniform int2 resolution = (24, 12)
        rel products = [</Render/Product>, </Render/Other>]
    }
    def RenderSettings "BadVar" {
        rel products = </Render/BadProduct>
    }
    def RenderProduct "Product" {
        token productName = "{out}/shot.####.exr"
        rel orderedVars = [</Render/Vars/color>, </Render/Vars/sparkle>, </Render/Vars/depth>]
    }
    def RenderProduct "Other" {
        token productName = "{out}/other.####.exr"
        uniform int2 resolution = (16, 8)
        rel camera = </side_cam>
        rel orderedVars = </Render/Vars/normal>
    }
    def RenderProduct "BadProduct" {
        token productName = "{out}/bad.exr"
        rel orderedVars = </Render/Vars/motion>
    }
    def Scope "Vars" {
        def RenderVar "color" {
            uniform string sourceName = "Ci"
        }
        def RenderVar "sparkle" {
            uniform string sourceName = "sparkle"
        }
        def RenderVar "depth" {
            uniform string sourceName = "z"
        }
        def RenderVar "normal" {
            uniform string sourceName = "N"
        }
        def RenderVar "motion" {
            uniform string sourceName = "motionVector"
        }
    }
}
"""


@pytest.fixture
def settings_stage(tmp_path):
    path = tmp_path / "scene.usda"
    head, rest = STAGE.split(")\n", 1)
    path.write_text(head + '    renderSettingsPrimPath = "/Render/Settings"\n)\n' + rest +
                    RENDER.replace("{out}", str(tmp_path / "out")))
    return path


def render(cli_runner, *args):
    return cli_runner.invoke(cli, ["render", *map(str, args)], catch_exceptions=False)


def channels(path) -> tuple[str, ...]:
    return tuple(oiio.ImageInput.open(str(path)).spec().channelnames)


def test_stage_render_settings_give_size_camera_output_and_layers(cli_runner, settings_stage,
                                                                  tmp_path):
    result = render(cli_runner, settings_stage, "--frames", "1:2", "--mkdir")
    assert result.exit_code == 0, result.output
    out = tmp_path / "out"
    assert sorted(p.name for p in out.iterdir()) == ["shot.0001.exr", "shot.0002.exr"]
    buf = oiio.ImageBuf(str(out / "shot.0001.exr"))
    spec = buf.spec()
    assert (spec.width, spec.height) == (48, 24)
    assert spec.getattribute("usdsparkle:camera") == "/side_cam"
    # OpenEXR stores layers by name; OpenImageIO reads RGBA first, then the layers.
    assert tuple(spec.channelnames) == ("R", "G", "B", "A", "depth.Z", "sparkle.R",
                                        "sparkle.G", "sparkle.B")
    pixels = buf.get_pixels(oiio.FLOAT)
    # depth.Z is the camera distance: side_cam stands 6 m from the ball's centre (r 0.5).
    assert pixels[12, 24, spec.channelindex("depth.Z")] == pytest.approx(5.5, abs=0.05)
    assert pixels[12, 24, spec.channelindex("A")] == 1.0 and pixels[0, 0, 3] == 0.0
    # The layers hold what a single-AOV render of the same frame writes.
    single = tmp_path / "sparkle.exr"
    assert render(cli_runner, settings_stage, "--frames", "1", "-o", single,
                  "--aov", "sparkle").exit_code == 0
    sparkle = [spec.channelindex(f"sparkle.{c}") for c in "RGB"]
    assert np.array_equal(pixels[..., sparkle], oiio.ImageBuf(str(single)).get_pixels(oiio.FLOAT))


def test_command_line_options_override_the_settings(cli_runner, settings_stage, tmp_path):
    out = tmp_path / "flags.exr"
    result = render(cli_runner, settings_stage, "-o", out, "--resolution", "32x16",
                    "--camera", "/World/main_cam", "--aov", "normal,depth")
    assert result.exit_code == 0, result.output
    spec = oiio.ImageInput.open(str(out)).spec()
    assert (spec.width, spec.height) == (32, 16)
    assert spec.getattribute("usdsparkle:camera") == "/World/main_cam"
    assert sorted(spec.channelnames) == ["depth.Z", "normal.X", "normal.Y", "normal.Z"]
    assert not (tmp_path / "out").exists()


def test_pixel_aspect_ratio_widens_the_view(cli_runner, settings_stage, tmp_path):
    """With 2:1 pixels the same 24 pixels cover twice the width: the ball spans half as many
    pixels across and as many down as with square pixels (same camera, same resolution)."""
    def extent(settings):
        path = tmp_path / f"{settings.rsplit('/', 1)[-1]}.exr"
        result = render(cli_runner, settings_stage, "--settings", settings, "-o", path,
                        "--aov", "beauty")
        assert result.exit_code == 0, result.output
        spec = oiio.ImageInput.open(str(path)).spec()
        assert (spec.width, spec.height) == (24, 24)
        alpha = oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT)[..., 3] > 0.5
        return int(alpha.any(axis=0).sum()), int(alpha.any(axis=1).sum()), spec

    square_w, square_h, _ = extent("/Render/Square")
    wide_w, wide_h, spec = extent("/Render/Wide")
    assert '"pixelAspect": 2.0' in spec.getattribute("usdsparkle:renderSettings")
    # ... and in the standard header attribute compositors read for anamorphic display.
    assert spec.getattribute("PixelAspectRatio") == pytest.approx(2.0)
    assert 8 <= square_h < 24 and wide_h == square_h
    assert abs(2 * wide_w - square_w) <= 2, (wide_w, square_w)


def test_every_render_product_is_written_with_its_own_values(cli_runner, settings_stage,
                                                             tmp_path):
    """/Render/Two: Product inherits 24x12 and the default camera, Other overrides the
    resolution (16x8) and the camera, and has its own RenderVar (normal)."""
    result = render(cli_runner, settings_stage, "--settings", "/Render/Two", "--frames", "1:2",
                    "--mkdir")
    assert result.exit_code == 0, result.output
    out = tmp_path / "out"
    assert sorted(p.name for p in out.iterdir()) == [
        "other.0001.exr", "other.0002.exr", "shot.0001.exr", "shot.0002.exr"]
    shot = oiio.ImageInput.open(str(out / "shot.0002.exr")).spec()
    other = oiio.ImageInput.open(str(out / "other.0002.exr")).spec()
    assert (shot.width, shot.height, other.width, other.height) == (24, 12, 16, 8)
    assert shot.getattribute("usdsparkle:camera") == "/World/main_cam"
    assert other.getattribute("usdsparkle:camera") == "/side_cam"
    assert "sparkle.R" in shot.channelnames and tuple(other.channelnames) == ("R", "G", "B")
    assert len([line for line in result.output.splitlines() if line.startswith("frame ")]) == 4
    again = render(cli_runner, settings_stage, "--settings", "/Render/Two", "--frames", "1:2",
                   "--resume")
    assert "resume /Render/Product: kept 2 frames" in again.output
    assert "resume /Render/Other: kept 2 frames" in again.output


@pytest.mark.parametrize("args, message", [
    (["--settings", "/Render/Nope"], "/Render/Nope: no such prim; RenderSettings prims on "
                                     "the stage: /Render/Settings"),
    (["--settings", "/World/ball"], "not RenderSettings"),
    (["--settings", "/Render/Two", "-o", "{tmp}/one.exr"], "has 2 RenderProducts "
                                                           "(/Render/Product, /Render/Other) and "
                                                           "-o names one file"),
    (["--settings", "/Render/BadVar"], "/Render/Vars/motion.sourceName: 'motionVector' is not "
                                       "an output of this renderer"),
    (["--aov", "beauty,sparkle", "-o", "{tmp}/x.png"], "multi-layer EXR"),
    (["--aov", "beauty,glow"], "unknown AOV 'glow'"),
])
def test_bad_render_settings_exit_2(cli_runner, settings_stage, tmp_path, args, message):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    result = render(cli_runner, settings_stage, *args)
    assert result.exit_code == 2, result.output
    assert message in result.output and "Traceback" not in result.output
    assert not (tmp_path / "out").exists()
