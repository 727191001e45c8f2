"""`usdsparkle render`'s checks on options and on each frame's image before it is written."""
from __future__ import annotations

import math
import warnings
from contextlib import contextmanager

import numpy as np

from .errors import InputError, ProblemsFound

# 2^64 ~ 1.8e19: beyond this an exposure is a typo, and 2^1024 overflows a float.
MAX_EXPOSURE_STOPS = 64.0
HALF_MAX = 65504.0  # largest finite half float (EXR --half)


def check_exposure(exposure: float) -> None:
    if not math.isfinite(exposure) or abs(exposure) > MAX_EXPOSURE_STOPS:
        raise InputError(f"--exposure {exposure:g}: must be a finite number of stops within "
                         f"+-{MAX_EXPOSURE_STOPS:g}")


def check_size(ctx, width: int, height: int, ssaa: int, targets: int) -> None:
    from usdsparkle.render.limits import render_size_problem
    why = render_size_problem(ctx, width, height, ssaa, targets)
    if why:
        raise InputError(f"--resolution {width}x{height}: {why}")


@contextmanager
def numpy_warnings_recorded(into: list[str]):
    """Keep numpy's RuntimeWarnings (overflow, invalid value) from reaching the user as raw
    text; their causes are reported by prim (the loader's warnings, the image check), and the
    recorded texts go to `into`."""
    with warnings.catch_warnings(record=True) as caught, np.errstate(all="warn"):
        warnings.simplefilter("always", RuntimeWarning)
        yield
    for w in caught:
        if issubclass(w.category, RuntimeWarning):
            into.append(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def check_image(pixels: np.ndarray, *, half: bool, time: float, path, frame, aov: str,
                render_one) -> list[str]:
    """Refuse (exit 1) an image that holds NaN or Inf, naming the prims responsible where they
    can be found; return warnings (an empty image)."""
    from usdsparkle.render.imagecheck import is_empty, nonfinite_count, nonfinite_prims, suspects
    bad = nonfinite_count(pixels)
    overflow_half = 0
    if half and not bad:
        overflow_half = int(np.count_nonzero((np.abs(pixels) > HALF_MAX).any(axis=-1)))
    if bad or overflow_half:
        total = pixels.shape[0] * pixels.shape[1]
        causes = suspects(frame)
        if not causes and render_one is not None:
            causes = [f"mesh {p}" for p in nonfinite_prims(render_one, frame)]
        what = (f"{bad} of {total} pixels are NaN or Inf" if bad else
                f"{overflow_half} of {total} pixels exceed the half-float maximum "
                f"{HALF_MAX:g} and would be written as Inf (drop --half or lower --exposure)")
        cause = ("; responsible: " + ", ".join(causes)) if causes else (
            "; the prims responsible could not be identified" if bad else "")
        raise ProblemsFound(f"{path}: at time {time:g}: {what}{cause}; nothing written "
                            f"for this frame")
    if is_empty(pixels, aov):
        camera = frame.camera.prim_path or "the framing camera"
        return [f"{path}: at time {time:g}: the image is empty (nothing drawn in view of "
                f"{camera})"]
    return []
