"""Randomised hostile input (hypothesis): valid scenes of tests/hostile_corpus.py with their
types, values (NaN, Inf, huge), counts and indices mutated, through render, validate and
author. Each must exit 0, 1 or 2 without a traceback, leave no partial output, leave the input
byte-identical (author: unless it succeeded, and then the layer still opens), and validate
must report every finding render prints, and an error whenever render refuses (exit 1 or 2).

Lights of every kind get their sizes mutated, PointInstancers their positions and indices.
The examples are derandomized so CI runs the same 25 every time; to search further, drop
`derandomize` and raise `max_examples` locally (200 random examples found nothing more after
the string-typed-value fix).
"""
from __future__ import annotations

import json
import tempfile
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pxr import Usd

from hostile_corpus import _INSTANCER, _camera, _light, _material, _mesh, scene_text
from test_hostile_inputs import _AT_TIME, render_findings
from usdsparkle_cli.main import cli

pytestmark = [pytest.mark.gl, pytest.mark.filterwarnings("error::RuntimeWarning")]

NUMBERS = st.one_of(st.sampled_from(["nan", "inf", "-inf", "0", "-1", "1e38", "3e38", "1e-30"]),
                    st.floats(-10, 10, allow_nan=False).map(lambda x: f"{x:.3g}"))


def _vec3(values) -> str:
    return "(" + ", ".join(values) + ")"


POINT = st.lists(NUMBERS, min_size=3, max_size=3).map(_vec3)
GOOD_POINTS = ["(-0.5, -0.5, 0)", "(0.5, -0.5, 0)", "(0.5, 0.5, 0)", "(-0.5, 0.5, 0)"]


@st.composite
def mutated_scene(draw) -> str:
    """The clean base scene with one to three of its parts mutated."""
    parts = {}
    kinds = draw(st.sets(st.sampled_from(["points", "topology", "normals", "sparkle", "light",
                                          "camera", "shaped_light", "instancer"]),
                         min_size=1, max_size=3))
    mesh = {}
    if "points" in kinds:
        points = draw(st.lists(st.one_of(st.just(None), POINT), min_size=3, max_size=5))
        mesh["points"] = "[" + ", ".join(p or GOOD_POINTS[i % 4] for i, p in
                                         enumerate(points)) + "]"
    if "topology" in kinds:
        mesh["counts"] = draw(st.sampled_from(["[4]", "[3]", "[5]", "[4, 1]", "[]", "[-1]"]))
        indices = draw(st.lists(st.integers(-2, 6), min_size=0, max_size=6))
        mesh["indices"] = "[" + ", ".join(map(str, indices)) + "]"
    if "normals" in kinds:
        normal = draw(POINT)
        scalar = draw(st.booleans())
        mesh["extra"] = (f"        normal3f normals = {normal}" if scalar else
                         f"        normal3f[] normals = [{normal}, {normal}, {normal}, {normal}]"
                         f" (\n            interpolation = \"vertex\"\n        )")
    if mesh:
        parts["mesh"] = _mesh(**mesh)
    if "sparkle" in kinds:
        name = draw(st.sampled_from(["scale", "intensity", "roughnessX", "seedCount", "color",
                                     "quality", "sclae"]))
        kind = draw(st.sampled_from(["float", "int", "string", "color3f", "token"]))
        value = draw(NUMBERS)
        text = {"string": f'"{value}"', "token": '"ultra"', "color3f": _vec3([value] * 3),
                "int": value if value.lstrip("-").isdigit() else "3"}.get(kind, value)
        parts["material"] = _material(f"        {kind} inputs:sparkle:{name} = {text}")
    if "light" in kinds:
        light = _light(f"float inputs:intensity = {draw(NUMBERS)}\n"
                       f"        float inputs:exposure = "
                       f"{draw(st.sampled_from(['0', '10', '200', '2000', 'nan', '-inf']))}")
        if draw(st.booleans()):
            light = light.replace("inputs:radius = 0.1", f"inputs:radius = {draw(NUMBERS)}")
        if draw(st.booleans()):
            light = light.replace("float inputs:intensity", "bool inputs:enableColorTemperature"
                                  f" = 1\n        float inputs:colorTemperature = "
                                  f"{draw(NUMBERS)}\n        float inputs:intensity")
        parts["light"] = light
    if "shaped_light" in kinds:  # a light of another kind with its size inputs mutated
        kind, sizes = draw(st.sampled_from([("RectLight", ("width", "height")),
                                            ("DiskLight", ("radius",)),
                                            ("CylinderLight", ("length", "radius")),
                                            ("DistantLight", ("angle",))]))
        inputs = "\n".join(f"        float inputs:{name} = {draw(NUMBERS)}" for name in sizes)
        parts["extra"] = (f'    def {kind} "shaped" {{\n        float inputs:intensity = 20\n'
                          f"{inputs}\n    }}")
    if "instancer" in kinds:
        count = draw(st.integers(0, 3))
        indices = draw(st.lists(st.integers(-1, 2), min_size=0, max_size=4))
        positions = ", ".join([f"({draw(NUMBERS)}, 0, 0)"] * count)
        parts["extra"] = parts.get("extra", "") + _INSTANCER.format(
            positions=f"[{positions}]", indices="[" + ", ".join(map(str, indices)) + "]")
    if "camera" in kinds:
        parts["camera"] = _camera(focal=draw(NUMBERS), h_aperture=draw(NUMBERS),
                                  scale=draw(st.sampled_from([None, "(1, 1, 1)", "(0, 1, 1)"])))
    return scene_text(**parts)


def _run(runner: CliRunner, *args):
    result = runner.invoke(cli, [str(a) for a in args])
    assert "Traceback" not in result.output, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), \
        repr(result.exception)
    assert result.exit_code in (0, 1, 2), result.output
    return result


@settings(max_examples=25, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(text=mutated_scene())
def test_mutated_scenes_never_crash_lie_or_corrupt(text):
    runner = CliRunner()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scene = folder / "scene.usda"
        scene.write_text(text)
        before = scene.read_bytes()
        out = folder / "out"
        out.mkdir()

        rendered = _run(runner, "render", scene, "-o", out / "img.exr", "--resolution", "16x9")
        written = sorted(p.name for p in out.iterdir())
        assert written == (["img.exr"] if rendered.exit_code == 0 else []), rendered.output

        validated = _run(runner, "validate", "--format", "json", scene)
        problems = json.loads(validated.stdout)["files"][0]["problems"]
        if rendered.exit_code:
            assert validated.exit_code == 1, (rendered.output, problems)
        messages = [_AT_TIME.sub("", p["message"]) for p in problems]
        for finding in render_findings(rendered.output, scene):
            assert any(finding in m for m in messages), (finding, messages)
        assert scene.read_bytes() == before

        authored = _run(runner, "author", scene, "--material", "/World/Mat", "--set", "scale=2")
        if authored.exit_code:
            assert scene.read_bytes() == before
        else:
            assert Usd.Stage.Open(str(scene)), "author left a layer USD cannot open"
        assert sorted(p.name for p in folder.iterdir()) == ["out", "scene.usda"]
