"""Measure the multigrid quality modes and write docs/quality.md's figures (run from the repo).

    python docs/quality_figures.py [--out docs/images] [--json docs/quality_figures.json]

Error: the sparkle AOV at 1x SSAA against the converged reference, the float64 reference of
the paper-exact model at 16x16 SSAA (cached under /tmp), on samples/paper/plane_1light.usda:
the whole view at 240x135, and a 1:1 crop of the 960x540 view (a camera whose aperture is
the crop's window, so its samples are those of the full image). Frame time: Renderer at
960x540, the modes timed in interleaved rounds. Temporal: a slow dolly along the camera's
axis (frame-to-frame relative L1 of the sparkle AOV, against GL paper at 16x16 SSAA as the
converged sequence) and consecutive frames of samples/paper/animated.usda (flicker).
"""
from __future__ import annotations

import argparse
import copy
import json
import time
from pathlib import Path

import numpy as np

from usdsparkle.core.params import QUALITIES
from usdsparkle.gl_reference import reference_sparkle
from usdsparkle.render.imagefile import write_image
from usdsparkle.render.renderer import Renderer
from usdsparkle.scene.loader import load_scene
from usdsparkle.core.metrics import relative_l1, relative_rmse

PLANE = "samples/paper/plane_1light.usda"
ANIMATED = "samples/paper/animated.usda"
CACHE = Path("/tmp/usdsparkle_quality_cache")


def with_quality(scene, quality: str):
    """A copy of the scene whose sparkle materials use `quality`."""
    out = copy.copy(scene)
    out.materials = {k: copy.copy(m) for k, m in scene.materials.items()}
    for m in out.materials.values():
        if m.sparkle is not None:
            m.sparkle = m.sparkle.replace(quality=quality)
    return out


def crop_camera(scene, width: int, height: int, window: tuple[int, int, int, int]):
    """The scene seen through the pixel window (x0, y0, w, h) of a width x height image."""
    x0, y0, w, h = window
    cam = copy.copy(scene.camera)
    vap = cam.vertical_aperture
    hap = vap * width / height
    cam.vertical_aperture = vap * h / height
    cam.horizontal_aperture = cam.vertical_aperture * w / h
    new_hap = cam.horizontal_aperture
    cam.horizontal_aperture_offset += -hap / 2 + new_hap / 2 + x0 * hap / width
    cam.vertical_aperture_offset += vap / 2 - cam.vertical_aperture / 2 - y0 * vap / height
    out = copy.copy(scene)
    out.camera = cam
    return out


def cached_reference(name: str, scene, width: int, height: int, ssaa: int) -> np.ndarray:
    CACHE.mkdir(exist_ok=True)
    path = CACHE / f"{name}_{width}x{height}_ss{ssaa}.npy"
    if path.exists():
        return np.load(path)
    start = time.perf_counter()
    ref = reference_sparkle(with_quality(scene, "paper"), width, height, ssaa)
    print(f"  reference {name} {width}x{height} ssaa {ssaa}: {time.perf_counter() - start:.0f} s")
    np.save(path, ref)
    return ref


def configs():
    """(label, quality, ssaa) of the error-vs-time table."""
    return [(q, q, 1) for q in QUALITIES] + [("paper 2x2", "paper", 2), ("paper 4x4", "paper", 4)]


def measure_times(scene, rounds: int = 7) -> dict[str, float]:
    """Milliseconds per frame at 960x540 (beauty + sparkle): the fastest of `rounds`
    interleaved rounds, the figure least disturbed by other load on a shared machine."""
    renderers = {label: (Renderer(960, 540, ssaa), with_quality(scene, q))
                 for label, q, ssaa in configs()}
    for r, s in renderers.values():
        r.render_timed(s, aovs=("beauty", "sparkle"), repeats=1)  # compile, upload
    times: dict[str, list[float]] = {label: [] for label in renderers}
    for _ in range(rounds):
        for label, (r, s) in renderers.items():
            times[label] += r.render_timed(s, aovs=("beauty", "sparkle"), repeats=1)[1]
    return {label: float(np.min(t)) for label, t in times.items()}


def measure_errors(scene, width, height, reference, tag) -> dict[str, dict]:
    out = {}
    images = {}
    for label, q, ssaa in configs():
        img = Renderer(width, height, ssaa).render(with_quality(scene, q),
                                                  aovs=("sparkle",))["sparkle"]
        images[label] = img
        out[label] = {"relative_rmse": relative_rmse(img, reference),
                      "relative_l1": relative_l1(img, reference),
                      "mean_ratio": float(img.mean() / reference.mean())}
    print(f"  errors {tag}: " + ", ".join(f"{k} {v['relative_rmse']:.3f}" for k, v in out.items()))
    return out, images


def lod_level(depth: np.ndarray) -> np.ndarray:
    """Eq 2's level floor(log2(0.3 dist + 3) / log2 1.3) per pixel of a depth AOV."""
    return np.floor(np.log2(0.3 * depth + 3.0) / 0.37851162325)


