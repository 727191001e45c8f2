"""SparkleMaterialAPI: generated files up to date, registration order, fallbacks, authoring."""
import subprocess
import sys
import textwrap

import pytest
from pxr import Sdf, Usd, UsdGeom, UsdShade

import usdsparkle
from usdsparkle import resources
from usdsparkle.material import SparkleParamError, apply_sparkle, has_sparkle, read_sparkle_params
from usdsparkle.core import methods
from usdsparkle.core.params import PARAMETERS, SparkleParams, inputs_of_api, inputs_of_method
from usdsparkle.plugin import SCHEMA_NAME, schema_is_valid


def _assert_fallback_is_default(spec, fallback):
    """The schema's fallback for `spec` equals the table's default (colours per channel, floats
    to float32 precision, tokens exactly)."""
    if spec.usd_type == "color3f":
        assert tuple(fallback) == pytest.approx(spec.default), spec.name
    elif spec.usd_type == "token":
        assert fallback == spec.default, spec.name
    else:
        assert fallback == pytest.approx(spec.default, rel=1e-6), spec.name


def test_generated_files_match_schema_usda(tmp_path):
    pytest.importorskip("jinja2", reason="usdGenSchema needs jinja2 (in the [test] extras)")
    from usdsparkle.schema_gen import generate
    generate(tmp_path)
    for name in ("schema.usda", "generatedSchema.usda", "plugInfo.json"):
        committed = (resources.schemas_dir() / name).read_text()
        fresh = (tmp_path / name).read_text()
        assert fresh == committed, (
            f"schemas/{name} is stale: run `python -m usdsparkle.schema_gen` and commit it")


def test_schema_usda_is_written_from_the_parameter_table():
    """One table: schemas/schema.usda is the text `schema_gen.schema_usda()` makes from
    PARAMETERS (needs no jinja2, so it runs everywhere)."""
    from usdsparkle.schema_gen import schema_usda
    committed = (resources.schemas_dir() / "schema.usda").read_text()
    assert schema_usda() == committed, (
        "schemas/schema.usda disagrees with usdsparkle.core.params.PARAMETERS: run "
        "`python -m usdsparkle.schema_gen` and commit the three files")


def _every_api():
    return (SCHEMA_NAME,) + tuple(m.api for m in methods.method_apis())


def test_registered_schema_agrees_with_the_table_on_every_field():
    """Type, fallback, allowed tokens and doc (with the valid range) of every input, in the
    applied API its ParamSpec names, as USD's schema registry sees them."""
    from pxr import Sdf
    # usdGenSchema keeps no docs in generatedSchema.usda: read them from schema.usda as USD does
    layer = Sdf.Layer.FindOrOpen(str(resources.schemas_dir() / "schema.usda"))
    for spec in PARAMETERS:
        definition = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(spec.api)
        attr = definition.GetSchemaAttributeSpec(spec.attr_name)
        assert str(attr.typeName) == spec.usd_type, spec.name
        assert list(attr.allowedTokens or []) == list(spec.tokens), spec.name
        generated = layer.GetAttributeAtPath(f"/{spec.api}.{spec.attr_name}")
        assert generated.documentation == f"{spec.doc} Valid: {spec.range_text()}.", spec.name
        _assert_fallback_is_default(spec, definition.GetAttributeFallbackValue(spec.attr_name))


def test_each_api_holds_its_own_inputs_and_the_apis_it_includes():
    """SparkleMaterialAPI holds exactly the paper's inputs (no peer knob), each method's API
    exactly the inputs under the prefixes it owns plus those of the APIs it includes (the
    hybrid's includes SparkleDeliot2023API), and every input is in exactly one API."""
    registry = Usd.SchemaRegistry()
    main = set(registry.FindAppliedAPIPrimDefinition(SCHEMA_NAME).GetPropertyNames())
    assert main == {p.attr_name for p in PARAMETERS if ":" not in p.name}
    assert "inputs:sparkle:method" in main
    owners = {}
    for api in _every_api():
        for spec in inputs_of_api(api):
            owners.setdefault(spec.name, []).append(api)
    assert sorted(owners) == sorted(p.name for p in PARAMETERS)
    assert all(len(apis) == 1 for apis in owners.values()), owners
    for method in methods.method_apis():
        names = set(registry.FindAppliedAPIPrimDefinition(method.api).GetPropertyNames())
        want = {s.attr_name for api in (method.api,) + methods.included_apis(method)
                for s in inputs_of_api(api)}
        assert names == want, method.name
        assert want == {s.attr_name for s in inputs_of_method(method) if ":" in s.name}
    hybrid = registry.FindAppliedAPIPrimDefinition(methods.get("hybrid").api)
    assert "inputs:sparkle:deliot:screenSpaceScale" in hybrid.GetPropertyNames()
    assert list(hybrid.GetAppliedAPISchemas())[:2] == ["SparkleHybridAPI", "SparkleDeliot2023API"]


