"""The hostile corpus (tests/hostile_corpus.py: bad/ and clean/, generated here) through
render, validate and author: the documented exit code, a message naming file, prim, attribute
and time, no traceback, no partial output, the input byte-identical afterwards; and the one
rule: whatever render drops, repairs or refuses, validate reports in the same words.

tests/baselines/hostile_validate.txt is the baseline of `validate` over the whole corpus
(paths relative to the corpus), tests/baselines/hostile_render/<case>.txt what `render` says of
each bad case (its warning, error and failed-frame lines): set USDSPARKLE_UPDATE_BASELINES=1 to
rewrite them. numpy RuntimeWarnings are errors here: none may reach the user.
"""
from __future__ import annotations

import json
import os
import re
from pathlib import Path

import pytest

from hostile_corpus import CASES, CLEAN, write_corpus
from usdsparkle_cli.main import cli

BASELINE = Path(__file__).parent / "baselines" / "hostile_validate.txt"
RENDER_BASELINES = Path(__file__).parent / "baselines" / "hostile_render"
CASE_BY_NAME = {c.name: c for c in CASES}

pytestmark = pytest.mark.filterwarnings("error::RuntimeWarning")


def check_baseline(path: Path, text: str) -> None:
    """`text` equals the baseline file (rewritten with USDSPARKLE_UPDATE_BASELINES=1)."""
    if os.environ.get("USDSPARKLE_UPDATE_BASELINES"):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    assert path.is_file(), f"{path}: no baseline; run with USDSPARKLE_UPDATE_BASELINES=1"
    assert text == path.read_text(), f"{path.name}: output changed; see the diff above"


def said(output: str, **folders: Path) -> str:
    """What render said, for a baseline: its warning, error and failed-frame lines, with each
    folder given written as <name> (no timings or progress lines)."""
    lines = [line for line in output.splitlines()
             if line.startswith(("warning: ", "Error: ", "failed: "))]
    text = "\n".join(lines) + "\n"
    for name, folder in folders.items():
        text = text.replace(str(folder), f"<{name}>")
    return text


@pytest.fixture(scope="module")
def corpus(tmp_path_factory):
    root = tmp_path_factory.mktemp("corpus")
    paths = write_corpus(root)
    snapshot = {p: p.read_bytes() for p in root.rglob("*") if p.is_file()}
    yield root, paths
    # Nothing a command did changed or added a file in the corpus.
    assert {p: p.read_bytes() for p in root.rglob("*") if p.is_file()} == snapshot


def invoke(cli_runner, *args):
    result = cli_runner.invoke(cli, [str(a) for a in args])
    assert "Traceback" not in result.output, result.output
    assert not isinstance(result.exception, Exception) or isinstance(result.exception,
                                                                     SystemExit), result.output
    return result


def render(cli_runner, scene: Path, out_dir: Path, frames: str | None = None):
    args = ["render", scene, "-o", out_dir / "img.exr", "--resolution", "32x18"]
    if frames:
        args += ["--frames", frames]
    return invoke(cli_runner, *args)


def validate_json(cli_runner, scene: Path, *extra) -> tuple[int, list[dict]]:
    result = invoke(cli_runner, "validate", "--format", "json", *extra, scene)
    (entry,) = json.loads(result.stdout)["files"]
    return result.exit_code, entry["problems"]


@pytest.mark.gl
@pytest.mark.parametrize("name", sorted(CASE_BY_NAME))
def test_render_on_bad_input(cli_runner, corpus, tmp_path, name):
    case = CASE_BY_NAME[name]
    out = tmp_path / "out"
    out.mkdir()
    result = render(cli_runner, corpus[1][f"bad/{name}"], out, case.frames)
    assert result.exit_code == case.render_exit, result.output
    assert case.render_says in result.output
    if case.render_says:  # the message names file, prim, attribute and time
        scene = str(corpus[1][f"bad/{name}"])
        (line, *_) = [ln for ln in result.output.splitlines() if case.render_says in ln]
        assert scene in line and case.prim in line and "at time" in line, line
        assert case.attribute is None or case.attribute in line, line
    if case.render_exit:
        assert not list(out.iterdir()), "a refused render must write nothing"
        assert case.prim in result.output
        if case.attribute and case.render_exit == 2:
            assert case.attribute in result.output
    if case.render_exit == 1:
        assert re.search(r"\d+ of \d+ pixels are NaN or Inf", result.output)
        assert "nothing written" in result.output
    if case.render_exit == 0:
        assert [p.name for p in out.iterdir()] == ["img.exr"]  # no temporary left
    check_baseline(RENDER_BASELINES / f"{name}.txt",
                   said(result.output, corpus=corpus[0], out=out))


