"""``envtool preview``: render assets on the CPU and turn each render into a verdict.

Subcommands:

``preview cube CUBE [--against SOURCE]``
    A skybox and a mirror sphere from six views (a face, cube edges and cube
    corners). With ``--against``, the same views rendered straight from the
    source lat-long / sphere / angular map, a FLIP error map, and per view
    PSNR and FLIP; ``--max-flip`` makes it a gate.
``preview normals NORMALMAP --height HEIGHT [--strength k ...]``
    The height map shaded as its exact triangulated geometry beside a flat
    surface wearing the normal map, under four lights (one grazing).
``preview tangents MESH [--normal-map MAP]``
    The mesh rasterised and lit through its tangent frames, the frames drawn.

The pipelines are :mod:`envtool.pipelines.preview` (``envtool.preview_cube``,
``envtool.preview_normals``, ``envtool.preview_tangents``); this module parses
options and prints. See ``docs/preview.md``.

Exit codes: 0 ok, 1 a failed gate or bad input, 2 usage error.
"""

from __future__ import annotations

import time

import click

from envtool.cli import options

__all__ = ["preview"]

_SIZE = click.IntRange(16, 4096)

#: a warning names the clipped share of the views above this (0.1%, as convert does)
CLIP_WARNING_FRACTION = 0.001


def _exposure_option(command):
    return click.option(
        "--exposure",
        default="auto",
        show_default=True,
        metavar="EV|auto",
        help="Exposure in stops before tone mapping; auto: the source's median luminance "
        "becomes middle grey (18%).",
    )(command)


def _tonemap_option(command):
    return click.option(
        "--tonemap",
        type=click.Choice(["clip", "reinhard", "aces", "agx"]),
        default="clip",
        show_default=True,
        help="Display curve, as convert's: clip, reinhard, aces (Narkowicz's fit) or agx.",
    )(command)


def _output_option(command):
    return click.option(
        "-o",
        "--output",
        default=None,
        metavar="SHEET.png",
        help="Write the contact sheet here (PNG; never onto an input).",
    )(command)


class _Progress:
    """A progress bar on a terminal for jobs that take over a second (not with --quiet)."""

    def __init__(self, quiet: bool, label: str) -> None:
        self.quiet = quiet
        self.label = label
        self.start = time.perf_counter()
        self.bar = None

    def __call__(self, done: int, total: int) -> None:
        if self.quiet:
            return
        if self.bar is None:
            if time.perf_counter() - self.start < 1.0:
                return
            from envtool.batch import Progress

            self.bar = Progress(total, label=self.label)
        self.bar.advance(done - self.bar.done)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _run(function, quiet: bool, label: str, *args, **kwargs):
    progress = _Progress(quiet, label)
    try:
        return function(*args, progress=progress, **kwargs)
    finally:
        progress.close()


@click.group("preview")
def preview():
    """Render assets on the CPU (deterministic) and report how right they look."""


@preview.command("cube")
@click.argument("cube")
@click.option(
    "--against",
    "source",
    default=None,
    metavar="SOURCE",
    help="Source lat-long / sphere / angular map the cube was made from.",
)
@click.option(
    "--source-projection",
    type=click.Choice(["auto", "latlong", "sphere", "angular"]),
    default="auto",
    show_default=True,
    help="Projection of SOURCE (auto: 2:1 is lat-long).",
)
@options.latlong_convention
@click.option(
    "--max-flip",
    type=click.FloatRange(0, 1),
    default=None,
    help="Exit 1 when the mean FLIP of any view is above this (needs --against).",
)
@_exposure_option
@_tonemap_option
@click.option(
    "--size", type=_SIZE, default=512, show_default=True, help="Width and height of each view."
)
@_output_option
@options.as_json
@options.quiet
def preview_cube(
    cube,
    source,
    source_projection,
    latlong_convention,
    max_flip,
    exposure,
    tonemap,
    size,
    output,
    as_json,
    quiet,
):
    """Skybox + mirror sphere of CUBE from six views (faces, edges, corners).

    CUBE is anything `envtool convert` writes or reads as a cube map. With
    --against SOURCE the views are also rendered from SOURCE directly and
    compared (PSNR on display values, FLIP by OpenImageIO).
    """
    from envtool.pipelines.preview import preview_cube as pipeline
    from envtool.pipelines.report import to_json

    report = _run(
        pipeline,
        quiet,
        "preview cube",
        cube,
        against=source,
        source_projection=source_projection,
        latlong_convention=latlong_convention,
        max_flip=max_flip,
        exposure=exposure,
        tonemap=tonemap,
        size=size,
        output=output,
    )
    if as_json:
        click.echo(to_json(report))
    elif source is None:
        click.echo(
            f"{cube}: {len(report.views)} views rendered at {report.exposure_ev:+.2f} EV"
            + (f", sheet {output}" if output else " (give -o SHEET.png to see them)")
        )
    else:
        for v in report.views:
            psnr = "inf" if v["psnr_db"] is None else f"{v['psnr_db']:.2f}"
            click.echo(
                f"{v['view']:<16}  PSNR {psnr:>6} dB  FLIP mean {v['flip_mean']:.4f}  "
                f"max {v['flip_max']:.4f}"
            )
    if report.clipped_fraction > CLIP_WARNING_FRACTION:
        click.echo(
            f"envtool: warning: {cube}: {100 * report.clipped_fraction:.1f}% of the views' "
            f"pixels are white at {report.exposure_ev:+.2f} EV ({report.tonemap}); "
            "--tonemap aces rolls highlights off, a lower --exposure keeps them",
            err=True,
        )
    if not report.passed:
        click.echo(
            f"envtool: error: {cube}: mean FLIP {report.worst_flip_mean:.4f} is above --max-flip "
            f"{max_flip}; look at the sheet for the view that fails",
            err=True,
        )
        click.get_current_context().exit(1)


