"""`usdsparkle validate` and the sparkle UsdValidation validators.

Stages are written as small .usda files in tmp_path: a clean sparkle scene (a Material with
SparkleMaterialAPI bound to a quad) and variants that break one rule each.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from usdsparkle_cli.main import cli
from usdsparkle.validation import problems as P
from usdsparkle.validation.geometry_rules import face_vector_areas, mesh_shading_problem
from usdsparkle.validation.rules import KEYWORD, RULES
from usdsparkle.validation.sparkle_rules import sparkle_fraction, tau_of

REPO = Path(__file__).resolve().parents[1]
SHARED_ASSETS = Path(__file__).resolve().parents[2] / "shared" / "assets" / "usd-wg"

QUAD = """
        int[] faceVertexCounts = [4]
        int[] faceVertexIndices = [0, 1, 2, 3]
        point3f[] points = [(-1, 0, -1), (1, 0, -1), (1, 0, 1), (-1, 0, 1)]
        uniform token subdivisionScheme = "none"
"""


def scene(material: str = "float inputs:sparkle:scale = 80", mesh: str = QUAD,
          binding: str = "rel material:binding = </World/Looks/Glitter>",
          header: str = 'metersPerUnit = 1\n    upAxis = "Y"', extra: str = "",
          material_schemas: str = '"SparkleMaterialAPI"',
          mesh_schemas: str | None = '"MaterialBindingAPI"') -> str:
    """A usda scene: /World/Plane (a quad) bound to the sparkle material /World/Looks/Glitter
    (over a UsdPreviewSurface: without one, render draws displayColor and says so)."""
    mesh_metadata = f"prepend apiSchemas = [{mesh_schemas}]" if mesh_schemas else ""
    return textwrap.dedent(f"""\
    #usda 1.0
    (
        defaultPrim = "World"
        {header}
    )

    def Xform "World"
    {{
        def Mesh "Plane" (
            {mesh_metadata}
        )
        {{
            {mesh}
            {binding}
        }}

        def Scope "Looks"
        {{
            def Material "Glitter" (
                prepend apiSchemas = [{material_schemas}]
            )
            {{
                {material}
                token outputs:surface.connect = </World/Looks/Glitter/Surface.outputs:surface>
                def Shader "Surface"
                {{
                    uniform token info:id = "UsdPreviewSurface"
                    token outputs:surface
                }}
            }}
        }}
        {extra}
    }}
    """)


def write(tmp_path: Path, text: str, name: str = "scene.usda") -> Path:
    path = tmp_path / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def run(*args: str):
    result = CliRunner().invoke(cli, ["validate", *args], catch_exceptions=False)
    assert "Traceback" not in result.output
    return result


def problems_of(path: Path, *extra: str) -> tuple[int, list[dict]]:
    """Exit code and the problems of one file, from the JSON report."""
    result = run("--format", "json", *extra, str(path))
    data = json.loads(result.output)
    (entry,) = data["files"]
    return result.exit_code, entry["problems"]


def rules_of(problems: list[dict]) -> set[str]:
    return {p["rule"] for p in problems}


# --- clean scene -------------------------------------------------------------------------

def test_clean_scene_has_no_problem(tmp_path):
    path = write(tmp_path, scene())
    result = run(str(path))
    assert result.exit_code == 0, result.output
    assert result.output.strip().splitlines() == ["Success! 1 file(s) validated."]


def _authored(specs) -> str:
    lines = []
    for spec in specs:
        value = spec.default
        if spec.usd_type == "color3f":
            text = "(" + ", ".join(str(c) for c in value) + ")"
        elif spec.usd_type == "token":
            text = f'"{value}"'
        else:
            text = repr(value)
        uniform = "uniform " if spec.usd_type == "token" else ""
        lines.append(f"{uniform}{spec.usd_type} inputs:sparkle:{spec.name} = {text}")
    return "\n            ".join(lines)


@pytest.mark.parametrize("method", ["multigrid", "wang2016", "deliot2023", "hybrid",
                                    "zirr2016", "chermain2020"])
def test_clean_scene_with_every_input_of_its_method_authored_has_no_problem(tmp_path, method):
    """Every input the method reads, under SparkleMaterialAPI and the method's API."""
    from usdsparkle.core import methods
    from usdsparkle.core.params import inputs_of_method
    record = methods.get(method)
    specs = [s for s in inputs_of_method(record) if s.name != "method"]
    material = _authored(specs) + f'\n            uniform token inputs:sparkle:method = "{method}"'
    schemas = ", ".join(f'"{a}"' for a in ("SparkleMaterialAPI",) + methods.apis_to_apply(record))
    code, problems = problems_of(write(tmp_path, scene(material, material_schemas=schemas)))
    assert (code, problems) == (0, [])