def test_schema_registered_on_import():
    assert schema_is_valid()
    for api in _every_api():
        definition = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(api)
        assert definition is not None and definition.GetPropertyNames(), api


def test_fallbacks_in_schema_equal_python_defaults():
    for spec in PARAMETERS:
        definition = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(spec.api)
        _assert_fallback_is_default(spec, definition.GetAttributeFallbackValue(spec.attr_name))
        assert str(definition.GetSchemaAttributeSpec(spec.attr_name).typeName) == spec.usd_type


def _run(code: str) -> subprocess.CompletedProcess:
    """Run `code` in a fresh process, as a user's: without the PXR_PLUGINPATH_NAME that this
    process's `import usdsparkle` put in its environment (the children would inherit it)."""
    import os
    env = {k: v for k, v in os.environ.items() if k != "PXR_PLUGINPATH_NAME"}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True,
                          text=True, timeout=120, env=env)


def test_import_before_registry_use_makes_schema_valid():
    proc = _run("""
        import usdsparkle
        from pxr import Usd, UsdShade
        s = Usd.Stage.CreateInMemory()
        m = UsdShade.Material.Define(s, "/M")
        m.GetPrim().ApplyAPI("SparkleMaterialAPI")
        print(m.GetInput("sparkle:scale").Get())
    """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "75.0"


def test_registering_after_registry_is_built_is_detected():
    # Documented pitfall: building the schema registry before `import usdsparkle` leaves the
    # schema invalid. schema_is_valid() must say so rather than pretend.
    proc = _run("""
        from pxr import Usd
        Usd.SchemaRegistry().FindAppliedAPIPrimDefinition("CollectionAPI")
        import usdsparkle
        from usdsparkle.plugin import schema_is_valid
        print(schema_is_valid())
    """)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "False"


def test_plugin_path_env_loads_schema_without_import():
    # Other USD applications load the schema through PXR_PLUGINPATH_NAME alone.
    import os
    env = dict(os.environ, PXR_PLUGINPATH_NAME=usdsparkle.plugin.pluginpath_env())
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent("""
        from pxr import Usd
        d = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition("SparkleMaterialAPI")
        print(d is not None and "inputs:sparkle:scale" in d.GetPropertyNames())
    """)], capture_output=True, text=True, env=env, timeout=120)
    assert proc.stdout.strip() == "True", proc.stderr


def test_api_applies_only_to_materials():
    stage = Usd.Stage.CreateInMemory()
    mesh = UsdGeom.Mesh.Define(stage, "/Mesh").GetPrim()
    material = UsdShade.Material.Define(stage, "/Mat").GetPrim()
    assert not mesh.CanApplyAPI(SCHEMA_NAME)  # USD itself knows the restriction
    assert material.CanApplyAPI(SCHEMA_NAME)
    with pytest.raises(ValueError, match="only to Material"):
        apply_sparkle(mesh, {"scale": 80})
    assert not has_sparkle(mesh)


def test_apply_and_read_back_with_time_samples():
    stage = Usd.Stage.CreateInMemory()
    mat = UsdShade.Material.Define(stage, "/Looks/G")
    apply_sparkle(mat, {"scale": 80, "roughnessX": 0.25, "color": (1, 0.5, 0.25), "space": "world"})
    apply_sparkle(mat, {"scale": 120}, time=10)
    apply_sparkle(mat, {"scale": 60}, time=20)
    assert has_sparkle(mat.GetPrim())
    p10 = read_sparkle_params(mat, 10)
    p20 = read_sparkle_params(mat, 20)
    assert p10.scale == 120 and p20.scale == 60
    assert read_sparkle_params(mat, 15).scale == pytest.approx(90)  # linear interpolation
    assert p10.roughness_x == pytest.approx(0.25) and p10.space == "world"
    assert p10.color == pytest.approx((1, 0.5, 0.25))
    # Unauthored inputs read the schema fallbacks.
    assert p10.view_influence == 8 and p10.seed_count == 3


def test_apply_sparkle_params_authors_every_input_of_its_method():
    stage = Usd.Stage.CreateInMemory()
    mat = UsdShade.Material.Define(stage, "/M")
    want = SparkleParams(scale=50, seed_count=6, method="wang2016", color_variation=0.5,
                         wang_lighting="unlit")
    apply_sparkle(mat, want)
    got = read_sparkle_params(mat)
    assert got.scale == 50 and got.seed_count == 6 and got.method == "wang2016"
    assert got.color_variation == 0.5 and got.wang_lighting == "unlit"
    prim = mat.GetPrim()
    assert list(prim.GetAppliedSchemas()) == [SCHEMA_NAME, "SparkleWang2016API"]
    authored = {a.GetName() for a in prim.GetAuthoredAttributes()}
    assert authored == {s.attr_name for s in inputs_of_method(methods.get("wang2016"))}


