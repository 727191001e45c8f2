"""The bench's studies (`usdsparkle bench --study methods|quality|materialx`, bench/studies.py)
at tiny sizes: each produces its table rows, JSON and figure; the cross-reference error
behaves (a method matches its own reference, not another's); the crop camera is a 1:1 crop.
And the scripts the studies replaced are gone with their callers. No timing is asserted."""
from __future__ import annotations

import importlib.util
import json
import re
import subprocess
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from click.testing import CliRunner

from usdsparkle.bench.pool import RendererPool
from usdsparkle.bench.quality import quality_tokens
from usdsparkle.bench.studies import crop_camera, cross_reference_study, quality_configs
from usdsparkle.core import methods as registry
from usdsparkle_cli.main import cli

REPO = Path(__file__).resolve().parents[1]
PAPER = REPO / "samples" / "paper"
TINY = ["--resolution", "48x27", "--repeat", "1", "--warmup", "1", "--error-resolution",
        "24x14", "--reference-ssaa", "2", "--error-ssaa", "1"]


def _run(tmp_path, *args):
    out = {k: tmp_path / f"study.{k}" for k in ("json", "md", "png")}
    result = CliRunner().invoke(cli, ["bench", *TINY, *args, "--json", str(out["json"]),
                                      "--markdown", str(out["md"]), "--plot", str(out["png"])])
    assert result.exit_code == 0, result.output
    return json.loads(out["json"].read_text()), out["md"].read_text(), out["png"]


@pytest.mark.gl
def test_methods_study_times_every_method_and_measures_them_against_the_references(tmp_path):
    methods = [registry.PAPER.name, registry.DELIOT.name, registry.HYBRID.name,
               registry.NONE.name]
    report, md, png = _run(tmp_path, "--study", "methods", str(PAPER / "plane_1light.usda"),
                           str(PAPER / "sphere_1light.usda"), "--methods", ",".join(methods),
                           "--no-temporal")
    assert report["options"]["study"] == "methods" and report["targets"] == []
    sparkling = methods[:3]
    for scene in report["scenes"]:
        assert list(scene["methods"]) == methods  # timed: the Table II columns
        cross = scene["cross_reference"]
        assert cross["references"] == [registry.DELIOT.name, registry.PAPER.name]
        assert [e["method"] for e in cross["entries"]] == sparkling
        for e in cross["entries"]:
            assert all(np.isfinite(v) and v >= 0 for v in e["errors"].values())
        assert "panels" not in scene  # images go to the figure, not the JSON
        for m in sparkling:
            assert re.search(rf"\| {scene['name']} \| {m} \| [\d.]+ \| [\d.e-]+ \| [\d.e-]+ \|", md)
    assert "### Table II layout" in md and "| plane | sphere |" in md
    assert "## Targets" not in md and "![every method side by side](study.png)" in md
    spec = oiio.ImageInput.open(str(png)).spec()
    assert spec.width > 3 * 100 and spec.height > 2 * 50  # 3 methods x 2 scenes of panels


@pytest.mark.gl
def test_a_method_matches_its_own_reference_and_not_another_methods():
    from usdsparkle.scene.loader import load_scene
    scene = load_scene(str(PAPER / "plane_1light.usda"))
    with RendererPool() as pool:
        # reference SSAA 1: the reference's samples are the GL image's own
        study = cross_reference_study(scene, [registry.DELIOT.name, registry.PAPER.name],
                                      [registry.DELIOT.name, registry.PAPER.name], 40, 24, 1,
                                      pool)
    errors = {e["method"]: e["errors"] for e in study["entries"]}
    for own, other in ((registry.DELIOT.name, registry.PAPER.name),
                       (registry.PAPER.name, registry.DELIOT.name)):
        # float32 against float64 at the same samples (the aliased paper mode flips a few
        # cells: 0.017 measured), against another model's look tens of times more
        assert errors[own][own] < 0.05, errors
        assert errors[own][other] > 10 * errors[own][own], errors


@pytest.mark.gl
def test_quality_study_rows_cover_every_mode_on_the_view_the_crop_and_in_time(tmp_path):
    report, md, png = _run(tmp_path, "--study", "quality", str(PAPER / "plane_1light.usda"),
                           "--temporal-frames", "2", "--temporal-resolution", "24x14",
                           "--temporal-reference-ssaa", "2", "--error-ssaa", "1,2",
                           "--reference-ssaa", "4")
    assert report["methods"].keys() == {registry.PAPER.name}
    labels = [e["label"] for e in report["error_vs_time"]]
    expected = [c.label() for c in quality_configs((1, 2))]
    assert labels == expected and len(expected) == len(quality_tokens()) + 1
    assert [e["label"] for e in report["quality_crop"]["entries"]] == expected
    assert report["quality_crop"]["window"] == [12, 6, 24, 14]  # the centre of 48x27
    sampled = report["quality_sampled"]  # windows of the timed 48x27 view: one fits
    assert [e["label"] for e in sampled["entries"]] == [c.label() for c in
                                                        quality_configs((1,)) if c.ssaa == 1]
    assert (sampled["view"], sampled["windows"], sampled["pixels"]) == ([48, 27], 1, 16 * 16)
    for e in report["error_vs_time"] + report["quality_crop"]["entries"] + sampled["entries"]:
        assert np.isfinite(e["error"]) and e["error"] >= 0
    temporal = report["temporal"]["methods"]
    assert list(temporal) == [f"{registry.PAPER.name} {q}" for q in quality_tokens()]
    for label in expected:
        assert re.search(rf"\| {label} \| [\d.]+ \| [\d.]+x \| [\d.e-]+ \| [\d.e-]+ \|", md), label
    assert "| converged |" in md and "## Quality modes" in md
    assert oiio.ImageInput.open(str(png)).spec().width > 0