# --- every rule fires on a crafted stage ----------------------------------------------------

BAD_SCENES = {
    "SparkleInputRange": dict(material="float inputs:sparkle:scale = -1"),
    "SparkleInputType": dict(material="double inputs:sparkle:scale = 80"),
    "SparkleFlakesCoverEverything": dict(material="float inputs:sparkle:scale = 300"),
    "SparkleInvisible": dict(material="float inputs:sparkle:intensity = 0"),
    "SparkleOnNonMaterial": dict(mesh_schemas='"MaterialBindingAPI", "SparkleMaterialAPI"'),
    "SparkleGprimShadeable": dict(mesh='point3f[] points = []\n'
                                       '            int[] faceVertexCounts = []\n'
                                       '            int[] faceVertexIndices = []'),
    "SparkleStageUnits": dict(header='upAxis = "Y"'),
    "SparkleMaterialUnbound": dict(binding=""),
    "MaterialXNetworks": dict(extra='def Shader "Odd"\n        {\n'
                                    '            uniform token info:id = "ND_no_such_node_float"\n'
                                    '        }'),
    "SparkleUnknownInput": dict(material="float inputs:sparkle:sclae = 80"),
    # A method with inputs of its own, without its applied API (an asset of before the APIs).
    "SparkleMethodAPI": dict(material='token inputs:sparkle:method = "deliot2023"'),
    # A research knob on a paper-method material.
    "SparkleUnreadMethodInput": dict(material="float inputs:sparkle:deliot:screenSpaceScale = 2"),
    # A light whose emission overflows float32: render would write Inf pixels.
    "RenderReadiness": dict(extra='def SphereLight "Key" {\n'
                                  '            float inputs:intensity = 1e30\n'
                                  '            float inputs:exposure = 100\n'
                                  '            float inputs:radius = 0.1\n'
                                  '        }'),
}


@pytest.mark.parametrize("short_name", sorted(BAD_SCENES))
def test_each_rule_fires_on_its_bad_scene_only(tmp_path, short_name):
    _, problems = problems_of(write(tmp_path, scene(**BAD_SCENES[short_name])))
    ours = {r for r in rules_of(problems) if r.startswith(P.PLUGIN_NAME)}
    assert P.rule_name(short_name) in ours
    # Only that rule of ours (a stage without metersPerUnit also fails USD's own checker).
    assert ours == {P.rule_name(short_name)}, problems


def test_every_rule_has_a_bad_scene():
    assert {r.short_name for r in RULES} == set(BAD_SCENES)


@pytest.mark.parametrize("material, attribute, fragment", [
    ('string inputs:sparkle:roughnessX = "0.5"', "inputs:sparkle:roughnessX", "string"),
    ('int inputs:sparkle:falloff = 2', "inputs:sparkle:falloff", "int"),
    ('token inputs:sparkle:intensity = "bright"', "inputs:sparkle:intensity", "token"),
])
def test_wrong_value_types_are_errors(tmp_path, material, attribute, fragment):
    _, problems = problems_of(write(tmp_path, scene(material)))
    typed = [p for p in problems if p["rule"] == P.rule_name("SparkleInputType")]
    assert [(p["attribute"], p["severity"]) for p in typed] == [(attribute, "error")]
    assert fragment in typed[0]["message"] and "float" in typed[0]["message"]


def test_odd_value_types_are_each_reported_without_crashing(tmp_path):
    material = "\n            ".join([
        'string inputs:sparkle:color = "red"', "float[] inputs:sparkle:scale = [1, 2]",
        'token inputs:sparkle:seedCount = "three"', "color3f[] inputs:sparkle:peak = [(1, 1, 1)]",
        "asset inputs:sparkle:method = @x.usda@", "float3 inputs:sparkle:size = (1, 2, 3)",
        "bool inputs:sparkle:gridCount = 1", 'string inputs:sparkle:space = "world"'])
    code, problems = problems_of(write(tmp_path, scene(material)))
    assert code == 1
    typed = {p["attribute"] for p in problems if p["rule"] == P.rule_name("SparkleInputType")}
    names = ("color", "scale", "seedCount", "peak", "method", "size", "gridCount", "space")
    assert typed == {f"inputs:sparkle:{n}" for n in names}
    # A value of the wrong kind is reported once, by the type rule, not again as out of range.
    assert P.rule_name("SparkleInputRange") not in rules_of(problems)


