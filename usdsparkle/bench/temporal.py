"""Temporal stability: frame-to-frame change of the sparkle AOV over a moving camera, for the
GL renderer and the float64 reference side by side, and how much more pixels change where the
LOD level of eq 2 changes (its floor makes the grid scale jump: levels pop).

The camera is the stage's own animation when it has one (consecutive time codes), otherwise
a slow dolly built on the scene: the camera backs away along its view axis by
DOLLY_STEP of its distance to the scene's centre per frame, so some pixels cross a level
boundary on every step while the rest change only as much as a slow move changes them.
"""
from __future__ import annotations

import dataclasses
from typing import Callable

import numpy as np

from ..gl_reference import reference_sparkle
from ..scene.types import Scene
from .pool import RendererPool

DOLLY_STEP = 0.01          # fraction of the camera's distance to the scene centre per frame
LOG2_13 = 0.37851162325    # log2(1.3), as the shader and the reference write it


def lod_level(distance: np.ndarray) -> np.ndarray:
    """Eq 2's level z = floor(log2(0.3 dist + 3) / log2(1.3)) per pixel (metres)."""
    return np.floor(np.log2(0.3 * np.asarray(distance, np.float64) + 3.0) / LOG2_13).astype(int)


def camera_is_animated(frames: list[Scene]) -> bool:
    first = frames[0].camera.camera_to_world
    return any(not np.allclose(f.camera.camera_to_world, first, rtol=0, atol=1e-9)
               for f in frames[1:])


def dolly(scene: Scene, count: int, step: float = DOLLY_STEP) -> list[Scene]:
    """`count` copies of `scene` whose camera backs away along its view axis (local +Z) by
    `step` x its distance to the scene's centre per frame."""
    m = np.asarray(scene.camera.camera_to_world, np.float64)
    centre = 0.5 * (np.asarray(scene.bounds_min, float) + np.asarray(scene.bounds_max, float))
    distance = float(np.linalg.norm(m[:3, 3] - centre)) or 1.0
    back = m[:3, 2] / (np.linalg.norm(m[:3, 2]) or 1.0)
    out = []
    for k in range(count):
        moved = m.copy()
        moved[:3, 3] = m[:3, 3] + back * (k * step * distance)
        camera = dataclasses.replace(scene.camera, camera_to_world=moved)
        out.append(dataclasses.replace(scene, camera=camera))
    return out


def change_figures(images: list[np.ndarray], levels: list[np.ndarray],
                   covered: list[np.ndarray]) -> dict:
    """Frame-to-frame figures of one image sequence.

    `flicker` = mean over frame pairs of mean |f(t+1) - f(t)| (linear radiance);
    `relative_flicker` = flicker / mean |f|; the largest and median pair's mean. LOD pops are
    measured on the *pop pixels*: covered in every frame and changing LOD level in at least
    one pair. For them `lod_changed_change` is the mean change in the pairs where their level
    changed and `lod_steady_change` in the pairs where it did not, so each pixel is its own
    control (same place, same brightness, same footprint); `lod_pop_ratio` is their ratio.
    """
    diffs = [np.abs(images[t + 1].astype(np.float64) - images[t]).mean(axis=-1)
             for t in range(len(images) - 1)]
    pair_means = [float(d.mean()) for d in diffs]
    moved = [levels[t] != levels[t + 1] for t in range(len(images) - 1)]
    always = np.logical_and.reduce(covered)
    pop = always & np.logical_or.reduce(moved) if moved else always & False
    changed_sum = steady_sum = 0.0
    changed_n = steady_n = 0
    changed_pairs = []
    for d, m in zip(diffs, moved):
        at_change = pop & m
        steady = pop & ~m
        changed_sum += float(d[at_change].sum())
        changed_n += int(at_change.sum())
        steady_sum += float(d[steady].sum())
        steady_n += int(steady.sum())
        if at_change.any():
            changed_pairs.append(float(d[at_change].mean()))
    level = float(np.mean([np.abs(im).mean() for im in images]))
    flicker = float(np.mean(pair_means))
    median = float(np.median(pair_means))
    changed = changed_sum / changed_n if changed_n else None
    steady = steady_sum / steady_n if steady_n else None
    return {
        "flicker": flicker,
        "relative_flicker": flicker / level if level > 0 else None,
        "largest_jump": float(np.max(pair_means)),
        "median_jump": median,
        "largest_over_median": float(np.max(pair_means)) / median if median > 0 else None,
        "lod_pop_pixels": int(pop.sum()),
        "lod_changed_change": changed,
        "lod_steady_change": steady,
        "lod_pop_ratio": changed / steady if changed is not None and steady else None,
        "lod_largest_jump": max(changed_pairs) if changed_pairs else None,
    }


def measure_temporal(frames: list[Scene], source: str, variants: list[tuple[str, str, dict]],
                     pool: RendererPool, width: int, height: int, reference_ssaa: int,
                     tick: Callable[[int], None] = lambda n: None,
                     shared_reference: dict | None = None) -> dict:
    """GL (SSAA 1) and reference (reference_ssaa) sparkle sequences per variant (label,
    method, sparkle param changes), and their change figures. The reference of a variant is
    its own method and params, or with `shared_reference` (param changes) one sequence of the
    first variant's method for all (the quality study's converged paper model). The LOD level
    of a pixel comes from the GL depth AOV (the camera distance at the pixel centre) and is
    used for both sequences."""
    from .quality import with_sparkle_params
    out = {"source": source, "frames": len(frames), "resolution": [width, height],
           "reference_ssaa": reference_ssaa, "methods": {}}
    shared = None
    for label, method, changes in variants:
        renderer = pool.get(width, height, ssaa=1, method=method)
        ref_changes = changes if shared_reference is None else shared_reference
        gl, ref, levels, covered = [], [], [], []
        for scene in frames:
            images = renderer.render(with_sparkle_params(scene, **changes), ("sparkle", "depth"))
            depth = images["depth"][..., 0]
            gl.append(images["sparkle"])
            covered.append(depth > 0)
            levels.append(lod_level(np.where(depth > 0, depth, 1.0)))
            if shared is None:
                ref.append(reference_sparkle(with_sparkle_params(scene, **ref_changes),
                                             width, height, reference_ssaa,
                                             method_override=method))
            tick(1)
        ref_fig = shared or change_figures(ref, levels, covered)
        if shared_reference is not None:
            shared = ref_fig
        gl_fig = change_figures(gl, levels, covered)
        out["methods"][label] = {
            "gl": gl_fig, "reference": ref_fig,
            "flicker_vs_reference": (gl_fig["flicker"] / ref_fig["flicker"]
                                     if ref_fig["flicker"] > 0 else None),
        }
    return out
