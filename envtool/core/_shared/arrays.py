"""Array helpers every domain uses: unit vectors, the one non-finite policy, saturation at
the float32 range, a median, row gathers."""

from __future__ import annotations

import numpy as np

__all__ = [
    "FLOAT32_MAX",
    "unit_vectors",
    "count_nonfinite",
    "fix_nonfinite",
    "saturate",
    "median",
    "as_rows",
    "gather_rows",
]

#: the largest finite float32, where results beyond float32 saturate (+-3.4e38)
FLOAT32_MAX = float(np.finfo(np.float32).max)


def unit_vectors(v) -> np.ndarray:
    """``v / |v|`` along the last axis; zero vectors stay zero.

    Parameters
    ----------
    v : array_like, shape ``(..., k)``, float

    Returns
    -------
    ndarray, same shape (float32 stays float32, other input becomes float64)
    """
    v = np.asarray(v)
    if not np.issubdtype(v.dtype, np.floating):
        v = v.astype(np.float64)
    n = np.sqrt(np.einsum("...k,...k->...", v, v))[..., None]
    return v / np.where(n > 0, n, 1)


def count_nonfinite(values) -> int:
    """Number of NaN or infinite samples (0 for integer arrays).

    Parameters
    ----------
    values : array_like, any shape

    Returns
    -------
    int
    """
    a = np.asarray(values)
    if not np.issubdtype(a.dtype, np.floating):
        return 0
    # A sum is finite only if every sample is. A float32 array is summed in float32
    # first (twice as fast); if that overflows, the float64 sum decides (no float32
    # sum overflows it). +inf beside -inf makes a sum NaN, which numpy would warn
    # about, as it would about the overflow.
    with np.errstate(over="ignore", invalid="ignore"):
        if a.dtype == np.float32 and np.isfinite(a.sum()):
            return 0
        if np.isfinite(a.sum(dtype=np.float64)):
            return 0
    return int(a.size - np.count_nonzero(np.isfinite(a)))


def fix_nonfinite(values) -> np.ndarray:
    """Replace NaN and infinite samples by finite ones: the one policy of every command.

    Parameters
    ----------
    values : array_like, shape ``(H, W)`` or ``(..., C)``, float
        A height map (2-D) or an image with channels last.

    Returns
    -------
    ndarray, same shape and dtype (a copy)
        Per channel (the last axis of an image; the whole of a 2-D map):
        ``+inf`` becomes the largest finite value, ``-inf`` the smallest and
        ``NaN`` the mean of the finite values; a channel with no finite value at
        all becomes 0. So a height map gets no cliff and a radiance map neither
        a hole nor an invented highlight brighter than its brightest real texel.
    """
    out = np.array(values, copy=True)
    channels = out[..., None] if out.ndim == 2 else out
    for c in range(channels.shape[-1]):
        plane = channels[..., c]
        finite = np.isfinite(plane)
        if finite.all():
            continue
        if not finite.any():
            plane[...] = 0
            continue
        good = plane[finite]
        plane[np.isposinf(plane)] = good.max()
        plane[np.isneginf(plane)] = good.min()
        plane[np.isnan(plane)] = good.astype(np.float64).mean()
    return out


def saturate(values: np.ndarray) -> np.ndarray:
    """``values`` with +-inf replaced by +-``FLOAT32_MAX``, in place; NaN stays NaN."""
    return np.nan_to_num(values, copy=False, nan=np.nan, posinf=FLOAT32_MAX, neginf=-FLOAT32_MAX)


def median(values: np.ndarray) -> float:
    """``np.median`` of an array without NaN (all of it, flattened), by partition.

    The same value: the middle element, or the mean of the two middle ones in
    the array's precision. ``np.median`` itself imports ``numpy.ma`` on first
    use, 11-14 ms of every command that measures an exposure. NaN for no
    values, as ``np.median`` gives (without its warning).
    """
    values = np.ravel(values)
    if values.size == 0:
        return float("nan")
    middle = values.size // 2
    if values.size % 2:
        return float(np.partition(values, middle)[middle])
    low, high = np.partition(values, (middle - 1, middle))[middle - 1 : middle + 1]
    return float((low + high) / values.dtype.type(2.0))


def as_rows(table: np.ndarray) -> np.ndarray:
    """A C-contiguous float32 ``(P, ...)`` table as ``P`` opaque items, one per row.

    ``take`` on this 1-D view copies one item per index, about twice as fast
    as ``take(..., axis=0)`` on the table itself, which copies each row
    in pieces; :func:`gather_rows` views the result as float32 again.
    """
    rows = np.ascontiguousarray(table, dtype=np.float32)
    row_items = int(np.prod(rows.shape[1:], dtype=np.int64))
    row_type = np.dtype((np.void, rows.itemsize * row_items))
    return rows.reshape(rows.shape[0], row_items).view(row_type).reshape(rows.shape[0])


def gather_rows(rows: np.ndarray, index: np.ndarray, row_shape: tuple[int, ...]) -> np.ndarray:
    """``table[index]`` for ``rows = as_rows(table)``: float32 ``(*index.shape, *row_shape)``."""
    return rows.take(index).view(np.float32).reshape(*index.shape, *row_shape)
