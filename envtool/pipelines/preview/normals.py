"""``preview normals``: a normal map judged against the height map it stands for."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from envtool.errors import InvalidInputError, ParameterError
from envtool.pipelines.preview import common
from envtool.pipelines.report import json_number

__all__ = ["PreviewNormalsReport", "preview_normals", "FLIP_MAX_SIDE"]

#: FLIP is computed on the shadings box-filtered to at most this many pixels a
#: side: what a 512-pixel view of the map shows (OpenImageIO's FLIP costs about
#: half a second per megapixel on two cores; four lights at 2K would take 8 s)
FLIP_MAX_SIDE = 512

#: bytes per texel of the maps while they are compared (measured on a 2K pair,
#: rounded up), and per panel pixel of the sheet
_BYTES_PER_TEXEL = 120

#: strengths beyond this are refused (a slope of 1e6 per unit height is no surface)
MAX_STRENGTH = 1e6


@dataclass
class PreviewNormalsReport:
    """What ``envtool preview normals`` found; ``as_dict()`` is its ``--json``.

    Attributes
    ----------
    normal_map, height : str
    normal_convention : str
    fitted_strength : dict
        ``kx`` (from red) and ``ky`` (from green) least-squares strengths.
    green_looks_flipped : bool
        ``ky < 0 < kx``: the green channel runs against the height.
    strengths : list of dict
        Per strength asked for: per light RMSE, PSNR and FLIP of the normal map's
        shading against the displaced geometry's; their mean RMSE.
    best_strength : float
    torus_flip_mean_vs_height : float
    flip_resolution : list of int
        Width and height the FLIP figures were computed at.
    sheet : str or None
    sheet_pixels : ndarray or None
        ``(H, W, 3)`` uint8 sRGB (not in ``as_dict()``).
    """

    normal_map: str
    height: str
    normal_convention: str
    fitted_strength: dict[str, float | None]
    green_looks_flipped: bool
    strengths: list[dict[str, Any]]
    best_strength: float | None
    torus_flip_mean_vs_height: float | None
    flip_resolution: list[int]
    sheet: str | None
    sheet_pixels: np.ndarray | None = field(default=None, repr=False)

    def as_dict(self) -> dict[str, Any]:
        return {
            "normal_map": self.normal_map,
            "height": self.height,
            "normal_convention": self.normal_convention,
            "fitted_strength": self.fitted_strength,
            "green_looks_flipped": self.green_looks_flipped,
            "strengths": self.strengths,
            "best_strength": self.best_strength,
            "torus_flip_mean_vs_height": self.torus_flip_mean_vs_height,
            "flip_resolution": self.flip_resolution,
            "sheet": self.sheet,
        }


def _grey(values: np.ndarray) -> np.ndarray:
    return np.repeat(np.asarray(values, np.float32)[..., None], 3, axis=-1)


def _torus_pair(normals, height, strength, size):
    """A torus wearing the normal map, and one wearing envtool's normal map of the height.

    Both through envtool's MikkTSpace tangents (Mikkelsen 2008), lit by the same
    light. Returns the two display-linear pictures ``(size, size, 3)``, the FLIP
    map between them and its mean over the torus's pixels.
    """
    from envtool.core.normals.height import height_to_normals
    from envtool.core.render import mesh as render_mesh
    from envtool.core.render.raster import torus_mesh
    from envtool.core.tangents.mikktspace import vertex_tangents
    from envtool.io.sheets import flip_error

    mesh = torus_mesh()
    frames = vertex_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.faces)
    camera = render_mesh.frame_camera(mesh.positions, (0.0, -0.6, -1.0), size=size)
    # both maps at full resolution, looked up bilinearly (a GPU's base level, no mipmaps)
    textures = (normals, height_to_normals(height, strength=strength))
    pictures, masks = [], []
    for texture in textures:
        out = render_mesh.render_normal_mapped(
            mesh.positions,
            mesh.faces,
            frames.normals.reshape(-1, 3, 3),
            frames.tangents.reshape(-1, 3, 4),
            mesh.uvs[mesh.faces],
            texture,
            camera,
        )
        pictures.append(common.background_grey(out.mask, out.shading))
        masks.append(out.mask)
    flip_map = flip_error(pictures[1], pictures[0])[2]
    covered = masks[0] | masks[1]
    return pictures[0], pictures[1], flip_map, float(flip_map[covered].mean())


def preview_normals(
    normal_map: str | os.PathLike,
    *,
    height: str | os.PathLike,
    strengths: tuple[float, ...] | list[float] = (),
    normal_convention: str = "opengl",
    size: int = 256,
    output: str | os.PathLike | None = None,
    make_sheet: bool | None = None,
    progress: common.Progress | None = None,
) -> PreviewNormalsReport:
    """Shade a height map as real displaced geometry beside a flat surface wearing the normal map.

    Parameters
    ----------
    normal_map : str or os.PathLike
        Tangent-space normal map (RGB).
    height : str or os.PathLike
        The height (displacement) map it stands for, the same size.
    strengths : sequence of float
        Height scales ``k`` (``z = k h``, one texel is one unit) to compare, each
        shown in the sheet; default: the strength fitted to the red channel.
    normal_convention : {"opengl", "directx"}
        Green channel of the normal map: up (OpenGL) or down (DirectX).
    size : int
        Largest panel side in the sheet (maps are box-filtered down to fit), 16 to 4096.
    output : str or os.PathLike, optional
        Write the contact sheet here (PNG); refused when it is one of the inputs.
    make_sheet : bool, optional
        Compose the sheet into ``report.sheet_pixels``; default: when ``output`` is given.
    progress : callable, optional
        ``progress(done, total)`` after each strength and after the torus.

    Returns
    -------
    PreviewNormalsReport

    Notes
    -----
    Four directional lights (45, 30, 15 and a grazing 5 degrees of elevation,
    from four sides; :data:`envtool.core.render.normals.DEFAULT_LIGHTS`). RMSE and
    PSNR are computed at full resolution; FLIP (Andersson et al. 2020) on the
    shadings box-filtered to at most :data:`FLIP_MAX_SIDE` pixels a side.
    """
    from envtool.core.render import normals as rn
    from envtool.core.render import sheet as core_sheet
    from envtool.io.images import read_image
    from envtool.io.sheets import SheetCanvas, flip_error, magma

    normal_name, height_name = os.fspath(normal_map), os.fspath(height)
    size = common.check_size(size)
    strengths = tuple(float(k) for k in strengths)
    for k in strengths:
        if not math.isfinite(k) or abs(k) > MAX_STRENGTH:
            raise ParameterError(
                f"--strength {k}: give a finite number between -{MAX_STRENGTH:g} and "
                f"{MAX_STRENGTH:g}"
            )
    if make_sheet is None:
        make_sheet = output is not None
    common.check_output(output, [normal_name, height_name])
    normals = common.read_normal_map(normal_name, normal_convention)
    texels = normals.shape[0] * normals.shape[1]
    common.check_memory(
        texels * _BYTES_PER_TEXEL, f"preview normals of a {normals.shape[1]}x{normals.shape[0]} map"
    )
    heights = read_image(height_name, colorspace="data").pixels[..., 0]
    if heights.shape != normals.shape[:2]:
        raise InvalidInputError(
            f"the height map is {heights.shape[1]}x{heights.shape[0]} but the normal map "
            f"{normal_name} is {normals.shape[1]}x{normals.shape[0]}; give maps of the same size",
            path=height_name,
        )
    if not np.all(np.isfinite(heights)):
        raise InvalidInputError(
            f"the height map holds {int(np.count_nonzero(~np.isfinite(heights)))} NaN or "
            "infinite values; fix them first (envtool bake-normals --fix-nonfinite)",
            path=height_name,
        )
    fit = rn.fit_strength(heights, normals)
    if not strengths:
        strengths = (fit.kx,)
    lights = rn.DEFAULT_LIGHTS
    flat = rn.normal_map_shading(normals, lights)

    def shrink(shading):
        """The shading at FLIP's resolution, and at the panel's (from the first when they nest)."""
        for_flip = core_sheet.downsample_to(shading, FLIP_MAX_SIDE)
        nested = size <= FLIP_MAX_SIDE and shading.shape[0] % for_flip.shape[0] == 0
        panel = core_sheet.downsample_to(for_flip if nested else shading, size)
        return for_flip, panel

    shrunk = [shrink(shading) for shading in flat]
    flat_flip = [_grey(for_flip) for for_flip, _ in shrunk]
    flat_small = [panel for _, panel in shrunk]
    flip_resolution = [int(flat_flip[0].shape[1]), int(flat_flip[0].shape[0])]
    records, geometry_panels, flip_panels = [], [], []
    total = len(strengths) + 1
    for done, k in enumerate(strengths, start=1):
        geometry = rn.displaced_shading(heights, lights, strength=k)
        err = rn.shading_error(geometry, flat)
        per_light, panels, maps = [], [], []
        for index, light in enumerate(lights):
            geometry_flip, geometry_panel = shrink(geometry[index])
            flip_mean, _, flip_map = flip_error(_grey(geometry_flip), flat_flip[index])
            per_light.append(
                {
                    "light": light.name,
                    "azimuth_deg": round(math.degrees(light.azimuth), 3),
                    "elevation_deg": round(math.degrees(light.elevation), 3),
                    "rmse": json_number(round(float(err.rmse[index]), 6)),
                    "psnr_db": json_number(round(float(err.psnr_db[index]), 6)),
                    "flip_mean": json_number(round(flip_mean, 6)),
                }
            )
            if make_sheet:
                panels.append(geometry_panel)
                maps.append(core_sheet.downsample_to(flip_map, size))
        records.append(
            {
                "strength": json_number(k),
                "lights": per_light,
                "mean_rmse": json_number(round(float(np.mean(err.rmse)), 6)),
            }
        )
        geometry_panels.append(panels)
        flip_panels.append(maps)
        del geometry
        if progress is not None:
            progress(done, total)
    del flat, flat_flip
    best = int(np.argmin([r["mean_rmse"] for r in records]))
    green_flipped = fit.ky < 0 < fit.kx
    torus_map, torus_height, torus_flip_map, torus_flip = _torus_pair(
        normals, heights, strengths[best], size
    )
    if progress is not None:
        progress(total, total)

    canvas = None
    if make_sheet:
        columns = 1 + 2 * len(strengths)
        cell_h = max(size, flat_small[0].shape[0])
        cell_w = max(size, flat_small[0].shape[1])
        title = (
            f"envtool preview normals {normal_name} --height {height_name}: the flat surface "
            "wearing the normal map beside the height map's displaced geometry, under four "
            f"lights (fitted strength kx {fit.kx:.3g}, ky {fit.ky:.3g})"
        )
        canvas = SheetCanvas(
            len(lights) * columns + 3, cell_h, cell_w, columns=columns, title=title
        )
        for index, light in enumerate(lights):
            row = index * columns
            canvas.place(row, flat_small[index], f"light {light.name}: normal map")
            for s, k in enumerate(strengths):
                record = records[s]["lights"][index]
                canvas.place(row + 1 + 2 * s, geometry_panels[s][index], f"geometry k={k:.3g}")
                canvas.place(
                    row + 2 + 2 * s,
                    magma(flip_panels[s][index]),
                    f"k={k:.3g}: FLIP {record['flip_mean']:.4f}, RMSE {record['rmse']:.4f}",
                    scale_bar=(1.0, "FLIP"),
                )
        row = len(lights) * columns
        k_best = strengths[best]
        canvas.place(row, torus_map, "torus wearing the normal map")
        canvas.place(
            row + 1, torus_height, f"torus wearing envtool's map of the height, k={k_best:.3g}"
        )
        canvas.place(
            row + 2, magma(torus_flip_map), f"torus FLIP {torus_flip:.4f}", scale_bar=(1.0, "FLIP")
        )
        if output is not None:
            canvas.write(output)
    return PreviewNormalsReport(
        normal_map=normal_name,
        height=height_name,
        normal_convention=normal_convention,
        fitted_strength={"kx": json_number(round(fit.kx, 6)), "ky": json_number(round(fit.ky, 6))},
        green_looks_flipped=bool(green_flipped),
        strengths=records,
        best_strength=records[best]["strength"],
        torus_flip_mean_vs_height=json_number(round(torus_flip, 6)),
        flip_resolution=flip_resolution,
        sheet=None if output is None else os.fspath(output),
        sheet_pixels=None if canvas is None else canvas.pixels,
    )
