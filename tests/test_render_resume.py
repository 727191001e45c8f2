"""`usdsparkle render --resume` redoes exactly the frames whose file was written with other
settings (EXR header attributes, PNG text chunks) and says how many it kept and why."""
from __future__ import annotations

import os

import pytest

from usdsparkle_cli.main import cli

from test_render_cli import STAGE

pytestmark = pytest.mark.gl


def render(cli_runner, *args):
    result = cli_runner.invoke(cli, ["render", *map(str, args), "--mkdir"],
                               catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return result.output


@pytest.mark.parametrize("ext", ["exr", "png"])
def test_resume_redoes_exactly_the_frames_with_other_settings(cli_runner, tmp_path, ext):
    scene = tmp_path / "scene.usda"
    scene.write_text(STAGE.replace("endTimeCode = 3", "endTimeCode = 6"))
    out = tmp_path / "out" / f"f.####.{ext}"
    frame = [out.parent / f"f.{i:04d}.{ext}" for i in range(7)]  # frame[i] is frame i
    render(cli_runner, scene, "-o", out, "--frames", "1:4", "--resolution", "32x18")
    render(cli_runner, scene, "-o", out, "--frames", "5:6", "--resolution", "40x24")
    stamps = {i: frame[i].stat().st_mtime_ns for i in range(1, 7)}

    # Frames 1-4 were 32x18, 5-6 already 40x24.
    text = render(cli_runner, scene, "-o", out, "--frames", "1:6", "--resolution", "40x24",
                  "--resume")
    assert "resume: kept 2 frames; rendering 4 again (4 other resolution (32x18, now 40x24))" \
        in text
    assert [i for i in range(1, 7) if frame[i].stat().st_mtime_ns != stamps[i]] == [1, 2, 3, 4]
    assert "frame 5 " not in text and "frame 6 " not in text  # per-frame lines: rendered only

    # Everything matches now: nothing to do.
    stamps = {i: frame[i].stat().st_mtime_ns for i in range(1, 7)}
    text = render(cli_runner, scene, "-o", out, "--frames", "1:7", "--resolution", "40x24",
                  "--resume")
    assert "resume: kept 6 frames; 1 not rendered yet" in text
    assert all(frame[i].stat().st_mtime_ns == stamps[i] for i in range(1, 7))

    # Another method for frame 2, then a scene file touched since: every frame redone.
    render(cli_runner, scene, "-o", out, "--frames", "2", "--resolution", "40x24",
           "--method", "none")
    text = render(cli_runner, scene, "-o", out, "--frames", "1:3", "--resolution", "40x24",
                  "--resume")
    assert "kept 2 frames; rendering 1 again (1 other method (none, now unset))" in text
    later = scene.stat().st_mtime_ns + 10**9
    os.utime(scene, ns=(later, later))
    text = render(cli_runner, scene, "-o", out, "--frames", "1:3", "--resolution", "40x24",
                  "--resume")
    assert "kept 0 frames; rendering 3 again (3 other scene file modification time)" in text


def test_resume_redoes_a_file_without_metadata_or_unreadable(cli_runner, tmp_path):
    scene = tmp_path / "scene.usda"
    scene.write_text(STAGE)
    out = tmp_path / "f.#.exr"
    (tmp_path / "f.1.exr").write_bytes(b"not an image")
    text = render(cli_runner, scene, "-o", out, "--frames", "1:2", "--resolution", "16x9",
                  "--resume")
    assert "kept 0 frames; rendering 1 again (1 unreadable file); 1 not rendered yet" in text
    assert (tmp_path / "f.1.exr").stat().st_size > 100
