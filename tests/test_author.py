"""`usdsparkle author`: create, edit, bind, refuse bad input without touching the file."""
import os

import pytest
from pxr import Sdf, Usd, UsdGeom, UsdShade

from usdsparkle.material import read_sparkle_params
from usdsparkle_cli.main import cli


def _scene(path):
    stage = Usd.Stage.CreateNew(str(path))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    UsdGeom.Sphere.Define(stage, "/World/Ball")
    UsdShade.Material.Define(stage, "/Looks/Existing")
    stage.GetRootLayer().Save()
    return path


def test_create_new_file_with_values_and_binding(cli_runner, tmp_path):
    target = tmp_path / "new.usda"
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Glitter", "--create",
                                "--set", "scale=80", "--set", "roughnessX=0.3",
                                "--set", "color=1,0.9,0.8"])
    assert r.exit_code == 0, r.output
    stage = Usd.Stage.Open(str(target))
    p = read_sparkle_params(stage.GetPrimAtPath("/Looks/Glitter"))
    assert p.scale == 80 and p.roughness_x == pytest.approx(0.3)
    assert p.color == pytest.approx((1, 0.9, 0.8))
    assert UsdGeom.GetStageMetersPerUnit(stage) == 1.0
    assert not list(tmp_path.glob(".*tmp*")), "temporary file left behind"


def test_edit_existing_material_and_bind(cli_runner, tmp_path):
    target = _scene(tmp_path / "scene.usda")
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Existing",
                                "--bind", "/World/Ball", "--set", "seedCount=6"])
    assert r.exit_code == 0, r.output
    stage = Usd.Stage.Open(str(target))
    ball = stage.GetPrimAtPath("/World/Ball")
    bound, _ = UsdShade.MaterialBindingAPI(ball).ComputeBoundMaterial()
    assert bound.GetPath() == Sdf.Path("/Looks/Existing")
    assert read_sparkle_params(bound).seed_count == 6


def test_time_sampled_authoring(cli_runner, tmp_path):
    target = _scene(tmp_path / "scene.usda")
    for t, v in ((1, "50"), (24, "100")):
        r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Existing",
                                    "--time", str(t), "--set", f"scale={v}"])
        assert r.exit_code == 0, r.output
    stage = Usd.Stage.Open(str(target))
    mat = stage.GetPrimAtPath("/Looks/Existing")
    assert read_sparkle_params(mat, 1).scale == 50 and read_sparkle_params(mat, 24).scale == 100


@pytest.mark.parametrize("args,message", [
    (["--set", "sparkliness=3"], "unknown sparkle input"),
    (["--set", "scale=abc"], "does not parse"),
    (["--set", "scale=-1"], "out of range"),
    (["--set", "gridCount=7"], "out of range"),
    (["--set", "color=1,2"], "3 components"),
    (["--set", "scale"], "NAME=VALUE"),
    (["--bind", "/World/Nothing"], "no such prim"),
    (["--material", "/World/Ball"], "not a Material"),
    (["--material", "/Looks/Missing"], "--create"),
    (["--material", "relative/path"], "absolute prim path"),
    (["--layer", "other.usda"], "not in the layer stack"),
])
def test_refusals_exit_2_and_leave_file_unchanged(cli_runner, tmp_path, args, message):
    target = _scene(tmp_path / "scene.usda")
    before = target.read_bytes()
    mtime = os.stat(target).st_mtime_ns
    base = ["author", str(target)]
    if "--material" not in args:
        base += ["--material", "/Looks/Existing"]
    r = cli_runner.invoke(cli, base + args)
    assert r.exit_code == 2, r.output
    assert message in r.output
    assert "Traceback" not in r.output
    assert target.read_bytes() == before and os.stat(target).st_mtime_ns == mtime
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.usda"]


def test_missing_file_without_create_exits_2(cli_runner, tmp_path):
    r = cli_runner.invoke(cli, ["author", str(tmp_path / "nope.usda"), "--material", "/M"])
    assert r.exit_code == 2 and "--create" in r.output
    assert not (tmp_path / "nope.usda").exists()