@pytest.mark.parametrize("name", sorted(CASE_BY_NAME))
def test_validate_reports_every_bad_case(cli_runner, corpus, name):
    case = CASE_BY_NAME[name]
    code, problems = validate_json(cli_runner, corpus[1][f"bad/{name}"])
    assert code == (1 if case.severity == "error" else 0)
    matching = [p for p in problems if p["prim"] == case.prim
                and (case.attribute is None or p["attribute"] == case.attribute)
                and case.validate_says in p["message"] and p["severity"] == case.severity]
    assert matching, problems
    if case.time is not None:
        assert any(p["time"] == case.time for p in matching)


@pytest.mark.parametrize("name", sorted(CLEAN))
def test_clean_files_pass_validate(cli_runner, corpus, name):
    code, problems = validate_json(cli_runner, corpus[1][f"clean/{name}"])
    assert code == 0 and [p for p in problems if p["severity"] != "info"] == [], problems


@pytest.mark.gl
@pytest.mark.parametrize("name", sorted(CLEAN))
def test_clean_files_render_without_warnings(cli_runner, corpus, tmp_path, name):
    result = render(cli_runner, corpus[1][f"clean/{name}"], tmp_path)
    assert result.exit_code == 0 and "warning" not in result.output, result.output


_AT_TIME = re.compile(r" \(?at time [-+0-9.eE]+\)?")


def render_findings(output: str, scene: Path) -> list[str]:
    """What render said it dropped, repaired or refused: the text of each warning and error,
    without the file, prim and time (validate puts those in fields of its own)."""
    found = []
    for line in output.splitlines():
        if line.startswith("warning: "):  # "warning: FILE: /Prim: ..." (always the file)
            assert line.startswith(f"warning: {scene}: ") or ".mtlx" in line, line
            text = line[len("warning: "):].removeprefix(f"{scene}: ")
        elif line.startswith("Error: "):
            text = line[len("Error: "):].removeprefix(f"{scene}: ")
        elif line.startswith("failed: frame "):  # a listed frame: "failed: frame T (PATH): ..."
            text = line.split("): ", 1)[1].removeprefix(f"{scene}: ")
        else:
            continue
        if any(w in text for w in ("pixels are NaN or Inf", "the image is empty",
                                   "frames failed")):
            continue  # about the image or the run, whose cause is a finding of its own
        for part in re.split(r"; (?=/)", text):  # several refused values in one error
            part = _AT_TIME.sub("", part)
            found.append(re.sub(r"^/[^ ]*?: ", "", part))
    return found


@pytest.mark.gl
@pytest.mark.parametrize("name", sorted(CASE_BY_NAME))
def test_the_one_rule_validate_reports_what_render_does(cli_runner, corpus, tmp_path, name):
    case = CASE_BY_NAME[name]
    scene = corpus[1][f"bad/{name}"]
    result = render(cli_runner, scene, tmp_path, case.frames)
    findings = render_findings(result.output, scene)
    if case.render_exit or case.render_says:
        assert findings, result.output  # every bad case that render notices says so
    _, problems = validate_json(cli_runner, scene)
    messages = [_AT_TIME.sub("", p["message"]) for p in problems]
    for finding in findings:
        assert any(finding in m for m in messages), (finding, messages)


def test_validate_baseline(cli_runner, corpus):
    root, paths = corpus
    cwd = os.getcwd()
    os.chdir(root)
    try:
        result = invoke(cli_runner, "validate", *(Path(k) / "scene.usda" for k in sorted(paths)))
    finally:
        os.chdir(cwd)
    text = result.stdout.replace(str(root), "<corpus>")
    if os.environ.get("USDSPARKLE_UPDATE_BASELINES"):
        BASELINE.parent.mkdir(exist_ok=True)
        BASELINE.write_text(text)
    assert text == BASELINE.read_text(), "validate output changed; see the diff above"
    assert result.exit_code == 1


