"""Ordinary assets look as usdview shows them (issue 15): the default headlight does not depend
on units or distance, the framing camera sees flat assets, texture alpha keeps its colour and
an opacity-0 surface keeps its specular. Stages are built in memory and go through the loader
and the GL renderer at small resolutions."""
from __future__ import annotations

import math

import numpy as np
import OpenImageIO as oiio
import pytest

import usdsparkle  # noqa: F401  (registers the schema before any other USD use)
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade

from imagecompare import assert_images_close
from usdsparkle.render import Renderer
from usdsparkle.scene import load_scene

pytestmark = pytest.mark.gl
SIZE = 48


def new_stage(mpu=1.0, up="Y"):
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, mpu)
    UsdGeom.SetStageUpAxis(stage, up)
    return stage


def render(scene, size=SIZE):
    renderer = Renderer(size, size)
    try:
        return renderer.render(scene)["beauty"]
    finally:
        renderer.release()


# -- the default light -------------------------------------------------------------------------

def ball_stage(mpu: float, scale: float, camera: bool):
    """A ball of radius 0.5 scale units with a smaller ball beside it, and optionally a camera
    2 scale units in front of the big one (everything scaled alike, clipping range too)."""
    stage = new_stage(mpu)
    big = UsdGeom.Sphere.Define(stage, "/World/Big")
    big.CreateRadiusAttr(0.5 * scale)
    small = UsdGeom.Sphere.Define(stage, "/World/Small")
    small.CreateRadiusAttr(0.2 * scale)
    small.AddTranslateOp().Set(Gf.Vec3d(0.6, 0.4, 0.2) * scale)
    if camera:
        cam = UsdGeom.Camera.Define(stage, "/World/main_cam")
        cam.AddTranslateOp().Set(Gf.Vec3d(0.0, 0.0, 2.0) * scale)
        cam.CreateClippingRangeAttr(Gf.Vec2f(0.1 * scale, 100.0 * scale))
    return stage


@pytest.mark.parametrize("camera", [True, False], ids=["camera", "framing"])
@pytest.mark.parametrize("mpu, scale", [(0.01, 1.0), (1.0, 0.05)], ids=["cm-stage", "close-up"])
def test_default_light_does_not_depend_on_units_or_distance(camera, mpu, scale):
    """A centimetre-scale stage (the same numbers, metersPerUnit 0.01: the camera 2 cm away)
    and a close-up (the camera 0.1 m from the ball) are lit like the 1 m stage."""
    reference = render(load_scene(ball_stage(1.0, 1.0, camera)))
    scene = load_scene(ball_stage(mpu, scale, camera))
    distance = np.linalg.norm(scene.camera.position - 0.5 * (np.add(scene.bounds_min,
                                                                    scene.bounds_max)))
    assert distance < 0.5  # where the old d^2 / 1 m^2 light gave E < 0.25
    assert reference[..., :3].max() > 0.05
    assert_images_close(render(scene), reference, f"default_light_{mpu}_{scale}_{camera}",
                        threshold=2e-3, max_fraction=0.01)


def test_default_light_gives_unit_irradiance_facing_the_camera():
    """The ball's point facing the camera sees the headlight head-on: E = 1 gives the
    UsdPreviewSurface fallbacks' radiance there, Lambert (1 - F0) 0.18 / pi plus GGX
    F0 D G/(4 NL NV) with F0 = ((1 - 1.5) / (1 + 1.5))^2, alpha = 0.5^2 at N = L = V."""
    stage = ball_stage(0.01, 1.0, camera=True)
    UsdGeom.Sphere.Get(stage, "/World/Small").GetPrim().SetActive(False)
    image = render(load_scene(stage), size=49)  # odd size: a pixel centre on the axis
    f0 = ((1 - 1.5) / (1 + 1.5)) ** 2
    alpha = 0.25
    expected = (1 - f0) * 0.18 / math.pi + f0 / (math.pi * alpha ** 2) * 0.25
    assert image[24, 24, :3] == pytest.approx([expected] * 3, rel=0.01)


# -- the framing camera ------------------------------------------------------------------------

def _card(stage, path, corners):
    mesh = UsdGeom.Mesh.Define(stage, path)
    mesh.CreatePointsAttr(corners)
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    mesh.CreateDoubleSidedAttr(True)
    return mesh