def test_unreadable_file_exits_2(cli_runner, tmp_path):
    bad = tmp_path / "bad.usda"
    bad.write_text("#usda 1.0\n def Xform \"A\" {\n")  # truncated
    before = bad.read_bytes()
    r = cli_runner.invoke(cli, ["author", str(bad), "--material", "/M", "--create"])
    assert r.exit_code == 2, r.output
    assert "bad.usda" in r.output and "Traceback" not in r.output
    assert bad.read_bytes() == before


def test_edit_into_sublayer_leaves_root_untouched(cli_runner, tmp_path):
    sub = tmp_path / "looks.usda"
    Sdf.Layer.CreateNew(str(sub)).Save()
    root = tmp_path / "shot.usda"
    stage = Usd.Stage.CreateNew(str(root))
    stage.GetRootLayer().subLayerPaths.append("looks.usda")
    UsdShade.Material.Define(stage, "/Looks/M")
    stage.GetRootLayer().Save()
    root_before = root.read_bytes()
    r = cli_runner.invoke(cli, ["author", str(root), "--material", "/Looks/M",
                                "--layer", str(sub), "--set", "scale=90"])
    assert r.exit_code == 0, r.output
    assert root.read_bytes() == root_before
    assert "inputs:sparkle:scale" in sub.read_text()
    stage = Usd.Stage.Open(str(root))
    assert read_sparkle_params(stage.GetPrimAtPath("/Looks/M")).scale == 90


def test_crate_file_stays_crate(cli_runner, tmp_path):
    target = tmp_path / "scene.usd"
    stage = Usd.Stage.CreateNew(str(target))
    UsdShade.Material.Define(stage, "/M")
    stage.GetRootLayer().Save()
    assert target.read_bytes()[:8] == b"PXR-USDC"
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/M", "--set", "scale=60"])
    assert r.exit_code == 0, r.output
    assert target.read_bytes()[:8] == b"PXR-USDC"


def test_interrupted_write_keeps_old_file(tmp_path, monkeypatch):
    from usdsparkle import atomic
    target = _scene(tmp_path / "scene.usda")
    before = target.read_bytes()
    layer = Sdf.Layer.FindOrOpen(str(target))
    UsdShade.Material.Define(Usd.Stage.Open(layer), "/Looks/New")

    def boom(*a, **k):
        raise KeyboardInterrupt
    monkeypatch.setattr(atomic.os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        atomic.save_layer_atomically(layer)
    assert target.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.usda"]


def _typed_input_scene(path, declaration):
    path.write_text('#usda 1.0\ndef Material "M" {\n    ' + declaration + '\n}\n')
    return path


@pytest.mark.parametrize("declaration, value", [
    ('string inputs:sparkle:scale = "big"', "scale=50"),
    ("int inputs:sparkle:intensity = 2", "intensity=0.5"),
    ("float inputs:sparkle:color = 1", "color=1,1,1"),
    ("rel inputs:sparkle:seed", "seed=4"),
])
def test_type_clash_with_existing_opinion_is_refused(cli_runner, tmp_path, declaration, value):
    target = _typed_input_scene(tmp_path / "scene.usda", declaration)
    before = target.read_bytes()
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/M", "--set", value])
    assert r.exit_code == 2, r.output
    name = value.split("=")[0]
    assert f"/M.inputs:sparkle:{name}" in r.output and "scene.usda" in r.output
    assert "Traceback" not in r.output
    assert target.read_bytes() == before
    assert Usd.Stage.Open(str(target)), "the layer must stay parseable"


def test_type_clash_names_the_sublayer_holding_it(cli_runner, tmp_path):
    _typed_input_scene(tmp_path / "looks.usda", 'string inputs:sparkle:scale = "big"')
    root = tmp_path / "shot.usda"
    root.write_text('#usda 1.0\n(\n    subLayers = [@looks.usda@]\n)\n')
    before = root.read_bytes()
    r = cli_runner.invoke(cli, ["author", str(root), "--material", "/M", "--set", "scale=50"])
    assert r.exit_code == 2, r.output
    assert "looks.usda" in r.output and "declared string" in r.output
    assert root.read_bytes() == before


def test_matching_existing_type_is_edited(cli_runner, tmp_path):
    target = _typed_input_scene(tmp_path / "scene.usda", "float inputs:sparkle:scale = 10")
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/M", "--set", "scale=50"])
    assert r.exit_code == 0, r.output
    stage = Usd.Stage.Open(str(target))
    assert stage.GetPrimAtPath("/M").GetAttribute("inputs:sparkle:scale").Get() == 50


@pytest.mark.parametrize("args, message", [
    (["--set", "scale=1e39"], "32-bit float"),
    (["--set", "color=1,1e39,1"], "32-bit float"),
    (["--set", "intensity=inf"], "finite"),
    (["--time", "nan", "--set", "scale=3"], "finite"),
    (["--time", "1e30", "--set", "scale=3"], "time code 1e+30 is outside +-1e+09"),
])
def test_values_beyond_float32_are_refused(cli_runner, tmp_path, args, message):
    target = _scene(tmp_path / "scene.usda")
    before = target.read_bytes()
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Existing"] + args)
    assert r.exit_code == 2, r.output
    assert message in r.output and "Traceback" not in r.output
    assert target.read_bytes() == before


def _shadow_scene(path):
    path.write_text("""#usda 1.0
def Xform "World" {
    def Sphere "Plain" { }
    def Sphere "Own" (prepend apiSchemas = ["MaterialBindingAPI"]) {
        rel material:binding = </Looks/Other>
    }
    def Camera "cam" { }
}
def Scope "Looks" {
    def Material "Glitter" { }
    def Material "Other" { }
}
""")
    return path


def test_bind_on_ancestor_warns_about_gprims_with_their_own_binding(cli_runner, tmp_path):
    target = _shadow_scene(tmp_path / "scene.usda")
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Glitter",
                                "--bind", "/World"])
    assert r.exit_code == 0, r.output
    assert "warning: --bind /World: 1 gprim(s) below keep their own binding" in r.output
    assert "/World/Own (/Looks/Other)" in r.output and "/World/Plain" not in r.output
    stage = Usd.Stage.Open(str(target))
    plain, _ = UsdShade.MaterialBindingAPI(
        stage.GetPrimAtPath("/World/Plain")).ComputeBoundMaterial()
    assert plain.GetPath() == Sdf.Path("/Looks/Glitter")