def test_role_only_type_difference_is_a_warning(tmp_path):
    _, problems = problems_of(write(tmp_path, scene("float3 inputs:sparkle:color = (1, 1, 1)")))
    ours = [(p["rule"], p["severity"]) for p in problems if p["rule"].startswith(P.PLUGIN_NAME)]
    assert ours == [(P.rule_name("SparkleInputType"), "warning")]
    # USD's schema check calls any type difference an error.
    assert "usdValidation:AttributeTypeMismatch" in rules_of(problems)


@pytest.mark.parametrize("material, attribute", [
    ("float inputs:sparkle:peak = 0", "inputs:sparkle:peak"),
    ("float inputs:sparkle:specular = 0", "inputs:sparkle:specular"),
    ("color3f inputs:sparkle:color = (0, 0, 0)", "inputs:sparkle:color"),
    ("float inputs:sparkle:scale = 0.3", "inputs:sparkle:scale"),
    ("float inputs:sparkle:size = 1e-9", "inputs:sparkle:size"),
    ("float inputs:sparkle:fadeDistance = 0.001", "inputs:sparkle:fadeDistance"),
])
def test_invisible_sparkle_is_a_warning(tmp_path, material, attribute):
    code, problems = problems_of(write(tmp_path, scene(material)))
    assert code == 0
    assert [(p["rule"], p["attribute"], p["severity"]) for p in problems] == [
        (P.rule_name("SparkleInvisible"), attribute, "warning")]


def test_method_none_silences_the_invisible_warning(tmp_path):
    material = ('float inputs:sparkle:intensity = 0\n'
                '            uniform token inputs:sparkle:method = "none"')
    assert problems_of(write(tmp_path, scene(material))) == (0, [])


def test_flake_thresholds():
    assert tau_of(75, 1) == pytest.approx(0.075)
    assert tau_of(273.8, 1) < 1 <= tau_of(273.8, 1.01)
    # The paper's defaults: about half the shading points hit a flake.
    assert 0.3 < sparkle_fraction(0.075, 3, 3) < 0.8
    assert sparkle_fraction(tau_of(0.3, 1), 3, 3) * 3840 * 2160 < 1


@pytest.mark.parametrize("mesh, fragment", [
    (QUAD.replace("(1, 0, -1)", "(nan, 0, -1)"), "NaN"),
    (QUAD.replace("[0, 1, 2, 3]", "[0, 1, 2, 7]"), "outside"),
    (QUAD.replace("[4]", "[5]"), "inconsistent"),
    ("int[] faceVertexCounts = [3, 3]\n            int[] faceVertexIndices = [0, 1, 2, 0, 2, 3]\n"
     "            point3f[] points = [(0, 0, 0), (1, 1, 1), (2, 2, 2), (3, 3, 3)]", "zero area"),
    ("int[] faceVertexCounts = [4]\n            int[] faceVertexIndices = [0, 1, 2, 3]",
     "no points"),
    (QUAD + "            normal3f[] normals = [(0, 0, 0), (0, 0, 0), (0, 0, 0), (0, 0, 0)] "
            '(interpolation = "vertex")', "zero-length"),
])
def test_unshadeable_meshes_are_errors(tmp_path, mesh, fragment):
    _, problems = problems_of(write(tmp_path, scene(mesh=mesh)))
    shade = [p for p in problems if p["rule"] == P.rule_name("SparkleGprimShadeable")]
    assert len(shade) == 1 and shade[0]["severity"] == "error"
    assert fragment in shade[0]["message"] and shade[0]["prim"] == "/World/Plane"


def test_catmull_clark_mesh_without_normals_is_fine(tmp_path):
    mesh = QUAD.replace('uniform token subdivisionScheme = "none"', "")
    assert problems_of(write(tmp_path, scene(mesh=mesh))) == (0, [])


def test_unshadeable_mesh_bound_through_geom_subset_and_ancestor(tmp_path):
    flat = QUAD.replace("(1, 0, 1)", "(-1, 0, -1)").replace("(-1, 0, 1)", "(1, 0, -1)")
    subset = (flat + """
            def GeomSubset "Sub" (prepend apiSchemas = ["MaterialBindingAPI"])
            {
                uniform token elementType = "face"
                uniform token familyName = "materialBind"
                int[] indices = [0]
                rel material:binding = </World/Looks/Glitter>
            }""")
    _, problems = problems_of(write(tmp_path, scene(mesh=subset, binding=""), "subset.usda"))
    assert P.rule_name("SparkleGprimShadeable") in rules_of(problems)
    assert P.rule_name("SparkleMaterialUnbound") not in rules_of(problems)

    ancestor = scene(mesh=flat, binding="", mesh_schemas=None)
    ancestor = ancestor.replace(
        'def Xform "World"\n{',
        'def Xform "World" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n'
        '    rel material:binding = </World/Looks/Glitter>')
    _, problems = problems_of(write(tmp_path, ancestor, "ancestor.usda"))
    assert P.rule_name("SparkleGprimShadeable") in rules_of(problems)


