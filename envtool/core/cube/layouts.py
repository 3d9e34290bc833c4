"""Cube-map layouts: six faces packed into one image, and back.

A cube map in memory is a float32 array ``(6, N, N, C)`` with faces in the order
of :data:`envtool.core.conventions.FACE_TOKENS` (``px nx py ny pz nz``), each
face oriented by the face table in :mod:`envtool.core.conventions`. The layouts
below place those faces in a grid of ``N x N`` cells (``.`` is an empty cell)::

    hcross (4:3)          vcross (3:4)       hstrip (6:1)            vstrip (1:6)
    .  +Y .  .            .  +Y .            +X -X +Y -Y +Z -Z       +X
    -X +Z +X -Z           -X +Z +X                                   -X
    .  -Y .  .            .  -Y .                                    +Y
                          .  -Z* .                                   -Y
                                                                     +Z
                                                                     -Z

``-Z*``: in the vertical cross the -Z face is stored rotated by 180 degrees, so
that its top row (after the rotation: its original bottom row, flipped) touches
the bottom row of -Y, as cmft (``imageCrossFromCubemap``: ``IMAGE_OP_FLIP_X |
IMAGE_OP_FLIP_Y`` on -Z), NVIDIA Texture Tools and CubeMapGen store it. Every
other face is stored as is. The horizontal cross is cmft's and py360convert's
"dice"; the strips are cmft's ``HStrip`` / ``VStrip`` (faces in face order).

Empty cells are 0 in every channel (so alpha, if any, is 0 there too).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from envtool.errors import InvalidInputError, ParameterError

__all__ = [
    "LAYOUTS",
    "Layout",
    "LayoutCell",
    "get_layout",
    "layout_from_shape",
    "pack_layout",
    "unpack_layout",
]

LayoutName = Literal["hcross", "vcross", "hstrip", "vstrip"]


@dataclass(frozen=True)
class LayoutCell:
    """Where one face sits in a layout.

    Attributes
    ----------
    row, column : int
        Grid cell of the face (in units of the face size ``N``).
    quarter_turns : int
        Counter-clockwise quarter turns applied to the face image when it is
        stored (``np.rot90(face, quarter_turns)``); 0 except for the vcross -Z (2).
    """

    row: int
    column: int
    quarter_turns: int = 0


@dataclass(frozen=True)
class Layout:
    """A grid of ``rows x columns`` face cells; ``cells[f]`` places face ``f``."""

    name: str
    rows: int
    columns: int
    cells: tuple[LayoutCell, ...]
    description: str = ""


def _layouts() -> dict[str, Layout]:
    c = LayoutCell
    return {
        "hcross": Layout(
            "hcross",
            3,
            4,
            # +X, -X, +Y, -Y, +Z, -Z
            (c(1, 2), c(1, 0), c(0, 1), c(2, 1), c(1, 1), c(1, 3)),
            "horizontal cross 4:3 (cmft HCross, py360convert dice)",
        ),
        "vcross": Layout(
            "vcross",
            4,
            3,
            (c(1, 2), c(1, 0), c(0, 1), c(2, 1), c(1, 1), c(3, 1, 2)),
            "vertical cross 3:4, -Z rotated 180 degrees (cmft VCross, NVTT, CubeMapGen)",
        ),
        "hstrip": Layout(
            "hstrip", 1, 6, tuple(c(0, f) for f in range(6)), "horizontal strip 6:1, face order"
        ),
        "vstrip": Layout(
            "vstrip", 6, 1, tuple(c(f, 0) for f in range(6)), "vertical strip 1:6, face order"
        ),
    }


_LAYOUTS = _layouts()

#: Names of the single-image cube layouts.
LAYOUTS: tuple[str, ...] = tuple(_LAYOUTS)


def get_layout(layout: str) -> Layout:
    """The :class:`Layout` called ``layout``; :class:`ParameterError` if there is none."""
    try:
        return _LAYOUTS[layout]
    except (KeyError, TypeError):
        raise ParameterError(
            f"unknown cube layout {layout!r}; use one of {', '.join(LAYOUTS)}"
        ) from None


def layout_from_shape(height: int, width: int) -> str | None:
    """The layout whose aspect ratio an image of ``height x width`` has, or None.

    4:3 is ``hcross``, 3:4 ``vcross``, 6:1 ``hstrip``, 1:6 ``vstrip``; the ratio
    must be exact (then the face size ``N`` is an integer). A zero-sized image
    has no layout.
    """
    h, w = int(height), int(width)
    if h <= 0 or w <= 0:
        return None
    for name, lay in _LAYOUTS.items():
        if h * lay.columns == w * lay.rows:
            return name
    return None


def pack_layout(faces: np.ndarray, layout: LayoutName) -> np.ndarray:
    """Place six cube faces into one image in ``layout``.

    Parameters
    ----------
    faces : array_like, shape ``(6, N, N, C)``
        Faces in face order, any dtype (kept).
    layout : {"hcross", "vcross", "hstrip", "vstrip"}

    Returns
    -------
    ndarray, shape ``(rows N, columns N, C)``, dtype of ``faces``
        Empty cells are 0.

    Raises
    ------
    ParameterError
        Unknown ``layout``.
    InvalidInputError
        ``faces`` is not ``(6, N, N, C)`` with ``N >= 1``.
    """
    lay = get_layout(layout)
    f = np.asarray(faces)
    if f.ndim != 4 or f.shape[0] != 6 or f.shape[1] != f.shape[2] or f.shape[1] < 1:
        raise InvalidInputError(f"cube faces must have shape (6, N, N, C); got {tuple(f.shape)}")
    n = f.shape[1]
    out = np.zeros((lay.rows * n, lay.columns * n, f.shape[3]), dtype=f.dtype)
    for face, cell in enumerate(lay.cells):
        out[cell.row * n : (cell.row + 1) * n, cell.column * n : (cell.column + 1) * n] = np.rot90(
            f[face], cell.quarter_turns, axes=(0, 1)
        )
    return out


def unpack_layout(image: np.ndarray, layout: LayoutName) -> np.ndarray:
    """Cut the six cube faces out of an image in ``layout``.

    Parameters
    ----------
    image : array_like, shape ``(H, W, C)`` or ``(H, W)``
        ``H : W`` must be exactly the layout's ``rows : columns``.
    layout : {"hcross", "vcross", "hstrip", "vstrip"}

    Returns
    -------
    ndarray, shape ``(6, N, N, C)``, dtype of ``image``
        A new array (not a view), faces in face order, each in the orientation
        of the face table (the vcross -Z is turned back by 180 degrees).

    Raises
    ------
    ParameterError
        Unknown ``layout``.
    InvalidInputError
        The image's shape does not fit the layout.
    """
    lay = get_layout(layout)
    img = np.asarray(image)
    if img.ndim == 2:
        img = img[..., None]
    if img.ndim != 3:
        raise InvalidInputError(f"a {layout} image must be (H, W, C); got shape {img.shape}")
    h, w = img.shape[:2]
    if h == 0 or w == 0 or h * lay.columns != w * lay.rows:
        found = layout_from_shape(h, w)
        hint = f" (it looks like {found})" if found else ""
        raise InvalidInputError(
            f"a {layout} image must be {lay.columns}:{lay.rows} (width:height); got {w}x{h}{hint}"
        )
    n = h // lay.rows
    out = np.empty((6, n, n, img.shape[2]), dtype=img.dtype)
    for face, cell in enumerate(lay.cells):
        block = img[cell.row * n : (cell.row + 1) * n, cell.column * n : (cell.column + 1) * n]
        out[face] = np.rot90(block, -cell.quarter_turns, axes=(0, 1))
    return out
