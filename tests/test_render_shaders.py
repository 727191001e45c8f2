"""Shader machinery: #include preprocessing, file:line errors, variant keys and defines,
what a variant's source contains, program caching, and what buffers get uploaded."""
from __future__ import annotations

import dataclasses
import re

import numpy as np
import pytest

from usdsparkle.core import footprint as fp
from usdsparkle.core.params import SparkleParams
from usdsparkle.render import Renderer, VariantKey
from usdsparkle.render.context import gl_context
from usdsparkle.core.perlin import PERMUTATION
from usdsparkle.render.preprocess import (LINE_STRIDE, ShaderCompileError, ShaderSourceError,
                                          preprocess)
from testscenes import quad, scene_with, sparkle_material, sparkle_quad_scene, translate
from usdsparkle.render.variants import compile_program
from usdsparkle.resources import shaders_dir

pytestmark = pytest.mark.gl


def _source(key: VariantKey) -> str:
    return preprocess("surface.frag.glsl", key.defines(), shaders_dir()).text


def test_include_resolves_once_and_tracks_lines(tmp_path):
    (tmp_path / "main.glsl").write_text('#include "a.glsl"\n#include "a.glsl"\nvoid main() {}\n')
    (tmp_path / "a.glsl").write_text("// a\nfloat a() { return 1.0; }\n")
    src = preprocess("main.glsl", {"X": 1}, tmp_path)
    assert src.text.count("float a()") == 1
    assert src.text.startswith("#version 450 core\n#define X 1\n")
    assert src.files == ["<defines>", "main.glsl", "a.glsl"]
    # a.glsl is source 2: its first line is announced as 2 * LINE_STRIDE + 1
    assert f"#line {2 * LINE_STRIDE + 1} 2" in src.text
    assert src.locate(0, 2 * LINE_STRIDE + 2) == ("a.glsl", 2)


def test_conditionals_are_resolved_in_python(tmp_path):
    (tmp_path / "m.glsl").write_text(
        "#if FEATURE && !OTHER\nfloat yes;\n#elif OTHER\nfloat other;\n#else\nfloat no;\n#endif\n"
        "#ifdef MISSING\nfloat missing;\n#endif\n")
    assert "float yes" in preprocess("m.glsl", {"FEATURE": 1, "OTHER": 0}, tmp_path).text
    text = preprocess("m.glsl", {"FEATURE": 1, "OTHER": 1}, tmp_path).text
    assert "float other" in text and "float yes" not in text and "#if" not in text
    assert "float no" in preprocess("m.glsl", {}, tmp_path).text


def test_malformed_directives_name_file_and_line(tmp_path):
    (tmp_path / "m.glsl").write_text('float x;\n#include "gone.glsl"\n')
    with pytest.raises(ShaderSourceError, match=r"m\.glsl:2.*gone\.glsl"):
        preprocess("m.glsl", {}, tmp_path)
    (tmp_path / "n.glsl").write_text("#if 1\nfloat x;\n")
    with pytest.raises(ShaderSourceError, match="unterminated"):
        preprocess("n.glsl", {}, tmp_path)


def test_compile_error_names_the_original_file_and_line(tmp_path):
    (tmp_path / "v.glsl").write_text("in vec3 p;\nvoid main() { gl_Position = vec4(p, 1.0); }\n")
    (tmp_path / "helper.glsl").write_text("// helper\n\nfloat broken() { return undefined_name; }\n")
    (tmp_path / "f.glsl").write_text(
        '#include "helper.glsl"\nout vec4 o;\nvoid main() { o = vec4(broken()); }\n')
    with pytest.raises(ShaderCompileError) as info:
        compile_program(gl_context(), "v.glsl", "f.glsl", {}, search_dir=tmp_path)
    assert re.search(r"helper\.glsl:3\b", str(info.value)), str(info.value)


