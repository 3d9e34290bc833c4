"""What ``convert`` decides before it reads pixels: projections, sizes, limits, templates.

Helpers of :mod:`envtool.pipelines.convert`; nothing here reads or writes files
besides looking at a path's name and a folder's existence.
"""

from __future__ import annotations

import math
import os

import numpy as np

from envtool.core import conventions
from envtool.core.colour import MAX_EXPOSURE_EV, TONEMAP_CURVES
from envtool.core.cube import projections
from envtool.errors import InvalidInputError, ParameterError
from envtool.io.cubes import CUBE_LAYOUTS

SOURCES = ("auto", "latlong", "sphere", "angular", *CUBE_LAYOUTS)
TARGETS = (*CUBE_LAYOUTS, "latlong", "sphere", "angular")
#: aspect ratio (width / height) -> projection, for ``source="auto"``
_ASPECTS = {2.0: "latlong", 4 / 3: "hcross", 3 / 4: "vcross", 6.0: "hstrip", 1 / 6: "vstrip"}
#: the largest face size or output height taken at all (memory is checked below that)
MAX_SIZE = 1 << 17


def is_face_spec(path: str) -> bool:
    """A ``{face}`` template or a folder of six face files."""
    return "{face}" in path or os.path.isdir(path)


def detect_source(path: str, shape: tuple[int, int]) -> str:
    """The input projection of a single image for ``source="auto"``, by aspect ratio."""
    height, width = shape
    if height == width:
        raise ParameterError(
            f"{path}: a square image ({width}x{height}) may be a sphere map or an angular map; "
            "say which with --from sphere or --from angular"
        )
    for aspect, name in _ASPECTS.items():
        if abs(width / height - aspect) < 1e-9:
            return name
    raise InvalidInputError(
        f"aspect ratio {width}x{height} matches no projection (lat-long 2:1, cross 4:3 or 3:4, "
        "strip 6:1 or 1:6); pass --from to say what it is",
        path=path,
    )


def check_aspect(path: str, source: str, shape: tuple[int, int]) -> None:
    height, width = shape
    if source == "latlong" and width != 2 * height:
        raise InvalidInputError(
            f"a lat-long map must be 2:1 (width = 2 x height), got {width}x{height}", path=path
        )
    if source in ("sphere", "angular") and width != height:
        raise InvalidInputError(f"a {source} map must be square, got {width}x{height}", path=path)


def check_options(*, source, target, size, filter, latlong_convention, exposure, tonemap) -> None:
    """Refuse bad option values before any file is opened (one line each)."""
    if source not in SOURCES:
        raise ParameterError(f"--from {source!r}: use one of {', '.join(SOURCES)}")
    if target is not None and target not in TARGETS:
        raise ParameterError(f"--to {target!r}: use one of {', '.join(TARGETS)}")
    if filter not in projections.RESAMPLE_FILTERS:
        raise ParameterError(
            f"--filter {filter!r}: use one of {', '.join(projections.RESAMPLE_FILTERS)}"
        )
    conventions.get_latlong_convention(latlong_convention)
    if size is not None:
        if (
            isinstance(size, bool)
            or not isinstance(size, (int, np.integer, float))
            or not math.isfinite(size)
            or int(size) != size
            or size < 1
        ):
            raise ParameterError(f"--size must be a positive integer, got {size!r}")
        if size > MAX_SIZE:
            raise ParameterError(
                f"--size {size:g} is beyond what any machine converts (at most {MAX_SIZE}); "
                "choose a smaller size"
            )
    if isinstance(exposure, bool) or not isinstance(exposure, (int, float, np.number)):
        raise ParameterError(f"--exposure must be a number of stops, got {exposure!r}")
    if not math.isfinite(exposure) or abs(exposure) > MAX_EXPOSURE_EV:
        raise ParameterError(
            f"--exposure {exposure!r}: give a finite number of stops between "
            f"-{MAX_EXPOSURE_EV:g} and {MAX_EXPOSURE_EV:g}"
        )
    if tonemap is not None and tonemap not in TONEMAP_CURVES:
        raise ParameterError(f"--tonemap {tonemap!r}: use one of {', '.join(TONEMAP_CURVES)}")
    if target in CUBE_LAYOUTS:
        check_cube_convention(latlong_convention)


