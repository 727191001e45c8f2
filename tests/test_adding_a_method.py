"""docs/adding-a-method.md, done from this file: a toy method is registered (a record, its
shader file tests/toy_method.glsl and its reference `toy_radiance` below), rendered by the GL
renderer and by the float64 reference, and the two agree. Nothing in the library names it.
The page's own text (the record's fields, the names, files and shader entry points it cites)
is checked against the code at the end."""
from __future__ import annotations

import ast
import dataclasses
import importlib
import inspect
import re
from pathlib import Path

import numpy as np
import pytest

from usdsparkle.core import methods
from usdsparkle.core.methods import DIRECTIONAL_LIGHT_KINDS, POINT_LIGHT_KINDS
from usdsparkle.core.pcg import pcg3d
from usdsparkle.gl_reference import reference_sparkle
from usdsparkle.core.params import SparkleParams
from usdsparkle.core.pixel_footprint import surface_coords
from usdsparkle.core.lights import light_irradiance
from usdsparkle.core.vec import dot
from testscenes import sparkle_quad_scene
from usdsparkle.scene.types import LightData

SIZE = 48
TOY_CELLS = 12.0  # cells per metre
SHADER = Path(__file__).resolve().parent / "toy_method.glsl"


def toy_uniforms(params: SparkleParams) -> dict[str, tuple]:
    """The toy's own uniforms (the registry's `uniforms` function)."""
    return {"u_toyCells": (TOY_CELLS, "f4")}


def toy_radiance(P_obj, N_obj, dPx, dPy, P, C, N, T, lights, params) -> np.ndarray:
    """The toy's float64 reference (the registry's `reference` function): colour x intensity
    x sum over lights of E max(N.L, 0) in the lit cells."""
    st, _, _ = surface_coords(P_obj, N_obj, dPx, dPy)
    cell = np.floor(st * TOY_CELLS).astype(np.int64)
    keys = np.stack([cell[:, 0], cell[:, 1], np.full(len(cell), 7)], axis=-1)
    on = (pcg3d(keys)[:, 0] & 1).astype(np.float64)
    out = np.zeros(P.shape)
    for light in methods.get(params.method).split_lights(lights)[0]:  # its light_kinds
        E, L = light_irradiance(light, P, N=N)
        out += (on * np.maximum(dot(N, L), 0.0))[:, None] * E
    return np.asarray(params.color, np.float64) * float(params.intensity) * out


TOY = methods.Method(
    "toycells", "toycells (a test's toy: hashed lit cells)", shader=str(SHADER),
    shader_defines=(methods.METHOD_SLOT,), light_kinds=DIRECTIONAL_LIGHT_KINDS,
    reference=f"{__name__}:toy_radiance", uniforms=f"{__name__}:toy_uniforms")


@pytest.fixture
def toy():
    methods.register(TOY)
    try:
        yield TOY
    finally:
        methods.unregister(TOY.name)


def _rel_l1(a, b):
    return float(np.abs(a - b).sum() / max(np.abs(b).sum(), 1e-12))


@pytest.mark.gl
def test_a_method_registered_from_a_test_file_renders_on_gl_and_the_reference(toy):
    from usdsparkle.render import Renderer

    scene = sparkle_quad_scene(SparkleParams(method=toy.name, color=(1.0, 0.8, 0.6)))
    renderer = Renderer(SIZE, SIZE)
    try:
        gl = renderer.render(scene, aovs=("beauty", "sparkle"))
        key = renderer.stats.variant_keys[0]
        source = renderer.programs.get(key).fragment.text
    finally:
        renderer.release()
    ref = reference_sparkle(scene, SIZE, SIZE)
    assert key.method == toy.name and "methodSetup" in source and "u_toyCells" in source
    lit = ref.max(axis=-1) > 0
    assert 0.2 < lit.mean() < 0.8  # about half the cells are lit: a pattern, not a sheen
    assert np.isfinite(gl["sparkle"]).all()
    assert _rel_l1(gl["sparkle"], ref) < 1e-4, _rel_l1(gl["sparkle"], ref)
    # the comparison can fail: the same pattern moved by three pixels disagrees
    assert _rel_l1(gl["sparkle"], np.roll(ref, 3, axis=1)) > 0.1


