"""SparkleMaterialAPI: generated files up to date, registration order, fallbacks, authoring."""
import subprocess
import sys
import textwrap

import pytest
from pxr import Sdf, Usd, UsdGeom, UsdShade

import usdsparkle
from usdsparkle import resources
from usdsparkle.material import SparkleParamError, apply_sparkle, has_sparkle, read_sparkle_params
from usdsparkle.core.params import PARAMETERS, SparkleParams
from usdsparkle.plugin import SCHEMA_NAME, schema_is_valid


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


def test_registered_schema_agrees_with_the_table_on_every_field():
    """Type, fallback, allowed tokens and doc (with the valid range) of every input, as USD's
    schema registry sees them."""
    from pxr import Sdf
    definition = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(SCHEMA_NAME)
    # usdGenSchema keeps no docs in generatedSchema.usda: read them from schema.usda as USD does
    layer = Sdf.Layer.FindOrOpen(str(resources.schemas_dir() / "schema.usda"))
    for spec in PARAMETERS:
        attr = definition.GetSchemaAttributeSpec(spec.attr_name)
        assert str(attr.typeName) == spec.usd_type, spec.name
        assert list(attr.allowedTokens or []) == list(spec.tokens), spec.name
        generated = layer.GetAttributeAtPath(f"/{SCHEMA_NAME}.{spec.attr_name}")
        assert generated.documentation == f"{spec.doc} Valid: {spec.range_text()}.", spec.name
        fallback = definition.GetAttributeFallbackValue(spec.attr_name)
        if spec.usd_type == "color3f":
            assert tuple(fallback) == pytest.approx(spec.default), spec.name
        elif spec.usd_type == "token":
            assert fallback == spec.default, spec.name
        else:
            assert fallback == pytest.approx(spec.default, rel=1e-6), spec.name


def test_schema_registered_on_import():
    assert schema_is_valid()
    definition = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(SCHEMA_NAME)
    names = set(definition.GetPropertyNames())
    assert names == {p.attr_name for p in PARAMETERS}


def test_fallbacks_in_schema_equal_python_defaults():
    definition = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(SCHEMA_NAME)
    for spec in PARAMETERS:
        fallback = definition.GetAttributeFallbackValue(spec.attr_name)
        if spec.usd_type == "color3f":
            assert tuple(fallback) == pytest.approx(spec.default), spec.name
        elif spec.usd_type == "token":
            assert fallback == spec.default, spec.name
        else:
            assert fallback == pytest.approx(spec.default, rel=1e-6), spec.name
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


def test_apply_sparkle_params_authors_everything():
    stage = Usd.Stage.CreateInMemory()
    mat = UsdShade.Material.Define(stage, "/M")
    want = SparkleParams(scale=50, seed_count=6, method="wang2016", color_variation=0.5)
    apply_sparkle(mat, want)
    got = read_sparkle_params(mat)
    assert got.scale == 50 and got.seed_count == 6 and got.method == "wang2016"
    assert got.color_variation == 0.5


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
