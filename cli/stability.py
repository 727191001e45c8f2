"""`usdsparkle stability`: the stiff and extreme cases, on both backends, for a material."""
from __future__ import annotations

import json
from pathlib import Path

import click

from usdsparkle.core import methods as registry
from usdsparkle.core.params import METHODS, QUALITIES, SparkleParams

from .errors import InputError, ProblemsFound, open_usd
from .outputs import ensure_parent


def _materials(spec: str) -> list[tuple[str, SparkleParams]]:
    """(label, params) for FILE:PRIM, or for every sparkle material of FILE."""
    from pxr import Usd

    from usdsparkle.material import SparkleParamError, has_sparkle, read_sparkle_params

    file, sep, rest = spec.partition(":/")
    prim_path = "/" + rest if sep else ""
    if not Path(file).is_file():
        raise InputError(f"--material {spec}: no such file {file}")
    stage = open_usd(file)
    if prim_path:
        prim = stage.GetPrimAtPath(prim_path)
        if not prim:
            raise InputError(f"{file}: no prim {prim_path}")
        if not has_sparkle(prim):
            raise InputError(f"{file}: {prim_path} has no SparkleMaterialAPI")
        prims = [prim]
    else:
        prims = [p for p in stage.Traverse() if has_sparkle(p)]
        if not prims:
            raise InputError(f"{file}: no prim with SparkleMaterialAPI")
    time = stage.GetStartTimeCode() if stage.HasAuthoredTimeCodeRange() else Usd.TimeCode.Default()
    out = []
    for prim in prims:
        try:
            out.append((f"{file}:{prim.GetPath()}", read_sparkle_params(prim, time)))
        except SparkleParamError as exc:
            raise InputError(str(exc)) from None
    return out


@click.command("stability")
@click.option("--material", "materials", multiple=True, metavar="FILE[:PRIM]",
              help="Use this material's params (every sparkle material of FILE without :PRIM); "
                   "repeatable. Default: the paper's defaults.")
@click.option("--json", "json_path", type=click.Path(dir_okay=False),
              help="Also write the results as JSON to this file.")
@click.option("--resolution", default="96x64", show_default=True, help="WIDTHxHEIGHT per case.")
@click.option("--quality", "qualities", multiple=True, type=click.Choice(QUALITIES),
              help="Multigrid quality modes to run (repeatable; default: every mode).")
@click.option("--method", "methods", multiple=True, type=click.Choice(METHODS),
              help="Run the cases under this sparkle method instead of the material's own; "
                   "repeatable (docs/methods.md).")
@click.option("--mkdir", is_flag=True, help="Create the folder of --json when it does not exist.")
def stability(materials: tuple[str, ...], json_path: str | None, resolution: str,
              qualities: tuple[str, ...] = (), methods: tuple[str, ...] = (),
              mkdir: bool = False) -> None:
    """Run the stiff and extreme cases on the GL renderer and the float64 reference.

    A case passes when no output has a NaN or Inf, the sparkle stays under the model's
    analytic bound, and GL agrees with the reference where float32 can. Exit 0 when every
    case passes, 1 when one fails, 2 for bad input.
    """
    from usdsparkle.atomic import atomic_path
    from usdsparkle.stability import run_all

    from .render import parse_resolution

    width, height = parse_resolution(resolution)
    if json_path:
        ensure_parent(json_path, "--json", mkdir)
    targets = [("paper defaults", SparkleParams())] if not materials else \
        [m for spec in materials for m in _materials(spec)]
    report = []
    failed = 0
    for label, params in targets:
        click.echo(f"{label}")
        click.echo(f"  {'case':32s} {'NaN':>5s} {'Inf':>5s} {'max':>10s} {'rel.err':>9s}  result")
        for r in run_all(params, width, height, qualities=qualities or QUALITIES,
                         methods=methods or None):
            err = "n/a" if r.max_rel_error != r.max_rel_error else f"{r.max_rel_error:.4f}"
            verdict = "pass" if r.passed else f"FAIL ({r.why})"
            name = (f"{r.method}:" if methods else "") + (
                f"{r.quality}:" if registry.get(r.method).qualities else "") + r.name
            click.echo(f"  {name:32s} {r.nan_count:5d} {r.inf_count:5d} {r.max_value:10.4g} "
                       f"{err:>9s}  {verdict}")
            failed += not r.passed
            report.append(dict(r.as_json(), material=label))
    if json_path:
        with atomic_path(json_path) as tmp:
            tmp.write_text(json.dumps({"cases": report}, indent=2))
    total = len(report)
    if failed:
        raise ProblemsFound(f"{failed} of {total} cases failed")
    click.echo(f"all {total} cases passed")
