"""`usdsparkle bench --study contact-sheet` (usdsparkle/bench/contact_sheet.py) on a tiny folder
the test writes: one lit file, one drawn but unlit, one unreadable. The counts, the reasons,
the outputs (sheet, JSON, markdown compared with a before run) and the usage errors."""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import OpenImageIO as oiio
import pytest
from click.testing import CliRunner

from usdsparkle_cli.main import cli

REPO = Path(__file__).resolve().parents[1]

CUBE = """#usda 1.0
(
    defaultPrim = "World"
    upAxis = "Y"
)
def Xform "World"
{
    def Cube "Box"
    {
        double size = 2
        color3f[] primvars:displayColor = [(0.8, 0.8, 0.8)]
    }
%s
}
"""
# A light of intensity 0: the stage has a light, so no default headlight is added, and
# nothing lights the cube.
DARK_LIGHT = """    def DistantLight "Off"
    {
        float inputs:intensity = 0
    }"""


@pytest.fixture
def assets(tmp_path) -> Path:
    folder = tmp_path / "assets"
    (folder / "sub").mkdir(parents=True)
    (folder / "a_lit.usda").write_text(CUBE % "")
    (folder / "sub" / "b_unlit.usda").write_text(CUBE % DARK_LIGHT)
    (folder / "c_broken.usda").write_text("#usda 1.0\ndef Xform \"World\" {{{ not usd\n")
    (folder / "notes.txt").write_text("not a USD file")
    return folder


def _bench(*args):
    return CliRunner().invoke(cli, ["bench", "--study", "contact-sheet", *map(str, args)])


@pytest.mark.gl
def test_contact_sheet_counts_black_and_unreadable_files_and_writes_every_output(assets,
                                                                                 tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    paths = {k: out / f"sheet.{k}" for k in ("json", "md", "png")}
    first = _bench("--assets", assets, "--resolution", "32x24", "--json", paths["json"])
    assert first.exit_code == 0, first.output
    before = json.loads(paths["json"].read_text())
    assert [r["file"] for r in before["records"]] == ["a_lit.usda", "c_broken.usda",
                                                      "sub/b_unlit.usda"]
    lit, broken, unlit = before["records"]
    assert (before["files"], before["black"], before["errors"]) == (3, 2, 1)
    assert not lit["black"] and lit["meshes"] == 1 and lit["coverage"] > 0.1
    assert unlit["black"] and unlit["meshes"] == 1 and unlit["lights"] == 1
    assert unlit["coverage"] > 0.1 and unlit["peak_srgb"] < 2 / 255
    assert broken["black"] and "c_broken.usda" in broken["error"]
    assert "2 black renders of 3 files (1 could not be rendered)" in first.output

    # A before run that called the lit file black: the comparison shows it per file.
    before["records"][0]["black"], before["black"] = True, 3
    before_path = tmp_path / "before.json"
    before_path.write_text(json.dumps(before))
    second = _bench("--assets", assets, "--resolution", "32x24", "--before", before_path,
                    "--json", paths["json"], "--markdown", paths["md"], "--plot", paths["png"])
    assert second.exit_code == 0, second.output
    md = paths["md"].read_text()
    assert "Black renders: 3 before, 2 after, of 3 files" in md
    assert "| 1 | `a_lit.usda` | black | ok |  |" in md
    assert "| 2 | `c_broken.usda` | error | error | not rendered: " in md
    assert "| 3 | `sub/b_unlit.usda` | black | black | drawn, unlit |" in md
    assert "![contact sheet](sheet.png)" in md and "usdsparkle bench" in md
    buf = oiio.ImageBuf(str(paths["png"]))
    assert (buf.spec().width, buf.spec().height) == (10 * (32 + 2) + 2, 24 + 2 + 2)
    pixels = buf.get_pixels(oiio.FLOAT)
    tile = lambda i: pixels[2:26, 2 + i * 34:2 + i * 34 + 32]  # noqa: E731
    ground = 0.16  # the linear 0.02 ground in sRGB: 0.153
    assert tile(0).max() > 2 * ground                    # lit: visible
    assert tile(2).min() < 0.01 and tile(2).max() < ground  # unlit: a black cube on the ground
    assert np.allclose(tile(1)[..., 1:], 0) and tile(1)[..., 0].min() > 0.2  # failed: red
    # every output complete under its own name, no temporary file left beside them
    assert sorted(p.name for p in out.iterdir()) == ["sheet.json", "sheet.md", "sheet.png"]


def test_contact_sheet_usage_errors_name_the_path(assets, tmp_path):
    missing = tmp_path / "nowhere"
    result = _bench("--assets", missing)
    assert result.exit_code == 2 and f"--assets {missing}: no such folder" in result.output
    result = _bench("--assets", assets, REPO / "samples" / "showroom.usda")
    assert result.exit_code == 2 and "takes no SCENES" in result.output
    bad = tmp_path / "bad.json"
    bad.write_text('{"files": 1}')
    result = _bench("--assets", assets, "--before", bad)
    assert result.exit_code == 2 and f"--before {bad}: not a contact-sheet report" in result.output
    result = _bench("--assets", assets, "--json", tmp_path / "no" / "dir" / "s.json")
    assert result.exit_code == 2 and "does not exist" in result.output
    assert not (tmp_path / "no").exists()
