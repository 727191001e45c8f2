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
    """Write the PNG figure with one panel per scene that has error measurements; returns the
    path, or None when no scene has any (nothing is written then). Raises PlotUnavailable
    without matplotlib."""
    panels = [s for s in scenes if s.get("error_vs_time")]
    if not panels:
        return None
    plt = require_pyplot()
    cols = min(2, len(panels))
    rows = math.ceil(len(panels) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.4 * cols, 4.2 * rows), squeeze=False)
    try:
        for i, scene in enumerate(panels):
            study = scene.get("error_study") or {}
            res = "x".join(str(v) for v in study.get("error_resolution", []))
            title = f"{scene['name']}: error at {res}, time at " \
                    f"{'x'.join(str(v) for v in scene['resolution'])}"
            draw_panel(axes[i // cols][i % cols], title, scene["error_vs_time"], list(methods))
        for j in range(len(panels), rows * cols):
            axes[j // cols][j % cols].set_visible(False)
        fig.tight_layout()
        path = Path(path)
        with atomic_path(path) as tmp:
            fig.savefig(str(tmp), dpi=100, format="png")
    finally:
        plt.close(fig)
    return path
