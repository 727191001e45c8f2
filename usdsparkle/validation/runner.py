"""Validate USD files: find them, open each safely, run USD's and our rules, collect problems.

One file that cannot be opened (missing, not USD, truncated) becomes a problem of that file;
the other files are still validated. Composition problems (dangling references, payloads,
sublayers) come from USD's composition validator and are reported against the file.
"""
from __future__ import annotations

import contextlib
import dataclasses
import os
import re
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

from pxr import Sdf, Tf, Usd, UsdValidation, Work

from ..scene.usd_diagnostics import usd_error_text
from .opinions import full_time_range
from .problems import ERROR, INFO, WARNING, Problem
from .registration import INTERNAL_ERROR, collecting, internal_error, register_validators
from .rules import READABLE_LAYER, RULES
from .usd_rules import to_problem, usd_validators

USD_EXTENSIONS = (".usd", ".usda", ".usdc", ".usdz")


@dataclass
class FileReport:
    """The problems of one validated file and the rules that ran on it."""

    path: str
    problems: list[Problem] = field(default_factory=list)
    rules: list[str] = field(default_factory=list)
    seconds: float = 0.0  # wall time spent validating the file (JUnit's time attribute)
    ignored: int = 0  # problems left out by --ignore / the config file
    # USD's own warnings while the file was opened and checked that no problem above repeats
    # (scene/usd_diagnostics.py); the CLI prints them once each
    usd_warnings: list[str] = field(default_factory=list)


def collect_files(paths: Sequence[Path]) -> tuple[list[Path], list[Path]]:
    """(files to validate, directories that hold no USD file).

    Directories are walked (hidden folders skipped, symlinked folders not followed) for files
    with a USD extension; other paths are taken as given, missing ones included, so that they
    are reported.
    """
    files: list[Path] = []
    empty_dirs: list[Path] = []
    seen: set[Path] = set()

    def add(path: Path) -> None:
        key = path.resolve()
        if key not in seen:
            seen.add(key)
            files.append(path)

    for path in paths:
        if not path.is_dir():
            add(path)
            continue
        found = []
        for root, dirs, names in os.walk(path):
            dirs[:] = sorted(d for d in dirs if not d.startswith("."))
            found.extend(Path(root) / n for n in sorted(names)
                         if Path(n).suffix.lower() in USD_EXTENSIONS and not n.startswith("."))
        if not found:
            empty_dirs.append(path)
        for f in found:
            add(f)
    return files, empty_dirs


def open_stage(path: Path) -> tuple[Usd.Stage | None, Problem | None]:
    """The stage of `path`, or a ReadableLayer problem saying why it cannot be opened."""
    if not path.exists():
        return None, Problem(READABLE_LAYER, ERROR, f"{path}: no such file.")
    if not path.is_file():
        return None, Problem(READABLE_LAYER, ERROR, f"{path}: not a file.")
    why = None
    try:
        stage = Usd.Stage.Open(str(path.resolve()))
    except Tf.ErrorException as exc:
        stage, why = None, usd_error_text(exc)
    if stage is None:
        return None, Problem(READABLE_LAYER, ERROR,
                             f"{path} cannot be opened as USD ({why or 'unknown format'}): "
                             "it is not a USD file, is truncated or corrupt. Fix or replace "
                             "the file.", layer=str(path))
    # .mtlx references compose in memory (session layer), so USD's own validators see the
    # materials they give and the bindings to them (usdsparkle/mtlx/compose.py).
    from ..mtlx.compose import compose_mtlx_references
    compose_mtlx_references(stage)
    return stage, None


def _contexts() -> dict[str, UsdValidation.ValidationContext]:
    """Validation contexts of our registered validators: all of them, the prim ones, the
    stage ones (the same validators any other UsdValidation host gets by name)."""
    global _CONTEXTS
    if _CONTEXTS is None:
        register_validators()
        registry = UsdValidation.ValidationRegistry()

        def context(rules):
            validators = registry.GetOrLoadValidatorsByName([rule.name for rule in rules])
            found = {v.GetMetadata().name for v in validators}
            missing = [rule.name for rule in rules if rule.name not in found]
            if missing:  # a rule plugInfo.json does not declare would silently not run
                raise RuntimeError(f"validators not registered with USD: {missing} (declare "
                                   "them in usdsparkle/validation/plugInfo.json)")
            return UsdValidation.ValidationContext(validators)
        _CONTEXTS = {"all": context(RULES),
                     "prim": context([r for r in RULES if r.kind == "prim"]),
                     "stage": context([r for r in RULES if r.kind == "stage"])}
    return _CONTEXTS


