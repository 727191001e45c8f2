"""Shared fixtures: paths to the shared real assets (absent in a user's clone) and CLI runner."""
from __future__ import annotations

import os
from pathlib import Path

import pytest

# Every renderer made by a test checks that each program's uniforms are all written
# (usdsparkle.render.renderer.CHECK_UNIFORMS_ENV).
os.environ["USDSPARKLE_CHECK_UNIFORMS"] = "1"

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
USD_WG = SHARED / "assets" / "usd-wg"


@pytest.fixture
def usd_wg_assets() -> Path:
    """The usd-wg assets beside the repository; skips where they are absent."""
    if not USD_WG.is_dir():
        pytest.skip(f"shared real assets not present at {USD_WG} (only in the project's "
                    "workspace, not in a user's clone)")
    return USD_WG


@pytest.fixture
def cli_runner():
    from click.testing import CliRunner
    return CliRunner()
