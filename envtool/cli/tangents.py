"""``envtool tangents``: TANGENT for the primitives of a glTF scene that need it."""

from __future__ import annotations

import click

from envtool.cli import options

METHODS = ("mikktspace", "lengyel")


@click.command("tangents")
@click.argument("inputs", nargs=-1, required=True, metavar="INPUT...")
@click.option(
    "-o",
    "--output",
    "output_path",
    required=True,
    metavar="OUTPUT",
    help="Output glTF 2.0: .glb (images embedded) or .gltf (external images kept beside it); "
    "with several inputs a template with {stem} (the input's name), e.g. 'out/{stem}.glb'.",
)
@click.option(
    "--method",
    type=click.Choice(METHODS),
    default="mikktspace",
    show_default=True,
    help="mikktspace: the tangent space of bakers and glTF; lengyel: the per-triangle "
    "formula (Lengyel 2001), not the same at seams.",
)
@click.option(
    "--all",
    "all_primitives",
    is_flag=True,
    help="Tangents for every triangle primitive, not only those whose material has a "
    "normal texture.",
)
@click.option(
    "--keep-existing",
    is_flag=True,
    help="Leave primitives that already have TANGENT as they are (default: recompute them).",
)
@click.option(
    "--fix-nonfinite",
    is_flag=True,
    help="Replace NaN and infinite positions, normals and UVs instead of refusing the file.",
)
@click.option(
    "--unwrap",
    is_flag=True,
    help="Generate UVs with xatlas for an OBJ, PLY or OFF (materials are then dropped).",
)
@click.option(
    "--report", "show_report", is_flag=True, help="Print what was done to every primitive."
)
@options.batch
@options.as_json
@options.quiet
def tangents(
    inputs: tuple[str, ...],
    output_path: str,
    method: str,
    all_primitives: bool,
    keep_existing: bool,
    fix_nonfinite: bool,
    unwrap: bool,
    show_report: bool,
    jobs: int,
    executor: str,
    scheduler: str | None,
    as_json: bool,
    quiet: bool,
):
    """Add TANGENT to a glTF scene (or OBJ/PLY/OFF) and keep everything else.

    A primitive gets MikkTSpace tangents when its material has a normal texture,
    from the UV set that texture reads (KHR_texture_transform applied); others
    only with --all. Every scene, node, material, texture, image, animation,
    skin, morph target and extension is written back; vertices are split only
    where the tangent frame differs. A mesh file without materials gets tangents
    everywhere. The output container follows the extension of --output.
    Several INPUTs (or globs) need an OUTPUT with {stem}, e.g. -o 'out/{stem}.glb';
    an input that fails is reported on one line and the others go on.

    Exit codes: 0 ok, 1 bad input or unreadable file, 2 usage error.
    """
    from envtool.pipelines.report import to_json
    from envtool.pipelines.tangents import TangentsReport
    from envtool.pipelines.tangents import tangents as run

    report = run(
        list(inputs),
        output_path,
        method=method,
        all_primitives=all_primitives,
        keep_existing=keep_existing,
        fix_nonfinite=fix_nonfinite,
        unwrap=unwrap,
        jobs=jobs,
        executor=executor,
        scheduler=scheduler,
        progress=not quiet,
    )
    if isinstance(report, TangentsReport):
        if as_json:
            click.echo(to_json(report))
            return
        if show_report:
            _print_primitives(report, prefix="")
        if not quiet:
            click.echo(report.summary(hint=not show_report))
        return
    if show_report and not as_json:
        for result in report.results:
            _print_primitives(result, prefix=f"{result.input}: ")
            if not quiet:
                click.echo(result.summary(hint=False))
        quiet = True
    options.print_file_batch(report, as_json=as_json, quiet=quiet)


def _print_primitives(report, *, prefix: str) -> None:
    """``--report``: one line per primitive, then the notes."""
    summary = report.as_dict()
    for p in summary["primitives"]:
        line = f"{prefix}mesh {p['mesh']} primitive {p['primitive']}: {p['status']}"
        if p["reason"]:
            line += f" ({p['reason']})"
        if p["status"] in ("added", "recomputed"):
            line += (
                f", TEXCOORD_{p['texcoord']}, {p['triangles']} triangles, "
                f"{p['vertices_in']} -> {p['vertices_out']} vertices"
            )
            if p["changed_corners"] is not None:
                line += f", {p['changed_corners']} corners changed > 1 deg"
        click.echo(line)
    for note in summary["problems"]:
        click.echo(f"{prefix}note: {note}")
