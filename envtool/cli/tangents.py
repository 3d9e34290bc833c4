"""``envtool tangents``: per-vertex tangents for a mesh, written as glTF 2.0."""

from __future__ import annotations

import json
import os
from pathlib import Path

import click
import numpy as np

from envtool.errors import InvalidInputError, ParameterError

METHODS = ("mikktspace", "lengyel")


@click.command("tangents")
@click.argument("input_path", metavar="INPUT", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "-o",
    "--output",
    "output_path",
    required=True,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Output glTF 2.0 file: .glb (binary) or .gltf (one JSON file).",
)
@click.option(
    "--method",
    type=click.Choice(METHODS),
    default="mikktspace",
    show_default=True,
    help="mikktspace: the reference tangent space of bakers and glTF; "
    "lengyel: the per-triangle formula, faster, not the same at seams.",
)
@click.option(
    "--unwrap",
    is_flag=True,
    help="Generate UVs with xatlas (needed when the mesh has none; replaces "
    "the file's UVs otherwise).",
)
@click.option(
    "--report",
    "show_report",
    is_flag=True,
    help="Print a summary of the mesh and what was done on stdout.",
)
@click.option(
    "--json", "as_json", is_flag=True, help="Print the summary as one JSON object on stdout."
)
def tangents(
    input_path: Path, output_path: Path, method: str, unwrap: bool, show_report: bool, as_json: bool
):
    """Compute MikkTSpace (or Lengyel) tangents of INPUT and write them to a glTF.

    INPUT is OBJ, PLY, OFF, glTF or GLB. Normals come from the file, or are
    computed (angle-weighted smooth) when it has none; UVs come from the file
    or from --unwrap. The output keeps POSITION, NORMAL and TEXCOORD_0, adds a
    TANGENT (VEC4, w = +-1) and splits vertices only where the tangent frame
    differs. Materials are not copied.

    Exit codes: 0 ok, 1 bad input or unreadable file, 2 usage error.
    """
    from envtool.core.tangents.mikktspace import angle_weighted_normals, vertex_tangents
    from envtool.io.meshes import GLTF_EXTENSIONS, load_mesh, split_corners, unwrap_uvs, write_gltf

    if output_path.suffix.lower() not in GLTF_EXTENSIONS:
        raise ParameterError(f"--output must end in .glb or .gltf; got {output_path.name!r}")
    if input_path.exists() and output_path.exists() and os.path.samefile(input_path, output_path):
        raise ParameterError(
            f"--output {str(output_path)!r} is the input file; choose another output path"
        )
    mesh = load_mesh(input_path)
    if unwrap:
        mesh = unwrap_uvs(mesh)
    if mesh.uvs is None:
        raise InvalidInputError(
            "the mesh has no texture coordinates, and tangents follow the UVs; add --unwrap "
            "to generate UVs with xatlas",
            path=str(input_path),
        )
    normals = mesh.normals
    normals_source = mesh.normals_source
    if normals is None:
        normals = angle_weighted_normals(mesh.positions, mesh.faces)
        normals_source = "computed"
    result = vertex_tangents(mesh.positions, normals, mesh.uvs, mesh.faces, method=method)
    rep = result.report
    corners = mesh.faces.reshape(-1)
    corner_positions = mesh.positions[corners]
    corner_uvs = mesh.uvs[corners]
    # weld on the values as written (float32), so that equal frames become one vertex
    written = [
        corner_positions,
        result.normals.astype(np.float32),
        corner_uvs.astype(np.float32),
        result.tangents.astype(np.float32),
    ]
    first, out_faces = split_corners(*written)
    write_gltf(
        output_path,
        corner_positions[first],
        result.normals[first],
        corner_uvs[first],
        result.tangents[first],
        out_faces,
        generator="envtool tangents",
    )
    summary = {
        "input": str(input_path),
        "output": str(output_path),
        "method": method,
        "triangles": rep.triangles,
        "corners": rep.corners,
        "vertices_in": int(len(mesh.positions)),
        "vertices_out": int(len(first)),
        "welded_vertices": rep.welded_vertices,
        "degenerate_triangles": rep.degenerate_triangles,
        "zero_uv_area_triangles": rep.zero_uv_area_triangles,
        "mirrored_triangles": rep.mirrored_triangles,
        "default_tangent_corners": rep.default_tangent_corners,
        "repaired_normals": rep.repaired_normals,
        "max_abs_tangent_dot_normal": rep.max_abs_tangent_dot_normal,
        "normals": normals_source,
        "uvs": mesh.uvs_source,
        "problems": rep.problems(),
    }
    if as_json:
        click.echo(json.dumps(summary, indent=2))
    elif show_report:
        width = max(len(k) for k in summary)
        for key, value in summary.items():
            if key == "problems":
                value = "; ".join(value) if value else "none"
            elif isinstance(value, float):
                value = f"{value:.3g}"
            click.echo(f"{key.replace('_', ' '):<{width}}  {value}")
    else:
        problems = summary["problems"]
        click.echo(
            f"wrote {output_path}: {rep.triangles} triangles, {len(first)} vertices, "
            f"{method} tangents" + (f" ({len(problems)} problem(s): --report)" if problems else "")
        )
