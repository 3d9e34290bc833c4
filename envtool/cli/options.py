"""Click options every command spells the same way (rasterio's ``rio`` keeps its own in one module).

Each is a decorator: ``@options.jobs`` adds ``--jobs N``. A command declares the
options it has with these, so ``--jobs``, ``--executor``/``--scheduler``, ``--json``,
``--quiet``, ``--latlong-convention`` and ``--normal-convention`` mean one thing
everywhere and are documented once.
"""

from __future__ import annotations

import click

from envtool.batch import EXECUTORS
from envtool.core.conventions import (
    DEFAULT_LATLONG_CONVENTION,
    DEFAULT_NORMAL_MAP_CONVENTION,
    LATLONG_CONVENTIONS,
    NORMAL_MAP_CONVENTIONS,
)

jobs = click.option(
    "--jobs",
    "-j",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Processes working on several inputs, this one included (never more than the "
    "inputs or the CPU cores).",
)

executor = click.option(
    "--executor",
    type=click.Choice(EXECUTORS),
    default="local",
    show_default=True,
    help="Where a batch runs: local processes, or a Dask cluster (pip install 'envtool[dask]').",
)

scheduler = click.option(
    "--scheduler",
    metavar="ADDRESS",
    default=None,
    help="Address of a running Dask scheduler (tcp://host:8786); implies --executor dask.",
)

as_json = click.option(
    "--json", "as_json", is_flag=True, help="Print the report as JSON on stdout."
)

quiet = click.option(
    "--quiet", "-q", is_flag=True, help="No progress bar and no summary line on stderr."
)

latlong_convention = click.option(
    "--latlong-convention",
    type=click.Choice(tuple(LATLONG_CONVENTIONS)),
    default=DEFAULT_LATLONG_CONVENTION,
    show_default=True,
    help="Orientation of lat-long maps (docs/conventions.md).",
)

normal_convention = click.option(
    "--normal-convention",
    type=click.Choice(tuple(NORMAL_MAP_CONVENTIONS)),
    default=DEFAULT_NORMAL_MAP_CONVENTION,
    show_default=True,
    help="Green channel of normal maps: opengl (Y up) or directx (Y down).",
)


def batch(command):
    """``--jobs``, ``--executor`` and ``--scheduler`` together: the options of a batch command."""
    return jobs(executor(scheduler(command)))


def print_file_batch(report, *, as_json: bool, quiet: bool) -> None:
    """Print a :class:`envtool.pipelines.files.FileBatchReport`; exit 1 when an input failed.

    Each failure is one ``envtool: error:`` line on stderr; the results are the JSON
    report (``--json``) or one summary line each on stdout (none with ``--quiet``).
    """
    from envtool.cli.main import one_line
    from envtool.pipelines.report import to_json

    for failure in report.errors:
        click.echo(f"envtool: error: {one_line(failure.message)}", err=True)
    if as_json:
        click.echo(to_json(report))
    elif not quiet:
        for result in report.results:
            click.echo(result.summary())
    if report.failed:
        click.get_current_context().exit(1)