GROUND_Y = [(-1, 0, -1), (1, 0, -1), (1, 0, 1), (-1, 0, 1)]
FRONT_CARD = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)]
SIDE_CARD = [(0, -1, -1), (0, -1, 1), (0, 1, 1), (0, 1, -1)]


@pytest.mark.parametrize("up, corners", [
    ("Y", GROUND_Y), ("Y", FRONT_CARD), ("Y", SIDE_CARD),
    ("Z", [(x, z, y) for x, y, z in GROUND_Y]),  # a ground plane of a Z-up stage
], ids=["ground-Y", "front-card", "side-card", "ground-Z"])
def test_framing_camera_sees_a_flat_asset(up, corners):
    stage = new_stage(up=up)
    _card(stage, "/Card", corners)
    scene = load_scene(stage)
    assert scene.camera.prim_path is None
    image = render(scene)
    covered = image[..., 3] > 0.5
    # Seen obliquely, the card covers a good part of the frame and is lit by the headlight.
    assert covered.mean() > 0.15
    assert np.median(image[covered][:, :3]) > 0.02


@pytest.mark.parametrize("up", ["Y", "Z"])
@pytest.mark.parametrize("width, height", [(96, 54), (64, 64)], ids=["wide", "square"])
def test_framing_camera_leaves_a_margin_round_the_box(up, width, height):
    """The framing camera fills the view with the box but keeps its corners off the frame's
    edge (usdview's frame-all margin): no covered pixel in the outer rows and columns, and the
    box still spans most of the image's height. (Portrait images: the tests below.)"""
    from usdsparkle.scene.cameras import FRAMING_FIT
    stage = new_stage(up=up)
    UsdGeom.Cube.Define(stage, "/Box").CreateSizeAttr(2.0)
    scene = load_scene(stage)
    assert scene.camera.prim_path is None
    renderer = Renderer(width, height)
    try:
        covered = renderer.render(scene)["beauty"][..., 3] > 0
    finally:
        renderer.release()
    border = 2  # pixels: at fit 1.1 the margin is ~4.5% of the image on each side
    assert not covered[:border].any() and not covered[-border:].any()
    assert not covered[:, :border].any() and not covered[:, -border:].any()
    ys, xs = np.nonzero(covered)
    assert (np.ptp(ys) + 1) / height > 0.8 / FRAMING_FIT


BOXES = {"cube": ((-1, -1, -1), (1, 1, 1)), "wide slab": ((-4, -0.2, -1), (4, 0.2, 1)),
         "tall post": ((-0.2, -3, -0.2), (0.2, 3, 0.2))}


def _corners_ndc(scene, width, height):
    """The 8 corners of the scene's bounds projected into the image (normalised device
    coordinates, -1..1 across the image) through the renderer's own projection."""
    from usdsparkle.render.camera import projection
    lo, hi = np.array(scene.bounds_min), np.array(scene.bounds_max)
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1])
                        for z in (lo[2], hi[2])])
    cam = scene.camera
    world_to_camera = np.linalg.inv(cam.camera_to_world)
    eye = np.c_[corners, np.ones(8)] @ world_to_camera.T
    clip = eye @ projection(cam, width, height, cam.near, cam.far).T
    assert (clip[:, 3] > 0).all()  # every corner in front of the camera
    return clip[:, :2] / clip[:, 3:4]


@pytest.mark.parametrize("up", ["Y", "Z"])
@pytest.mark.parametrize("box", sorted(BOXES))
@pytest.mark.parametrize("width, height", [(540, 960), (300, 900), (96, 96), (960, 540),
                                           (1200, 300)],
                         ids=["portrait", "tall", "square", "wide", "panorama"])
def test_framing_camera_fits_the_image_aspect(up, box, width, height):
    """Given the image's aspect the framing camera keeps all 8 corners of the bounds inside
    the image in both directions (usdview's 1.1 margin included), and is tight: the farthest
    corner sits on that margin in one direction."""
    from usdsparkle.scene.cameras import FRAMING_FIT
    stage = new_stage(up=up)
    lo, hi = BOXES[box]
    cube = UsdGeom.Cube.Define(stage, "/Box")
    cube.AddTranslateOp().Set(Gf.Vec3d(*(0.5 * (a + b) for a, b in zip(lo, hi))))
    cube.AddScaleOp().Set(Gf.Vec3f(*(0.5 * (b - a) for a, b in zip(lo, hi))))
    cube.CreateSizeAttr(2.0)
    scene = load_scene(stage, aspect=width / height)
    assert scene.camera.prim_path is None
    ndc = np.abs(_corners_ndc(scene, width, height))
    assert ndc.max() <= 1.0 / FRAMING_FIT + 1e-9
    assert ndc.max() >= 1.0 / FRAMING_FIT - 1e-6


