"""`usdsparkle validate` on MaterialX: unparsable .mtlx files, unknown nodedefs and missing
images are errors naming file (and line), prim and input."""
from __future__ import annotations

import json
from pathlib import Path

import pytest
from pxr import Sdf, Usd, UsdGeom, UsdShade

from usdsparkle_cli.main import cli

MTLX_TEST = Path(__file__).resolve().parents[2] / "shared/assets/usd-wg/test_assets/MaterialXTest"

GOOD_AND_BAD = """<?xml version="1.0"?>
<materialx version="1.39">
  <image name="albedo" type="color3">
    <input name="file" type="filename" value="missing.png" />
  </image>
  <standard_surface name="SR" type="surfaceshader">
    <input name="base_color" type="color3" nodename="albedo" />
  </standard_surface>
  <surfacematerial name="Painted" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="SR" />
  </surfacematerial>
  <no_such_shader name="odd" type="surfaceshader" />
  <surfacematerial name="Odd" type="material">
    <input name="surfaceshader" type="surfaceshader" nodename="odd" />
  </surfacematerial>
</materialx>
"""


def _scene(folder: Path, mtlx_text: str) -> Path:
    (folder / "looks.mtlx").write_text(mtlx_text)
    stage = Usd.Stage.CreateNew(str(folder / "scene.usda"))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.DefinePrim("/MaterialX", "Scope").GetReferences().AddReference("./looks.mtlx")
    stage.GetRootLayer().Save()
    return folder / "scene.usda"


def _report(cli_runner, path: Path) -> list[dict]:
    result = cli_runner.invoke(cli, ["validate", str(path), "--format", "json"])
    return json.loads(result.output)["files"]


def _problems(cli_runner, path: Path) -> tuple[int, list[dict]]:
    result = cli_runner.invoke(cli, ["validate", str(path), "--format", "json"])
    data = json.loads(result.output)
    files = data["files"] if isinstance(data, dict) and "files" in data else data
    problems = [p for f in files for p in f["problems"]]
    return result.exit_code, [p for p in problems if p["rule"].endswith(":MaterialXNetworks")]


def test_unknown_nodedef_and_missing_image_in_a_mtlx_file(tmp_path, cli_runner):
    code, problems = _problems(cli_runner, _scene(tmp_path, GOOD_AND_BAD))
    assert code == 1
    messages = [p["message"] for p in problems]
    assert any("no_such_shader" in m and "looks.mtlx" in m for m in messages), messages
    missing = [p for p in problems if "missing.png" in p["message"]]
    assert missing and missing[0]["attribute"] == "inputs:file"
    assert missing[0]["prim"] == "/MaterialX/Materials/Painted"
    assert "albedo.file" in missing[0]["message"]
    odd = [p for p in problems if "no_such_shader" in p["message"]]
    assert odd[0]["prim"] == "/MaterialX/Materials/Odd"
    assert all(p["severity"] == "error" for p in problems)


def test_unparsable_mtlx_names_file_and_line(tmp_path, cli_runner):
    broken = GOOD_AND_BAD.replace('<input name="base_color" type="color3" nodename="albedo" />',
                                  '<input name="base_color" type="color3" nodename="albedo"')
    code, problems = _problems(cli_runner, _scene(tmp_path, broken))
    assert code == 1 and len(problems) == 1
    assert f"{tmp_path / 'looks.mtlx'}:8" in problems[0]["message"], problems[0]["message"]
    assert problems[0]["prim"] == "/MaterialX"