def test_bind_without_gprims_is_refused(cli_runner, tmp_path):
    target = _shadow_scene(tmp_path / "scene.usda")
    before = target.read_bytes()
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Glitter",
                                "--bind", "/World/cam"])
    assert r.exit_code == 2 and "a Camera with no gprim" in r.output, r.output
    assert target.read_bytes() == before


def test_create_does_not_make_missing_folders_without_mkdir(cli_runner, tmp_path):
    target = tmp_path / "new" / "looks.usda"
    args = ["author", str(target), "--material", "/Looks/M", "--create"]
    r = cli_runner.invoke(cli, args)
    assert r.exit_code == 2 and "--mkdir" in r.output and not target.parent.exists()
    assert cli_runner.invoke(cli, args + ["--mkdir"]).exit_code == 0 and target.exists()


def test_binding_a_surfaceless_material_warns_it_replaces_the_look(cli_runner, tmp_path):
    """`--create --bind` makes a Material with no surface shader: the gprims lose their look
    and draw displayColor under the sparkle; author says so (render and validate do too)."""
    target = tmp_path / "scene.usda"
    target.write_text("""#usda 1.0
def Sphere "Ball" (prepend apiSchemas = ["MaterialBindingAPI"]) {
    rel material:binding = </Looks/Ceramic>
}
def Scope "Looks" {
    def Material "Ceramic" {
        token outputs:surface.connect = </Looks/Ceramic/PS.outputs:surface>
        def Shader "PS" {
            uniform token info:id = "UsdPreviewSurface"
            token outputs:surface
        }
    }
}
""")
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Glitter",
                                "--create", "--bind", "/Ball"])
    assert r.exit_code == 0, r.output
    assert ("warning: /Looks/Glitter: material has no surface shader; the bound gprims are "
            "drawn with displayColor under the sparkle, instead of /Looks/Ceramic") in r.output
    import json
    validated = cli_runner.invoke(cli, ["validate", "--format", "json", str(target)])
    problems = json.loads(validated.stdout)["files"][0]["problems"]
    assert any(p["prim"] == "/Looks/Glitter" and p["severity"] == "info"
               and p["message"] == "material has no surface shader; drawn with displayColor"
               for p in problems), problems
    # A material with a surface: no such warning.
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Ceramic",
                                "--bind", "/Ball"])
    assert r.exit_code == 0 and "no surface shader" not in r.output, r.output
