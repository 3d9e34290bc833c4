"""The fast PNG encoder: what it writes decodes to the same codes with OpenImageIO and zlib."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest

from envtool.errors import ImageIOError
from envtool.io.images import read_image, write_image


def chunks(path):
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    i, out = 8, []
    while i < len(data):
        (n,) = struct.unpack(">I", data[i : i + 4])
        kind, body = data[i + 4 : i + 8], data[i + 8 : i + 8 + n]
        (crc,) = struct.unpack(">I", data[i + 8 + n : i + 12 + n])
        assert crc == zlib.crc32(kind + body)
        out.append((kind, body))
        i += 12 + n
    return out


@pytest.mark.parametrize("channels", [1, 2, 3, 4])
@pytest.mark.parametrize("bits", [8, 16])
@pytest.mark.parametrize("level", ["0", "1", "3", "6"])
def test_codes_round_trip_through_openimageio(tmp_path, channels, bits, level):
    rng = np.random.default_rng(channels * bits)
    codes = rng.integers(0, 2**bits, size=(37, 23, channels))
    values = codes / (2**bits - 1)
    ours, theirs = tmp_path / "ours.png", tmp_path / "theirs.png"
    write_image(ours, values, bits=bits, colorspace="data", compression=level)
    write_image(theirs, values, bits=bits, colorspace="data")  # libpng through OpenImageIO
    a = read_image(ours, colorspace="data")
    b = read_image(theirs, colorspace="data")
    assert a.bits == bits and a.pixels.shape == codes.shape
    assert np.array_equal(np.rint(a.pixels * (2**bits - 1)), codes)
    assert np.array_equal(a.pixels, b.pixels)


def test_up_filter_and_chunks_by_hand(tmp_path):
    codes = np.array([[[10, 20, 30], [40, 50, 60]], [[11, 19, 255], [0, 50, 61]]], np.uint8)
    out = tmp_path / "n.png"
    write_image(out, codes / 255, bits=8, colorspace="data", compression="1")
    found = chunks(out)
    kinds = [k for k, _ in found]
    assert kinds == [b"IHDR", b"IDAT", b"IEND"]  # data: no colour chunk
    assert found[0][1] == struct.pack(">IIBBBBB", 2, 2, 8, 2, 0, 0, 0)
    raw = zlib.decompress(b"".join(body for kind, body in found if kind == b"IDAT"))
    # each row: filter 2 (Up), then each byte minus the byte above, mod 256
    assert raw == bytes([2, 10, 20, 30, 40, 50, 60, 2, 1, 255, 225, 216, 0, 1])


def test_colour_chunks_follow_the_colorspace(tmp_path):
    for colorspace, expected in [("srgb", b"sRGB"), ("linear", b"gAMA")]:
        out = tmp_path / f"{colorspace}.png"
        write_image(out, np.full((2, 2, 3), 0.5), bits=8, colorspace=colorspace, compression="1")
        assert expected in [k for k, _ in chunks(out)]


def test_same_pixels_same_bytes_and_level_zero_stores(tmp_path):
    values = np.random.default_rng(3).random((64, 64, 3))
    a, b, stored = tmp_path / "a.png", tmp_path / "b.png", tmp_path / "s.png"
    write_image(a, values, bits=16, colorspace="data", compression="1")
    write_image(b, values, bits=16, colorspace="data", compression="1")
    assert a.read_bytes() == b.read_bytes()
    write_image(stored, values, bits=16, colorspace="data", compression="0")
    assert stored.stat().st_size > 64 * (64 * 6 + 1)  # stored, not compressed


def test_a_failed_write_keeps_the_previous_file(tmp_path, monkeypatch):
    import envtool.io.png as png

    out = tmp_path / "n.png"
    out.write_bytes(b"previous")

    def full_disk(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(png, "_chunk", full_disk)
    with pytest.raises(ImageIOError, match="No space left") as info:
        write_image(out, np.zeros((4, 4, 3)), bits=8, colorspace="data", compression="1")
    assert str(out) in str(info.value) and ".tmp" not in str(info.value)
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["n.png"]


def test_rows_written_as_they_come_equal_the_whole_image(tmp_path):
    from envtool.io.png import write_png_rows

    values = np.random.default_rng(7).random((300, 40, 3)).astype(np.float32)
    whole, rows = tmp_path / "whole.png", tmp_path / "rows.png"
    write_image(whole, values, bits=16, colorspace="data", compression="1")
    buffer = np.empty((64, 40, 3), np.float32)

    def blocks():  # one reused buffer, as height_to_normal_rows yields
        for r0 in range(0, 300, 64):
            n = min(64, 300 - r0)
            buffer[:n] = values[r0 : r0 + n]
            yield buffer[:n]

    write_png_rows(rows, blocks(), shape=(300, 40, 3), bits=16, level=1)
    assert rows.read_bytes() == whole.read_bytes()


@pytest.mark.parametrize("where", ["producer", "writer"])
def test_a_failure_on_either_thread_leaves_nothing(tmp_path, monkeypatch, where):
    import envtool.io.png as png
    from envtool.io.png import write_png_rows

    out = tmp_path / "n.png"
    out.write_bytes(b"previous")

    def blocks():
        yield np.zeros((4, 8, 3), np.float32)
        if where == "producer":
            raise OSError(5, "Input/output error")
        yield np.zeros((4, 8, 3), np.float32)

    if where == "writer":
        real = png._chunk

        def failing(kind, data):
            if kind == b"IEND":
                raise OSError(28, "No space left on device")
            return real(kind, data)

        monkeypatch.setattr(png, "_chunk", failing)
    with pytest.raises(ImageIOError):
        write_png_rows(out, blocks(), shape=(8, 8, 3), bits=8, level=1)
    assert out.read_bytes() == b"previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["n.png"]
