"""The viewer study (`usdsparkle bench --study viewer SCENE --script FILE`): the interactive
window's own frame figures, from `usdsparkle view --stats`, over `--repeat` runs of one script.

Each run is a fresh `usdsparkle view SCENE --script FILE --stats ...` process: a real GLFW
window on the current DISPLAY, or on a virtual X server through `xvfb-run` where there is no
DISPLAY. The figures are the viewer's (`ViewerSession.stats_json`: a frame runs from the start
of its drawing to the end of its buffer swap, interaction frames are the 1-sample ones,
refinement frames the K x K strips); this study only runs the window and tabulates what it
wrote. The script may not save (the study never changes the user's layers); its edits stay in
the viewer's memory. With a screenshot path, the last run writes the whole window (panel
included) just before its script ends (the README's picture of the viewer).
"""
from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Callable

from ..view.session import TARGET_FPS
from .report import generated_at, regenerate_lines

# The issue 13 targets the table checks each run against: the viewer's own TARGET_FPS, and
# an edit's frame within one interaction frame plus EDIT_SLACK_MS.
EDIT_SLACK_MS = 20.0


class ViewerUnavailable(RuntimeError):
    """No display to open the window on (exit 2)."""


class ViewerRunFailed(RuntimeError):
    """A run of the viewer exited with an error; `exit_code` is the viewer's."""

    def __init__(self, message: str, exit_code: int):
        super().__init__(message)
        self.exit_code = exit_code


def display_command(width: int, height: int) -> tuple[list[str], str]:
    """The command prefix that gives the window a display, and the display's name: none
    under a DISPLAY, else xvfb-run with a screen that holds the viewport and the panel."""
    if os.environ.get("DISPLAY"):
        return [], f"DISPLAY={os.environ['DISPLAY']}"
    xvfb = shutil.which("xvfb-run")
    if xvfb is None:
        raise ViewerUnavailable("--study viewer opens the viewer window: no DISPLAY is set and "
                                "xvfb-run is not installed (Debian: apt-get install xvfb)")
    screen = f"{max(1400, width + 440)}x{max(800, height + 260)}x24"
    return [xvfb, "-a", "-s", f"-screen 0 {screen}"], f"Xvfb {screen} (xvfb-run)"


def with_screenshot(steps: list, path: str) -> list:
    """The steps with a whole-window screenshot to `path` before the script ends (before its
    first quit, or at its end)."""
    quits = [i for i, step in enumerate(steps) if "quit" in step]
    at = quits[0] if quits else len(steps)
    return steps[:at] + [{"window_screenshot": path}] + steps[at:]


def run_viewer(scene: str, steps: list, resolution: tuple[int, int], prefix: list[str],
               folder: Path) -> dict:
    """One `usdsparkle view` run of `steps`; its --stats JSON."""
    script, stats = folder / "steps.json", folder / "stats.json"
    script.write_text(json.dumps(steps))
    stats.unlink(missing_ok=True)
    command = [*prefix, sys.executable, "-m", "usdsparkle_cli.main", "view", scene,
               "--resolution", "x".join(map(str, resolution)), "--script", str(script),
               "--stats", str(stats)]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0 or not stats.is_file():
        lines = [line for line in (done.stderr + done.stdout).splitlines() if line.strip()]
        raise ViewerRunFailed(f"usdsparkle view {scene} exited {done.returncode}: "
                              + (lines[-1] if lines else "no message"), done.returncode)
    return json.loads(stats.read_text())


def viewer_study(scene: str, script: str, steps: list, resolution: tuple[int, int],
                 repeats: int, command: str, screenshot: str | None = None,
                 on_run: Callable[[dict], None] = lambda run: None) -> dict:
    """`repeats` runs of the viewer on `steps` (the parsed `script`); the JSON-ready report
    `markdown` writes. `screenshot`: the last run also writes the window there (atomically).
    `on_run(run)` after each run (progress)."""
    from ..atomic import atomic_path
    from .device import device_info

    prefix, display = display_command(*resolution)
    runs = []
    with tempfile.TemporaryDirectory(prefix="usdsparkle-viewer-bench-") as tmp:
        for i in range(repeats):
            last = screenshot is not None and i == repeats - 1
            with (atomic_path(screenshot) if last else contextlib.nullcontext()) as shot:
                load = os.getloadavg()[0]
                stats = run_viewer(scene, with_screenshot(steps, str(shot)) if last else steps,
                                   resolution, prefix, Path(tmp))
            runs.append({"run": i + 1, "load": load, "stats": stats})
            on_run(runs[-1])
    return {"scene": scene, "script": script, "resolution": "x".join(map(str, resolution)),
            "repeats": repeats, "runs": runs, "display": display, "screenshot": screenshot,
            "device": device_info()["description"], "command": command,
            "date": generated_at()}


