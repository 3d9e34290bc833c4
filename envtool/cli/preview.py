"""``envtool preview``: render assets on the CPU and turn each render into a verdict.

Subcommands:

``preview cube CUBE [--against SOURCE]``
    A skybox and a mirror sphere from six views (a face, cube edges and cube
    corners). With ``--against``, the same views rendered straight from the
    source lat-long / sphere / angular map, a FLIP error map, and per view
    PSNR and FLIP (OpenImageIO's ``ImageBufAlgo.FLIP_diff``); ``--max-flip``
    makes it a gate.
``preview normals NORMALMAP --height HEIGHT [--strength k ...]``
    The height map shaded as its exact triangulated geometry beside a flat
    surface wearing the normal map, under four lights (one grazing); per-light
    RMSE, PSNR and FLIP; a warning when the green channel runs against the
    height; a lit torus wearing the map through envtool's tangents.
``preview tangents MESH [--normal-map MAP]``
    The mesh rasterised and lit through its tangent frames, the frames drawn
    as lines composited with "over"; compared with envtool's MikkTSpace frames
    when other frames are shaded.

Every run can write one PNG contact sheet (``-o``) and print its figures as
JSON (``--json``). See ``docs/preview.md``.

Exit codes: 0 ok, 1 a failed gate or bad input, 2 usage error.
"""

from __future__ import annotations

import json
import math

import click
import numpy as np

from envtool.errors import InvalidInputError, ParameterError

__all__ = ["preview", "flip_error"]


def flip_error(reference: np.ndarray, test: np.ndarray) -> tuple[float, float, np.ndarray]:
    """LDR FLIP between two display-linear images, by OpenImageIO.

    Parameters
    ----------
    reference, test : ndarray, shape ``(H, W, 3)``, float32, display-linear ``[0, 1]``
        OpenImageIO's FLIP takes linear values and applies the sRGB curve itself
        (measured: a 0.01 step near black scores higher than one near white).

    Returns
    -------
    mean, max : float
        Mean and largest per-pixel FLIP error, in ``[0, 1]`` (0 is identical).
    error_map : ndarray, shape ``(H, W)``, float32

    Notes
    -----
    ``ImageBufAlgo.FLIP_diff(ref, test, hdr=0)`` with OpenImageIO's default
    viewing condition (pixels per degree) and no tone mapping (the inputs are
    already tone mapped by :func:`envtool.core.render.scene.tone_map`).
    """
    import OpenImageIO as oiio

    ref_buf = oiio.ImageBuf(np.ascontiguousarray(reference, dtype=np.float32))
    test_buf = oiio.ImageBuf(np.ascontiguousarray(test, dtype=np.float32))
    result = oiio.ImageBufAlgo.FLIP_diff(ref_buf, test_buf, hdr=0)
    if result.has_error:  # pragma: no cover - OpenImageIO failure
        raise InvalidInputError(f"FLIP failed: {result.geterror()}")
    error_map = np.asarray(result.get_pixels(oiio.FLOAT))[..., 0].astype(np.float32)
    return float(error_map.mean()), float(error_map.max()), error_map


def _json_number(x: float):
    return None if not math.isfinite(x) else round(float(x), 6)


def _write_sheet(path: str, sheet: np.ndarray) -> None:
    from envtool.io.images import write_image

    if not str(path).lower().endswith(".png"):
        raise ParameterError(f"-o {path!r}: the contact sheet is a PNG; give a name ending in .png")
    write_image(path, sheet, bits=8, colorspace="srgb")


def _check_output(output: str | None) -> None:
    """Refuse a sheet path that cannot be written, before any rendering."""

    from envtool.io.atomic import check_writable

    if output is None:
        return
    if not str(output).lower().endswith(".png"):
        raise ParameterError(
            f"-o {output!r}: the contact sheet is a PNG; give a name ending in .png"
        )
    check_writable(output)