def test_none_variant_has_no_sparkle_code():
    text = _source(VariantKey(method="none", lights=(1, 0, 0, 0, 0)))
    for marker in ("sparkleIntensity", "sparkleWard", "perlin3", "pcg3d", "u_spScale"):
        assert marker not in text
    full = _source(VariantKey(method="multigrid", lights=(1, 0, 0, 0, 0), jitter=True,
                              grid_count=3, seed_count=3))
    assert "sparkleIntensity" in full and "PERLIN_PERM" in full


def test_jitter_off_variant_has_no_noise_code():
    key = VariantKey(method="multigrid", lights=(1, 0, 0, 0, 0), jitter=False, grid_count=3,
                     seed_count=3)
    text = _source(key)
    assert "sparkleIntensity" in text
    assert "perlin3" not in text and "PERLIN_PERM" not in text and "u_noiseTexture" not in text
    tex = _source(VariantKey(**{**key.__dict__, "jitter": True, "noise": "texture"}))
    assert "u_noiseTexture" in tex and "PERLIN_PERM" not in tex


def test_paper_variant_compiles_no_quality_code_and_both_share_one_cell():
    paper = VariantKey(method="multigrid", lights=(1, 0, 0, 0, 0), jitter=True, grid_count=3,
                       seed_count=3)
    src = preprocess("surface.frag.glsl", paper.defines(), shaders_dir())
    quality = _source(VariantKey(**{**paper.__dict__, "quality": "footprint"}))
    assert "sparkle_quality.glsl" not in src.files
    for marker in ("sparkleIntensityQuality", "spLevel", "spPointWeight", "u_spLayerFourier"):
        assert marker not in src.text and marker in quality
    # One cell function: the paper path and the quality path both call it, the quality file
    # writes no cell position or noise lookup of its own.
    for text in (src.text, quality):
        assert len(re.findall(r"^vec3 sparkleCellFlake\(", text, re.M)) == 1
        assert len(re.findall(r"^SparkleCell sparkleCell\(", text, re.M)) == 1
    own = (shaders_dir() / "sparkle_quality.glsl").read_text()
    assert "sparkleCell(" in own and "sparkleCellFlake(" in own
    for cell_code in ("floor(p)", "perlin3(", "noiseCoordMod256(", "flakeTerm("):
        assert cell_code not in own


# Top-level declarations of a shader file: uniforms, constants, structs, defines, functions.
_DECLARATION = re.compile(r"^(?:uniform\s+\w+\s+(\w+)|const\s+\w+(?:\[\d*\])?\s+(\w+)"
                          r"|struct\s+(\w+)|#define\s+(\w+)|(?:precise\s+)?\w+\s+(\w+)\s*\()",
                          re.M)


def _declared(text: str) -> set[str]:
    code = re.sub(r"//[^\n]*", "", text)
    return {next(g for g in m.groups() if g) for m in _DECLARATION.finditer(code)} - {"main"}


def _uses_undeclared(files: dict[str, str]) -> dict[str, set[str]]:
    """file -> names it uses that another file declares and its #includes (all of them,
    whatever the switches) do not bring in."""
    owners: dict[str, set[str]] = {}
    for name, text in files.items():
        for symbol in _declared(text):
            owners.setdefault(symbol, set()).add(name)

    def included(name: str, seen: set[str]) -> set[str]:
        for inc in re.findall(r'^\s*#\s*include\s+"([^"]+)"', files[name], re.M):
            if inc in files and inc not in seen:
                seen.add(inc)
                included(inc, seen)
        return seen

    missing = {}
    for name, text in files.items():
        have = included(name, {name})
        words = set(re.findall(r"\b[A-Za-z_]\w*\b", re.sub(r"//[^\n]*", "", text)))
        lacking = {w for w in words - _declared(text) if owners.get(w) and not owners[w] & have}
        if lacking:
            missing[name] = lacking
    return missing