def check_cube_convention(latlong_convention) -> None:
    """Refuse a lat-long preset whose world is Z-up for a cube output.

    A cube's face table is Y-up (OpenGL); a Z-up preset (``blender``) would put
    the sky on the +Z face, which no engine reads. The same picture in Y-up axes
    is the ``gltf`` preset (Blender's glTF exporter maps x, y, z to x, z, -y).
    """
    conv = conventions.get_latlong_convention(latlong_convention)
    up = conv.to_canonical @ np.array([0.0, 0.0, 1.0])  # world +Z in the canonical (Y-up) frame
    if np.allclose(up, [0.0, 1.0, 0.0]):
        raise ParameterError(
            f"--latlong-convention {conv.name} is a Z-up world: a cube in its axes has the sky "
            "on the +Z face, which no engine reads; for a Y-up cube of the same map use "
            "--latlong-convention gltf (Blender's glTF export axes)"
        )


def check_output_template(output: str, target: str) -> None:
    """A single-image output must not hold ``{face}`` (it would be written literally)."""
    if target != "faces" and "{face}" in output:
        raise ParameterError(
            f"-o {output}: {{face}} names six face files, but --to {target} writes one image; "
            "drop {face} from the name or use --to faces",
            path=None,
        )


def default_size(shape: tuple[int, int], source: str, target: str) -> int:
    """The power-of-two size that keeps the source's angular resolution.

    For a cube output, the largest power of two not above
    :func:`envtool.core.cube.projections.default_cube_size` (a lat-long
    width / 4; 4096x2048 gives 1024, ESO's 6000x3000 1024, not 1500); for a
    lat-long, sphere or angular output, the largest power of two not above the
    size a cube of that resolution maps to (lat-long height 2N, sphere 8N/pi,
    angular 4N). A cube resized to a cube keeps its size (no resampling).
    """
    if source in CUBE_LAYOUTS:
        equivalent_face = float(shape[0])
    else:
        # (2 pi / angle per source pixel) / 4: a lat-long width / 4
        equivalent_face = projections.source_ratio(shape, source, "cube", 1) * math.pi / 4
    if target in CUBE_LAYOUTS:
        if source in CUBE_LAYOUTS:
            return int(shape[0])
        return projections.power_of_two_floor(equivalent_face)
    matching = {"latlong": 2.0, "sphere": 8 / math.pi, "angular": 4.0}[target]
    return projections.power_of_two_floor(matching * equivalent_face)


def available_memory() -> int:
    """Bytes this process can allocate without swapping: MemAvailable, else physical RAM."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:  # pragma: no cover - not Linux
        pass
    try:
        return os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (AttributeError, ValueError, OSError):  # pragma: no cover
        return 1 << 62


def check_memory(target: str, size: int, channels: int, *, input_bytes: int = 0) -> None:
    """Refuse an output the machine cannot hold, with the number, before allocating it.

    The estimate is the float32 result, plus as much again for the sampling
    tables, the seam check and the samples prepared for the file, plus the input.
    """
    texels = 6 * size * size if target in CUBE_LAYOUTS else 2 * size * size
    result = texels * channels * 4
    need = 2 * result + input_bytes
    have = available_memory()
    if need > have:
        shape = f"6 x {size}x{size}" if target in CUBE_LAYOUTS else f"{2 * size}x{size}"
        raise ParameterError(
            f"--size {size}: the output ({shape}, {channels} channel(s), float32) needs about "
            f"{need / 2**30:.1f} GiB, and {have / 2**30:.1f} GiB is available; "
            "choose a smaller --size"
        )


#: cube map containers (KTX 2.0, DDS with the DX10 header): half or float RGBA, optional mips
CONTAINERS = (".ktx2", ".dds")


def is_container(output: str) -> bool:
    """Whether ``output`` names a cube map container instead of image files."""
    return os.path.splitext(output)[1].lower() in CONTAINERS


def check_container_options(output: str, o) -> None:
    """What a .ktx2/.dds output cannot take, refused before any file is read."""
    if o.target not in (None, "faces"):
        raise ParameterError(
            f"-o {output}: a {os.path.splitext(output)[1]} file holds a cube map; "
            f"--to {o.target} writes an image: use .exr, .hdr, .png, ... for it"
        )
    if "{face}" in output:
        raise ParameterError(f"-o {output}: a cube map container is one file; drop {{face}}")
    if o.tonemap is not None or o.compression is not None or o.bits not in (None, 16, 32):
        raise ParameterError(
            f"-o {output}: the container stores half (or with --float float, float) RGBA; "
            "--tonemap, --compression and 8-bit output do not apply"
        )


def check_container_channels(output: str, channels: int) -> None:
    if channels not in (1, 3, 4):
        raise ParameterError(
            f"-o {output}: a cube map container holds 1, 3 or 4 channels, the input has "
            f"{channels}; write .exr faces instead"
        )
