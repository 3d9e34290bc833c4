"""``envtool check``: parse the options, run :func:`envtool.pipelines.check.check`, print.

Exit codes: 0 the check passed, 1 it failed (or an input is unusable),
2 usage error.
"""

from __future__ import annotations

import click

from envtool.cli import options
from envtool.pipelines.check import COLORSPACES, LAYOUTS


@click.command("check")
@click.argument("paths", metavar="PATH...", nargs=-1, required=True, type=click.Path(path_type=str))
@click.option(
    "--layout",
    default="auto",
    show_default=True,
    metavar="[" + "|".join(LAYOUTS) + "]",
    help="How a single cube PATH is stored: six face files, or one cross/strip image "
    "(auto: by the names and the aspect ratio).",
)
@click.option(
    "--threshold",
    default=None,
    metavar="X",
    help="Largest seam ratio a cube edge may have and pass (default 1.9; docs/check.md).",
)
@click.option(
    "--corner-threshold",
    default=None,
    metavar="Y",
    help="Largest seam ratio a cube corner may have and pass (default 4.0).",
)
@click.option(
    "--colorspace",
    default="auto",
    show_default=True,
    metavar="[" + "|".join(COLORSPACES) + "]",
    help="How to read the 8/16-bit files of a single cube PATH (auto: sRGB colour).",
)
@options.as_json
@click.option(
    "--junit",
    "junit_path",
    default=None,
    metavar="FILE",
    help="Also write a JUnit XML report (one test case per asset and rule).",
)
@options.batch
@click.option(
    "--config",
    "config_path",
    default=None,
    metavar="FILE",
    help="Configuration file (default: envtool.toml or pyproject.toml "
    "[tool.envtool.check], found from the current folder upward).",
)
@click.option("--no-config", is_flag=True, help="Ignore configuration files.")
@options.normal_convention
@options.quiet
@click.option(
    "-v", "--verbose", is_flag=True, help="List every rule (and cube edge), not only failures."
)
def check(
    paths,
    layout,
    threshold,
    corner_threshold,
    colorspace,
    as_json,
    junit_path,
    jobs,
    executor,
    scheduler,
    config_path,
    no_config,
    normal_convention,
    quiet,
    verbose,
):
    """Check assets: cube maps, lat-long maps, normal maps and meshes.

    PATH is a file, a folder (searched recursively), a glob ('textures/**/*.png')
    or a cube: face files named {prefix}_{face} or {face} (px..nz, posx..negz,
    pos_x, +x, right..back, rt..bk), a template with {face} (sky/{face}.exr), or
    a cross or strip image (hcross 4:3, vcross 3:4, hstrip 6:1, vstrip 1:6).
    Each asset's kind comes from the file (face names, layout, 2:1, a normal
    map's name or content, mesh extension) or from the configuration; files
    that are no asset (a glTF's .bin, licence texts) are skipped. Rules,
    figures and thresholds: docs/check-ci.md.

    Prints one line per asset and one per failed rule (--verbose: every rule);
    --json prints the same report as JSON, for one cube as for a folder.

    Exit codes: 0 everything passed, 1 anything failed (or an input is
    unusable), 2 usage error.
    """
    from envtool.pipelines.check import check as run_check

    # given on the command line, the convention overrides the configuration's;
    # left at its default, the configuration decides (its own default is opengl)
    source = click.get_current_context().get_parameter_source("normal_convention")
    if source is click.core.ParameterSource.DEFAULT:
        normal_convention = None

    report = run_check(
        paths,
        config=config_path,
        use_config=not no_config,
        threshold=threshold,
        corner_threshold=corner_threshold,
        normal_convention=normal_convention,
        layout=layout,
        colorspace=colorspace,
        jobs=jobs,
        executor=executor,
        scheduler=scheduler,
        junit=junit_path,
        progress=not quiet,
    )
    click.echo(report.to_json() if as_json else report.format_table(verbose=verbose))
    if report.checked == 0 and not quiet:
        click.echo(
            "envtool: warning: no asset to check was found (everything was skipped)", err=True
        )
    if not report.passed:
        bad = report.failures()
        if len(bad) == 1:
            reason = bad[0].message if bad[0].status == "error" else _first_failure(bad[0])
            click.echo(f"envtool: check failed: {bad[0].path}: {reason}", err=True)
        else:
            names = ", ".join(r.path for r in bad[:3])
            more = f" and {len(bad) - 3} more" if len(bad) > 3 else ""
            click.echo(
                f"envtool: check failed: {len(bad)} of {len(report.assets)} asset(s): "
                f"{names}{more}",
                err=True,
            )
        raise SystemExit(1)


def _first_failure(asset) -> str:
    failed = [r for r in asset.results if not r.passed and r.severity == "error"]
    if not failed:
        return asset.message
    return "; ".join(f"{r.rule}: {r.message}" for r in failed[:2])