@pytest.mark.gl
def test_the_records_light_kinds_decide_which_lights_give_glints(toy):
    """The toy takes rect and disk lights; the same toy whose record takes point lights only
    draws no glint under a disk light, on GL (render/variants.py's GLINT_AREA_LIGHTS) and on
    the reference (which reads the record too)."""
    from usdsparkle.render import Renderer

    disk = [LightData("/Disk", "disk", (30.0, 30.0, 30.0), position=(0.3, 0.4, 1.5),
                      direction=(0.0, 0.0, -1.0), radius=0.1)]
    point_only = methods.register(dataclasses.replace(TOY, name="toypoint",
                                                      light_kinds=POINT_LIGHT_KINDS))
    images = {}
    try:
        for method in (toy, point_only):
            scene = sparkle_quad_scene(SparkleParams(method=method.name), lights=disk)
            renderer = Renderer(SIZE, SIZE)
            try:
                gl = renderer.render(scene, aovs=("sparkle",))["sparkle"]
            finally:
                renderer.release()
            images[method.name] = gl, reference_sparkle(scene, SIZE, SIZE)
    finally:
        methods.unregister(point_only.name)
    gl, ref = images[toy.name]
    assert ref.max() > 0.0 and _rel_l1(gl, ref) < 1e-4, _rel_l1(gl, ref)
    gl, ref = images[point_only.name]
    assert not gl.any() and not ref.any()


def _sparkle_and_reference(method: methods.Method, lights, **params):
    """(GL sparkle AOV, float64 reference) of the quad scene with `method` under `lights`."""
    from usdsparkle.render import Renderer

    scene = sparkle_quad_scene(SparkleParams(method=method.name, **params), lights=lights)
    renderer = Renderer(SIZE, SIZE)
    try:
        gl = renderer.render(scene, aovs=("sparkle",))["sparkle"]
    finally:
        renderer.release()
    return gl, reference_sparkle(scene, SIZE, SIZE)


@pytest.mark.gl
@pytest.mark.parametrize("peer, kinds, params", [
    (methods.ZIRR, POINT_LIGHT_KINDS, {}),
    # the hybrid inside its transition (the quad is 1.5 m away): both parents draw
    (methods.HYBRID, DIRECTIONAL_LIGHT_KINDS, {"hybrid_transition_distance": 1.5})],
    ids=["zirr2016", "hybrid"])
def test_a_peers_light_kinds_are_its_records_on_gl_and_the_reference(peer, kinds, params):
    """A peer's record with other light kinds, registered beside it, changes what a disk
    light gives on GL and on the reference alike: zirr2016 cut to point lights gives no glint;
    the hybrid given rect and disk lights hands them to its glints and its brightness-matched
    far parent (shaders/surface.frag.glsl's MULTIGRID_AREA_TERM) instead of to the full
    multi-grid term."""
    disk = [LightData("/Disk", "disk", (30.0, 30.0, 30.0), position=(0.3, 0.4, 1.5),
                      direction=(0.0, 0.0, -1.0), radius=0.1)]
    other = methods.register(dataclasses.replace(peer, name=f"{peer.name}kinds",
                                                 light_kinds=kinds))
    try:
        gl, ref = _sparkle_and_reference(peer, disk, **params)
        other_gl, other_ref = _sparkle_and_reference(other, disk, **params)
    finally:
        methods.unregister(other.name)
    tolerance = 2e-3 if peer.multigrid else 1e-3  # test_peers' GL-vs-reference bounds
    assert ref.max() > 0.0 and _rel_l1(gl, ref) < tolerance, _rel_l1(gl, ref)
    if "disk" not in kinds:
        assert not other_gl.any() and not other_ref.any()
        return
    assert _rel_l1(other_gl, other_ref) < tolerance, _rel_l1(other_gl, other_ref)
    assert _rel_l1(other_ref, ref) > 0.05, _rel_l1(other_ref, ref)  # the kinds changed it


def test_the_registry_is_back_to_its_methods_after_the_toy(toy):
    assert toy.name in methods.names()
    assert SparkleParams(method=toy.name).method == toy.name


def test_an_unregistered_method_is_refused():
    assert TOY.name not in methods.names()
    with pytest.raises(ValueError, match="method"):
        SparkleParams(method=TOY.name)