def test_junit_has_file_time_and_grouped_class_names(cli_runner, corpus, tmp_path):
    import xml.etree.ElementTree as ET
    scene = corpus[1]["bad/sparkle_misspelled_input"]
    result = invoke(cli_runner, "validate", "--format", "junit", scene)
    root = ET.fromstring(result.stdout)
    (suite,) = root.iter("testsuite")
    assert suite.get("file") == str(scene) and float(suite.get("time")) > 0
    for case in suite.iter("testcase"):
        assert case.get("file") == str(scene)
        assert "/" not in case.get("classname") and case.get("classname").endswith("scene_usda")
    failing = [c for c in suite.iter("testcase") if c.find("failure") is not None]
    assert [c.get("name") for c in failing] == ["usdsparkle.validation:SparkleUnknownInput"]


def test_ignore_and_config(cli_runner, corpus, tmp_path):
    scene = corpus[1]["bad/sparkle_misspelled_input"]
    code, problems = validate_json(cli_runner, scene, "--ignore", "SparkleUnknownInput")
    assert code == 0 and not [p for p in problems if "sclae" in p["message"]]
    config = tmp_path / "ignores.toml"
    config.write_text('[[ignore_in]]\nfiles = "*/sparkle_misspelled_input/*"\n'
                      'rules = ["usdsparkle.validation:SparkleUnknownInput"]\n')
    assert validate_json(cli_runner, scene, "--config", config)[0] == 0
    assert validate_json(cli_runner, corpus[1]["bad/sparkle_quality_unknown"], "--config",
                         config)[0] == 1  # the glob does not match that file
    for bad_args, words in ((["--ignore", "SparkleTypo"], "unknown rule"),
                            (["--config", tmp_path / "missing.toml"], "cannot read")):
        result = invoke(cli_runner, "validate", *bad_args, scene)
        assert result.exit_code == 2 and words in result.output


def test_no_variants_skips_unselected_variants(cli_runner, corpus):
    scene = corpus[1]["bad/sparkle_in_unselected_variant"]
    assert validate_json(cli_runner, scene)[0] == 1
    assert validate_json(cli_runner, scene, "--no-variants")[0] == 0


def test_crash_inside_a_rule_is_an_internal_error_and_the_run_goes_on(cli_runner, corpus,
                                                                     monkeypatch, tmp_path):
    import dataclasses
    import xml.etree.ElementTree as ET

    from usdsparkle.validation import rules as rules_module

    def crash(prim, time_range):
        raise KeyError("quality")
    broken = tuple(dataclasses.replace(r, function=crash) if r.short_name == "SparkleInputRange"
                   else r for r in rules_module.RULES)
    monkeypatch.setattr(rules_module, "RULES", broken)  # the registered validators run these
    report = tmp_path / "report.xml"
    scenes = [corpus[1]["clean/base"], corpus[1]["bad/sparkle_misspelled_input"]]
    result = invoke(cli_runner, "validate", "--format", "junit", "-o", report, *scenes)
    assert result.exit_code == 1
    root = ET.parse(report).getroot()
    assert root.get("errors") == "2"  # one JUnit <error> per file: the checker crashed
    errors = [e for e in root.iter("error") if "SparkleInputRange" in e.get("message")]
    assert len(errors) == 2 and all("KeyError" in e.text for e in errors)
    assert "SparkleUnknownInput" in report.read_text()  # the other rules still ran


@pytest.mark.gl
@pytest.mark.parametrize("args, code, words", [
    (["--exposure", "1e6"], 2, "--exposure 1e+06: must be a finite number"),
    (["--exposure", "nan"], 2, "--exposure nan"),
    (["--resolution", "20000x20000"], 2, "GL_MAX_"),
    (["--resolution", "4096x2304", "--ssaa", "8"], 2, "32768x18432 samples"),
    (["--frames", "inf"], 2, "--frames 'inf': not a frame spec"),
    (["--frames", "1:"], 2, "--frames '1:': not a frame spec"),
    (["--frames", "1:1e8"], 2, "more than the maximum"),
    (["--half", "--exposure", "24"], 1, "half-float maximum"),
])
def test_hostile_render_options(cli_runner, corpus, tmp_path, args, code, words):
    out = tmp_path / "out"
    out.mkdir()
    result = invoke(cli_runner, "render", corpus[1]["clean/base"], "-o", out / "img.#.exr",
                    "--resolution", "32x18", *args)
    assert result.exit_code == code, result.output
    assert words in result.output
    assert not list(out.iterdir())


