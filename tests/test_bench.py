"""usdsparkle bench: JSON schema, interleaving, scene stats, error figures against the float64
reference, Pareto front, markdown, plot (matplotlib) and exit codes. Tiny resolutions and few frames; no
assertion depends on a measured time."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest

from usdsparkle.bench.errors import ReferenceCache, measure_errors
from usdsparkle.core.metrics import relative_rmse
from usdsparkle.bench.pool import RendererPool
from usdsparkle.bench.quality import (QualityConfig, configs_for, with_default_sparkle,
                                      with_sparkle_params)
from usdsparkle.bench.stats import frame_time_stats, pareto_front
from usdsparkle.bench.temporal import change_figures, dolly, lod_level
from usdsparkle.bench.timing import TimingVariant, interleaved_order, time_variants
from usdsparkle.core.params import SparkleParams
from testscenes import sparkle_quad_scene
from usdsparkle_cli.main import cli

REPO = Path(__file__).resolve().parents[1]
PLANE_1 = REPO / "samples" / "paper" / "plane_1light.usda"
PLANE_3 = REPO / "samples" / "paper" / "plane_3light.usda"
# The smallest run that still exercises every part.
TINY = ["--resolution", "48x27", "--repeat", "2", "--warmup", "1",
        "--error-resolution", "24x14", "--reference-ssaa", "4", "--error-ssaa", "1,2",
        "--temporal-frames", "2", "--temporal-resolution", "24x14",
        "--temporal-reference-ssaa", "2"]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """One CLI run on plane_1light and plane_3light with every output (shared by tests)."""
    from click.testing import CliRunner

    out = tmp_path_factory.mktemp("bench")
    paths = {k: out / name for k, name in (("json", "bench.json"), ("md", "bench.md"),
                                           ("png", "plot.png"))}
    result = CliRunner().invoke(cli, ["bench", str(PLANE_1), str(PLANE_3), *TINY, "--uber",
                                      "--error-scenes", "plane_1light*",
                                      "--temporal-scenes", "plane_1light*",
                                      "--json", str(paths["json"]),
                                      "--markdown", str(paths["md"]), "--plot", str(paths["png"])])
    assert result.exit_code == 0, result.output
    return result, paths, json.loads(paths["json"].read_text())


# ---------------------------------------------------------------- pure functions
def test_interleaved_order_alternates_variants_within_each_frame():
    order = list(interleaved_order(2, ["A", "B"], 2))
    assert [name for _, _, name in order] == ["A", "B", "A", "B", "A", "B", "A", "B"]
    assert [f for f, _, _ in order] == [0, 0, 0, 0, 1, 1, 1, 1]


class _RecordingRenderer:
    """Stands in for Renderer: records which variant drew which frame, in order."""

    def __init__(self, name: str, log: list):
        self.name, self.log = name, log

    def time_frame(self, scene) -> float:
        self.log.append((self.name, scene))
        return 1.0


def test_time_variants_warms_up_then_interleaves():
    log: list = []
    variants = [TimingVariant(n, _RecordingRenderer(n, log)) for n in ("A", "B")]
    time_variants(["f0", "f1"], variants, warmup=1, repeat=2)
    assert log == [("A", "f0"), ("B", "f0"), ("A", "f0"), ("B", "f0"), ("A", "f0"), ("B", "f0"),
                   ("A", "f1"), ("B", "f1"), ("A", "f1"), ("B", "f1"), ("A", "f1"), ("B", "f1")]
    assert [len(f) for f in variants[0].per_frame_ms] == [2, 2]
    assert len(variants[1].times_ms) == 4


def test_settling_renders_precede_each_timed_one_untimed():
    log: list = []
    variants = [TimingVariant(n, _RecordingRenderer(n, log)) for n in ("A", "B")]
    time_variants(["f0"], variants, warmup=1, repeat=2, settle=1)
    # warm-up A B, then (settle, timed) pairs interleaved: A A B B A A B B.
    assert [name for name, _ in log] == ["A", "B", "A", "A", "B", "B", "A", "A", "B", "B"]
    assert len(variants[0].times_ms) == 2 and len(variants[1].times_ms) == 2


def test_frame_time_stats():
    s = frame_time_stats([4.0, 1.0, 2.0, 3.0, 10.0])
    assert (s["mean"], s["min"], s["max"], s["median"], s["samples"]) == (4.0, 1.0, 10.0, 3.0, 5)
    assert s["p95"] == pytest.approx(np.percentile([1, 2, 3, 4, 10], 95))
    with pytest.raises(ValueError):
        frame_time_stats([])


def test_pareto_front_on_synthetic_points():
    points = [(1.0, 5.0), (2.0, 3.0), (2.0, 4.0), (3.0, 3.0), (4.0, 1.0), (0.5, 9.0),
              (5.0, 1.0), (4.0, 1.0)]
    # (2, 4) and (3, 3) are dominated by (2, 3); (5, 1) and the duplicate (4, 1) by (4, 1).
    assert pareto_front(points) == [5, 0, 1, 4]
    assert pareto_front([]) == []


def test_configs_cover_the_issue_settings():
    configs = configs_for("multigrid", (1, 2, 4))
    assert {c.ssaa for c in configs} == {1, 2, 4}
    assert {c.seed_count for c in configs} >= {None, 1, 6}
    assert {c.grid_count for c in configs} >= {None, 1}
    assert {c.noise for c in configs} == {"runtime", "texture", "off"}
    for c in configs:
        d = c.as_json(SparkleParams())
        assert "quality" in d and "ssaa" in d
    wang = configs_for("wang2016", (1,))
    assert all(c.seed_count is None and c.grid_count is None for c in wang)
    # The glint methods have no seeds, grids or noise: only the SSAA levels are swept.
    for glint in ("deliot2023", "zirr2016", "chermain2020"):
        assert [c.label() for c in configs_for(glint, (1, 2))] == ["ssaa 1", "ssaa 2"]
        assert configs_for(glint, (1,))[0].as_json()["seedCount"] is None
    assert len(configs_for("hybrid", (1,))) > 1  # its far part is multi-grid


def test_quality_tokens_become_configs_when_params_have_them():
    from usdsparkle.core.params import SPEC_BY_FIELD

    spec = SPEC_BY_FIELD.get("quality")
    if spec is None:
        pytest.skip("SparkleParams has no quality field yet")
    tokens = {c.quality for c in configs_for("multigrid", (1,)) if c.quality}
    # All of them: a scene may author any mode (the paper scenes author paper), and the
    # default footprint must still be measured there.
    assert tokens == set(spec.tokens)


def test_param_changes_reach_every_sparkle_material():
    scene = sparkle_quad_scene()
    changed = with_sparkle_params(scene, seed_count=6, jitter=0.0)
    params = [m.sparkle for m in changed.materials.values() if m.sparkle is not None]
    assert params and all(p.seed_count == 6 and p.jitter == 0.0 for p in params)
    assert all(m.sparkle.seed_count == 3 for m in scene.materials.values() if m.sparkle)
    plain = with_default_sparkle(sparkle_quad_scene(None))
    assert all(m.sparkle == SparkleParams() for m in plain.materials.values())


def test_lod_levels_and_change_figures():
    assert lod_level(np.array([0.0, 2.0, 2.5, 7.0])).tolist() == [4, 4, 5, 6]
    still = [np.ones((4, 4, 3))] * 3
    levels = [np.zeros((4, 4), int)] * 3
    covered = [np.ones((4, 4), bool)] * 3
    assert change_figures(still, levels, covered)["flicker"] == 0.0
    # One pixel changes level between frames 1 and 2 and jumps there by 2, else 0.
    images = [np.zeros((4, 4, 3)) for _ in range(3)]
    images[2][0, 0] = 2.0
    lv = [np.zeros((4, 4), int), np.zeros((4, 4), int), np.zeros((4, 4), int)]
    lv[2][0, 0] = 1
    fig = change_figures(images, lv, covered)
    assert fig["lod_pop_pixels"] == 1
    assert fig["lod_changed_change"] == pytest.approx(2.0)
    assert fig["lod_steady_change"] == 0.0


def test_dolly_backs_the_camera_away():
    scene = sparkle_quad_scene()
    frames = dolly(scene, 3)
    d = [np.linalg.norm(f.camera.position) for f in frames]
    assert d[0] == pytest.approx(np.linalg.norm(scene.camera.position)) and d[0] < d[1] < d[2]


# ---------------------------------------------------------------- errors (behaviour, not time)
def test_reference_error_against_itself_is_zero_and_ssaa_reduces_error():
    scene = sparkle_quad_scene()
    ref = ReferenceCache(scene, 24, 24, 8)
    image = ref.sparkle(QualityConfig("multigrid"))
    assert image.max() > 0 and relative_rmse(image, image) == 0.0
    with RendererPool() as pool:
        entries = measure_errors(scene, [QualityConfig("multigrid", ssaa=1),
                                         QualityConfig("multigrid", ssaa=4)],
                                 pool, ref, use_flip=False)
    one, four = (e["error"] for e in entries)
    assert 0 < four < one


def test_relative_rmse_scale_and_floor():
    ref = np.full((4, 4, 3), 2.0)
    assert relative_rmse(ref * 1.5, ref) == pytest.approx(0.5)
    assert np.isfinite(relative_rmse(np.ones((2, 2, 3)), np.zeros((2, 2, 3))))
    with pytest.raises(ValueError):
        relative_rmse(np.zeros((2, 2, 3)), np.zeros((3, 2, 3)))


# ---------------------------------------------------------------- the command
def test_json_schema_and_keys(tiny_run):
    _, _, report = tiny_run
    assert {"device", "scenes", "targets", "light_ratios", "options"} <= set(report)
    assert "llvmpipe" in report["device"] or "GPU" in report["device"]
    one = next(s for s in report["scenes"] if s["name"] == "plane_1light")
    assert {"scene", "resolution", "device", "methods", "error_vs_time", "temporal"} <= set(one)
    assert one["resolution"] == [48, 27]
    for method in ("multigrid", "wang2016", "none"):
        assert set(one["methods"][method]["frame_ms"]) >= {"mean", "min", "max", "p95", "median"}
    assert {"multigrid:noise=off", "multigrid:noise=texture", "multigrid:uber"} \
        <= set(one["variants"])
    entries = one["error_vs_time"]
    assert entries and all({"method", "config", "frame_ms", "error"} <= set(e) for e in entries)
    assert all(e["config"]["ssaa"] in (1, 2) for e in entries)
    assert all("quality" in e["config"] for e in entries if e["method"] == "multigrid")
    assert any(e["pareto"] for e in entries)
    temporal = one["temporal"]["methods"]["multigrid"]
    assert {"gl", "reference", "flicker_vs_reference"} <= set(temporal)
    three = next(s for s in report["scenes"] if s["name"] == "plane_3light")
    assert three["error_vs_time"] == [] and three["temporal"] is None
    assert set(report["light_ratios"]["plane"]) == {"multigrid", "wang2016", "none"}
    keys = {t["key"] for t in report["targets"]}
    assert {"multigrid/wang2016", "multigrid/none", "noise_on/noise_off", "3light/1light",
            "uber/specialised"} <= keys
    assert all(t["measured"] is not None and t["measured"] > 0 for t in report["targets"])


def test_stats_of_the_paper_planes(tiny_run):
    _, _, report = tiny_run
    by_name = {s["name"]: s for s in report["scenes"]}
    for name, lights in (("plane_1light", 1), ("plane_3light", 3)):
        st = by_name[name]["stats"]
        assert st["triangles"] == 1568 and st["draw_calls"] == 1
        assert st["lights"] == lights and st["lights_after_culling"] == lights
        assert st["sparkle_materials"] == 1
        assert by_name[name]["methods"]["none"]["sparkle_materials"] == 0


def test_markdown_and_plot(tiny_run):
    _, paths, _ = tiny_run
    text = paths["md"].read_text()
    for heading in ("## Scenes", "## Frame time per method", "## Targets",
                    "## Error against run time", "### plane_1light: Pareto front",
                    "## Temporal stability"):
        assert heading in text
    assert "| plane_1light | multigrid |" in text and "**Machine:**" in text
    assert "usdsparkle bench" in text and "(plot.png)" in text
    image = oiio.ImageInput.open(str(paths["png"]))
    assert image is not None
    spec = image.spec()
    image.close()
    assert spec.width >= 600 and spec.height >= 400


@pytest.mark.parametrize("args, message", [
    (["bench", "missing.usda"], "no such scene"),
    (["bench", str(PLANE_1), "--methods", "multigrid,bogus"], "bogus"),
    (["bench", str(PLANE_1), "--frames", "1:x"], "--frames"),
    (["bench", str(PLANE_1), "--resolution", "big"], "--resolution"),
    (["bench", str(PLANE_1), "--reference-ssaa", "4", "--error-ssaa", "1,4"], "--reference-ssaa"),
])
def test_bad_input_exits_2(cli_runner, args, message):
    result = cli_runner.invoke(cli, args)
    assert result.exit_code == 2, result.output
    assert message in result.output and "Traceback" not in result.output


def test_unreadable_scene_exits_2(cli_runner, tmp_path):
    bad = tmp_path / "broken.usda"
    bad.write_text("#usda 1.0\n(\n  this is not usd\n")
    result = cli_runner.invoke(cli, ["bench", str(bad), "--no-error", "--no-temporal"])
    assert result.exit_code == 2, result.output
    assert "broken.usda" in result.output


def test_real_asset(cli_runner, usd_wg_assets, tmp_path):
    teapot = usd_wg_assets / "full_assets" / "Teapot" / "Teapot.usd"
    if not teapot.is_file():
        pytest.skip(f"{teapot} not present")
    out = tmp_path / "teapot.json"
    result = cli_runner.invoke(cli, ["bench", str(teapot), "--sparkle-all", "--resolution",
                                     "48x27", "--repeat", "1", "--no-error", "--no-temporal",
                                     "--json", str(out)])
    assert result.exit_code == 0, result.output
    data = json.loads(out.read_text())
    assert data["stats"]["triangles"] > 0 and data["stats"]["sparkle_materials"] >= 1
    assert data["methods"]["multigrid"]["frame_ms"]["mean"] > 0


def test_paper_tables_put_methods_in_rows_and_objects_in_columns():
    from usdsparkle.bench.report import paper_tables_section

    def scene(name, ms):
        return {"name": name, "methods": {m: {"frame_ms": {"mean": v, "max": v + 1, "min": v - 1}}
                                          for m, v in ms.items()}}
    lines = paper_tables_section([scene("plane_1light", {"multigrid": 20.0, "none": 5.0}),
                                  scene("cube_1light", {"multigrid": 12.0, "none": 4.0}),
                                  scene("animated", {"multigrid": 40.0})])
    text = "\n".join(lines)
    assert "| method | plane | cube |" in text
    assert "| multigrid | 20.0 | 12.0 |" in text and "| none | 5.00 | 4.00 |" in text
    assert "Table III" not in text  # no 3-light scene measured
    assert "| multigrid | 40.0 | 41.0 | 39.0 |" in text  # Table IV: average, max, min


def test_plot_without_matplotlib_exits_2_with_the_install_line(cli_runner, monkeypatch, tmp_path):
    import sys
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    result = cli_runner.invoke(cli, ["bench", str(PLANE_1), "--plot", str(tmp_path / "p.png"),
                                     "--no-error", "--no-temporal"])
    assert result.exit_code == 2, result.output
    assert "usdsparkle[bench]" in result.output and "Traceback" not in result.output
    assert not (tmp_path / "p.png").exists()


def test_outputs_in_a_missing_folder_need_mkdir(cli_runner, tmp_path):
    target = tmp_path / "not" / "there" / "bench.json"
    result = cli_runner.invoke(cli, ["bench", str(PLANE_1), "--json", str(target),
                                     "--no-error", "--no-temporal"])
    assert result.exit_code == 2, result.output
    assert "does not exist" in result.output and "--mkdir" in result.output
    assert not (tmp_path / "not").exists()


def test_atomic_path_never_creates_folders(tmp_path):
    from usdsparkle.atomic import atomic_path
    with pytest.raises(FileNotFoundError, match="does not exist"):
        with atomic_path(tmp_path / "missing" / "x.txt") as tmp:
            tmp.write_text("never")
    assert not (tmp_path / "missing").exists()


def test_compile_note_says_where_the_compile_went():
    """QA F4: without any untimed render the report must not claim a warm-up paid the
    compile; with one it names the render that did."""
    from usdsparkle.bench.report import compile_note, frame_time_section

    assert "warm-up render" in compile_note({"warmup": 1, "settle": 0})
    assert "settling render" in compile_note({"warmup": 0, "settle": 1})
    none = compile_note({"warmup": 0, "settle": 0})
    assert "**in** the first timed frame" in none and "paid it" not in none
    text = "\n".join(frame_time_section([], {"warmup": 0, "settle": 0}))
    assert "**in** the first timed frame" in text


def test_noise_texture_build_is_setup_not_frame_time():
    """QA F4: the 3D noise texture is built once, counted in `setup_ms` (which time_frame
    subtracts), not again on later frames; a renderer sharing it counts on its owner."""
    from usdsparkle.render.renderer import Renderer

    scene = sparkle_quad_scene(SparkleParams())
    owner = Renderer(16, 9, method_override="multigrid", noise="texture")
    sharer = Renderer(8, 4, method_override="multigrid", noise="texture", share=owner)
    try:
        assert owner.setup_ms == 0.0
        sharer.time_frame(scene)
        built = owner.setup_ms
        assert built > 0.0 and sharer.setup_ms == 0.0
        owner.time_frame(scene)
        sharer.time_frame(scene)
        assert owner.setup_ms == built  # built once
        runtime = Renderer(16, 9, method_override="multigrid")
        runtime.time_frame(scene)
        assert runtime.setup_ms == 0.0  # runtime noise builds nothing
        runtime.release()
    finally:
        sharer.release()
        owner.release()
