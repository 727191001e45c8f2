"""--resume: which existing frames to keep, and why the others are rendered again.

A frame is kept only when its file exists, reads, and its metadata (EXR header attributes or
PNG text chunks, written by usdsparkle.batch.frame_metadata) says it was rendered from the same
scene file at the same modification time, with the same camera, time code and render settings
(resolution, ssaa, method, AOV, backend, noise, exposure, half, purposes). Anything else is
redone, with what differed as the reason.
"""
from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import OpenImageIO as oiio

_ATTRIBUTES = {"usdsparkle:scene": "scene file",
               "usdsparkle:sceneModified": "scene file modification time",
               "usdsparkle:camera": "camera",
               "usdsparkle:timeCode": "time code"}
_SETTINGS = "usdsparkle:renderSettings"
_NO_FILE = "no file yet"


@dataclass
class ResumePlan:
    """The frames to render, the ones kept, and per reason how many frames are redone."""

    todo: list = field(default_factory=list)
    kept: list = field(default_factory=list)
    reasons: Counter = field(default_factory=Counter)

    def summary(self, label: str | None = None) -> str:
        """One line: `resume: kept 4 frames; rendering 22 again (22 other resolution
        (320x180, now 640x360)); 3 not rendered yet` (`resume LABEL: ...` with a label, e.g.
        the RenderProduct when there are several)."""
        head = f"resume {label}" if label else "resume"
        text = f"{head}: kept {len(self.kept)} frame{'s' * (len(self.kept) != 1)}"
        redo = {r: n for r, n in self.reasons.most_common() if r != _NO_FILE}
        if redo:
            why = "; ".join(f"{n} {reason}" for reason, n in redo.items())
            text += f"; rendering {sum(redo.values())} again ({why})"
        if self.reasons[_NO_FILE]:
            text += f"; {self.reasons[_NO_FILE]} not rendered yet"
        return text


def read_metadata(path: str | Path) -> dict[str, str] | None:
    """The usdsparkle:* attributes of an image file (None when it cannot be read)."""
    image = oiio.ImageInput.open(str(path))
    if image is None:
        oiio.geterror()  # clear OpenImageIO's error state
        return None
    try:
        return {a.name: str(a.value) for a in image.spec().extra_attribs
                if a.name.startswith("usdsparkle:")}
    finally:
        image.close()


def differences(existing: dict[str, str], wanted: dict[str, str]) -> list[str]:
    """What differs between an existing frame's metadata and what this run would write, as
    reasons: "other resolution (320x180, now 640x360)", "no usdsparkle metadata", ..."""
    if not existing:
        return ["no usdsparkle metadata"]
    reasons = [f"other {label}" for key, label in _ATTRIBUTES.items()
               if existing.get(key) != wanted[key]]
    try:
        old = json.loads(existing.get(_SETTINGS, ""))
    except ValueError:
        return reasons + ["unreadable render settings"]
    new = json.loads(wanted[_SETTINGS])
    for key in sorted(set(old) | set(new)):
        if old.get(key) != new.get(key):
            reasons.append(f"other {key} ({_show(old.get(key))}, now {_show(new.get(key))})")
    return reasons


def _show(value) -> str:
    if isinstance(value, list) and len(value) == 2 and all(isinstance(v, int) for v in value):
        return f"{value[0]}x{value[1]}"
    return "unset" if value is None else str(value)


def plan(frames: list[tuple[float, str]], wanted_metadata) -> ResumePlan:
    """Split (time, path) frames into those to keep and those to render; `wanted_metadata(t)`
    is the metadata this run writes for time t."""
    result = ResumePlan()
    for time, path in frames:
        if not Path(path).exists():
            result.todo.append((time, path))
            result.reasons[_NO_FILE] += 1
            continue
        existing = read_metadata(path)
        reasons = (["unreadable file"] if existing is None
                   else differences(existing, wanted_metadata(time)))
        if reasons:
            result.todo.append((time, path))
            result.reasons[", ".join(reasons)] += 1
        else:
            result.kept.append((time, path))
    return result
