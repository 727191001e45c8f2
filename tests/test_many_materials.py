"""Many sparkle materials: draws whose variant key is equal share one program and set only
their own uniforms; the bench's N-material study runs and reports compile time apart."""
from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from usdsparkle.bench.materials import material_grid_stage, material_params
from usdsparkle.material import apply_sparkle
from usdsparkle.render.renderer import Renderer, sparkle_variant_fields
from usdsparkle.scene import StageScene
from usdsparkle_cli.main import cli
from pxr import UsdShade


def _render(stage, aovs=("beauty",), size=(64, 36)):
    renderer = Renderer(*size)
    try:
        images = renderer.render(StageScene(stage).frame(0.0), aovs=aovs)
        return renderer, images
    finally:
        renderer.release()


def test_distinct_materials_with_one_variant_key_share_one_program():
    count = 12
    keys = {tuple(sorted(sparkle_variant_fields(material_params(k), "multigrid").items()))
            for k in range(count)}
    assert len(keys) == 1  # the generated params differ in values, not in key switches
    renderer, _ = _render(material_grid_stage(count))
    assert renderer.stats.sparkle_materials == count
    assert renderer.stats.draw_calls == count
    assert len(renderer.stats.variant_keys) == 1
    assert renderer.programs.compile_count == 1
    assert renderer.stats.compile_ms > 0.0


def test_a_material_with_another_key_gets_its_own_program():
    stage = material_grid_stage(6)
    apply_sparkle(UsdShade.Material(stage.GetPrimAtPath("/World/Looks/M_3")), {"gridCount": 1})
    renderer, _ = _render(stage)
    keys = renderer.stats.variant_keys
    assert renderer.programs.compile_count == 2
    assert sorted(k.grid_count for k in keys) == [1, 3]


def test_each_draw_sets_its_own_material_uniforms():
    # Two tiles: each pixel of the two-material image is that of the stage with its tile's
    # material on both tiles, so no material's values leak into another's draw.
    _, mixed = _render(material_grid_stage(2), aovs=("sparkle",))
    _, only0 = _render(material_grid_stage(2, distinct=False, shared=0), aovs=("sparkle",))
    _, only1 = _render(material_grid_stage(2, distinct=False, shared=1), aovs=("sparkle",))
    mixed, only0, only1 = mixed["sparkle"], only0["sparkle"], only1["sparkle"]
    same0 = np.all(mixed == only0, axis=-1)
    same1 = np.all(mixed == only1, axis=-1)
    assert np.all(same0 | same1)
    differ = np.any(only0 != only1, axis=-1)
    assert np.any(same0 & differ) and np.any(same1 & differ)


def test_bench_materials_study_reports_compile_apart(tmp_path):
    out = tmp_path / "m.json"
    md = tmp_path / "m.md"
    result = CliRunner().invoke(cli, ["bench", "--materials", "3", "--resolution", "32x18",
                                      "--repeat", "1", "--json", str(out),
                                      "--markdown", str(md)])
    assert result.exit_code == 0, result.output
    study = json.loads(out.read_text())["materials"]
    many, one = study["stages"]["many"], study["stages"]["one"]
    assert (many["materials"], one["materials"]) == (3, 1)
    assert many["programs"] == one["programs"] == 1
    for entry in (many, one):
        assert all(c > k > 0 for c, k in zip(entry["cold_frame_ms"], entry["compile_ms"]))
    assert "## Many materials" in md.read_text()
    assert "3 materials / 1" in result.output


def test_bench_without_scenes_or_materials_is_bad_usage():
    result = CliRunner().invoke(cli, ["bench"])
    assert result.exit_code == 2
    assert "nothing to benchmark" in result.output
