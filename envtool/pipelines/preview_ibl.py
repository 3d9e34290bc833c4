"""``envtool preview ibl``: spheres lit through the prefiltered files beside brute-force truth.

See ``envtool.core.render.ibl`` for what each row shows. Scores are computed
on tone-mapped images (one exposure for the whole sheet, from the brute-force
spheres): PSNR and FLIP (OpenImageIO's ``ImageBufAlgo.FLIP_diff``, LDR,
Andersson et al. 2020) over each sphere's pixels.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from envtool.core.ibl import brdf, diffuse
from envtool.core.ibl.chain import CubeChain
from envtool.core.render import ibl as render
from envtool.core.render.scene import tone_map
from envtool.errors import InvalidInputError, ParameterError
from envtool.io import dds, images, ktx2
from envtool.io.atomic import check_writable, refuse_overwriting_inputs
from envtool.pipelines.report import json_number

__all__ = ["PreviewIblReport", "preview_ibl", "ROUGHNESS"]

ROUGHNESS = (0.0, 0.25, 0.5, 0.75, 1.0)


@dataclass
class PreviewIblReport:
    """Scores per sphere; ``as_dict()`` is what ``--json`` prints."""

    specular: str
    output: str
    exposure_ev: float
    spheres: list[dict[str, Any]]
    max_flip: float | None
    passed: bool
    seconds: float

    def as_dict(self) -> dict[str, Any]:
        return {
            "specular": self.specular,
            "output": self.output,
            "exposure_ev": round(self.exposure_ev, 4),
            "spheres": self.spheres,
            "max_flip": self.max_flip,
            "passed": self.passed,
            "seconds": round(self.seconds, 3),
        }

    def summary(self) -> str:
        worst = max(self.spheres, key=lambda s: s["flip_mean"])
        return (
            f"wrote {self.output}: {len(self.spheres)} spheres, worst mean FLIP "
            f"{worst['flip_mean']:.4f} ({worst['material']}, r = {worst['roughness']})"
            + ("" if self.passed else f" above --max-flip {self.max_flip}")
        )


def _read_cube_chain(path: str) -> list[np.ndarray]:
    extension = Path(path).suffix.lower()
    if extension == ".ktx2":
        return [lv[..., :3] for lv in ktx2.read_ktx2(path)]
    if extension == ".dds":
        return [lv[..., :3] for lv in dds.read_dds(path)]
    raise ParameterError(
        f"preview ibl reads .ktx2 or .dds cube chains, not {extension or '(none)'!r}", path=path
    )


def _read_lut(path: str) -> np.ndarray:
    if Path(path).suffix.lower() == ".ktx2":
        return ktx2.read_ktx2_image(path)[..., :2]
    pixels = images.read_image(path, colorspace="data").pixels
    if pixels.shape[2] < 2:
        raise InvalidInputError("a BRDF table needs two channels (R = A, G = B)", path=path)
    return pixels[..., :2]


def _flip(reference: np.ndarray, test: np.ndarray) -> np.ndarray:
    import OpenImageIO as oiio

    result = oiio.ImageBufAlgo.FLIP_diff(
        oiio.ImageBuf(np.ascontiguousarray(reference)),
        oiio.ImageBuf(np.ascontiguousarray(test)),
        hdr=0,
    )
    if result.has_error:  # pragma: no cover - OpenImageIO failure
        raise InvalidInputError(f"FLIP failed: {result.geterror()}")
    return np.asarray(result.get_pixels(oiio.FLOAT))[..., 0].astype(np.float32)


def _write_sheet(output: str, panels: dict, name: str) -> None:
    """Rows brute force, split sum and FLIP (magma, 0 to 1) per material; columns roughness."""
    from envtool.io.sheets import SheetCanvas, magma

    kinds = ("brute force", "split sum", "FLIP")
    cells, labels = [], []
    for material in ("metallic", "dielectric"):
        for row, kind in enumerate(kinds):
            for r in ROUGHNESS:
                panel = panels[(material, r)][row]
                cells.append(magma(panel) if kind == "FLIP" else panel)
                labels.append(f"{material} r={r:g} {kind}")
    height, width = cells[0].shape[:2]
    canvas = SheetCanvas(
        len(cells),
        height,
        width,
        columns=len(ROUGHNESS),
        title=f"envtool preview ibl {name}",
        caption_lines=SheetCanvas.caption_lines_for(labels, width),
    )
    for index, (cell, label) in enumerate(zip(cells, labels, strict=True)):
        canvas.place(index, cell, label)
    if Path(output).suffix.lower() == ".png":
        canvas.write(output)
    else:
        from envtool.core.colour import srgb_to_linear

        images.write_image(output, srgb_to_linear(canvas.pixels / np.float32(255)))


def _psnr(reference: np.ndarray, test: np.ndarray) -> float:
    mse = float(np.mean((reference - test) ** 2))
    return math.inf if mse == 0 else 10 * math.log10(1.0 / mse)


def preview_ibl(
    specular: str | os.PathLike,
    output: str | os.PathLike,
    *,
    irradiance: str | os.PathLike | None = None,
    brdf_lut: str | os.PathLike | None = None,
    source: str | os.PathLike | None = None,
    diameter: int = 64,
    max_flip: float | None = None,
) -> PreviewIblReport:
    """Render the sphere sheet of a prefiltered chain and score it against brute force.

    Parameters
    ----------
    specular : path
        The ``.ktx2`` or ``.dds`` chain ``envtool ibl`` wrote.
    output : path
        The contact sheet (``.png``, ``.exr``, ...): rows metallic brute force,
        split sum, FLIP (magma, 0 to 1; Andersson et al. 2020); then the same for
        the dielectric; columns roughness 0, 0.25, 0.5, 0.75, 1; each panel
        captioned underneath (``envtool.io.sheets.SheetCanvas``).
    irradiance, brdf_lut : path, optional, keyword-only
        The files ``envtool ibl`` wrote; computed from the chain when absent.
    source : path, optional, keyword-only
        The environment to integrate by brute force (anything ``envtool ibl``
        reads); default level 0 of the chain (the area-filtered source).
    diameter : int, keyword-only
        Sphere size in pixels (8-512).
    max_flip : float, optional, keyword-only
        ``passed`` is False when a sphere's mean FLIP exceeds it.
    """
    started = time.perf_counter()
    specular, output = os.fspath(specular), os.fspath(output)
    if not 8 <= int(diameter) <= 512:
        raise ParameterError(f"--diameter must be 8-512, got {diameter}")
    if max_flip is not None and not (math.isfinite(max_flip) and 0 <= max_flip <= 1):
        raise ParameterError(f"--max-flip must be in [0, 1], got {max_flip}")
    check_writable(output)
    images.check_write_options(output)
    inputs = [p for p in (specular, irradiance, brdf_lut, source) if p is not None]
    refuse_overwriting_inputs([output], inputs)
    chain = _read_cube_chain(specular)
    if irradiance is not None:
        irradiance_faces = _read_cube_chain(os.fspath(irradiance))[0]
    else:
        irradiance_faces = diffuse.irradiance_cube(chain[0], size=32)
    lut = _read_lut(os.fspath(brdf_lut)) if brdf_lut is not None else brdf.brdf_lut(64)
    if source is not None:
        from envtool.pipelines.ibl_files import read_source

        truth_faces = read_source(os.fspath(source), chain[0].shape[1]).faces
    else:
        truth_faces = chain[0]
    view = render.sphere_view(int(diameter))
    spec_chain = CubeChain(chain)
    irr_chain = CubeChain([irradiance_faces])
    rendered = []
    for r in ROUGHNESS:
        metal_ref, dielectric_ref = render.shade_brute_force(view, truth_faces, r)
        for material, ref in (("metallic", metal_ref), ("dielectric", dielectric_ref)):
            test = render.shade_split_sum(
                view, spec_chain, irr_chain, lut, r, material == "metallic"
            )
            rendered.append((material, r, ref, test))
    peak = np.percentile(np.concatenate([ref[view.mask] for _, _, ref, _ in rendered]), 95)
    exposure = float(np.log2(0.8 / max(float(peak), 1e-12)))
    spheres, panels = [], {}
    for material, r, ref, test in rendered:
        ref_d = tone_map(ref, exposure_ev=exposure)
        test_d = tone_map(test, exposure_ev=exposure)
        error = _flip(ref_d, test_d)
        spheres.append(
            {
                "material": material,
                "roughness": r,
                "psnr": json_number(round(_psnr(ref_d[view.mask], test_d[view.mask]), 3)),
                "flip_mean": round(float(error[view.mask].mean()), 6),
                "flip_max": round(float(error[view.mask].max()), 6),
            }
        )
        panels[(material, r)] = (ref_d, test_d, error * view.mask)
    _write_sheet(output, panels, Path(specular).name)
    passed = max_flip is None or all(s["flip_mean"] <= max_flip for s in spheres)
    return PreviewIblReport(
        specular, output, exposure, spheres, max_flip, passed, time.perf_counter() - started
    )
