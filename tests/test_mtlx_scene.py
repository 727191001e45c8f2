"""MaterialX scene loading: .mtlx references composed in memory (UsdMtlx's form), MaterialX
networks in UsdShade form mapped onto the renderer's inputs, unreadable .mtlx files a warning
with file and line and a fallback."""
from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade

from usdsparkle.scene import StageScene

MTLX_TEST = Path(__file__).resolve().parents[2] / "shared/assets/usd-wg/test_assets/MaterialXTest"

STANDARD_SURFACE = """<?xml version="1.0"?>
<materialx version="1.39" colorspace="lin_rec709">
  <image name="albedo" type="color3">
    <input name="file" type="filename" value="albedo.png" colorspace="srgb_texture" />
  </image>
  <standard_surface name="SR_red" type="surfaceshader">
    <input name="base" type="float" value="0.5" />
    <input name="base_color" type="color3" value="0.8, 0.1, 0.1" />
    <input name="specular_roughness" type="float" value="0.35" />
    <input name="metalness" type="float" value="0" />
  </standard_surface>
  <surfacematerial name="Red" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR_red" />
  </surfacematerial>
  <standard_surface name="SR_tex" type="surfaceshader">
    <input name="base_color" type="color3" nodename="albedo" />
  </standard_surface>
  <surfacematerial name="Textured" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR_tex" />
  </surfacematerial>
</materialx>
"""

BROKEN = """<?xml version="1.0"?>
<materialx version="1.39">
  <standard_surface name="SR" type="surfaceshader">
    <input name="base" type="float" value="1"
</materialx>
"""


def _stage_file(folder: Path, mtlx_name: str, material: str) -> Path:
    """A sphere bound to </MaterialX/Materials/<material>> of a referenced .mtlx."""
    stage = Usd.Stage.CreateNew(str(folder / "scene.usda"))
    scope = stage.DefinePrim("/MaterialX", "Scope")
    scope.GetReferences().AddReference(f"./{mtlx_name}", "/MaterialX")
    sphere = UsdGeom.Sphere.Define(stage, "/World/ball")
    UsdShade.MaterialBindingAPI.Apply(sphere.GetPrim()).GetDirectBindingRel().SetTargets(
        [Sdf.Path(f"/MaterialX/Materials/{material}")])
    stage.GetRootLayer().Save()
    return folder / "scene.usda"


def _digest(folder: Path) -> dict[str, str]:
    return {p.name: hashlib.sha1(p.read_bytes()).hexdigest() for p in folder.iterdir()
            if p.is_file()}


def _write_png(path: Path, rgb) -> None:
    import OpenImageIO as oiio
    pixels = np.zeros((4, 4, 3), np.uint8)
    pixels[...] = rgb
    spec = oiio.ImageSpec(4, 4, 3, oiio.UINT8)
    out = oiio.ImageOutput.create(str(path))
    out.open(str(path), spec)
    out.write_image(pixels)
    out.close()


def test_referenced_mtlx_materials_compose_and_bind(tmp_path):
    (tmp_path / "looks.mtlx").write_text(STANDARD_SURFACE)
    _write_png(tmp_path / "albedo.png", (200, 40, 40))
    scene_file = _stage_file(tmp_path, "looks.mtlx", "Red")
    before = _digest(tmp_path)
    stage_scene = StageScene(scene_file)
    frame = stage_scene.frame()
    assert list(frame.materials) == ["/MaterialX/Materials/Red"]
    red = frame.materials["/MaterialX/Materials/Red"]
    assert red.shading == "MaterialX ND_standard_surface_surfaceshader"
    assert red.mtlx_shader == "/MaterialX/Materials/Red/SR_red"
    assert red.inputs["diffuseColor"] == pytest.approx((0.4, 0.05, 0.05), abs=1e-6)
    assert red.inputs["roughness"] == pytest.approx(0.35, abs=1e-6)
    assert not any("composition error" in w for w in stage_scene.warnings)
    # The user's files are untouched and no layer of theirs is dirty.
    assert _digest(tmp_path) == before
    assert not stage_scene.stage.GetRootLayer().dirty
    stage = stage_scene.stage
    textured = UsdShade.Material(stage.GetPrimAtPath("/MaterialX/Materials/Textured"))
    shader, _, _ = textured.ComputeSurfaceSource("mtlx")
    assert shader.GetShaderId() == "ND_standard_surface_surfaceshader"
    image = stage.GetPrimAtPath("/MaterialX/Materials/Textured/albedo")
    assert UsdShade.Shader(image).GetShaderId() == "ND_image_color3"
    file_attr = image.GetAttribute("inputs:file")
    assert Path(file_attr.Get().path) == tmp_path / "albedo.png"
    assert file_attr.GetMetadata("colorSpace") == "srgb_texture"


