"""Tests of envtool.io.sheets: FLIP, the magma colour map, text by OpenImageIO, the canvas."""

import numpy as np
import pytest

from envtool.core.render.scene import display_to_srgb8
from envtool.io.sheets import (
    SheetCanvas,
    encode_srgb8,
    flip_error,
    magma,
    text_coverage,
    text_width,
    wrap_text,
)


def test_flip_error_is_zero_for_identical_images_and_grows_with_difference():
    rng = np.random.default_rng(5)
    a = rng.random((32, 32, 3)).astype(np.float32)
    mean, peak, error_map = flip_error(a, a)
    assert mean == 0.0 and peak == 0.0 and error_map.shape == (32, 32)
    small = flip_error(a, np.clip(a + 0.02, 0, 1))[0]
    large = flip_error(a, np.clip(a + 0.2, 0, 1))[0]
    assert 0 < small < large <= 1


# matplotlib's _magma_data (van der Walt and Smith 2015), the table FLIP's error maps use:
# entries 0, 128 and 255, sRGB-encoded
MAGMA_SRGB = {
    0: (0.001462, 0.000466, 0.013866),
    128: (0.716387, 0.214982, 0.474720),
    255: (0.987053, 0.991438, 0.749504),
}


def test_magma_shows_the_published_colours_once_encoded_to_srgb():
    values = np.array([[index / 255 for index in MAGMA_SRGB]], np.float32)
    shown = magma(values)  # display-linear
    from envtool.core.colour import linear_to_srgb

    encoded = linear_to_srgb(shown)[0]
    for got, expected in zip(encoded, MAGMA_SRGB.values(), strict=True):
        np.testing.assert_allclose(got, expected, atol=0.01)
    # vmax scales, values beyond it clip, NaN is marked
    scaled = magma(np.array([[0.5, 2.0, -1.0, np.nan]], np.float32), vmax=0.5)[0]
    np.testing.assert_allclose(scaled[0], scaled[1])
    np.testing.assert_allclose(scaled[2], magma(np.zeros((1, 1)))[0, 0])
    assert scaled[3].tolist() == [1.0, 0.0, 1.0]
    luminance = magma(np.linspace(0, 1, 9, dtype=np.float32)[None]) @ [0.2126, 0.7152, 0.0722]
    assert np.all(np.diff(luminance[0]) > 0)  # magma's lightness rises monotonically


def test_srgb8_encoding_agrees_with_the_iec_curve_and_openimageio():
    x = np.linspace(0, 1, 4096, dtype=np.float32).reshape(64, 64, 1).repeat(3, axis=-1)
    got = encode_srgb8(x).astype(int)
    reference = display_to_srgb8(x).astype(int)  # colour-science's IEC 61966-2-1
    assert np.abs(got - reference).max() <= 1 and np.mean(got != reference) < 0.005
    # on the table's own levels the codes are colour-science's exactly
    levels = (np.arange(65536) / 65535).astype(np.float32)
    assert np.array_equal(encode_srgb8(levels), display_to_srgb8(levels))
    assert encode_srgb8(np.float32([0.0, 0.18, 1.0, 2.0])).tolist() == [0, 118, 255, 255]
    special = np.float32([np.nan, -np.inf, np.inf, -1.0])
    assert encode_srgb8(special).tolist() == [0, 0, 255, 0]
    # and OpenImageIO's colorconvert differs by at most one code, at halves only
    import OpenImageIO as oiio

    buf = oiio.ImageBuf(np.ascontiguousarray(levels.reshape(1, -1, 1)))
    converted = oiio.ImageBufAlgo.colorconvert(buf, "lin_rec709_scene", "srgb_rec709_scene")
    theirs = np.asarray(converted.get_pixels(oiio.UINT8)).reshape(-1).astype(int)
    ours = encode_srgb8(levels).astype(int)
    assert np.abs(theirs - ours).max() <= 1 and np.count_nonzero(theirs != ours) < 100


def test_text_is_rendered_by_openimageio_in_proportional_glyphs():
    assert text_width("WWWW", 20) > 2 * text_width("iiii", 20) > 0  # DroidSans, not a fixed cell
    assert text_width("envtool", 24) > text_width("envtool", 12)
    mask = text_coverage(["Hg", "x"], 16)
    assert mask.dtype == np.float32 and 0.0 <= mask.min() and mask.max() == pytest.approx(1.0)
    half = mask.shape[0] // 2
    assert mask[:half].sum() > mask[half:].sum() > 0  # two lines, the first inkier
    assert text_coverage([""], 16).shape[1] == 0