def _source_projection(shape, projection: str, path: str) -> str:
    height, width = shape[:2]
    if projection != "auto":
        if projection in ("sphere", "angular") and height != width:
            raise InvalidInputError(
                f"a {projection} map must be square, this one is {width}x{height}", path=path
            )
        return projection
    if width == 2 * height:
        return "latlong"
    if width == height:
        raise ParameterError(
            f"--against {path}: a square image may be a sphere map or an angular map; "
            "pass --source-projection sphere or --source-projection angular"
        )
    raise InvalidInputError(
        f"cannot tell the projection of a {width}x{height} image (a lat-long map is 2:1); "
        "pass --source-projection",
        path=path,
    )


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
@click.option(
    "--convention",
    default="cmft",
    show_default=True,
    help="Lat-long convention of SOURCE (see docs/conventions.md).",
)
@click.option(
    "--max-flip",
    type=click.FloatRange(0, 1),
    default=None,
    help="Exit 1 when the mean FLIP of any view is above this (needs --against).",
)
@click.option(
    "--exposure",
    type=float,
    default=0.0,
    show_default=True,
    help="Exposure in EV (stops) before tone mapping.",
)
@click.option(
    "--tone",
    type=click.Choice(["clip", "aces"]),
    default="clip",
    show_default=True,
    help="Tone mapping to display: clip, or the ACES filmic fit.",
)
@click.option(
    "--size",
    type=click.IntRange(16, 4096),
    default=512,
    show_default=True,
    help="Width and height of each view in pixels.",
)
@click.option(
    "-o", "--output", default=None, metavar="SHEET.png", help="Write the contact sheet here (PNG)."
)
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON on stdout.")
def preview_cube(
    cube, source, source_projection, convention, max_flip, exposure, tone, size, output, as_json
):
    """Skybox + mirror sphere of CUBE from six views (faces, edges, corners).

    CUBE is anything `envtool convert` writes or reads as a cube map. With
    --against SOURCE the views are also rendered from SOURCE directly and
    compared (PSNR on display values, FLIP by OpenImageIO).
    """
    from envtool.core.conventions import get_latlong_convention
    from envtool.core.cube.sampling import pad_cube, sample_cube, sample_projection
    from envtool.core.render import scene as render
    from envtool.core.render import sheet as render_sheet
    from envtool.io.cubes import read_cube

    if max_flip is not None and source is None:
        raise ParameterError("--max-flip needs --against SOURCE (there is nothing to compare with)")
    _check_output(output)
    if not math.isfinite(exposure):
        raise ParameterError(f"--exposure {exposure}: give a finite number of stops")
    faces = _as_rgb(np.asarray(read_cube(cube).faces, dtype=np.float32))
    padded = pad_cube(faces, 2, mode="gpu")  # filter as GPUs do: adjacent texels, corner means

    def cube_lookup(d):
        return sample_cube(faces, d, padded=padded)

    source_lookup = None
    if source is not None:
        from envtool.io.images import read_image

        image = _as_rgb(read_image(source).pixels)
        projection = _source_projection(image.shape, source_projection, source)
        conv = get_latlong_convention(convention)

        def source_lookup(d):
            return sample_projection(image, projection, d, convention=conv)

    views, panels, labels = [], [], []
    for view in render.PREVIEW_VIEWS:
        camera = render.view_camera(view, size=size)
        shown = render.tone_map(
            render.render_mirror_sphere(cube_lookup, camera).radiance,
            exposure_ev=exposure,
            operator=tone,
        )
        record = {"view": view.name, "forward": list(view.forward)}
        panels.append(shown)
        labels.append(f"{view.name} cube")
        if source_lookup is not None:
            reference = render.tone_map(
                render.render_mirror_sphere(source_lookup, camera).radiance,
                exposure_ev=exposure,
                operator=tone,
            )
            flip_mean, flip_max, flip_map = flip_error(reference, shown)
            psnr = render.psnr_db(reference, shown)
            record.update(
                psnr_db=_json_number(psnr),
                flip_mean=_json_number(flip_mean),
                flip_max=_json_number(flip_max),
            )
            panels += [reference, render_sheet.error_heat(flip_map)]
            labels += [f"{view.name} source", f"FLIP {flip_mean:.4f} PSNR {psnr:.1f}"]
        views.append(record)

    worst = max((v["flip_mean"] for v in views), default=None) if source else None
    passed = max_flip is None or (worst is not None and worst <= max_flip)
    if output is not None:
        per_view = 3 if source_lookup is not None else 1
        # one column per view: cube render, source render, FLIP map underneath each other
        order = [i * per_view + k for k in range(per_view) for i in range(len(views))]
        sheet = render_sheet.contact_sheet(
            [panels[i] for i in order],
            [labels[i] for i in order],
            columns=len(views) if per_view > 1 else 3,
            label_scale=max(1, size // 256),
            title=f"envtool preview cube {cube}" + (f" against {source}" if source else ""),
        )
        _write_sheet(output, sheet)
    summary = {
        "cube": str(cube),
        "against": source,
        "size": size,
        "exposure_ev": exposure,
        "tone": tone,
        "views": views,
        "worst_flip_mean": worst,
        "max_flip": max_flip,
        "passed": passed,
        "sheet": output,
    }
    if as_json:
        click.echo(json.dumps(summary, indent=2))
    elif not source:
        click.echo(
            f"{cube}: {len(views)} views rendered"
            + (f", sheet {output}" if output else " (give -o SHEET.png to see them)")
        )
    else:
        for v in views:
            figures = ""
            if source:
                psnr = "inf" if v["psnr_db"] is None else f"{v['psnr_db']:.2f}"
                figures = (
                    f"  PSNR {psnr:>6} dB  FLIP mean {v['flip_mean']:.4f}  max {v['flip_max']:.4f}"
                )
            click.echo(f"{v['view']:<16}{figures}")
    if not passed:
        click.echo(
            f"envtool: error: {cube}: mean FLIP {worst:.4f} is above --max-flip "
            f"{max_flip}; look at the sheet for the view that fails",
            err=True,
        )
        click.get_current_context().exit(1)


def _as_rgb(pixels: np.ndarray) -> np.ndarray:
    """The first three channels, or the first channel three times (grey, grey + alpha)."""
    if pixels.shape[-1] >= 3:
        return pixels[..., :3]
    return np.repeat(pixels[..., :1], 3, axis=-1)


def _torus_pair(normals, height, strength, size):
    """The lecture's "snake donut" wearing the normal map, and wearing envtool's own
    normal map of the height, both through envtool's MikkTSpace tangents.

    Returns the two display-linear pictures ``(size, size, 3)`` and the FLIP mean
    between them over the torus's pixels.
    """
    from envtool.core.normals.height import height_to_normals
    from envtool.core.render import mesh as render_mesh
    from envtool.core.render.raster import torus_mesh
    from envtool.core.tangents.mikktspace import vertex_tangents

    mesh = torus_mesh()
    frames = vertex_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.faces)
    camera = render_mesh.frame_camera(mesh.positions, (0.0, -0.6, -1.0), size=size)
    pictures, masks = [], []
    for texture in (normals, height_to_normals(height, strength=strength)):
        out = render_mesh.render_normal_mapped(
            mesh.positions,
            mesh.faces,
            frames.normals.reshape(-1, 3, 3),
            frames.tangents.reshape(-1, 3, 4),
            mesh.uvs[mesh.faces],
            texture,
            camera,
        )
        pictures.append(
            (np.where(out.mask[..., None], out.shading[..., None], 0.18) * np.ones(3)).astype(
                np.float32
            )
        )
        masks.append(out.mask)
    flip_map = flip_error(pictures[1], pictures[0])[2]
    covered = masks[0] | masks[1]
    return pictures[0], pictures[1], float(flip_map[covered].mean())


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
    help="Height scale k (z = k h, one texel = 1 unit); repeat to compare several. "
    "Default: fitted to the normal map's red channel.",
)
@click.option(
    "--convention",
    type=click.Choice(["opengl", "directx"]),
    default="opengl",
    show_default=True,
    help="Green channel of NORMALMAP: up (OpenGL) or down (DirectX).",
)
@click.option(
    "--size",
    type=click.IntRange(16, 4096),
    default=256,
    show_default=True,
    help="Largest panel size in the sheet (maps are box-filtered down to fit).",
)
@click.option(
    "-o", "--output", default=None, metavar="SHEET.png", help="Write the contact sheet here (PNG)."
)
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON on stdout.")
def preview_normals(normal_map, height_path, strengths, convention, size, output, as_json):
    """Shade HEIGHT as real displaced geometry beside a flat surface wearing NORMALMAP.

    Both are lit by the same four directional lights (45, 30, 15 and a grazing 5
    degrees of elevation, from four sides); the difference is the normal map's
    error, reported per light as RMSE and PSNR of the shading and FLIP. The sheet
    also shows a lit torus wearing NORMALMAP beside one wearing envtool's own
    normal map of HEIGHT, both through envtool's MikkTSpace tangents.
    """
    from envtool.core.render import normals as rn
    from envtool.core.render import sheet as render_sheet
    from envtool.io.images import read_image

    _check_output(output)
    for k in strengths:
        if not math.isfinite(k):
            raise ParameterError(f"--strength {k}: give a finite number")
    normals = _read_normal_map(normal_map, convention)
    height = read_image(height_path, colorspace="data").pixels[..., 0]
    if height.shape != normals.shape[:2]:
        raise InvalidInputError(
            f"the height map is {height.shape[1]}x{height.shape[0]} but the normal map "
            f"{normal_map} is {normals.shape[1]}x{normals.shape[0]}; give maps of the same size",
            path=height_path,
        )
    if not np.all(np.isfinite(height)):
        raise InvalidInputError(
            f"the height map holds {int(np.count_nonzero(~np.isfinite(height)))} NaN or "
            "infinite values; fix them first (envtool bake-normals --fix-nonfinite)",
            path=height_path,
        )
    fit = rn.fit_strength(height, normals)
    if not strengths:
        strengths = (fit.kx,)
    lights = rn.DEFAULT_LIGHTS
    flat = rn.normal_map_shading(normals, lights)
    records, shadings = [], []
    for k in strengths:
        geometry = rn.displaced_shading(height, lights, strength=k)
        err = rn.shading_error(geometry, flat)
        per_light = []
        for index, light in enumerate(lights):
            grey_ref = np.repeat(geometry[index][..., None], 3, axis=-1)
            grey_test = np.repeat(flat[index][..., None], 3, axis=-1)
            flip_mean = flip_error(grey_ref, grey_test)[0]
            per_light.append(
                {
                    "light": light.name,
                    "azimuth_deg": round(math.degrees(light.azimuth), 3),
                    "elevation_deg": round(math.degrees(light.elevation), 3),
                    "rmse": _json_number(err.rmse[index]),
                    "psnr_db": _json_number(err.psnr_db[index]),
                    "flip_mean": _json_number(flip_mean),
                }
            )
        records.append(
            {
                "strength": _json_number(k),
                "lights": per_light,
                "mean_rmse": _json_number(float(np.mean(err.rmse))),
            }
        )
        shadings.append(geometry)
    best = int(np.argmin([r["mean_rmse"] for r in records]))
    green_flipped = fit.ky < 0 < fit.kx
    torus_map, torus_height, torus_flip = _torus_pair(normals, height, strengths[best], size)
    if output is not None:
        geometry = shadings[best]
        panels, labels = [], []
        for index, light in enumerate(lights):
            diff = np.abs(geometry[index] - flat[index])
            panels += [
                render_sheet.downsample_to(geometry[index], size),
                render_sheet.downsample_to(flat[index], size),
                render_sheet.error_heat(render_sheet.downsample_to(diff, size), vmax=0.25),
            ]
            rmse = records[best]["lights"][index]["rmse"]
            labels += [
                f"{light.name}: geometry k={strengths[best]:.3g}",
                f"{light.name}: normal map",
                f"error x4  RMSE {rmse:.4f}",
            ]
        panels += [torus_map, torus_height]
        labels += ["torus: normal map", f"torus: from height k={strengths[best]:.3g}"]
        sheet = render_sheet.contact_sheet(
            panels,
            labels,
            columns=3,
            label_scale=max(1, size // 256),
            title=f"envtool preview normals {normal_map} --height {height_path}",
        )
        _write_sheet(output, sheet)
    summary = {
        "normal_map": str(normal_map),
        "height": str(height_path),
        "convention": convention,
        "fitted_strength": {"kx": _json_number(fit.kx), "ky": _json_number(fit.ky)},
        "green_looks_flipped": bool(green_flipped),
        "strengths": records,
        "best_strength": records[best]["strength"],
        "torus_flip_mean_vs_height": _json_number(torus_flip),
        "sheet": output,
    }
    if as_json:
        click.echo(json.dumps(summary, indent=2))
    else:
        click.echo(f"fitted strength: kx {fit.kx:.4g} (red), ky {fit.ky:.4g} (green)")
        for record in records:
            for light in record["lights"]:
                click.echo(
                    f"k={record['strength']:<10g} {light['light']:<14} RMSE "
                    f"{light['rmse']:.4f}  PSNR {light['psnr_db']:6.2f} dB  "
                    f"FLIP {light['flip_mean']:.4f}"
                )
    if green_flipped:
        other = "directx" if convention == "opengl" else "opengl"
        click.echo(
            f"envtool: warning: {normal_map}: the green channel runs against the height "
            f"map (ky {fit.ky:.3g} < 0); it looks like a {other} map: try "
            f"--convention {other}",
            err=True,
        )


#: viewing directions of ``preview tangents`` (front, three-quarter from above, back)
MESH_VIEWS = (
    ("front", (0.0, 0.0, -1.0)),
    ("above", (-0.6, -0.7, -0.5)),
    ("back", (0.0, -0.2, 1.0)),
)


def _mesh_with_tangents(path: str):
    """Positions, faces, per-vertex normals and UVs, and the file's TANGENT (or None)."""
    from envtool.core.tangents.mikktspace import angle_weighted_normals
    from envtool.errors import MeshIOError
    from envtool.io.meshes import GLTF_EXTENSIONS, load_mesh, read_gltf

    mesh = load_mesh(path)
    file_tangents = None
    if str(path).lower().endswith(GLTF_EXTENSIONS):
        prims = read_gltf(path)
        if all("TANGENT" in p.attributes for p in prims):
            file_tangents = np.concatenate([p.attributes["TANGENT"] for p in prims])
    if mesh.uvs is None:
        raise MeshIOError(
            "the mesh has no UVs, so it cannot wear a normal map; give it UVs "
            "(envtool tangents can unwrap it)",
            path=str(path),
        )
    if mesh.faces.shape[0] == 0:
        raise MeshIOError("the mesh has no triangles", path=str(path))
    normals = mesh.normals
    if normals is None:
        normals = angle_weighted_normals(mesh.positions, mesh.faces)
    return mesh.positions, mesh.faces, normals, mesh.uvs, file_tangents


def _read_normal_map(path: str, convention: str) -> np.ndarray:
    from envtool.core.normals.height import decode_normals
    from envtool.io.images import read_image

    encoded = read_image(path, colorspace="data").pixels
    if encoded.shape[2] < 3:
        raise InvalidInputError(
            f"a normal map needs 3 channels (RGB), this one has {encoded.shape[2]}", path=path
        )
    bad = int(np.count_nonzero(~np.isfinite(encoded[..., :3]).all(axis=-1)))
    if bad:
        raise InvalidInputError(f"{bad} texels of the normal map are NaN or infinite", path=path)
    normals = decode_normals(encoded)
    if convention == "directx":
        normals = normals * np.array([1.0, -1.0, 1.0])
    return normals


@preview.command("tangents")
@click.argument("mesh")
@click.option(
    "--normal-map",
    default=None,
    metavar="MAP",
    help="Tangent-space normal map (default: a procedural pattern of round bumps).",
)
@click.option(
    "--convention",
    type=click.Choice(["opengl", "directx"]),
    default="opengl",
    show_default=True,
    help="Green channel of MAP: up (OpenGL) or down (DirectX).",
)
@click.option(
    "--tangents",
    "source",
    type=click.Choice(["auto", "file", "mikktspace", "lengyel"]),
    default="auto",
    show_default=True,
    help="Frames to shade with: the file's TANGENT (auto: when there is one) or envtool's own.",
)
@click.option(
    "--size",
    type=click.IntRange(16, 4096),
    default=512,
    show_default=True,
    help="Width and height of each view in pixels.",
)
@click.option(
    "-o", "--output", default=None, metavar="SHEET.png", help="Write the contact sheet here (PNG)."
)
@click.option("--json", "as_json", is_flag=True, help="Print the figures as JSON on stdout.")
def preview_tangents(mesh, normal_map, convention, source, size, output, as_json):
    """Shade MESH through its tangent frames and draw the frames (T red, B green, N blue).

    Mirror seams with wrong tangents show as lighting breaks. When the frames
    are not envtool's MikkTSpace ones, the same views are rendered with
    envtool's MikkTSpace frames too and compared (FLIP per view, the mean over
    the pixels the mesh covers).
    """
    from envtool.core.render import mesh as render_mesh
    from envtool.core.render import sheet as render_sheet
    from envtool.core.render.mesh import procedural_bump_normals
    from envtool.core.render.scene import psnr_db
    from envtool.core.tangents.mikktspace import vertex_tangents

    _check_output(output)
    positions, faces, normals, uvs, file_tangents = _mesh_with_tangents(mesh)
    if source == "file" and file_tangents is None:
        raise ParameterError(
            f"--tangents file: {mesh} has no TANGENT attribute; use --tangents mikktspace"
        )
    texture = (
        _read_normal_map(normal_map, convention)
        if normal_map is not None
        else procedural_bump_normals()
    )
    reference = vertex_tangents(positions, normals, uvs, faces, method="mikktspace")
    if source in ("auto", "file") and file_tangents is not None:
        used = "file"
        corner_tangents = file_tangents[faces].reshape(-1, 4)
        corner_normals = normals[faces].reshape(-1, 3)
    elif source == "lengyel":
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
    views, panels, labels = [], [], []
    for name, forward in MESH_VIEWS:
        camera = render_mesh.frame_camera(positions, forward, size=size)
        shaded = render_mesh.render_normal_mapped(
            positions,
            faces,
            corner_normals.reshape(-1, 3, 3),
            corner_tangents.reshape(-1, 3, 4),
            corner_uvs,
            texture,
            camera,
        )
        picture = np.where(shaded.mask[..., None], shaded.shading[..., None], 0.18) * np.ones(3)
        picture = picture.astype(np.float32)
        with_frames = render_mesh.draw_frames(picture, *segments, camera, shaded.buffer)
        record = {"view": name, "coverage": _json_number(float(shaded.mask.mean()))}
        panels += [picture, with_frames]
        labels += [f"{name}: {used} frames", f"{name}: T red B green N blue"]
        if compare:
            ref = render_mesh.render_normal_mapped(
                positions,
                faces,
                reference.normals.reshape(-1, 3, 3),
                reference.tangents.reshape(-1, 3, 4),
                corner_uvs,
                texture,
                camera,
            )
            ref_picture = (
                np.where(ref.mask[..., None], ref.shading[..., None], 0.18) * np.ones(3)
            ).astype(np.float32)
            _, flip_max, flip_map = flip_error(ref_picture, picture)
            covered = shaded.mask | ref.mask  # the background would dilute the mean
            flip_mean = float(flip_map[covered].mean()) if covered.any() else 0.0
            record.update(
                flip_mean_vs_mikktspace=_json_number(flip_mean),
                flip_max_vs_mikktspace=_json_number(flip_max),
                psnr_db_vs_mikktspace=_json_number(psnr_db(ref_picture, picture)),
            )
            panels += [ref_picture, render_sheet.error_heat(flip_map)]
            labels += [f"{name}: envtool mikktspace", f"FLIP {flip_mean:.4f}"]
        views.append(record)
    if output is not None:
        per_view = 4 if compare else 2
        sheet = render_sheet.contact_sheet(
            panels,
            labels,
            columns=per_view,
            label_scale=max(1, size // 256),
            title=f"envtool preview tangents {mesh}"
            + (f" --normal-map {normal_map}" if normal_map else " (procedural bumps)"),
        )
        _write_sheet(output, sheet)
    summary = {
        "mesh": str(mesh),
        "triangles": int(faces.shape[0]),
        "tangents": used,
        "normal_map": normal_map,
        "views": views,
        "mirrored_triangles": int(reference.report.mirrored_triangles),
        "sheet": output,
    }
    if as_json:
        click.echo(json.dumps(summary, indent=2))
    else:
        click.echo(f"{mesh}: {faces.shape[0]} triangles, {used} tangent frames")
        for v in views:
            extra = (
                f"  FLIP vs envtool mikktspace {v['flip_mean_vs_mikktspace']:.4f}"
                if compare
                else ""
            )
            click.echo(f"{v['view']:<8} coverage {v['coverage']:.3f}{extra}")


def _add_ibl() -> None:
    from envtool.cli.preview_ibl import preview_ibl

    preview.add_command(preview_ibl)


_add_ibl()