_CONTEXTS: dict | None = None


def sparkle_problems(stage: Usd.Stage,
                     time_range: UsdValidation.ValidationTimeRange | None = None,
                     root: Usd.Prim | None = None) -> list[Problem]:
    """Every problem our rules find on `stage` (prims inside instances included), run through
    `UsdValidation.ValidationContext` as usdchecker runs its validators; with `root`, the
    prim rules run on its subtree only (the stage rules still see the stage)."""
    time_range = time_range or full_time_range()
    predicate = Usd.TraverseInstanceProxies(Usd.PrimDefaultPredicate)
    contexts = _contexts()
    with collecting() as collected, _one_thread():
        if root is None:
            errors = list(contexts["all"].Validate(stage, predicate, time_range))
        else:
            errors = (list(contexts["prim"].Validate(list(Usd.PrimRange(root, predicate)),
                                                     time_range))
                      + list(contexts["stage"].Validate(stage, predicate, time_range)))
        problems = [collected.take(error) or to_problem(stage, error) for error in errors
                    if not error.HasNoError()]
    # which instance of a prototype is named must not depend on the order the errors came in
    return _merge_instances(stage, sorted(problems, key=_sort_key))


@contextlib.contextmanager
def _one_thread():
    """Run the validation context's tasks on this thread: our validators are Python (the GIL
    serialises them anyway) and share process state a worker thread must not contend for
    (RenderReadiness opens the stage through the loader, which captures USD's stderr under
    a lock that validate_file already holds)."""
    previous = Work.GetConcurrencyLimit()
    Work.SetConcurrencyLimit(1)
    try:
        yield
    finally:
        Work.SetConcurrencyLimit(previous)


def _merge_instances(stage: Usd.Stage, problems: list[Problem]) -> list[Problem]:
    """One problem per prototype prim instead of one per instance, with the count of the others."""
    kept: dict[tuple, int] = {}
    extra: dict[int, int] = {}
    merged: list[Problem] = []
    for problem in problems:
        prim = (stage.GetPrimAtPath(problem.prim)
                if problem.prim and bool(Sdf.Path.IsValidPathString(problem.prim)) else None)
        if prim is None or not prim or not prim.IsInstanceProxy():
            merged.append(problem)
            continue
        key = (problem.rule, str(prim.GetPrimInPrototype().GetPath()), problem.attribute,
               problem.time, problem.severity)
        if key in kept:
            extra[kept[key]] = extra.get(kept[key], 0) + 1
            continue
        kept[key] = len(merged)
        merged.append(problem)
    for index, count in extra.items():
        merged[index] = dataclasses.replace(
            merged[index], message=merged[index].message
            + f" The same problem is in {count} more instance(s) of this prototype.")
    return merged


def usd_problems(stage: Usd.Stage) -> list[Problem]:
    """Problems of USD's own chosen validators on `stage`."""
    try:
        errors = UsdValidation.ValidationContext(usd_validators()).Validate(stage)
    except Tf.ErrorException as exc:
        return [Problem(READABLE_LAYER, ERROR, f"USD validation stopped: {usd_error_text(exc)}. "
                        "The file may be corrupt.")]
    return [to_problem(stage, error) for error in errors if not error.HasNoError()]


def rule_names() -> list[str]:
    """Every rule a readable file is checked against, ours first."""
    from .usd_rules import USD_VALIDATORS
    registry = UsdValidation.ValidationRegistry()
    return ([READABLE_LAYER] + [rule.name for rule in RULES]
            + [name for name in USD_VALIDATORS if registry.HasValidator(name)])


