"""Where one frame's time goes: the renderer's phases, each bracketed by ctx.finish().

Measurement only (`Renderer(time_phases=True)`): the finishes between phases stop the GPU
work of one phase from overlapping the CPU work of the next, so a phased frame is a little
slower than a plain one and its phases are read from their own renders, never from the timed
ones (bench/lightcull.py). Off, the renderer makes no PhaseClock: nothing is timed or
synchronised.
"""
from __future__ import annotations

import time
from typing import Callable

# The phases of Renderer._draw_frame, in frame order: the CPU preparation (_prepare: variants,
# culled lights, instance uploads), the tile lists (_tile_lists: CPU + upload), the draws
# (every draw call, the G-pass of deferred draws included) and the deferred light pass.
PHASES = ("prepare", "tile_lists", "draws", "deferred")


class PhaseClock:
    """Milliseconds per phase of one frame: `mark(name)` finishes the context's work and adds
    the time since the previous mark (or the clock's start) to `name`. `setup_ms()` returns the
    renderer's one-off setup total (the 3D noise texture's build), which is left out, as
    Renderer.time_frame leaves it out of a frame's time."""

    def __init__(self, ctx, setup_ms: Callable[[], float] = lambda: 0.0) -> None:
        self._ctx, self._setup_ms = ctx, setup_ms
        self.ms = {name: 0.0 for name in PHASES}
        ctx.finish()
        self._last, self._setup = time.perf_counter(), setup_ms()

    def mark(self, name: str) -> None:
        self._ctx.finish()
        now, setup = time.perf_counter(), self._setup_ms()
        self.ms[name] += (now - self._last) * 1000.0 - (setup - self._setup)
        self._last, self._setup = now, setup
