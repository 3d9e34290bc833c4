"""Files of ``envtool ibl``: any source ``convert`` reads, as a cube; the results, written.

Sources: a lat-long, sphere or angular map, six face files (a folder or a
``{face}`` template), a cross or strip image, or a KTX2/DDS cube (its level 0).
Outputs: a cube mip chain as ``.ktx2``, ``.dds`` or image files from a template
with ``{face}`` and ``{mip}``; the BRDF table as ``.exr``, 16-bit ``.png`` or
RG16F ``.ktx2``; spherical harmonics as JSON.
"""

from __future__ import annotations

import contextlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from envtool.core import conventions
from envtool.core._shared.arrays import count_nonfinite, fix_nonfinite
from envtool.core.cube import layouts, projections
from envtool.core.cube.sampling import sample_cube
from envtool.core.ibl.chain import area_mip
from envtool.errors import InvalidInputError, ParameterError
from envtool.io import cubes, dds, images, ktx2
from envtool.io.atomic import atomic_path, check_writable

__all__ = [
    "SOURCES",
    "Source",
    "read_source",
    "cube_output_kind",
    "check_cube_output",
    "write_cube_chain",
    "check_lut_output",
    "write_lut",
    "write_sh",
]

CUBE_LAYOUTS = ("faces", *layouts.LAYOUTS)
SOURCES = ("auto", "latlong", "sphere", "angular", *CUBE_LAYOUTS, "ktx2", "dds")
_ASPECTS = {2.0: "latlong", 4 / 3: "hcross", 3 / 4: "vcross", 6.0: "hstrip", 1 / 6: "vstrip"}


@dataclass
class Source:
    """A source read as a cube at the output size."""

    faces: np.ndarray  # (6, size, size, 3) float32
    projection: str
    paths: list[str]
    is_float: bool
    nonfinite_fixed: int
    peak: float


def _detect(path: str, shape: tuple[int, int]) -> str:
    height, width = shape
    if height == width:
        raise ParameterError(
            "a square image may be a sphere map or an angular map; say which with "
            "--from sphere or --from angular",
            path=path,
        )
    for aspect, name in _ASPECTS.items():
        if abs(width / height - aspect) < 1e-9:
            return name
    raise InvalidInputError(
        f"aspect ratio {width}x{height} matches no projection (lat-long 2:1, cross 4:3 or 3:4, "
        "strip 6:1 or 1:6); pass --from to say what it is",
        path=path,
    )