def _summary(values: list[float]) -> str:
    return ", ".join(f"{v:.0f}" for v in values) or "-"


def table(report: dict) -> str:
    """The figures of every run, one column per run (docs/viewer.md quotes it)."""
    runs = [r["stats"] for r in report["runs"]]
    rows = [
        ("load average at the run's start (1 min)", [f"{r['load']:.1f}" for r in report["runs"]]),
        ("frames drawn", [str(s["frames"]) for s in runs]),
        ("interaction frame, mean ms (draw + display)",
         [f"{s['interaction_frame_ms']['mean']:.1f}" for s in runs]),
        ("interaction frame, p95 ms", [f"{s['interaction_frame_ms']['p95']:.1f}" for s in runs]),
        ("interaction frames per second (1000 / mean)",
         [f"{_fps(s):.1f}" for s in runs]),
        ("interaction divisor reached", [str(s["interaction_divisor"]) for s in runs]),
        ("refinement strip, mean ms", [f"{s['refine_frame_ms']['mean']:.0f}" for s in runs]),
        (f"edit to updated frame, ms ({len(runs[0]['edit_to_frame_ms'])} edits)",
         [_summary(s["edit_to_frame_ms"]) for s in runs]),
        ("GPU uploads after the first frame",
         [str(s["gpu_uploads_after_first_frame"]) for s in runs]),
        ("peak RSS, MiB", [f"{s['peak_rss_mib']:.0f}" for s in runs]),
        (f"interaction at >= {TARGET_FPS:g} fps", [_yes(_fps(s) >= TARGET_FPS) for s in runs]),
        (f"edits within one interaction frame + {EDIT_SLACK_MS:g} ms",
         [f"{_edits_in_time(s)} of {len(s['edit_to_frame_ms'])}" for s in runs]),
    ]
    lines = ["| `--stats` figure | " + " | ".join(f"run {r['run']}" for r in report["runs"])
             + " |", "|---|" + "---|" * len(runs)]
    lines += [f"| {label} | " + " | ".join(cells) + " |" for label, cells in rows]
    return "\n".join(lines) + "\n"


def _fps(stats: dict) -> float:
    mean = stats["interaction_frame_ms"]["mean"]
    return 1000.0 / mean if mean > 0 else 0.0


def _yes(value: bool) -> str:
    return "met" if value else "not met"


def _edits_in_time(stats: dict) -> int:
    budget = stats["interaction_frame_ms"]["mean"] + EDIT_SLACK_MS
    return sum(1 for ms in stats["edit_to_frame_ms"] if ms <= budget)


def markdown(report: dict) -> str:
    """The report: how it was made, the machine and display, and the table."""
    scene = report["runs"][0]["stats"].get("scene", {})
    size = (f" ({scene['draws']} draws, {scene['triangles']} triangles, {scene['lights']} "
            "lights after culling, in the last frame of run 1)" if scene else "")
    return "\n".join([
        f"# Viewer frame times: `{report['scene']}`", "",
        *regenerate_lines(report["command"], "viewer"),
        f"Generated on {report['date']}. **Machine:** {report['device']}; the window on "
        f"{report['display']}. **The machine was shared with other work while this ran** "
        "(the load average row): compare runs of one report, not reports.", "",
        f"{report['repeats']} runs of `usdsparkle view {report['scene']} --resolution "
        f"{report['resolution']} --script {report['script']} --stats ...`{size}, each a fresh "
        "process. The figures are the viewer's own `--stats` (docs/viewer.md).", "",
        table(report)])