def test_paper_method_material_carries_no_peer_knobs():
    """SparkleParams() authors the paper's inputs only, under SparkleMaterialAPI alone; its
    peer fields (even changed ones) are not written."""
    stage = Usd.Stage.CreateInMemory()
    mat = UsdShade.Material.Define(stage, "/M")
    apply_sparkle(mat, SparkleParams(deliot_screen_space_scale=3.0))
    prim = mat.GetPrim()
    assert list(prim.GetAppliedSchemas()) == [SCHEMA_NAME]
    authored = {a.GetName() for a in prim.GetAuthoredAttributes()}
    assert authored == {p.attr_name for p in PARAMETERS if ":" not in p.name}
    assert not mat.GetInput("sparkle:deliot:screenSpaceScale")  # not even a fallback


def test_choosing_a_method_applies_its_api_and_the_apis_it_includes():
    stage = Usd.Stage.CreateInMemory()
    mat = UsdShade.Material.Define(stage, "/M")
    apply_sparkle(mat, {"scale": 60})
    assert list(mat.GetPrim().GetAppliedSchemas()) == [SCHEMA_NAME]
    apply_sparkle(mat, {"method": "hybrid", "deliot:screenSpaceScale": 2.5})
    prim = mat.GetPrim()
    assert prim.HasAPI("SparkleHybridAPI") and prim.HasAPI("SparkleDeliot2023API")
    assert stage.GetRootLayer().GetPrimAtPath("/M").GetInfo("apiSchemas").prependedItems == [
        SCHEMA_NAME, "SparkleHybridAPI"]
    # the applied API gives the unauthored inputs of the method their schema fallbacks
    assert mat.GetInput("sparkle:hybrid:transitionDistance").Get() == 5.0
    got = read_sparkle_params(mat)
    assert got.method == "hybrid" and got.deliot_screen_space_scale == 2.5


def test_peer_input_of_another_method_is_refused_before_writing():
    stage = Usd.Stage.CreateInMemory()
    mat = UsdShade.Material.Define(stage, "/M")
    apply_sparkle(mat, {"scale": 60})
    before = stage.GetRootLayer().ExportToString()
    with pytest.raises(ValueError, match=r"/M: zirr:microRoughness is an input of zirr2016 "
                                         r"\(SparkleZirr2016API\).*method multigrid.*"
                                         r"--set method=zirr2016"):
        apply_sparkle(mat, {"zirr:microRoughness": 0.2})
    with pytest.raises(ValueError, match="deliot:screenSpaceScale is an input of deliot2023 "
                                         "and hybrid"):
        apply_sparkle(mat, {"method": "zirr2016", "deliot:screenSpaceScale": 2.0})
    assert stage.GetRootLayer().ExportToString() == before


def test_inputs_on_a_prim_without_the_method_api_are_still_read():
    """An asset authored before the method APIs existed: the peer inputs sit under
    SparkleMaterialAPI alone. The renderer reads them as before; authoring the method's input
    again applies the missing API."""
    stage = Usd.Stage.CreateInMemory()
    stage.GetRootLayer().ImportFromString(textwrap.dedent("""\
        #usda 1.0
        def Material "Old" (prepend apiSchemas = ["SparkleMaterialAPI"])
        {
            token inputs:sparkle:method = "deliot2023"
            float inputs:sparkle:deliot:screenSpaceScale = 2.5
            float inputs:sparkle:zirr:microRoughness = 0.3
        }
        """))
    prim = stage.GetPrimAtPath("/Old")
    assert not prim.HasAPI("SparkleDeliot2023API")
    got = read_sparkle_params(prim)
    assert got.method == "deliot2023" and got.deliot_screen_space_scale == 2.5
    assert got.zirr_micro_roughness == pytest.approx(0.3)
    assert got.deliot_log_microfacet_density == 10.0  # unauthored: the table's fallback
    apply_sparkle(prim, {"deliot:logMicrofacetDensity": 12.0})
    assert prim.HasAPI("SparkleDeliot2023API")
    assert read_sparkle_params(prim).deliot_log_microfacet_density == 12.0


def test_out_of_range_authored_value_names_prim_and_attribute():
    stage = Usd.Stage.CreateInMemory()
    mat = UsdShade.Material.Define(stage, "/Looks/Bad")
    apply_sparkle(mat)
    mat.CreateInput("sparkle:roughnessY", Sdf.ValueTypeNames.Float).Set(-1.0, 5)
    read_sparkle_params(mat, Usd.TimeCode.Default())  # default value is still the fallback
    with pytest.raises(SparkleParamError, match=r"/Looks/Bad\.inputs:sparkle:roughnessY"):
        read_sparkle_params(mat, 5)


def test_apply_refuses_unknown_and_out_of_range_before_writing():
    stage = Usd.Stage.CreateInMemory()
    mat = UsdShade.Material.Define(stage, "/M")
    before = stage.GetRootLayer().ExportToString()
    with pytest.raises(ValueError, match="unknown sparkle input"):
        apply_sparkle(mat, {"sparkliness": 1})
    with pytest.raises(ValueError, match="scale"):
        apply_sparkle(mat, {"scale": -5})
    assert stage.GetRootLayer().ExportToString() == before
