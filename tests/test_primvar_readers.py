"""UsdPrimvarReader_* nodes feeding UsdPreviewSurface inputs (issue 15): the primvar's own
interpolation drives the input per vertex (or as one value when it is constant), and the
reader's fallback applies where the mesh lacks the primvar."""
from __future__ import annotations

import numpy as np
import pytest

import usdsparkle  # noqa: F401  (registers the schema before any other USD use)
from pxr import Sdf, Usd, UsdGeom, UsdShade

from usdsparkle.render import Renderer
from usdsparkle.scene import load_scene

pytestmark = pytest.mark.gl
SIZE = 32
_TYPES = {1: Sdf.ValueTypeNames.Float, 2: Sdf.ValueTypeNames.Float2,
          3: Sdf.ValueTypeNames.Float3, 4: Sdf.ValueTypeNames.Float4}
_ARRAYS = {1: Sdf.ValueTypeNames.FloatArray, 2: Sdf.ValueTypeNames.Float2Array,
           3: Sdf.ValueTypeNames.Color3fArray, 4: Sdf.ValueTypeNames.Float4Array,
           "int": Sdf.ValueTypeNames.IntArray}


def card_stage(reader: str, input_name: str, input_type, varname="tint", primvar=None,
               interpolation="constant", fallback=None, **surface_inputs):
    """A camera-facing 2 x 2 card (left half: points 0, 3, right half: 1, 2), its
    UsdPreviewSurface's `input_name` fed by a `reader` node reading `varname`."""
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    mesh = UsdGeom.Mesh.Define(stage, "/Card")
    mesh.CreatePointsAttr([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    if primvar is not None:
        values, width = primvar
        pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(varname, _ARRAYS[width], interpolation)
        pv.Set(values)
    cam = UsdGeom.Camera.Define(stage, "/main_cam")
    cam.AddTranslateOp().Set((0.0, 0.0, 6.0))  # the card fills about 25 of 32 pixels
    material = UsdShade.Material.Define(stage, "/M")
    surface = UsdShade.Shader.Define(stage, "/M/Surface")
    surface.CreateIdAttr("UsdPreviewSurface")
    # No specular under the headlight: the beauty is the diffuse body (and emission) alone.
    surface.CreateInput("useSpecularWorkflow", Sdf.ValueTypeNames.Int).Set(1)
    surface.CreateInput("specularColor", Sdf.ValueTypeNames.Color3f).Set((0.0, 0.0, 0.0))
    for name, value in surface_inputs.items():
        surface.CreateInput(name, Sdf.ValueTypeNames.Color3f).Set(value)
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    node = UsdShade.Shader.Define(stage, "/M/Reader")
    node.CreateIdAttr(reader)
    node.CreateInput("varname", Sdf.ValueTypeNames.String).Set(varname)
    width = int(reader[-1]) if reader[-1].isdigit() else 1
    if fallback is not None:
        node.CreateInput("fallback", _TYPES[width]).Set(fallback)
    surface.CreateInput(input_name, input_type).ConnectToSource(
        node.CreateOutput("result", _TYPES[width]))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    return stage


def render(stage):
    renderer = Renderer(SIZE, SIZE)
    try:
        scene = load_scene(stage)
        return renderer.render(scene)["beauty"], renderer.stats, scene
    finally:
        renderer.release()


def diffuse_of(rgb):
    """Radiance of a Lambert surface of albedo `rgb` facing the unit headlight."""
    return np.asarray(rgb, float) / np.pi


def test_teapot_style_display_color_reader_colours_the_surface():
    """The usd-wg Teapot's pattern: diffuseColor <- UsdPrimvarReader_float3 "displayColor",
    no fallback authored, a constant displayColor primvar."""
    green = (0.2, 0.6, 0.1)
    stage = card_stage("UsdPrimvarReader_float3", "diffuseColor", Sdf.ValueTypeNames.Color3f,
                       varname="displayColor", primvar=([green], 3))
    image, stats, _ = render(stage)
    centre = image[SIZE // 2, SIZE // 2, :3]
    assert centre == pytest.approx(diffuse_of(green), rel=0.01)
    assert stats.variant_keys[0].primvars == ()  # constant: a uniform, no vertex attribute


def test_vertex_primvar_varies_across_the_surface():
    red, blue = (0.8, 0.05, 0.05), (0.05, 0.05, 0.8)
    stage = card_stage("UsdPrimvarReader_float3", "diffuseColor", Sdf.ValueTypeNames.Color3f,
                       primvar=([red, blue, blue, red], 3), interpolation="vertex")
    image, stats, _ = render(stage)
    assert stats.variant_keys[0].primvars == ("diffuseColor",)
    row = image[SIZE // 2, :, :3]
    left, right = row[SIZE // 2 - 12], row[SIZE // 2 + 11]
    assert left[0] > 3 * left[2] and right[2] > 3 * right[0]


def test_uniform_scalar_primvar_feeds_a_scalar_input():
    """UsdPrimvarReader_float on emissiveColor (a scalar fills the colour), per face."""
    stage = card_stage("UsdPrimvarReader_float", "emissiveColor", Sdf.ValueTypeNames.Color3f,
                       primvar=([0.5], 1), interpolation="uniform",
                       diffuseColor=(0.0, 0.0, 0.0))
    image, _, _ = render(stage)
    assert image[SIZE // 2, SIZE // 2, :3] == pytest.approx([0.5] * 3, rel=1e-3)


@pytest.mark.parametrize("reader, fallback, expected", [
    ("UsdPrimvarReader_float3", (0.1, 0.7, 0.2), (0.1, 0.7, 0.2)),
    ("UsdPrimvarReader_float4", (0.3, 0.2, 0.9, 0.5), (0.3, 0.2, 0.9)),
    ("UsdPrimvarReader_float2", (0.6, 0.4), (0.6, 0.4, 0.0)),
    ("UsdPrimvarReader_float", 0.45, (0.45, 0.45, 0.45)),
    ("UsdPrimvarReader_int", None, (0.0, 0.0, 0.0)),  # the spec's fallback: 0
])
def test_missing_primvar_gives_the_readers_fallback(reader, fallback, expected):
    stage = card_stage(reader, "diffuseColor", Sdf.ValueTypeNames.Color3f,
                       varname="notThere", fallback=fallback)
    image, _, scene = render(stage)
    assert scene.materials["/M"].inputs["diffuseColor"] == pytest.approx(expected)
    assert image[SIZE // 2, SIZE // 2, :3] == pytest.approx(diffuse_of(expected), abs=1e-4)


def test_int_primvar_reader_on_a_scalar_input():
    """UsdPrimvarReader_int feeding opacity through faceVarying values: a blended draw."""
    stage = card_stage("UsdPrimvarReader_int", "opacity", Sdf.ValueTypeNames.Float,
                       primvar=([0, 1, 1, 0], "int"), interpolation="faceVarying",
                       diffuseColor=(0.5, 0.5, 0.5))
    image, stats, _ = render(stage)
    assert stats.variant_keys[0].primvars == ("opacity",)
    alpha = image[SIZE // 2, :, 3]
    assert alpha[SIZE // 2 + 11] > 0.8 and alpha[SIZE // 2 - 12] < 0.2  # right opaque, left clear


def test_uber_program_reads_primvars_too():
    red, blue = (0.8, 0.05, 0.05), (0.05, 0.05, 0.8)
    stage = card_stage("UsdPrimvarReader_float3", "diffuseColor", Sdf.ValueTypeNames.Color3f,
                       primvar=([red, blue, blue, red], 3), interpolation="vertex")
    scene = load_scene(stage)
    special, uber = Renderer(SIZE, SIZE), Renderer(SIZE, SIZE, uber=True)
    try:
        a = special.render(scene)["beauty"]
        b = uber.render(scene)["beauty"]
    finally:
        special.release()
        uber.release()
    np.testing.assert_allclose(a, b, atol=1e-5)


def two_face_card(input_name, input_type, values, reader="UsdPrimvarReader_float",
                  **inputs):
    """Two camera-facing quads side by side (face 0 left, face 1 right) whose
    UsdPreviewSurface `input_name` reads a per-face ("uniform") primvar `values`; the other
    `inputs` are authored as constants (value, type)."""
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    mesh = UsdGeom.Mesh.Define(stage, "/Card")
    mesh.CreatePointsAttr([(-1, -1, 0), (0, -1, 0), (1, -1, 0), (1, 1, 0), (0, 1, 0),
                           (-1, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([4, 4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 4, 5, 1, 2, 3, 4])
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    kind = _ARRAYS["int"] if reader.endswith("_int") else _ARRAYS[1]
    UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("perFace", kind, UsdGeom.Tokens.uniform).Set(values)
    UsdGeom.Camera.Define(stage, "/main_cam").AddTranslateOp().Set((0.0, 0.0, 6.0))
    material = UsdShade.Material.Define(stage, "/M")
    surface = UsdShade.Shader.Define(stage, "/M/Surface")
    surface.CreateIdAttr("UsdPreviewSurface")
    for name, (value, kind) in inputs.items():
        surface.CreateInput(name, kind).Set(value)
    material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
    node = UsdShade.Shader.Define(stage, "/M/Reader")
    node.CreateIdAttr(reader)
    node.CreateInput("varname", Sdf.ValueTypeNames.String).Set("perFace")
    out_type = Sdf.ValueTypeNames.Int if reader.endswith("_int") else Sdf.ValueTypeNames.Float
    surface.CreateInput(input_name, input_type).ConnectToSource(node.CreateOutput("result",
                                                                                  out_type))
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
    return stage


LEFT, RIGHT = (SIZE // 2, SIZE // 2 - 6), (SIZE // 2, SIZE // 2 + 5)  # face centres (row, col)
BLACK_METAL_WORKFLOW = {"diffuseColor": ((0.0, 0.0, 0.0), Sdf.ValueTypeNames.Color3f)}


def test_per_face_ior_gives_each_face_its_own_reflectance():
    """ior read per face: each face equals the same card with that ior authored as a
    constant (the metallic workflow's F0 = ((1 - ior) / (1 + ior))^2; ior 1 reflects
    nothing, so with a black diffuse that face is black)."""
    image, stats, _ = render(two_face_card("ior", Sdf.ValueTypeNames.Float, [1.0, 2.0],
                                           **BLACK_METAL_WORKFLOW))
    assert stats.variant_keys[0].primvars == ("ior",)
    for (row, col), ior in ((LEFT, 1.0), (RIGHT, 2.0)):
        constant = dict(BLACK_METAL_WORKFLOW, ior=(ior, Sdf.ValueTypeNames.Float))
        expected, _, _ = render(two_face_card("opacity", Sdf.ValueTypeNames.Float, [1.0, 1.0],
                                              **constant))
        assert image[row, col, :3] == pytest.approx(expected[row, col, :3], abs=1e-5)
    assert np.all(image[LEFT][:3] < 1e-6)
    assert image[RIGHT][0] > 1e-3  # F0 = 1/9 under the headlight


def test_per_face_opacity_threshold_cuts_out_only_where_opacity_is_below_it():
    """opacity 0.4 everywhere, opacityThreshold 0.6 on the left face and 0.2 on the right:
    the left face is cut away, the right one drawn fully present (masked, not blended)."""
    image, stats, _ = render(two_face_card(
        "opacityThreshold", Sdf.ValueTypeNames.Float, [0.6, 0.2],
        opacity=(0.4, Sdf.ValueTypeNames.Float)))
    assert stats.variant_keys[0].primvars == ("opacityThreshold",)
    assert image[LEFT][3] == 0.0
    assert image[RIGHT][3] == pytest.approx(1.0)


def test_varying_primvar_on_use_specular_workflow_takes_its_first_value_with_a_warning():
    image, _, scene = render(two_face_card(
        "useSpecularWorkflow", Sdf.ValueTypeNames.Int, [1, 0], reader="UsdPrimvarReader_int",
        specularColor=((0.0, 0.0, 0.0), Sdf.ValueTypeNames.Color3f),
        diffuseColor=((0.5, 0.5, 0.5), Sdf.ValueTypeNames.Color3f)))
    assert any("useSpecularWorkflow" in w and "first value" in w for w in scene.warnings)
    # The first value, 1: the specular workflow with specularColor 0 everywhere, both faces
    # the diffuse alone.
    for row, col in (LEFT, RIGHT):
        assert image[row, col, :3] == pytest.approx(diffuse_of((0.5, 0.5, 0.5)), rel=0.01)


def test_nan_primvar_values_read_as_zero_with_a_warning():
    """A NaN in a per-face ior (and in a vertex colour) never reaches a pixel: it reads 0,
    said by the loader, so validate reports it too."""
    from pxr import UsdValidation
    from usdsparkle.validation.render_rules import check_render_readiness
    stage = two_face_card("ior", Sdf.ValueTypeNames.Float, [float("nan"), 2.0],
                          **BLACK_METAL_WORKFLOW)
    image, _, scene = render(stage)
    assert np.isfinite(image).all()
    assert any("NaN or infinite" in w and "'perFace'" in w for w in scene.warnings)
    found = check_render_readiness(stage, UsdValidation.ValidationTimeRange())
    assert any("NaN or infinite" in str(p) for p in found)
    red = (0.8, 0.05, 0.05)
    stage = card_stage("UsdPrimvarReader_float3", "diffuseColor", Sdf.ValueTypeNames.Color3f,
                       primvar=([red, (float("nan"), 0.0, 0.0), red, red], 3),
                       interpolation="vertex")
    image, _, scene = render(stage)
    assert np.isfinite(image).all()
    assert any("NaN or infinite" in w for w in scene.warnings)
