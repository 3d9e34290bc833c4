"""``envtool ibl``: GGX-prefiltered specular, irradiance, SH and the BRDF table (docs/ibl.md)."""

from __future__ import annotations

import click

from envtool.cli import options
from envtool.core.ibl.diffuse import SH_WINDOWS
from envtool.core.ibl.specular import QUALITIES
from envtool.pipelines.ibl_files import SOURCES


@click.command("ibl")
@click.argument("input_path", metavar="INPUT")
@click.option(
    "-o",
    "--output",
    required=True,
    help="Specular chain: OUT.ktx2, OUT.dds or 'OUT_{face}_{mip}.exr'.",
)
@click.option(
    "--size",
    type=int,
    default=256,
    show_default=True,
    help="Face size of level 0, a power of two; the chain ends at 4x4.",
)
@click.option(
    "--irradiance", metavar="PATH", help="Also write a cube of E/pi (.ktx2, .dds, {face})."
)
@click.option("--irradiance-size", type=int, default=32, show_default=True)
@click.option("--sh", metavar="PATH.json", help="Also write the 9 SH coefficients as JSON.")
@click.option(
    "--sh-window",
    type=click.Choice(SH_WINDOWS),
    default="none",
    show_default=True,
    help="Window against ringing (docs/ibl.md measures each).",
)
@click.option(
    "--brdf-lut", metavar="PATH", help="Also write the split-sum table (.exr, .png, .ktx2)."
)
@click.option("--brdf-lut-size", type=int, default=128, show_default=True)
@click.option(
    "--quality",
    type=click.Choice(QUALITIES),
    default="default",
    show_default=True,
    help="reference = brute-force integration (slow; small sizes).",
)
@click.option("--float", "float32", is_flag=True, help="32-bit floats instead of half.")
@click.option(
    "--from",
    "source",
    type=click.Choice(SOURCES),
    default="auto",
    show_default=True,
    help="What INPUT is (auto: by extension and aspect ratio).",
)
@click.option(
    "--fix-nonfinite", is_flag=True, help="Replace NaN/Inf samples instead of refusing the input."
)
@options.latlong_convention
@options.as_json
@options.quiet
def ibl(input_path, output, size, irradiance, irradiance_size, sh, sh_window, brdf_lut,
        brdf_lut_size, quality, float32, source, fix_nonfinite, latlong_convention, as_json,
        quiet):  # fmt: skip
    """Prefilter INPUT for image-based lighting and write it for an engine.

    INPUT is anything `envtool convert` reads (lat-long, sphere, angular, faces,
    cross, strip) or a KTX2/DDS cube. Level i of the specular chain has
    perceptual roughness i/(levels-1) (GGX alpha = r^2).
    """
    from envtool.pipelines.ibl import ibl as run
    from envtool.pipelines.report import to_json

    report = run(
        input_path,
        output,
        size=size,
        irradiance=irradiance,
        irradiance_size=irradiance_size,
        sh=sh,
        sh_window=sh_window,
        brdf_lut=brdf_lut,
        brdf_lut_size=brdf_lut_size,
        quality=quality,
        float32=float32,
        source=source,
        latlong_convention=latlong_convention,
        fix_nonfinite=fix_nonfinite,
    )
    for warning in report.warnings:
        if not quiet:
            click.echo(f"envtool: warning: {warning}", err=True)
    if as_json:
        click.echo(to_json(report))
    elif not quiet:
        click.echo(report.summary(), err=True)
