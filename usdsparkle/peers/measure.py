"""Frame times of every method on the paper's scenes, and the hybrid's error against its parents.

    python -m usdsparkle.peers.measure [--resolution 320x180] [--error-resolution 96x54]
        [--error-ssaa 8] [--repeats 5]

Prints two markdown tables (docs/methods.md, "Measured here"):
1. the paper's Table II / III layout: mean frame milliseconds (`Renderer.render_timed`, one
   renderer per method, all in one process so the ratios compare) per method and object;
2. error against run time: for deliot2023, multigrid and hybrid on plane and sphere, the
   relative L1 of the GL sparkle AOV (ssaa 1) against the converged float64 reference
   (`reference_sparkle` at ssaa N) of deliot2023 and of multigrid, beside the frame time.
"""
from __future__ import annotations

import argparse
import sys

import numpy as np

from ..core import methods as registry
from ..core.metrics import relative_l1
from ..core.params import METHODS

OBJECTS = ("plane", "cube", "sphere", "model")


def _size(text: str) -> tuple[int, int]:
    w, h = (int(v) for v in text.lower().split("x"))
    return w, h


def frame_times(lights: int, width: int, height: int, repeats: int,
                methods: tuple[str, ...] = METHODS) -> dict[str, dict[str, float]]:
    """{method: {object: mean ms}} for samples/paper/<object>_<lights>light.usda."""
    from ..render import Renderer
    from ..scene.loader import load_scene
    out: dict[str, dict[str, float]] = {m: {} for m in methods}
    for obj in OBJECTS:
        scene = load_scene(f"samples/paper/{obj}_{lights}light.usda")
        for method in methods:
            _, times = Renderer(width, height, method_override=method).render_timed(
                scene, repeats=repeats)
            out[method][obj] = float(np.mean(times))
    return out


def hybrid_errors(width: int, height: int, ssaa: int, repeats: int) -> list[tuple]:
    """[(object, method, ms, err vs deliot ref, err vs multigrid ref)] for plane and sphere."""
    from ..gl_reference import reference_sparkle
    from ..render import Renderer
    from ..scene.loader import load_scene
    rows = []
    for obj in ("plane", "sphere"):
        scene = load_scene(f"samples/paper/{obj}_1light.usda")
        refs = {m: reference_sparkle(scene, width, height, ssaa, method_override=m)
                for m in (registry.DELIOT.name, registry.PAPER.name)}
        for method in (registry.DELIOT.name, registry.PAPER.name, registry.HYBRID.name):
            images, times = Renderer(width, height, method_override=method).render_timed(
                scene, aovs=("sparkle",), repeats=repeats)
            sp = images["sparkle"].astype(np.float64)
            rows.append((obj, method, float(np.mean(times)), relative_l1(sp, refs[registry.DELIOT.name]),
                         relative_l1(sp, refs[registry.PAPER.name])))
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m usdsparkle.peers.measure")
    parser.add_argument("--resolution", default="320x180")
    parser.add_argument("--error-resolution", default="96x54")
    parser.add_argument("--error-ssaa", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args(argv)
    width, height = _size(args.resolution)
    for lights, table in ((1, "II"), (3, "III")):
        times = frame_times(lights, width, height, args.repeats)
        print(f"\nTable {table} layout: mean frame ms, {lights} light(s), {width}x{height}\n")
        print("| Method | " + " | ".join(o.capitalize() for o in OBJECTS) + " |")
        print("|---|" + "---:|" * len(OBJECTS))
        for method, row in times.items():
            print(f"| {method} | " + " | ".join(f"{row[o]:.1f}" for o in OBJECTS) + " |")
    ew, eh = _size(args.error_resolution)
    print(f"\nError against run time, {ew}x{eh}, references at ssaa {args.error_ssaa}\n")
    print("| Object | Method | ms | rel. L1 vs deliot2023 ref | rel. L1 vs multigrid ref |")
    print("|---|---|---:|---:|---:|")
    for obj, method, ms, e_d, e_m in hybrid_errors(ew, eh, args.error_ssaa, args.repeats):
        print(f"| {obj} | {method} | {ms:.1f} | {e_d:.3f} | {e_m:.3f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
