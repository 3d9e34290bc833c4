"""``preview tangents``: a mesh shaded through its tangent frames, the frames drawn, a verdict."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from envtool.core._shared.arrays import count_nonfinite
from envtool.errors import ParameterError
from envtool.pipelines.preview import common
from envtool.pipelines.report import json_number

__all__ = ["PreviewTangentsReport", "preview_tangents", "MESH_VIEWS", "CAMERA_LIGHT"]

#: viewing directions of ``preview tangents`` (front, three-quarter from above, back)
MESH_VIEWS = (
    ("front", (0.0, 0.0, -1.0)),
    ("above", (-0.6, -0.7, -0.5)),
    ("back", (0.0, -0.2, 1.0)),
)

#: direction towards the light in camera space (x right, y up, z towards the viewer):
#: a key light over the viewer's left shoulder, so that every view, the back one
#: included, is lit from the side it is seen from
CAMERA_LIGHT = (-0.45, 0.7, 0.55)

#: frames ``--tangents`` takes
TANGENT_SOURCES = ("auto", "file", "mikktspace", "lengyel")

#: bytes per view pixel while a view is rasterised and compared (rounded up), and
#: per triangle of the mesh (corner frames, UVs, the raster's candidates)
_BYTES_PER_VIEW_PIXEL = 200
_BYTES_PER_TRIANGLE = 1200


@dataclass
class PreviewTangentsReport:
    """What ``envtool preview tangents`` found; ``as_dict()`` is its ``--json``.

    Attributes
    ----------
    mesh : str
    triangles : int
    tangents : {"file", "mikktspace", "lengyel"}
        The frames the mesh was shaded with.
    normal_map : str or None
        None: a procedural pattern of round bumps.
    views : list of dict
        Per view: coverage, and when the frames are not envtool's MikkTSpace
        ones, FLIP and PSNR against a render with them.
    mirrored_triangles : int
    sheet : str or None
    sheet_pixels : ndarray or None
        ``(H, W, 3)`` uint8 sRGB (not in ``as_dict()``).
    """

    mesh: str
    triangles: int
    tangents: str
    normal_map: str | None
    views: list[dict[str, Any]]
    mirrored_triangles: int
    sheet: str | None
    sheet_pixels: np.ndarray | None = field(default=None, repr=False)

    def as_dict(self) -> dict[str, Any]:
        return {
            "mesh": self.mesh,
            "triangles": self.triangles,
            "tangents": self.tangents,
            "normal_map": self.normal_map,
            "views": self.views,
            "mirrored_triangles": self.mirrored_triangles,
            "sheet": self.sheet,
        }


def camera_light(camera) -> np.ndarray:
    """World direction towards :data:`CAMERA_LIGHT` for ``camera``."""
    return camera.rotation @ np.asarray(CAMERA_LIGHT, dtype=np.float64)


def _mesh_with_tangents(path: str):
    """Positions, faces, per-vertex normals and UVs (v up), and the file's TANGENT (or None).

    A glTF file is read once through :func:`envtool.io.gltf.read_triangles` (the one
    flattener, hardened against malformed files); other formats by
    :func:`envtool.io.meshes.load_mesh`.
    """
    from envtool.core.tangents.mikktspace import angle_weighted_normals
    from envtool.errors import MeshIOError
    from envtool.io.gltf import GLTF_EXTENSIONS, read_triangles
    from envtool.io.meshes import load_mesh

    file_tangents = None
    if str(path).lower().endswith(GLTF_EXTENSIONS):
        prims = read_triangles(path)
        if not prims:
            raise MeshIOError("the file has no triangle primitives", path=str(path))
        counts = [len(p.attributes["POSITION"]) for p in prims]
        offsets = np.cumsum([0, *counts[:-1]])
        positions = np.concatenate([p.attributes["POSITION"] for p in prims])
        faces = np.concatenate([p.faces + o for p, o in zip(prims, offsets, strict=True)])
        has = {
            name: all(name in p.attributes for p in prims)
            for name in ("NORMAL", "TEXCOORD_0", "TANGENT")
        }
        normals = np.concatenate([p.attributes["NORMAL"] for p in prims]) if has["NORMAL"] else None
        uvs = None
        if has["TEXCOORD_0"]:
            uvs = np.concatenate([p.attributes["TEXCOORD_0"] for p in prims])
            uvs = np.stack([uvs[:, 0], 1.0 - uvs[:, 1]], axis=1)  # glTF v down -> v up
        if has["TANGENT"]:
            file_tangents = np.concatenate([p.attributes["TANGENT"] for p in prims])
    else:
        mesh = load_mesh(path)
        positions, faces, normals, uvs = mesh.positions, mesh.faces, mesh.normals, mesh.uvs
    if uvs is None:
        raise MeshIOError(
            "the mesh has no UVs, so it cannot wear a normal map; give it UVs "
            "(envtool tangents can unwrap it)",
            path=str(path),
        )
    if faces.shape[0] == 0:
        raise MeshIOError("the mesh has no triangles", path=str(path))
    bad = count_nonfinite(positions) + (0 if normals is None else count_nonfinite(normals))
    if bad:
        raise MeshIOError(
            f"{bad} position or normal value(s) are NaN or infinite; fix the mesh (envtool "
            "tangents --fix-nonfinite replaces them) before previewing it",
            path=str(path),
        )
    if normals is None:
        normals = angle_weighted_normals(positions, faces)
    return positions, faces, normals, uvs, file_tangents


def preview_tangents(
    mesh: str | os.PathLike,
    *,
    normal_map: str | os.PathLike | None = None,
    normal_convention: str = "opengl",
    tangents: str = "auto",
    size: int = 512,
    output: str | os.PathLike | None = None,
    make_sheet: bool | None = None,
    progress: common.Progress | None = None,
) -> PreviewTangentsReport:
    """Shade a mesh through its tangent frames and draw the frames (T red, B green, N blue).

    Parameters
    ----------
    mesh : str or os.PathLike
        glTF/GLB, OBJ, PLY or OFF with UVs.
    normal_map : str or os.PathLike, optional
        Tangent-space normal map; default a procedural pattern of round bumps.
    normal_convention : {"opengl", "directx"}
        Green channel of ``normal_map``.
    tangents : {"auto", "file", "mikktspace", "lengyel"}
        Frames to shade with: the file's TANGENT (auto: when it has one), or
        envtool's MikkTSpace (Mikkelsen 2008) or Lengyel (2001) frames.
    size : int
        Width and height of each view, 16 to 4096.
    output : str or os.PathLike, optional
        Write the contact sheet here (PNG); refused when it is one of the inputs.
    make_sheet : bool, optional
        Compose the sheet into ``report.sheet_pixels``; default: when ``output`` is given.
    progress : callable, optional
        ``progress(done, total)`` after each view.

    Returns
    -------
    PreviewTangentsReport

    Notes
    -----
    Mirror seams with wrong tangents show as lighting breaks. When the frames are
    not envtool's MikkTSpace ones, each view is rendered with those too and
    compared (FLIP per view, its mean over the pixels the mesh covers). Each view
    is lit by a light fixed to the camera (:data:`CAMERA_LIGHT`), and back faces
    are lit as glTF's ``doubleSided`` materials are (the frame reversed), so the
    back view is lit like the front.
    """
    from envtool.core.render import mesh as render_mesh
    from envtool.core.render.mesh import procedural_bump_normals
    from envtool.core.render.scene import psnr_db
    from envtool.core.tangents.mikktspace import vertex_tangents
    from envtool.io.sheets import SheetCanvas, flip_error, magma

    mesh_name = os.fspath(mesh)
    map_name = None if normal_map is None else os.fspath(normal_map)
    size = common.check_size(size)
    if tangents not in TANGENT_SOURCES:
        raise ParameterError(f"--tangents {tangents!r}: choose one of {', '.join(TANGENT_SOURCES)}")
    if make_sheet is None:
        make_sheet = output is not None
    common.check_output(output, [mesh_name, map_name])
    positions, faces, normals, uvs, file_tangents = _mesh_with_tangents(mesh_name)
    sheet_bytes = SheetCanvas.estimate_bytes(len(MESH_VIEWS) * 4, size, size) if make_sheet else 0
    common.check_memory(
        size * size * _BYTES_PER_VIEW_PIXEL + faces.shape[0] * _BYTES_PER_TRIANGLE + sheet_bytes,
        f"preview tangents --size {size} of {faces.shape[0]} triangles",
    )
    if tangents == "file" and file_tangents is None:
        raise ParameterError(
            f"--tangents file: {mesh_name} has no TANGENT attribute; use --tangents mikktspace"
        )
    texture = (
        common.read_normal_map(map_name, normal_convention)
        if map_name is not None
        else procedural_bump_normals()
    )
    reference = vertex_tangents(positions, normals, uvs, faces, method="mikktspace")
    if tangents in ("auto", "file") and file_tangents is not None:
        used = "file"
        corner_tangents = file_tangents[faces].reshape(-1, 4)
        corner_normals = normals[faces].reshape(-1, 3)
    elif tangents == "lengyel":
        used = "lengyel"
        result = vertex_tangents(positions, normals, uvs, faces, method="lengyel")
        corner_tangents, corner_normals = result.tangents, result.normals
    else:
        used = "mikktspace"
        corner_tangents, corner_normals = reference.tangents, reference.normals
    corner_uvs = uvs[faces]
    corner_positions = positions[faces].reshape(-1, 3)
    extent = np.ptp(positions, axis=0).max() if positions.size else 1.0
    segments = render_mesh.frame_segments(
        corner_positions, corner_normals, corner_tangents, length=0.04 * float(extent or 1.0)
    )
    compare = used != "mikktspace"
    per_view = 4 if compare else 2
    canvas = None
    if make_sheet:
        title = f"envtool preview tangents {mesh_name}" + (
            f" --normal-map {map_name}" if map_name else " (procedural bumps)"
        )
        title += f": {faces.shape[0]} triangles shaded through {used} frames"
        canvas = SheetCanvas(len(MESH_VIEWS) * per_view, size, size, columns=per_view, title=title)

    def shade(frame_normals, frame_tangents, camera):
        out = render_mesh.render_normal_mapped(
            positions,
            faces,
            frame_normals.reshape(-1, 3, 3),
            frame_tangents.reshape(-1, 3, 4),
            corner_uvs,
            texture,
            camera,
            light=camera_light(camera),
            two_sided=True,
        )
        return out, common.background_grey(out.mask, out.shading)

    views = []
    for index, (name, forward) in enumerate(MESH_VIEWS):
        camera = render_mesh.frame_camera(positions, forward, size=size)
        shaded, picture = shade(corner_normals, corner_tangents, camera)
        record: dict[str, Any] = {
            "view": name,
            "coverage": json_number(round(float(shaded.mask.mean()), 6)),
        }
        cell = index * per_view
        if canvas is not None:
            canvas.place(cell, picture, f"{name}: shaded through the {used} frames")
            with_frames = render_mesh.draw_frames(picture, *segments, camera, shaded.buffer)
            canvas.place(cell + 1, with_frames, f"{name}: frames, T red, B green, N blue")
            del with_frames
        if compare:
            ref, ref_picture = shade(reference.normals, reference.tangents, camera)
            _, flip_max, flip_map = flip_error(ref_picture, picture)
            covered = shaded.mask | ref.mask  # the background would dilute the mean
            flip_mean = float(flip_map[covered].mean()) if covered.any() else 0.0
            record.update(
                flip_mean_vs_mikktspace=json_number(round(flip_mean, 6)),
                flip_max_vs_mikktspace=json_number(round(flip_max, 6)),
                psnr_db_vs_mikktspace=json_number(round(psnr_db(ref_picture, picture), 6)),
            )
            if canvas is not None:
                canvas.place(cell + 2, ref_picture, f"{name}: envtool's MikkTSpace frames")
                canvas.place(
                    cell + 3,
                    magma(flip_map),
                    f"{name}: FLIP {flip_mean:.4f} on the mesh, max {flip_max:.3f}",
                    scale_bar=(1.0, "FLIP"),
                )
        views.append(record)
        if progress is not None:
            progress(index + 1, len(MESH_VIEWS))
    if canvas is not None and output is not None:
        canvas.write(output)
    return PreviewTangentsReport(
        mesh=mesh_name,
        triangles=int(faces.shape[0]),
        tangents=used,
        normal_map=map_name,
        views=views,
        mirrored_triangles=int(reference.report.mirrored_triangles),
        sheet=None if output is None else os.fspath(output),
        sheet_pixels=None if canvas is None else canvas.pixels,
    )