def test_zero_radius_sphere_bound_to_sparkle(tmp_path):
    extra = """def Sphere "Ball" (prepend apiSchemas = ["MaterialBindingAPI"])
        {
            double radius = 0
            rel material:binding = </World/Looks/Glitter>
        }"""
    _, problems = problems_of(write(tmp_path, scene(extra=extra)))
    # SparkleGprimShadeable names the attribute; RenderReadiness says what render does.
    assert sorted((p["rule"], p["prim"], p["attribute"]) for p in problems) == [
        (P.rule_name("RenderReadiness"), "/World/Ball", None),
        (P.rule_name("SparkleGprimShadeable"), "/World/Ball", "radius")]
    assert any("zero size; skipped" in p["message"] for p in problems)


def test_face_vector_areas_are_vectorised_fan_sums():
    points = np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0], [5, 5, 5]], float)
    areas = face_vector_areas(points, np.array([4, 3, 2]), np.array([0, 1, 2, 3, 0, 1, 2, 0, 4]))
    np.testing.assert_allclose(areas, [[0, 0, 4], [0, 0, 2], [0, 0, 0]])
    assert mesh_shading_problem(points, [4], [0, 1, 2, 3], None) is None


# --- times, layers, several problems ---------------------------------------------------------

def test_time_sampled_bad_value_is_reported_at_its_time(tmp_path):
    material = "float inputs:sparkle:scale.timeSamples = {0: 80, 10: -1, 20: 90}"
    code, problems = problems_of(write(tmp_path, scene(material)))
    assert code == 1
    assert [(p["rule"], p["attribute"], p["time"]) for p in problems] == [
        (P.rule_name("SparkleInputRange"), "inputs:sparkle:scale", 10.0)]
    text = run(str(tmp_path / "scene.usda")).output
    assert "at time 10:" in text


def test_every_problem_is_reported(tmp_path):
    material = ("float inputs:sparkle:scale = -1\n"
                "            float inputs:sparkle:roughnessX = 0\n"
                "            int inputs:sparkle:seedCount = 0\n"
                "            int inputs:sparkle:gridCount.timeSamples = {1: 4, 2: 5}\n"
                "            float inputs:sparkle:intensity = 0")
    _, problems = problems_of(write(tmp_path, scene(material, binding="")))
    found = {(p["rule"].split(":")[-1], p["attribute"], p["time"]) for p in problems}
    assert {("SparkleInputRange", "inputs:sparkle:scale", None),
            ("SparkleInputRange", "inputs:sparkle:roughnessX", None),
            ("SparkleInputRange", "inputs:sparkle:seedCount", None),
            ("SparkleInputRange", "inputs:sparkle:gridCount", 1.0),
            ("SparkleInputRange", "inputs:sparkle:gridCount", 2.0),
            ("SparkleInvisible", "inputs:sparkle:intensity", None),
            ("SparkleMaterialUnbound", None, None)} <= found


def test_problem_names_the_layer_that_authors_the_value(tmp_path):
    write(tmp_path, '#usda 1.0\nover "World"\n{\n over "Looks"\n {\n  over "Glitter"\n  {\n'
          '   float inputs:sparkle:jitter = -5\n  }\n }\n}\n', "looks_override.usda")
    root = scene(header='metersPerUnit = 1\n    upAxis = "Y"\n'
                        '    subLayers = [@looks_override.usda@]')
    _, problems = problems_of(write(tmp_path, root))
    (problem,) = problems
    assert problem["attribute"] == "inputs:sparkle:jitter"
    assert Path(problem["layer"]).name == "looks_override.usda"
    assert "authored in" in run(str(tmp_path / "scene.usda")).output


def test_problems_inside_instances_are_reported_once(tmp_path):
    flat = QUAD.replace("(1, 0, 1)", "(-1, 0, -1)").replace("(-1, 0, 1)", "(1, 0, -1)")
    instances = "\n        ".join(
        f'def "{name}" (instanceable = true\n            prepend references = </World/Proto>)'
        f" {{\n        }}" for name in "ABC")
    extra = f"""class Xform "Proto"
        {{
            def Mesh "Flat" (prepend apiSchemas = ["MaterialBindingAPI"])
            {{
                {flat}
                rel material:binding = </World/Looks/Glitter>
            }}
        }}
        {instances}"""
    _, problems = problems_of(write(tmp_path, scene(extra=extra)))
    shade = [p for p in problems if p["rule"] == P.rule_name("SparkleGprimShadeable")]
    assert [p["prim"] for p in shade] == ["/World/A/Flat"]
    assert "2 more instance(s)" in shade[0]["message"]


