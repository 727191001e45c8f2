"""USD's C++ warnings on stderr, caught and parsed (usdsparkle/scene/usd_diagnostics.py)."""
from __future__ import annotations

import json
import sys

import pytest
from pxr import Sdf, Tf, Usd

from usdsparkle.scene.usd_diagnostics import (parse_diagnostics, usd_error_text,
                                              usd_warnings_captured)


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


def test_a_usd_error_is_quoted_in_one_line_the_same_way_everywhere(tmp_path, cli_runner):
    """usd_error_text: USD's messages, root cause first, without C++ functions and files; the
    loader, validate, author and stability all quote an unopenable file with it."""
    from usdsparkle_cli.main import cli
    from usdsparkle.scene import SceneError, StageScene
    bad = tmp_path / "bad.usda"
    bad.write_text('#usda 1.0\ndef Xform "A" {\n  this is not usd\n')
    with pytest.raises(Tf.ErrorException) as raised:
        Usd.Stage.Open(str(bad))
    quote = usd_error_text(raised.value)
    assert quote == (f"{bad}:3:3: Expected }} at 'this is not usd' in </A>; "
                     f"Failed to open layer @{bad}@")
    with pytest.raises(SceneError) as info:
        StageScene(str(bad))
    said = [str(info.value)]
    result = cli_runner.invoke(cli, ["validate", "--format", "json", str(bad)])
    said.append(json.loads(result.output)["files"][0]["problems"][0]["message"])
    for args in (["author", str(bad), "--material", "/M"], ["stability", "--material", str(bad)]):
        result = cli_runner.invoke(cli, args)
        assert result.exit_code == 2, result.output
        said.append(result.output)
    for text in said:
        assert quote in " ".join(text.split()), text