def test_a_second_scene_on_the_same_stage_reuses_the_composed_documents(tmp_path):
    (tmp_path / "looks.mtlx").write_text(STANDARD_SURFACE)
    stage = Usd.Stage.Open(str(_stage_file(tmp_path, "looks.mtlx", "Red")))
    first = StageScene(stage)
    second = StageScene(stage)
    assert first.mtlx.layers.keys() == second.mtlx.layers.keys()
    assert list(first.mtlx.layers.values()) == list(second.mtlx.layers.values())
    refs = stage.GetSessionLayer().GetPrimAtPath("/MaterialX").referenceList
    assert len(refs.GetAddedOrExplicitItems()) == 1
    assert "/MaterialX/Materials/Red" in second.frame().materials


def test_mtlx_image_node_becomes_a_texture(tmp_path):
    (tmp_path / "looks.mtlx").write_text(STANDARD_SURFACE)
    _write_png(tmp_path / "albedo.png", (200, 40, 40))
    frame = StageScene(_stage_file(tmp_path, "looks.mtlx", "Textured")).frame()
    data = frame.materials["/MaterialX/Materials/Textured"]
    ref = data.textures["diffuseColor"]
    assert Path(ref.file) == tmp_path / "albedo.png"
    assert ref.color_space == "sRGB"
    assert ref.uv_set == "st"
    assert ref.scale[:3] == pytest.approx((1.0, 1.0, 1.0))  # standard_surface base = 1


MATRIX_INPUT = """<?xml version="1.0"?>
<materialx version="1.39">
  <transformmatrix name="turn" type="vector3">
    <input name="in" type="vector3" value="0, 0, 1" />
    <input name="mat" type="matrix33" value="0, 1, 0, -1, 0, 0, 0, 0, 1" />
  </transformmatrix>
  <standard_surface name="SR" type="surfaceshader">
    <input name="normal" type="vector3" nodename="turn" />
  </standard_surface>
  <surfacematerial name="Turned" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR" />
  </surfacematerial>
</materialx>
"""


def test_a_matrix_input_composes_and_goes_back_into_the_network(tmp_path):
    """MaterialX's Matrix33 is indexed [row, column] and Gf iterates a matrix by rows: both
    conversions keep the 9 values in row-major order (they used to raise TypeError)."""
    (tmp_path / "turned.mtlx").write_text(MATRIX_INPUT)
    stage_scene = StageScene(_stage_file(tmp_path, "turned.mtlx", "Turned"))
    attr = stage_scene.stage.GetAttributeAtPath("/MaterialX/Materials/Turned/turn.inputs:mat")
    assert attr.Get() == Gf.Matrix3d(0, 1, 0, -1, 0, 0, 0, 0, 1)
    data = stage_scene.frame().materials["/MaterialX/Materials/Turned"]
    assert data.shading == "MaterialX ND_standard_surface_surfaceshader"
    assert 'value="0, 1, 0, -1, 0, 0, 0, 0, 1"' in data.mtlx.document.replace(".0", "")


def test_broken_mtlx_is_a_warning_with_file_and_line_and_falls_back(tmp_path):
    (tmp_path / "broken.mtlx").write_text(BROKEN)
    stage_scene = StageScene(_stage_file(tmp_path, "broken.mtlx", "Red"))
    frame = stage_scene.frame()
    expected = f"{tmp_path / 'broken.mtlx'}:5"
    assert any(expected in w for w in stage_scene.mtlx.warnings), stage_scene.mtlx.warnings
    assert any(expected in w for w in stage_scene.warnings)
    assert frame.materials == {}          # the binding targets nothing: displayColor
    assert frame.meshes and frame.meshes[0].material_path is None


