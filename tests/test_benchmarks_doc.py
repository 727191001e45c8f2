"""docs/benchmarks.md: sections written by other scripts survive `usdsparkle bench
--markdown`, and the MaterialX section is what docs/materialx_figures.py makes of its
recorded timings (docs/materialx_timing.json), not a hand edit."""
from __future__ import annotations

import importlib.util
import json
from pathlib import Path

from usdsparkle.bench.report import replace_kept_section, with_kept_sections

DOCS = Path(__file__).resolve().parents[1] / "docs"


def test_kept_sections_are_replaced_in_place_and_survive_a_regenerated_report():
    text = "# Benchmarks\n\n## A\n\nold\n"
    once = replace_kept_section(text, "mx", "x.py", "## MX\n\nfirst")
    assert once.startswith(text.rstrip()) and "first" in once
    twice = replace_kept_section(once, "mx", "x.py", "## MX\n\nsecond")
    assert "second" in twice and "first" not in twice and twice.count("## MX") == 1
    regenerated = with_kept_sections("# Benchmarks\n\n## A\n\nnew\n", twice)
    assert "new" in regenerated and "old" not in regenerated and "second" in regenerated
    assert with_kept_sections("# B\n", None) == "# B\n"


def test_the_materialx_section_is_the_recorded_timing():
    spec = importlib.util.spec_from_file_location("materialx_figures",
                                                  DOCS / "materialx_figures.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    report = json.loads((DOCS / "materialx_timing.json").read_text())
    body = module.benchmarks_section(report)
    text = (DOCS / "benchmarks.md").read_text()
    assert replace_kept_section(text, "materialx", "docs/materialx_figures.py", body) == text
    assert "## MaterialX against UsdPreviewSurface" in text and "textured dome" in text