# --- CLI: exit codes and formats ---------------------------------------------------------

def test_exit_codes_and_strict(tmp_path):
    clean = write(tmp_path, scene(), "clean.usda")
    warn = write(tmp_path, scene("float inputs:sparkle:scale = 300"), "warn.usda")
    bad = write(tmp_path, scene("float inputs:sparkle:scale = -1"), "bad.usda")
    assert run(str(clean)).exit_code == 0
    warned = run(str(warn))
    assert warned.exit_code == 0
    assert warned.output.splitlines()[-1].startswith("Success with warnings...")
    strict = run("--strict", str(warn))
    assert strict.exit_code == 1 and strict.output.splitlines()[-1].startswith("Failed!")
    failed = run(str(bad), str(clean))
    assert failed.exit_code == 1 and failed.output.splitlines()[-1].startswith("Failed! 1 error(s)")
    assert run().exit_code == 2
    assert run("--format", "yaml", str(clean)).exit_code == 2
    assert run("--no-such-option", str(clean)).exit_code == 2
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run(str(empty)).exit_code == 2


def test_json_report(tmp_path):
    bad = write(tmp_path, scene("float inputs:sparkle:scale = -1", binding=""), "bad.usda")
    clean = write(tmp_path, scene(), "clean.usda")
    result = run("--format", "json", str(bad), str(clean))
    data = json.loads(result.output)
    assert [f["path"] for f in data["files"]] == [str(bad), str(clean)]
    bad_problems, clean_problems = (f["problems"] for f in data["files"])
    assert clean_problems == []
    by_rule = {p["rule"]: p for p in bad_problems}
    rng = by_rule[P.rule_name("SparkleInputRange")]
    assert set(rng) == {"rule", "severity", "prim", "attribute", "time", "layer", "message"}
    assert (rng["severity"], rng["prim"], rng["attribute"], rng["time"]) == (
        "error", "/World/Looks/Glitter", "inputs:sparkle:scale", None)
    assert Path(rng["layer"]).resolve() == bad.resolve()
    assert "Fix:" in rng["message"]
    summary = data["summary"]
    assert (summary["files"], summary["errors"], summary["warnings"], summary["result"]) == (
        2, 1, 1, "failed")
    assert summary["by_rule"][P.rule_name("SparkleMaterialUnbound")] == {"warning": 1}


def test_junit_report(tmp_path):
    bad = write(tmp_path, scene("float inputs:sparkle:scale = -1", binding=""), "bad.usda")
    clean = write(tmp_path, scene(), "clean.usda")
    for strict, warning_fails in ((False, False), (True, True)):
        result = run("--format", "junit", *(["--strict"] if strict else []), str(bad), str(clean))
        root = ET.fromstring(result.output)
        suites = {s.get("name"): s for s in root.iter("testsuite")}
        assert set(suites) == {str(bad), str(clean)}
        cases = {c.get("name"): c for c in suites[str(bad)].iter("testcase")}
        assert {r.name for r in RULES} <= set(cases)
        assert "usdValidation:CompositionErrorTest" in cases
        failure = cases[P.rule_name("SparkleInputRange")].find("failure")
        assert failure is not None and failure.get("type") == "error"
        assert "inputs:sparkle:scale" in failure.text
        unbound = cases[P.rule_name("SparkleMaterialUnbound")]
        assert (unbound.find("failure") is not None) == warning_fails
        if not warning_fails:
            assert "bound to nothing" in unbound.find("system-out").text
        assert all(c.find("failure") is None for c in suites[str(clean)].iter("testcase"))
        assert int(root.get("failures")) == (2 if warning_fails else 1)


def test_output_file_is_written(tmp_path):
    path = write(tmp_path, scene("float inputs:sparkle:scale = -1"))
    target = tmp_path / "reports" / "validate.xml"
    result = run("--format", "junit", "-o", str(target), str(path))
    assert result.exit_code == 2 and "--mkdir" in result.output
    assert not target.parent.exists()  # no folder created without --mkdir
    result = run("--format", "junit", "-o", str(target), "--mkdir", str(path))
    assert result.exit_code == 1
    assert result.output.startswith("Failed!")
    assert ET.parse(target).getroot().tag == "testsuites"
    assert [p.name for p in target.parent.iterdir()] == ["validate.xml"]  # no temporary left


def test_dump_rules_lists_every_rule():
    result = run("--dump-rules")
    assert result.exit_code == 0
    for rule in RULES:
        assert rule.name in result.output
        assert rule.doc.split()[0] in result.output
    assert "usdValidation:CompositionErrorTest" in result.output