_RANK = {ERROR: 0, WARNING: 1, INFO: 2}

HOST_LIMIT = "usdsparkle.validation:HostLimit"
_MTLX_ARC = re.compile(r"@([^@]+\.mtlx)@ for (?:reference|payload) introduced by @[^@]+@<([^>]+)>")
_TARGET = re.compile(r"targets an invalid material <([^>]+)>")


def _host_limits(problems: list[Problem]) -> list[Problem]:
    """Problems caused by what this USD build lacks, not by the asset: usd-core has no UsdMtlx
    file-format plugin, so each `.mtlx` reference fails to compose and bindings to the
    materials it would bring are dangling. They become one info line per file saying so."""
    from .usd_rules import _has_materialx
    if _has_materialx():
        return problems
    arcs: dict[str, set[str]] = {}  # prim holding the arcs -> the .mtlx files
    for p in problems:
        m = _MTLX_ARC.search(p.message)
        if m and "Cannot determine file format" in p.message:
            arcs.setdefault(m.group(2), set()).add(m.group(1))
    if not arcs:
        return problems

    def caused(p: Problem) -> bool:
        if p.rule == "usdValidation:CompositionErrorTest":
            m = _MTLX_ARC.search(p.message)
            return bool(m) and m.group(2) in arcs
        m = _TARGET.search(p.message)
        return bool(m) and any(m.group(1) == a or m.group(1).startswith(a + "/") for a in arcs)

    kept = [p for p in problems if not caused(p)]
    hidden = len(problems) - len(kept)
    files = sorted(set().union(*arcs.values()))
    note = Problem(HOST_LIMIT, INFO,
                   f"this host's USD (usd-core) has no MaterialX file-format plugin (UsdMtlx), "
                   f"so {len(files)} .mtlx reference(s) cannot be composed here "
                   f"({', '.join(Path(f).name for f in files[:3])}"
                   f"{', ...' if len(files) > 3 else ''}); {hidden} composition and binding "
                   f"error(s) that follow from it are not reported as asset problems.")
    return kept + [note]


def _drop_repeated_render_findings(problems: list[Problem]) -> list[Problem]:
    """A RenderReadiness finding on a sparkle input that the sparkle input rules already report
    (in the same words, with what render does) at the same or a higher severity says nothing
    new: keep the input rule's problem."""
    from .render_rules import RENDER_READINESS
    from .sparkle_rules import INPUT_RANGE, UNKNOWN_INPUT
    # Rules whose messages already carry the renderer's words (and say what render does).
    others = [p for p in problems if p.rule in (INPUT_RANGE, UNKNOWN_INPUT)]
    kept = [p for p in problems if p.rule != RENDER_READINESS]
    for p in problems:
        if p.rule != RENDER_READINESS:
            continue
        covered = any(o.prim == p.prim and (o.attribute == p.attribute or p.attribute is None)
                      and _RANK[o.severity] <= _RANK[p.severity] for o in others
                      if p.prim is not None)
        if not covered:
            kept.append(p)
    return kept


def _sort_key(problem: Problem) -> tuple:
    return (problem.prim or "", problem.attribute or "",
            -1e300 if problem.time is None else problem.time, _RANK[problem.severity],
            problem.rule)


def validate_file(path: Path, variants: bool = True) -> FileReport:
    """Validate one file: every problem found, each with its layer (root layer by default).
    A crash outside the rules becomes an InternalError problem of this file."""
    from ..scene.usd_diagnostics import usd_warnings_captured
    started = time.perf_counter()
    with usd_warnings_captured() as usd_said:
        try:
            report = _validate_file(path, variants)
        except Exception as exc:  # noqa: BLE001 - the other files are still validated
            report = FileReport(str(path), [internal_error("validate", exc)], [INTERNAL_ERROR])
    report.usd_warnings = [m for m in usd_said if not _reported(m, report.problems)]
    report.seconds = time.perf_counter() - started
    return report


