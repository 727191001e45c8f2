"""The per-method applied APIs through the CLI: `author` applies the method's API with the
method and refuses a peer input the material's method does not read, leaving the file as it was;
an asset authored before the APIs renders the same values (docs: README, "The schema")."""
from __future__ import annotations

import textwrap

from pxr import Usd

from usdsparkle.material import read_sparkle_params
from usdsparkle_cli.main import cli

OLD_ASSET = textwrap.dedent("""\
    #usda 1.0
    (
        metersPerUnit = 1
    )

    def Material "Glints" (
        prepend apiSchemas = ["SparkleMaterialAPI"]
    )
    {
        token inputs:sparkle:method = "zirr2016"
        float inputs:sparkle:zirr:microRoughness = 0.25
        float inputs:sparkle:zirr:logMicrodetailDensity = 14
    }
    """)


def test_author_applies_the_method_api_and_only_with_its_method(cli_runner, tmp_path):
    target = tmp_path / "look.usda"
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Paper", "--create",
                                "--set", "scale=80"])
    assert r.exit_code == 0, r.output
    assert "/Looks/Paper has SparkleMaterialAPI (" in r.output
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Glints", "--create",
                                "--preset", "deliot2023-authors"])
    assert r.exit_code == 0, r.output
    assert "has SparkleMaterialAPI, SparkleDeliot2023API (" in r.output
    stage = Usd.Stage.Open(str(target))
    assert list(stage.GetPrimAtPath("/Looks/Paper").GetAppliedSchemas()) == ["SparkleMaterialAPI"]
    glints = stage.GetPrimAtPath("/Looks/Glints")
    assert glints.HasAPI("SparkleDeliot2023API")
    assert read_sparkle_params(glints).deliot_microfacet_roughness == \
        glints.GetAttribute("inputs:sparkle:deliot:microfacetRoughness").Get()


def test_author_refuses_a_peer_input_the_method_does_not_read(cli_runner, tmp_path):
    target = tmp_path / "look.usda"
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Paper", "--create"])
    assert r.exit_code == 0, r.output
    before = target.read_bytes()
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Paper",
                                "--set", "chermain:densityRandomization=3"])
    assert r.exit_code == 2
    assert "chermain:densityRandomization is an input of chermain2020 (SparkleChermain2020API)" \
        in r.output and "--set method=chermain2020" in r.output
    assert "Traceback" not in r.output and target.read_bytes() == before
    r = cli_runner.invoke(cli, ["author", str(target), "--material", "/Looks/Paper",
                                "--set", "method=chermain2020",
                                "--set", "chermain:densityRandomization=3"])
    assert r.exit_code == 0, r.output
    stage = Usd.Stage.Open(str(target))  # kept: a prim does not keep its stage alive
    prim = stage.GetPrimAtPath("/Looks/Paper")
    assert prim.HasAPI("SparkleChermain2020API")
    assert read_sparkle_params(prim).chermain_density_randomization == 3.0


def test_an_asset_of_before_the_apis_reads_the_same_with_the_api_applied(cli_runner, tmp_path):
    """Applying the missing API (the validator's fix) changes no value the renderer reads."""
    path = tmp_path / "old.usda"
    path.write_text(OLD_ASSET)
    stage = Usd.Stage.Open(str(path))
    before = read_sparkle_params(stage.GetPrimAtPath("/Glints"))
    assert before.zirr_micro_roughness == 0.25 and before.zirr_log_microdetail_density == 14
    r = cli_runner.invoke(cli, ["author", str(path), "--material", "/Glints",
                                "--set", "method=zirr2016"])
    assert r.exit_code == 0, r.output
    stage.Reload()
    prim = stage.GetPrimAtPath("/Glints")
    assert prim.HasAPI("SparkleZirr2016API")
    # the unauthored zirr inputs now get the API's fallbacks: the table's defaults
    assert read_sparkle_params(prim) == before
