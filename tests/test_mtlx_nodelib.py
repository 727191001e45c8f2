"""The sparkle as a MaterialX node library: built from the project's sources and current,
inputs as the schema's, the example document generates and compiles as a host would, and a
plane drawn with it shows the same sparkle as usdsparkle's own render."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from pxr import Gf, Sdf, Usd, UsdGeom, UsdLux, UsdShade

from usdsparkle.mtlx import nodelib_build
from usdsparkle.mtlx.library import nodelib_dir, standard_library
from usdsparkle.core.params import PARAMETERS

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "docs/examples/sparkle_over_standard_surface.mtlx"


def test_committed_node_library_is_what_the_build_writes():
    assert nodelib_build.stale_files() == [], (
        "the shaders or core/params.py changed: run python -m usdsparkle.mtlx.nodelib_build and "
        "commit usdsparkle/mtlx/nodelib")


def test_nodedef_inputs_are_the_schema_inputs_with_the_same_defaults():
    nd = standard_library().getNodeDef("ND_usdsparkle_sparkle_bsdf")
    assert nd and nd.getNodeString() == "usdsparkle_sparkle"
    assert [o.getType() for o in nd.getActiveOutputs()] == ["BSDF"]
    specs = {s.name: s for s in PARAMETERS}
    inputs = nd.getActiveInputs()
    assert len(inputs) >= 15
    for port in inputs:
        spec = specs[port.getName()]          # every input is a schema input
        value = port.getValue()
        expected = spec.default
        if spec.usd_type == "color3f":
            assert tuple(value.asTuple()) == pytest.approx(expected)
        else:
            assert value == pytest.approx(expected), port.getName()
    names = {p.getName() for p in inputs}
    left_out = {s.name for s in PARAMETERS} - names
    assert left_out == {s.name for s in PARAMETERS if nodelib_build.node_excluded(s)}
    assert {s.usd_type for s in PARAMETERS if s.name in names} <= {"float", "int", "color3f"}


def test_plugin_path_materialx_prints_the_library_folder(cli_runner):
    from usdsparkle_cli.main import cli
    result = cli_runner.invoke(cli, ["plugin-path", "--materialx"])
    assert result.exit_code == 0, result.output
    folder = Path(result.output.strip())
    assert folder == nodelib_dir() and (folder / "usdsparkle_defs.mtlx").is_file()


@pytest.mark.gl
def test_example_document_generates_and_compiles_as_a_host_would():
    """Stock MaterialX setup (its own libraries, this library folder, its point light)."""
    import MaterialX as mx
    from MaterialX import PyMaterialXGenGlsl as mx_glsl
    from MaterialX import PyMaterialXGenShader as mx_gen
    from usdsparkle.render.context import gl_context

    lib = mx.createDocument()
    mx.loadLibraries(mx.getDefaultDataLibraryFolders(), mx.getDefaultDataSearchPath(), lib)
    mx.loadLibraries([str(nodelib_dir())], mx.FileSearchPath(), lib)
    doc = mx.createDocument()
    mx.readFromXmlFile(doc, str(EXAMPLE))
    doc.setDataLibrary(lib)
    valid, message = doc.validate()
    assert valid, message
    gen = mx_glsl.GlslShaderGenerator.create()
    context = mx_gen.GenContext(gen)
    context.registerSourceCodeSearchPath(mx.getDefaultDataSearchPath())
    context.registerSourceCodeSearchPath(mx.FilePath(str(nodelib_dir())))
    mx_gen.HwShaderGenerator.bindLightShader(lib.getNodeDef("ND_point_light"), 1, context)
    shader = gen.generate("SparkleOverStandardSurface", doc.getMaterialNodes()[0], context)
    pixel = shader.getSourceCode(mx_gen.PIXEL_STAGE)
    assert "usdsparkle_sparkle_bsdf(" in pixel and "sparkleIntensity(" in pixel
    program = gl_context().program(vertex_shader=shader.getSourceCode(mx_gen.VERTEX_STAGE),
                                   fragment_shader=pixel)
    program.release()


def _plane_stage(material_setup) -> Usd.Stage:
    stage = Usd.Stage.CreateInMemory()
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    mesh = UsdGeom.Mesh.Define(stage, "/World/plane")
    mesh.CreatePointsAttr([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0)])
    mesh.CreateFaceVertexCountsAttr([4])
    mesh.CreateFaceVertexIndicesAttr([0, 1, 2, 3])
    cam = UsdGeom.Camera.Define(stage, "/World/main_cam")
    cam.AddTranslateOp().Set(Gf.Vec3d(0, 0, 2.5))
    cam.CreateFocalLengthAttr(35.0)
    light = UsdLux.SphereLight.Define(stage, "/World/key")
    light.CreateRadiusAttr(0.05)
    light.CreateIntensityAttr(2000.0)
    light.AddTranslateOp().Set(Gf.Vec3d(0.3, 0.2, 2.0))
    material_path = material_setup(stage)  # (bound by path: a .mtlx composes only on load)
    UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).GetDirectBindingRel().SetTargets(
        [material_path])
    return stage


@pytest.mark.gl
def test_plane_with_the_example_matches_usdsparkles_own_sparkle():
    """The sparkle the example's node adds (its beauty minus the same document with the
    flakes' intensity 0) against usdsparkle's sparkle AOV of the equivalent USD material."""
    from usdsparkle.material import apply_sparkle
    from usdsparkle.core.params import SparkleParams
    from usdsparkle.render.renderer import Renderer
    from usdsparkle.scene import StageScene

    def example(stage):
        stage.DefinePrim("/MaterialX").GetReferences().AddReference(str(EXAMPLE), "/MaterialX")
        return Sdf.Path("/MaterialX/Materials/SparkleOverStandardSurface")

    # The node's values (example document) and its paper quality, in SparkleMaterialAPI form.
    params = SparkleParams(scale=75.0, roughness_x=0.5, roughness_y=0.5, color=(1.0, 0.85, 0.7),
                           intensity=1.0, quality="paper", method="multigrid")

    def own(stage):
        material = UsdShade.Material.Define(stage, "/M")
        shader = UsdShade.Shader.Define(stage, "/M/ps")
        shader.CreateIdAttr("UsdPreviewSurface")
        shader.CreateInput("diffuseColor", Sdf.ValueTypeNames.Color3f).Set(Gf.Vec3f(0.0))
        material.CreateSurfaceOutput().ConnectToSource(shader.ConnectableAPI(), "surface")
        apply_sparkle(material.GetPrim(), params)
        return material.GetPath()

    renderer = Renderer(96, 72)
    try:
        expected = renderer.render(StageScene(_plane_stage(own)).frame(), aovs=("sparkle",))
        stage = _plane_stage(example)
        scene = StageScene(stage)
        with_flakes = renderer.render(scene.frame())["beauty"]
        assert "MaterialXGenGlsl program" in renderer.stats.shading[
            "/MaterialX/Materials/SparkleOverStandardSurface"], renderer.stats.shading
        # (edited in the session layer, where the composed document lives)
        with Usd.EditContext(stage, stage.GetSessionLayer()):
            stage.GetPrimAtPath("/MaterialX/Materials/SparkleOverStandardSurface/flakes") \
                .GetAttribute("inputs:intensity").Set(0.0)
        without = renderer.render(scene.frame())["beauty"]
    finally:
        renderer.release()
    sparkle = with_flakes[..., :3] - without[..., :3]
    reference = expected["sparkle"]
    assert reference.max() > 0.1                       # the highlight has flakes
    error = float(np.abs(sparkle - reference).sum() / np.abs(reference).sum())
    print(f"sparkle AOV relative L1 {error:.2e}")
    assert error <= 1e-2, error
