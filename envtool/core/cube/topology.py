"""Topology of the cube: its 12 edges and 8 corners, derived from the face table.

Every edge and corner comes from :data:`envtool.core.conventions.FACE_AXES` by
geometry, never from a hand-written table: a side of a face is the segment of
the face plane with ``sc`` or ``tc`` fixed at ``+-1``, and the face beyond it is
the one whose major axis is the side's outward direction. The seam check
(:mod:`envtool.core.cube.seams`) and the tests of edge-aware sampling walk the
cube through these.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from envtool.core.conventions import FACE_AXES, FACE_NAMES

__all__ = [
    "SIDES",
    "CubeEdge",
    "CubeCorner",
    "cube_edges",
    "cube_corners",
    "edge_texels",
]

#: The four sides of a face image: first row, last row, first column, last column.
SIDES: tuple[str, ...] = ("top", "bottom", "left", "right")

# side -> (which face coordinate is fixed: 0 = sc (column), 1 = tc (row), its value)
_SIDE_FIXED = {"top": (1, -1.0), "bottom": (1, 1.0), "left": (0, -1.0), "right": (0, 1.0)}


@dataclass(frozen=True)
class CubeEdge:
    """One of the 12 cube edges: side ``side_a`` of ``face_a`` meets ``side_b`` of ``face_b``.

    Texels along a side are counted left to right (top/bottom) or top to bottom
    (left/right). ``reversed`` is True when texel ``k`` of ``side_a`` meets texel
    ``N - 1 - k`` of ``side_b``.
    """

    face_a: int
    side_a: str
    face_b: int
    side_b: str
    reversed: bool

    @property
    def name(self) -> str:
        return f"{FACE_NAMES[self.face_a]}.{self.side_a}|{FACE_NAMES[self.face_b]}.{self.side_b}"


@dataclass(frozen=True)
class CubeCorner:
    """One of the 8 cube corners: ``position`` is ``(x, y, z)`` in ``{-1, +1}^3``;
    ``texels[i] = (face, row_end, column_end)`` with ``row_end``/``column_end`` 0 for
    the first row/column of the face and 1 for the last."""

    position: tuple[int, int, int]
    texels: tuple[tuple[int, int, int], ...]

    @property
    def name(self) -> str:
        return (
            "".join("+" if c > 0 else "-" for c in self.position)
            + " ("
            + ",".join(FACE_NAMES[f] for f, _, _ in self.texels)
            + ")"
        )


def _side_endpoints(face: int, side: str) -> tuple[np.ndarray, np.ndarray]:
    # 3D points of the start and end of a side (start: smaller free coordinate).
    major, s_axis, t_axis = FACE_AXES[face]
    which, value = _SIDE_FIXED[side]
    pts = []
    for free in (-1.0, 1.0):
        sc, tc = (value, free) if which == 0 else (free, value)
        pts.append(major + sc * s_axis + tc * t_axis)
    return pts[0], pts[1]


def _face_of_major(axis: np.ndarray) -> int:
    for f in range(6):
        if np.array_equal(FACE_AXES[f, 0], axis):
            return f
    raise AssertionError(f"no face has major axis {axis}")  # pragma: no cover


def _side_on_face(face: int, p0: np.ndarray, p1: np.ndarray) -> tuple[str, bool]:
    # Which side of ``face`` runs through p0 -> p1, and whether it runs backwards.
    _, s_axis, t_axis = FACE_AXES[face]
    c0 = np.array([p0 @ s_axis, p0 @ t_axis])
    c1 = np.array([p1 @ s_axis, p1 @ t_axis])
    for side, (which, value) in _SIDE_FIXED.items():
        if c0[which] == value and c1[which] == value:
            free = 1 - which
            return side, bool(c0[free] > c1[free])
    raise AssertionError("edge endpoints are not on one side")  # pragma: no cover


@functools.lru_cache(maxsize=1)
def cube_edges() -> tuple[CubeEdge, ...]:
    """The 12 edges of the cube, derived from the face table.

    Returns
    -------
    tuple of 12 :class:`CubeEdge`, each edge once (``face_a < face_b``).

    Notes
    -----
    Side ``side`` of face ``f`` is the segment of the face plane with ``sc`` or
    ``tc`` fixed at ``+-1``; its 3D end points are
    ``major + sc * s_axis + tc * t_axis``. Beyond it lies the face whose major
    axis is the side's outward direction (``-t_axis`` for the top row,
    ``+t_axis`` for the bottom, ``-+s_axis`` for the left and right columns).
    Projecting the end points onto that face's ``(s_axis, t_axis)`` tells which
    of its sides they span and in which direction.
    """
    outward = {"top": (2, -1.0), "bottom": (2, 1.0), "left": (1, -1.0), "right": (1, 1.0)}
    edges = []
    for f in range(6):
        for side in SIDES:
            row, sign = outward[side]
            g = _face_of_major(sign * FACE_AXES[f, row])
            if g < f:
                continue
            p0, p1 = _side_endpoints(f, side)
            side_b, rev = _side_on_face(g, p0, p1)
            edges.append(CubeEdge(f, side, g, side_b, rev))
    assert len(edges) == 12
    return tuple(edges)


@functools.lru_cache(maxsize=1)
def cube_corners() -> tuple[CubeCorner, ...]:
    """The 8 corners of the cube, derived from the face table.

    Notes
    -----
    Corner ``c`` in ``{-1, +1}^3`` touches the face of each axis ``k`` with
    major axis ``c_k e_k``; on that face it is at ``sc = c . s_axis``,
    ``tc = c . t_axis`` (each ``+-1``): the first or last column and row.
    """
    corners = []
    for x in (1, -1):
        for y in (1, -1):
            for z in (1, -1):
                c = np.array([x, y, z], dtype=np.float64)
                texels = []
                for k in range(3):
                    f = 2 * k + (0 if c[k] > 0 else 1)
                    _, s_axis, t_axis = FACE_AXES[f]
                    texels.append((f, int(c @ t_axis > 0), int(c @ s_axis > 0)))
                corners.append(CubeCorner((x, y, z), tuple(sorted(texels))))
    return tuple(corners)


def edge_texels(size: int, face: int, side: str, depth: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of the texel line ``depth`` texels in from ``side``.

    Returns
    -------
    rows, columns : ndarray of intp, shape ``(size,)``
        In the order along the side (left to right or top to bottom).
    """
    k = np.arange(size)
    d = np.full(size, depth)
    if side == "top":
        return d, k
    if side == "bottom":
        return size - 1 - d, k
    if side == "left":
        return k, d
    if side == "right":
        return k, size - 1 - d
    raise ValueError(f"unknown side {side!r}")
