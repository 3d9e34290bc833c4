"""Cumulative column masses of a lat-long map, one stripe of columns at a time.

A lat-long pixel ``(i, j)`` is a box of constant value ``v[i, j]`` between the
row edges ``s_edges[i] > s_edges[i + 1]`` (``s = sin(latitude)``; solid angle
is ``dlon ds``). The mass of column ``j`` north of ``s``, per unit longitude,
measured from the top of a stripe's first row ``r0``, is

    F_j(s) = C[i, j] - (s - s_bottom[i]) v[i, j],   row i holds s,

where ``C[i, j] = sum_{r0 <= k <= i} (s_edges[k] - s_edges[k + 1]) v[k, j]``
is the inclusive cumulative mass. :class:`ColumnTable` stores ``C`` and ``v``
in float64, so ``F`` costs two gathers per channel and one multiply-subtract
(``s - s_bottom`` is shared by the channels). The area filter only ever takes
differences of ``F`` within one column, so the origin ``r0`` cancels and a
difference loses only float64 rounding of the column's mass (relative
``1e-16``), not float32 rounding of any part of it.

Tables are built per stripe of a few dozen columns and only over the rows the
stripe's lookups reach, column-major (a column's rows are contiguous): the
lookups walk down one column at a time, so a table stays in cache and the
whole map is never copied at once.
"""

from __future__ import annotations

import math
import threading

import numpy as np

__all__ = ["RowEdges", "ColumnTable", "column_bounds_u", "Scratch", "TABLE_VALUES"]

#: values (columns x rows x channels) of one plane of a column table: 4 MiB of
#: float64, so a stripe's table (two planes and a temporary) stays near the cache
TABLE_VALUES = 1 << 19


class RowEdges:
    """Row edges of a lat-long map of ``height`` rows and the row holding a ``v``.

    ``v`` runs from 0 at the north pole to 1 at the south pole. Edge-inclusive
    maps (OpenEXR's convention) sample the poles: their first and last rows
    are half rows.
    """

    def __init__(self, height: int, inclusive: bool):
        self.height = height
        self.inclusive = inclusive
        if inclusive and height > 1:
            inner = (np.arange(height - 1) + 0.5) / (height - 1)
            v_edges = np.concatenate([[0.0], inner, [1.0]])
        else:
            v_edges = np.arange(height + 1, dtype=np.float64) / height
        self.s_edges = np.cos(np.pi * v_edges)  # sin(lat), lat = (1/2 - v) pi; decreasing

    def row_of_v(self, v: np.ndarray) -> np.ndarray:
        """Row holding ``v`` (intp, same shape); at a row edge either neighbour.

        Either is exact: ``F`` is continuous across the edge, so a lookup a
        rounding error outside its row extrapolates by that rounding error.
        """
        if self.inclusive:
            scaled = v * (self.height - 1) + 0.5
        else:
            scaled = v * self.height
        row = scaled.astype(np.intp)  # v >= 0: truncation is floor
        np.clip(row, 0, self.height - 1, out=row)
        return row


def column_bounds_u(width: int, inclusive: bool) -> tuple[np.ndarray, np.ndarray]:
    """Longitude extent ``[lo, hi)`` of every source column, in ``u`` (turns)."""
    c = np.arange(width, dtype=np.float64)
    if inclusive and width > 1:
        lo = np.clip((c - 0.5) / (width - 1), 0, 1)
        hi = np.clip((c + 0.5) / (width - 1), 0, 1)
        return lo, hi
    return c / width, (c + 1) / width


class ColumnTable:
    """``F`` of the source columns ``first + k`` (``k < count``, modulo the
    width) over the rows ``[row0, row1)``.

    The table is channel-major and column-major, ``(2, C, count, rows)``:
    ``C`` then ``v``, each channel's column contiguous. Its memory comes from
    ``scratch`` (a per-thread buffer reused from one stripe to the next, so
    the pages are not faulted in afresh for every stripe).
    """

    def __init__(
        self,
        image: np.ndarray,
        rows: RowEdges,
        first: int,
        count: int,
        row0: int,
        row1: int,
        scratch: Scratch,
    ):
        height, width, channels = image.shape
        self.row0, self.rows, self.channels = row0, row1 - row0, channels
        start = first % width
        if start + count <= width:
            sub = image[row0:row1, start : start + count]
        else:  # the stripe crosses the seam
            sub = image[row0:row1].take(np.arange(start, start + count) % width, axis=1)
        s_edges = rows.s_edges
        ds = s_edges[row0:row1] - s_edges[row0 + 1 : row1 + 1]
        planes = scratch.get("column_table", (2, channels, count, self.rows))
        cumulative, values = planes[0], planes[1]
        values[...] = sub.transpose(2, 1, 0)
        np.multiply(values, ds, out=cumulative)
        np.cumsum(cumulative, axis=2, out=cumulative)
        self.planes = planes.reshape(2, channels, count * self.rows)
        self.s_bottom = s_edges[1:]

    def __call__(self, column: np.ndarray, row: np.ndarray, s: np.ndarray) -> np.ndarray:
        """``F`` at ``s`` in row ``row`` of stripe column ``column`` (flat arrays): ``(C, N)``."""
        flat = column * self.rows
        flat += row
        flat -= self.row0
        depth = self.s_bottom.take(row)  # below s, within its row
        np.subtract(s, depth, out=depth)
        out = np.empty((self.channels, flat.size))
        product = np.empty(flat.size)
        for c in range(self.channels):
            self.planes[0, c].take(flat, out=out[c])  # take() releases the GIL
            self.planes[1, c].take(flat, out=product)
            product *= depth
            out[c] -= product
        return out


class Scratch:
    """Reusable float64 buffers, one set per thread, for one resampling call.

    Big temporaries allocated afresh are mapped and faulted in afresh by the
    allocator (system time that dwarfs the arithmetic); a buffer reused from
    one block to the next stays mapped, and mostly in cache.
    """

    def __init__(self):
        self._buffers: dict = {}

    def get(self, name: str, shape: tuple) -> np.ndarray:
        """An array of ``shape`` from this thread's buffer ``name``.

        Its contents are undefined; it stays valid until the next call for
        ``name`` on this thread.
        """
        buffers = self._buffers.setdefault(threading.get_ident(), {})
        size = math.prod(shape)
        buffer = buffers.get(name)
        if buffer is None or buffer.size < size:
            buffer = buffers[name] = np.empty(size)
        return buffer[:size].reshape(shape)