@pytest.mark.gl
def test_missing_output_folder_needs_mkdir(cli_runner, corpus, tmp_path):
    target = tmp_path / "a" / "b" / "img.png"
    scene = corpus[1]["clean/base"]
    result = invoke(cli_runner, "render", scene, "-o", target, "--resolution", "16x9")
    assert result.exit_code == 2 and "--mkdir" in result.output
    assert not (tmp_path / "a").exists()
    result = invoke(cli_runner, "render", scene, "-o", target, "--resolution", "16x9", "--mkdir")
    assert result.exit_code == 0 and target.is_file()


@pytest.mark.gl
def test_render_names_every_invalid_sparkle_value_of_the_frame_with_its_time(cli_runner, corpus,
                                                                            tmp_path):
    result = render(cli_runner, corpus[1]["bad/sparkle_every_invalid_value"], tmp_path, "2")
    assert result.exit_code == 2
    assert "/World/Mat.inputs:sparkle:roughnessX: must be > 0, got -1 at time 2" in result.output
    assert "/World/Mat.inputs:sparkle:scale: must be > 0, got -3 at time 2" in result.output


@pytest.mark.gl
def test_an_empty_image_is_a_warning_and_still_written(cli_runner, corpus, tmp_path):
    """Nothing in view (the camera turned away from the quad): exit 0, the image written,
    a warning naming the file and time."""
    scene = tmp_path / "scene.usda"
    scene.write_text(corpus[1]["clean/base"].read_text().replace(
        "double3 xformOp:translate = (0, 0, 3)",
        "double3 xformOp:translate = (0, 0, 3)\n        float xformOp:rotateY = 180").replace(
        'uniform token[] xformOpOrder = ["xformOp:translate"]\n        float focalLength',
        'uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateY"]\n'
        '        float focalLength'))
    result = invoke(cli_runner, "render", scene, "-o", tmp_path / "img.png", "--resolution",
                    "32x18")
    assert result.exit_code == 0, result.output
    assert re.search(rf"^warning: {re.escape(str(scene))}: .*img\.png: at time 1: the image "
                     r"is empty", result.output, re.M), result.output
    assert (tmp_path / "img.png").is_file()


def test_stability_json_needs_mkdir(cli_runner, tmp_path):
    target = tmp_path / "missing" / "stability.json"
    result = invoke(cli_runner, "stability", "--json", target)
    assert result.exit_code == 2 and "--mkdir" in result.output
    assert not target.parent.exists()


@pytest.mark.parametrize("name", sorted(CASE_BY_NAME))
def test_author_on_bad_input_never_corrupts_the_layer(cli_runner, corpus, tmp_path, name):
    """author edits a copy of each bad file: it succeeds with a layer USD still opens, or
    refuses (exit 2) with the file unchanged; never a traceback."""
    import shutil
    from pxr import Usd
    folder = tmp_path / name
    shutil.copytree(corpus[1][f"bad/{name}"].parent, folder)
    scene = folder / "scene.usda"
    before = scene.read_bytes()
    result = invoke(cli_runner, "author", scene, "--material", "/World/Mat", "--set", "scale=2",
                    "--bind", "/World/quad")
    assert result.exit_code in (0, 2), result.output
    if result.exit_code:
        assert scene.read_bytes() == before and "/World" in result.output
    else:
        stage = Usd.Stage.Open(str(scene))
        assert stage.GetPrimAtPath("/World/Mat").GetAttribute("inputs:sparkle:scale").Get() == 2
    assert sorted(p.name for p in folder.iterdir()) == sorted(
        p.name for p in corpus[1][f"bad/{name}"].parent.iterdir())


