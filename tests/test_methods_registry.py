"""The method registry (usdsparkle/core/methods.py) is the one place a method is described: its
names appear as string literals nowhere else in the library, the core loads neither pxr nor
moderngl, and what the registry says is what the renderer, the reference and validation do."""
from __future__ import annotations

import ast
import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import pytest

from usdsparkle.core import methods
from usdsparkle.core.params import PARAMETERS

REPO = Path(__file__).resolve().parents[1]
REGISTRY = REPO / "usdsparkle" / "core" / "methods.py"
# "none" is also plain English in USD (subdivisionScheme "none", a colour of "none"), so only
# the names of methods that draw a sparkle are held to the rule.
NAMES = {m.name for m in methods.all_methods() if m.sparkles}


# Where a method name may stand inside a key: a schema input ("hybrid:transitionDistance")
# and a shader file name ("deliot2023.glsl").
ALLOWED = sorted({p.name for p in PARAMETERS} | {f"{n}.glsl" for n in NAMES}, key=len,
                 reverse=True)


def _names_in(text: str) -> set[str]:
    for allowed in ALLOWED:
        text = text.replace(allowed, " ")
    return NAMES & set(re.findall(r"[A-Za-z0-9_]+", text))


def _literals(path: Path) -> list[tuple[int, str]]:
    """(line, value) of every string constant (f-string parts too) that is a method name or
    holds one in a key or label without spaces ("multigrid/wang2016", "multigrid:uber");
    text with spaces (messages, docs, help) may name methods."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [(node.lineno, node.value) for node in ast.walk(tree)
            if isinstance(node, ast.Constant) and isinstance(node.value, str)
            and not re.search(r"\s", node.value) and _names_in(node.value)]


def _library_files() -> list[Path]:
    return sorted(list((REPO / "usdsparkle").rglob("*.py")) + list((REPO / "cli").rglob("*.py")))


def test_method_names_are_literals_only_in_the_registry():
    found = [f"{p.relative_to(REPO)}:{line}: {value!r}" for p in _library_files()
             if p != REGISTRY for line, value in _literals(p)]
    assert not found, ("a method name written out outside usdsparkle/core/methods.py: read it "
                       "from the registry (methods.get(name), a record's fields):\n"
                       + "\n".join(found))


def test_the_literal_check_can_fail(tmp_path):
    bad = tmp_path / "bad.py"
    bad.write_text('if method == "wang2016":\n    pass\nlabel = f"x{1}"\n'
                   'key = f"multigrid:quality={q}"\nfile = "deliot2023.glsl"\n'
                   'name = "hybrid:transitionDistance"\ntext = "the hybrid method"\n')
    assert _literals(bad) == [(1, "wang2016"), (4, "multigrid:quality=")]
    assert len(_literals(REGISTRY)) >= len(NAMES)


# every module of the core package (a new one is covered without editing this list)
CORE_MODULES = sorted(f"usdsparkle.core.{p.stem}"
                      for p in (REPO / "usdsparkle" / "core").glob("*.py") if p.stem != "__init__")


@pytest.mark.parametrize("module", ["usdsparkle.core", *CORE_MODULES, "usdsparkle.stiff_cases"])
def test_core_and_stiff_cases_load_neither_pxr_nor_moderngl(module):
    code = (f"import sys, {module}; print(sorted({{m.split('.')[0] for m in sys.modules}} & "
            "{'pxr', 'moderngl', 'glcontext'}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", f"{module} loads {out.stdout.strip()}"


def test_the_schema_tokens_are_the_registry():
    from usdsparkle.core.params import METHODS, SPEC_BY_NAME
    assert METHODS == methods.names()
    assert SPEC_BY_NAME["method"].tokens == methods.names()
    text = (REPO / "schemas" / "schema.usda").read_text()
    assert f"allowedTokens = [{', '.join(repr(n).replace(chr(39), chr(34)) for n in METHODS)}]" \
        in text


def test_every_method_record_points_at_what_exists():
    shaders = REPO / "shaders"
    for m in methods.all_methods():
        if m.shader is not None:
            assert (shaders / m.shader).is_file(), m
            body = "".join(p.read_text() for p in shaders.glob("*.glsl"))
            for switch in m.shader_defines:
                assert f"#if {switch}" in body or f"&& {switch}" in body, (m.name, switch)
        for target in (m.reference, m.uniforms, m.bound):
            if target is not None:
                assert callable(methods.resolve(target)), (m.name, target)
        assert (m.bound is not None) == m.glint, m.name  # stability bounds every glint term
        assert not m.layers or m.multigrid, m.name


def test_fixed_counts_agree_between_renderer_reference_and_validation():
    """wang2016's one grid and one seed (the drift issue 12 found: validation counted
    seedCount seeds) come from one record for all three."""
    from usdsparkle.core.params import SparkleParams
    from usdsparkle.reference.image import effective_params
    from testscenes import sparkle_quad_scene
    from usdsparkle.validation.sparkle_rules import drawn_flake_layers
    from usdsparkle.render.renderer import sparkle_variant_fields

    authored = SparkleParams(seed_count=5, grid_count=2)
    for m in methods.all_methods():
        fields = sparkle_variant_fields(authored, m.name)
        seeds, grids = drawn_flake_layers(m.name, 5, 2)
        if m.multigrid:
            assert (fields["grid_count"], fields["seed_count"]) == (grids, seeds), m.name
            scene = sparkle_quad_scene(authored.replace(method=m.name))
            run = effective_params(scene, scene.meshes[0], None)
            if not m.glint:
                assert (run.grid_count, run.seed_count) == (grids, seeds), m.name
        else:
            assert (seeds, grids) == (0, 0)
    assert drawn_flake_layers(methods.WANG.name, 5, 2) == (1, 1)


def test_register_refuses_a_known_name():
    with pytest.raises(ValueError, match="already registered"):
        methods.register(methods.PAPER)
    with pytest.raises(KeyError, match="known: multigrid"):
        methods.get("nosuchmethod")


def test_the_glint_shaders_light_kinds_are_the_records():
    """shaders/glints.glsl's GLINT_POINT_LIGHTS / GLINT_AREA_LIGHTS come from `light_kinds`."""
    from usdsparkle.render.variants import VariantKey, glint_light_switches

    assert glint_light_switches(methods.DELIOT) == {"GLINT_POINT_LIGHTS": 1, "GLINT_AREA_LIGHTS": 0}
    assert glint_light_switches(methods.ZIRR) == {"GLINT_POINT_LIGHTS": 1, "GLINT_AREA_LIGHTS": 1}
    for m in methods.all_methods():
        defines = VariantKey(method=m.name, lights=(1, 0, 1, 0, 0)).defines()
        assert defines["GLINT_AREA_LIGHTS"] == int(set(methods.AREA_LIGHT_KINDS)
                                                   <= set(m.light_kinds)), m.name
    half = dataclasses.replace(methods.ZIRR, light_kinds=methods.POINT_LIGHT_KINDS + ("rect",))
    with pytest.raises(ValueError, match="rect, disk or none"):
        glint_light_switches(half)
