"""Where each cube texel lands in a lat-long map, by the symmetry of the canonical frame.

Helpers of :mod:`envtool.core.cube.projections`: the canonical lat-long
coordinates of every texel centre are computed once per face size and mapped
to any preset convention whose matrix is a signed permutation by flips and
transpositions of the faces; a face's source pixel coordinates are scaled from
them a block of rows at a time (:class:`FaceCoordinates`).
"""

from __future__ import annotations

import numpy as np

from envtool.core import conventions

__all__ = [
    "FaceCoordinates",
    "canonical_to_world",
    "face_in_canonical",
    "is_signed_permutation",
    "latlong_face_xy",
]


def _canonical_face_uv(n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Canonical lat-long ``(u, v)`` of every texel centre, per face, by symmetry.

    The four side faces share ``v`` and differ in ``u`` by quarter turns; on
    them ``u`` depends on the column only (returned as a broadcast view). -Y is
    +Y flipped. So six faces cost two faces' worth of trigonometry, done in
    float32 (``u W`` is then exact to 3e-4 pixel for W = 4096).
    """
    c = conventions.texel_centres(n).astype(np.float32)
    two_pi = np.float32(2 * np.pi)
    half = np.float32(0.5)
    u_col = np.arctan(c) / two_pi + half
    tc, sc = c[:, None], c[None, :]
    v_side = half - np.arctan2(-tc, np.sqrt(np.float32(1.0) + sc * sc)) / np.float32(np.pi)
    u_top = np.arctan2(sc, tc) / two_pi + half
    v_top = half - np.arctan2(np.float32(1.0), np.hypot(sc, tc)) / np.float32(np.pi)
    side = {0: 0.25, 1: -0.25, 4: 0.0, 5: 0.5}
    tables = []
    for f in range(6):
        if f in side:
            u = np.broadcast_to(u_col[None, :] + np.float32(side[f]), (n, n))
            tables.append((u, v_side))
        elif f == 2:
            tables.append((u_top, v_top))
        else:
            tables.append((u_top[::-1], np.float32(1.0) - v_top[::-1]))
    return tables


def face_in_canonical(matrix: np.ndarray) -> list[tuple[int, bool, bool, bool]]:
    """For each world face: (canonical face, transpose, flip rows, flip columns).

    ``matrix`` is a signed permutation (every lat-long preset is one), so it
    maps the cube onto itself and each world face onto a canonical face up to
    a flip or transposition of its texel grid.
    """
    axes = conventions.FACE_AXES
    result = []
    for f in range(6):
        major, s_axis, t_axis = (matrix @ a for a in axes[f])
        g = int(np.argmax([np.dot(major, axes[k, 0]) for k in range(6)]))
        s_on_s = float(np.dot(s_axis, axes[g, 1]))
        if abs(s_on_s) > 0.5:  # s stays s: (sc_g, tc_g) = (+-sc, +-tc)
            flip_cols = s_on_s < 0
            flip_rows = float(np.dot(t_axis, axes[g, 2])) < 0
            result.append((g, False, flip_rows, flip_cols))
        else:  # s becomes t: sc_g = +-tc, tc_g = +-sc
            flip_rows = float(np.dot(t_axis, axes[g, 1])) < 0
            flip_cols = float(np.dot(s_axis, axes[g, 2])) < 0
            result.append((g, True, flip_rows, flip_cols))
    return result


def canonical_to_world(canonical: list[np.ndarray], matrix: np.ndarray) -> np.ndarray:
    """Six world faces ``(6, N, N, C)`` from the six faces of the canonical frame."""
    out = []
    for g, transpose, flip_rows, flip_cols in face_in_canonical(matrix):
        a = canonical[g]
        if transpose:
            a = a.transpose(1, 0, 2)
        if flip_rows:
            a = a[::-1]
        if flip_cols:
            a = a[:, ::-1]
        out.append(a)
    return np.ascontiguousarray(np.stack(out))


def is_signed_permutation(m: np.ndarray) -> bool:
    return bool(
        np.all(np.isin(np.round(m, 12), (-1.0, 0.0, 1.0))) and np.all(np.abs(m).sum(0) == 1)
    )


class FaceCoordinates:
    """Source pixel coordinates ``(x, y)`` of one face's texel centres, a block of rows at a time.

    Holds the face's lat-long ``(u, v)`` tables (views of the canonical ones,
    shared between faces) and scales only the rows asked for, where six
    full-size ``x`` and ``y`` tables would stay allocated for as long as the
    resampling lasts.
    """

    def __init__(self, u: np.ndarray, v: np.ndarray, shape: tuple[int, int], edge_inclusive: bool):
        self._u, self._v = u, v
        self._height, self._width = shape
        self._edge_inclusive = edge_inclusive
        # a side face: u depends on the column only (a broadcast view), so x is one row
        self._x_row = self._x(u[:1]) if u.strides[0] == 0 else None

    def _x(self, u: np.ndarray) -> np.ndarray:
        if self._edge_inclusive:
            return np.asarray(np.mod(u, np.float32(1.0)) * np.float32(self._width - 1), np.float32)
        return np.asarray(u * np.float32(self._width) - np.float32(0.5), np.float32)

    def y(self, rows: slice) -> np.ndarray:
        """``y`` of the texels in ``rows``."""
        v = self._v[rows]
        if self._edge_inclusive:
            return np.asarray(v * np.float32(self._height - 1), np.float32)
        return np.asarray(v * np.float32(self._height) - np.float32(0.5), np.float32)

    def rows(self, rows: slice) -> tuple[np.ndarray, np.ndarray]:
        """``(x, y)`` of the texels in ``rows``; on a side face ``x`` is one row, broadcast."""
        y = self.y(rows)
        if self._x_row is not None:
            return np.broadcast_to(self._x_row, y.shape), y
        return self._x(self._u[rows]), y


def latlong_face_xy(
    n: int, shape: tuple[int, int], conv: conventions.LatLongConvention
) -> list[FaceCoordinates]:
    """Source pixel coordinates of every texel centre of the six faces, per face."""
    if is_signed_permutation(conv.to_canonical):
        canonical = _canonical_face_uv(n)
        uv = []
        for g, transpose, flip_rows, flip_cols in face_in_canonical(conv.to_canonical):
            u, v = canonical[g]
            if transpose:
                u, v = u.T, v.T
            if flip_rows:
                u, v = u[::-1], v[::-1]
            if flip_cols:
                u, v = u[:, ::-1], v[:, ::-1]
            uv.append((u, v))
    else:  # any other orthogonal matrix: direct trigonometry
        dirs = conventions.face_directions(n, dtype=np.float64)
        uv = [conventions.directions_to_latlong(dirs[f], conv) for f in range(6)]
    return [FaceCoordinates(u, v, shape, conv.edge_inclusive) for u, v in uv]
