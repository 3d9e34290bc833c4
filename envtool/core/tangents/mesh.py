"""General triangle-mesh helpers of the tangent code: exact welding, smooth normals, splitting.

Everything is linear (or ``n log n`` for the sorts) in the number of corners,
whatever the duplication in the mesh.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "FLT_MIN",
    "weld_rows",
    "cross",
    "normalize",
    "corner_angles",
    "angle_weighted_normals",
    "split_corners",
]

#: The reference MikkTSpace's test for "not zero": ``|x| > FLT_MIN``.
FLT_MIN = float(np.finfo(np.float32).tiny)


def weld_rows(rows: np.ndarray) -> tuple[np.ndarray, int]:
    """Ids of rows that are exactly equal.

    Parameters
    ----------
    rows : array_like, shape ``(n, k)``, float
        One key per row. ``-0.0`` and ``0.0`` count as equal (as ``==`` does).
        Rows holding a NaN are equal to nothing, not even to themselves.

    Returns
    -------
    ids : ndarray of int64, shape ``(n,)``
        ``ids[a] == ids[b]`` exactly when rows ``a`` and ``b`` are equal. Ids are
        numbered in order of first appearance: ``ids[0] == 0`` and every new id is
        one more than the largest before it.
    count : int
        Number of distinct ids.

    Notes
    -----
    Rows are hashed (FNV-style over their 64-bit words) and sorted by hash; rows
    with equal hashes are then compared in full. If two different rows ever share
    a hash, the function falls back to an exact sort of the rows.
    """
    a = np.ascontiguousarray(np.asarray(rows, dtype=np.float64) + 0.0)  # -0.0 -> 0.0
    n = a.shape[0]
    if n == 0:
        return np.zeros(0, np.int64), 0
    a = a.reshape(n, -1)
    words = a.view(np.uint64)
    h = np.full(n, 0xCBF29CE484222325, dtype=np.uint64)
    prime = np.uint64(0x100000001B3)
    with np.errstate(over="ignore"):
        for k in range(words.shape[1]):
            h ^= words[:, k]
            h *= prime
            h ^= h >> np.uint64(29)
    order = np.argsort(h, kind="stable")
    hs = h[order]
    ws = words[order]
    same_hash = hs[1:] == hs[:-1]
    same_row = np.all(ws[1:] == ws[:-1], axis=1)
    nan_rows = np.isnan(a).any(axis=1)
    if np.any(same_hash & ~same_row):  # a collision: fall back to an exact sort
        view = a.view(np.dtype((np.void, a.dtype.itemsize * a.shape[1]))).ravel()
        _, first, group = np.unique(view, return_index=True, return_inverse=True)
        group = group.reshape(-1)
    else:
        new = np.ones(n, dtype=bool)
        new[1:] = ~(same_hash & same_row)
        sorted_ids = np.cumsum(new) - 1
        group = np.empty(n, np.int64)
        group[order] = sorted_ids
        first = order[new]  # the sort is stable: the first row of each run is the earliest
    if nan_rows.any():
        top = int(first.size)
        nan_index = np.flatnonzero(nan_rows)
        group[nan_index] = top + np.arange(nan_index.size)
        first = np.concatenate([first, nan_index])
        present = np.zeros(first.size, dtype=bool)
        present[group] = True
        first = np.where(present, first, n)
    # renumber in order of first appearance (deterministic, layout-independent)
    rank_order = np.argsort(first, kind="stable")
    count = int(np.count_nonzero(first < n))
    rank = np.empty(first.size, dtype=np.int64)
    rank[rank_order] = np.arange(first.size)
    return rank[group], count


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``cross(a, b)`` over the last axis (faster than np.cross for (n, 3))."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def normalize(v: np.ndarray, *, tiny: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Unit vectors along the last axis, and where the length was > tiny."""
    length = np.sqrt(np.einsum("...k,...k->...", v, v))
    ok = length > tiny
    out = np.where(ok[..., None], v / np.where(ok, length, 1.0)[..., None], 0.0)
    return out, ok


