"""``envtool ibl``: a source environment to engine-ready image-based lighting.

One call reads any source ``convert`` reads, resamples it to an area-filtered
cube at ``size``, and writes what an engine needs for the split sum of Karis
(2013): the GGX-prefiltered specular chain (KTX2, DDS or face images), and on
request the irradiance cube, the spherical harmonics and the BRDF table. See
``docs/ibl.md``.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from envtool.core import conventions
from envtool.core.ibl import brdf, diffuse, specular
from envtool.errors import ParameterError
from envtool.io.atomic import refuse_overwriting_inputs
from envtool.pipelines import ibl_files
from envtool.pipelines.report import json_number

__all__ = ["IblReport", "ibl", "MAX_BYTES"]

#: the run is refused when its arrays would need more than this (bytes)
MAX_BYTES = 12 * 2**30
#: bytes per level-0 texel the prefilter holds at once (chains, padded quads, result):
#: about 360 measured (218 MiB peak for the whole process at 256^2), rounded up
_BYTES_PER_TEXEL = 400


@dataclass
class IblReport:
    """What ``envtool ibl`` did; ``as_dict()`` is what ``--json`` prints."""

    input: str
    source: str
    outputs: dict[str, list[str]]
    size: int
    quality: str
    format: str
    levels: list[dict[str, Any]]
    irradiance_size: int | None
    sh_window: str | None
    sh_ringing: float | None
    sh_radiance: list[list[float]] | None
    warnings: list[str] = field(default_factory=list)
    nonfinite_fixed: int = 0
    seconds: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return {
            "input": self.input,
            "source": self.source,
            "outputs": self.outputs,
            "size": self.size,
            "quality": self.quality,
            "format": self.format,
            "levels": self.levels,
            "irradiance_size": self.irradiance_size,
            "sh_window": self.sh_window,
            "sh_ringing": None if self.sh_ringing is None else json_number(self.sh_ringing),
            "sh_radiance": self.sh_radiance,
            "warnings": self.warnings,
            "nonfinite_fixed": self.nonfinite_fixed,
            "seconds": round(self.seconds, 3),
        }

    def summary(self) -> str:
        written = sum(len(v) for v in self.outputs.values())
        return (
            f"wrote {self.outputs['specular'][0]}"
            + (f" and {written - 1} more file(s)" if written > 1 else "")
            + f": {len(self.levels)} levels from {self.size}x{self.size}, {self.quality} quality, "
            f"{self.seconds:.2f} s"
        )


def _check_power_of_two(name: str, value, low: int, high: int) -> int:
    if isinstance(value, float) and not math.isfinite(value):
        raise ParameterError(f"{name} must be a power of two, got {value}")
    value = int(value)
    if value < low or value > high or value & (value - 1):
        raise ParameterError(f"{name} must be a power of two from {low} to {high}, got {value}")
    return value


def _sh_document(radiance: np.ndarray, window: str) -> tuple[dict, float]:
    irradiance = diffuse.sh_irradiance(radiance, window=window)

    def rows(c):
        return [[float(v) for v in row] for row in c]

    ringing = diffuse.sh_ringing(irradiance)
    document = {
        "basis": "real spherical harmonics, Ramamoorthi and Hanrahan 2001",
        "order": list(diffuse.SH_NAMES),
        "axes": "x, y, z world axes of envtool docs/conventions.md, +Y up",
        "window": window,
        "radiance": rows(radiance * diffuse.sh_window(window)[:, None]),
        "irradiance": rows(irradiance),
        "irradiance_over_pi": rows(irradiance / np.pi),
        "ringing": ringing,
    }
    return document, ringing


def ibl(
    input: str | os.PathLike,
    output: str | os.PathLike,
    *,
    size: int = 256,
    irradiance: str | os.PathLike | None = None,
    irradiance_size: int = 32,
    sh: str | os.PathLike | None = None,
    sh_window: str = "none",
    brdf_lut: str | os.PathLike | None = None,
    brdf_lut_size: int = 128,
    quality: str = "default",
    float32: bool = False,
    source: str = "auto",
    latlong_convention: str = conventions.DEFAULT_LATLONG_CONVENTION,
    fix_nonfinite: bool = False,
    progress=None,
) -> IblReport:
    """Prefiltered specular, irradiance, SH and BRDF table of an environment, written to files.

    Parameters
    ----------
    input : path
        A lat-long, sphere or angular map, six faces (folder or ``{face}``
        template), a cross or strip, or a KTX2/DDS cube.
    output : path
        ``.ktx2``, ``.dds`` or an image template with ``{face}`` and ``{mip}``:
        the specular chain, level ``i`` at perceptual roughness ``i / (L - 1)``.
    size : int, keyword-only
        Face size of level 0, a power of two from 4 (refused above ``MAX_BYTES``
        of estimated memory: 4096 is); the chain ends at 4x4.
    irradiance : path, optional, keyword-only
        Cube of ``E / pi`` (``.ktx2``, ``.dds`` or a ``{face}`` image template).
    irradiance_size : int, keyword-only
    sh : path, optional, keyword-only
        JSON of the 9 SH coefficients (``"radiance"``, ``"irradiance"``,
        ``"irradiance_over_pi"``).
    sh_window : {"none", "hann", "lanczos", "nonnegative"}, keyword-only
    brdf_lut : path, optional, keyword-only
        The split-sum table: ``.exr``, 16-bit ``.png`` or RG16F ``.ktx2``.
    brdf_lut_size : int, keyword-only
    quality : {"draft", "default", "high", "reference"}, keyword-only
    float32 : bool, keyword-only
        32-bit floats in KTX2/DDS/EXR instead of half.
    source : str, keyword-only
        What ``input`` is (``auto``: by extension and aspect ratio).
    latlong_convention : str, keyword-only
    fix_nonfinite : bool, keyword-only
        Replace NaN/Inf samples instead of refusing the input.

    Returns
    -------
    IblReport

    References
    ----------
    Karis (2013), "Real shading in Unreal Engine 4"; Křivánek and Colbert
    (2008); Ramamoorthi and Hanrahan (2001).
    """
    started = time.perf_counter()
    input, output = os.fspath(input), os.fspath(output)
    size = _check_power_of_two("--size", size, 4, 4096)
    irradiance_size = _check_power_of_two("--irradiance-size", irradiance_size, 1, 256)
    if not 1 <= int(brdf_lut_size) <= 4096:
        raise ParameterError(f"--brdf-lut-size must be 1-4096, got {brdf_lut_size}")
    specular.quality_settings(quality)
    diffuse.sh_window(sh_window)
    need = 6 * size * size * _BYTES_PER_TEXEL
    if need > MAX_BYTES:
        raise ParameterError(
            f"--size {size} needs about {need / 2**30:.1f} GiB (the limit is "
            f"{MAX_BYTES / 2**30:.0f} GiB); use a smaller --size"
        )
    count = specular.level_count(size)
    outputs = {"specular": ibl_files.check_cube_output(output, count)}
    if irradiance is not None:
        outputs["irradiance"] = ibl_files.check_cube_output(os.fspath(irradiance), 1)
    if sh is not None:
        if not os.fspath(sh).lower().endswith(".json"):
            raise ParameterError("spherical harmonics are written as .json", path=os.fspath(sh))
        outputs["sh"] = [os.fspath(sh)]
    if brdf_lut is not None:
        ibl_files.check_lut_output(os.fspath(brdf_lut))
        outputs["brdf_lut"] = [os.fspath(brdf_lut)]
    everything = [p for paths in outputs.values() for p in paths]
    if len(set(map(os.path.abspath, everything))) != len(everything):
        raise ParameterError("two outputs share a path; give each its own file")

    src = ibl_files.read_source(
        input, size, source=source, latlong_convention=latlong_convention, fix=fix_nonfinite
    )
    refuse_overwriting_inputs(everything, src.paths)
    warnings = []
    if not src.is_float:
        warnings.append(
            f"{input}: the source is not a float (HDR) image: clipped highlights make poor "
            "lighting; use an EXR or HDR panorama"
        )
    if not float32 and src.peak > 65504:
        warnings.append(
            f"{input}: radiance up to {src.peak:.3g} exceeds half floats (65504): level 0 is "
            "clamped there; pass --float to keep it"
        )
    levels = specular.prefilter_specular(src.faces, quality=quality, progress=progress)
    rough = specular.level_roughness(len(levels))
    ibl_files.write_cube_chain(output, levels, float32=float32)
    level_rows = [
        {"level": i, "size": int(lv.shape[1]), "roughness": round(r, 6)}
        for i, (lv, r) in enumerate(zip(levels, rough, strict=True))
    ]
    if irradiance is not None:
        cube = diffuse.irradiance_cube(src.faces, size=irradiance_size)
        ibl_files.write_cube_chain(os.fspath(irradiance), [cube], float32=float32)
    ringing = radiance_rows = None
    if sh is not None:
        radiance = diffuse.sh_coefficients(src.faces)
        document, ringing = _sh_document(radiance, sh_window)
        ibl_files.write_sh(os.fspath(sh), document)
        radiance_rows = document["radiance"]
    if brdf_lut is not None:
        lut = brdf.brdf_lut(int(brdf_lut_size), quality=quality)
        ibl_files.write_lut(os.fspath(brdf_lut), lut, float32=float32)
    return IblReport(
        input=input,
        source=src.projection,
        outputs=outputs,
        size=size,
        quality=quality,
        format="float32" if float32 else "float16",
        levels=level_rows,
        irradiance_size=irradiance_size if irradiance is not None else None,
        sh_window=sh_window if sh is not None else None,
        sh_ringing=ringing,
        sh_radiance=radiance_rows,
        warnings=warnings,
        nonfinite_fixed=src.nonfinite_fixed,
        seconds=time.perf_counter() - started,
    )
