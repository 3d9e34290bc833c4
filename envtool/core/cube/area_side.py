"""The side faces (+X -X +Z -Z) of the exact area filter, a block of texel columns at a time.

The left and right edges of a side face's texel column are meridians, so the
texel column covers a few source columns exactly; within one source column a
texel is the strip between the latitudes of its top and bottom edges at that
column's longitude (the midpoint rule across the column's width, see
``envtool.core.cube.area``). Only (texel column, source column) pairs that
overlap are visited: about ``r + 1`` per texel column for ``r`` source columns
per texel.
"""

from __future__ import annotations

import numpy as np

from envtool.core.cube.area_columns import ColumnTable, RowEdges, Scratch

__all__ = ["side_face_u_edges", "side_block"]


def side_face_u_edges(n: int, offset: float) -> np.ndarray:
    """Longitudes ``u`` (turns, unwrapped) of the ``n + 1`` texel-column edges.

    ``offset`` is the face's longitude offset in ``u`` (+Z 0, +X 1/4, -Z 1/2,
    -X -1/4); the face spans longitudes ``atan(sc)`` around it.
    """
    edges = np.linspace(-1.0, 1.0, n + 1)
    return np.arctan(edges) / (2 * np.pi) + 0.5 + offset


def side_block(
    image: np.ndarray,
    rows: RowEdges,
    u_edges: np.ndarray,
    offset: float,
    col_lo: np.ndarray,
    col_hi: np.ndarray,
    out: np.ndarray,
    scratch: Scratch,
) -> None:
    """Write the texel columns between ``u_edges`` of a side face into ``out``.

    ``out`` is the block's ``(N, len(u_edges) - 1, C)`` float32 view of the face.
    """
    n = out.shape[0]
    width = col_lo.size
    ua, ub = u_edges[:-1], u_edges[1:]
    span = int(np.ceil(np.diff(u_edges).max() * width)) + 3
    # source columns in "extended" index J (J // width turns of the seam)
    turns_a = np.floor(ua)
    first = np.searchsorted(col_hi, ua - turns_a, side="right") + width * turns_a.astype(np.int64)
    extended = (first - 1)[:, None] + np.arange(span)[None, :]  # (columns, span)
    j = np.mod(extended, width)
    turn = np.floor_divide(extended, width)
    a = np.maximum(col_lo[j] + turn, ua[:, None])
    b = np.minimum(col_hi[j] + turn, ub[:, None])
    overlap = b - a  # in u
    texel_column, k = np.nonzero(overlap > 0)  # sorted by texel column
    overlap = overlap[texel_column, k]
    extended = extended[texel_column, k]
    u_mid = 0.5 * (a[texel_column, k] + b[texel_column, k])
    sc = np.tan(2 * np.pi * (u_mid - 0.5 - offset))
    # edge latitudes of every texel row at that longitude:
    # sin(lat) = -tc / sqrt(1 + sc^2 + tc^2), lat = atan(-tc / sqrt(1 + sc^2))
    tc = np.linspace(-1.0, 1.0, n + 1)[None, :]
    q = np.sqrt(1.0 + sc * sc)[:, None]
    s = -tc / np.sqrt(q * q + tc * tc)  # (pairs, n + 1), decreasing along a row
    row = rows.row_of_v(0.5 + np.arctan(tc / q) * (1 / np.pi))
    first_column = int(extended[0])
    table = ColumnTable(
        image,
        rows,
        first_column,
        int(extended[-1]) - first_column + 1,
        int(row.min()),
        int(row.max()) + 1,
        scratch,
    )
    column = np.broadcast_to((extended - first_column)[:, None], row.shape).reshape(-1)
    f = table(column, row.reshape(-1), s.reshape(-1)).reshape((-1,) + s.shape)
    channels, pairs = f.shape[0], f.shape[1]
    # per pair: its masses (F grows southwards) and solid angles, times the overlap;
    # one more pair of zeros for the texel columns with fewer pairs than others
    terms = np.empty((channels + 1, pairs + 1, n))
    np.subtract(f[:, :, 1:], f[:, :, :-1], out=terms[:channels, :pairs])
    np.subtract(s[:, :-1], s[:, 1:], out=terms[channels, :pairs])
    terms[:, :pairs] *= overlap[:, None]
    terms[:, pairs] = 0.0
    # sum each texel column's pairs, in order: the k-th pair of every column at once
    counts = np.bincount(texel_column, minlength=out.shape[1])
    starts = np.cumsum(counts) - counts
    sums = terms[:, starts]
    for k in range(1, int(counts.max())):
        sums += terms[:, np.where(counts > k, starts + k, pairs)]
    mass, omega = sums[:channels], sums[channels]
    with np.errstate(invalid="ignore", divide="ignore"):
        np.divide(mass, omega, out=mass)
    for c in range(channels):  # (columns, n) -> (n, columns), a channel at a time: cache-friendly
        out[:, :, c] = mass[c].T