def corner_angles(corner_positions: np.ndarray, corner_normals: np.ndarray | None) -> np.ndarray:
    """Angle at every corner, between the two edges leaving it.

    ``corner_positions`` is ``(F, 3, 3)``; with normals ``(F, 3, 3)`` the edges are
    first projected on the tangent plane (as the reference does). Returns
    ``(F, 3)`` radians in ``[0, pi]``.
    """
    p = corner_positions
    prev_edge = np.roll(p, 1, axis=1) - p  # p[i-1] - p[i]
    next_edge = np.roll(p, -1, axis=1) - p  # p[i+1] - p[i]
    if corner_normals is not None:
        n = corner_normals
        prev_edge = prev_edge - np.einsum("fik,fik->fi", n, prev_edge)[..., None] * n
        next_edge = next_edge - np.einsum("fik,fik->fi", n, next_edge)[..., None] * n
    v1, _ = normalize(prev_edge, tiny=FLT_MIN)
    v2, _ = normalize(next_edge, tiny=FLT_MIN)
    cos = np.clip(np.einsum("fik,fik->fi", v1, v2), -1.0, 1.0)
    return np.arccos(cos)


def angle_weighted_normals(positions: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Smooth vertex normals: face normals summed with the corner angle as weight.

    Parameters
    ----------
    positions : array_like, shape ``(V, 3)``, float
        Vertex positions (any unit).
    faces : array_like of int, shape ``(F, 3)``
        Counter-clockwise triangles (front face seen from where the normal points).

    Returns
    -------
    ndarray, shape ``(V, 3)``, float64
        Unit normals. Vertices at exactly the same position share one normal
        (so a UV seam does not crease the shading). A vertex with no healthy
        triangle gets ``(0, 0, 0)``.

    Notes
    -----
    ``N_v = normalize(sum_f alpha_f(v) n_f)`` over the triangles ``f`` around the
    position of ``v``, with ``n_f = normalize((p1 - p0) x (p2 - p0))`` and
    ``alpha_f(v)`` the angle of ``f`` at ``v`` (Thürmer and Wüthrich 1998).
    """
    positions = np.asarray(positions, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    n_vertices = positions.shape[0]
    if faces.shape[0] == 0:
        return np.zeros((n_vertices, 3))
    finite = np.isfinite(positions).all(axis=1)
    position_ids, n_ids = weld_rows(np.where(finite[:, None], positions, np.nan))
    p = positions[faces]
    fn, ok = normalize(cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]))
    ok &= np.isfinite(fn).all(axis=1)
    with np.errstate(invalid="ignore"):
        angles = corner_angles(p, None)
    angles = np.where(ok[:, None] & np.isfinite(angles), angles, 0.0)
    weighted = (angles[..., None] * np.where(ok[:, None], fn, 0.0)[:, None, :]).reshape(-1, 3)
    ids = position_ids[faces.reshape(-1)]
    acc = np.stack(
        [np.bincount(ids, weights=weighted[:, k], minlength=n_ids) for k in range(3)], axis=1
    )
    unit, _ = normalize(acc, tiny=1e-300)
    return unit[position_ids]


def split_corners(*corner_arrays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Vertices of a per-corner mesh: corners with equal attributes welded.

    Parameters
    ----------
    *corner_arrays : ndarray, shape ``(3 F, k_i)``
        Per-corner attributes, compared exactly (as the values to be written).

    Returns
    -------
    first_corner : ndarray of int64, shape ``(V,)``
        For each output vertex, the first corner that has its attributes (output
        vertices are in order of first appearance).
    faces : ndarray of int64, shape ``(F, 3)``
        Output vertex of every corner.
    """
    table = np.concatenate(
        [np.asarray(a, dtype=np.float64).reshape(len(a), -1) for a in corner_arrays], axis=1
    )
    ids, count = weld_rows(table)
    first = np.zeros(count, dtype=np.int64)
    first[ids[::-1]] = np.arange(len(ids) - 1, -1, -1)
    return first, ids.reshape(-1, 3)


def unit32(v) -> np.ndarray:
    """Unit vectors in float32 (zero vectors become ``(1, 0, 0)``), as glTF stores them."""
    v = np.asarray(v, dtype=np.float64)
    length = np.linalg.norm(v, axis=1, keepdims=True)
    unit = np.where(length > 0, v / np.where(length > 0, length, 1.0), [[1.0, 0.0, 0.0]])
    return unit.astype(np.float32)


def tangent32(t) -> np.ndarray:
    """``(n, 4)`` tangents as glTF stores them: float32 unit ``xyz`` and ``w = +-1``."""
    t = np.asarray(t, dtype=np.float64)
    w = np.where(t[:, 3:] < 0, -1.0, 1.0).astype(np.float32)
    return np.concatenate([unit32(t[:, :3]), w], axis=1)
