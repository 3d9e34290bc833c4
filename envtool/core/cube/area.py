"""Exact area (box) resampling of a lat-long map onto cube faces.

A lat-long pixel is a box of constant radiance over its patch of sphere; a cube
texel's value is the mean of that piecewise-constant function over the texel's
footprint, weighted by solid angle::

    texel = (sum_p  v_p  Omega(p  intersect  texel)) / Omega(texel)

Instead of sampling the footprint, envtool integrates it along source columns:

* In the lat-long map a column is a strip of constant longitude whose mass
  above a latitude is a cumulative sum, exact in ``sin(latitude)`` (solid angle
  is ``dlon d(sin lat)``): ``envtool.core.cube.area_columns``.
* On a side face (+X -X +Z -Z) the left and right edges of a texel column are
  meridians, so a texel is a strip of a few source columns between two curves
  of latitude: two cumulative-sum lookups per source column
  (``envtool.core.cube.area_side``).
* On a polar face (+Y -Y) meridians are rays from the face centre; each source
  column (split into sub-wedges when texels are narrow) is walked along its ray
  through the texel grid (ray-box slabs) and each segment takes the column's
  mass between the segment's latitudes (``envtool.core.cube.area_polar``).

Every source column's mass is split among the texels without gap or overlap,
so the total ``sum texel Omega`` equals the source's ``sum pixel Omega`` up to
the midpoint rule across a column's width, and a constant map is reproduced
exactly. The work is proportional to the number of (texel, source column)
crossings, about ``6 N^2 (r + 2)``, not to the number of source pixels.

The work is split into tasks of fixed extent (blocks of side-face texel
columns; the halves ``tc >= 0`` and ``tc < 0`` of the polar faces, each two
quadrants) that run on the thread pool; each task sums in a fixed order and
writes its own texels (an odd size's quadrants, which share the middle row and
column, are added in a fixed order at the end), so the output does not depend
on the number of threads.
"""

from __future__ import annotations

import math

import numpy as np

from envtool.core import conventions
from envtool.core._shared import parallel
from envtool.core.cube.area_columns import TABLE_VALUES, RowEdges, Scratch, column_bounds_u
from envtool.core.cube.area_polar import PolarRays, half_sums, merge_quadrants, write_polar
from envtool.core.cube.area_side import side_block, side_face_u_edges

__all__ = ["latlong_to_cube_area"]

#: F lookups per side-face block (bounds every temporary to a few MB)
_SIDE_LOOKUPS = 1 << 17

#: longitude offset (in turns) of each side face of the canonical frame
_SIDE_OFFSETS = {0: 0.25, 1: -0.25, 4: 0.0, 5: 0.5}


def latlong_to_cube_area(
    image: np.ndarray,
    size: int,
    convention: conventions.LatLongConvention,
    *,
    canonical_to_world,
    progress=None,
) -> np.ndarray:
    """Exact box-filtered cube faces of a lat-long image.

    Parameters
    ----------
    image : ndarray, shape ``(H, W, C)``, float32
    size : int
        Face size ``N``.
    convention : LatLongConvention
        Its ``to_canonical`` must be a signed permutation.
    canonical_to_world : callable
        Maps the list of six canonical faces to the six world faces (the
        flips and transpositions of ``latlong_tables.face_in_canonical``).
    progress : callable, optional
        Called with the fraction of tasks done.

    Returns
    -------
    ndarray, shape ``(6, N, N, C)``, float32
    """
    image = np.asarray(image, dtype=np.float32)
    height, width, channels = image.shape
    n = size
    inclusive = convention.edge_inclusive
    rows = RowEdges(height, inclusive)
    col_lo, col_hi = column_bounds_u(width, inclusive)
    # polar texels near the face edge are ~1.4 / N wide in longitude: give
    # each at least two rays
    rays_per_column = max(1, int(math.ceil(2.0 * 2 * math.pi / width / (1.4 / n))))
    rays = PolarRays(n, col_lo, col_hi, min(rays_per_column, 64))
    out = np.empty((6, n, n, channels), np.float32)
    canonical = _canonical_views(out, canonical_to_world)
    # +Y and -Y are summed in +Y's texel frame: -Y's rows mirrored
    polar_out = (canonical[2], canonical[3][::-1])
    # a texel column overlaps at most r + 2 source columns (r = W / (pi N) at the
    # face centre), each looked up N + 1 times over at most 0.61 H rows (latitudes
    # within atan(1 / sqrt 2) of the equator)
    overlapped = width / (math.pi * n) + 2.0
    table_columns = TABLE_VALUES / (0.61 * height * channels + 1.0)
    block = int(min(_SIDE_LOOKUPS / (overlapped * (n + 1)), table_columns / overlapped))
    block = max(1, block)
    quadrants: list = [None] * 4
    scratch = Scratch()

    def run_half(lower: bool) -> None:
        for quadrant, sums in half_sums(image, rows, rays, lower, scratch).items():
            if n % 2:  # the quadrants share the middle row and column: add them up at the end
                quadrants[quadrant] = sums
            else:
                write_polar(polar_out, rays.quadrant_box(quadrant), sums)

    def run_side(g: int, c0: int) -> None:
        offset = _SIDE_OFFSETS[g]
        u_edges = side_face_u_edges(n, offset)[c0 : c0 + block + 1]
        face_block = canonical[g][:, c0 : c0 + block]
        side_block(image, rows, u_edges, offset, col_lo, col_hi, face_block, scratch)

    def run_task(kind: str, *args) -> None:
        (run_half if kind == "polar" else run_side)(*args)

    # the polar halves are the longest tasks: start them first
    tasks = [("polar", False), ("polar", True)]
    tasks += [("side", g, c0) for g in _SIDE_OFFSETS for c0 in range(0, n, block)]
    parallel.run_parallel(run_task, tasks, progress)
    if n % 2:
        write_polar(polar_out, (slice(0, n), slice(0, n)), merge_quadrants(rays, quadrants))
    return out


def _canonical_views(out: np.ndarray, canonical_to_world) -> list:
    """Views of the world faces ``out`` through which the canonical faces are written.

    ``canonical_to_world`` only flips and transposes faces, so a 2 x 2 probe
    (each texel numbered) tells where every canonical texel lands; the faces
    are then computed straight into the output, with no canonical copies.
    """
    probe = [np.arange(4.0).reshape(2, 2, 1) + 4 * g for g in range(6)]
    landed = np.asarray(canonical_to_world(probe))[..., 0].astype(int)
    views: list = [None] * 6
    for f in range(6):
        g = landed[f, 0, 0] // 4
        i, j = np.divmod(landed[f] - 4 * g, 2)  # canonical texel at each world texel
        view = out[f]
        if i[0, 0] != i[0, 1]:  # a world row runs along a canonical column
            view, i, j = view.transpose(1, 0, 2), i.T, j.T
        if i[0, 0]:
            view, i, j = view[::-1], i[::-1], j[::-1]
        if j[0, 0]:
            view, i, j = view[:, ::-1], i[:, ::-1], j[:, ::-1]
        whole = (landed[f] // 4 == g).all()
        if not (whole and (i == [[0, 0], [1, 1]]).all() and (j == [[0, 1], [0, 1]]).all()):
            raise ValueError("canonical_to_world is not a flip or transposition of whole faces")
        views[g] = view
    return views