def test_usdshade_network_with_unknown_nodedef_and_missing_image(tmp_path, cli_runner):
    stage = Usd.Stage.CreateNew(str(tmp_path / "net.usda"))
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    material = UsdShade.Material.Define(stage, "/M")
    surface = UsdShade.Shader.Define(stage, "/M/surface")
    surface.SetShaderId("ND_standard_surface_surfaceshader")
    material.CreateSurfaceOutput("mtlx").ConnectToSource(surface.ConnectableAPI(), "out")
    image = UsdShade.Shader.Define(stage, "/M/img")
    image.SetShaderId("ND_image_color3")
    image.CreateInput("file", Sdf.ValueTypeNames.Asset).Set(Sdf.AssetPath("./nothere.png"))
    bogus = UsdShade.Shader.Define(stage, "/M/bogus")
    bogus.SetShaderId("ND_bogus_float")
    stage.GetRootLayer().Save()
    code, problems = _problems(cli_runner, tmp_path / "net.usda")
    assert code == 1
    by_prim = {p["prim"]: p for p in problems}
    assert by_prim["/M/bogus"]["attribute"] == "info:id"
    assert by_prim["/M/img"]["attribute"] == "inputs:file"
    assert "nothere.png" in by_prim["/M/img"]["message"]
    assert "/M/surface" not in by_prim


def test_clean_mtlx_scene_has_no_materialx_problem(tmp_path, cli_runner):
    clean = GOOD_AND_BAD.replace('value="missing.png"', 'value="tex.png"')
    clean = clean[:clean.index("  <no_such_shader")] + "</materialx>\n"
    (tmp_path / "tex.png").write_bytes(b"\x89PNG not empty")
    code, problems = _problems(cli_runner, _scene(tmp_path, clean))
    assert problems == []


needs_mtlx_test = pytest.mark.skipif(not MTLX_TEST.is_dir(),
                                     reason=f"shared MaterialXTest assets not found at {MTLX_TEST}")


@needs_mtlx_test
def test_materialxtest_empty_brass_texture_is_reported(cli_runner):
    """The shared copy of MaterialXTest's brass_color.jpg is an empty file."""
    code, problems = _problems(cli_runner, MTLX_TEST / "basicTextured.usda")
    empty = [p for p in problems if "brass_color.jpg" in p["message"]]
    assert code == 1 and empty, problems
    assert empty[0]["prim"] == "/MaterialX/Materials/Tiled_Brass"
    assert empty[0]["attribute"] == "inputs:file" and "empty" in empty[0]["message"]
    # The .mtlx documents compose for USD's own validators too: the binding resolves.
    assert not any("targets an invalid material" in p["message"]
                   for f in _report(cli_runner, MTLX_TEST / "basicTextured.usda")
                   for p in f["problems"])


def test_an_empty_image_in_a_mtlx_file_is_one_error(tmp_path, cli_runner):
    """One problem, one line (QA F6): the MaterialXNetworks error names the .mtlx file and node
    input; RenderReadiness does not repeat it for the material's UsdPreviewSurface mapping."""
    (tmp_path / "missing.png").write_bytes(b"")
    result = cli_runner.invoke(cli, ["validate", str(_scene(tmp_path, GOOD_AND_BAD)),
                                     "--format", "json"])
    data = json.loads(result.output)
    problems = [p for f in data["files"] for p in f["problems"] if p["severity"] == "error"]
    about = [p for p in problems if "missing.png" in p["message"]]
    assert len(about) == 1, problems
    assert about[0]["rule"].endswith(":MaterialXNetworks") and "empty" in about[0]["message"]


def test_validate_prints_no_raw_usd_warning(tmp_path):
    """USD's C++ `Warning: in _ReportErrors ...` lines for the .mtlx arcs never reach the
    user: the .mtlx is composed by the project (its HostLimit note says so)."""
    import subprocess
    import sys
    scene = _scene(tmp_path, GOOD_AND_BAD.replace("missing.png", "here.png"))
    (tmp_path / "here.png").write_bytes(b"\x89PNG not empty")
    run = subprocess.run([sys.executable, "-m", "usdsparkle_cli.main", "validate", str(scene)],
                         capture_output=True, text=True, timeout=300)
    assert "Warning: in" not in run.stderr and "_ReportErrors" not in run.stderr, run.stderr
    assert "Odd" in run.stdout or "no_such_shader" in run.stdout  # the report itself is there
