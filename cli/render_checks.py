"""`usdsparkle render`'s checks on its options (each frame's image: usdsparkle.render.imagecheck)."""
from __future__ import annotations

import math

from .errors import InputError

# 2^64 ~ 1.8e19: beyond this an exposure is a typo, and 2^1024 overflows a float.
MAX_EXPOSURE_STOPS = 64.0


def check_exposure(exposure: float) -> None:
    if not math.isfinite(exposure) or abs(exposure) > MAX_EXPOSURE_STOPS:
        raise InputError(f"--exposure {exposure:g}: must be a finite number of stops within "
                         f"+-{MAX_EXPOSURE_STOPS:g}")


def check_size(ctx, width: int, height: int, ssaa: int, targets: int) -> None:
    from usdsparkle.render.limits import render_size_problem
    why = render_size_problem(ctx, width, height, ssaa, targets)
    if why:
        raise InputError(f"--resolution {width}x{height}: {why}")
