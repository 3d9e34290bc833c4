"""``envtool normals``: parse the options, call the pipeline, print its report.

The pipeline is :func:`envtool.pipelines.normals.convert_normals`; see
``docs/normals.md``.
"""

from __future__ import annotations

import click

from envtool.cli import options
from envtool.core.conventions import DEFAULT_NORMAL_MAP_CONVENTION, NORMAL_MAP_CONVENTIONS

_CONVENTIONS = click.Choice(tuple(NORMAL_MAP_CONVENTIONS))


@click.command("normals")
@click.argument("inputs", nargs=-1, required=True, metavar="NORMALMAP...")
@click.option(
    "-o",
    "--output",
    required=True,
    metavar="OUTPUT",
    help="Normal map to write (.png, .tif, .exr, .jpg); with several inputs a template "
    "with {stem}.",
)
@click.option(
    "--from",
    "source",
    type=_CONVENTIONS,
    default=DEFAULT_NORMAL_MAP_CONVENTION,
    show_default=True,
    help="Green convention of the input: opengl (Y up) or directx (Y down).",
)
@click.option(
    "--to",
    "target",
    type=_CONVENTIONS,
    default=None,
    help="Green convention to write (default: the input's; a change flips green exactly).",
)
@click.option("--renormalize", is_flag=True, help="Scale every normal back to unit length.")
@click.option(
    "--channels",
    type=click.Choice(("rgb", "rg")),
    default="rgb",
    show_default=True,
    help="rg: x and y only (blue 0), for BC5; z is rebuilt when such a map is read.",
)
@click.option(
    "--bits",
    metavar="N",
    default=None,
    help="8 or 16 (PNG, TIFF), 32 (float TIFF), 16 or 32 (EXR); default: the input's.",
)
@click.option(
    "--compression",
    metavar="C",
    default=None,
    help="PNG: zlib level 0-9 (default 1, fast); EXR: zip (default), zips, piz, rle, none, ...",
)
@options.batch
@options.as_json
@options.quiet
def normals(
    inputs,
    output,
    source,
    target,
    renormalize,
    channels,
    bits,
    compression,
    jobs,
    executor,
    scheduler,
    as_json,
    quiet,
):
    """Convert the tangent-space normal map NORMALMAP: green convention, channels, bits.

    --from opengl --to directx stores g' = 1 - g (8-bit: 255 - g, exactly).
    Several NORMALMAPs (or globs) need an OUTPUT with {stem}.
    """
    from envtool.pipelines.normals import convert_normals

    report = convert_normals(
        list(inputs),
        output,
        source=source,
        target=target,
        renormalize=renormalize,
        channels=channels,
        bits=bits,
        compression=compression,
        jobs=jobs,
        executor=executor,
        scheduler=scheduler,
        progress=not quiet,
    )
    options.print_file_batch(report, as_json=as_json, quiet=quiet)
