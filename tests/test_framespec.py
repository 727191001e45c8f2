"""Frame specs are parsed and bounded by usdsparkle.framespec before USD sees them."""
from __future__ import annotations

import pytest

from usdsparkle.framespec import (MAX_FRAMES, FrameRange, FrameSpecError, parse_frame_spec,
                                  parse_ranges)


@pytest.mark.parametrize("spec, times", [
    ("101", [101.0]),
    (" 7 ", [7.0]),
    ("1:4", [1.0, 2.0, 3.0, 4.0]),
    ("1:6x2", [1.0, 3.0, 5.0]),
    ("4:1", [4.0, 3.0, 2.0, 1.0]),
    ("10:1x-4", [10.0, 6.0, 2.0]),
    ("1:2x0.25", [1.0, 1.25, 1.5, 1.75, 2.0]),
    ("1:2x0.1", [1.0, 1.1, 1.2, 1.3, 1.4, 1.5, 1.6, 1.7, 1.8, 1.9, 2.0]),
    ("-3:-1", [-3.0, -2.0, -1.0]),
    ("1,5,9:11", [1.0, 5.0, 9.0, 10.0, 11.0]),
    ("1.5", [1.5]),
])
def test_specs_give_their_time_codes(spec, times):
    assert parse_frame_spec(spec) == times


@pytest.mark.parametrize("spec, why", [
    ("inf", "not a frame spec"),
    ("-inf", "not a frame spec"),
    ("nan", "not a frame spec"),
    ("1:inf", "not a frame spec"),
    ("1:", "not a frame spec"),
    (":5", "not a frame spec"),
    ("1:5x", "not a frame spec"),
    ("a:b", "not a frame spec"),
    ("", "empty"),
    ("1,,2", "empty part"),
    ("1e400", "not a finite number"),
    ("1:5x0", "stride must not be 0"),
    ("1:5x-1", "never reaches 5"),
    ("5:1x2", "never reaches 1"),
    ("1:1e9", "more than the maximum"),
    ("1:2x1e-300", "more than the maximum"),
    ("2e9", "outside"),
])
def test_unbounded_or_malformed_specs_are_refused(spec, why):
    with pytest.raises(FrameSpecError, match=why):
        parse_frame_spec(spec)


def test_maximum_count_is_inclusive():
    assert len(parse_frame_spec(f"1:{MAX_FRAMES}")) == MAX_FRAMES
    with pytest.raises(FrameSpecError, match=str(MAX_FRAMES)):
        parse_frame_spec(f"1:{MAX_FRAMES + 1}")
    # The bound is over the whole spec, not per part.
    with pytest.raises(FrameSpecError, match="more than the maximum of 10"):
        parse_frame_spec("1:6,1:6", max_frames=10)


def test_ranges_keep_their_parts_for_chunking():
    assert parse_ranges("1:9x4,20") == [FrameRange(1.0, 9.0, 4.0), FrameRange(20.0, 20.0, 1.0)]
    assert FrameRange(1.0, 9.0, 4.0).count == 3


def test_render_cli_refuses_unbounded_specs_with_exit_2(cli_runner, tmp_path):
    from usdsparkle_cli.main import cli
    scene = tmp_path / "scene.usda"
    scene.write_text("#usda 1.0\n")
    before = scene.read_bytes()
    for spec in ("inf", "1:", "1:1e12"):
        result = cli_runner.invoke(cli, ["render", str(scene), "-o", str(tmp_path / "f.#.png"),
                                         "--frames", spec])
        assert result.exit_code == 2, result.output
        assert f"--frames {spec!r}" in result.output and "Traceback" not in result.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.usda"]
    assert scene.read_bytes() == before
