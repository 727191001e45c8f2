"""The generated bench reports in docs/ are what `usdsparkle bench` makes of their recorded
JSON, not hand edits: docs/materialx_bench.md (`--study materialx`, which replaced
docs/materialx_figures.py and its kept section in docs/benchmarks.md)."""
from __future__ import annotations

import json
from pathlib import Path

from usdsparkle.bench import markdown_report

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_the_materialx_report_is_the_recorded_run():
    report = json.loads((DOCS / "materialx_bench.json").read_text())
    text = (DOCS / "materialx_bench.md").read_text()
    assert markdown_report(report, plot="images/materialx_teapot.png") == text
    assert report["options"]["study"] == "materialx"
    assert report["command"].startswith("usdsparkle bench --study materialx")
    assert "## MaterialX against UsdPreviewSurface" in text and "textured dome" in text
    # the MaterialX doc quotes the report and names the command that made it and its figure
    doc = (DOCS / "materialx.md").read_text()
    assert "materialx_bench.md" in doc and "usdsparkle bench --study materialx" in doc
    # the kept section is gone from the default bench's report, with its writer
    assert "materialx_figures" not in (DOCS / "benchmarks.md").read_text()
    assert not (DOCS / "materialx_figures.py").exists()