# Every warning the renderer itself adds (not the loader's, which validate's RenderReadiness
# gets by running the loader), by the words of its call site: either validate reports it (the
# corpus case that shows it), or why it is left to render alone. A new renderer warning fails
# test_every_renderer_warning_has_a_validate_counterpart until it is listed here.
RENDERER_WARNINGS = {
    "texture_without_uvs_message": "case texture_without_st",
    "unreadable_texture_message": "case corrupt_texture",
    "too_many_lights_message": "case lights_beyond_one_draw",
    "MaterialX shading uses the first": "exempt: MaterialX drawing (issue 16)",
    "MaterialX image unreadable": "exempt: MaterialX drawing (issue 16)",
    "drawn through its UsdPreviewSurface": "exempt: a MaterialX program that fails to "
                                           "generate or compile (issue 16)",
    "rest_pose_problem": "test test_primvar_limits_are_reported_as_render_says_them",
    "uniform dome used": "exempt: the loader reads and checks a dome texture (validate "
                         "reports what it finds); the renderer warns only if the file "
                         "changed since (issue 16)",
}


def _renderer_warning_sites() -> list[str]:
    import ast
    sites = []
    for path in sorted((Path(__file__).parents[1] / "usdsparkle" / "render").glob("*.py")):
        source = path.read_text()
        for node in ast.walk(ast.parse(source)):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr in ("append", "extend")
                    and isinstance(node.func.value, ast.Name)
                    and node.func.value.id == "warnings"):
                sites.append(f"{path.name}: {ast.get_source_segment(source, node)}")
    return sites


def test_every_renderer_warning_has_a_validate_counterpart():
    sites = _renderer_warning_sites()
    assert len(sites) >= len(RENDERER_WARNINGS)  # the scan finds the call sites
    unlisted = [s for s in sites if not any(k in s for k in RENDERER_WARNINGS)]
    assert not unlisted, f"renderer warnings validate does not report: {unlisted}"
    for key, where in RENDERER_WARNINGS.items():
        assert any(key in s for s in sites), f"{key!r} is no longer a renderer warning"
        if where.startswith("case "):  # its one-rule test shows validate reports it
            assert where[len("case "):] in CASE_BY_NAME, where


def _many_lights_stage(path, kind: str, size: str, count: int):
    """The base scene lit by `count` lights of `kind` in a grid 1 m above its quad."""
    from hostile_corpus import scene_text
    from pxr import Usd
    path.write_text(scene_text(light="".join(f"""
    def {kind} "l{i}" {{
        float inputs:intensity = 20
        {size}
        double3 xformOp:translate = ({(i % 20) * 0.05 - 0.5:.2f}, {(i // 20) * 0.05 - 0.4:.2f}, 1)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }}""" for i in range(count))))
    return Usd.Stage.Open(str(path))


def test_tiled_sphere_lights_are_not_reported_as_beyond_one_draw(tmp_path):
    """300 sphere lights on one draw are tiled by render (each tile a cut of the light tree),
    so none is left out and validate must not say so; 300 rect lights are not tiled."""
    from pxr import UsdValidation
    from usdsparkle.validation.render_rules import check_render_readiness

    said = {}
    for kind, size in (("SphereLight", "float inputs:radius = 0.02"),
                       ("RectLight", "float inputs:width = 0.05\n        float inputs:height = 0.05")):
        stage = _many_lights_stage(tmp_path / f"{kind}.usda", kind, size, 300)
        problems = check_render_readiness(stage, UsdValidation.ValidationTimeRange())
        said[kind] = [p.message for p in problems if "lights reach it" in p.message]
    assert said["SphereLight"] == []
    assert said["RectLight"] == ["300 lights reach it, only the 256 strongest are used"]


@pytest.mark.gl
def test_sphere_lights_beyond_the_tree_are_reported_as_render_says(tmp_path):
    """More sphere lights than the node block's tree holds (TILED_MAX_LIGHTS): render keeps
    the flat loop and its strongest MAX_LIGHTS, so validate says what render says (both
    decide tiling with scene/light_reach.tiles_lights); one fewer than the limit is tiled."""
    from pxr import UsdValidation
    from usdsparkle.render.renderer import Renderer
    from usdsparkle.scene import StageScene
    from usdsparkle.scene.light_reach import MAX_LIGHTS, TILED_MAX_LIGHTS
    from usdsparkle.validation.render_rules import check_render_readiness

    renderer = Renderer(32, 24)
    try:
        for count, tiled in ((TILED_MAX_LIGHTS + 1, False), (TILED_MAX_LIGHTS, True)):
            stage = _many_lights_stage(tmp_path / f"s{count}.usda", "SphereLight",
                                       "float inputs:radius = 0.02", count)
            problems = check_render_readiness(stage, UsdValidation.ValidationTimeRange())
            validate_says = [p.message for p in problems if "lights reach it" in p.message]
            renderer.render(StageScene(stage).frame(1.0))
            render_says = [w.partition(": ")[2] for w in renderer.stats.warnings
                           if "lights reach it" in w]
            assert [k.light_tiles for k in renderer.stats.variant_keys] == [tiled]
            expected = [] if tiled else [
                f"{count} lights reach it, only the {MAX_LIGHTS} strongest are used"]
            assert validate_says == render_says == expected
    finally:
        renderer.release()