def test_framing_without_the_aspect_cuts_a_portrait_image():
    """What the aspect fixes: framed for no particular image, the 8 x 0.4 slab's corners fall
    outside a 540 x 960 image."""
    stage = new_stage()
    cube = UsdGeom.Cube.Define(stage, "/Box")
    cube.AddScaleOp().Set(Gf.Vec3f(4, 0.2, 1))
    ndc = _corners_ndc(load_scene(stage), 540, 960)
    assert np.abs(ndc[:, 0]).max() > 1.0


def test_portrait_render_shows_the_whole_asset(cli_runner, tmp_path):
    """`usdsparkle render` at a portrait resolution frames a camera-less wide slab inside
    the image: no covered pixel on the outer rows and columns."""
    from usdsparkle_cli.main import cli
    stage_path = tmp_path / "slab.usda"
    stage = Usd.Stage.CreateNew(str(stage_path))
    cube = UsdGeom.Cube.Define(stage, "/Slab")
    cube.AddScaleOp().Set(Gf.Vec3f(4, 0.2, 1))
    stage.GetRootLayer().Save()
    out = tmp_path / "slab.exr"
    result = cli_runner.invoke(cli, ["render", str(stage_path), "-o", str(out),
                                     "--resolution", "54x96", "--ssaa", "1"])
    assert result.exit_code == 0, result.output
    alpha = oiio.ImageBuf(str(out)).get_pixels(oiio.FLOAT)[..., 3]
    assert alpha.shape == (96, 54)
    covered = alpha > 0
    assert covered.mean() > 0.05
    assert not covered[0].any() and not covered[-1].any()
    assert not covered[:, 0].any() and not covered[:, -1].any()


# -- texture alpha and opacity -----------------------------------------------------------------

def _write_png(path, rgb, alpha):
    """A 4x4 RGBA PNG holding exactly these 8-bit values (unassociated, as PNG stores them:
    without the attribute OpenImageIO would divide rgb by alpha on the way out)."""
    pixels = np.empty((4, 4, 4), np.uint8)
    pixels[..., :3] = rgb
    pixels[..., 3] = alpha
    out = oiio.ImageOutput.create(str(path))
    spec = oiio.ImageSpec(4, 4, 4, oiio.UINT8)
    spec.attribute("oiio:UnassociatedAlpha", 1)
    out.open(str(path), spec)
    out.write_image(pixels)
    out.close()


def textured_card(stage, texture, opacity_from_alpha: bool):
    """A front-facing card whose diffuseColor (and optionally opacity) read `texture`, with
    no specular (specular workflow, specularColor 0: F0 = 0, and F = 0 under the headlight),
    so the beauty is the diffuse body alone."""
    mesh = _card(stage, "/Card", FRONT_CARD)
    st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                  UsdGeom.Tokens.vertex)
    st.Set([(0, 0), (1, 0), (1, 1), (0, 1)])
    material = UsdShade.Material.Define(stage, "/M")
    surface = UsdShade.Shader.Define(stage, "/M/Surface")
    surface.CreateIdAttr("UsdPreviewSurface")
    surface.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
    surface.CreateInput("specularColor", Sdf.ValueTypeNames.Color3f).Set((0.0, 0.0, 0.0))
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    reader = UsdShade.Shader.Define(stage, "/M/St")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set("st")
    tex = UsdShade.Shader.Define(stage, "/M/Tex")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(str(texture))
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(
        reader.CreateOutput("result", Sdf.ValueTypeNames.Float2))
    surface.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).ConnectToSource(
        tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3))
    if opacity_from_alpha:
        surface.CreateInput("opacity", Sdf.ValueTypeNames.Float).ConnectToSource(
            tex.CreateOutput("a", Sdf.ValueTypeNames.Float))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    return stage


