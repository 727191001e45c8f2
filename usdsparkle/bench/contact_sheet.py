"""The contact-sheet study (`usdsparkle bench --study contact-sheet`): every USD file of a
folder (the usd-wg assets, `--assets`) rendered into one sheet, and the black renders counted.

Each file is opened as `usdsparkle render` opens it (StageScene: default purposes, the camera
named main_cam or else the framing camera fitted to the tile, the stage's start time) and drawn
at the tile size with the GL renderer. A tile shows the beauty over a dark grey ground, so an
empty render (nothing drawn) and a black one (drawn, but unlit) look different; a file that
could not be rendered is a dark red tile. Per file the report records meshes drawn, covered
fraction, peak sRGB value, whether the render is black (no pixel reaches 2/255 in sRGB:
nothing visible), warnings and errors, and why a black render is black. Given the report of
an earlier run (`--before`), the markdown compares the two, file by file.
"""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np

from .report import generated_at, regenerate_lines

USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")
BLACK_SRGB = 2.0 / 255.0  # below this everywhere, a render shows nothing
GROUND = 0.02  # linear grey behind the tiles' uncovered pixels
GAP = 2  # pixels between tiles
COLUMNS = 10  # tiles per row


def usd_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.suffix.lower() in USD_SUFFIXES
                  and p.is_file())


def render_file(path: Path, renderer, aspect: float) -> tuple[dict, np.ndarray | None]:
    """One file's record and its beauty (None when it could not be rendered)."""
    from ..render.textures import linear_to_srgb
    from ..scene import SceneError, StageScene

    record: dict = {"file": str(path), "meshes": 0, "coverage": 0.0, "peak_srgb": 0.0,
                    "black": True, "error": None, "warnings": 0, "lights": 0,
                    "camera": None}
    start = time.perf_counter()
    try:
        stage = StageScene(str(path))
        scene = stage.frame(None, aspect=aspect)  # the framing camera fits the tile
        record["meshes"] = len(scene.meshes)
        record["lights"] = sum(1 for light in scene.lights if not light.prim_path.startswith("<"))
        record["camera"] = stage.camera_path
        record["warnings"] = len(stage.warnings)
        record["composition_errors"] = sum(1 for w in stage.warnings
                                           if w.startswith("composition error"))
        # Prims the stage defines (overs and classes are not traversed): none in a layer of
        # overrides, which is meant to be composed over another.
        record["defined_prims"] = sum(1 for _ in stage.stage.Traverse())
        beauty = renderer.render(scene)["beauty"]
    except SceneError as exc:
        record["error"] = str(exc)
        return record, None
    except Exception as exc:  # noqa: BLE001 - a contact sheet reports, it does not stop
        record["error"] = f"{type(exc).__name__}: {exc}"
        return record, None
    finally:
        record["seconds"] = round(time.perf_counter() - start, 3)
    finite = np.where(np.isfinite(beauty), beauty, 0.0)
    record["coverage"] = float(np.mean(finite[..., 3] > 0.5))
    record["peak_srgb"] = float(np.max(linear_to_srgb(finite[..., :3]))) if finite.size else 0.0
    record["black"] = record["peak_srgb"] < BLACK_SRGB
    record["nonfinite"] = int(np.count_nonzero(~np.isfinite(beauty)))
    return record, finite