@preview.command("normals")
@click.argument("normal_map", metavar="NORMALMAP")
@click.option(
    "--height",
    "height_path",
    required=True,
    metavar="HEIGHT",
    help="The height (displacement) map the normal map stands for.",
)
@click.option(
    "--strength",
    "strengths",
    type=float,
    multiple=True,
    metavar="K",
    help="Height scale k (z = k h, one texel = 1 unit); repeat to compare several, each "
    "shown in the sheet. Default: fitted to the normal map's red channel.",
)
@options.normal_convention
@click.option(
    "--size",
    type=_SIZE,
    default=256,
    show_default=True,
    help="Largest panel size in the sheet (maps are box-filtered down to fit).",
)
@_output_option
@options.as_json
@options.quiet
def preview_normals(
    normal_map, height_path, strengths, normal_convention, size, output, as_json, quiet
):
    """Shade HEIGHT as real displaced geometry beside a flat surface wearing NORMALMAP.

    Both are lit by the same four directional lights (45, 30, 15 and a grazing 5
    degrees of elevation, from four sides); the difference is the normal map's
    error, reported per light as RMSE and PSNR of the shading and FLIP. The sheet
    also shows a lit torus wearing NORMALMAP beside one wearing envtool's own
    normal map of HEIGHT, both through envtool's MikkTSpace tangents.
    """
    from envtool.pipelines.preview import preview_normals as pipeline
    from envtool.pipelines.report import to_json

    report = _run(
        pipeline,
        quiet,
        "preview normals",
        normal_map,
        height=height_path,
        strengths=strengths,
        normal_convention=normal_convention,
        size=size,
        output=output,
    )
    if as_json:
        click.echo(to_json(report))
    else:
        fit = report.fitted_strength
        click.echo(f"fitted strength: kx {fit['kx']:.4g} (red), ky {fit['ky']:.4g} (green)")
        for record in report.strengths:
            for light in record["lights"]:
                click.echo(
                    f"k={record['strength']:<10g} {light['light']:<14} RMSE "
                    f"{light['rmse']:.4f}  PSNR {light['psnr_db']:6.2f} dB  "
                    f"FLIP {light['flip_mean']:.4f}"
                )
    if report.green_looks_flipped:
        other = "directx" if normal_convention == "opengl" else "opengl"
        click.echo(
            f"envtool: warning: {normal_map}: the green channel runs against the height "
            f"map (ky {report.fitted_strength['ky']:.3g} < 0); it looks like a {other} map: "
            f"try --normal-convention {other}",
            err=True,
        )


@preview.command("tangents")
@click.argument("mesh")
@click.option(
    "--normal-map",
    default=None,
    metavar="MAP",
    help="Tangent-space normal map (default: a procedural pattern of round bumps).",
)
@options.normal_convention
@click.option(
    "--tangents",
    "source",
    type=click.Choice(["auto", "file", "mikktspace", "lengyel"]),
    default="auto",
    show_default=True,
    help="Frames to shade with: the file's TANGENT (auto: when there is one) or envtool's own.",
)
@click.option(
    "--size", type=_SIZE, default=512, show_default=True, help="Width and height of each view."
)
@_output_option
@options.as_json
@options.quiet
def preview_tangents(mesh, normal_map, normal_convention, source, size, output, as_json, quiet):
    """Shade MESH through its tangent frames and draw the frames (T red, B green, N blue).

    Mirror seams with wrong tangents show as lighting breaks. When the frames
    are not envtool's MikkTSpace ones, the same views are rendered with
    envtool's MikkTSpace frames too and compared (FLIP per view, the mean over
    the pixels the mesh covers).
    """
    from envtool.pipelines.preview import preview_tangents as pipeline
    from envtool.pipelines.report import to_json

    report = _run(
        pipeline,
        quiet,
        "preview tangents",
        mesh,
        normal_map=normal_map,
        normal_convention=normal_convention,
        tangents=source,
        size=size,
        output=output,
    )
    if as_json:
        click.echo(to_json(report))
    else:
        click.echo(f"{mesh}: {report.triangles} triangles, {report.tangents} tangent frames")
        for v in report.views:
            extra = (
                f"  FLIP vs envtool mikktspace {v['flip_mean_vs_mikktspace']:.4f}"
                if "flip_mean_vs_mikktspace" in v
                else ""
            )
            click.echo(f"{v['view']:<8} coverage {v['coverage']:.3f}{extra}")


def _add_ibl() -> None:
    from envtool.cli.preview_ibl import preview_ibl

    preview.add_command(preview_ibl)


_add_ibl()