# --- unreadable files, dangling arcs, directories ------------------------------------------

def test_unreadable_files_are_reported_and_others_still_validated(tmp_path):
    not_usd = write(tmp_path, "this is not USD\n", "notes.usda")
    truncated = tmp_path / "truncated.usdc"
    truncated.write_bytes(b"PXR-USDC\x00\x00")
    missing = tmp_path / "missing.usda"
    good = write(tmp_path, scene("float inputs:sparkle:scale = 300"), "good.usda")
    result = run("--format", "json", str(not_usd), str(truncated), str(missing), str(good))
    assert result.exit_code == 1
    files = {Path(f["path"]).name: f["problems"] for f in json.loads(result.output)["files"]}
    for name in ("notes.usda", "truncated.usdc", "missing.usda"):
        (problem,) = files[name]
        assert problem["rule"] == P.rule_name("ReadableLayer") and problem["severity"] == "error"
        assert name in problem["message"]
    assert rules_of(files["good.usda"]) == {P.rule_name("SparkleFlakesCoverEverything")}
    text = run(str(not_usd), str(good)).output
    assert "not a valid usda layer" in text and "Traceback" not in text


def test_dangling_reference_payload_and_sublayer_are_reported(tmp_path):
    extra = ('def Xform "Ref" (prepend references = @missing_ref.usda@</X>) {}\n'
             '        def Xform "Pay" (prepend payload = @missing_payload.usda@) {}')
    header = 'metersPerUnit = 1\n    upAxis = "Y"\n    subLayers = [@missing_sub.usda@]'
    code, problems = problems_of(write(tmp_path, scene(extra=extra, header=header)))
    assert code == 1
    composition = [p for p in problems if p["rule"] == "usdValidation:CompositionErrorTest"]
    messages = " ".join(p["message"] for p in composition)
    for name in ("missing_ref.usda", "missing_payload.usda", "missing_sub.usda"):
        assert name in messages
    assert {p["prim"] for p in composition} >= {"/World/Ref", "/World/Pay"}
    assert all(Path(p["layer"]).name == "scene.usda" for p in composition)


def test_directories_are_walked(tmp_path):
    write(tmp_path, scene(), "assets/a.usda")
    write(tmp_path, scene("float inputs:sparkle:scale = -1"), "assets/sub/b.usda")
    write(tmp_path, scene("float inputs:sparkle:scale = -1"), "assets/.hidden/c.usda")
    write(tmp_path, "not usd", "assets/readme.txt")
    from pxr import Sdf
    layer = Sdf.Layer.FindOrOpen(str(tmp_path / "assets/a.usda"))
    layer.Export(str(tmp_path / "assets/sub/d.usdc"))
    result = run("--format", "json", str(tmp_path / "assets"))
    paths = [Path(f["path"]).relative_to(tmp_path).as_posix()
             for f in json.loads(result.output)["files"]]
    assert paths == ["assets/a.usda", "assets/sub/b.usda", "assets/sub/d.usdc"]
    assert result.exit_code == 1


def test_pre_commit_hook_runs_validate_on_usd_files():
    import re
    text = (REPO / ".pre-commit-hooks.yaml").read_text()
    fields = dict(re.findall(r"^\s*-?\s*(id|entry|language|files): (.+)$", text, re.M))
    assert fields["id"] == "usdsparkle-validate" and fields["language"] == "python"
    assert fields["entry"].split() == ["usdsparkle", "validate"]
    files = re.compile(fields["files"].strip("'"))
    assert all(files.search(n) for n in ("a.usd", "b/c.usda", "d.usdc", "e.usdz", "F.USDA"))
    assert not any(files.search(n) for n in ("a.usdx", "b.txt", "c.usd.bak"))


# --- the UsdValidation registry path ----------------------------------------------------------

def test_plugin_info_declares_every_rule():
    info = json.loads((REPO / "usdsparkle" / "validation" / "plugInfo.json").read_text())
    (plugin,) = info["Plugins"]
    assert (plugin["Type"], plugin["Name"]) == ("python", P.PLUGIN_NAME)
    validators = dict(plugin["Info"]["Validators"])
    assert validators.pop("keywords") == [KEYWORD]
    assert set(validators) == {r.short_name for r in RULES}
    for rule in RULES:
        entry = validators[rule.short_name]
        assert entry["doc"] == rule.doc
        assert entry.get("schemaTypes", []) == list(rule.schema_types)
        assert entry["isTimeDependent"] == rule.time_dependent


