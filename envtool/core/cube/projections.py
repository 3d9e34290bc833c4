"""Conversions between lat-long, sphere, angular maps and cube maps.

Every function takes and returns float32 arrays with channels last; a cube
map is ``(6, N, N, C)`` in ``conventions.FACE_TOKENS`` order. Colour is
whatever the caller passes (linear light for correct filtering; alpha, if
any, premultiplied).

Filters
-------
``nearest``, ``bilinear``, ``bicubic``
    One lookup per output texel centre (see ``envtool.core.cube.sampling``).
``area``
    Each output texel is the solid-angle-weighted mean of the source over
    the texel's footprint. From a lat-long map (any preset convention) to a
    cube this is the exact box filter of ``envtool.core.cube.area``. Elsewhere
    (sphere and angular sources; lat-long, sphere or angular outputs) the
    footprint is split into ``k x k`` sub-texels (uniform in the face plane,
    or in ``(u, v)`` for a lat-long output), each a bilinear lookup weighted
    by its exact solid angle, the weights of a texel summing to one;
    ``k = ceil(r)``, at least 2. Exact for a constant either way.
``auto`` (default)
    ``area`` when ``r > AREA_RATIO`` (an output texel covers more than
    about two source pixels), else ``bilinear``.

``r`` is the number of source pixels an output texel spans along one axis
where it spans most (a cube face's centre, a lat-long map's equator):
``source_ratio``.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

import numpy as np

from envtool.core import conventions
from envtool.core._shared import parallel
from envtool.core.cube import sampling
from envtool.core.cube.latlong_tables import (
    canonical_to_world,
    is_signed_permutation,
    latlong_face_xy,
)
from envtool.core.cube.resolution import (
    AREA_RATIO,
    RESAMPLE_FILTERS,
    ResampleFilter,
    choose_filter,
    default_cube_size,
    default_projection_size,
    power_of_two_floor,
    source_ratio,
)
from envtool.errors import InvalidInputError, ParameterError

__all__ = [
    "RESAMPLE_FILTERS",
    "PROJECTIONS",
    "AREA_RATIO",
    "source_ratio",
    "default_cube_size",
    "default_projection_size",
    "choose_filter",
    "latlong_to_cube",
    "sphere_to_cube",
    "angular_to_cube",
    "projection_to_cube",
    "cube_to_latlong",
    "cube_to_sphere",
    "cube_to_angular",
    "cube_to_projection",
    "area_weights",
    "power_of_two_floor",
]

PROJECTIONS: tuple[str, ...] = ("latlong", "sphere", "angular")

#: sub-texels processed at once by the area filter (bounds memory)
_BLOCK_SAMPLES = 1 << 18

Progress = Callable[[float], None] | None


def _check_image(image: np.ndarray, name: str = "image") -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 2:
        img = img[:, :, None]
    if img.ndim != 3 or img.shape[0] < 1 or img.shape[1] < 1 or img.shape[2] < 1:
        raise InvalidInputError(f"{name} must be (H, W, C) with H, W, C >= 1, got {img.shape}")
    return np.ascontiguousarray(img, dtype=np.float32)


def _check_size(size: int | None, default: int) -> int:
    if size is None:
        return default
    if int(size) != size or size < 1:
        raise ParameterError(f"size must be a positive integer, got {size!r}")
    return int(size)


# ------------------------------------------------------------------ to a cube


def _face_block_directions(face: int, rows: slice, n: int) -> np.ndarray:
    """Unit directions of texel centres ``rows`` of face ``face`` at size ``n``."""
    c = conventions.texel_centres(n)
    major, s_axis, t_axis = conventions.FACE_AXES[face]
    tc = c[rows][:, None, None]
    sc = c[None, :, None]
    d = major + sc * s_axis + tc * t_axis
    d /= np.sqrt(1.0 + sc * sc + tc * tc)
    return d


def area_weights(n: int, k: int) -> np.ndarray:
    """Weights of the area filter's sub-texels on a cube face.

    Parameters
    ----------
    n : int
        Face size of the output.
    k : int
        Sub-texels per output texel and axis.

    Returns
    -------
    ndarray, shape ``(n, k, n, k)``, float32
        The exact solid angle of each sub-texel of the ``n k`` face
        (``conventions.face_texel_solid_angles``), divided by the sum over its
        output texel, so the ``k x k`` weights of a texel sum to one.
    """
    omega = conventions.face_texel_solid_angles(n * k).reshape(n, k, n, k)
    return (omega / omega.sum(axis=(1, 3), keepdims=True)).astype(np.float32)


def projection_to_cube(
    image: np.ndarray,
    projection: str,
    size: int | None = None,
    *,
    filter: ResampleFilter = "auto",
    convention: str | conventions.LatLongConvention = conventions.DEFAULT_LATLONG_CONVENTION,
    progress: Progress = None,
    rows_ready: Callable[[int], None] | None = None,
    face_done: Callable[[int, np.ndarray], None] | None = None,
) -> np.ndarray:
    """Resample a lat-long, sphere or angular map into six cube faces.

    Parameters
    ----------
    image : ndarray, shape ``(H, W, C)``
        Source map, float32 linear (premultiplied alpha if any).
    projection : {"latlong", "sphere", "angular"}
    size : int, optional
        Face size ``N``; default ``default_cube_size`` (lat-long width / 4).
    filter : {"auto", "nearest", "bilinear", "bicubic", "area"}
    convention : str or LatLongConvention
        Lat-long convention (ignored for sphere and angular maps).
    progress : callable, optional
        Called with the finished fraction in ``[0, 1]``.
    rows_ready : callable, optional
        For a source still being decoded from the top: ``rows_ready(r)``
        returns once rows ``0 .. r - 1`` of ``image`` hold their values. A
        point-sampled lat-long map is resampled block by block, each block
        after the rows it reads (the +Y face needs the top quarter, the side
        faces the middle half), so the blocks start while the rest is decoded;
        anything else waits for the whole image first. While the decoding
        runs, one thread does the lookups (the decoder has the other core).
    face_done : callable, optional
        ``face_done(f, faces[f])`` once face ``f`` holds its final texels,
        on the thread that finished it, so that a writer can start on it. A
        streamed source's faces are then resampled one after another, in the
        order the decoding makes their rows ready (+Y first, -Y last), all
        on one thread: the writer takes the core the decoder leaves.

    Returns
    -------
    ndarray, shape ``(6, N, N, C)``, float32
        ``faces[f, i, j]`` samples the direction
        ``conventions.face_directions(N)[f, i, j]``.
    """
    if rows_ready is not None:
        arriving = np.asarray(image)
        if not (arriving.dtype == np.float32 and arriving.flags.c_contiguous):
            rows_ready(arriving.shape[0])  # copied below: the whole source first
            rows_ready = None
    img = _check_image(image)
    if projection not in PROJECTIONS:
        raise ParameterError(
            f"unknown projection {projection!r}; use one of {', '.join(PROJECTIONS)}"
        )
    n = _check_size(size, default_cube_size(img.shape[:2], projection))
    conv = conventions.get_latlong_convention(convention)
    method, k = choose_filter(filter, source_ratio(img.shape[:2], projection, "cube", n))
    tap = "bilinear" if method == "area" else method
    fine = n * k
    channels = img.shape[2]
    streamed = rows_ready is not None and projection == "latlong" and k == 1
    if rows_ready is not None and not streamed:
        rows_ready(img.shape[0])
    if projection == "latlong" and method == "area" and is_signed_permutation(conv.to_canonical):
        from envtool.core.cube.area import latlong_to_cube_area

        faces = latlong_to_cube_area(
            img,
            n,
            conv,
            canonical_to_world=lambda c: canonical_to_world(c, conv.to_canonical),
            progress=progress,
        )
        for f in range(6) if face_done is not None else ():
            face_done(f, faces[f])
        return faces
    faces = np.empty((6, n, n, channels), np.float32)
    if projection == "latlong":
        tables = latlong_face_xy(fine, img.shape[:2], conv)
        boundary = "clamp" if conv.edge_inclusive else "latlong"
    weights = area_weights(n, k) if k > 1 else None
    rows_per_block = max(1, _BLOCK_SAMPLES // (fine * k))  # output rows per block

    def run_block(f: int, r0: int) -> None:
        r1 = min(n, r0 + rows_per_block)
        fine_rows = slice(r0 * k, r1 * k)
        # without sub-texels, lookups land in the output directly
        block = faces[f, r0:r1] if k == 1 else np.empty(((r1 - r0) * k, fine, channels), np.float32)
        if projection == "latlong":
            x, y = tables[f].rows(fine_rows)
            sampling.sample_pixels(img, x, y, filter=tap, boundary=boundary, out=block)
        else:
            d = _face_block_directions(f, fine_rows, fine)
            block[...] = sampling.sample_projection(img, projection, d, filter=tap)
        if weights is not None:  # k > 1
            block = block.reshape(r1 - r0, k, n, k, channels)
            faces[f, r0:r1] = np.einsum("aibjc,aibj->abc", block, weights[r0:r1])

    tasks = [(f, r0) for f in range(6) for r0 in range(0, n, rows_per_block)]
    whole_source = None
    if streamed:
        # the rows each block reads: down to its lowest tap (the row below the
        # largest y, two below for bicubic's 4 x 4 taps); the blocks in that order
        reach = {"nearest": 2, "bilinear": 2, "bicubic": 3}[tap]
        lowest = {
            (f, r0): float(tables[f].y(slice(r0, r0 + rows_per_block)).max()) for f, r0 in tasks
        }
        needs = {task: min(img.shape[0], int(np.floor(y)) + reach) for task, y in lowest.items()}
        if face_done is None:
            tasks.sort(key=needs.__getitem__)
        else:
            last_need = {f: max(needs[t] for t in tasks if t[0] == f) for f in range(6)}
            tasks.sort(key=lambda t: (last_need[t[0]], t[0], needs[t]))
        sample_streamed = run_block

        def run_block(f: int, r0: int) -> None:
            rows_ready(needs[f, r0])
            sample_streamed(f, r0)

        def whole_source() -> None:
            rows_ready(img.shape[0])

    if face_done is not None:
        blocks_left = [sum(1 for t in tasks if t[0] == f) for f in range(6)]
        counting = threading.Lock()
        sample_block = run_block

        def run_block(f: int, r0: int) -> None:
            sample_block(f, r0)
            with counting:
                blocks_left[f] -= 1
                finished = blocks_left[f] == 0
            if finished:
                face_done(f, faces[f])

    parallel.run_parallel(
        run_block,
        tasks,
        progress,
        extra_workers_wait=whole_source,
        # the writer of the finished faces takes the core the decoder leaves
        max_workers=1 if streamed and face_done is not None else None,
    )
    return faces


def latlong_to_cube(
    image: np.ndarray,
    size: int | None = None,
    *,
    filter: ResampleFilter = "auto",
    convention: str | conventions.LatLongConvention = conventions.DEFAULT_LATLONG_CONVENTION,
    progress: Progress = None,
) -> np.ndarray:
    """Lat-long (equirectangular) map to six cube faces.

    See ``projection_to_cube``; ``image`` is ``(H, W, C)``, usually ``W = 2 H``.

    Returns
    -------
    ndarray, shape ``(6, N, N, C)``, float32
    """
    return projection_to_cube(
        image, "latlong", size, filter=filter, convention=convention, progress=progress
    )


def sphere_to_cube(
    image: np.ndarray,
    size: int | None = None,
    *,
    filter: ResampleFilter = "auto",
    progress: Progress = None,
) -> np.ndarray:
    """GL sphere map (mirror ball seen from +Z) to six cube faces.

    The back direction -Z is the sphere map's whole rim, where it is
    infinitely compressed: faces near -Z are the least accurate.

    Returns
    -------
    ndarray, shape ``(6, N, N, C)``, float32
    """
    return projection_to_cube(image, "sphere", size, filter=filter, progress=progress)


def angular_to_cube(
    image: np.ndarray,
    size: int | None = None,
    *,
    filter: ResampleFilter = "auto",
    progress: Progress = None,
) -> np.ndarray:
    """Debevec angular map (centre -Z, rim +Z) to six cube faces.

    Returns
    -------
    ndarray, shape ``(6, N, N, C)``, float32
    """
    return projection_to_cube(image, "angular", size, filter=filter, progress=progress)


# ---------------------------------------------------------------- from a cube


def _check_cube(faces: np.ndarray) -> np.ndarray:
    f = np.asarray(faces)
    if f.ndim == 3:
        f = f[..., None]
    if f.ndim != 4 or f.shape[0] != 6 or f.shape[1] != f.shape[2] or f.shape[1] < 1:
        raise InvalidInputError(f"a cube map must be (6, N, N, C), got {f.shape}")
    return np.ascontiguousarray(f, dtype=np.float32)


def _projection_block_directions(
    projection: str,
    height: int,
    width: int,
    rows: np.ndarray,
    cols: np.ndarray,
    conv: conventions.LatLongConvention,
) -> tuple[np.ndarray, np.ndarray]:
    """Directions at fractional pixel positions ``rows x cols`` (pixel units).

    Returns the directions ``(len(rows), len(cols), 3)`` and a validity mask
    (False outside the disc of a sphere or angular map).
    """
    if projection == "latlong":
        if conv.edge_inclusive:
            u = cols / max(width - 1, 1)
            v = rows / max(height - 1, 1)
        else:
            u = (cols + 0.5) / width
            v = (rows + 0.5) / height
        d = conventions.latlong_grid_directions(u, v, conv)
        return d, np.ones(d.shape[:2], bool)
    p = ((cols + 0.5) * (2.0 / width) - 1.0)[None, :]
    q = (1.0 - (rows + 0.5) * (2.0 / height))[:, None]
    if projection == "sphere":
        return conventions.sphere_disc_directions(p, q)
    return conventions.angular_disc_directions(p, q)


def cube_to_projection(
    faces: np.ndarray,
    projection: str,
    size: int | None = None,
    *,
    filter: ResampleFilter = "auto",
    convention: str | conventions.LatLongConvention = conventions.DEFAULT_LATLONG_CONVENTION,
    progress: Progress = None,
) -> np.ndarray:
    """Resample a cube map into a lat-long, sphere or angular map.

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``
    projection : {"latlong", "sphere", "angular"}
    size : int, optional
        Lat-long height (the width is ``2 size``), or sphere/angular width;
        default ``default_projection_size(N, projection)`` (lat-long ``2N x 4N``).
    filter : {"auto", "nearest", "bilinear", "bicubic", "area"}
        Lookups are seamless across face edges (``sampling.sample_cube``).
    convention : str or LatLongConvention
        Lat-long convention of the output.

    Returns
    -------
    ndarray, float32
        ``(size, 2 size, C)`` for lat-long, ``(size, size, C)`` otherwise;
        pixels outside the disc of a sphere or angular map are 0.
    """
    cube = _check_cube(faces)
    if projection not in PROJECTIONS:
        raise ParameterError(
            f"unknown projection {projection!r}; use one of {', '.join(PROJECTIONS)}"
        )
    n = cube.shape[1]
    size = _check_size(size, default_projection_size(n, projection))
    conv = conventions.get_latlong_convention(convention)
    height, width = (size, 2 * size) if projection == "latlong" else (size, size)
    method, k = choose_filter(filter, source_ratio((n, n), "cube", projection, size))
    tap = "bilinear" if method == "area" else method
    padded = sampling.pad_cube(cube, 2)
    channels = cube.shape[3]
    out = np.empty((height, width, channels), np.float32)
    sub = (np.arange(k) + 0.5) / k - 0.5  # sub-pixel offsets in pixel units
    cols = (np.arange(width)[:, None] + sub[None, :]).reshape(-1)
    rows_per_block = max(1, _BLOCK_SAMPLES // (width * k * k))
    if projection == "latlong" and k > 1:
        row_omega = conventions.latlong_pixel_solid_angles(height * k, width * k, conv)

    def run_block(r0: int) -> None:
        r1 = min(height, r0 + rows_per_block)
        rows = (np.arange(r0, r1)[:, None] + sub[None, :]).reshape(-1)
        d, inside = _projection_block_directions(projection, height, width, rows, cols, conv)
        block = sampling.sample_cube(cube, d, filter=tap, padded=padded)
        block *= inside[..., None]
        if k == 1:
            out[r0:r1] = block
            return
        block = block.reshape(r1 - r0, k, width, k, channels)
        if projection == "latlong":
            w = row_omega[r0 * k : r1 * k].reshape(r1 - r0, k)
            w = (w / w.sum(axis=1, keepdims=True) / k).astype(np.float32)
            out[r0:r1] = np.einsum("aibjc,ai->abc", block, w)
        else:  # uniform sub-pixel weights; the disc mask already applied
            out[r0:r1] = block.mean(axis=(1, 3))

    parallel.run_parallel(run_block, [(r0,) for r0 in range(0, height, rows_per_block)], progress)
    return out


def cube_to_latlong(
    faces: np.ndarray,
    size: int | None = None,
    *,
    filter: ResampleFilter = "auto",
    convention: str | conventions.LatLongConvention = conventions.DEFAULT_LATLONG_CONVENTION,
    progress: Progress = None,
) -> np.ndarray:
    """Cube map to a lat-long map of height ``size`` and width ``2 size``.

    Returns
    -------
    ndarray, shape ``(size, 2 size, C)``, float32
    """
    return cube_to_projection(
        faces, "latlong", size, filter=filter, convention=convention, progress=progress
    )


def cube_to_sphere(
    faces: np.ndarray,
    size: int | None = None,
    *,
    filter: ResampleFilter = "auto",
    progress: Progress = None,
) -> np.ndarray:
    """Cube map to a GL sphere map (mirror ball seen from +Z), the inverse of ``sphere_to_cube``.

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``
    size : int, optional
        Width and height; default ``default_projection_size(N, "sphere")``.
    filter : {"auto", "nearest", "bilinear", "bicubic", "area"}

    Returns
    -------
    ndarray, shape ``(size, size, C)``, float32
        Pixels outside the disc are 0.

    References
    ----------
    Miller and Hoffman 1984, "Illumination and reflection maps"; the OpenGL
    ``GL_SPHERE_MAP`` texture-coordinate generation.
    """
    return cube_to_projection(faces, "sphere", size, filter=filter, progress=progress)


def cube_to_angular(
    faces: np.ndarray,
    size: int | None = None,
    *,
    filter: ResampleFilter = "auto",
    progress: Progress = None,
) -> np.ndarray:
    """Cube map to a Debevec angular map (centre -Z, rim +Z), the inverse of ``angular_to_cube``.

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``
    size : int, optional
        Width and height; default ``default_projection_size(N, "angular")``.
    filter : {"auto", "nearest", "bilinear", "bicubic", "area"}

    Returns
    -------
    ndarray, shape ``(size, size, C)``, float32
        Pixels outside the disc are 0.

    References
    ----------
    Debevec 1998, "Rendering synthetic objects into real scenes" (the angular
    map of the Light Probe Image Gallery).
    """
    return cube_to_projection(faces, "angular", size, filter=filter, progress=progress)
