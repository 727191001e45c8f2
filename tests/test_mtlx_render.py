"""MaterialX materials drawn with MaterialXGenGlsl programs: they match the UsdPreviewSurface
path where both describe the same material, image nodes show, identical networks share one
program, the sparkle adds on top as over UsdPreviewSurface, and failures fall back."""
from __future__ import annotations

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade

from usdsparkle.material import apply_sparkle
from usdsparkle.core.params import SparkleParams
from usdsparkle.scene import StageScene

pytestmark = pytest.mark.gl
SIZE = (64, 48)


def relative_l1(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).sum() / max(np.abs(b).sum(), 1e-30))


def _stage(lights=("sphere",)) -> Usd.Stage:
    """A unit sphere seen by a camera, lit by the given lights (metres, Y up)."""
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    sphere = UsdGeom.Sphere.Define(stage, "/World/ball")
    sphere.CreateRadiusAttr(1.0)
    cam = UsdGeom.Camera.Define(stage, "/World/main_cam")
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 0, 4.5))
    cam.CreateFocalLengthAttr(50.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(27.0)
    if "sphere" in lights:
        light = UsdLux.SphereLight.Define(stage, "/World/key")
        light.CreateRadiusAttr(0.2)
        light.CreateIntensityAttr(300.0)
        light.AddTranslateOp().Set(Gf.Vec3d(2.0, 2.5, 3.0))
    if "distant" in lights:
        sun = UsdLux.DistantLight.Define(stage, "/World/sun")
        sun.CreateIntensityAttr(3.0)
        sun.CreateAngleAttr(0.0)
        sun.AddRotateXYZOp().Set(Gf.Vec3f(-30.0, -40.0, 0.0))
    if "dome" in lights:
        UsdLux.DomeLight.Define(stage, "/World/sky").CreateIntensityAttr(0.3)
    return stage


def _bind(stage, material):
    UsdShade.MaterialBindingAPI.Apply(stage.GetPrimAtPath("/World/ball")).Bind(material)


def _preview(stage, path, **inputs) -> UsdShade.Material:
    material = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/ps")
    shader.CreateIdAttr("UsdPreviewSurface")
    for name, (type_name, value) in inputs.items():
        shader.CreateInput(name, type_name).Set(value)
    material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
    return material


def _mtlx(stage, path, node_id, **inputs) -> tuple[UsdShade.Material, UsdShade.Shader]:
    material = UsdShade.Material.Define(stage, path)
    shader = UsdShade.Shader.Define(stage, f"{path}/surface")
    shader.SetShaderId(node_id)
    for name, (type_name, value) in inputs.items():
        shader.CreateInput(name, type_name).Set(value)
    material.CreateSurfaceOutput("mtlx").ConnectToSource(shader.ConnectableAPI(), "out")
    return material, shader


F = Sdf.ValueTypeNames.Float
C3 = Sdf.ValueTypeNames.Color3f
I = Sdf.ValueTypeNames.Int


@pytest.fixture(scope="module")
def renderer():
    from usdsparkle.render.renderer import Renderer
    r = Renderer(*SIZE)
    yield r
    r.release()


def _render(renderer, stage, aovs=("beauty",)):
    frame = StageScene(stage).frame()
    images = renderer.render(frame, aovs=aovs)
    return images, frame


# Direct lights: the same irradiance (the project's light functions in MaterialX's light loop),
# so the comparison is of the two BSDFs. A dome is ambient: the project's split-sum fit and
# MaterialX's prefiltered environment terms differ by ~4% on this sphere (docs/materialx.md),
# so it gets its own, wider bound.
@pytest.mark.parametrize("lights, bound", [(("sphere", "distant"), 2e-2), (("dome",), 5e-2)])
def test_usdpreviewsurface_node_matches_the_preview_path(renderer, lights, bound):
    colour, rough = Gf.Vec3f(0.6, 0.25, 0.1), 0.45
    stage = _stage(lights)
    _bind(stage, _preview(stage, "/P", diffuseColor=(C3, colour), roughness=(F, rough)))
    expected, _ = _render(renderer, stage)
    stage = _stage(lights)
    material, _ = _mtlx(stage, "/X", "ND_UsdPreviewSurface_surfaceshader",
                        diffuseColor=(C3, colour), roughness=(F, rough))
    _bind(stage, material)
    actual, frame = _render(renderer, stage)
    assert "MaterialXGenGlsl program" in renderer.stats.shading["/X"]
    error = relative_l1(actual["beauty"][..., :3], expected["beauty"][..., :3])
    assert error <= bound, error
    assert np.isfinite(actual["beauty"]).all()


def test_standard_surface_matches_the_preview_path_for_the_same_material(renderer):
    """standard_surface with specular 0 is a Lambert surface of base x base_color; the
    preview surface with a black specular colour is the same Lambert surface."""
    stage = _stage(("sphere", "distant"))
    _bind(stage, _preview(stage, "/P", diffuseColor=(C3, Gf.Vec3f(0.3, 0.5, 0.2)),
                          useSpecularWorkflow=(I, 1), specularColor=(C3, Gf.Vec3f(0.0))))
    expected, _ = _render(renderer, stage)
    stage = _stage(("sphere", "distant"))
    material, _ = _mtlx(stage, "/X", "ND_standard_surface_surfaceshader",
                        base=(F, 0.5), base_color=(C3, Gf.Vec3f(0.6, 1.0, 0.4)),
                        specular=(F, 0.0))
    _bind(stage, material)
    actual, _ = _render(renderer, stage)
    assert "MaterialXGenGlsl program" in renderer.stats.shading["/X"]
    error = relative_l1(actual["beauty"][..., :3], expected["beauty"][..., :3])
    assert error <= 2e-2, error


def _quad_stage() -> Usd.Stage:
    """A 2 x 2 m quad facing the camera (st 0..1), lit by a distant light from the camera."""
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    mesh = UsdGeom.Mesh.Define(stage, "/World/ball")  # (the name _bind looks for)
    mesh.CreatePointsAttr([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    st = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("st", Sdf.ValueTypeNames.TexCoord2fArray,
                                                 UsdGeom.Tokens.vertex)
    st.Set([(0, 0), (1, 0), (1, 1), (0, 1)])
    cam = UsdGeom.Camera.Define(stage, "/World/main_cam")
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 0, 3.2))
    cam.CreateFocalLengthAttr(50.0)
    cam.CreateHorizontalApertureAttr(36.0)
    cam.CreateVerticalApertureAttr(27.0)
    sun = UsdLux.DistantLight.Define(stage, "/World/sun")
    sun.CreateIntensityAttr(2.0)
    sun.CreateAngleAttr(0.0)
    return stage


def _two_colour_png(path) -> None:
    import OpenImageIO as oiio
    pixels = np.zeros((64, 64, 3), np.uint8)
    pixels[:, :32] = (200, 30, 30)   # left half red, right half blue (sRGB-encoded)
    pixels[:, 32:] = (30, 30, 200)
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), oiio.ImageSpec(64, 64, 3, oiio.UINT8))
    out.write_image(pixels)
    out.close()


