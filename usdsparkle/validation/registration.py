"""Register the sparkle rules with USD's UsdValidation registry (for any UsdValidation tool).

USD imports `usdsparkle.validation` when a validation context first asks for one of the
validators that plugInfo.json declares; that import calls `register_validators()`. The
adapters turn our `Problem`s into `UsdValidation.ValidationError`s: the site names the prim or
attribute and the layer, and the message starts with the time code for time samples.

`usdsparkle validate` runs the same registered validators through a
`UsdValidation.ValidationContext`, as any other host does; inside `collecting()` the adapters
also keep each Problem under its error's key, so the CLI reports it with every field (time,
layer, severity) rather than re-parsing the error's text.
"""
from __future__ import annotations

import threading
from contextlib import contextmanager
from typing import Callable, Iterator

from pxr import Sdf, Tf, Usd, UsdValidation

from ..scene.usd_diagnostics import usd_error_text
from . import rules
from .problems import ERROR, WARNING, Problem
from .rules import RULES, Rule

_ERROR_TYPES = {ERROR: UsdValidation.ValidationErrorType.Error,
                WARNING: UsdValidation.ValidationErrorType.Warn}

_registered = False
_lock = threading.Lock()
_collector: dict | None = None  # error key -> [Problem, ...] while `collecting()`


def error_key(error: UsdValidation.ValidationError) -> tuple:
    """What identifies an error: its name, type, message and sites (path and layer)."""
    sites = []
    for site in error.GetSites():
        if site.IsProperty():
            path = str(site.GetProperty().GetPath())
        elif site.IsPrim():
            path = str(site.GetPrim().GetPath())
        else:
            path = ""
        layer = site.GetLayer()
        sites.append((path, layer.identifier if layer else ""))
    return (str(error.GetName()), str(error.GetType()), error.GetMessage(), tuple(sites))


class Collected:
    """The Problems the adapters made during `collecting()`, by error key."""

    def __init__(self, problems: dict):
        self._problems = problems

    def take(self, error: UsdValidation.ValidationError) -> Problem | None:
        """The Problem behind `error` (None for an error no adapter of ours made)."""
        found = self._problems.get(error_key(error))
        return found.pop() if found else None


@contextmanager
def collecting() -> Iterator[Collected]:
    """Keep the Problems behind the errors our validators return until the block ends."""
    global _collector
    with _lock:
        _collector = {}
        collected = Collected(_collector)
    try:
        yield collected
    finally:
        with _lock:
            _collector = None


def _issue(stage: Usd.Stage, problem: Problem, rule: Rule) -> UsdValidation.ValidationError:
    error = to_validation_error(stage, problem, rule.short_name)
    with _lock:
        if _collector is not None:
            _collector.setdefault(error_key(error), []).append(problem)
    return error


def run_rule(rule: Rule, target, time_range, where: str | None) -> list[Problem]:
    """The rule's Problems on `target`; a USD read failure or a crash inside the rule becomes
    a problem of that rule (or InternalError), not an exception in USD's validation thread."""
    try:
        return list(rule.function(target, time_range))
    except Tf.ErrorException as exc:
        return [Problem(rule.name, ERROR, f"could not be checked: USD failed to read the data "
                        f"({usd_error_text(exc)}). The file may be corrupt.", where)]
    except Exception as exc:  # noqa: BLE001 - one rule's crash must not end the run
        return [internal_error(rule.name, exc, where)]


INTERNAL_ERROR = "usdsparkle.validation:InternalError"


def internal_error(what: str, exc: BaseException, prim: str | None = None) -> Problem:
    """A crash inside usdsparkle's own checking, reported as a problem of the file (so the
    run goes on and the report is still written) instead of a traceback."""
    return Problem(INTERNAL_ERROR, ERROR,
                   f"internal error in {what}: {type(exc).__name__}: {exc}. This is a bug in "
                   f"usdsparkle, not necessarily in the file; the other rules still ran. "
                   f"Please report it with the file.", prim)


def to_validation_error(stage: Usd.Stage, problem: Problem, error_name: str
                        ) -> UsdValidation.ValidationError:
    """A UsdValidation error for `problem` on `stage`."""
    sites = []
    if problem.prim is not None:
        path = Sdf.Path(problem.prim)
        if problem.attribute:
            path = path.AppendProperty(problem.attribute)
        layer = Sdf.Layer.Find(problem.layer) if problem.layer else None
        sites.append(UsdValidation.ValidationErrorSite(stage, path, layer))
    when = "" if problem.time is None else f"at time {problem.time:g}: "
    error_type = _ERROR_TYPES.get(problem.severity, UsdValidation.ValidationErrorType.Info)
    return UsdValidation.ValidationError(error_name, error_type, sites, when + problem.message)


def _current(rule: Rule) -> Rule:
    """The catalogue's rule of that name now (a test may swap a rule's function)."""
    return next((r for r in rules.RULES if r.name == rule.name), rule)


def _adapter(rule: Rule) -> Callable:
    """The task function USD calls for `rule`: on a prim (a prim rule) or on the stage."""
    def validate(target, time_range: UsdValidation.ValidationTimeRange):
        prim = rule.kind == "prim"
        problems = run_rule(_current(rule), target, time_range,
                            str(target.GetPath()) if prim else None)
        return [_issue(target.GetStage() if prim else target, p, rule) for p in problems]
    validate.__doc__ = rule.doc
    return validate


def register_validators() -> None:
    """Register every rule's task function once per process."""
    global _registered
    if _registered:
        return
    registry = UsdValidation.ValidationRegistry()
    for rule in RULES:
        if rule.kind == "prim":
            registry.RegisterPluginPrimValidator(rule.name, _adapter(rule))
        else:
            registry.RegisterPluginStageValidator(rule.name, _adapter(rule))
    _registered = True
