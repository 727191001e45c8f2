"""Render every USD file of a folder (the usd-wg assets) into one contact sheet, and count
the black renders (run from the repository root).

    python docs/contact_sheet.py [--assets ../shared/assets/usd-wg] [--size 128x96]
        [--png docs/images/contact_sheet.png] [--json docs/contact_sheet.json]
    python docs/contact_sheet.py --report BEFORE.json AFTER.json [-o docs/contact_sheet.md]

Each file is opened as `usdsparkle render` opens it (StageScene: default purposes, the camera
named main_cam or else the framing camera fitted to the tile, the stage's start time) and drawn at the tile size with the GL
renderer. A tile shows the beauty over a dark grey ground, so an empty render (nothing drawn)
and a black one (drawn, but unlit) look different. Per file the JSON records: meshes drawn,
covered fraction, peak sRGB value, whether the render is black (no pixel reaches 2/255 in
sRGB: nothing visible), warnings and errors. `--report` writes the markdown table comparing
two such runs (before and after a change), with the reason each black render is black.
"""
from __future__ import annotations

import argparse
import inspect
import json
import sys
import time
from pathlib import Path

import numpy as np

USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")
BLACK_SRGB = 2.0 / 255.0  # below this everywhere, a render shows nothing
GROUND = 0.02  # linear grey behind the tiles' uncovered pixels
GAP = 2  # pixels between tiles


def srgb(linear: np.ndarray) -> np.ndarray:
    c = np.clip(linear, 0.0, None)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def usd_files(folder: Path) -> list[Path]:
    return sorted(p for p in folder.rglob("*") if p.suffix.lower() in USD_SUFFIXES
                  and p.is_file())


def render_file(path: Path, renderer, aspect: float | None = None
                ) -> tuple[dict, np.ndarray | None]:
    """One file's record and its beauty (None when it could not be rendered)."""
    from usdsparkle.scene import SceneError, StageScene

    record: dict = {"file": str(path), "meshes": 0, "coverage": 0.0, "peak_srgb": 0.0,
                    "black": True, "error": None, "warnings": 0, "lights": 0,
                    "camera": None}
    start = time.perf_counter()
    try:
        stage = StageScene(str(path))
        # The framing camera fits the tile's aspect (older checkouts lack the argument).
        fit = {"aspect": aspect} if "aspect" in inspect.signature(stage.frame).parameters else {}
        scene = stage.frame(None, **fit)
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
    record["peak_srgb"] = float(np.max(srgb(finite[..., :3]))) if finite.size else 0.0
    record["black"] = record["peak_srgb"] < BLACK_SRGB
    record["nonfinite"] = int(np.count_nonzero(~np.isfinite(beauty)))
    return record, finite


def sheet(tiles: list[np.ndarray | None], width: int, height: int, columns: int) -> np.ndarray:
    """The tiles (linear RGBA, premultiplied) over the grey ground, in rows of `columns`;
    a file that failed is a dark red tile."""
    rows = -(-len(tiles) // columns)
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


def run(args) -> int:
    from usdsparkle.render import Renderer
    from usdsparkle.render.imagefile import write_image

    folder = Path(args.assets)
    if not folder.is_dir():
        print(f"{folder}: no such folder", file=sys.stderr)
        return 2
    width, height = (int(v) for v in args.size.split("x"))
    files = usd_files(folder)
    renderer = Renderer(width, height)
    records, tiles = [], []
    for i, path in enumerate(files):
        record, beauty = render_file(path, renderer, width / height)
        record["file"] = str(path.relative_to(folder))
        record["index"] = i + 1
        records.append(record)
        tiles.append(beauty)
        state = "ERROR" if record["error"] else ("black" if record["black"] else "ok")
        print(f"{i + 1:3d}/{len(files)} {state:5s} {record['seconds']:6.2f}s {record['file']}",
              flush=True)
    renderer.release()
    if args.png:
        write_image(Path(args.png), sheet(tiles, width, height, args.columns))
    summary = {"assets": str(folder), "size": args.size, "files": len(files),
               "black": sum(r["black"] for r in records),
               "errors": sum(1 for r in records if r["error"]), "records": records}
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=1) + "\n")
    print(f"{summary['black']} black renders of {len(files)} files "
          f"({summary['errors']} could not be rendered)")
    return 0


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


def report(before_path: Path, after_path: Path, out: Path | None) -> int:
    before = json.loads(before_path.read_text())
    after = json.loads(after_path.read_text())
    old = {r["file"]: r for r in before["records"]}
    lines = ["| # | file | before | after | why black (after) |", "|---|---|---|---|---|"]
    for r in after["records"]:
        b = old.get(r["file"])
        state = lambda x: "-" if x is None else ("error" if x["error"] else  # noqa: E731
                                                ("black" if x["black"] else "ok"))
        why = black_reason(r) if r["black"] else ""
        lines.append(f"| {r['index']} | `{r['file']}` | {state(b)} | {state(r)} | {why} |")
    by_design = sum(1 for r in after["records"] if r["black"]
                    and black_reason(r).startswith("by design"))
    text = (f"Black renders: {before['black']} before, {after['black']} after, of "
            f"{after['files']} files; {by_design} of those after are black by design.\n\n"
            + "\n".join(lines) + "\n")
    if out is None:
        print(text)
    else:
        out.write_text(text)
    return 0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--assets", default="../shared/assets/usd-wg")
    parser.add_argument("--size", default="128x96")
    parser.add_argument("--columns", type=int, default=10)
    parser.add_argument("--png", default="docs/images/contact_sheet.png")
    parser.add_argument("--json", default="docs/contact_sheet.json")
    parser.add_argument("--report", nargs=2, metavar=("BEFORE", "AFTER"))
    parser.add_argument("-o", "--output")
    args = parser.parse_args(argv)
    if args.report:
        return report(Path(args.report[0]), Path(args.report[1]),
                      Path(args.output) if args.output else None)
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
