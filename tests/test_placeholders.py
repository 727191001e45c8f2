"""usdrecord's frame placeholders: `####` whole frames, `###.###` fractional ones, and exit 2
for a spec that needs more decimals than the placeholder has."""
from __future__ import annotations

import pytest

from usdsparkle.placeholders import PlaceholderError, check, decimals_needed, frame_name
from usdsparkle_cli.main import cli

from test_render_cli import STAGE


@pytest.mark.parametrize("output, times, names", [
    ("f.####.exr", [1.0, 12.0, -3.0], ["f.0001.exr", "f.0012.exr", "f.-003.exr"]),
    ("f.###.###.exr", [1.0, 1.5, 1.25], ["f.001.000.exr", "f.001.500.exr", "f.001.250.exr"]),
    ("f.#.##.png", [2.75], ["f.2.75.png"]),
    ("f.#.exr", [123456.0], ["f.123456.exr"]),     # wider than the run: never truncated
    ("still.exr", [7.5], ["still.exr"]),           # one frame needs no placeholder
])
def test_frame_names(output, times, names):
    placeholder = check(output, times)
    assert [frame_name(output, placeholder, t) for t in times] == names


@pytest.mark.parametrize("output, times, message", [
    ("f.####.exr", [1.0, 1.5], "#### names whole frames only, but time code 1.5 needs 1 "
                               "decimal; use e.g. ####.#"),
    ("f.###.#.exr", [1.0, 1.25], "###.# has 1 decimal, but time code 1.25 needs 2 decimals"),
    ("f.##.#.##.exr", [1.0], "has 2 frame placeholders"),
    ("f.exr", [1.0, 2.0], "needs a # run"),
])
def test_placeholders_that_cannot_name_the_frames(output, times, message):
    with pytest.raises(PlaceholderError, match=message.replace(".", r"\.")):
        check(output, times)


def test_decimals_needed_is_exact_for_framespec_times():
    assert decimals_needed([1.0, 2.0]) == 0
    assert decimals_needed([round(1 + 7 * 0.1, 9)]) == 1   # 1.7, as framespec rounds it
    assert decimals_needed([1.125]) == 3


@pytest.mark.gl
def test_render_cli_fractional_frames(cli_runner, tmp_path):
    scene = tmp_path / "scene.usda"
    scene.write_text(STAGE)
    refused = cli_runner.invoke(cli, ["render", str(scene), "-o", str(tmp_path / "a.####.exr"),
                                      "--frames", "1:2x0.5", "--resolution", "8x8"])
    assert refused.exit_code == 2 and "names whole frames only" in refused.output
    assert list(tmp_path.glob("a.*")) == []
    done = cli_runner.invoke(cli, ["render", str(scene), "-o", str(tmp_path / "b.####.#.exr"),
                                   "--frames", "1:2x0.5", "--resolution", "8x8"])
    assert done.exit_code == 0, done.output
    assert sorted(p.name for p in tmp_path.glob("b.*")) == \
        ["b.0001.0.exr", "b.0001.5.exr", "b.0002.0.exr"]