def test_every_shader_file_includes_what_it_uses(tmp_path):
    files = {p.name: p.read_text() for p in shaders_dir().glob("*.glsl")}
    assert _uses_undeclared(files) == {}
    # the check can fail: a file calling another's function without including it
    broken = {**files, "sparkle.glsl": files["sparkle.glsl"].replace('#include "common.glsl"\n', "")}
    assert _uses_undeclared(broken) == {"sparkle.glsl": {"safeNormalize"}}


def test_world_space_doubles_only_in_world_variants():
    obj = VariantKey(method="multigrid", lights=(1, 0, 0, 0, 0), grid_count=3, seed_count=3)
    assert "dvec3" not in _source(obj)
    assert "dvec3" in _source(VariantKey(**{**obj.__dict__, "space": "world"}))


def test_glsl_permutation_matches_perlins():
    text = (shaders_dir() / "perlin.glsl").read_text()
    body = text[text.index("int[256](") + 9:text.index(");")]
    assert [int(x) for x in re.findall(r"\d+", body)] == PERMUTATION.tolist()
    assert sorted(PERMUTATION.tolist()) == list(range(256))


def _keys(scene) -> list[VariantKey]:
    return Renderer(8, 8).variant_keys(scene)


def test_variant_keys_differ_only_by_what_the_scene_uses():
    base = _keys(sparkle_quad_scene(SparkleParams()))[0]
    # Values that are uniforms do not change the key ...
    assert _keys(sparkle_quad_scene(SparkleParams(peak=5.0, seed=7)))[0] == base
    # ... but for the harmonic count of the footprint modes' layer mean, which follows tau:
    # 3 for the default flakes, all 6 for the sharper layers of small flakes (footprint.py)
    small = _keys(sparkle_quad_scene(SparkleParams(scale=40.0, peak=5.0, seed=7)))[0]
    assert dataclasses.replace(small, harmonics=base.harmonics) == base
    assert (base.harmonics, small.harmonics) == (fp.FEW_HARMONICS, fp.HARMONICS)
    assert _keys(sparkle_quad_scene(SparkleParams(quality="paper")))[0].harmonics == 0
    aniso = _keys(sparkle_quad_scene(SparkleParams(roughness_x=0.2, roughness_y=0.6)))[0]
    assert aniso != base and aniso.anisotropic and aniso.tangents
    assert not base.tangents
    assert _keys(sparkle_quad_scene(SparkleParams(jitter=0.0)))[0].jitter is False
    assert _keys(sparkle_quad_scene(SparkleParams(grid_count=2)))[0].grid_count == 2
    wang = _keys(sparkle_quad_scene(SparkleParams(method="wang2016")))[0]
    assert (wang.grid_count, wang.seed_count) == (1, 1)
    # Without sparkle every sparkle field is neutral, whatever the params were.
    plain_a = _keys(sparkle_quad_scene(None))[0]
    plain_b = _keys(sparkle_quad_scene(SparkleParams(method="none", roughness_x=0.1)))[0]
    assert plain_a == plain_b and plain_a.method == "none" and plain_a.grid_count == 0
    assert _keys(sparkle_quad_scene(SparkleParams(space="world")))[0].space == "world"


def _bucket_scene():
    """Five quads 2 m apart; quad k has k + 1 dim sphere lights of reach about 1 m above it
    (the light cutoff's reach against a distant light of E = 1), so its draw is reached by
    the distant light and k + 1 sphere lights of the scene's 15."""
    from usdsparkle.scene.types import LightData
    quads = [quad(size=0.5, prim_path=f"/Q{k}") for k in range(5)]
    for k, item in enumerate(quads):
        item.local_to_world = translate((2.0 * k, 0.0, 0.0))
    lights = [LightData("/Sun", "distant", (1.0, 1.0, 1.0), direction=(0.0, 0.0, -1.0))]
    le = 1e-3 / (np.pi * 0.05 ** 2)  # power 1e-3: reach sqrt(1e-3 / (1e-3 x 1)) = 1 m
    for k in range(5):
        for j in range(k + 1):
            lights.append(LightData(f"/L{k}_{j}", "sphere", (le, le, le), radius=0.05,
                                    position=(2.0 * k + 0.1 * (j - k / 2), 0.05 * j, 0.3)))
    return scene_with(quads, [sparkle_material()], lights, eye=(4.0, 0.0, 14.0),
                      target=(4.0, 0.0, 0.0))