def _reported(message: str, problems: list[Problem]) -> bool:
    """Whether a USD warning says nothing the report does not: a .mtlx arc this USD cannot
    compose (the HostLimit note), or a warning a problem already carries."""
    core = message.split(" (instantiating stage", 1)[0].split(" -- ", 1)[0].rstrip(".")
    if ".mtlx@" in core:
        return True
    if core.startswith("In <") and ">: " in core:
        core = core.split(">: ", 1)[1]
    if any(core in p.message for p in problems):
        return True
    # A file USD could not resolve or open, or took for a prim path (UsdUtils' dependency
    # warnings, a validator's site): reported when a problem names that file.
    named = re.findall(r"@([^@]+)@", core) or re.findall(r"<([^<>]+)>", core)
    first = Path(named[0]).name if named else ""
    return bool(first) and "." in first and any(first in p.message for p in problems)


def _validate_file(path: Path, variants: bool) -> FileReport:
    report = FileReport(str(path))
    stage, unreadable = open_stage(path)
    if stage is None:
        report.problems.append(unreadable)
        report.rules = [READABLE_LAYER]
        return report
    root = stage.GetRootLayer().identifier
    problems = _host_limits(_drop_repeated_render_findings(usd_problems(stage)
                                                           + sparkle_problems(stage)))
    if variants:
        problems += variant_problems(stage, problems)
    report.problems = sorted((p.with_layer_default(root) for p in problems), key=_sort_key)
    report.rules = rule_names()
    return report


def validate_paths(paths: Sequence[Path], variants: bool = True) -> list[FileReport]:
    """Validate every USD file found under `paths` (see `collect_files`)."""
    files, _ = collect_files(paths)
    return [validate_file(f, variants) for f in files]


# Variant selections visited per file beyond the authored ones: each one re-runs our rules
# (the prim rules on the variant set's prim and below, the stage rules and RenderReadiness on
# the stage), about what validating the file once costs. usd-wg's Teapot/DrawModes.usd has
# 255 unselected variants; beyond this many an info note says what was left out.
MAX_VARIANT_VISITS = 8


def _problem_key(problem: Problem) -> tuple:
    return (problem.rule, problem.prim, problem.attribute, problem.time, problem.message)


def variant_problems(stage: Usd.Stage, known: list[Problem]) -> list[Problem]:
    """Problems that appear only when another variant is selected, as usdchecker's
    ComplianceChecker visits every variant of every variant set: each unselected variant is
    selected in turn (in the session layer, one variant set at a time, the others as
    authored), our rules run again, and each new problem says which selection shows it.
    At most MAX_VARIANT_VISITS selections; an info note says when more were left out."""
    seen = {_problem_key(p) for p in known}
    found: list[Problem] = []
    visits = 0
    session = stage.GetSessionLayer()
    paths = [p.GetPath() for p in stage.Traverse(Usd.PrimDefaultPredicate)
             if p.HasVariantSets()]
    for path in paths:
        prim = stage.GetPrimAtPath(path)  # handles expire when a selection recomposes
        if not prim or not prim.HasVariantSets():
            continue
        sets = prim.GetVariantSets()
        for set_name in sets.GetNames():
            vset = sets.GetVariantSet(set_name)
            current = vset.GetVariantSelection()
            for name in vset.GetVariantNames():
                if name == current:
                    continue
                if visits >= MAX_VARIANT_VISITS:
                    return found + [Problem(
                        "usdsparkle.validation:Variants", INFO,
                        f"only {MAX_VARIANT_VISITS} variant selections were checked; "
                        f"{prim.GetPath()} {{{set_name}={name}}} and later ones were not.")]
                visits += 1
                with Usd.EditContext(stage, session):
                    vset.SetVariantSelection(name)
                try:
                    problems = _drop_repeated_render_findings(
                        sparkle_problems(stage, root=stage.GetPrimAtPath(path)))
                finally:
                    with Usd.EditContext(stage, session):
                        vset.ClearVariantSelection()
                where = (f" (only with variant {set_name}={name} selected on "
                         f"{prim.GetPath()}; the file selects {current or 'none'})")
                for problem in problems:
                    key = _problem_key(problem)
                    if key in seen:
                        continue
                    seen.add(key)
                    found.append(dataclasses.replace(problem, message=problem.message + where))
    return found
