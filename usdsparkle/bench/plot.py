"""The error-against-time figure, drawn with matplotlib (the `bench` extra): log-log axes, one
marker series per method (filled where the point is on the Pareto front), the front as a line,
one panel per scene that has error measurements.

matplotlib replaces the hand-written raster plotter this module used to be: it is the field's
tool, its axes, ticks and legends are right without our own code, and it writes vector formats
too. It is imported only when a plot is asked for."""
from __future__ import annotations

import math
from pathlib import Path
from typing import Sequence

from ..atomic import atomic_path

INSTALL_HINT = "pip install 'usdsparkle[bench]'"


class PlotUnavailable(RuntimeError):
    """matplotlib is not installed: the message says which install line adds it."""


def require_pyplot():
    """matplotlib.pyplot on the headless Agg backend; PlotUnavailable without matplotlib."""
    try:
        import matplotlib
    except ImportError:
        raise PlotUnavailable(f"the error plot needs matplotlib: {INSTALL_HINT}") from None
    matplotlib.use("Agg")  # headless: never open a window, whatever the environment says
    import matplotlib.pyplot as plt
    return plt


def draw_panel(ax, title: str, entries: Sequence[dict], methods: Sequence[str]) -> None:
    """One scene's error (y, log) against frame ms (x, log) on the matplotlib axes `ax`."""
    usable = [e for e in entries if e.get("frame_ms") and e["frame_ms"] > 0 and e["error"] > 0]
    ax.set_title(title, fontsize=10)
    ax.set_xlabel("frame time (ms)")
    ax.set_ylabel("relative RMSE")
    if not usable:
        ax.text(0.5, 0.5, "no error measurements", ha="center", va="center",
                transform=ax.transAxes)
        return
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.grid(True, which="both", color="0.9", linewidth=0.6)
    colours = {m: f"C{i % 10}" for i, m in enumerate(methods)}
    for method in [m for m in methods if any(e["method"] == m for e in usable)] + \
            sorted({e["method"] for e in usable} - set(methods)):
        points = [e for e in usable if e["method"] == method]
        colour = colours.get(method, "0.35")
        for on_front in (True, False):
            sel = [e for e in points if bool(e.get("pareto")) == on_front]
            if sel:
                ax.scatter([e["frame_ms"] for e in sel], [e["error"] for e in sel],
                           s=28, marker="o", edgecolors=colour,
                           facecolors=colour if on_front else "none",
                           label=method if on_front or not any(e.get("pareto") for e in points)
                           else None)
    if any(not e.get("pareto") for e in usable):  # say what a hollow marker is (QA F4)
        ax.scatter([], [], s=28, marker="o", edgecolors="0.35", facecolors="none",
                   label="hollow: dominated (a faster config is as accurate)")
    front = sorted((e for e in usable if e.get("pareto")), key=lambda e: e["frame_ms"])
    if len(front) > 1:
        ax.plot([e["frame_ms"] for e in front], [e["error"] for e in front], color="0.1",
                linewidth=1.5, label="Pareto front")
    ax.legend(fontsize=8, loc="upper right")


def error_plot(scenes: Sequence[dict], path: str | Path, methods: Sequence[str]) -> Path | None:
    """Write the PNG figure: an error-against-time panel per scene with error measurements
    (two a row), then a row of image panels per scene that has them (a study's `panels`:
    name -> linear RGB, usdsparkle/bench/studies.py). Returns the path, or None when there
    is nothing to draw (nothing is written then). Raises PlotUnavailable without matplotlib."""
    plots = [s for s in scenes if s.get("error_vs_time")]
    images = [s for s in scenes if s.get("panels")]
    if not plots and not images:
        return None
    plt = require_pyplot()
    import numpy as np

    from ..render.textures import linear_to_srgb

    columns = max([len(s["panels"]) for s in images] + [min(2, len(plots))])
    plot_rows = math.ceil(len(plots) / 2)
    first = next(iter(images[0]["panels"].values())) if images else None
    # image rows alone: at least one figure pixel per image pixel (dpi 100)
    panel_w = max(3.2, first.shape[1] / 100) if not plots else (12.8 / columns if images else 6.4)
    panel_h = (panel_w * first.shape[0] / first.shape[1] + 0.35) if images else 0
    fig = plt.figure(figsize=(panel_w * columns, 4.2 * plot_rows + panel_h * len(images)))
    grid = fig.add_gridspec(plot_rows + len(images), 2 * columns,
                            height_ratios=[4.2] * plot_rows + [panel_h] * len(images))
    try:
        for i, scene in enumerate(plots):
            half = slice(0, 2 * columns) if len(plots) == 1 else \
                slice(i % 2 * columns, (i % 2 + 1) * columns)
            ax = fig.add_subplot(grid[i // 2, half])
            study = scene.get("error_study") or {}
            res = "x".join(str(v) for v in study.get("error_resolution", []))
            draw_panel(ax, f"{scene['name']}: error at {res}, time at "
                       f"{'x'.join(str(v) for v in scene['resolution'])}",
                       scene["error_vs_time"], list(methods))
            if scene.get("panels"):  # a study's points are configs: name each
                for e in scene["error_vs_time"]:
                    if e.get("frame_ms") and e["error"] > 0:
                        ax.annotate(e["label"], (e["frame_ms"], e["error"]), fontsize=8,
                                    xytext=(4, 4), textcoords="offset points")
        for r, scene in enumerate(images):
            for c, (name, image) in enumerate(scene["panels"].items()):
                ax = fig.add_subplot(grid[plot_rows + r, 2 * c:2 * c + 2])
                ax.imshow(np.clip(linear_to_srgb(image), 0.0, 1.0), interpolation="nearest")
                ax.set_title(f"{scene['name']}: {name}" if len(images) > 1 else name,
                             fontsize=9)
                ax.axis("off")
        fig.tight_layout()
        path = Path(path)
        with atomic_path(path) as tmp:
            fig.savefig(str(tmp), dpi=100, format="png")
    finally:
        plt.close(fig)
    return path