@pytest.mark.parametrize("opacity_from_alpha", [False, True], ids=["opaque", "alpha-opacity"])
def test_alpha_texture_keeps_its_colour(tmp_path, opacity_from_alpha):
    """A texture whose alpha is 0.25 gives the diffuse colour of the same texture with alpha 1
    (unassociated alpha, as UsdUVTexture's rgb output); where opacity reads the alpha, the
    surface is a quarter covered and premultiplied at the blend only."""
    colour = (230, 120, 20)
    _write_png(tmp_path / "solid.png", colour, 255)
    _write_png(tmp_path / "faded.png", colour, 64)
    solid = render(load_scene(textured_card(new_stage(), tmp_path / "solid.png", False)))
    faded = render(load_scene(textured_card(new_stage(), tmp_path / "faded.png",
                                            opacity_from_alpha)))
    covered = solid[..., 3] > 0.5
    assert covered.mean() > 0.15
    coverage = 64 / 255 if opacity_from_alpha else 1.0
    assert faded[covered][:, 3] == pytest.approx(coverage, abs=2e-3)
    # Premultiplied beauty: the texture's colour times the coverage, nothing darker.
    assert_images_close(faded[..., :3], solid[..., :3] * coverage,
                        f"alpha_texture_{opacity_from_alpha}", threshold=2e-3, relative=True)
    assert solid[covered][:, 0].min() > 4 * solid[covered][:, 2].max()  # orange, not grey


def ball_material_stage(**inputs):
    stage = new_stage()
    ball = UsdGeom.Sphere.Define(stage, "/Ball")
    material = UsdShade.Material.Define(stage, "/M")
    surface = UsdShade.Shader.Define(stage, "/M/Surface")
    surface.CreateIdAttr("UsdPreviewSurface")
    for name, value in inputs.items():
        kind = Sdf.ValueTypeNames.Color3f if isinstance(value, tuple) else Sdf.ValueTypeNames.Float
        surface.CreateInput(name, kind).Set(value)
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    UsdShade.MaterialBindingAPI.Apply(ball.GetPrim()).Bind(material)
    return stage


def test_opacity_zero_keeps_its_specular():
    """UsdPreviewSurface opacity covers the diffuse body, not the reflection: clear glass
    (opacity 0) shows exactly the specular of an opaque black ball of the same roughness."""
    glass = render(load_scene(ball_material_stage(opacity=0.0, roughness=0.2,
                                                  diffuseColor=(0.8, 0.8, 0.8))))
    black = render(load_scene(ball_material_stage(roughness=0.2, diffuseColor=(0.0, 0.0, 0.0))))
    assert glass[..., 3].max() == 0.0
    assert glass[..., :3].max() > 0.1  # the headlight's highlight is there
    assert_images_close(glass[..., :3], black[..., :3], "opacity_zero_specular",
                        threshold=1e-5)


def test_render_without_main_cam_frames_the_stage_and_names_its_cameras(cli_runner, tmp_path):
    """As usdrecord: with no --camera and no `main_cam`, render frames the stage (the EXR
    says `<framing camera>`) and warns which cameras it left out; --camera NAME uses one."""
    from usdsparkle_cli.main import cli
    stage_path = tmp_path / "shot.usda"
    stage = Usd.Stage.CreateNew(str(stage_path))
    UsdGeom.Cube.Define(stage, "/Box")
    UsdGeom.Camera.Define(stage, "/Rig/shot_cam").AddTranslateOp().Set(Gf.Vec3d(0, 0, 40))
    stage.GetRootLayer().Save()
    cameras = {}
    for name, extra in (("framed", []), ("named", ["--camera", "shot_cam"])):
        out = tmp_path / f"{name}.exr"
        result = cli_runner.invoke(cli, ["render", str(stage_path), "-o", str(out),
                                         "--resolution", "32x24", "--ssaa", "1"] + extra)
        assert result.exit_code == 0, result.output
        cameras[name] = oiio.ImageBuf(str(out)).spec().get_string_attribute("usdsparkle:camera")
        warned = "no camera named 'main_cam'" in result.output
        assert warned == (name == "framed"), result.output
    assert cameras == {"framed": "<framing camera>", "named": "/Rig/shot_cam"}
