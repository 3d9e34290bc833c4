"""Checking one asset: read it, decide its kind, run its rules (one worker's job).

:func:`check_asset` runs in the calling process, in a local worker process or
on a Dask worker: it gets a :class:`envtool.io.discovery.CheckTask` (paths and
settings), reads the files itself, and returns a small
:class:`~envtool.pipelines.check_report.AssetReport` (no pixels). Errors
reading a file become a report with status ``error``.

Memory: one image is read once, as data; the rules of a lat-long map of
8/16-bit integers look its codes up in a table of sRGB-decoded values, block by
block (:func:`envtool.core.check.latlong.latlong_statistics`), so a 6000 x 3000
JPEG costs the float32 image the reader returns (216 MB) and blocks of a few MB.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from envtool.errors import EnvtoolError, InvalidInputError
from envtool.io.discovery import MESH_EXTENSIONS, CheckTask
from envtool.pipelines.check_report import AssetReport

__all__ = ["check_asset"]


def _status(results) -> str:
    return "failed" if any(not r.passed and r.severity == "error" for r in results) else "passed"


def check_asset(task: CheckTask) -> AssetReport:
    """Read one asset, decide its kind if not known, and run its rules."""
    try:
        task.path.encode("utf-8")
    except UnicodeEncodeError:
        shown = task.display.encode("utf-8", "surrogateescape").decode("utf-8", "replace")
        return AssetReport(
            shown,
            "",
            "error",
            (),
            "the file name is not valid UTF-8, which the image and mesh readers cannot "
            "open; rename the file",
        )
    if task.skip_reason:
        return AssetReport(task.display, "", "skipped", (), task.skip_reason)
    if task.problem:
        return _broken(task)
    try:
        return _check(task)
    except EnvtoolError as exc:
        message = exc.message if exc.path in (None, task.path) else str(exc)
        return AssetReport(task.display, task.kind or "", "error", (), message)
    except MemoryError:
        return AssetReport(
            task.display, task.kind or "", "error", (), "not enough memory to read this asset"
        )


def _broken(task: CheckTask) -> AssetReport:
    if task.kind == "cube":
        from envtool.core.check.registry import result

        missing = task.problem.count(" (")
        square = result("cube.faces_square", False, missing, 0, task.problem)
        return AssetReport(task.display, "cube", "failed", (square,), "cube map (face files)")
    return AssetReport(task.display, task.kind or "", "error", (), task.problem)


def _options(task: CheckTask) -> tuple[dict, set, dict, dict]:
    from envtool.io.check_config import DEFAULT_SETTINGS

    s = task.settings or DEFAULT_SETTINGS
    skip = set(s.get("skip_rules") or ())
    thresholds = dict(s.get("thresholds") or {})
    size_opts = {"sizes": s.get("sizes"), "max_size": s.get("max_size")}
    return s, skip, thresholds, size_opts


def _check(task: CheckTask) -> AssetReport:
    path = task.path
    ext = Path(path).suffix.lower()
    if task.kind == "mesh" or (task.kind is None and ext in MESH_EXTENSIONS):
        return _check_mesh(task)
    if task.kind == "cube" or os.path.isdir(path) or "{face}" in path:
        return _check_cube(task)
    return _check_image(task)


def _check_image(task: CheckTask) -> AssetReport:
    from envtool.core.check.kinds import detect_image_kind
    from envtool.io.images import read_image

    s, skip, thresholds, size_opts = _options(task)
    image = read_image(task.path, colorspace="data")
    if task.kind:
        kind, why = task.kind, "configured"
    else:
        kind, why = detect_image_kind(
            image.pixels, is_float=image.is_float, name=os.path.basename(task.path)
        )
    if kind is None:
        return AssetReport(task.display, "", "skipped", (), why)
    if kind == "cube":
        del image
        return _check_cube(task)
    desc = (
        f"{image.width}x{image.height}, {image.channels} ch, {image.bits}-bit"
        f"{' float' if image.is_float else ''}"
    )
    if kind == "normal":
        return _check_normal(task, image, desc, why)
    from envtool.core.check.latlong import latlong_rules
    from envtool.core.colour import srgb_code_lut

    # 8/16-bit files are sRGB colour, as read_image(colorspace="auto") decodes them:
    # the rules look the stored codes up in the table instead of a decoded copy
    lut = None if image.is_float else srgb_code_lut(min(int(image.bits), 16))
    results = latlong_rules(
        image.pixels,
        alpha_channel=image.alpha_channel,
        codes_lut=lut,
        power_of_two=bool(s.get("power_of_two")),
        thresholds=thresholds,
        skip=skip,
        **size_opts,
    )
    return AssetReport(
        task.display, kind, _status(results), tuple(results), f"lat-long map ({desc})"
    )


def _check_normal(task, image, desc, why) -> AssetReport:
    from envtool.core.check.normals import normal_map_rules, rule_normal_content
    from envtool.io.headers import colour_tags

    s, skip, thresholds, size_opts = _options(task)
    if image.channels < 3:
        results = [rule_normal_content(image.pixels)]
    else:
        results = normal_map_rules(
            image.pixels,
            bits=image.bits,
            colour_tags=colour_tags(task.path),
            expected=s.get("normal_convention", "opengl"),
            power_of_two=bool(s.get("power_of_two")),
            thresholds=thresholds,
            skip=skip,
            **size_opts,
        )
    return AssetReport(
        task.display, "normal", _status(results), tuple(results), f"normal map ({desc}; {why})"
    )


def _read_container(path: str, reader):
    # level 0 of a KTX2/DDS cube (float RGBA, linear), as a CubeImage
    from envtool.io.cubes import CubeImage

    kind = reader.__name__.rsplit(".", 1)[-1]  # "ktx2" or "dds"
    levels = getattr(reader, f"read_{kind}")(path)
    header = getattr(reader, f"read_{kind}_header")(path)
    # RGBA16F or RGBA32F: KTX2 names the sample size, DDS the DXGI format (10 or 2)
    bits = (
        8 * header["type_size"]
        if "type_size" in header
        else 16
        if header.get("dxgi_format") == 10
        else 32
    )
    faces = np.ascontiguousarray(levels[0], dtype=np.float32)
    layout = f"{os.path.splitext(path)[1][1:].upper()}, {len(levels)} level(s)"
    names = ("R", "G", "B", "A")[: faces.shape[-1]]
    alpha = 3 if faces.shape[-1] == 4 else None
    return CubeImage(faces, names, alpha, bits, True, (path,), layout, "linear")


def _read_cube_linear(path: str, *, colorspace: str, layout: str | None):
    """``read_cube(path, colorspace=colorspace)``; for ``"auto"`` on 8/16-bit faces without
    alpha, the faces are read as data and their codes looked up in the sRGB table
    (:func:`envtool.core.colour.srgb_code_lut`), the same numbers without importing
    colour-science in every worker process (about a second each)."""
    from envtool.core.check.common import row_blocks
    from envtool.core.colour import srgb_code_lut
    from envtool.io.cubes import read_cube
    from envtool.io.discovery import container_reader

    reader = container_reader(path)
    if reader is not None:
        return _read_container(path, reader)
    if colorspace != "auto":
        return read_cube(path, colorspace=colorspace, layout=layout)
    cube = read_cube(path, colorspace="data", layout=layout)
    only_float = all(p.lower().endswith((".exr", ".hdr")) for p in cube.paths)
    if cube.is_float and only_float:
        return cube  # float files hold linear values: data is what "auto" reads
    if cube.is_float or cube.alpha_channel is not None or cube.bits > 16:
        return read_cube(path, colorspace="auto", layout=layout)  # the reader's own rules
    # a 16-bit table is exact for 8-bit codes too: code / 255 = (257 code) / 65535
    lut = srgb_code_lut(cube.bits)
    top = np.float32(len(lut) - 1)
    flat = cube.faces.reshape(-1, cube.faces.shape[-1])
    for rows in row_blocks(flat.shape[0], flat.shape[1]):
        block = flat[rows]
        codes = np.rint(block * top).astype(np.int32)
        np.clip(codes, 0, len(lut) - 1, out=codes)
        block[...] = lut[codes]
    cube.colorspace = "srgb"
    return cube


def _check_cube(task: CheckTask) -> AssetReport:
    from envtool.core.check.cube import cube_rules, rule_cube_faces_square
    from envtool.io.cubes import cube_face_paths
    from envtool.io.headers import image_shape

    s, skip, thresholds, size_opts = _options(task)
    layout = s.get("layout")
    try:
        cube = _read_cube_linear(
            task.path,
            colorspace=s.get("colorspace") or "auto",
            layout=None if layout in (None, "auto") else layout,
        )
    except InvalidInputError as exc:
        if os.path.isdir(task.path) or "{face}" in task.path:
            try:
                shapes = [image_shape(p) for p in cube_face_paths(task.path)]
            except InvalidInputError:
                shapes = [None]
            if None not in shapes and "cube.faces_square" not in skip:
                square = rule_cube_faces_square([sh[:2] for sh in shapes])
                if not square.passed:
                    return AssetReport(task.display, "cube", "failed", (square,), exc.message)
        raise
    face_shapes = [cube.faces.shape[1:3]] * 6 if cube.layout == "faces" else None
    results = cube_rules(
        cube.faces,
        face_shapes=face_shapes,
        alpha_channel=cube.alpha_channel,
        power_of_two=bool(s.get("power_of_two")),
        thresholds=thresholds,
        skip=skip,
        **size_opts,
    )
    depth = f"{cube.bits}-bit{' float' if cube.is_float else ''}"
    return AssetReport(
        task.display,
        "cube",
        _status(results),
        tuple(results),
        f"cube map ({cube.layout}, {cube.size}x{cube.size} faces, {depth})",
    )


def _check_mesh(task: CheckTask) -> AssetReport:
    from envtool.core.check.meshes import mesh_rules
    from envtool.io.meshes import GLTF_EXTENSIONS, load_mesh

    _, skip, thresholds, _ = _options(task)
    path = task.path
    tangents = None
    missing_some = False
    if Path(path).suffix.lower() in GLTF_EXTENSIONS:
        from envtool.io.gltf.flatten import read_triangles

        prims = read_triangles(path)
        if not prims:
            return AssetReport(task.display, "mesh", "skipped", (), "no triangle primitives")
        # TANGENT is asked for where a material reads a map in tangent space (what
        # envtool tangents writes), and checked wherever it is stored
        prims = [p for p in prims if p.needs_tangents or "TANGENT" in p.attributes]
        if not prims:
            return AssetReport(
                task.display,
                "mesh",
                "skipped",
                (),
                "no material uses a normal map and no primitive has TANGENT: "
                "no tangent space to check",
            )
        pos, nrm, uvs, tan, faces = [], [], [], [], []
        offset = 0
        for p in prims:
            a = p.attributes
            pos.append(a["POSITION"])
            nrm.append(a.get("NORMAL"))
            uv = a.get("TEXCOORD_0")
            uvs.append(None if uv is None else np.stack([uv[:, 0], 1.0 - uv[:, 1]], axis=1))
            tan.append(a.get("TANGENT"))
            faces.append(p.faces + offset)
            offset += len(a["POSITION"])
        positions = np.concatenate(pos)
        faces_all = np.concatenate(faces)
        normals = np.concatenate(nrm) if all(n is not None for n in nrm) else None
        uv_all = np.concatenate(uvs) if all(u is not None for u in uvs) else None
        tangents = np.concatenate(tan) if all(t is not None for t in tan) else None
        missing_some = tangents is None and any(t is not None for t in tan)
    else:
        mesh = load_mesh(path)
        positions, normals, uv_all, faces_all = mesh.positions, mesh.normals, mesh.uvs, mesh.faces
    if uv_all is None and tangents is None:
        return AssetReport(
            task.display,
            "mesh",
            "skipped",
            (),
            "a mesh without UVs or TANGENT has no tangent space to check",
        )
    results = mesh_rules(
        positions, normals, uv_all, faces_all, tangents, thresholds=thresholds, skip=skip
    )
    desc = f"mesh ({len(faces_all)} triangles, {len(positions)} vertices"
    desc += ", TANGENT on some primitives only)" if missing_some else ")"
    return AssetReport(task.display, "mesh", _status(results), tuple(results), desc)
