"""What `usdsparkle render` shows while frames finish: one line per frame (frame, file, ms,
worker) when stdout is not a terminal, a progress bar and no lines when it is."""
from __future__ import annotations

import io
import sys

from usdsparkle.batch import FrameDone, FrameFailed
from usdsparkle_cli.render import _FrameLog


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


FRAMES = [FrameDone(1.0, "out/f.0001.exr", 12.5, "tcp://10.0.0.7:39411"),
          FrameDone(2.0, "out/f.0002.exr", 11.0, "tcp://10.0.0.8:40000")]


def test_one_line_per_frame_when_stdout_is_not_a_terminal(monkeypatch):
    out = io.StringIO()
    monkeypatch.setattr(sys, "stdout", out)
    with _FrameLog(3) as log:
        for d in FRAMES:
            log.done(d)
        log.failed(FrameFailed(3.0, "out/f.0003.exr", "cannot write the image"))
    assert out.getvalue().splitlines() == [
        "frame 1 out/f.0001.exr 12.5 ms worker tcp://10.0.0.7:39411",
        "frame 2 out/f.0002.exr 11.0 ms worker tcp://10.0.0.8:40000",
        "frame 3 out/f.0003.exr FAILED: cannot write the image"]


def test_a_progress_bar_and_no_frame_lines_on_a_terminal(monkeypatch):
    out = _Terminal()
    monkeypatch.setattr(sys, "stdout", out)
    with _FrameLog(2) as log:
        for d in FRAMES:
            log.done(d)
    text = out.getvalue()
    assert "rendering" in text and "2/2" in text
    assert "frame 1 " not in text and "worker" not in text