def _resize_cube(faces: np.ndarray, size: int) -> np.ndarray:
    n = faces.shape[1]
    while n > size and n % 2 == 0 and n // 2 >= size:
        faces = area_mip(faces)
        n //= 2
    if n == size:
        return faces
    k = max(1, -(-n // size))  # supersampling factor: at least one tap per source texel
    c = (np.arange(size * k) + 0.5) / (size * k) * 2 - 1
    tc, sc = np.meshgrid(c, c, indexing="ij")
    out = np.empty((6, size, size, faces.shape[3]), np.float32)
    padded = None
    for f in range(6):
        major, s_axis, t_axis = conventions.FACE_AXES[f]
        d = major + sc[..., None] * s_axis + tc[..., None] * t_axis
        values = sample_cube(faces, d.astype(np.float32), padded=padded)
        out[f] = values.reshape(size, k, size, k, -1).mean(axis=(1, 3))
    return out


def _rgb(pixels: np.ndarray, alpha: int | None) -> np.ndarray:
    if alpha is not None:
        pixels = np.delete(pixels, alpha, axis=-1)
    if pixels.shape[-1] == 1:
        pixels = np.repeat(pixels, 3, axis=-1)
    return np.ascontiguousarray(pixels[..., :3], dtype=np.float32)


def read_source(
    path: str,
    size: int,
    *,
    source: str = "auto",
    latlong_convention: str = conventions.DEFAULT_LATLONG_CONVENTION,
    fix: bool = False,
) -> Source:
    """Read ``path`` and resample it to an area-filtered ``(6, size, size, 3)`` cube."""
    if source not in SOURCES:
        raise ParameterError(f"unknown source {source!r}; use one of {', '.join(SOURCES)}")
    extension = Path(path).suffix.lower()
    if source == "auto" and extension in (".ktx2", ".dds"):
        source = extension[1:]
    if source == "auto" and ("{face}" in path or os.path.isdir(path)):
        source = "faces"
    alpha = None
    if source in ("ktx2", "dds"):
        levels = ktx2.read_ktx2(path) if source == "ktx2" else dds.read_dds(path)
        pixels, is_float, paths, alpha = levels[0], True, [path], 3
    elif source in CUBE_LAYOUTS:
        cube = cubes.read_cube(path, layout=None if source == "faces" else source)
        pixels, is_float, paths, alpha = (
            cube.faces,
            cube.is_float,
            list(cube.paths),
            cube.alpha_channel,
        )
    else:
        image = images.read_image(path)
        pixels, is_float, paths, alpha = image.pixels, image.is_float, [path], image.alpha_channel
        if source == "auto":
            source = _detect(path, pixels.shape[:2])
        height, width = pixels.shape[:2]
        if source in CUBE_LAYOUTS:
            pixels = layouts.unpack_layout(pixels, source)
        elif source == "latlong" and width != 2 * height:
            raise InvalidInputError(f"a lat-long map must be 2:1, got {width}x{height}", path=path)
        elif source in ("sphere", "angular") and width != height:
            raise InvalidInputError(
                f"a {source} map must be square, got {width}x{height}", path=path
            )
    bad = count_nonfinite(pixels)
    if bad and not fix:
        raise InvalidInputError(
            f"{bad} sample(s) are NaN or infinite; pass --fix-nonfinite to replace them "
            "(+inf by the largest finite value, NaN by the mean)",
            path=path,
        )
    if bad:
        pixels = fix_nonfinite(pixels)
    pixels = _rgb(pixels, alpha)
    if pixels.ndim == 4:
        faces = _resize_cube(pixels, size)
    else:
        faces = projections.projection_to_cube(
            pixels, source, size, filter="auto", convention=latlong_convention
        )
    return Source(faces, source, paths, is_float, bad, float(pixels.max(initial=0.0)))


def cube_output_kind(path: str) -> str:
    """``ktx2``, ``dds`` or ``images`` (a template with ``{face}`` and ``{mip}``)."""
    extension = Path(path).suffix.lower()
    if extension in (".ktx2", ".dds"):
        return extension[1:]
    if "{face}" in path:
        return "images"
    raise ParameterError(
        f"cannot write a cube chain with the extension {extension or '(none)'!r}: use .ktx2, "
        ".dds, or an image template with {face} and {mip} (sky_{face}_{mip}.exr)",
        path=path,
    )


def _image_paths(template: str, levels: int) -> list[str]:
    if levels > 1 and "{mip}" not in template:
        raise ParameterError(
            "an image template for a mip chain needs {mip} as well as {face}", path=template
        )
    return [
        template.replace("{face}", token).replace("{mip}", str(mip))
        for mip in range(levels)
        for token in conventions.FACE_TOKENS
    ]


def check_cube_output(path: str, levels: int) -> list[str]:
    """Refuse an unwritable cube output now; return the files it stands for."""
    kind = cube_output_kind(path)
    paths = [path] if kind != "images" else _image_paths(path, levels)
    for p in paths:
        check_writable(p)
        if kind == "images":
            images.check_write_options(p, colorspace="linear")
    return paths


def write_cube_chain(path: str, levels: list[np.ndarray], *, float32: bool = False) -> list[str]:
    """Write a chain (level 0 first) as KTX2, DDS or face images; all files or none."""
    kind = cube_output_kind(path)
    if kind == "ktx2":
        ktx2.write_ktx2(path, levels, float32=float32)
        return [path]
    if kind == "dds":
        dds.write_dds(path, levels, float32=float32)
        return [path]
    paths = _image_paths(path, len(levels))
    options = dict(float_type="float" if float32 else "half", colorspace="linear")
    with contextlib.ExitStack() as stack:
        temporaries = [stack.enter_context(atomic_path(p)) for p in paths]
        for index, temporary in enumerate(temporaries):
            mip, face = divmod(index, 6)
            images.write_image(temporary, levels[mip][face], **options)
    return paths


def check_lut_output(path: str) -> str:
    extension = Path(path).suffix.lower()
    if extension not in (".exr", ".png", ".ktx2"):
        raise ParameterError(
            f"cannot write the BRDF table as {extension or '(none)'!r}: use .exr, .png (16-bit) "
            "or .ktx2 (RG16F)",
            path=path,
        )
    check_writable(path)
    return extension


def write_lut(path: str, lut: np.ndarray, *, float32: bool = False) -> None:
    """The BRDF table: R = scale A, G = bias B (and B = 0 in EXR and PNG)."""
    extension = check_lut_output(path)
    if extension == ".ktx2":
        ktx2.write_ktx2_image(path, lut, float32=float32)
        return
    rgb = np.concatenate([lut, np.zeros(lut.shape[:2] + (1,), np.float32)], -1)
    if extension == ".png":
        images.write_image(path, np.clip(rgb, 0, 1), bits=16, colorspace="data")
    else:
        images.write_image(path, rgb, float_type="float" if float32 else "half", colorspace="data")


def write_sh(path: str, document: dict) -> None:
    if Path(path).suffix.lower() != ".json":
        raise ParameterError("spherical harmonics are written as .json", path=path)
    with atomic_path(path) as temporary, open(temporary, "w", encoding="utf-8") as f:
        f.write(json.dumps(document, indent=2, allow_nan=False) + "\n")