def test_wrap_text_keeps_every_character_within_the_width():
    text = "envtool preview cube /a/very/long/folder/name/without/spaces/sky_{face}.exr against x"
    for width in (60, 120, 400):
        lines = wrap_text(text, 12, width)
        assert all(text_width(line, 12) <= width for line in lines)
        assert "".join(lines).replace(" ", "") == text.replace(" ", "")
    assert len(wrap_text(text, 12, 60)) > len(wrap_text(text, 12, 400)) >= 1
    assert wrap_text(text, 12, 10_000) == [text]


def test_canvas_places_labelled_panels_and_writes_the_same_bytes(tmp_path):
    from envtool.io.images import read_image

    canvas = SheetCanvas(3, 64, 96, columns=2, title="a title " * 12, gap=4)
    assert canvas.pixels.shape == (canvas.layout.height, canvas.layout.width, 3)
    assert canvas.layout.width == 4 + 2 * 100 and canvas.layout.header_height > 20  # wrapped
    panel = np.full((64, 96, 3), 0.25, np.float32)
    canvas.place(0, panel, "label")
    canvas.place(2, magma(np.full((64, 96), 0.5, np.float32)), "error", scale_bar=(1.0, "FLIP"))
    top, left = canvas.layout.origins[0]
    grey = display_to_srgb8(np.float32(0.25))
    assert np.abs(canvas.pixels[top + 40, left + 50].astype(int) - grey).max() <= 1  # no label
    assert canvas.pixels[top + 2, left + 2].max() < grey - 20  # the label's dark box
    empty = canvas.layout.origins[1]
    background = display_to_srgb8(np.float32(0.18))
    assert np.abs(canvas.pixels[empty[0] + 30, empty[1] + 30].astype(int) - background).max() <= 1
    # the scale bar runs dark to light along the bottom of the error panel
    top, left = canvas.layout.origins[2]
    bar_row = canvas.pixels[top + 64 - 20 : top + 64, left : left + 96].astype(int).sum(axis=-1)
    assert bar_row.max() > 600 and bar_row.min() < 60
    paths = [tmp_path / "a.png", tmp_path / "b.png"]
    for path in paths:
        canvas.write(path)
    assert paths[0].read_bytes() == paths[1].read_bytes()
    back = read_image(paths[0], colorspace="data").pixels
    assert np.array_equal(np.rint(back * 255).astype(np.uint8), canvas.pixels)


def test_flip_in_bands_of_rows_gives_the_map_of_the_whole_image(monkeypatch):
    import envtool.io.sheets as sheets

    rng = np.random.default_rng(2)
    a = rng.random((600, 300, 3), dtype=np.float32)
    b = np.clip(a + 0.05 * rng.standard_normal(a.shape).astype(np.float32), 0, 1)
    whole = sheets.flip_error(a, b)
    monkeypatch.setattr(sheets, "_FLIP_BAND_PIXELS", 1)
    monkeypatch.setattr(sheets, "_FLIP_BAND_ROWS", 100)
    banded = sheets.flip_error(a, b)
    assert np.array_equal(banded[2], whole[2])  # 48 rows of context: exactly the same
    assert banded[0] == pytest.approx(whole[0], rel=1e-6) and banded[1] == whole[1]
    monkeypatch.setattr(sheets, "_FLIP_MARGIN", 2)  # too little context shows at the seams
    assert np.abs(sheets.flip_error(a, b)[2] - whole[2]).max() > 1e-3


def test_small_panels_get_their_labels_underneath():
    labels = ["metallic r=0.25 brute force", "x"]
    lines = SheetCanvas.caption_lines_for(labels, 48)
    assert lines >= 2 and SheetCanvas.caption_lines_for(["x"], 48) == 1
    canvas = SheetCanvas(2, 48, 48, columns=2, caption_lines=lines)
    panel = np.full((48, 48, 3), 0.5, np.float32)
    canvas.place(0, panel, labels[0])
    top, left = canvas.layout.origins[0]
    grey = encode_srgb8(np.float32(0.5))
    assert np.all(canvas.pixels[top : top + 48, left : left + 48] == grey)  # picture untouched
    caption = canvas.pixels[top + 48 : top + canvas.layout.cell_height, left : left + 48]
    assert caption.shape[0] >= 2 * 11 and caption.max() > 200  # white text under it
    assert canvas.layout.cell_height > 48
