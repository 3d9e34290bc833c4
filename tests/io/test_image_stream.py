"""stream_image: a Radiance file decoded on a thread, the same image read_image returns."""

import dataclasses
import os
import tempfile
import threading
from pathlib import Path

import numpy as np
import pytest
from _make import smooth_latlong

from envtool.core.cube import projections
from envtool.errors import ImageIOError
from envtool.io import images


@pytest.fixture
def hdr_file(tmp_path):
    path = tmp_path / "sky.hdr"
    images.write_image(path, smooth_latlong(200) * 3.0)  # 400 x 200: four 64-row strips
    return path


def test_a_streamed_hdr_is_read_images_result(hdr_file):
    whole = images.read_image(hdr_file)
    stream = images.stream_image(hdr_file)
    stream.wait_rows(70)
    np.testing.assert_array_equal(stream.image.pixels[:70], whole.pixels[:70])
    image = stream.finish()
    assert image is stream.image
    np.testing.assert_array_equal(image.pixels, whole.pixels)
    fields = dataclasses.asdict(image)
    expected = dataclasses.asdict(whole)
    fields.pop("pixels"), expected.pop("pixels")
    assert fields == expected
    for colorspace in ("linear", "data"):
        streamed = images.stream_image(hdr_file, colorspace=colorspace).finish()
        assert streamed.colorspace == images.read_image(hdr_file, colorspace=colorspace).colorspace


def test_a_non_utf8_name_streams_the_same_pixels(tmp_path, hdr_file):
    # OpenImageIO is handed a temporary link, removed once the file is open
    odd = tmp_path / os.fsdecode(b"sky\xff.hdr")
    odd.write_bytes(hdr_file.read_bytes())
    links_before = set(Path(tempfile.gettempdir()).glob("envtool-name-*"))
    stream = images.stream_image(odd)
    np.testing.assert_array_equal(stream.finish().pixels, images.read_image(hdr_file).pixels)
    assert set(Path(tempfile.gettempdir()).glob("envtool-name-*")) == links_before


def test_other_files_are_read_whole_before_stream_image_returns(tmp_path, hdr_file):
    exr = tmp_path / "sky.exr"
    images.write_image(exr, smooth_latlong(32))
    for path, colorspace in ((exr, "auto"), (hdr_file, "srgb")):
        stream = images.stream_image(path, colorspace=colorspace)
        assert stream._thread is None  # nothing left to decode
        np.testing.assert_array_equal(
            stream.finish().pixels, images.read_image(path, colorspace=colorspace).pixels
        )


def test_a_truncated_hdr_fails_in_finish_and_in_wait_rows_past_the_cut(tmp_path, hdr_file):
    data = hdr_file.read_bytes()
    cut = tmp_path / "cut.hdr"
    cut.write_bytes(data[: len(data) * 3 // 4])  # rows beyond about 150 are missing
    stream = images.stream_image(cut)  # the header is whole: no error yet
    with pytest.raises(ImageIOError, match="truncated or corrupt") as info:
        stream.finish()
    assert str(cut) in str(info.value)
    with pytest.raises(ImageIOError, match="truncated or corrupt"):
        stream.wait_rows(200)
    with pytest.raises(ImageIOError, match="truncated or corrupt"):
        images.read_image(cut)  # one message for both


def _filling(truth: np.ndarray):
    """A copy of ``truth`` with NaN below the rows handed out so far, and the hand-out."""
    image = np.full_like(truth, np.nan)
    asked = []
    lock = threading.Lock()

    def rows_ready(rows: int) -> None:
        with lock:
            asked.append(rows)
            image[:rows] = truth[:rows]

    return image, rows_ready, asked


@pytest.mark.parametrize("filter_", ["nearest", "bilinear", "bicubic", "area"])
@pytest.mark.parametrize("convention", ["cmft", "blender", "openexr"])
def test_a_cube_from_rows_still_arriving_reads_no_row_before_it_waited(filter_, convention):
    # NaN in a row not handed out yet would reach the faces
    truth = smooth_latlong(64).astype(np.float32)
    expected = projections.latlong_to_cube(truth, 32, filter=filter_, convention=convention)
    image, rows_ready, asked = _filling(truth)
    faces = projections.projection_to_cube(
        image, "latlong", 32, filter=filter_, convention=convention, rows_ready=rows_ready
    )
    np.testing.assert_array_equal(faces, expected)
    assert max(asked) == truth.shape[0]
    if filter_ != "area":  # the area filter waits for the whole image at once
        assert (
            len(asked) >= 6 and min(asked) < truth.shape[0] // 2
        )  # a block per face at least; +Y early
