"""MaterialX looks, materialassigns, collections and variantsets in a referenced .mtlx, mapped
as UsdMtlx maps them (`@x.mtlx@</ModelRoot>`, variant set LookVariant), so the bindings
resolve and the chosen look decides which material each prim gets."""
from __future__ import annotations

import pytest

from usdsparkle.scene import StageScene

LOOKS = """<?xml version="1.0"?>
<materialx version="1.39">
  <standard_surface name="SR_red" type="surfaceshader">
    <input name="base_color" type="color3" value="0.8, 0.1, 0.1"/>
  </standard_surface>
  <surfacematerial name="M_red" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR_red"/>
  </surfacematerial>
  <standard_surface name="SR_blue" type="surfaceshader">
    <input name="base_color" type="color3" value="0.1, 0.1, 0.8"/>
  </standard_surface>
  <surfacematerial name="M_blue" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR_blue"/>
  </surfacematerial>
  <variantset name="tint">
    <variant name="green">
      <input name="base_color" type="color3" value="0.1, 0.7, 0.1"/>
    </variant>
  </variantset>
  <collection name="left" includegeom="/Geometry/a"/>
  <collection name="both" includecollection="left" includegeom="/Geometry/b"/>
  <look name="day">
    <materialassign name="ma_a" material="M_red" collection="left"/>
    <materialassign name="ma_b" material="M_blue" geom="/Geometry/b"/>
  </look>
  <look name="night">
    <materialassign name="ma_a" material="M_blue" geom="/Geometry/a"/>
    <materialassign name="ma_b" material="M_red" geom="/Geometry/b">
      <variantassign variantset="tint" variant="green"/>
    </materialassign>
  </look>
  <look name="dusk" inherit="day">
    <materialassign name="ma_all" material="M_red" collection="both">
      <variantassign variantset="tint" variant="green"/>
    </materialassign>
  </look>
</materialx>
"""

SCENE = """#usda 1.0
def Xform "Asset" (
    references = @./looks.mtlx@</ModelRoot>
    variants = {
        string LookVariant = "%s"
    }
)
{
    def Xform "Geometry"
    {
        def Sphere "a" {}
        def Sphere "b" {}
    }
}
"""

RED, BLUE, GREEN = (0.8, 0.1, 0.1), (0.1, 0.1, 0.8), (0.1, 0.7, 0.1)


def _materials(tmp_path, look: str) -> tuple[dict, StageScene]:
    (tmp_path / "looks.mtlx").write_text(LOOKS)
    scene_file = tmp_path / "scene.usda"
    scene_file.write_text(SCENE % look)
    before = scene_file.read_bytes(), (tmp_path / "looks.mtlx").read_bytes()
    scene = StageScene(str(scene_file))
    frame = scene.frame()
    assert (scene_file.read_bytes(), (tmp_path / "looks.mtlx").read_bytes()) == before
    colours = {}
    for mesh in frame.meshes:
        material = frame.materials[mesh.material_path]
        assert material.shading == "MaterialX ND_standard_surface_surfaceshader"
        colours[mesh.prim_path.rsplit("/", 1)[-1]] = (
            mesh.material_path, tuple(round(c, 6) for c in material.inputs["diffuseColor"]))
    return colours, scene


@pytest.mark.parametrize("look, a, b", [
    ("day", ("/Asset/Materials/ma_a", RED), ("/Asset/Materials/ma_b", BLUE)),
    ("night", ("/Asset/Materials/ma_a", BLUE), ("/Asset/Materials/ma_b", GREEN)),
])
def test_the_selected_look_binds_its_materials_through_collections(tmp_path, look, a, b):
    colours, scene = _materials(tmp_path, look)
    expected = {"a": (a[0], pytest.approx(a[1], abs=1e-6)),
                "b": (b[0], pytest.approx(b[1], abs=1e-6))}
    assert colours == expected
    assert not [w for w in scene.warnings if "looks.mtlx" in w or "ModelRoot" in w]


def test_an_inherited_look_keeps_its_own_bindings_strongest(tmp_path):
    """dusk inherits day's assignments and adds ma_all (collection `both`, which includes the
    collection `left`): its own binding comes first in property order, as UsdMtlx orders
    them, so both spheres resolve to the green variant of M_red."""
    colours, scene = _materials(tmp_path, "dusk")
    green = ("/Asset/Materials/ma_all", pytest.approx(GREEN, abs=1e-6))
    assert colours == {"a": green, "b": green}
    # day's assignments came along through the inherit
    assert scene.stage.GetPrimAtPath("/Asset/Materials/ma_b")
    assert not scene.warnings


def test_no_look_selected_binds_nothing(tmp_path):
    (tmp_path / "looks.mtlx").write_text(LOOKS)
    scene_file = tmp_path / "scene.usda"
    scene_file.write_text(SCENE.replace('    variants = {\n        string LookVariant = "%s"\n'
                                        '    }\n', ""))
    scene = StageScene(str(scene_file))
    frame = scene.frame()
    assert [m.material_path for m in frame.meshes] == [None, None]
    # The looks are there to choose from, none chosen (UsdMtlx clears the selection).
    looks = scene.stage.GetPrimAtPath("/Asset").GetVariantSet("LookVariant")
    assert sorted(looks.GetVariantNames()) == ["day", "dusk", "night"]
    assert looks.GetVariantSelection() == ""
