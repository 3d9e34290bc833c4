"""``envtool bake-normals``: parse the options, call the pipeline, print its report.

The pipeline is :func:`envtool.pipelines.bake_normals.bake_normals`; see
``docs/bake-normals.md``.
"""

from __future__ import annotations

import click

from envtool.cli import options
from envtool.errors import ParameterError


def _number(text: str | None, option: str):
    if text is None:
        return None
    try:
        return float(text)
    except ValueError:
        raise ParameterError(f"{option} must be a number, got {text!r}") from None


def _size(text: str | None, option: str, *, pair_only: bool = False):
    """``"2"`` -> 2.0, ``"2x3"`` -> (2.0, 3.0); the pipeline checks the numbers."""
    if text is None:
        return None
    parts = text.lower().replace("*", "x").split("x")
    if len(parts) == 1 and not pair_only:
        return _number(parts[0], option)
    if len(parts) != 2:
        raise ParameterError(f"{option} must be WIDTHxHEIGHT (e.g. 2x2), got {text!r}")
    return _number(parts[0], option), _number(parts[1], option)


@click.command("bake-normals")
@click.argument("heights", nargs=-1, required=True, metavar="HEIGHT...")
@click.option(
    "-o",
    "--output",
    required=True,
    metavar="OUTPUT",
    help="Normal map to write (.png, .tif, .exr, .jpg); with several inputs a "
    "template with {stem} (the input's name).",
)
@click.option(
    "--strength",
    metavar="K",
    default=None,
    help="Height scale k > 0: 1 (default) makes a rise of 1.0 over one texel 45 degrees; "
    "inf allowed.",
)
@click.option(
    "--height-range",
    metavar="H",
    default=None,
    help="World units spanned by heights 0 -> 1 (instead of --strength).",
)
@click.option(
    "--texel-size",
    metavar="S|SXxSY",
    default=None,
    help="World units per texel (with --height-range).",
)
@click.option(
    "--surface-size",
    metavar="WxH",
    default=None,
    help="World size of the whole map (with --height-range).",
)
@click.option(
    "--match",
    metavar="NORMALMAP",
    default=None,
    help="Fit the strength to this reference normal map (same size) and report the fit.",
)
@click.option("--invert", is_flag=True, help="Flip the height (dents become bumps).")
@click.option(
    "--kernel",
    metavar="NAME",
    default="central",
    show_default=True,
    help="central, sobel, scharr or prewitt (all with unit ramp response).",
)
@click.option(
    "--wrap", metavar="MODE", default="repeat", show_default=True, help="repeat, clamp or mirror."
)
@options.normal_convention
@click.option("--convention", "legacy_convention", default=None, hidden=True)
@click.option(
    "--channel",
    metavar="C",
    default=None,
    help="r, g, b, a or luma (default: grey channel, or luma of a colour image).",
)
@click.option(
    "--prefilter",
    metavar="SIGMA",
    default=None,
    help="Gaussian blur of SIGMA texels before differentiation (against terracing).",
)
@click.option(
    "--bits",
    metavar="N",
    default=None,
    help="8 or 16 for PNG/TIFF (default 8); 16 (half) or 32 (default) for EXR.",
)
@click.option(
    "--raw", is_flag=True, help="Float outputs only: store n in [-1, 1], not (n + 1) / 2."
)
@click.option(
    "--compression",
    metavar="C",
    default=None,
    help="PNG: zlib level 0-9 (default 1, fast); EXR: zip (default), zips, piz, rle, none, ...",
)
@click.option(
    "--fix-nonfinite",
    is_flag=True,
    help="Replace NaN/Inf heights (NaN by the mean, +-Inf by the max/min) instead of refusing.",
)
@options.batch
@options.as_json
@options.quiet
def bake_normals(
    heights,
    output,
    strength,
    height_range,
    texel_size,
    surface_size,
    match,
    invert,
    kernel,
    wrap,
    normal_convention,
    legacy_convention,
    channel,
    prefilter,
    bits,
    raw,
    compression,
    fix_nonfinite,
    jobs,
    executor,
    scheduler,
    as_json,
    quiet,
):
    """Bake a tangent-space normal map from the height map HEIGHT.

    n = normalize(-kx dh/dx, -ky dh/dy, 1) with x to the right and y up the
    image; --normal-convention directx negates y. Stored as (n + 1) / 2 (8-bit:
    flat is exactly 128, 128, 255). Several HEIGHTs (or globs) need an OUTPUT
    with {stem}, e.g. -o 'normals/{stem}_n.png'.
    """
    from envtool.pipelines.bake_normals import bake_normals as run

    if legacy_convention is not None:
        _warn("--convention is deprecated; use --normal-convention")
        normal_convention = legacy_convention
    report = run(
        list(heights),
        output,
        strength=_number(strength, "--strength"),
        height_range=_number(height_range, "--height-range"),
        texel_size=_size(texel_size, "--texel-size"),
        surface_size=_size(surface_size, "--surface-size", pair_only=True),
        match=match,
        invert=invert,
        kernel=kernel,
        wrap=wrap,
        normal_convention=normal_convention,
        channel=channel,
        prefilter=_number(prefilter, "--prefilter"),
        bits=bits,
        raw=raw,
        compression=compression,
        fix_nonfinite=fix_nonfinite,
        jobs=jobs,
        executor=executor,
        scheduler=scheduler,
        on_warning=_warn,
        progress=not quiet,
    )
    options.print_file_batch(report, as_json=as_json, quiet=quiet)


def _warn(message: str) -> None:
    click.echo(f"envtool: warning: {message}", err=True)
