"""``envtool tangents``: TANGENT for the primitives of a glTF scene that need it."""

from __future__ import annotations

from pathlib import Path

import click

from envtool.cli import options

METHODS = ("mikktspace", "lengyel")


def _shown(path) -> str:
    """A path for the terminal: bytes that are not UTF-8 shown as ``\\xNN``."""
    return str(path).encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


@click.command("tangents")
@click.argument("input_path", metavar="INPUT", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "-o",
    "--output",
    "output_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Output glTF 2.0: .glb (images embedded) or .gltf (external images kept beside it).",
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
@options.as_json
def tangents(
    input_path: Path,
    output_path: Path,
    method: str,
    all_primitives: bool,
    keep_existing: bool,
    fix_nonfinite: bool,
    unwrap: bool,
    show_report: bool,
    as_json: bool,
):
    """Add TANGENT to a glTF scene (or OBJ/PLY/OFF) and keep everything else.

    A primitive gets MikkTSpace tangents when its material has a normal texture,
    from the UV set that texture reads (KHR_texture_transform applied); others
    only with --all. Every scene, node, material, texture, image, animation,
    skin, morph target and extension is written back; vertices are split only
    where the tangent frame differs. A mesh file without materials gets tangents
    everywhere. The output container follows the extension of --output.

    Exit codes: 0 ok, 1 bad input or unreadable file, 2 usage error.
    """
    from envtool.pipelines.report import to_json
    from envtool.pipelines.tangents import tangents as run

    report = run(
        input_path,
        output_path,
        method=method,
        all_primitives=all_primitives,
        keep_existing=keep_existing,
        fix_nonfinite=fix_nonfinite,
        unwrap=unwrap,
    )
    if as_json:
        click.echo(to_json(report))
        return
    summary = report.as_dict()
    if show_report:
        for p in summary["primitives"]:
            line = f"mesh {p['mesh']} primitive {p['primitive']}: {p['status']}"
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
            click.echo(f"note: {note}")
    problems = summary["problems"]
    click.echo(
        f"wrote {_shown(output_path)}: tangents on {summary['primitives_with_tangents']} of "
        f"{len(summary['primitives'])} primitive(s), {summary['triangles']} triangles, "
        f"{method}"
        + (f" ({len(problems)} note(s): --report)" if problems and not show_report else "")
    )
