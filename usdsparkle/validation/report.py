"""Validation reports: usdchecker-like text, JSON for machines, JUnit XML for CI systems."""
from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from collections import Counter
from dataclasses import dataclass
from typing import Sequence

from .problems import ERROR, INFO, WARNING, Problem
from .runner import INTERNAL_ERROR, FileReport

SUCCESS = "success"
SUCCESS_WITH_WARNINGS = "success_with_warnings"
FAILED = "failed"


@dataclass(frozen=True)
class Summary:
    """Counts over all files and the verdict (warnings fail only with `strict`)."""

    files: int
    files_with_problems: int
    errors: int
    warnings: int
    infos: int
    by_rule: dict[str, dict[str, int]]  # rule -> severity -> count
    strict: bool

    @property
    def result(self) -> str:
        if self.errors or (self.strict and self.warnings):
            return FAILED
        return SUCCESS_WITH_WARNINGS if self.warnings else SUCCESS

    @property
    def failed(self) -> bool:
        return self.result == FAILED

    def line(self) -> str:
        """The closing line: "Success!", "Success with warnings..." or "Failed!" and counts."""
        counts = (f"{self.errors} error(s), {self.warnings} warning(s) in "
                  f"{self.files_with_problems} of {self.files} file(s)")
        if self.result == FAILED:
            strict = " (--strict: warnings fail)" if self.strict and not self.errors else ""
            return f"Failed! {counts}{strict}."
        if self.result == SUCCESS_WITH_WARNINGS:
            return f"Success with warnings... {counts}."
        return f"Success! {self.files} file(s) validated."

    def info_note(self) -> str:
        """Text output leaves out info notes; this line says how many there are."""
        return (f"({self.infos} info note(s) not shown: use --format json or junit to see them)"
                if self.infos else "")

    def to_dict(self) -> dict:
        return {"files": self.files, "files_with_problems": self.files_with_problems,
                "errors": self.errors, "warnings": self.warnings, "infos": self.infos,
                "by_rule": dict(sorted(self.by_rule.items())), "strict": self.strict,
                "result": self.result}


def summarize(reports: Sequence[FileReport], strict: bool) -> Summary:
    problems = [p for r in reports for p in r.problems]
    return Summary(
        files=len(reports),
        files_with_problems=sum(1 for r in reports
                                if any(p.severity in (ERROR, WARNING) for p in r.problems)),
        errors=sum(1 for p in problems if p.severity == ERROR),
        warnings=sum(1 for p in problems if p.severity == WARNING),
        infos=sum(1 for p in problems if p.severity == INFO),
        by_rule=_count_by_rule(problems),
        strict=strict)


def _count_by_rule(problems: Sequence[Problem]) -> dict[str, dict[str, int]]:
    counts = Counter((p.rule, p.severity) for p in problems)
    by_rule: dict[str, dict[str, int]] = {}
    for (rule, severity), n in sorted(counts.items()):
        by_rule.setdefault(rule, {})[severity] = n
    return by_rule


def problem_line(path: str, problem: Problem) -> str:
    """`FILE: Error: <prim.attr> at time T: message [rule] (authored in LAYER)`."""
    parts = [f"{path}: {problem.severity.capitalize()}:"]
    if problem.where:
        parts.append(problem.where)
    if problem.time is not None:
        parts.append(f"at time {problem.time:g}:")
    elif problem.where:
        parts[-1] += ":"
    parts.append(problem.message)
    parts.append(f"[{problem.rule}]")
    line = " ".join(parts)
    if problem.layer and not _same_file(problem.layer, path):
        line += f" (authored in {problem.layer})"
    return line


def _same_file(layer: str, path: str) -> bool:
    from pathlib import Path
    try:
        return Path(layer).resolve() == Path(path).resolve()
    except (OSError, ValueError):
        return False


def format_text(reports: Sequence[FileReport], summary: Summary) -> str:
    """Errors and warnings, one per line, then the verdict (infos only counted)."""
    lines = [problem_line(r.path, p) for r in reports for p in r.problems if p.severity != INFO]
    if summary.info_note():
        lines.append(summary.info_note())
    ignored = sum(r.ignored for r in reports)
    if ignored:
        lines.append(f"({ignored} problem(s) ignored by --ignore or --config)")
    lines.append(summary.line())
    return "\n".join(lines) + "\n"


def format_json(reports: Sequence[FileReport], summary: Summary) -> str:
    data = {
        "files": [{"path": r.path,
                   "problems": [{"rule": p.rule, "severity": p.severity, "prim": p.prim,
                                 "attribute": p.attribute, "time": p.time, "layer": p.layer,
                                 "message": p.message} for p in r.problems]}
                  for r in reports],
        "summary": summary.to_dict(),
    }
    return json.dumps(data, indent=2) + "\n"


def format_junit(reports: Sequence[FileReport], summary: Summary) -> str:
    """One testsuite per file, one testcase per (file, rule).

    Errors are <failure>s. Warnings are failures with --strict; otherwise the testcase passes
    and lists them in <system-out>, which CI systems show beside the passed test. Infos go to
    <system-out> too.
    """
    root = ET.Element("testsuites", name="usdsparkle validate")
    for report in reports:
        suite = ET.SubElement(root, "testsuite", name=report.path, file=report.path,
                              time=f"{report.seconds:.3f}")
        classname = junit_classname(report.path)
        by_rule: dict[str, list[Problem]] = {rule: [] for rule in report.rules}
        for problem in report.problems:
            by_rule.setdefault(problem.rule, []).append(problem)
        failures = internal = 0
        for rule, problems in by_rule.items():
            case = ET.SubElement(suite, "testcase", classname=classname, name=rule,
                                 file=report.path)
            failing = [p for p in problems if p.severity == ERROR
                       or (summary.strict and p.severity == WARNING)]
            passing = [p for p in problems if p not in failing]
            if rule == INTERNAL_ERROR and failing:
                internal += 1  # a crash of the checker: a JUnit <error>, not an asset failure
                element = ET.SubElement(case, "error", type="internal",
                                        message=failing[0].message[:200])
                element.text = "\n".join(problem_line(report.path, p) for p in failing)
            elif failing:
                failures += 1
                errors = sum(1 for p in failing if p.severity == ERROR)
                kind = "error" if errors else "warning"
                first = failing[0].message
                first = first if len(first) <= 200 else first[:197] + "..."
                failure = ET.SubElement(case, "failure", type=kind,
                                        message=f"{len(failing)} problem(s); first: {first}")
                failure.text = "\n".join(problem_line(report.path, p) for p in failing)
            if passing:
                out = ET.SubElement(case, "system-out")
                out.text = "\n".join(problem_line(report.path, p) for p in passing)
        suite.set("tests", str(len(by_rule)))
        suite.set("failures", str(failures))
        suite.set("errors", str(internal))
    for key in ("tests", "failures", "errors"):
        root.set(key, str(sum(int(suite.get(key)) for suite in root)))
    root.set("time", f"{sum(r.seconds for r in reports):.3f}")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def junit_classname(path: str) -> str:
    """A dotted class name for a file, as CI systems group JUnit cases by package and class:
    `assets/cars/paint.usda` -> `assets.cars.paint_usda` (folders are packages, the file is the
    class; dots inside names become underscores)."""
    from pathlib import PurePath
    parts = [p for p in PurePath(path).parts if p not in ("/", ".", "..")]
    clean = [re.sub(r"[^A-Za-z0-9_-]", "_", p) for p in parts]
    return ".".join(clean) or "usd"


FORMATTERS = {"text": format_text, "json": format_json, "junit": format_junit}
