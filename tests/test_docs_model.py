"""docs/model.md holds the canonical reading in the repository (a user's clone has no shared/):
its Table I defaults are the schema's fallbacks, and its constants are the reference's."""
from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from usdsparkle.core.params import SparkleParams

MODEL_PAGE = Path(__file__).resolve().parents[1] / "docs" / "model.md"


def _part1() -> str:
    text = MODEL_PAGE.read_text(encoding="utf-8")
    assert "## Part 1" in text and "## Part 2" in text, "docs/model.md lost its two parts"
    return text[text.index("## Part 1"):text.index("## Part 2")]


def test_model_page_table_one_matches_the_fallbacks():
    defaults = _part1().split("### Paper defaults (Table I)")[1].split("###")[0]
    found = dict(re.findall(r"`(\w+) = ([0-9.]+)`", defaults))
    params = SparkleParams()
    assert float(found["p_s"]) == params.scale
    assert float(found["p_v"]) == params.view_influence
    assert float(found["p_n"]) == params.jitter
    assert float(found["p_d"]) == params.noise_density
    assert "a_x = a_y = 0.5" in defaults and params.roughness_x == params.roughness_y == 0.5
    assert "3 seeds, 3 instances" in defaults
    assert params.seed_count == 3 and params.grid_count == 3


def test_model_page_states_every_step_the_reference_implements():
    part1 = _part1()
    for step in ("eq 2", "eq 3", "eq 4", "eqs 5-7", "eq 8", "eqs 9-10", "eq 11"):
        assert f"({step}" in part1, f"docs/model.md Part 1 lacks {step}"
    # The LOD constant the page quotes is log2(1.3), the one eq 2 uses.
    assert "0.37851162325" in part1
    assert math.log2(1.3) == pytest.approx(0.37851162325, abs=1e-11)
    # The flake radius formula is the one the parameter docs quote.
    assert "tau = size p_s^2 / 75000" in part1