@pytest.mark.gl
def test_primvar_limits_are_reported_as_render_says_them(tmp_path):
    """A skinned mesh with an object-space sparkle and N varying primvar inputs. 5 inputs
    (11 floats) fit; 7 (13 floats, 4 vec4 attributes) leave no room for the rest pose, so the
    sparkle follows the deformed mesh; 11 (17 floats) also overflow the packing, so the last
    input takes its primvar's first value. Render warns, and validate says the same words."""
    import numpy as np
    from pxr import Sdf, UsdGeom, UsdShade, UsdValidation
    from test_skinning import skinned_bar_stage
    from usdsparkle.material import apply_sparkle
    from usdsparkle.scene.primvar_inputs import PRIMVAR_INPUTS
    from usdsparkle.render.renderer import Renderer
    from usdsparkle.scene import StageScene
    from usdsparkle.validation.render_rules import check_render_readiness

    inputs = list(PRIMVAR_INPUTS.items())
    said = {}
    for count in (5, 7, len(inputs)):
        stage = skinned_bar_stage(tmp_path / f"bar{count}.usda", blend_shape=False)
        material = UsdShade.Material.Define(stage, "/Char/Mat")
        apply_sparkle(material.GetPrim(), {})
        surface = UsdShade.Shader.Define(stage, "/Char/Mat/PS")
        surface.CreateIdAttr("UsdPreviewSurface")
        material.CreateSurfaceOutput().ConnectToSource(surface.ConnectableAPI(), "surface")
        mesh = UsdGeom.Mesh(stage.GetPrimAtPath("/Char/Bar"))
        n = len(mesh.GetPointsAttr().Get())
        for k, (name, width) in enumerate(inputs[:count]):
            kind = Sdf.ValueTypeNames.Float3 if width == 3 else Sdf.ValueTypeNames.Float
            reader = UsdShade.Shader.Define(stage, f"/Char/Mat/read_{name}")
            reader.CreateIdAttr(f"UsdPrimvarReader_float{3 if width == 3 else ''}")
            reader.CreateInput("varname", Sdf.ValueTypeNames.String).Set(f"pv{k}")
            surface.CreateInput(name, Sdf.ValueTypeNames.Color3f if width == 3
                                else Sdf.ValueTypeNames.Float).ConnectToSource(
                reader.CreateOutput("result", kind))
            values = np.linspace(0.1, 0.9, n)  # varying: fed per vertex
            pv = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar(
                f"pv{k}", Sdf.ValueTypeNames.Float3Array if width == 3
                else Sdf.ValueTypeNames.FloatArray, UsdGeom.Tokens.vertex)
            pv.Set([(v, v, v) for v in values] if width == 3 else list(values))
        UsdShade.MaterialBindingAPI.Apply(mesh.GetPrim()).Bind(material)
        scene = StageScene(stage).frame(5.0)
        renderer = Renderer(32, 32)
        try:
            renderer.render(scene)
            render_says = sorted(w for w in renderer.stats.warnings if "per-vertex primvar" in w)
        finally:
            renderer.release()
        problems = check_render_readiness(stage, UsdValidation.ValidationTimeRange())
        said[count] = (render_says, sorted(f"{p.prim}: {p.message}" for p in problems
                                           if "per-vertex primvar" in p.message))
    assert said[5] == ([], []), said
    for count, phrases in ((7, ["rest pose"]), (len(inputs), ["rest pose", "first value"])):
        render_says, validate_says = said[count]
        assert len(render_says) == len(phrases) and all(
            any(p in w for w in render_says) for p in phrases), said
        assert render_says == validate_says, said
