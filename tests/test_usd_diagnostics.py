"""USD's C++ warnings on stderr, caught and parsed (usdsparkle/scene/usd_diagnostics.py)."""
from __future__ import annotations

import sys

from pxr import Sdf, Tf, Usd

from usdsparkle.scene.usd_diagnostics import parse_diagnostics, usd_warnings_captured


def test_parse_keeps_messages_once_and_passes_other_text_through():
    text = ("Warning: in _ReportErrors at line 3326 of /x/stage.cpp -- In </A>: Could not open "
            "asset @a.mtlx@\n"
            "Warning: in _ReportErrors at line 3326 of /x/stage.cpp -- In </A>: Could not open "
            "asset @a.mtlx@\n"
            "Coding Error: in Foo at line 1 of /x/y.cpp -- two\n    lines\n"
            "something else entirely\n")
    messages, other = parse_diagnostics(text)
    assert messages == ["In </A>: Could not open asset @a.mtlx@", "two lines"]
    assert other == "something else entirely\n"


def test_a_stage_opened_inside_the_guard_prints_nothing(capfd):
    layer = Sdf.Layer.CreateAnonymous("x.usda")
    layer.ImportFromString('#usda 1.0\ndef Xform "A" (references = @./nowhere.usda@) {}\n')
    capfd.readouterr()
    with usd_warnings_captured() as said:
        Usd.Stage.Open(layer)
        Tf.Warn("from Python too")
        print("not a diagnostic", file=sys.stderr)
    err = capfd.readouterr().err
    assert "Warning: in" not in err and "not a diagnostic" in err
    assert any("nowhere.usda" in m for m in said) and "from Python too" in said
