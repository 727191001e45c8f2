"""`usdsparkle bench --study viewer` (usdsparkle/bench/viewer.py): the viewer window run under
Xvfb with a short script, its table made of the --stats it read, the screenshot of the last
run, and the usage errors. No timing is asserted: the table's cells are checked against the
stats the same run wrote."""
from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from usdsparkle.bench import viewer
from usdsparkle_cli.main import cli

REPO = Path(__file__).resolve().parents[1]
PLANE = REPO / "samples" / "paper" / "plane_1light.usda"
GLITTER = "/World/Looks/Glitter"
needs_extra = pytest.mark.skipif(
    importlib.util.find_spec("moderngl_window") is None
    or importlib.util.find_spec("imgui_bundle") is None,
    reason="the view extra is not installed (pip install '.[view]')")
needs_xvfb = pytest.mark.skipif(shutil.which("xvfb-run") is None, reason="xvfb-run not found "
                                "(Debian: apt-get install xvfb; .ci/run installs it)")


def _script(tmp_path: Path, steps: list) -> Path:
    path = tmp_path / "steps.json"
    path.write_text(json.dumps(steps))
    return path


def _bench(*args):
    return CliRunner().invoke(cli, ["bench", "--study", "viewer", *map(str, args)])


@needs_extra
@needs_xvfb
@pytest.mark.gl
def test_viewer_study_tabulates_the_stats_of_its_run_and_writes_the_window(tmp_path,
                                                                           monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)  # the window goes to xvfb-run
    out = tmp_path / "out"
    out.mkdir()
    script = _script(tmp_path, [
        {"wait": 1}, {"set": {"material": GLITTER, "input": "intensity", "value": 0.5}},
        {"quit": True}])
    result = _bench(PLANE, "--script", script, "--repeat", "1", "--resolution", "160x90",
                    "--json", out / "v.json", "--markdown", out / "v.md",
                    "--screenshot", out / "window.png")
    assert result.exit_code == 0, result.output
    report = json.loads((out / "v.json").read_text())
    (run,) = report["runs"]
    stats = run["stats"]
    assert stats["frames"] >= 2 and len(stats["edit_to_frame_ms"]) == 1
    assert report["display"].startswith("Xvfb")
    md = (out / "v.md").read_text()
    assert viewer.table(report) in md and report["command"] in md
    inter = stats["interaction_frame_ms"]
    assert f"| interaction frame, mean ms (draw + display) | {inter['mean']:.1f} |" in md
    assert f"| edit to updated frame, ms (1 edits) | {stats['edit_to_frame_ms'][0]:.0f} |" in md
    assert f"| frames drawn | {stats['frames']} |" in md
    drawn = stats["scene"]  # what the viewer's last frame drew: the plane, its one light
    assert drawn["draws"] >= 1 and drawn["triangles"] >= 2 and drawn["lights"] >= 1
    assert f"({drawn['draws']} draws, {drawn['triangles']} triangles, {drawn['lights']} " in md
    import OpenImageIO as oiio
    spec = oiio.ImageInput.open(str(out / "window.png")).spec()
    assert spec.width > 160 and spec.height >= 90  # the viewport and the panel
    assert sorted(p.name for p in out.iterdir()) == ["v.json", "v.md", "window.png"]


def _stats(mean: float, edits: list[float]) -> dict:
    summary = {"mean": mean, "p95": 2 * mean, "max": 3 * mean, "count": 4}
    return {"frames": 9, "frame_ms": summary, "interaction_frame_ms": summary,
            "refine_frame_ms": dict(summary, mean=300.0), "interaction_divisor": 3,
            "edit_to_frame_ms": edits, "gpu_uploads_after_first_frame": 0,
            "peak_rss_mib": 512.4}


def test_viewer_table_checks_each_run_against_the_targets():
    report = {"runs": [{"run": 1, "load": 0.5, "stats": _stats(50.0, [60.0, 80.0])},
                       {"run": 2, "load": 3.25, "stats": _stats(100.0, [110.0, 119.0])}]}
    text = viewer.table(report)
    assert "| `--stats` figure | run 1 | run 2 |" in text
    assert "| interaction frames per second (1000 / mean) | 20.0 | 10.0 |" in text
    assert "| interaction at >= 15 fps | met | not met |" in text
    assert "| edits within one interaction frame + 20 ms | 1 of 2 | 2 of 2 |" in text
    assert "| edit to updated frame, ms (2 edits) | 60, 80 | 110, 119 |" in text
    assert "| load average at the run's start (1 min) | 0.5 | 3.2 |" in text


def test_screenshot_step_goes_before_the_scripts_quit():
    steps = [{"wait": 1}, {"quit": True}]
    assert viewer.with_screenshot(steps, "w.png") == [
        {"wait": 1}, {"window_screenshot": "w.png"}, {"quit": True}]
    assert viewer.with_screenshot([{"wait": 2}], "w.png")[-1] == {"window_screenshot": "w.png"}


@needs_extra
def test_viewer_study_usage_errors(tmp_path, monkeypatch):
    result = _bench(PLANE)
    assert result.exit_code == 2 and "needs --script FILE" in result.output
    saving = _script(tmp_path, [{"wait": 1}, {"save": True}])
    result = _bench(PLANE, "--script", saving)
    assert result.exit_code == 2 and f"--script {saving}: step 1: a benchmark does not save" \
        in result.output
    result = _bench(PLANE, tmp_path / "missing.usda", "--script", saving)
    assert result.exit_code == 2 and "expected one SCENE, got 2" in result.output
    script = _script(tmp_path, [{"wait": 1}])
    result = _bench(PLANE, "--script", script, "--screenshot", tmp_path / "w.exr")
    assert result.exit_code == 2 and "--screenshot" in result.output
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.setattr(viewer.shutil, "which", lambda name: None)
    result = _bench(PLANE, "--script", script, "--json", tmp_path / "v.json")
    assert result.exit_code == 2 and "no DISPLAY is set and xvfb-run is not installed" \
        in result.output
    assert not (tmp_path / "v.json").exists()