def test_light_counts_in_the_key_are_bucketed_and_the_padding_adds_nothing(monkeypatch):
    """Filament-like keys: a draw's light counts are rounded up to a power of two (not past
    the scene's count, render/lights.padded_counts), so draws reached by 1..5 sphere lights
    share 4 programs, not 5, and the null lights that pad them change no pixel."""
    import usdsparkle.render.renderer as renderer_module

    def drawn(scene):  # (the keys' light counts, programs compiled, beauty)
        renderer = Renderer(96, 32)
        try:
            counts = sorted(k.lights for k in renderer.variant_keys(scene))
            image = renderer.render(scene)["beauty"]
            return counts, renderer.programs.compile_count, image
        finally:
            renderer.release()

    scene = _bucket_scene()
    counts, programs, image = drawn(scene)
    assert (counts, programs) == ([(n, 1, 0, 0, 0) for n in (1, 2, 4, 4, 8)], 4)
    monkeypatch.setattr(renderer_module, "padded_counts", lambda counts, limits: tuple(counts))
    counts, programs, unpadded = drawn(scene)
    assert (counts, programs) == ([(n, 1, 0, 0, 0) for n in (1, 2, 3, 4, 5)], 5)
    assert image[..., :3].max() > 0.0
    assert np.array_equal(image, unpadded)


def test_the_clearcoat_lobe_is_compiled_only_where_a_coat_may_be_on(tmp_path, monkeypatch):
    """A surface's program has the clearcoat lobe (WITH_CLEARCOAT) only where its coat is
    above 0 or fed by a texture or primvar; where the coat is 0 the lobe adds exactly nothing,
    so the program without it draws the same pixels as one that has it."""
    import OpenImageIO as oiio
    import usdsparkle.render.renderer as renderer_module
    from usdsparkle.scene.types import LightData, TextureRef

    lit = VariantKey(lights=(1, 0, 0, 0, 1), environment=True)
    for key, on in ((lit, False), (dataclasses.replace(lit, clearcoat=True), True),
                    (dataclasses.replace(lit, uber=True), True)):
        text = _source(key)
        assert key.defines()["WITH_CLEARCOAT"] == int(on)
        # the light's lobe (brdf.glsl), the dome's and the textured dome's (environment.glsl)
        assert text.count("smithVisibility(NL, NV, s.clearcoatAlpha)") == int(on), key
        assert text.count("environmentBRDF(sqrt(s.clearcoatAlpha)") == 2 * int(on), key

    path = tmp_path / "coat.png"  # two values: not folded into a constant
    buf = oiio.ImageBuf(oiio.ImageSpec(2, 1, 1, oiio.UINT8))
    buf.set_pixels(oiio.ROI(0, 2, 0, 1, 0, 1, 0, 1), np.array([[[0], [255]]], np.uint8))
    assert buf.write(str(path)), buf.geterror()
    lights = [*sparkle_quad_scene().lights, LightData("/Dome", "dome", (0.2, 0.2, 0.25))]

    def scene(sparkle=None, **inputs):
        return sparkle_quad_scene(sparkle, lights=[LightData(**vars(x)) for x in lights],
                                  **inputs)

    textured = scene()
    textured.materials["/Mat"].textures["clearcoat"] = TextureRef(str(path))
    renderer = Renderer(48, 48)
    try:
        assert not _keys(scene())[0].clearcoat
        assert not _keys(scene(SparkleParams(), clearcoat=0.0))[0].clearcoat
        assert _keys(scene(clearcoat=0.4))[0].clearcoat
        assert [k.clearcoat for k in renderer.variant_keys(textured)] == [True]
        # a textured coat roughness without a coat: nothing reads it, so it is not sampled
        rough = scene()
        rough.materials["/Mat"].textures["clearcoatRoughness"] = TextureRef(str(path))
        [bare] = renderer.variant_keys(rough)
        assert not bare.clearcoat and "clearcoatRoughness" not in bare.textures
        assert not bare.uvs
        coated = scene(clearcoat=0.4)
        coated.materials["/Mat"].textures["clearcoatRoughness"] = TextureRef(str(path))
        [key] = renderer.variant_keys(coated)
        assert key.clearcoat and "clearcoatRoughness" in key.textures and key.uvs
        assert np.array_equal(renderer.render(rough)["beauty"], renderer.render(scene())["beauty"])
        without = [renderer.render(scene(p))["beauty"] for p in (None, SparkleParams())]
        monkeypatch.setattr(renderer_module, "has_clearcoat", lambda values, varying: True)
        assert _keys(scene())[0].clearcoat
        fresh = Renderer(48, 48)
        try:
            with_lobe = [fresh.render(scene(p))["beauty"] for p in (None, SparkleParams())]
        finally:
            fresh.release()
        for a, b in zip(without, with_lobe):
            assert a[..., :3].max() > 0.0
            assert np.array_equal(a, b)
    finally:
        renderer.release()