def dolly(scene, frames: int, step: float, width: int, height: int, start: float = 0.0,
          converged_ssaa: int = 16) -> dict[str, dict]:
    """Camera moved back along its axis by `start + step * f` metres at frame f. Per mode:
    the whole image's frame-to-frame relative L1 (max, median) and the seam jump: the mean
    |change| over the pixels whose eq-2 level changes between the two frames, over the
    frame's mean sparkle (max over frames)."""
    m0 = np.asarray(scene.camera.camera_to_world, float)
    back = m0[:3, 2] / np.linalg.norm(m0[:3, 2])
    def at(base, f):
        s = copy.copy(base)
        s.camera = copy.copy(base.camera)
        m = m0.copy()
        m[:3, 3] += back * (start + step * f)
        s.camera.camera_to_world = m
        return s
    depth_renderer = Renderer(width, height)
    levels = [lod_level(depth_renderer.render(at(scene, f), aovs=("depth",))["depth"][..., 0])
              for f in range(frames)]
    sequences = {}
    runs = [(q, q, 1) for q in QUALITIES] + [("converged", "paper", converged_ssaa)]
    for label, q, ssaa in runs:
        r = Renderer(width, height, ssaa)
        base = with_quality(scene, q)
        seq = [r.render(at(base, f), aovs=("sparkle",))["sparkle"].astype(np.float64)
               for f in range(frames)]
        jumps = [relative_l1(seq[i + 1], seq[i]) for i in range(frames - 1)]
        seam = []
        for i in range(frames - 1):
            changed = levels[i + 1] != levels[i]
            if changed.any():
                diff = np.abs(seq[i + 1] - seq[i]).mean(axis=-1)[changed].mean()
                seam.append(float(diff / max(seq[i].mean(), 1e-12)))
        sequences[label] = {"max_jump": float(np.max(jumps)),
                            "median_jump": float(np.median(jumps)),
                            "max_seam_jump": float(np.max(seam)) if seam else 0.0,
                            "seam_pixels_per_frame": float(np.mean(
                                [(levels[i + 1] != levels[i]).mean() for i in range(frames - 1)])),
                            "jumps": [round(j, 5) for j in jumps]}
    print("  dolly: " + ", ".join(f"{k} max {v['max_jump']:.3f} median {v['median_jump']:.3f} "
                                  f"seam {v['max_seam_jump']:.3f}" for k, v in sequences.items()))
    return sequences


def flicker(path: str, frames: range, width: int, height: int) -> dict[str, float]:
    scenes = [load_scene(path, time=float(t)) for t in frames]
    out = {}
    for label, q, ssaa in [(q, q, 1) for q in QUALITIES] + [("converged", "paper", 8)]:
        r = Renderer(width, height, ssaa)
        seq = [r.render(with_quality(s, q), aovs=("sparkle",))["sparkle"].astype(np.float64)
               for s in scenes]
        out[label] = float(np.mean([relative_l1(seq[i + 1], seq[i])
                                    for i in range(len(seq) - 1)]))
    print("  flicker: " + ", ".join(f"{k} {v:.3f}" for k, v in out.items()))
    return out


def tone(image: np.ndarray, exposure: float) -> np.ndarray:
    return np.clip(image * exposure, 0.0, None).astype(np.float32)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="docs/images")
    ap.add_argument("--json", default="docs/quality_figures.json")
    ap.add_argument("--skip", nargs="*", default=[],
                    choices=["error", "time", "dolly", "flicker"])
    args = ap.parse_args()
    out_dir = Path(args.out)
    scene = load_scene(PLANE)
    result: dict = {}
    # Whole view at 240x135, and a 1:1 crop of the 960x540 view.
    if Path(args.json).exists():  # keep the figures of the parts skipped this time
        result = json.loads(Path(args.json).read_text())
    ref_small = cached_reference("plane_1light", scene, 240, 135, 16)
    result["error_240x135"], _ = measure_errors(scene, 240, 135, ref_small, "240x135")
    window = (384, 216, 192, 108)
    crop = crop_camera(scene, 960, 540, window)
    ref_crop = cached_reference("plane_1light_crop", crop, 192, 108, 16)
    result["error_crop_960x540"], crop_images = measure_errors(crop, 192, 108, ref_crop,
                                                               "crop of 960x540")
    exposure = 0.25 / max(float(ref_crop.mean()), 1e-6)
    gap = np.zeros((108, 4, 3), np.float32)
    panels = []
    for label, name in (("paper", "paper"), ("footprint", "footprint"),
                        ("filtered", "filtered")):
        write_image(out_dir / f"quality_crop_{name}.png", tone(crop_images[label], exposure))
        panels += [tone(crop_images[label], exposure), gap]
    write_image(out_dir / "quality_crop_reference.png", tone(ref_crop, exposure))
    write_image(out_dir / "quality_crops.png", np.concatenate(panels + [tone(ref_crop, exposure)],
                                                             axis=1))
    if "time" not in args.skip:
        result["frame_ms_960x540"] = measure_times(scene)
        print("  frame ms: " + ", ".join(f"{k} {v:.0f}" for k, v in
                                         result["frame_ms_960x540"].items()))
    if "dolly" not in args.skip:
        result["dolly_240x135"] = dolly(scene, frames=41, step=0.02, width=240, height=135)
        result["slow_dolly_240x135"] = dolly(scene, frames=41, step=0.002, width=240,
                                             height=135, converged_ssaa=8)
    if "flicker" not in args.skip:
        result["flicker_animated_160x90"] = flicker(ANIMATED, range(1, 13), 160, 90)
    Path(args.json).write_text(json.dumps(result, indent=1, sort_keys=True) + "\n")
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
