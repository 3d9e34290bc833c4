"""How many source pixels an output texel spans, the default sizes, and which filter runs.

Helpers of :mod:`envtool.core.cube.projections` (which re-exports them): ``r`` is
the number of source pixels an output texel spans along one axis where it spans
most (a cube face's centre, a lat-long map's equator).
"""

from __future__ import annotations

import math
from typing import Literal

from envtool.errors import ParameterError

__all__ = [
    "AREA_RATIO",
    "RESAMPLE_FILTERS",
    "ResampleFilter",
    "choose_filter",
    "default_cube_size",
    "default_projection_size",
    "power_of_two_floor",
    "source_ratio",
]

ResampleFilter = Literal["auto", "nearest", "bilinear", "bicubic", "area"]
RESAMPLE_FILTERS: tuple[str, ...] = ("auto", "nearest", "bilinear", "bicubic", "area")
#: ``auto`` picks ``area`` above this many source pixels per output texel (per axis)
AREA_RATIO = 1.5


def _source_angle_per_pixel(shape: tuple[int, int], projection: str) -> float:
    """Angle in radians one source pixel spans where the map is sharpest."""
    height, width = shape
    if projection == "latlong":
        return 2 * math.pi / width
    if projection == "sphere":
        return 4.0 / width  # at the centre: reflection angle = 2 x normal angle
    if projection == "angular":
        return 2 * math.pi / width
    if projection == "cube":
        return 2.0 / width  # a face's centre
    raise ParameterError(f"unknown projection {projection!r}")


def source_ratio(shape: tuple[int, int], projection: str, out_projection: str, size: int) -> float:
    """Source pixels spanned by one output texel, along one axis, at its widest.

    Parameters
    ----------
    shape : (H, W)
        Source image shape (a single face for ``projection="cube"``).
    projection : {"latlong", "sphere", "angular", "cube"}
    out_projection : {"cube", "latlong", "sphere", "angular"}
    size : int
        Output face size, or lat-long height, or sphere/angular width.
    """
    src = _source_angle_per_pixel(shape, projection)
    if out_projection == "latlong":
        out = _source_angle_per_pixel((size, 2 * size), "latlong")
    else:
        out = _source_angle_per_pixel((size, size), out_projection)
    return out / src


def default_cube_size(shape: tuple[int, int], projection: str) -> int:
    """Face size that keeps the source's angular resolution: ``W / 4`` for lat-long.

    A face texel at the face centre then spans what a source pixel spans
    where the source is sharpest, times ``pi / 4`` (no upsampling anywhere).
    """
    equivalent_width = 2 * math.pi / _source_angle_per_pixel(shape, projection)
    return max(1, int(round(equivalent_width / 4)))


def default_projection_size(face_size: int, out_projection: str) -> int:
    """Output size matching a cube of ``face_size``: lat-long height ``2 N``."""
    if out_projection == "latlong":
        return 2 * face_size
    if out_projection == "sphere":
        return max(1, int(round(8 * face_size / math.pi)))
    if out_projection == "angular":
        return 4 * face_size
    raise ParameterError(f"unknown projection {out_projection!r}")


def power_of_two_floor(value: float) -> int:
    """The largest power of two not above ``value`` (1 for anything below 2)."""
    return 1 << max(0, int(math.floor(math.log2(value)))) if value >= 1 else 1


def choose_filter(filter: str, ratio: float) -> tuple[str, int]:
    """Resolve ``auto`` and the area filter's sub-texel count ``k``.

    Returns
    -------
    filter : str
        One of nearest, bilinear, bicubic, area.
    k : int
        Sub-texels per axis (1 unless area).
    """
    if filter not in RESAMPLE_FILTERS:
        raise ParameterError(f"unknown filter {filter!r}; use one of {', '.join(RESAMPLE_FILTERS)}")
    if filter == "auto":
        filter = "area" if ratio > AREA_RATIO else "bilinear"
    if filter == "area":
        return "area", max(2, int(math.ceil(ratio - 1e-9)))
    return filter, 1
