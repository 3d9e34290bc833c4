"""Contact sheets finished with OpenImageIO: label text, FLIP's colour map, FLIP itself.

The grid and the compositing are pure arrays (:mod:`envtool.core.render.sheet`);
this module adds what needs OpenImageIO: glyphs rendered by
``ImageBufAlgo.render_text`` in the DroidSans font that OpenImageIO's wheel
bundles, the "magma" colour map of ``ImageBufAlgo.color_map`` (the map NVIDIA's
FLIP shows its error maps in; Andersson et al. 2020), the FLIP metric
(``ImageBufAlgo.FLIP_diff``); the sheet is written as an 8-bit sRGB PNG by the
project's PNG writer (:mod:`envtool.io.png`).

A :class:`SheetCanvas` holds the sheet as 8-bit sRGB and takes one panel at a
time, so a sheet of many large views costs one byte per sample plus one panel
in float, not every panel in float.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from envtool.core.render import sheet as core_sheet
from envtool.errors import InvalidInputError, ParameterError
from envtool.io.formats import DEFAULT_PNG_LEVEL

__all__ = [
    "FONT",
    "flip_error",
    "magma",
    "text_width",
    "wrap_text",
    "text_coverage",
    "SheetCanvas",
    "check_sheet_path",
    "encode_srgb8",
]

#: deflate level of sheet PNGs: every command's PNG default (ISA-L's level 1 in
#: :mod:`envtool.io.png`)
PNG_COMPRESSION = DEFAULT_PNG_LEVEL

#: the font OpenImageIO's wheel bundles (share/fonts/OpenImageIO/DroidSans.ttf)
FONT = "DroidSans"

#: colour of a NaN in an error map (magma never reaches it)
NAN_COLOUR = (1.0, 0.0, 1.0)


def flip_error(reference: np.ndarray, test: np.ndarray) -> tuple[float, float, np.ndarray]:
    """LDR FLIP between two display-linear images, by OpenImageIO.

    Parameters
    ----------
    reference, test : ndarray, shape ``(H, W, 3)``, float32, display-linear ``[0, 1]``
        OpenImageIO's FLIP takes linear values and applies the sRGB curve itself
        (measured: a 0.01 step near black scores higher than one near white).

    Returns
    -------
    mean, max : float
        Mean and largest per-pixel FLIP error, in ``[0, 1]`` (0 is identical).
    error_map : ndarray, shape ``(H, W)``, float32

    Notes
    -----
    ``ImageBufAlgo.FLIP_diff(ref, test, hdr=0)`` with OpenImageIO's default
    viewing condition (pixels per degree) and no tone mapping (the inputs are
    already tone mapped). Images over two megapixels are compared in bands of
    512 rows with 48 rows of context on each side, so memory stays bounded;
    the map is the one of the whole image.

    References
    ----------
    P. Andersson, J. Nilsson, T. Akenine-Moeller, M. Oskarsson, K. Aastroem and
    M. D. Fairchild, "FLIP: A Difference Evaluator for Alternating Images",
    Proc. ACM Comput. Graph. Interact. Tech. 3(2), 2020.
    """
    reference = np.ascontiguousarray(reference, dtype=np.float32)
    test = np.ascontiguousarray(test, dtype=np.float32)
    height, width = reference.shape[:2]
    if height * width <= _FLIP_BAND_PIXELS or height <= _FLIP_BAND_ROWS + 2 * _FLIP_MARGIN:
        error_map = _flip_map(reference, test)
    else:
        error_map = np.empty((height, width), np.float32)
        for start in range(0, height, _FLIP_BAND_ROWS):
            stop = min(height, start + _FLIP_BAND_ROWS)
            low, high = max(0, start - _FLIP_MARGIN), min(height, stop + _FLIP_MARGIN)
            band = _flip_map(reference[low:high], test[low:high])
            error_map[start:stop] = band[start - low : stop - low]
    return float(error_map.mean(dtype=np.float64)), float(error_map.max()), error_map


#: images above this many pixels are compared in bands of rows: OpenImageIO's FLIP
#: holds about 140 bytes per pixel while it runs
_FLIP_BAND_PIXELS = 1 << 21
_FLIP_BAND_ROWS = 512
#: rows of context above and below each band: more than the radius of FLIP's widest
#: filter at OpenImageIO's default 67 pixels per degree (about 10 pixels), so every
#: band row sees what it would see in the whole image
_FLIP_MARGIN = 48


def _flip_map(reference: np.ndarray, test: np.ndarray) -> np.ndarray:
    import OpenImageIO as oiio

    result = oiio.ImageBufAlgo.FLIP_diff(oiio.ImageBuf(reference), oiio.ImageBuf(test), hdr=0)
    if result.has_error:  # pragma: no cover - OpenImageIO failure
        raise InvalidInputError(f"FLIP failed: {result.geterror()}")
    return np.asarray(result.get_pixels(oiio.FLOAT))[..., 0].astype(np.float32)


def magma(values, *, vmax: float = 1.0) -> np.ndarray:
    """Colour values in ``[0, vmax]`` with the "magma" map (FLIP's error colour map).

    Parameters
    ----------
    values : array_like, shape ``(H, W)``, float
    vmax : float, > 0
        The value shown as the top of the map (pale yellow); larger values are
        clipped to it, negatives to 0 (black).

    Returns
    -------
    ndarray, shape ``(H, W, 3)``, float32, display-linear
        OpenImageIO's ``color_map(..., "magma")``: the sRGB-encoded magma of
        van der Walt and Smith (matplotlib, 2015) decoded to linear, so the
        sheet's sRGB encoding shows the published colours. NaN is magenta.
    """
    import OpenImageIO as oiio

    v = np.asarray(values, dtype=np.float32)
    if v.ndim != 2:
        raise ValueError(f"magma takes a (H, W) array, got shape {v.shape}")
    nan = np.isnan(v)
    t = np.clip(np.nan_to_num(v, nan=0.0) / np.float32(vmax), 0.0, 1.0)
    buf = oiio.ImageBuf(np.ascontiguousarray(t[..., None]))
    mapped = oiio.ImageBufAlgo.color_map(buf, 0, "magma")
    if mapped.has_error:  # pragma: no cover - OpenImageIO failure
        raise InvalidInputError(f"colour map failed: {mapped.geterror()}")
    rgb = np.asarray(mapped.get_pixels(oiio.FLOAT), dtype=np.float32).reshape(*v.shape, 3)
    rgb[nan] = NAN_COLOUR
    return rgb


#: levels of the sRGB encoding table: quantising to 1/65535 first moves a code
#: value by at most 0.03 (the curve's steepest slope is 12.92 near black)
_SRGB_LEVELS = 65536


@functools.lru_cache(maxsize=1)
def _srgb_table() -> np.ndarray:
    """8-bit sRGB codes of ``i / 65535``: ``round(255 V)`` of the IEC 61966-2-1 curve.

    The curve is :func:`envtool.core.colour.linear_to_srgb` (numpy; OpenImageIO's
    ``colorconvert`` of the same levels takes 30 to 70 ms and differs only where
    ``255 V`` is within 0.0005 of a half, 35 levels).
    """
    from envtool.core.colour import linear_to_srgb

    levels = np.arange(_SRGB_LEVELS, dtype=np.float64) / (_SRGB_LEVELS - 1)
    table = np.rint(linear_to_srgb(levels) * np.float32(255)).astype(np.uint8)
    table.setflags(write=False)
    return table


def encode_srgb8(display) -> np.ndarray:
    """Display-linear values to 8-bit sRGB (IEC 61966-2-1), through a table.

    Parameters
    ----------
    display : array_like, any shape, float in ``[0, 1]``
        (clipped; NaN is 0)

    Returns
    -------
    ndarray of uint8, same shape
        The code of ``round(65535 x) / 65535`` looked up in a table of the sRGB
        curve: within one code value of
        :func:`envtool.core.render.scene.display_to_srgb8` (equal for all but about
        0.1% of values), without importing colour-science (a second of start-up)
        and ten times faster than encoding each panel.
    """
    top = np.float32(_SRGB_LEVELS - 1)
    # in place on one float32 buffer; fmax takes NaN to 0, and clipping the
    # product is clipping the value
    index = np.atleast_1d(np.multiply(np.asarray(display, dtype=np.float32), top))
    np.fmax(index, np.float32(0.0), out=index)
    np.minimum(index, top, out=index)
    np.rint(index, out=index)
    codes = _srgb_table().take(index.astype(np.uint16))
    return codes.reshape(np.shape(display))


@functools.lru_cache(maxsize=32)
def _line_metrics(fontsize: int) -> tuple[int, int]:
    """Ascent and descent in pixels of DroidSans at ``fontsize`` (from "Hg|")."""
    import OpenImageIO as oiio

    roi = oiio.ImageBufAlgo.text_size("Hg|", fontsize, FONT)
    if not roi.defined:
        return int(round(0.8 * fontsize)), int(round(0.3 * fontsize))
    return -int(roi.ybegin), int(roi.yend)


def _line_height(fontsize: int) -> int:
    ascent, descent = _line_metrics(fontsize)
    return ascent + descent + max(1, fontsize // 8)


@functools.lru_cache(maxsize=4096)
def text_width(text: str, fontsize: int) -> int:
    """Width in pixels of one line of ``text`` in DroidSans at ``fontsize``."""
    import OpenImageIO as oiio

    if not text:
        return 0
    roi = oiio.ImageBufAlgo.text_size(text, fontsize, FONT)
    return int(roi.xend) if roi.defined else 0


def wrap_text(text: str, fontsize: int, width: int) -> list[str]:
    """Break ``text`` into lines no wider than ``width`` pixels.

    Breaks at spaces and, where one word is wider than a line (a long path), after
    a ``/`` or, failing that, between any two characters. Nothing is dropped.
    """
    width = max(int(width), 1)
    lines: list[str] = []
    for paragraph in str(text).splitlines() or [""]:
        line = ""
        for word in paragraph.split(" "):
            candidate = f"{line} {word}" if line else word
            if text_width(candidate, fontsize) <= width:
                line = candidate
                continue
            if line:
                lines.append(line)
            line = ""
            while text_width(word, fontsize) > width and len(word) > 1:
                cut = len(word) - 1
                while cut > 1 and text_width(word[:cut], fontsize) > width:
                    cut -= 1
                slash = word.rfind("/", 0, cut)
                cut = slash + 1 if slash > 0 else cut
                lines.append(word[:cut])
                word = word[cut:]
            line = word
        lines.append(line)
    return lines


def text_coverage(lines: Sequence[str], fontsize: int) -> np.ndarray:
    """Glyph coverage of lines of text, rendered by OpenImageIO's ``render_text``.

    Returns
    -------
    ndarray, shape ``(n_lines * line_height, widest line)``, float32 in ``[0, 1]``
    """
    import OpenImageIO as oiio

    ascent, _ = _line_metrics(fontsize)
    step = _line_height(fontsize)
    width = max((text_width(line, fontsize) for line in lines), default=0) + 2
    height = step * len(lines)
    if not lines or width <= 2:
        return np.zeros((height, 0), np.float32)
    buf = oiio.ImageBuf(oiio.ImageSpec(width, height, 1, oiio.FLOAT))
    for index, line in enumerate(lines):
        if line and not oiio.ImageBufAlgo.render_text(
            buf, 0, index * step + ascent, line, fontsize, FONT, (1.0,)
        ):  # pragma: no cover - the bundled font is always there
            raise InvalidInputError(f"cannot draw text: {buf.geterror() or oiio.geterror()}")
    return np.asarray(buf.get_pixels(oiio.FLOAT), dtype=np.float32).reshape(height, width)


def check_sheet_path(path: str | os.PathLike) -> Path:
    """Refuse a sheet path that is not a ``.png`` or cannot be written, before any rendering."""
    from envtool.io.atomic import check_writable

    target = Path(os.fspath(path))
    if target.suffix.lower() != ".png":
        raise ParameterError(
            f"-o {os.fspath(path)!r}: the contact sheet is a PNG; give a name ending in .png"
        )
    check_writable(target)
    return target


class SheetCanvas:
    """An 8-bit sRGB contact sheet filled one labelled panel at a time.

    Parameters
    ----------
    count : int
        Number of cells.
    cell_height, cell_width : int
        Size of the largest panel.
    columns : int
    title : str
        Wrapped to the sheet's width (never cut off).
    gap : int
    background : float
        Display-linear grey between the panels.
    """

    #: display-linear RGB of the title text
    TITLE_INK = 1.0

    def __init__(
        self,
        count: int,
        cell_height: int,
        cell_width: int,
        *,
        columns: int,
        title: str = "",
        gap: int = 4,
        background: float = 0.18,
        caption_lines: int = 0,
    ) -> None:
        self.fontsize = core_sheet.label_font_size(cell_width)
        self.title_fontsize = int(round(self.fontsize * 1.25))
        self.background = float(background)
        self.panel_height = int(cell_height)
        self.caption_lines = int(caption_lines)
        # small panels get their labels underneath, in a strip of caption_lines lines
        cell_height = self.panel_height + self.caption_lines * _line_height(self.fontsize)
        probe = core_sheet.sheet_layout(count, cell_height, cell_width, columns=columns, gap=gap)
        lines = wrap_text(title, self.title_fontsize, probe.width - 2 * gap) if title else []
        header = _line_height(self.title_fontsize) * len(lines)
        self.layout = core_sheet.sheet_layout(
            count, cell_height, cell_width, columns=columns, gap=gap, header_height=header
        )
        grey = encode_srgb8(np.float32(background))
        self.pixels = np.full((self.layout.height, self.layout.width, 3), grey, dtype=np.uint8)
        if lines:
            mask = text_coverage(lines, self.title_fontsize)
            top = gap + max(0, (header - mask.shape[0]) // 2)
            region = self.pixels[top : top + mask.shape[0], gap : gap + mask.shape[1]]
            mask = mask[: region.shape[0], : region.shape[1], None]
            ink = np.float32(self.TITLE_INK)
            under = np.float32(background)
            region[:] = encode_srgb8(ink * mask + under * (1 - mask))

    @staticmethod
    def caption_lines_for(labels: Sequence[str], cell_width: int) -> int:
        """Lines of caption the longest of ``labels`` needs under cells ``cell_width`` wide."""
        fontsize = core_sheet.label_font_size(cell_width)
        return max((len(wrap_text(label, fontsize, cell_width)) for label in labels), default=0)

    @staticmethod
    def estimate_bytes(count: int, cell_height: int, cell_width: int) -> int:
        """Bytes the sheet's pixels take (8-bit RGB, grid gaps included)."""
        return int(count) * (int(cell_height) + 4) * (int(cell_width) + 4) * 3

    def place(
        self, index: int, panel, label: str = "", *, scale_bar: tuple[float, str] | None = None
    ) -> None:
        """Label a display-linear panel, encode it to sRGB and put it in cell ``index``.

        ``scale_bar=(vmax, name)`` adds a magma colour bar from 0 to ``vmax`` with
        its numbers along the bottom of the panel (for error maps). With
        ``caption_lines``, the label goes under the panel instead, wrapped to its
        width, in white on the background.
        """
        rgb = core_sheet.as_panel(panel)
        height, width = rgb.shape[:2]
        pad = max(2, self.fontsize // 5)
        top, left = self.layout.origins[index]
        if label and self.caption_lines:
            self._caption(top + self.panel_height, left, width, label)
        elif label:
            lines = wrap_text(label, self.fontsize, width - 2 * pad)
            coverage = text_coverage(lines, self.fontsize)
            # a label that would hide more than a third of the picture is left out
            # (panels under about 128 pixels); the title and the report still say it
            if coverage.shape[0] + 2 * pad <= height // 3:
                rgb = core_sheet.composite_label(rgb, coverage, pad=pad)
        if scale_bar is not None:
            rgb = self._scale_bar(rgb, *scale_bar, pad=pad)
        self.pixels[top : top + height, left : left + width] = encode_srgb8(rgb)

    def _caption(self, top: int, left: int, width: int, label: str) -> None:
        lines = wrap_text(label, self.fontsize, width)[: self.caption_lines]
        mask = text_coverage(lines, self.fontsize)[:, :width, None]
        region = self.pixels[top : top + mask.shape[0], left : left + mask.shape[1]]
        mask = mask[: region.shape[0], : region.shape[1]]
        under = np.float32(self.background)
        region[:] = encode_srgb8(np.float32(self.TITLE_INK) * mask + under * (1 - mask))

    def _scale_bar(self, rgb: np.ndarray, vmax: float, name: str, *, pad: int) -> np.ndarray:
        height, width = rgb.shape[:2]
        fontsize = self.fontsize
        bar_height = max(4, fontsize // 2)
        ticks = (0.0, 0.25, 0.5, 0.75, 1.0) if width >= 12 * fontsize else (0.0, 0.5, 1.0)
        numbers = [f"{t * vmax:.3g}" for t in ticks]
        line = _line_height(fontsize)
        box_height = bar_height + line + 3 * pad
        if box_height + 2 * pad > height or width < 4 * pad + 4:
            return rgb
        half_number = max(text_width(n, fontsize) for n in numbers) // 2 + pad
        bar_left = 2 * pad + text_width(name, fontsize) + pad + half_number
        bar_width = width - bar_left - 2 * pad - half_number
        if bar_width < 8:
            bar_left, bar_width, name = 2 * pad, width - 4 * pad, ""
        box_top = height - box_height - pad
        out = core_sheet.composite_label(
            rgb,
            np.zeros((box_height - 2 * pad, width - 4 * pad), np.float32),
            top=box_top,
            left=pad,
            pad=pad,
        )
        bar_top = box_top + pad
        out[bar_top : bar_top + bar_height, bar_left : bar_left + bar_width] = magma(
            core_sheet.colour_bar_ramp(bar_width, bar_height)
        )
        text_top = bar_top + bar_height + pad
        mask = np.zeros((line, width), np.float32)
        if name:  # the name on the numbers' line, left of the bar
            name_mask = text_coverage([name], fontsize)[:, : width - 2 * pad]
            mask[:, 2 * pad : 2 * pad + name_mask.shape[1]] = name_mask
        for t, number in zip(ticks, numbers, strict=True):
            number_mask = text_coverage([number], fontsize)
            w = number_mask.shape[1]
            centre = bar_left + int(round(t * (bar_width - 1)))
            x = int(min(max(centre - w // 2, pad), width - pad - w))
            mask[:, x : x + w] = np.maximum(mask[:, x : x + w], number_mask[:, : width - x])
            out[bar_top + bar_height : text_top, centre : centre + 1] = 1.0  # a tick
        return _ink(out, mask, text_top)

    def write(self, path: str | os.PathLike) -> None:
        """Write the sheet as an 8-bit sRGB PNG (atomically, no timestamp).

        Through :func:`envtool.io.png.write_png` at :data:`PNG_COMPRESSION` (the
        Up filter, ISA-L's deflate): a 1.7-megapixel sheet in about 20 ms, where
        libpng through OpenImageIO took 100 ms at zlib level 1.
        """
        from envtool.io.atomic import atomic_path
        from envtool.io.png import write_png

        target = check_sheet_path(path)
        with atomic_path(target) as temporary:
            write_png(
                temporary,
                self.pixels,
                level=PNG_COMPRESSION,
                colorspace="srgb",
                name=str(target),
            )


def _ink(rgb: np.ndarray, mask: np.ndarray, top: int) -> np.ndarray:
    """White text of coverage ``mask`` composited over ``rgb`` from row ``top``."""
    from envtool.core.render.blend import over

    rows = rgb[top : top + mask.shape[0]]
    m = mask[: rows.shape[0], : rows.shape[1]]
    ink = np.empty((*m.shape, 4), np.float32)
    ink[..., :3] = core_sheet.LABEL_INK
    ink[..., 3] = np.clip(m, 0.0, 1.0)
    under = np.concatenate([rows, np.ones((*rows.shape[:2], 1), np.float32)], axis=-1)
    rows[:] = over(ink, under)[..., :3]
    return rgb