# ------------------------------------------------------------ the page itself (docs/adding-a-method.md)
PAGE = Path(__file__).resolve().parents[1] / "docs" / "adding-a-method.md"


def _blocks(text: str, language: str) -> list[str]:
    return re.findall(rf"```{language}\n(.*?)```", text, flags=re.S)


def page_problems(text: str) -> list[str]:
    """What docs/adding-a-method.md says that the code does not: the record's fields, the
    names and files it cites, and the shader entry points the method slot calls."""
    repo = PAGE.parents[1]
    problems = []
    fields = [f.name for f in dataclasses.fields(methods.Method)]
    for block in _blocks(text, "python"):
        tree = ast.parse(block)
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom):
                module = importlib.import_module(node.module)
                problems += [f"`from {node.module} import {a.name}`: no such name"
                             for a in node.names if not hasattr(module, a.name)]
            is_record = (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                         and node.func.attr == "Method")
            if is_record:
                problems += [f"Method(...) has no field {k.arg!r}" for k in node.keywords
                             if k.arg not in fields]
    # the fields the prose names: `field=value`, "the record's `field`", "a `field` in its record"
    named = re.findall(r"`(\w+)=[^`]*`", text) + re.findall(r"record's `(\w+)`", text) \
        + re.findall(r"`(\w+)` in its record", text)
    problems += [f"`{name}` is not a field of Method" for name in named if name not in fields]
    # dotted library names (usdsparkle.x.y.name) and "module:function" references
    for dotted in re.findall(r"`(usdsparkle(?:\.\w+)+)", text):
        parts = dotted.split(".")
        for cut in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:cut]))
            except ImportError:
                continue
            try:
                for attr in parts[cut:]:
                    obj = getattr(obj, attr)
            except AttributeError:
                problems.append(f"`{dotted}` does not resolve")
            break
    for module, function in re.findall(r"`(reference\.\w+):(\w+)`", text):
        if not hasattr(importlib.import_module(f"usdsparkle.{module}"), function):
            problems.append(f"`{module}:{function}` does not resolve")
    for path in re.findall(r"`((?:usdsparkle|shaders|tests|schemas)/[\w/.-]+\.\w+)`", text):
        if not (repo / path).is_file():
            problems.append(f"`{path}` does not exist")
    # the shader entry points: declared as the page says in the toy's file, called by the slot
    toy = " ".join(SHADER.read_text().split())
    slot = (repo / "shaders" / "glints.glsl").read_text()
    for block in _blocks(text, "glsl"):
        for line in block.splitlines():
            code = " ".join(line.split("//")[0].split()).rstrip(";").strip()
            if not code:
                continue
            head = code.split("{")[0].strip()
            if head not in toy:
                problems.append(f"tests/toy_method.glsl does not declare `{head}`")
            name = re.match(r"(?:struct\s+)?\w+\s+(\w+)", head).group(1)
            if name not in slot:
                problems.append(f"shaders/glints.glsl does not use `{name}`")
    signature = re.search(r"def toy_radiance\(([^)]*)\)", text)
    if signature is None or [p.strip() for p in signature.group(1).split(",")] != list(
            inspect.signature(toy_radiance).parameters):
        problems.append("the reference's signature differs from toy_radiance's")
    return problems


def test_the_page_says_what_the_code_does():
    assert page_problems(PAGE.read_text()) == []


def test_the_page_check_can_fail():
    text = PAGE.read_text()
    bad = (text.replace("light_kinds=DIRECTIONAL", "light_kind=DIRECTIONAL")
           .replace("usdsparkle.core.pcg.pcg3d", "usdsparkle.core.pcg.pcg4d")
           .replace("vec3 methodLight(MethodPixel mp,", "vec3 methodLight(MethodPixel p,")
           .replace("`shaders/footprint.glsl`", "`shaders/footprints.glsl`")
           .replace("lights, params) -> np.ndarray", "params) -> np.ndarray"))
    found = page_problems(bad)
    assert any("light_kind'" in p for p in found), found
    assert any("pcg4d" in p for p in found), found
    assert any("methodLight(MethodPixel p" in p for p in found), found
    assert any("footprints.glsl" in p for p in found), found
    assert any("signature" in p for p in found), found