def test_image_node_texture_appears_and_matches_the_uvtexture_path(renderer, tmp_path):
    png = tmp_path / "halves.png"
    _two_colour_png(png)
    stage = _quad_stage()
    material, surface = _mtlx(stage, "/X", "ND_standard_surface_surfaceshader",
                              specular=(F, 0.0))
    image = UsdShade.Shader.Define(stage, "/X/albedo")
    image.SetShaderId("ND_image_color3")
    file_input = image.CreateInput("file", Sdf.ValueTypeNames.Asset)
    file_input.Set(Sdf.AssetPath(str(png)))
    file_input.GetAttr().SetMetadata("colorSpace", "srgb_texture")
    for mode in ("uaddressmode", "vaddressmode"):
        image.CreateInput(mode, Sdf.ValueTypeNames.String).Set("clamp")
    surface.CreateInput("base_color", C3).ConnectToSource(
        image.CreateOutput("out", C3))
    _bind(stage, material)
    actual, _ = _render(renderer, stage)
    assert "MaterialXGenGlsl program" in renderer.stats.shading["/X"]
    beauty = actual["beauty"]
    left, right = beauty[24, 20, :3], beauty[24, 44, :3]
    assert left[0] > 3 * left[2] and right[2] > 3 * right[0], (left, right)

    stage = _quad_stage()
    preview = _preview(stage, "/P", useSpecularWorkflow=(I, 1),
                       specularColor=(C3, Gf.Vec3f(0.0)))
    tex = UsdShade.Shader.Define(stage, "/P/tex")
    tex.CreateIdAttr("UsdUVTexture")
    tex.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath(str(png)))
    tex.CreateInput("sourceColorSpace", Sdf.ValueTypeNames.Token).Set("sRGB")
    for wrap in ("wrapS", "wrapT"):
        tex.CreateInput(wrap, Sdf.ValueTypeNames.Token).Set("clamp")
    reader = UsdShade.Shader.Define(stage, "/P/st")
    reader.CreateIdAttr("UsdPrimvarReader_float2")
    reader.CreateInput("varname", Sdf.ValueTypeNames.Token).Set("st")
    tex.CreateInput("st", Sdf.ValueTypeNames.Float2).ConnectToSource(
        reader.CreateOutput("result", Sdf.ValueTypeNames.Float2))
    UsdShade.Shader(stage.GetPrimAtPath("/P/ps")).CreateInput("diffuseColor", C3) \
        .ConnectToSource(tex.CreateOutput("rgb", Sdf.ValueTypeNames.Float3))
    _bind(stage, preview)
    expected, _ = _render(renderer, stage)
    # (MaterialX decodes sRGB after filtering, in the shader; the preview path's sRGB texture
    # before: only the seam column differs.)
    error = relative_l1(beauty[..., :3], expected["beauty"][..., :3])
    assert error <= 2e-2, error


