"""`usdsparkle view`: the interactive preview window (the `view` extra)."""
from __future__ import annotations

import json
from pathlib import Path

import click

from usdsparkle.framespec import time_code_problem

from .errors import InputError, ProblemsFound
from .outputs import ensure_parent
from .render import parse_resolution
from .render_checks import check_size

INSTALL_LINE = "pip install 'usdsparkle[view]'"


def require_viewer_extra(command: str) -> None:
    """A usage error when the viewer extra is not installed (`command` needs it)."""
    from usdsparkle.view.app import missing_extra

    missing = missing_extra()
    if missing:
        raise InputError(f"{command} needs the viewer extra ({missing}); install it with: "
                         f"{INSTALL_LINE}")


def read_script(script_path: str) -> list:
    """The checked steps of a --script file (view.script.parse_script), or a usage error."""
    from usdsparkle.view.script import ScriptError, parse_script

    try:
        text = Path(script_path).read_text()
    except OSError as exc:
        raise InputError(f"--script {script_path}: cannot read ({exc.strerror})") from None
    try:
        return parse_script(text, script_path)
    except ScriptError as exc:
        raise InputError(f"--script {script_path}: {exc}") from None


@click.command("view")
@click.argument("scene", type=click.Path(dir_okay=False))
@click.option("--camera", help="Camera prim path or name to look through first "
              "(default, as render: the camera named main_cam, else the framing camera).")
@click.option("--layer", "layer_arg", metavar="LAYER",
              help="Author edits into this sublayer of SCENE's layer stack (default: the root layer).")
@click.option("--resolution", default="960x540", show_default=True, help="Viewport WIDTHxHEIGHT.")
@click.option("--time", "time", type=float, default=None,
              help="Time code to open at (default: the stage's start time code).")
@click.option("--ssaa", type=click.IntRange(1, 8), default=4, show_default=True,
              help="K: a still view refines to K x K samples per pixel, the image "
                   "`usdsparkle render --ssaa K` writes.")
@click.option("--script", "script_path", type=click.Path(dir_okay=False),
              help="JSON list of steps to run instead of waiting for input (see docs/viewer.md).")
@click.option("--stats", "stats_path", type=click.Path(dir_okay=False),
              help="Write frame times, edit-to-frame times, uploads and peak memory as JSON.")
@click.option("--mkdir", is_flag=True, help="Create the folder of --stats when it does not exist.")
def view(scene: str, camera: str | None, layer_arg: str | None, resolution: str,
         time: float | None, ssaa: int, script_path: str | None, stats_path: str | None,
         mkdir: bool = False) -> None:
    """Open SCENE in a window: free camera, timeline, and a panel that edits its sparkle
    materials live and saves them to USD.

    Exit codes: 0 ok, 1 a script step failed (nothing saved by it), 2 bad usage, unreadable
    scene or script, or the `view` extra is not installed.
    """
    require_viewer_extra("usdsparkle view")
    width, height = parse_resolution(resolution)
    problem = None if time is None else time_code_problem(time)
    if problem:
        raise InputError(f"--time {time:g}: {problem}")
    if stats_path is not None:
        ensure_parent(stats_path, "--stats", mkdir)
    steps = None if script_path is None else read_script(script_path)

    from pxr import Usd

    from usdsparkle.render.context import GLUnavailable
    from usdsparkle.scene import SceneError, StageScene
    from usdsparkle.view.app import ViewerWindow
    from usdsparkle.view.script import StepError, check_steps, run_steps
    from usdsparkle.view.session import ViewerSession

    from .author import _edit_layer

    try:
        probe = StageScene(scene, camera=camera)  # the errors `render` gives, before a window opens
    except SceneError as exc:
        raise InputError(str(exc)) from None
    stage: Usd.Stage = probe.stage
    layer = _edit_layer(stage, Path(scene), layer_arg) if layer_arg else stage.GetRootLayer()
    try:
        window = ViewerWindow(width, height, title=f"usdsparkle view {scene}")
    except GLUnavailable as exc:
        raise ProblemsFound(str(exc)) from None
    except Exception as exc:  # GLFW raises its own types when no display can be opened
        raise InputError(f"cannot open a window: {exc} (is DISPLAY set? "
                         "headless: xvfb-run -a usdsparkle view ...)") from None
    try:
        # The still view's K x K target must fit the context, as render checks its own.
        check_size(window.ctx, width, height, ssaa, targets=4)
        session = ViewerSession(scene, camera=camera, layer=layer, resolution=(width, height),
                                time=time, ssaa=ssaa, stage=stage)
        window.attach(session)
        for message in session.messages:
            click.echo(message, err=True)
        shown = len(session.messages)
        if steps is None:
            window.run()
        else:
            try:
                check_steps(session, steps)
                run_steps(session, steps, present=window.present,
                          window_screenshot=window.window_screenshot)
            except StepError as exc:
                raise ProblemsFound(f"--script {script_path}: {exc}") from None
            finally:
                for message in session.messages[shown:]:  # what the steps had to say
                    click.echo(message, err=True)
        if stats_path is not None:
            from usdsparkle.atomic import atomic_path
            with atomic_path(stats_path) as tmp:
                tmp.write_text(json.dumps(session.stats_json(), indent=2) + "\n")
        session.close()
    finally:
        window.close()
