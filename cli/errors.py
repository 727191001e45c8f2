"""User-facing errors with the documented exit codes (0 ok, 1 problems found, 2 bad usage or
unreadable input, 130 / 143 interrupted by SIGINT / SIGTERM). Commands raise these; click prints
the message without a traceback."""
from __future__ import annotations

import signal

import click

EXIT_OK = 0
EXIT_PROBLEMS = 1
EXIT_USAGE = 2


class InputError(click.ClickException):
    """Unreadable or unusable input (a file, prim, attribute or value): exit 2."""

    exit_code = EXIT_USAGE

    def format_message(self) -> str:
        return self.message


def checked(value, option: str, problem):
    """`value` when `problem(value)` finds nothing (or it is None), else a usage error naming
    `option` (e.g. light_cutoff_problem for --light-cutoff)."""
    message = None if value is None else problem(value)
    if message:
        raise InputError(f"{option} {value!r}: {message}")
    return value


def open_usd(file):
    """The stage of `file`, or an InputError naming it in USD's own words."""
    from pxr import Tf, Usd
    from usdsparkle.scene.usd_diagnostics import usd_error_text
    try:
        stage = Usd.Stage.Open(str(file))
    except Tf.ErrorException as exc:
        raise InputError(f"{file}: cannot open as USD: {usd_error_text(exc)}") from None
    if stage is None:
        raise InputError(f"{file}: cannot open as USD")
    return stage


class ProblemsFound(click.ClickException):
    """The command ran and found problems (validation errors, failed cases): exit 1."""

    exit_code = EXIT_PROBLEMS


class Interrupted(BaseException):
    """SIGINT or SIGTERM arrived: unwind (temporary files are removed, farm tasks cancelled)
    and exit 128 + the signal number, as shells report a process killed by it.

    A BaseException, not KeyboardInterrupt: click turns KeyboardInterrupt into "Aborted!" and
    exit 1, the code for "problems found"."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum
        self.exit_code = 128 + signum


def raise_on_termination_signals() -> None:
    """Make SIGINT and SIGTERM raise Interrupted in the main thread. Only the first signal
    raises: one that arrives while the first is unwinding (a second Ctrl-C, the SIGTERM a
    farm sends after SIGINT) is ignored, so the cleanup finishes."""
    state = {"raised": False}

    def handler(signum, _frame):
        if state["raised"]:
            return
        state["raised"] = True
        raise Interrupted(signum)

    signal.signal(signal.SIGINT, handler)
    signal.signal(signal.SIGTERM, handler)


def located_warning(message: str, file: str | None, time: float | None) -> str:
    """`FILE: message (at time T)`: a warning with its file and the time it was first seen
    (not repeated when the message names its time already)."""
    where = f"{file}: " if file else ""
    when = f" (at time {time:.12g})" if time is not None and " at time " not in message else ""
    return f"{where}{message}{when}"
