"""``envtool convert``: parse the options, run :func:`envtool.pipelines.convert.convert`, print.

See ``docs/convert.md``.
"""

from __future__ import annotations

import click

from envtool.cli import options
from envtool.core.colour import TONEMAP_CURVES
from envtool.core.cube.projections import RESAMPLE_FILTERS
from envtool.pipelines._convert_plan import SOURCES, TARGETS


@click.command("convert")
@click.argument("inputs", nargs=-1, required=True, type=str, metavar="INPUT...")
@click.option(
    "-o",
    "--output",
    required=True,
    help="Output file; {face} for six faces; {stem} and {ext} (the input's) for several inputs.",
)
@click.option(
    "--from",
    "source",
    type=click.Choice(SOURCES),
    default="auto",
    show_default=True,
    help="Input projection; auto decides by layout and aspect ratio.",
)
@click.option(
    "--to",
    "target",
    type=click.Choice(TARGETS),
    default=None,
    help="Output projection [default: faces for a panorama, latlong for a cube].",
)
@click.option(
    "--size",
    type=int,
    default=None,
    help="Face size N (lat-long: the height). Default: the largest power of two not above "
    "the source's resolution.",
)
@click.option(
    "--filter",
    "filter_",
    type=click.Choice(RESAMPLE_FILTERS),
    default="auto",
    show_default=True,
    help="Resampling filter; auto = area when downsampling, else bilinear.",
)
@options.latlong_convention
@click.option(
    "--colorspace",
    type=click.Choice(["auto", "srgb", "linear"]),
    default="auto",
    show_default=True,
    help="8/16-bit files are sRGB unless told otherwise; float is linear.",
)
@click.option(
    "--bits",
    type=click.Choice(["8", "16", "32"]),
    default=None,
    help="Bits per sample of the output (default: by format; EXR half).",
)
@click.option(
    "--float",
    "float_type",
    type=click.Choice(["half", "float"]),
    default="half",
    show_default=True,
    help="EXR sample type.",
)
@click.option(
    "--compression",
    default=None,
    help="EXR: zip (default, as in every command), zips, piz, dwab, none; PNG: zlib level 0-9.",
)
@click.option(
    "--exposure",
    type=float,
    default=0.0,
    show_default=True,
    metavar="EV",
    help="Stops applied to the output (x 2**EV).",
)
@click.option(
    "--tonemap",
    type=click.Choice(TONEMAP_CURVES),
    default=None,
    help="Tone curve for 8/16-bit outputs [default: clip, with a warning above 0.1%].",
)
@click.option(
    "--fix-nonfinite",
    is_flag=True,
    help="Replace NaN by the channel's mean and +-Inf by its finite extremes instead of refusing.",
)
@click.option("--no-check", is_flag=True, help="Skip the seam check of cube inputs and outputs.")
@click.option(
    "--mips", is_flag=True, help="A full area-filtered mip chain in a .ktx2 or .dds output."
)
@options.batch
@options.as_json
@options.quiet
def convert(
    inputs,
    output,
    source,
    target,
    size,
    filter_,
    latlong_convention,
    colorspace,
    bits,
    float_type,
    compression,
    exposure,
    tonemap,
    fix_nonfinite,
    no_check,
    mips,
    jobs,
    executor,
    scheduler,
    as_json,
    quiet,
):
    """Convert INPUT (lat-long, sphere, angular map or cube) to OUTPUT.

    Cube faces follow the OpenGL face table (px nx py ny pz nz); see
    docs/conventions.md. Examples:

      envtool convert studio.hdr -o cube/{face}.exr --size 512

      envtool convert cube/{face}.exr -o studio_latlong.exr

      envtool convert sky.hdr -o sky.png --to hcross --tonemap agx

      envtool convert sky.hdr -o sky.ktx2 --size 256 --mips

      envtool convert 'hdri/*.hdr' -o 'cubes/{stem}_{face}.exr' --jobs 2
    """
    from envtool.pipelines.convert import convert as run_convert
    from envtool.pipelines.report import to_json

    report = run_convert(
        list(inputs),
        output,
        source=source,
        target=target,
        size=size,
        filter=filter_,
        latlong_convention=latlong_convention,
        colorspace=colorspace,
        bits=None if bits is None else int(bits),
        float_type=float_type,
        compression=compression,
        exposure=exposure,
        tonemap=tonemap,
        fix_nonfinite=fix_nonfinite,
        check=not no_check,
        mips=mips,
        jobs=jobs,
        executor=executor,
        scheduler=scheduler,
        progress=not quiet,
    )
    for result in report.results:
        if result.error is not None:
            click.echo(f"envtool: error: {result.error}", err=True)
            continue
        for warning in result.warnings:
            click.echo(_printable(f"envtool: warning: {warning}"), err=True)
        if not as_json and not quiet:
            click.echo(_printable(_summary(result)))
    if as_json:
        click.echo(to_json(report))
    if report.failed:
        click.get_current_context().exit(1)


def _printable(text: str) -> str:
    """``text`` with file-name bytes that are not UTF-8 shown as ``\\xNN``."""
    return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


def _summary(result) -> str:
    from envtool.pipelines._convert_run import seam_summary

    mips = f", {result.mip_levels} mip levels" if result.mip_levels > 1 else ""
    line = (
        f"{result.input} ({result.source}) -> {result.output} "
        f"({result.target}, {result.width}x{result.height}, {result.filter_used}{mips})"
    )
    seam = result.seam_check
    if seam is not None:
        verdict = ("passed" if seam["conclusive"] else "not judged") if seam["passed"] else "FAILED"
        line += f"\nseam check: {verdict} ({seam_summary(seam)})"
    return line