def test_the_shaders_d2_floor_is_the_one_light_culling_assumes():
    """shaders/irradiance.glsl (and a merged light's irradiance) floor d^2 at
    core/lights.SHADER_D2_FLOOR (which E_ref of the light cutoff uses, scene/light_reach.py),
    not the float64 reference's 1e-300 (core/lights says why they differ)."""
    from usdsparkle.core.lights import SHADER_D2_FLOOR
    text = (shaders_dir() / "irradiance.glsl").read_text(encoding="utf-8")
    floors = re.findall(r"max\(floorD2, ([0-9.eE+-]+)\)", text)
    merged = (shaders_dir() / "merged_lights.glsl").read_text(encoding="utf-8")
    floors += re.findall(r"max\(dot\(d, d\), ([0-9.eE+-]+)\)", merged)
    assert len(floors) == 3 and all(float(f) == SHADER_D2_FLOOR for f in floors), floors


def test_programs_are_cached_per_key():
    renderer = Renderer(16, 16)
    scene = scene_with([quad(prim_path="/A"), quad(prim_path="/B")], [sparkle_material()],
                       sparkle_quad_scene().lights, eye=(0, 0, 1.5))
    renderer.render(scene)
    assert renderer.stats.draw_calls == 2
    assert renderer.programs.compile_count == 1 and renderer.stats.variants_compiled == 1
    renderer.render(scene)
    assert renderer.programs.compile_count == 1


def test_tangents_and_uvs_not_uploaded_when_unused():
    renderer = Renderer(16, 16)
    scene = sparkle_quad_scene()  # isotropic sparkle, no texture
    renderer.render(scene)
    gpu = renderer.meshes.get(scene.meshes[0])
    assert gpu.uploaded == ()
    aniso = sparkle_quad_scene(SparkleParams(roughness_x=0.2))
    renderer.render(aniso)
    assert renderer.meshes.get(aniso.meshes[0]).uploaded == ("tangent",)


def test_uber_matches_specialised():
    scene = sparkle_quad_scene(SparkleParams(roughness_x=0.3, color_variation=0.5,
                                             fade_distance=4.0))
    special = Renderer(48, 48).render(scene, aovs=("beauty", "sparkle"))
    uber_renderer = Renderer(48, 48, uber=True)
    uber = uber_renderer.render(scene, aovs=("beauty", "sparkle"))
    assert uber_renderer.stats.variant_keys[0].uber is False  # stats keep the draw's own key
    assert uber_renderer.programs.keys()[0].uber
    assert np.abs(special["sparkle"]).max() > 0
    np.testing.assert_allclose(uber["beauty"], special["beauty"], rtol=1e-4, atol=1e-5)