@pytest.mark.gl
def test_crop_camera_renders_the_window_of_the_full_view():
    from usdsparkle.render import Renderer
    from usdsparkle.scene.loader import load_scene
    scene = load_scene(str(PAPER / "plane_1light.usda"))
    renderer = Renderer(64, 36)
    full = renderer.render(scene, ("sparkle",))["sparkle"]
    window = (20, 8, 24, 14)
    crop = Renderer(24, 14).render(crop_camera(scene, 64, 36, window), ("sparkle",))["sparkle"]
    part = full[8:22, 20:44]
    assert np.abs(crop - part).mean() <= 1e-3 * max(float(np.abs(part).mean()), 1e-6)
    shifted = full[9:23, 21:45]
    assert np.abs(crop - shifted).mean() > 10 * np.abs(crop - part).mean()


@pytest.mark.gl
def test_materialx_study_times_both_shadings_of_each_teapot_and_draws_the_figure(
        tmp_path, usd_wg_assets):
    report, md, png = _run(tmp_path, "--study", "materialx", "--assets", str(usd_wg_assets))
    names = ["teapot BrassTiled", "teapot Plastic", "teapot Plastic, uniform dome",
             "teapot Plastic, textured dome"]
    assert [s["name"] for s in report["scenes"]] == names
    for scene in report["scenes"]:
        assert list(scene["methods"]) == ["materialx", "usdpreviewsurface"]
        shading = scene["stats"]["shading"]
        assert all("MaterialXGenGlsl program" in v for v in shading["materialx"].values())
        assert all("through its UsdPreviewSurface mapping" in v
                   for v in shading["usdpreviewsurface"].values())
        assert scene["methods"]["materialx"]["compile_ms"] > 0  # MaterialX compile apart
        assert "panels" not in scene
    plastic = report["scenes"][1]["materialx"]["relative_rmse"]
    assert 0 < plastic < 0.1  # the same material drawn by two programs: close, not equal
    assert report["scenes"][3]["materialx"]["prefilter_ms"] > 0
    assert re.search(r"\| MaterialX program \| [\d.]+ \| [\d.]+ \| [\d.]+x \|", md)
    assert "![the MaterialXTest teapot" in md
    spec = oiio.ImageInput.open(str(png)).spec()
    assert spec.width >= 3 * 785 and spec.height >= 2 * 451  # 1:1 panels, 2 variants x 3


def test_materialx_study_without_the_assets_is_a_usage_error(tmp_path):
    missing = tmp_path / "no-assets"
    result = CliRunner().invoke(cli, ["bench", "--study", "materialx", "--assets", str(missing)])
    assert result.exit_code == 2 and isinstance(result.exception, SystemExit)
    assert str(missing) in result.output and "basicTextured.usda" in result.output
    result = CliRunner().invoke(cli, ["bench", "--study", "materialx", "--assets",
                                      str(tmp_path), str(PAPER / "plane_1light.usda")])
    assert result.exit_code == 2 and "takes no SCENES" in result.output


def test_the_replaced_scripts_and_their_callers_are_gone():
    """peers/measure.py, peers/figure.py, docs/quality_figures.py,
    docs/materialx_figures.py, docs/contact_sheet.py and docs/viewer_screenshot.sh became
    bench studies."""
    for module in ("usdsparkle.peers.measure", "usdsparkle.peers.figure"):
        assert importlib.util.find_spec(module) is None, module
    for script in ("quality_figures.py", "materialx_figures.py", "contact_sheet.py",
                   "viewer_screenshot.sh"):
        assert not (REPO / "docs" / script).exists()
    tracked = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True,
                             check=True).stdout.split()
    names = ("peers.measure", "peers/measure", "peers.figure", "peers/figure",
             "quality_figures", "materialx_figures", "materialx_timing", "docs/contact_sheet.py",
             "viewer_screenshot.sh")
    callers = [f for f in tracked if f.endswith((".py", ".md", ".toml", ".sh", ".cfg", "run"))
               and f not in ("tests/test_bench_studies.py", "tests/test_benchmarks_doc.py")
               and any(n in (REPO / f).read_text(errors="replace") for n in names)]
    assert callers == []
    # each doc names the bench command that made its tables and figures
    assert "usdsparkle bench --study methods" in (REPO / "docs" / "methods.md").read_text()
    assert "usdsparkle bench --study quality" in (REPO / "docs" / "quality.md").read_text()
    assert "usdsparkle bench --study materialx" in (REPO / "docs" / "materialx.md").read_text()
    assert "usdsparkle bench --study contact-sheet" in (REPO / "docs" / "contact_sheet.md"
                                                        ).read_text()
