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


def test_a_streamed_hdr_is_what_openimageio_decodes(hdr_file):
    import OpenImageIO as oiio

    reference = oiio.ImageInput.open(str(hdr_file))
    expected = np.asarray(reference.read_image(0, 0, 0, 3, "float")).reshape(200, 400, 3)
    reference.close()
    stream = images.stream_image(hdr_file)
    stream.wait_rows(70)
    np.testing.assert_array_equal(stream.image.pixels[:70], expected[:70])
    image = stream.finish()
    assert image is stream.image
    np.testing.assert_array_equal(image.pixels, expected)
    fields = dataclasses.asdict(image)
    fields.pop("pixels")
    assert fields == {
        "channel_names": ("R", "G", "B"),
        "alpha_channel": None,
        "bits": 32,
        "is_float": True,
        "path": str(hdr_file),
        "colorspace": "linear",
        "file_format": "float Radiance HDR, 3 channels",
        "always_finite": True,
    }
    assert images.stream_image(hdr_file, colorspace="data").finish().colorspace == "data"
    assert images.read_image(hdr_file, colorspace="linear").colorspace == "linear"


class _StripsOnCue:
    """An ImageInput stand-in that hands out each strip when the test says so."""

    def __init__(self, rows: int, width: int):
        self.rows, self.width = rows, width
        self.cues = [threading.Event() for _ in range(0, rows, 64)]
        self.has_error = False
        self.closed = threading.Event()

    def read_scanlines(self, subimage, miplevel, top, bottom, z, chbegin, chend, fmt):
        self.cues[top // 64].wait(timeout=10)
        rows = np.arange(top, bottom, dtype=np.float32)[:, None, None]
        return np.broadcast_to(rows, (bottom - top, self.width, chend)).copy()

    def geterror(self):
        return ""

    def close(self):
        self.closed.set()


def _stream_on_cue(rows=200, width=8):
    from envtool.io.image_read import Image, ImageStream

    fake = _StripsOnCue(rows, width)
    pixels = np.full((rows, width, 3), np.nan, np.float32)
    stream = ImageStream(
        Image(pixels, ("R", "G", "B"), None, 32, True, "cue.hdr", "linear"), rows=0
    )
    stream.decode_on_a_thread(fake)
    return stream, fake


def _returns_within(call, seconds: float) -> bool:
    done = threading.Event()
    threading.Thread(target=lambda: (call(), done.set()), daemon=True).start()
    return done.wait(seconds)


def test_wait_rows_returns_once_its_rows_are_in_and_not_before():
    stream, fake = _stream_on_cue()
    assert not _returns_within(lambda: stream.wait_rows(1), 0.2)  # nothing decoded yet
    fake.cues[0].set()
    assert _returns_within(lambda: stream.wait_rows(64), 5)
    np.testing.assert_array_equal(stream.image.pixels[:64, 0, 0], np.arange(64))
    assert np.isnan(stream.image.pixels[64:]).all()  # rows 64.. not touched yet
    assert not _returns_within(lambda: stream.wait_rows(65), 0.2)
    for cue in fake.cues[1:]:
        cue.set()
    image = stream.finish()
    np.testing.assert_array_equal(image.pixels[:, 3, 1], np.arange(200))
    assert fake.closed.is_set()


def test_close_stops_the_decoding_at_the_next_strip():
    stream, fake = _stream_on_cue()
    fake.cues[0].set()
    stream.wait_rows(64)
    closing = threading.Thread(target=stream.close)
    closing.start()
    fake.cues[1].set()  # the strip being read ends; the next one is never asked for
    closing.join(timeout=5)
    assert not closing.is_alive() and fake.closed.is_set()
    assert np.isnan(stream.image.pixels[128:]).all()
    with pytest.raises(ImageIOError, match="stopped at row 128"):
        stream.wait_rows(200)


def test_a_conversion_that_fails_before_resampling_stops_its_read(tmp_path):
    from click.testing import CliRunner

    from envtool.cli.main import cli

    source = tmp_path / "wide.hdr"
    images.write_image(source, np.ones((512, 1024, 3), np.float32))
    result = CliRunner().invoke(
        cli, ["convert", str(source), "-o", str(tmp_path / "o_{face}.hdr"), "--tonemap", "agx"]
    )
    assert result.exit_code == 2 and "--tonemap agx" in result.output
    assert not [t for t in threading.enumerate() if t.name == "envtool-decode"]
    assert not list(tmp_path.glob("o_*"))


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
        assert stream.decoded.is_set()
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
def test_a_cube_from_rows_still_arriving_reads_no_row_before_it_waited(
    filter_, convention, monkeypatch
):
    # NaN in a row not handed out yet would reach the faces; small blocks on one
    # thread, so that each block's own wait is what is tested
    monkeypatch.setattr(projections, "_BLOCK_SAMPLES", 32 * 4)
    monkeypatch.setenv("ENVTOOL_THREADS", "1")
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


@pytest.mark.parametrize("threads", ["1", "2"])
def test_faces_handed_over_while_rows_arrive_are_final_and_come_in_row_order(threads, monkeypatch):
    # face_done gets each face once, holding its final texels (a copy taken then
    # equals the finished cube), +Y first and -Y last, every lookup on one thread
    monkeypatch.setattr(projections, "_BLOCK_SAMPLES", 32 * 4)
    monkeypatch.setenv("ENVTOOL_THREADS", threads)
    truth = smooth_latlong(64).astype(np.float32)
    expected = projections.latlong_to_cube(truth, 32, filter="bilinear")
    image, rows_ready, asked = _filling(truth)
    handed = []
    lookup_threads = set()
    real = projections.sampling.sample_pixels

    def sample_pixels(*args, **kwargs):
        lookup_threads.add(threading.get_ident())
        return real(*args, **kwargs)

    monkeypatch.setattr(projections.sampling, "sample_pixels", sample_pixels)
    faces = projections.projection_to_cube(
        image,
        "latlong",
        32,
        filter="bilinear",
        rows_ready=rows_ready,
        face_done=lambda f, face: handed.append((f, face.copy(), len(asked))),
    )
    np.testing.assert_array_equal(faces, expected)
    assert sorted(f for f, _, _ in handed) == list(range(6))
    for f, face, _ in handed:
        np.testing.assert_array_equal(face, expected[f])
    order = [f for f, _, _ in handed]
    assert order[0] == 2 and order[-1] == 3  # +Y, then the sides, then -Y
    waits = [w for _, _, w in handed]
    assert waits == sorted(waits) and waits[0] < waits[-1]  # +Y before the rows -Y needs
    assert len(lookup_threads) == 1


def test_decoded_is_set_once_the_decoding_ends_well_or_badly(tmp_path, hdr_file):
    stream, fake = _stream_on_cue()
    assert not stream.decoded.is_set()
    for cue in fake.cues:
        cue.set()
    assert stream.decoded.wait(5)
    stream.finish()
    data = hdr_file.read_bytes()
    cut = tmp_path / "cut.hdr"
    cut.write_bytes(data[: len(data) // 2])
    broken = images.stream_image(cut)
    assert broken.decoded.wait(5)  # set on the error too: nobody waits for ever
    with pytest.raises(ImageIOError):
        broken.finish()
