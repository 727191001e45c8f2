"""Frame specs (usdrecord's `--frames`): parsed and bounded here, before USD sees them.

Grammar (usdrecord / UsdUtils.TimeCodeRange): comma-separated parts, each a single time code
`T`, a range `A:B` (stride 1, or -1 when B < A) or `A:BxS`. Every number must be finite, the
stride non-zero and pointing from A towards B, and the whole spec may select at most
`MAX_FRAMES` time codes. UsdUtils itself grows `inf` until memory runs out and crashes on an
open range (`1:`), so nothing reaches it unchecked; this module does not call USD at all.

`parse_frame_spec(text)` gives the time codes in order; `parse_ranges(text)` the ranges
themselves (for callers that split a spec into chunks, e.g. a render farm).
"""
from __future__ import annotations

import math
import re
from dataclasses import dataclass

# The most time codes one spec may select: a day of film at 24 fps is 2 073 600; a spec above
# this bound is a typo (`1:1000000`, a stride of 1e-9), not a render anyone waits for.
MAX_FRAMES = 100_000
# Time codes must stay where a float64 still resolves 1/1000 of a frame and output names stay
# short: |t| <= 1e9.
MAX_ABS_TIME = 1e9

_NUMBER = r"[+-]?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"
_PART = re.compile(rf"\s*(?P<start>{_NUMBER})\s*(?::\s*(?P<end>{_NUMBER})\s*"
                   rf"(?:[xX]\s*(?P<stride>{_NUMBER})\s*)?)?")
# Relative slack when counting the frames of a range, so 1:2x0.1 includes 2 despite rounding.
_COUNT_EPS = 1e-9

EXAMPLES = "e.g. 101, 1:24, 1:24x2 or 1,5,9:12"


class FrameSpecError(ValueError):
    """A frame spec that cannot be rendered; the message says why, without the spec itself
    (callers prefix it with the option, e.g. `--frames '1:': ...`)."""


@dataclass(frozen=True)
class FrameRange:
    """One part of a frame spec: start, end and stride (a single time has start == end)."""

    start: float
    end: float
    stride: float = 1.0

    @property
    def count(self) -> int:
        """Number of time codes: start, start + stride, ... up to end (inclusive)."""
        steps = (self.end - self.start) / self.stride
        return int(math.floor(steps + _COUNT_EPS * max(1.0, abs(steps)))) + 1

    def times(self) -> list[float]:
        """The time codes, each computed as start + i * stride (no accumulated rounding) and
        rounded to 1e-9 frames, so 1:2x0.1 gives 1.7, not 1.7000000000000002."""
        return [round(self.start + i * self.stride, 9) for i in range(self.count)]


def _number(text: str, what: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise FrameSpecError(f"the {what} {text} is not a finite number")
    return value


def _parse_part(part: str) -> FrameRange:
    if not part.strip():
        raise FrameSpecError(f"not a frame spec: an empty part between commas; expected "
                             f"{EXAMPLES}")
    m = _PART.fullmatch(part)
    if m is None:
        raise FrameSpecError(f"not a frame spec: {part.strip()!r} is not a time code or range; "
                             f"expected "
                             f"{EXAMPLES} (finite numbers only: no inf, nan or open ranges)")
    start = _number(m.group("start"), "time")
    if m.group("end") is None:
        rng = FrameRange(start, start, 1.0)
    else:
        end = _number(m.group("end"), "end time")
        if m.group("stride") is None:
            stride = 1.0 if end >= start else -1.0
        else:
            stride = _number(m.group("stride"), "stride")
        if stride == 0:
            raise FrameSpecError(f"{part.strip()!r}: the stride must not be 0")
        if (end - start) * stride < 0:
            raise FrameSpecError(f"{part.strip()!r}: a stride of {stride:g} never reaches "
                                 f"{end:g} from {start:g} (use a "
                                 f"{'negative' if end < start else 'positive'} stride)")
        rng = FrameRange(start, end, stride)
    for t in (rng.start, rng.end):
        if abs(t) > MAX_ABS_TIME:
            raise FrameSpecError(f"time code {t:g} is outside +-{MAX_ABS_TIME:g}")
    return rng


def time_code_problem(t: float) -> str | None:
    """Why one time code (`view --time`, `author --time`) is refused, as a frame spec's time
    would be; None when it is usable."""
    if not math.isfinite(t):
        return "a time code must be a finite number"
    if abs(t) > MAX_ABS_TIME:
        return f"time code {t:g} is outside +-{MAX_ABS_TIME:g}"
    return None


def parse_ranges(spec: str, max_frames: int = MAX_FRAMES) -> list[FrameRange]:
    """The ranges of `spec` in order; raises FrameSpecError for anything unbounded or
    malformed, or when the spec selects more than `max_frames` time codes."""
    if not spec or not spec.strip():
        raise FrameSpecError(f"not a frame spec: it is empty; expected {EXAMPLES}")
    ranges = [_parse_part(part) for part in spec.split(",")]
    # Count before building any list: the count of a tiny stride can be astronomically large.
    total = 0.0
    for rng in ranges:
        total += (abs(rng.end - rng.start) / abs(rng.stride)) + 1.0
    if total > max_frames + 1:
        raise FrameSpecError(f"selects about {total:.3g} time codes, more than the maximum "
                             f"of {max_frames} (render it in several runs)")
    count = sum(rng.count for rng in ranges)
    if count > max_frames:
        raise FrameSpecError(f"selects {count} time codes, more than the maximum of "
                             f"{max_frames} (render it in several runs)")
    return ranges


def parse_frame_spec(spec: str, max_frames: int = MAX_FRAMES) -> list[float]:
    """Time codes of a usdrecord frame spec (`101`, `1:24`, `1:24x2`, `10:1`, `1,5,9:12`), in
    the order written. Raises FrameSpecError (a ValueError) with the reason."""
    return [t for rng in parse_ranges(spec, max_frames) for t in rng.times()]