REGISTRY_SCRIPT = """
import sys
import usdsparkle  # only the package: USD must import usdsparkle.validation by itself
from pxr import Usd, UsdValidation
assert "usdsparkle.validation" not in sys.modules
stage = Usd.Stage.Open(sys.argv[1])
context = UsdValidation.ValidationContext(["UsdSparkleValidators"], True)
for error in context.Validate(stage):
    sites = [str(s.GetProperty().GetPath()) if s.IsProperty() else "" for s in error.GetSites()]
    print(error.GetValidator().GetMetadata().name, error.GetType().displayName, sites,
          error.GetMessage()[:40], sep="|")
print("LOADED", "usdsparkle.validation" in sys.modules)
"""


def test_plain_validation_context_runs_the_sparkle_rules(tmp_path):
    material = "float inputs:sparkle:scale.timeSamples = {0: 80, 10: -1}"
    path = write(tmp_path, scene(material, binding=""))
    env = dict(os.environ,
               PYTHONPATH=os.pathsep.join([str(REPO), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", REGISTRY_SCRIPT, str(path)], capture_output=True,
                         text=True, timeout=120, env=env, check=True).stdout
    rows = [line.split("|") for line in out.splitlines() if "|" in line]
    found = {(name, kind) for name, kind, *_ in rows}
    assert (P.rule_name("SparkleInputRange"), "Error") in found
    assert (P.rule_name("SparkleMaterialUnbound"), "Warn") in found
    (range_row,) = [r for r in rows if r[0] == P.rule_name("SparkleInputRange")]
    assert "/World/Looks/Glitter.inputs:sparkle:scale" in range_row[2]
    assert range_row[3].startswith("at time 10:")
    assert "LOADED True" in out


# --- real assets ------------------------------------------------------------------------------

@pytest.mark.skipif(not SHARED_ASSETS.is_dir(), reason=f"shared assets absent: {SHARED_ASSETS}")
def test_shared_assets_validate_without_crashing(tmp_path):
    report = tmp_path / "assets.json"
    result = run("--format", "json", "-o", str(report), str(SHARED_ASSETS))
    assert result.exit_code in (0, 1), result.output
    data = json.loads(report.read_text())
    summary = data["summary"]
    assert summary["files"] == len(data["files"]) > 0
    print("\nshared assets:", json.dumps(summary, indent=1))


@pytest.mark.parametrize("method, warned", [("multigrid", False), ("wang2016", True),
                                            ("deliot2023", False)])
def test_invisible_flakes_count_the_seeds_the_method_draws(tmp_path, method, warned):
    """tau = 3e-6 (scale 0.474): 16 seeds x 3 instances put a flake on a few pixels of a 4K
    frame, the one seed and instance wang2016 really draws on fewer than one; the glint methods
    draw no multi-grid flakes at all, so scale and size cannot hide them."""
    assert sparkle_fraction(tau_of(0.474, 1), 16, 3) * 3840 * 2160 > 1
    assert sparkle_fraction(tau_of(0.474, 1), 1, 1) * 3840 * 2160 < 1
    material = (f'float inputs:sparkle:scale = 0.474\n'
                f'            int inputs:sparkle:seedCount = 16\n'
                f'            uniform token inputs:sparkle:method = "{method}"')
    from usdsparkle.core import methods
    schemas = ", ".join(f'"{a}"' for a in ("SparkleMaterialAPI",)
                        + methods.apis_to_apply(methods.get(method)))
    code, problems = problems_of(write(tmp_path, scene(material, material_schemas=schemas)))
    assert code == 0
    rules = [(p["rule"], p["attribute"]) for p in problems]
    expected = [(P.rule_name("SparkleInvisible"), "inputs:sparkle:scale")] if warned else []
    assert rules == expected


# --- the method APIs -------------------------------------------------------------------------

def test_missing_method_api_names_file_prim_attribute_and_the_fix_that_clears_it(tmp_path):
    """An asset authored before the method APIs: its Deliot inputs are read (render works) but
    SparkleDeliot2023API is missing; the warning names the layer, prim, attribute and the
    author command, and running that command clears it."""
    material = ('token inputs:sparkle:method = "deliot2023"\n'
                '            float inputs:sparkle:deliot:screenSpaceScale = 2')
    path = write(tmp_path, scene(material))
    code, problems = problems_of(path)
    assert code == 0  # a warning: usdchecker's convention, --strict fails on it
    (problem,) = problems
    assert problem["rule"] == P.rule_name("SparkleMethodAPI")
    assert problem["severity"] == "warning"
    assert (problem["prim"], problem["attribute"]) == ("/World/Looks/Glitter",
                                                      "inputs:sparkle:method")
    assert Path(problem["layer"]) == path
    message = problem["message"]
    assert "SparkleDeliot2023API" in message and "inputs:sparkle:deliot:screenSpaceScale" in message
    fix = f"usdsparkle author {path} --material /World/Looks/Glitter --set method=deliot2023"
    assert fix in message and 'ApplyAPI("SparkleDeliot2023API")' in message
    assert run("--strict", str(path)).exit_code == 1
    result = CliRunner().invoke(cli, fix.split()[1:], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    assert "SparkleDeliot2023API" in result.output
    assert problems_of(path) == (0, [])


def test_hybrid_needs_its_own_api_beside_the_deliot_one(tmp_path):
    material = 'token inputs:sparkle:method = "hybrid"'
    schemas = '"SparkleMaterialAPI", "SparkleDeliot2023API"'
    _, problems = problems_of(write(tmp_path, scene(material, material_schemas=schemas)))
    (problem,) = problems
    assert problem["rule"] == P.rule_name("SparkleMethodAPI")
    assert "declared by SparkleHybridAPI, not applied" in problem["message"]
    schemas = '"SparkleMaterialAPI", "SparkleHybridAPI"'  # it includes the Deliot API
    assert problems_of(write(tmp_path, scene(material, material_schemas=schemas))) == (0, [])


def test_unread_peer_inputs_are_each_named_and_the_read_ones_are_not(tmp_path):
    material = ('token inputs:sparkle:method = "deliot2023"\n'
                '            float inputs:sparkle:deliot:screenSpaceScale = 2\n'
                '            float inputs:sparkle:zirr:microRoughness = 0.2\n'
                '            float inputs:sparkle:hybrid:transitionDistance = 3')
    schemas = '"SparkleMaterialAPI", "SparkleDeliot2023API"'
    path = write(tmp_path, scene(material, material_schemas=schemas))
    code, problems = problems_of(path)
    assert code == 0
    assert {p["rule"] for p in problems} == {P.rule_name("SparkleUnreadMethodInput")}
    assert sorted(p["attribute"] for p in problems) == [
        "inputs:sparkle:hybrid:transitionDistance", "inputs:sparkle:zirr:microRoughness"]
    zirr = next(p for p in problems if "zirr" in p["attribute"])
    assert Path(zirr["layer"]) == path and zirr["prim"] == "/World/Looks/Glitter"
    assert "input of zirr2016 (SparkleZirr2016API)" in zirr["message"]
    assert "method is deliot2023" in zirr["message"] and "--set method=zirr2016" in zirr["message"]


@pytest.mark.parametrize("method, schemas, unread", [
    ("multigrid", '"SparkleMaterialAPI", "SparkleDeliot2023API"', ["SparkleDeliot2023API"]),
    # the hybrid's API brings the Deliot one as a built-in: only the hybrid's is named
    ("multigrid", '"SparkleMaterialAPI", "SparkleHybridAPI"', ["SparkleHybridAPI"]),
    ("deliot2023", '"SparkleMaterialAPI", "SparkleHybridAPI"', ["SparkleHybridAPI"]),
    ("hybrid", '"SparkleMaterialAPI", "SparkleDeliot2023API", "SparkleHybridAPI"', []),
])
def test_a_method_api_on_a_material_whose_method_ignores_it_is_named(tmp_path, method, schemas,
                                                                    unread):
    material = f'token inputs:sparkle:method = "{method}"'
    path = write(tmp_path, scene(material, material_schemas=schemas))
    code, problems = problems_of(path)
    assert code == 0 and {p["rule"] for p in problems} <= {
        P.rule_name("SparkleUnreadMethodInput")}
    named = [p["message"].split(" ", 1)[0] for p in problems]
    assert named == unread, problems
    for problem in problems:
        assert problem["attribute"] is None and Path(problem["layer"]) == path
        assert f"but inputs:sparkle:method is {method}" in problem["message"]
        assert f'prim.RemoveAPI("{unread[0]}")' in problem["message"]


def test_method_rules_follow_a_time_sampled_method(tmp_path):
    """The method token keyed from multigrid to zirr2016 at frame 10: the missing API is
    reported at time 10, the zirr input as unread at the multigrid time."""
    material = ('token inputs:sparkle:method.timeSamples = {1: "multigrid", 10: "zirr2016"}\n'
                '            float inputs:sparkle:zirr:microRoughness = 0.2')
    _, problems = problems_of(write(tmp_path, scene(material)))
    found = sorted((p["rule"].split(":")[-1], p["time"]) for p in problems)
    assert found == [("SparkleMethodAPI", 10.0), ("SparkleUnreadMethodInput", 1.0)], problems
