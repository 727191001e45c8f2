"""Interrupting `usdsparkle render` (a real process, signalled): SIGINT on a 2-worker farm
render and SIGTERM on a serial one cancel the outstanding frames, leave only complete images
(no temporary file) and exit 130 / 143."""
from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import OpenImageIO as oiio
import pytest

from test_render_cli import STAGE

pytestmark = pytest.mark.gl

FRAMES = 400


def start_render(tmp_path: Path, *extra: str) -> subprocess.Popen:
    scene = tmp_path / "scene.usda"
    scene.write_text(STAGE.replace("endTimeCode = 3", f"endTimeCode = {FRAMES}"))
    command = [sys.executable, "-m", "usdsparkle_cli.main", "render", str(scene),
               "-o", str(tmp_path / "out" / "f.####.exr"), "--frames", f"1:{FRAMES}",
               "--resolution", "64x36", "--mkdir", *extra]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def interrupt_after_first_frame(process: subprocess.Popen, signum: int) -> tuple[str, str]:
    """Wait for the first `frame ...` line, send `signum`, return (stdout, stderr). A render
    that prints nothing for 180 s is killed, so the test fails instead of hanging."""
    watchdog = threading.Timer(180, process.kill)
    watchdog.start()
    try:
        first = process.stdout.readline()
    finally:
        watchdog.cancel()
    assert first.startswith("frame "), (first, process.stderr.read() if process.poll() else "")
    process.send_signal(signum)
    try:
        out, err = process.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        process.kill()
        raise
    return first + out, err


def complete_frames(out_dir: Path) -> int:
    """How many images out_dir holds; fails on any other file (a temporary one) and on an
    image that does not read back whole."""
    names = sorted(os.listdir(out_dir))
    assert names and all(n.startswith("f.") and n.endswith(".exr") for n in names), names
    for name in names:
        buf = oiio.ImageBuf(str(out_dir / name))
        assert not buf.has_error and (buf.spec().width, buf.spec().height) == (64, 36), name
        assert buf.get_pixels(oiio.FLOAT).shape == (36, 64, 4), name
    return len(names)


def test_sigint_cancels_a_farm_render_and_exits_130(tmp_path):
    process = start_render(tmp_path, "--workers", "2")
    out, err = interrupt_after_first_frame(process, signal.SIGINT)
    assert process.returncode == 130, (out, err)
    assert "interrupted (SIGINT)" in err and "Traceback" not in err
    assert complete_frames(tmp_path / "out") < FRAMES  # the outstanding frames were cancelled


def test_sigterm_stops_a_serial_render_and_exits_143(tmp_path):
    process = start_render(tmp_path)
    out, err = interrupt_after_first_frame(process, signal.SIGTERM)
    assert process.returncode == 143, (out, err)
    assert "interrupted (SIGTERM)" in err and "Traceback" not in err
    assert complete_frames(tmp_path / "out") < FRAMES
