"""Study: how much sparkle work a skip of terms below the output's quantum could save.

The footprint modes' sum is, per level z, instance g and seed s, `alpha'_g X_gs + (1 - alpha'_g)
E_g` (docs/quality.md). Before its noise runs, a term's `alpha' X` is bounded per channel c by
`b = w_z alpha'_g cell_gs F_c`, `F = u_spColor x lighting x peak x (1 + colorVariation) x
fade` (the factors the shader multiplies I_total by) and `cell_gs <= 1` the flake's largest
value over the jitter in the seed's cell (1 before the cell is known: the peak bound). A
skip that drops the loop's last terms (a shorter per-pixel trip count, the only skip that pays
on llvmpipe) changes a channel by at most the sum of their bounds; it keeps the output where
that sum is at most half a quantum of the pixel's value:
- `png8`: half the linear width of the 8-bit sRGB code step holding the value (the PNG that
  `render` writes: OpenImageIO's lin_rec709 -> srgb_rec709 conversion, exposure 0);
- `exr_half`: half the float16 ulp below the value (a `--half` EXR).
Both are taken at the final pixel value (the most a skip could use) and at the value before
the sparkle is added (what the shader knows when it sums the terms).

The renderer's `term_probe` switch (shaders/sparkle_quality.glsl, spTermProbe) writes the
bounds' factors to the AOV targets: probe 1 F, alpha' and the LOD weight, probe 2 the cells'
bounds. `python -m usdsparkle.bench.quantum_skip SCENE [--time T] [--size WxH]` prints the
shares (docs/quality.md, "The quantisation skip", quotes them); exit 0, or 2 with a message
naming the file (and prim, attribute) for bad usage or a scene it cannot measure.
"""
from __future__ import annotations

import argparse
import json
from dataclasses import dataclass

import numpy as np

from ..core.params import FOOTPRINT_QUALITIES
from ..render.renderer import Renderer
from ..render.textures import linear_to_srgb, srgb_to_linear
from ..scene.errors import SceneError
from .quality import with_sparkle_params

PROBE_AOVS = ("beauty", "sparkle", "normal", "depth")
PROBED = 2.0  # the flag termProbeOn writes where a footprint draw evaluated the sparkle
TERMS = 3     # instances and seeds the probe holds (each at most 3)


class NotMeasurable(ValueError):
    """The scene or quality is one the probe cannot measure (the CLI: a message, exit 2)."""


@dataclass
class TermProbe:
    """Per pixel (H, W): the frame's beauty and sparkle AOV, and the bounds' factors."""

    beauty: np.ndarray    # (H, W, 4) premultiplied
    sparkle: np.ndarray   # (H, W, 3) the sparkle AOV (sparkle x alpha)
    probed: np.ndarray    # (H, W) bool: a footprint draw evaluated the sparkle here
    factor: np.ndarray    # (H, W, 3) F
    alpha: np.ndarray     # (H, W, 3) alpha' of instances 0, 1, 2 at level z0
    w_up: np.ndarray      # (H, W) the smooth LOD's weight of level z0 + 1 (level z0: 1 - w_up)
    cell: np.ndarray      # (H, W, 3, 3) cell[g, s] in [0, 1]
    noise: np.ndarray     # (H, W, 3, 3) bool: the term's noise runs today


def _raw_aovs(renderer: Renderer, scene) -> dict[str, np.ndarray]:
    """The four AOV targets as drawn (the probe's values are no AOV: not box-filtered)."""
    renderer.render(scene, aovs=PROBE_AOVS)
    _, targets = renderer._framebuffer(True)
    return {a: renderer._raw(targets, a).astype(np.float64) for a in PROBE_AOVS}


def probe_frame(scene, width: int, height: int, **renderer_kw) -> TermProbe:
    """Render `scene` three times (the frame, probe 1, probe 2) and gather the factors."""
    frames = []
    for probe in (0, 1, 2):
        renderer = Renderer(width, height, term_probe=probe, **renderer_kw)
        try:
            frames.append(_raw_aovs(renderer, scene))
        finally:
            renderer.release()
    frame, p1, p2 = frames
    for p in (p1, p2):
        if not np.array_equal(p["beauty"], frame["beauty"]):
            raise RuntimeError("the term probe changed the beauty: its figures would not be "
                               "those of the image")
    probed = (p1["sparkle"][..., 3] == PROBED) & (p2["sparkle"][..., 3] == PROBED)
    raw = np.stack([p2["sparkle"][..., :3], p2["normal"][..., :3], p2["depth"][..., :3]], -2)
    noise = raw >= 0.0
    cell = np.where(noise, raw, -1.0 - raw)
    return TermProbe(frame["beauty"], frame["sparkle"][..., :3], probed, p1["sparkle"][..., :3],
                     p1["normal"][..., :3], p1["normal"][..., 3], np.clip(cell, 0.0, 1.0),
                     noise)


