"""`usdsparkle view --script FILE`: a JSON list of steps run against a ViewerSession through
the same methods the window's widgets and keys call.

Each step is an object with one key:
  {"wait": N}          draw N frames
  {"set": {"material": PATH, "input": NAME, "value": V}}
  {"time": T}          go to time code T
  {"orbit": [DX, DY]}  tumble by DX degrees about the up axis, DY about the camera's right axis
  {"dolly": F}         multiply the distance to the centre of interest by F (< 1: closer)
  {"undo": 1} / {"redo": 1}
  {"save": true}       write the edit layer (atomically, as `usdsparkle author` does)
  {"converge": true}   draw until the K x K image is complete
  {"screenshot": PATH} write the viewport (no UI) as EXR or PNG, as `usdsparkle render` does
  {"window_screenshot": PATH}  write the whole window, panel included, as an sRGB PNG
  {"quit": true}       stop here

`parse_script` checks the form of every step first (ScriptError: exit 2, with the step's index);
`check_steps` then checks every `set` against the stage (unknown material or input, invalid
value: StepError, exit 1) before anything runs, so a failing script saves nothing.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Callable

from ..render.imagefile import IMAGE_EXTENSIONS
from .session import EditError, ViewerSession

STEP_KINDS = ("wait", "set", "time", "orbit", "dolly", "undo", "redo", "save", "converge",
              "screenshot", "window_screenshot", "quit")


class ScriptError(ValueError):
    """The script is not a valid list of steps (exit 2)."""


class StepError(RuntimeError):
    """A well-formed step that cannot be carried out on this stage (exit 1)."""


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _check_step(index: int, step: Any) -> tuple[str, Any]:
    where = f"step {index}"
    if not isinstance(step, dict) or len(step) != 1:
        raise ScriptError(f"{where}: expected an object with exactly one key, one of "
                          f"{', '.join(STEP_KINDS)}; got {json.dumps(step)[:80]}")
    (kind, arg), = step.items()
    if kind not in STEP_KINDS:
        raise ScriptError(f"{where}: unknown step {kind!r}; expected one of {', '.join(STEP_KINDS)}")
    bad = None
    if kind == "wait" and not (isinstance(arg, int) and not isinstance(arg, bool) and arg >= 0):
        bad = "a frame count (integer >= 0)"
    elif kind == "time" and not _number(arg):
        bad = "a time code (number)"
    elif kind == "orbit" and not (isinstance(arg, list) and len(arg) == 2
                                  and all(_number(a) for a in arg)):
        bad = "[DEGREES_X, DEGREES_Y]"
    elif kind == "dolly" and not (_number(arg) and arg > 0):
        bad = "a positive factor"
    elif kind in ("undo", "redo") and not (isinstance(arg, int) and not isinstance(arg, bool)
                                           and arg >= 1):
        bad = "a count (integer >= 1)"
    elif kind in ("save", "converge", "quit") and arg is not True:
        bad = "true"
    elif kind == "screenshot" and not (isinstance(arg, str)
                                       and Path(arg).suffix.lower() in IMAGE_EXTENSIONS):
        bad = "an image path ending in " + " or ".join(IMAGE_EXTENSIONS)
    elif kind == "set":
        if not (isinstance(arg, dict) and set(arg) == {"material", "input", "value"}
                and isinstance(arg["material"], str) and isinstance(arg["input"], str)):
            bad = 'an object {"material": PATH, "input": NAME, "value": V}'
    elif kind == "window_screenshot" and not (isinstance(arg, str)
                                              and Path(arg).suffix.lower() == ".png"):
        bad = "a .png path"
    if bad:
        raise ScriptError(f"{where} ({kind}): expected {bad}, got {json.dumps(arg)[:80]}")
    return kind, arg


def parse_script(text: str, source: str = "script") -> list[tuple[str, Any]]:
    """The steps of a script file's text, or ScriptError naming the step that is wrong."""
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ScriptError(f"{source}: not JSON ({exc})") from None
    if not isinstance(data, list):
        raise ScriptError(f"{source}: expected a JSON list of steps, got a {type(data).__name__}")
    return [_check_step(i, step) for i, step in enumerate(data)]


def check_steps(session: ViewerSession, steps: list[tuple[str, Any]]) -> None:
    """Check every `set` against the stage, and that each undo and redo has an edit to act
    on, before anything runs (StepError: exit 1)."""
    undoable, redoable = len(session.undo_stack), len(session.redo_stack)
    for index, (kind, arg) in enumerate(steps):
        if kind == "set":
            try:
                session.check_edit(arg["material"], arg["input"], arg["value"])
            except EditError as exc:
                raise StepError(f"step {index} (set): {exc}") from None
            undoable, redoable = undoable + 1, 0
        elif kind in ("undo", "redo"):
            have = undoable if kind == "undo" else redoable
            if arg > have:
                raise StepError(f"step {index} ({kind}): {arg} to {kind} but only {have} "
                                f"edit{'s' if have != 1 else ''} to {kind} at that point")
            undoable, redoable = ((undoable - arg, redoable + arg) if kind == "undo"
                                  else (undoable + arg, redoable - arg))


def run_steps(session: ViewerSession, steps: list[tuple[str, Any]],
              present: Callable[[], None] | None = None,
              window_screenshot: Callable[[str], None] | None = None) -> None:
    """Run the steps. `present` is called after each drawn frame (the window shows it);
    `window_screenshot(path)` writes the window (needed by that step)."""
    def frame():
        session.poll_files()  # the live link works in scripted sessions too
        session.draw()
        if present is not None:
            present()

    for index, (kind, arg) in enumerate(steps):
        try:
            if kind == "wait":
                for _ in range(arg):
                    frame()
            elif kind == "set":
                session.set_input(arg["material"], arg["input"], arg["value"])
                frame()
            elif kind == "time":
                session.set_time(arg)
            elif kind == "orbit":
                session.orbit(*arg)
            elif kind == "dolly":
                session.dolly(arg)
            elif kind in ("undo", "redo"):
                for _ in range(arg):
                    if (session.undo() if kind == "undo" else session.redo()) is None:
                        raise StepError(f"step {index} ({kind}): nothing to {kind}")
            elif kind == "save":
                if not session.save():
                    session.messages.append(f"step {index} (save): nothing to save, "
                                            f"{session.layer.realPath} left as it is")
            elif kind == "converge":
                while not session.converged:
                    frame()
            elif kind == "screenshot":
                session.screenshot(arg)
            elif kind == "window_screenshot":
                if window_screenshot is None:
                    raise StepError(f"step {index} ({kind}): no window to capture")
                if present is not None:
                    present()
                window_screenshot(arg)
            elif kind == "quit":
                return
        except (EditError, OSError) as exc:
            raise StepError(f"step {index} ({kind}): {exc}") from None
