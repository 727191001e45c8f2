"""Entry point of the `usdsparkle` command: a click group whose subcommands live one per module."""
from __future__ import annotations

import logging
import signal
import sys

import click

import usdsparkle  # registers the schema and validator plugins before any other USD use

from . import author, bench, render, stability, validate, view
from .errors import Interrupted, located_warning, raise_on_termination_signals


class _WarningEcho(logging.Handler):
    """Prints the library's warnings (the loader's: a mesh skipped, normals repaired) as
    `warning: FILE: ... (at time T)` lines on stderr (the USD file and the time code of the
    first frame that showed it, where the record names them), as the commands print their own."""

    def emit(self, record: logging.LogRecord) -> None:
        click.echo("warning: " + located_warning(record.getMessage(),
                                                 getattr(record, "usd_file", None),
                                                 getattr(record, "usd_time", None)), err=True)


def _echo_library_warnings() -> None:
    logger = logging.getLogger("usdsparkle")
    if not any(isinstance(h, _WarningEcho) for h in logger.handlers):
        logger.addHandler(_WarningEcho(logging.WARNING))


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(usdsparkle.__version__, prog_name="usdsparkle")
def cli() -> None:
    """Sparkle (glitter, metallic-flake) materials for USD: author, validate, render, measure.

    Exit codes: 0 ok, 1 problems found, 2 bad usage or unreadable input.
    """
    _echo_library_warnings()


@cli.command("plugin-path")
@click.option("--materialx", is_flag=True,
              help="Print the folder of the sparkle's MaterialX node library instead (for "
                   "PXR_MTLX_PLUGIN_SEARCH_PATHS and MaterialXView --library).")
def plugin_path(materialx: bool) -> None:
    """Print the value for PXR_PLUGINPATH_NAME so other USD tools load the sparkle schema."""
    if materialx:
        from usdsparkle.mtlx.library import nodelib_dir
        click.echo(str(nodelib_dir()))
        return
    click.echo(usdsparkle.plugin.pluginpath_env())


cli.add_command(author.author)
cli.add_command(validate.validate)
cli.add_command(render.render)
cli.add_command(bench.bench)
cli.add_command(stability.stability)
cli.add_command(view.view)


def main() -> None:
    """Console-script entry point. SIGINT exits 130, SIGTERM 143 (see errors.Interrupted)."""
    raise_on_termination_signals()
    try:
        cli.main(prog_name="usdsparkle")
    except Interrupted as exc:
        click.echo(f"interrupted ({signal.Signals(exc.signum).name})", err=True)
        sys.exit(exc.exit_code)


if __name__ == "__main__":
    main()
