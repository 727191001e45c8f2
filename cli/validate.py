"""`usdsparkle validate`: check USD assets for sparkle and USD problems, for CI and pre-commit."""
from __future__ import annotations

from pathlib import Path

import click

from usdsparkle.atomic import atomic_path
from usdsparkle.validation.report import FORMATTERS, summarize
from usdsparkle.validation.rules import READABLE_LAYER, READABLE_LAYER_DOC, RULES
from usdsparkle.validation.ignores import IgnoreConfigError, load_ignores
from usdsparkle.validation.runner import (HOST_LIMIT, INTERNAL_ERROR, USD_EXTENSIONS,
                                          collect_files, rule_names, validate_file)
from usdsparkle.validation.usd_rules import usd_validator_docs

from .errors import EXIT_OK, EXIT_PROBLEMS, InputError
from .outputs import ensure_parent


def _dump_rules() -> str:
    rows = [(READABLE_LAYER, READABLE_LAYER_DOC)] + [(r.name, r.doc) for r in RULES]
    rows += usd_validator_docs()
    return "".join(f"{name}\n    {' '.join(doc.split())}\n" for name, doc in rows)


def _write(text: str, output: Path | None) -> None:
    if output is None:
        click.echo(text, nl=False)
        return
    try:
        with atomic_path(output) as tmp:
            tmp.write_text(text, encoding="utf-8")
    except OSError as exc:
        raise InputError(f"-o {output}: cannot write the report ({exc.strerror or exc})") from None


@click.command("validate")
@click.argument("paths", nargs=-1, type=click.Path(path_type=Path))
@click.option("--format", "fmt", type=click.Choice(sorted(FORMATTERS)), default="text",
              show_default=True, help="Report format: text (like usdchecker), json, junit (XML).")
@click.option("-o", "--output", type=click.Path(dir_okay=False, path_type=Path),
              help="Write the report to this file (atomically) instead of stdout.")
@click.option("--strict", is_flag=True, help="Warnings fail too (exit 1).")
@click.option("--dump-rules", is_flag=True, help="List the rules (name and doc) and exit.")
@click.option("--variants/--no-variants", default=True, show_default=True,
              help="Also check every unselected variant of every variant set (as usdchecker).")
@click.option("--ignore", "ignore_rules", multiple=True, metavar="RULE",
              help="Skip this rule's problems (full or short name; repeatable).")
@click.option("--config", type=click.Path(dir_okay=False, path_type=Path),
              help="TOML file of rule ignores: ignore = [...] and [[ignore_in]] files/rules.")
@click.option("--mkdir", is_flag=True, help="Create the folder of -o when it does not exist.")
@click.pass_context
def validate(ctx: click.Context, paths: tuple[Path, ...], fmt: str, output: Path | None,
             strict: bool, dump_rules: bool, variants: bool, ignore_rules: tuple[str, ...],
             config: Path | None, mkdir: bool) -> None:
    """Validate USD files (directories are walked for .usd, .usda, .usdc, .usdz).

    Runs the sparkle rules (value ranges at every time sample, types, flake size, materials
    bound to nothing, unshadeable gprims, stage units) and USD's own validators (composition,
    stage metadata, schema types, material bindings, missing dependencies). Every problem is
    reported with file, prim, attribute, time, layer and rule.

    Exit codes: 0 no problems or warnings only, 1 problems found (warnings too with --strict;
    an unreadable file is a problem), 2 bad usage (an unknown --ignore rule, a bad --config,
    a missing -o folder without --mkdir).
    """
    if dump_rules:
        click.echo(_dump_rules(), nl=False)
        ctx.exit(EXIT_OK)
    if not paths:
        raise click.UsageError("give at least one USD file or directory to validate")
    try:
        ignores = load_ignores(config, ignore_rules)
    except IgnoreConfigError as exc:
        raise InputError(f"--config {exc}") from None
    unknown = ignores.unknown(rule_names() + [INTERNAL_ERROR, HOST_LIMIT])
    if unknown:
        raise InputError(f"--ignore: unknown rule(s) {', '.join(unknown)} (see --dump-rules)")
    if output is not None:
        ensure_parent(output, "-o", mkdir)
    files, empty_dirs = collect_files(paths)
    if not files:
        raise InputError("no USD files (" + ", ".join(USD_EXTENSIONS) + ") found in "
                         + ", ".join(str(d) for d in empty_dirs))
    reports = [validate_file(f, variants) for f in files]
    for message in dict.fromkeys(m for r in reports for m in r.usd_warnings):
        click.echo(f"warning: USD: {message}", err=True)
    for report in reports:
        kept = [p for p in report.problems if not ignores.ignored(report.path, p)]
        report.ignored = len(report.problems) - len(kept)
        report.problems = kept
    summary = summarize(reports, strict)
    _write(FORMATTERS[fmt](reports, summary), output)
    if output is not None:
        click.echo(summary.line())
    ctx.exit(EXIT_PROBLEMS if summary.failed else EXIT_OK)