def _sphere_pair_stage(values) -> Usd.Stage:
    """Two spheres, each with its own standard_surface material of the given base colour."""
    stage = _stage(("sphere",))
    for i, colour in enumerate(values):
        ball = UsdGeom.Sphere.Define(stage, f"/World/b{i}")
        ball.CreateRadiusAttr(0.6)
        ball.AddTranslateOp().Set(Gf.Vec3d(-0.8 + 1.6 * i, 0, 0))
        material, _ = _mtlx(stage, f"/Looks/M{i}", "ND_standard_surface_surfaceshader",
                            base_color=(C3, Gf.Vec3f(*colour)))
        UsdShade.MaterialBindingAPI.Apply(ball.GetPrim()).Bind(material)
    stage.RemovePrim("/World/ball")
    return stage


def test_identical_networks_share_one_program():
    from usdsparkle.render.renderer import Renderer
    renderer = Renderer(*SIZE)
    try:
        frame = StageScene(_sphere_pair_stage([(0.5, 0.2, 0.1)] * 2)).frame()
        digests = {m.mtlx.digest for m in frame.materials.values()}
        assert len(frame.materials) == 2 and len(digests) == 1
        renderer.render(frame)
        assert renderer.mtlx_programs.compile_count == 1
        programs = {label.rsplit(" ", 1)[-1] for label in renderer.stats.shading.values()}
        assert len(renderer.stats.shading) == 2 and len(programs) == 1
        # A different value is a different network (values are compiled in): two programs.
        frame = StageScene(_sphere_pair_stage([(0.5, 0.2, 0.1), (0.1, 0.2, 0.5)])).frame()
        renderer.render(frame)
        assert renderer.mtlx_programs.compile_count == 2
    finally:
        renderer.release()


def test_sparkle_over_materialx_is_the_sparkle_over_preview_surface(renderer):
    params = SparkleParams(scale=60.0, intensity=2.0)

    def with_sparkle(stage, material):
        apply_sparkle(material.GetPrim(), params)
        _bind(stage, material)
        return _render(renderer, stage, aovs=("beauty", "sparkle"))[0]

    stage = _stage(("sphere",))
    preview = with_sparkle(stage, _preview(stage, "/P", diffuseColor=(C3, Gf.Vec3f(0.2)),
                                           useSpecularWorkflow=(I, 1),
                                           specularColor=(C3, Gf.Vec3f(0.0))))
    stage = _stage(("sphere",))
    material, _ = _mtlx(stage, "/X", "ND_standard_surface_surfaceshader",
                        base_color=(C3, Gf.Vec3f(0.2)), specular=(F, 0.0))
    mtlx = with_sparkle(stage, material)
    assert "MaterialXGenGlsl program" in renderer.stats.shading["/X"]
    assert renderer.stats.sparkle_materials == 1
    assert preview["sparkle"].max() > 0.05          # there is sparkle to compare
    assert relative_l1(mtlx["sparkle"], preview["sparkle"]) <= 1e-3
    # The beauty is the MaterialX surface plus that sparkle.
    stage = _stage(("sphere",))
    material, _ = _mtlx(stage, "/X", "ND_standard_surface_surfaceshader",
                        base_color=(C3, Gf.Vec3f(0.2)), specular=(F, 0.0))
    _bind(stage, material)
    plain, _ = _render(renderer, stage, aovs=("beauty", "sparkle"))
    assert plain["sparkle"].max() == 0.0
    added = mtlx["beauty"][..., :3] - plain["beauty"][..., :3]
    assert relative_l1(added, mtlx["sparkle"]) <= 1e-3
    assert np.array_equal(mtlx["beauty"][..., 3], plain["beauty"][..., 3])


def test_unknown_nodedef_falls_back_to_the_preview_mapping_with_a_warning(renderer):
    stage = _stage(("sphere",))
    material, surface = _mtlx(stage, "/X", "ND_standard_surface_surfaceshader",
                              base_color=(C3, Gf.Vec3f(0.7, 0.1, 0.1)))
    bogus = UsdShade.Shader.Define(stage, "/X/bogus")
    bogus.SetShaderId("ND_no_such_node_float")
    surface.CreateInput("specular_roughness", F).ConnectToSource(bogus.CreateOutput("out", F))
    _bind(stage, material)
    scene = StageScene(stage)
    frame = scene.frame()
    assert frame.materials["/X"].mtlx is None
    assert any("ND_no_such_node_float" in w and "/X/bogus" in w for w in frame.warnings)
    images = renderer.render(frame)
    assert "UsdPreviewSurface mapping" in renderer.stats.shading["/X"]
    assert np.isfinite(images["beauty"]).all() and images["beauty"][..., 0].max() > 0.05