def _code_edge(code: np.ndarray) -> np.ndarray:
    """The linear value at 8-bit sRGB code position `code` (a half-integer: a step's edge),
    clamped to [0, 1]."""
    return srgb_to_linear(np.clip(code / 255.0, 0.0, 1.0))


def png_half_step(value: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Half the linear width of the 8-bit sRGB code step holding each premultiplied value
    (the PNG stores value / alpha; the result is premultiplied again)."""
    u = np.where(alpha > 0, value / np.maximum(alpha, 1e-30), 0.0)
    code = np.round(255.0 * linear_to_srgb(np.clip(u, 0.0, 1.0)))
    width = _code_edge(code + 0.5) - _code_edge(code - 0.5)
    return alpha * 0.5 * width


def half_float_radius(value: np.ndarray) -> np.ndarray:
    """Half the float16 ulp at each value: how far it may drop and still round back (the
    ulp below the value: at a power of two, that of the binade below)."""
    exponent = np.floor(np.log2(np.maximum(np.abs(value) * (1.0 - 2.0 ** -11), 1e-30)))
    return 0.5 * np.exp2(np.maximum(exponent, -14.0) - 10.0)


def png_clip_radius(value: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """png_half_step, or where a channel is at code 255 the drop that leaves it there (an
    upper limit: a clipped channel hides any drop that stays above the code's lower edge)."""
    u = np.where(alpha > 0, value / np.maximum(alpha, 1e-30), 0.0)
    above = alpha * np.maximum(u - _code_edge(np.float64(254.5)), 0.0)
    return np.maximum(png_half_step(value, alpha), above)


QUANTA = {"png8": png_half_step, "png8_clip": png_clip_radius,
          "exr_half": lambda v, a: half_float_radius(v)}


def tail_count(bounds: np.ndarray, budget: np.ndarray) -> np.ndarray:
    """How many of each row's last terms (bounds (P, T) in loop order) sum to <= budget (P,)."""
    return (np.cumsum(bounds[:, ::-1], axis=1) <= budget[:, None]).sum(axis=1)


def skip_shares(probe: TermProbe, quantum: str, at: str = "final", seeds: int = TERMS,
                grids: int = TERMS, block: int = 4) -> dict:
    """Shares of live terms (alpha' > 0) and of noise evaluations that a tail skip would
    leave out with its summed bound at most the quantum's radius of the pixel at `at`
    ("final" value, or "pre" sparkle), level z0 of the footprint mode (w_up = 0)."""
    if np.any(probe.w_up[probe.probed] != 0.0):
        raise NotMeasurable("smooth LOD (w_up > 0): the probe holds level z0 only")
    value = probe.beauty[..., :3]
    if at == "pre":
        value = np.maximum(value - probe.sparkle, 0.0)
    radius = QUANTA[quantum](value, probe.beauty[..., 3:4])
    with np.errstate(divide="ignore", invalid="ignore"):
        budget = np.where(probe.factor > 0, radius / probe.factor, np.inf).min(axis=-1)
    sel = probe.probed
    budget = budget[sel]
    alpha = probe.alpha[sel][:, :grids]
    live = alpha > 0
    n = len(budget)
    live_terms = np.repeat(live, seeds, axis=1)  # loop order: instance, then seed
    peak = np.where(live_terms, np.repeat(alpha, seeds, axis=1), 0.0)
    cell = peak * probe.cell[sel][:, :grids, :seeds].reshape(n, grids * seeds)
    noise = probe.noise[sel][:, :grids, :seeds].reshape(n, grids * seeds) & live_terms
    n_live = live_terms.sum(axis=1)
    dead = (~live_terms).sum(axis=1)  # dead instances come last (alpha' falls with |k|)
    seed_tail = np.clip(tail_count(peak, budget) - dead, 0, n_live)
    cell_tail = np.clip(tail_count(cell, budget) - dead, 0, n_live)
    inst_tail = np.clip(tail_count(np.where(live, alpha * seeds, 0.0), budget)
                        - (~live).sum(axis=1), 0, None)
    order = np.arange(grids * seeds)[None, :]
    noise_total = max(int(noise.sum()), 1)
    trips = np.zeros(sel.shape)
    kept = np.zeros(sel.shape)
    kept_cell = np.zeros(sel.shape)
    trips[sel], kept[sel], kept_cell[sel] = n_live, n_live - seed_tail, n_live - cell_tail
    h, w = (s // block * block for s in sel.shape)

    def per_block(t):  # a loop runs as long as its longest lane (llvmpipe)
        return t[:h, :w].reshape(h // block, block, w // block, block).max(axis=(1, 3)).sum()

    return {
        "live_instances": int(live.sum()),
        "share_instances": float(inst_tail.sum() / max(live.sum(), 1)),
        "live_seed_terms": int(n_live.sum()),
        "share_seed_terms": float(seed_tail.sum() / max(n_live.sum(), 1)),
        "share_seed_terms_alone_below": float((live_terms & (peak <= budget[:, None])).sum()
                                              / max(n_live.sum(), 1)),
        "noise_evaluations": int(noise.sum()),
        "share_noise_peak_bound": float((noise & (order >= (n_live - seed_tail)[:, None])).sum()
                                        / noise_total),
        "share_noise_cell_bound": float((noise & (order >= (n_live - cell_tail)[:, None])).sum()
                                        / noise_total),
        f"share_trips_{block}x{block}_blocks": float(1.0 - per_block(kept)
                                                     / max(per_block(trips), 1.0)),
        f"share_trips_{block}x{block}_blocks_cell_bound": float(
            1.0 - per_block(kept_cell) / max(per_block(trips), 1.0)),
        "median_budget_over_last_term": float(np.median(
            (budget / np.where(live, alpha, np.inf).min(axis=1))[live.any(axis=1)]))
        if live.any() else 0.0,
    }


def study(scene, width: int, height: int, quality: str = "footprint", **renderer_kw) -> dict:
    """The shares of every quantum at both values, for `scene` drawn at `quality`."""
    scene = with_sparkle_params(scene, quality=quality)
    params = [m.sparkle for m in scene.materials.values() if m.sparkle is not None]
    seeds = max((p.seed_count for p in params), default=0)
    grids = max((p.grid_count for p in params), default=0)
    if seeds > TERMS or grids > TERMS:
        raise NotMeasurable(f"the probe holds {TERMS} seeds and instances, the scene has "
                         f"{seeds} and {grids}")
    probe = probe_frame(scene, width, height, **renderer_kw)
    if not probe.probed.any():
        raise NotMeasurable(f"no pixel of the view has a {quality} sparkle: nothing to measure")
    out = {"size": f"{width}x{height}", "quality": quality,
           "sparkle_pixels": int(probe.probed.sum())}
    for at in ("final", "pre"):
        for quantum in QUANTA:
            out[f"{quantum}@{at}"] = skip_shares(probe, quantum, at, seeds, grids)
    return out


def _size(text: str) -> tuple[int, int]:
    """`--size WxH`: two positive integers."""
    try:
        width, height = (int(x) for x in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: expected WIDTHxHEIGHT, e.g. 960x540") from None
    if width <= 0 or height <= 0:
        raise argparse.ArgumentTypeError(f"{text!r}: width and height must be above 0")
    return width, height


def main(argv=None) -> None:
    """Print the study's JSON; bad usage or a scene it cannot measure: a message, exit 2."""
    from ..scene.loader import load_scene
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scene")
    ap.add_argument("--time", type=float, default=None)
    ap.add_argument("--size", type=_size, default=(960, 540), metavar="WxH")
    # the probe holds level z0 of the footprint modes (smooth LOD: NotMeasurable)
    ap.add_argument("--quality", default="footprint", choices=FOOTPRINT_QUALITIES)
    args = ap.parse_args(argv)
    width, height = args.size
    try:
        scene = load_scene(args.scene, args.time, aspect=width / height)
        result = {"scene": args.scene, "time": args.time,
                  **study(scene, width, height, args.quality)}
    except SceneError as exc:  # its message names the file, prim and attribute
        ap.exit(2, f"{ap.prog}: error: {exc}\n")
    except NotMeasurable as exc:
        ap.exit(2, f"{ap.prog}: error: {args.scene}: {exc}\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
