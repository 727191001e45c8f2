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



@pytest.fixture(autouse=True)
def shared_asset_layers_stay_clean():
    """Fails a test that edits a layer of the shared assets, even in memory. Sdf keeps one
    layer per file while anything holds it, so such an edit (a variant selection authored on the
    stage's default edit target, the asset's root layer) leaks into later tests that open the
    same asset whenever the garbage collector has not yet freed it (CI failed so once); and the
    product promises never to change a layer the user did not ask to edit. Edited layers that are
    still loaded are reloaded from their files so that later tests start clean."""
    from pxr import Sdf, Tf
    shared = str(SHARED.resolve())
    edited: dict[str, Sdf.Layer] = {}

    def on_change(notice, sender):
        for layer in notice.GetLayers():
            if layer.realPath and str(Path(layer.realPath).resolve()).startswith(shared):
                edited.setdefault(layer.identifier, layer)

    listener = Tf.Notice.RegisterGlobally(Sdf.Notice.LayersDidChange, on_change)
    try:
        yield
    finally:
        listener.Revoke()
    for layer in edited.values():
        if layer.dirty:
            layer.Reload(force=True)
    if edited:
        pytest.fail("the test edited shared asset layers (edit the stage's session layer or an "
                    "in-memory layer over the asset instead): " + ", ".join(edited),
                    pytrace=False)