def sheet(tiles: list[np.ndarray | None], width: int, height: int,
          columns: int = COLUMNS) -> np.ndarray:
    """The tiles (linear RGBA, premultiplied) over the grey ground, in rows of `columns`;
    a file that failed is a dark red tile."""
    rows = max(1, -(-len(tiles) // columns))
    out = np.full((rows * (height + GAP) + GAP, columns * (width + GAP) + GAP, 3), 0.2,
                  np.float32)
    for i, tile in enumerate(tiles):
        r, c = divmod(i, columns)
        y, x = GAP + r * (height + GAP), GAP + c * (width + GAP)
        if tile is None:
            out[y:y + height, x:x + width] = (0.15, 0.0, 0.0)
        else:
            out[y:y + height, x:x + width] = tile[..., :3] + (1.0 - tile[..., 3:4]) * GROUND
    return out


def state(record: dict | None) -> str:
    return "-" if record is None else ("error" if record["error"] else
                                       ("black" if record["black"] else "ok"))


def contact_sheet(folder: Path, size: tuple[int, int], command: str,
                  on_file: Callable[[dict, int], None] = lambda record, total: None
                  ) -> tuple[dict, np.ndarray]:
    """Every USD file under `folder` rendered at `size`: the JSON-ready report and the sheet
    (linear RGB). `on_file(record, total)` after each file (progress)."""
    from ..render import Renderer
    from .device import device_info

    width, height = size
    files = usd_files(folder)
    renderer = Renderer(width, height)
    records, tiles = [], []
    try:
        for i, path in enumerate(files):
            record, beauty = render_file(path, renderer, width / height)
            record["file"] = path.relative_to(folder).as_posix()
            record["index"] = i + 1
            records.append(record)
            tiles.append(beauty)
            on_file(record, len(files))
        device = device_info()["description"]
    finally:
        renderer.release()
    report = {"assets": str(folder), "size": f"{width}x{height}", "files": len(files),
              "black": sum(r["black"] for r in records),
              "errors": sum(1 for r in records if r["error"]), "records": records,
              "command": command, "device": device,
              "date": generated_at()}
    return report, sheet(tiles, width, height)


def black_reason(record: dict) -> str:
    """Why a render is black, from its record (by design when nothing drawable is there)."""
    if record["error"]:
        return "not rendered: " + record["error"].splitlines()[0][:120]
    if record["meshes"] == 0 and record.get("defined_prims") == 0:
        return ("by design: an override layer (only overs, nothing defined)"
                + ("; it also references files absent from this copy"
                   if record.get("composition_errors") else ""))
    if record["meshes"] == 0 and record.get("composition_errors"):
        return "its geometry is in referenced files absent from this copy (composition errors)"
    if record["meshes"] == 0:
        return "by design: nothing drawable (a material, camera or override layer)"
    if record["coverage"] == 0.0:
        return "drawn, but smaller than a pixel or outside the view"
    return "drawn, unlit"


def markdown(after: dict, before: dict | None = None, plot: str | None = None) -> str:
    """The report: how it was made, the sheet (`plot`: its path relative to the markdown), the
    counts and one row per file, with the state in `before` (an earlier run's report, the
    file `after["before"]`) beside this run's."""
    lines = ["# Contact sheet: every USD file of the assets folder", "",
             *regenerate_lines(after["command"], "contact-sheet"),
             f"Generated on {after['date']}. **Machine:** {after['device']}.", "",
             f"`{after['assets']}`: {after['files']} files, each drawn at {after['size']} as "
             "`usdsparkle render` opens it, tiles in file order (the table's `#`, row by row, "
             f"{COLUMNS} per row), the beauty over a dark grey ground (an empty tile: nothing "
             "drawn; a black object: drawn but unlit; dark red: not rendered). A render counts "
             "as black when no pixel reaches 2/255 in sRGB.", ""]
    if plot:
        lines += [f"![contact sheet]({plot})", ""]
    after_black = [r for r in after["records"] if r["black"]]
    by_design = sum(1 for r in after_black if black_reason(r).startswith("by design"))
    if before is None:
        lines += [f"Black renders: {after['black']} of {after['files']} files; {by_design} "
                  f"of them are black by design. Not rendered: {after['errors']}.", "",
                  "| # | file | state | why black |", "|---|---|---|---|"]
        lines += [f"| {r['index']} | `{r['file']}` | {state(r)} | "
                  f"{black_reason(r) if r['black'] else ''} |" for r in after["records"]]
    else:
        old = {r["file"]: r for r in before["records"]}
        lines += [f"Compared with `{after.get('before')}` (an earlier run of the same files).", "",
                  f"Black renders: {before['black']} before, {after['black']} after, of "
                  f"{after['files']} files; {by_design} of those after are black by design. "
                  f"Not rendered: {before['errors']} before, {after['errors']} after.", "",
                  "| # | file | before | after | why black (after) |", "|---|---|---|---|---|"]
        lines += [f"| {r['index']} | `{r['file']}` | {state(old.get(r['file']))} | {state(r)} "
                  f"| {black_reason(r) if r['black'] else ''} |" for r in after["records"]]
    return "\n".join(lines) + "\n"
