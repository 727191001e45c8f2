"""usdrecord's frame placeholders in output paths: `####` for whole frames, `###.###` for
fractional ones.

A path holds at most one placeholder, a run of `#` optionally followed by `.` and another run
of `#`. The frame number is formatted like usdrecord's `{:0W.Pf}`: W the placeholder's whole
length (the dot included), P the number of `#` after the dot (0 for `####`). So frame 7 is
`0007` in `####` and `007.000` in `###.###`, frame 1.25 is `001.250`.

A frame spec whose time codes need more decimals than the placeholder has (`1:2x0.5` with
`####`) is refused, as usdrecord does: two time codes would share a file name. The time codes
come from usdsparkle.framespec; this module reads only the output path.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

_PLACEHOLDER = re.compile(r"#+(?:\.#+)?")
MAX_DECIMALS = 9  # framespec rounds time codes to 1e-9 frames


class PlaceholderError(ValueError):
    """An output path whose placeholder cannot name the frames to render (exit 2)."""


@dataclass(frozen=True)
class Placeholder:
    """The one placeholder of an output path: where it is, its width and its decimals."""

    start: int
    end: int
    decimals: int

    @property
    def width(self) -> int:
        return self.end - self.start

    def text(self, output: str) -> str:
        return output[self.start:self.end]


def find_placeholder(output: str) -> Placeholder | None:
    """The output path's placeholder, None without one; PlaceholderError for two or more."""
    found = list(_PLACEHOLDER.finditer(output))
    if len(found) > 1:
        raise PlaceholderError(f"has {len(found)} frame placeholders "
                               f"({', '.join(m.group(0) for m in found)}); use exactly one, "
                               "e.g. out.####.exr or out.####.###.exr")
    if not found:
        return None
    m = found[0]
    text = m.group(0)
    return Placeholder(m.start(), m.end(), len(text) - text.index(".") - 1 if "." in text else 0)


def decimals_needed(times: list[float]) -> int:
    """The fewest decimals that write every time code exactly (0 for whole frames)."""
    for decimals in range(MAX_DECIMALS + 1):
        if all(abs(round(t, decimals) - t) < 1e-9 for t in times):
            return decimals
    return MAX_DECIMALS


def check(output: str, times: list[float]) -> Placeholder | None:
    """The placeholder that will name `times`' files; PlaceholderError when there is more
    than one placeholder, none for several frames, or too few decimals for the time codes."""
    placeholder = find_placeholder(output)
    if placeholder is None:
        if len(times) > 1:
            raise PlaceholderError(f"rendering {len(times)} frames needs a # run in the "
                                   "output path for the frame number (e.g. out.####.exr, or "
                                   "out.####.###.exr for fractional frames)")
        return None
    need = decimals_needed(times)
    if need > placeholder.decimals:
        example = next(t for t in times if abs(round(t, placeholder.decimals) - t) >= 1e-9)
        whole = "#" * max(1, placeholder.width - (placeholder.decimals + 1 if
                                                  placeholder.decimals else 0))
        kind = ("names whole frames only" if placeholder.decimals == 0
                else f"has {placeholder.decimals} decimal{'s' * (placeholder.decimals > 1)}")
        raise PlaceholderError(f"the frame placeholder {placeholder.text(output)} {kind}, but "
                               f"time code {example:.12g} needs {need} decimal{'s' * (need > 1)}; use e.g. "
                               f"{whole}.{'#' * need}")
    return placeholder


def frame_name(output: str, placeholder: Placeholder | None, time: float) -> str:
    """`output` with its placeholder replaced by the formatted frame number."""
    if placeholder is None:
        return output
    number = f"{time:0{placeholder.width}.{placeholder.decimals}f}"
    return output[:placeholder.start] + number + output[placeholder.end:]
