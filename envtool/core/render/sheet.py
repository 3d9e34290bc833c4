"""Contact sheets as arrays: the grid, label boxes composited with "over", colour-bar ramps.

Everything here works on *display-linear* RGB in ``[0, 1]`` (the output of
:func:`envtool.core.render.scene.tone_map`). The glyphs of the labels come from
the I/O layer (:mod:`envtool.io.sheets` renders them with OpenImageIO's
``render_text``) as coverage masks; this module only places and composites them.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from envtool.core.render.blend import over

__all__ = [
    "LABEL_BACKING",
    "LABEL_INK",
    "SheetLayout",
    "sheet_layout",
    "label_font_size",
    "composite_label",
    "colour_bar_ramp",
    "downsample_to",
    "as_panel",
]

#: straight-alpha RGBA of the box behind a label, and the RGB of the label text
LABEL_BACKING = (0.0, 0.0, 0.0, 0.65)
LABEL_INK = (1.0, 1.0, 1.0)


class SheetLayout(NamedTuple):
    """Where the cells of a contact sheet go.

    Attributes
    ----------
    height, width : int
        Size of the whole sheet in pixels.
    cell_height, cell_width : int
    origins : tuple of (row, column) pairs
        Top-left pixel of each cell, row by row.
    header_height : int
        Pixels reserved above the grid (for the title).
    gap : int
    """

    height: int
    width: int
    cell_height: int
    cell_width: int
    origins: tuple[tuple[int, int], ...]
    header_height: int
    gap: int


def sheet_layout(
    count: int,
    cell_height: int,
    cell_width: int,
    *,
    columns: int,
    gap: int = 4,
    header_height: int = 0,
) -> SheetLayout:
    """Lay out ``count`` cells of one size in a grid, row by row, under a header.

    Parameters
    ----------
    count : int, >= 1
    cell_height, cell_width : int, >= 1
    columns : int
        Cells per row (fewer when there are fewer cells).
    gap : int
        Pixels between cells and around the sheet.
    header_height : int
        Pixels above the grid (the title; the gap below it is added here).

    Returns
    -------
    SheetLayout
        ``width = gap + columns (cell_width + gap)``, ``height = gap + header +
        rows (cell_height + gap)`` with ``header = header_height + gap`` when
        there is a header.
    """
    if count < 1:
        raise ValueError("a contact sheet needs at least one cell")
    if cell_height < 1 or cell_width < 1:
        raise ValueError(f"cells must be at least 1x1 pixels, got {cell_width}x{cell_height}")
    columns = max(1, min(int(columns), int(count)))
    rows = -(-int(count) // columns)
    header = header_height + gap if header_height > 0 else 0
    origins = tuple(
        (gap + header + r * (cell_height + gap), gap + c * (cell_width + gap))
        for r, c in (divmod(i, columns) for i in range(count))
    )
    return SheetLayout(
        height=gap + header + rows * (cell_height + gap),
        width=gap + columns * (cell_width + gap),
        cell_height=int(cell_height),
        cell_width=int(cell_width),
        origins=origins,
        header_height=int(header_height),
        gap=int(gap),
    )


def label_font_size(cell_width: int) -> int:
    """Font size in pixels for the labels of cells ``cell_width`` wide.

    One twenty-fourth of the cell width, at least 11 px (the smallest size
    DroidSans stays legible at) and at most 28 px: a 512-pixel view gets 21 px,
    a 256-pixel one 11 px.
    """
    return int(min(28, max(11, round(cell_width / 24))))


def as_panel(panel) -> np.ndarray:
    """A panel as ``(H, W, 3)`` float32 RGB: grey is repeated, alpha dropped."""
    p = np.asarray(panel, dtype=np.float32)
    if p.ndim == 2:
        p = p[..., None]
    if p.ndim != 3 or p.shape[-1] not in (1, 3, 4):
        raise ValueError(
            f"a panel must be (H, W), (H, W, 1), (H, W, 3) or (H, W, 4), got {p.shape}"
        )
    if p.shape[-1] == 1:
        return np.repeat(p, 3, axis=-1)
    return p[..., :3]


def composite_label(panel, coverage, *, top: int = 0, left: int = 0, pad: int = 3) -> np.ndarray:
    """Put a label's glyphs on a dark box over a panel, both with Porter-Duff "over".

    Parameters
    ----------
    panel : array_like, shape ``(H, W, 3)``, float, display-linear
    coverage : array_like, shape ``(h, w)``, float in ``[0, 1]``
        Glyph coverage of the label text (1 is ink).
    top, left : int
        Where the box starts in the panel.
    pad : int
        Box margin around the text.

    Returns
    -------
    ndarray, shape ``(H, W, 3)``, float32
        ``LABEL_BACKING`` over the panel in a box ``h + 2 pad`` by ``w + 2 pad``,
        then ``LABEL_INK`` at alpha ``coverage`` over that (back to front; Porter
        and Duff 1984). Whatever does not fit in the panel is not drawn (the
        callers size and wrap the text to fit).
    """
    out = as_panel(panel).copy()
    mask = np.asarray(coverage, dtype=np.float32)
    height, width = out.shape[:2]
    box_bottom = min(height, top + mask.shape[0] + 2 * pad)
    box_right = min(width, left + mask.shape[1] + 2 * pad)
    if box_bottom <= top or box_right <= left:
        return out
    # only the box is composited (opaque panel: alpha 1 under it)
    box = out[top:box_bottom, left:box_right]
    rgba = np.concatenate([box, np.ones((*box.shape[:2], 1), np.float32)], axis=-1)
    rgba = over(np.asarray(LABEL_BACKING, np.float32), rgba)
    y0, x0 = pad, pad
    mh = max(0, min(mask.shape[0], rgba.shape[0] - y0))
    mw = max(0, min(mask.shape[1], rgba.shape[1] - x0))
    if mh and mw:
        ink = np.empty((mh, mw, 4), np.float32)
        ink[..., :3] = LABEL_INK
        ink[..., 3] = np.clip(mask[:mh, :mw], 0.0, 1.0)
        rgba[y0 : y0 + mh, x0 : x0 + mw] = over(ink, rgba[y0 : y0 + mh, x0 : x0 + mw])
    box[:] = rgba[..., :3]
    return out


def colour_bar_ramp(width: int, height: int = 1) -> np.ndarray:
    """The values of a horizontal colour bar: ``0`` at the left pixel centre to ``1`` at the right.

    Returns
    -------
    ndarray, shape ``(height, width)``, float32
        Column ``i`` holds ``i / (width - 1)`` (0 everywhere when ``width`` is 1).
    """
    width, height = int(width), int(height)
    ramp = np.linspace(0.0, 1.0, width, dtype=np.float32) if width > 1 else np.zeros(1, np.float32)
    return np.broadcast_to(ramp, (height, width)).copy()


def downsample_to(panel, size: int) -> np.ndarray:
    """Shrink a panel by an integer box filter until it fits in ``size x size``.

    Parameters
    ----------
    panel : array_like, shape ``(H, W)`` or ``(H, W, C)``, float
    size : int, >= 1

    Returns
    -------
    ndarray, float32
        The mean of each ``f x f`` block with ``f = ceil(max(H, W) / size)``
        (rows and columns beyond a multiple of ``f`` are dropped); the panel
        itself (as float32) when it already fits.

    Notes
    -----
    The ``f^2`` strided planes ``panel[i::f, j::f]`` are added one after the
    other in float32 (row by row of the block), then scaled by ``1 / f^2``:
    five times faster than a reduction over the block axes of a reshaped view,
    and for the few hundred terms of a preview within a few float32 ulps of it.
    """
    p = np.asarray(panel, dtype=np.float32)
    f = max(1, -(-max(p.shape[0], p.shape[1]) // int(size)))
    if f == 1:
        return p
    h, w = (p.shape[0] // f) * f, (p.shape[1] // f) * f
    total = p[0:h:f, 0:w:f].copy()
    for i in range(f):
        for j in range(f):
            if i or j:
                np.add(total, p[i:h:f, j:w:f], out=total)
    total *= np.float32(1.0 / (f * f))
    return total
