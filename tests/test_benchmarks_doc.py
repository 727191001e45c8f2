"""The generated bench reports in docs/ are what `usdsparkle bench` makes of their recorded
JSON, not hand edits (the materialx study's own section, at least): docs/materialx_bench.md (`--study materialx`, which replaced
docs/materialx_figures.py and its kept section in docs/benchmarks.md) and
docs/benchmarks_farm.md (`--study farm`, which replaced `python -m usdsparkle.farm_bench`) and
docs/contact_sheet_bench.md (`--study contact-sheet`, which replaced docs/contact_sheet.py) and
docs/viewer_study.md (`--study viewer`, which replaced hand-copied `view --stats` tables and
docs/viewer_screenshot.sh)."""
from __future__ import annotations

import json
from pathlib import Path

from usdsparkle.bench.report import materialx_section
from usdsparkle.bench.contact_sheet import markdown as contact_sheet_markdown
from usdsparkle.bench.farm import markdown as farm_markdown
from usdsparkle.bench.viewer import markdown as viewer_markdown, table as viewer_table

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_the_materialx_report_is_the_recorded_run():
    report = json.loads((DOCS / "materialx_bench.json").read_text())
    text = (DOCS / "materialx_bench.md").read_text()
    # its own section, figure for figure (the sections the default bench shares may change
    # format without a rerun of the study)
    section = "\n".join(materialx_section(report["scenes"], "images/materialx_teapot.png"))
    assert section.strip() and section.strip() in text
    assert report["options"]["study"] == "materialx"
    assert report["command"].startswith("usdsparkle bench --study materialx")
    assert "## MaterialX against UsdPreviewSurface" in text and "textured dome" in text
    # the MaterialX doc quotes the report and names the command that made it and its figure
    doc = (DOCS / "materialx.md").read_text()
    assert "materialx_bench.md" in doc and "usdsparkle bench --study materialx" in doc
    # the kept section is gone from the default bench's report, with its writer
    assert "materialx_figures" not in (DOCS / "benchmarks.md").read_text()
    assert not (DOCS / "materialx_figures.py").exists()


def test_the_farm_report_is_the_recorded_run():
    report = json.loads((DOCS / "benchmarks_farm.json").read_text())
    assert farm_markdown(report) == (DOCS / "benchmarks_farm.md").read_text()
    assert "usdsparkle bench --study farm" in report["command"]
    assert len(report["runs"]) == report["repeats"] * 2 * 3  # 2 caches x serial, 1, 2 workers


def test_the_contact_sheet_report_is_the_recorded_run():
    after = json.loads((DOCS / "contact_sheet.json").read_text())
    assert after["command"].startswith("usdsparkle bench --study contact-sheet")
    before = json.loads((DOCS.parent / after["before"]).read_text())
    text = contact_sheet_markdown(after, before, "images/contact_sheet_after.png")
    assert text == (DOCS / "contact_sheet_bench.md").read_text()
    # the prose doc names the command, links the report and quotes its counts
    doc = (DOCS / "contact_sheet.md").read_text()
    assert after["command"] in doc and "(contact_sheet_bench.md)" in doc
    assert f"All {after['black']} black renders left are" in doc
    assert f"of which {before['black']} were\nblack before issue 15" in doc
    assert f"({after['files']} files in this workspace's copy" in doc


def test_the_viewer_report_is_the_recorded_run_and_the_viewer_doc_quotes_it():
    report = json.loads((DOCS / "viewer_study.json").read_text())
    assert report["command"].startswith("usdsparkle bench --study viewer")
    assert viewer_markdown(report) == (DOCS / "viewer_study.md").read_text()
    assert len(report["runs"]) == report["repeats"] and report["script"] == "docs/viewer_bench.json"
    doc = (DOCS / "viewer.md").read_text()
    assert viewer_table(report) in doc and report["command"] in doc
    # the README's window picture names the study run that takes it
    readme = (DOCS.parent / "README.md").read_text()
    assert "--study viewer samples/showroom.usda --script\ndocs/viewer_screenshot.json --repeat 1 " \
        "--screenshot docs/images/viewer.png" in readme
    assert "--screenshot docs/images/viewer.png" in doc