def test_a_broken_xincluded_mtlx_is_named_with_its_own_line(tmp_path):
    """MaterialX writes xi:include without an xmlns declaration: the line of a parse error is
    found without namespace processing, in the file the error is in (here the included one)."""
    (tmp_path / "broken.mtlx").write_text(BROKEN)
    (tmp_path / "looks.mtlx").write_text(STANDARD_SURFACE.replace(
        '<materialx version="1.39" colorspace="lin_rec709">',
        '<materialx version="1.39" colorspace="lin_rec709">\n  <xi:include href="broken.mtlx" />'))
    stage_scene = StageScene(_stage_file(tmp_path, "looks.mtlx", "Red"))
    expected = f"{tmp_path / 'broken.mtlx'}:5: not a valid MaterialX document (not well-formed"
    assert any(expected in w for w in stage_scene.mtlx.warnings), stage_scene.mtlx.warnings


def test_usdshade_network_of_the_usdpreviewsurface_node(tmp_path):
    """A MaterialX network authored in UsdShade form (no .mtlx file), mtlx surface output."""
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.Sphere.Define(stage, "/ball")
    material = UsdShade.Material.Define(stage, "/M")
    shader = UsdShade.Shader.Define(stage, "/M/ups")
    shader.SetShaderId("ND_UsdPreviewSurface_surfaceshader")
    shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set((0.2, 0.5, 0.7))
    shader.CreateInput("roughness", Sdf.ValueTypeNames.Float).Set(0.6)
    material.CreateSurfaceOutput("mtlx").ConnectToSource(shader.ConnectableAPI(), "out")
    UsdShade.MaterialBindingAPI.Apply(stage.GetPrimAtPath("/ball")).Bind(material)
    data = StageScene(stage).frame().materials["/M"]
    assert data.shading == "MaterialX ND_UsdPreviewSurface_surfaceshader"
    assert data.inputs["diffuseColor"] == pytest.approx((0.2, 0.5, 0.7), abs=1e-6)
    assert data.inputs["roughness"] == pytest.approx(0.6, abs=1e-6)
    assert data.inputs["metallic"] == 0.0  # the nodedef's default


needs_mtlx_test = pytest.mark.skipif(not MTLX_TEST.is_dir(),
                                     reason=f"shared MaterialXTest assets not found at {MTLX_TEST}")


@needs_mtlx_test
def test_materialxtest_teapot_variants_bind_their_materials():
    path = MTLX_TEST / "basicTextured.usda"
    stage = Usd.Stage.Open(str(path))
    stage_scene = StageScene(stage)
    frame = stage_scene.frame()
    assert set(frame.materials) == {"/MaterialX/Materials/Tiled_Brass"}
    brass = frame.materials["/MaterialX/Materials/Tiled_Brass"]
    assert brass.inputs["metallic"] == 1.0
    assert "roughness" in brass.textures
    with Usd.EditContext(stage, stage.GetSessionLayer()):
        variants = stage.GetPrimAtPath("/Teapot").GetVariantSet("materialvariants")
        variants.SetVariantSelection("Plastic")
    plastic = StageScene(stage).frame().materials["/MaterialX/Materials/USD_Plastic"]
    assert plastic.inputs["diffuseColor"] == pytest.approx((0.10470402, 0.24188282, 0.818),
                                                           abs=1e-6)
    # Only the session layer was edited (here and by the loader); the asset's layers are clean.
    assert not any(layer.dirty for layer in stage.GetLayerStack(includeSessionLayers=False))


