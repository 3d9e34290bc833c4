"""``envtool preview ibl``: the prefiltered chain, irradiance and BRDF table on spheres, scored."""

from __future__ import annotations

import click

from envtool.cli import options


@click.command("ibl")
@click.argument("specular", metavar="OUT.ktx2")
@click.option("--irradiance", metavar="PATH", help="The irradiance cube envtool ibl wrote.")
@click.option("--brdf-lut", metavar="PATH", help="The BRDF table envtool ibl wrote.")
@click.option("--source", metavar="PATH", help="Integrate this environment (default: level 0).")
@click.option("--diameter", type=int, default=64, show_default=True, help="Sphere size in pixels.")
@click.option("--max-flip", type=float, help="Exit 1 when a sphere's mean FLIP is above this.")
@click.option("-o", "--output", default="preview_ibl.png", show_default=True, help="Contact sheet.")
@options.as_json
@options.quiet
def preview_ibl(specular, irradiance, brdf_lut, source, diameter, max_flip, output, as_json, quiet):
    """Spheres from roughness 0 to 1, metallic and dielectric, lit through the files.

    Each beside the same sphere lit by brute-force integration of the source;
    PSNR and FLIP per sphere. See docs/ibl.md.
    """
    from envtool.pipelines.preview_ibl import preview_ibl as run
    from envtool.pipelines.report import to_json

    report = run(
        specular,
        output,
        irradiance=irradiance,
        brdf_lut=brdf_lut,
        source=source,
        diameter=diameter,
        max_flip=max_flip,
    )
    if as_json:
        click.echo(to_json(report))
    elif not quiet:
        click.echo(report.summary(), err=True)
    if not report.passed:
        click.echo(
            f"envtool: error: {specular}: a sphere's mean FLIP is above --max-flip {max_flip}",
            err=True,
        )
        raise SystemExit(1)
