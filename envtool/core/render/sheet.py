"""Contact sheets: labelled panels in a grid, labels composited with "over".

Everything here works on *display-linear* RGB in ``[0, 1]`` (the output of
:func:`envtool.core.render.scene.tone_map`); encode the sheet with
:func:`envtool.core.render.scene.display_to_srgb8` to write it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from envtool.core.render.blend import over
from envtool.core.render.text import CELL_HEIGHT, text_mask

__all__ = ["label_panel", "contact_sheet", "error_heat", "downsample_to"]

#: straight-alpha RGBA of the strip behind a label and of the label text
LABEL_BACKING = (0.0, 0.0, 0.0, 0.6)
LABEL_INK = (1.0, 1.0, 1.0)


def _rgb(panel) -> np.ndarray:
    p = np.asarray(panel, dtype=np.float32)
    if p.ndim == 2:
        p = p[..., None]
    if p.ndim != 3 or p.shape[-1] not in (1, 3, 4):
        raise ValueError(
            f"a panel must be (H, W), (H, W, 1), (H, W, 3) or (H, W, 4), got {p.shape}"
        )
    if p.shape[-1] == 1:
        p = np.repeat(p, 3, axis=-1)
    return p[..., :3]


def label_panel(panel, label: str, *, scale: int = 1) -> np.ndarray:
    """Write ``label`` into the top-left corner of a panel.

    Parameters
    ----------
    panel : array_like, shape ``(H, W)``, ``(H, W, 1)``, ``(H, W, 3)`` or ``(H, W, 4)``
        Display-linear values (alpha, if any, is ignored: the panel is opaque).
    label : str
    scale : int
        Font scale (7 scale pixels high).

    Returns
    -------
    ndarray, shape ``(H, W, 3)``, float32
        The panel with a translucent dark strip (``LABEL_BACKING``) and white
        text, each composited with :func:`envtool.core.render.blend.over` (strip
        first, text on top: back to front). Text that does not fit is cut off.
    """
    rgb = _rgb(panel)
    height, width = rgb.shape[:2]
    rgba = np.concatenate([rgb, np.ones((height, width, 1), np.float32)], axis=-1)
    if not label:
        return rgb.copy()
    mask = text_mask(label, scale=scale)
    pad = scale
    strip_h = min(CELL_HEIGHT * scale + pad, height)
    strip_w = min(mask.shape[1] + 2 * pad, width)
    rgba[:strip_h, :strip_w] = over(np.asarray(LABEL_BACKING, np.float32), rgba[:strip_h, :strip_w])
    mh = min(mask.shape[0], height - pad)
    mw = min(mask.shape[1], width - pad)
    if mh > 0 and mw > 0:
        ink = np.empty((mh, mw, 4), np.float32)
        ink[..., :3] = LABEL_INK
        ink[..., 3] = mask[:mh, :mw]
        region = rgba[pad : pad + mh, pad : pad + mw]
        rgba[pad : pad + mh, pad : pad + mw] = over(ink, region)
    return rgba[..., :3]


def contact_sheet(
    panels: Sequence[np.ndarray],
    labels: Sequence[str] | None = None,
    *,
    columns: int = 4,
    gap: int = 4,
    background: float = 0.18,
    label_scale: int = 1,
    title: str = "",
) -> np.ndarray:
    """Arrange labelled panels in a grid, row by row.

    Parameters
    ----------
    panels : sequence of arrays, each ``(H_k, W_k[, C])``, float
        Display-linear panels; smaller panels are placed top-left in a cell
        the size of the largest.
    labels : sequence of str, optional
        One label per panel.
    columns : int
        Panels per row (fewer when there are fewer panels).
    gap : int
        Pixels between cells and around the sheet.
    background : float
        Display-linear grey between the panels.
    label_scale : int
        Font scale of the labels (and of the title).
    title : str
        A line of text above the grid.

    Returns
    -------
    ndarray, shape ``(H, W, 3)``, float32, display-linear
    """
    if not panels:
        raise ValueError("contact_sheet needs at least one panel")
    labels = list(labels) if labels is not None else [""] * len(panels)
    if len(labels) != len(panels):
        raise ValueError(f"{len(panels)} panels but {len(labels)} labels")
    cells = [label_panel(p, lab, scale=label_scale) for p, lab in zip(panels, labels, strict=True)]
    cell_h = max(c.shape[0] for c in cells)
    cell_w = max(c.shape[1] for c in cells)
    columns = max(1, min(int(columns), len(cells)))
    rows = -(-len(cells) // columns)
    title_h = (CELL_HEIGHT * label_scale + gap) if title else 0
    sheet = np.full(
        (gap + title_h + rows * (cell_h + gap), gap + columns * (cell_w + gap), 3),
        background,
        dtype=np.float32,
    )
    if title:
        mask = text_mask(title, scale=label_scale)[:, : sheet.shape[1] - gap]
        region = sheet[gap : gap + mask.shape[0], gap : gap + mask.shape[1]]
        region[:] = region * (1 - mask[..., None]) + mask[..., None] * np.float32(1.0)
    for index, cell in enumerate(cells):
        r, c = divmod(index, columns)
        y = gap + title_h + r * (cell_h + gap)
        x = gap + c * (cell_w + gap)
        sheet[y : y + cell.shape[0], x : x + cell.shape[1]] = cell
    return sheet


def error_heat(error, *, vmax: float = 1.0) -> np.ndarray:
    """Colour an error map black -> red -> yellow -> white.

    Parameters
    ----------
    error : array_like, shape ``(H, W)``, float, >= 0
    vmax : float
        The error shown as white.

    Returns
    -------
    ndarray, shape ``(H, W, 3)``, float32, display-linear
        With ``e = clip(error / vmax, 0, 1)``: red ``min(3 e, 1)``, green
        ``clip(3 e - 1, 0, 1)``, blue ``clip(3 e - 2, 0, 1)``. NaN is shown
        as magenta.
    """
    e = np.asarray(error, dtype=np.float32)
    nan = np.isnan(e)
    e = np.clip(np.nan_to_num(e, nan=0.0) / np.float32(vmax), 0.0, 1.0)
    rgb = np.stack(
        [np.minimum(3 * e, 1), np.clip(3 * e - 1, 0, 1), np.clip(3 * e - 2, 0, 1)], axis=-1
    )
    rgb[nan] = (1.0, 0.0, 1.0)
    return rgb.astype(np.float32)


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
    """
    p = np.asarray(panel, dtype=np.float32)
    f = max(1, -(-max(p.shape[0], p.shape[1]) // int(size)))
    if f == 1:
        return p
    h, w = (p.shape[0] // f) * f, (p.shape[1] // f) * f
    p = p[:h, :w]
    return (
        p.reshape(h // f, f, w // f, f, *p.shape[2:])
        .mean(axis=(1, 3), dtype=np.float64)
        .astype(np.float32)
    )