@pytest.mark.gl
def test_render_cli_says_which_shading_each_material_used(tmp_path, cli_runner):
    from usdsparkle_cli.main import cli
    (tmp_path / "looks.mtlx").write_text(STANDARD_SURFACE)
    _write_png(tmp_path / "albedo.png", (200, 40, 40))
    scene_file = _stage_file(tmp_path, "looks.mtlx", "Red")
    out = tmp_path / "out.png"
    result = cli_runner.invoke(cli, ["render", str(scene_file), "-o", str(out),
                                     "--resolution", "32x24"])
    assert result.exit_code == 0, result.output
    # By default one summary line; the per-material line only with --verbose (QA F8).
    assert [ln for ln in result.output.splitlines() if ln.startswith("shading:")] == [
        "shading: 1 material: 1 MaterialX"]
    assert not [ln for ln in result.output.splitlines() if ln.startswith("material ")]
    assert out.is_file()
    result = cli_runner.invoke(cli, ["render", str(scene_file), "-o", str(out),
                                     "--resolution", "32x24", "--verbose"])
    assert result.exit_code == 0, result.output
    lines = [ln for ln in result.output.splitlines() if ln.startswith("material ")]
    assert lines == [lines[0]] and "/MaterialX/Materials/Red: MaterialX" in lines[0]


def test_shading_summary_counts_kinds_and_names_the_fallbacks():
    """`render`'s shading report (QA F8): one summary line; each fallback kind lists its
    materials (at most SHADING_LISTED, then a count); every material is counted once, from
    the first frame that drew it."""
    from types import SimpleNamespace

    from usdsparkle_cli.render import SHADING_LISTED, shading_lines
    mapping = "MaterialX ND_x (/M/s), through its UsdPreviewSurface mapping"
    frames = [SimpleNamespace(shading=tuple((f"/P{i}", "UsdPreviewSurface") for i in range(30))
                              + (("/X", "MaterialX ND_x (/X/s), MaterialXGenGlsl program ab"),
                                 ("/D", "displayColor"))),
              SimpleNamespace(shading=tuple((f"/F{i}", mapping) for i in range(12))
                              + (("/D", "displayColor"),))]
    lines = shading_lines(frames, verbose=False)
    assert lines[0] == ("shading: 44 materials: 30 UsdPreviewSurface, 1 MaterialX, "
                        "1 displayColor, 12 MaterialX through its UsdPreviewSurface mapping")
    assert lines[1] == "shading: fell back to displayColor: /D"
    listed = ", ".join(f"/F{i}" for i in range(SHADING_LISTED))
    assert lines[2] == (f"shading: fell back to MaterialX through its UsdPreviewSurface "
                        f"mapping: {listed} and {12 - SHADING_LISTED} more (--verbose lists "
                        f"every material)")
    assert len(lines) == 3
    verbose = shading_lines(frames, verbose=True)
    assert verbose[0] == lines[0] and len(verbose) == 1 + 44
    assert "material /X: MaterialX ND_x (/X/s), MaterialXGenGlsl program ab" in verbose
    assert shading_lines([], verbose=False) == []


def test_no_raw_usd_warning_reaches_stderr_and_other_composition_problems_are_said_once(
        tmp_path, capfd):
    """USD prints composition warnings to stderr itself; the loader catches them (QA F6): the
    .mtlx arcs it composes are not mentioned, any other problem is one loader warning."""
    (tmp_path / "looks.mtlx").write_text(STANDARD_SURFACE)
    _write_png(tmp_path / "albedo.png", (200, 40, 40))
    scene_file = _stage_file(tmp_path, "looks.mtlx", "Red")
    layer = Sdf.Layer.FindOrOpen(str(scene_file))
    layer.GetPrimAtPath("/World").referenceList.Prepend(Sdf.Reference("./nowhere.usda"))
    layer.Save()
    capfd.readouterr()
    scene = StageScene(str(scene_file))
    scene.frame()
    err = capfd.readouterr().err
    assert "Warning: in" not in err and "_ReportErrors" not in err, err
    about = [w for w in scene.warnings if "nowhere.usda" in w]
    assert len(about) == 1 and about[0].startswith("composition error:"), scene.warnings
    assert not [w for w in scene.warnings if "looks.mtlx" in w], scene.warnings


@pytest.mark.gl
def test_render_reports_a_broken_mtlx_once(tmp_path, cli_runner):
    from usdsparkle_cli.main import cli
    (tmp_path / "broken.mtlx").write_text(BROKEN)
    scene_file = _stage_file(tmp_path, "broken.mtlx", "Red")
    result = cli_runner.invoke(cli, ["render", str(scene_file), "-o", str(tmp_path / "x.png"),
                                     "--resolution", "16x12"])
    assert result.exit_code == 0, result.output
    assert result.output.count("not a valid MaterialX document") == 1, result.output
