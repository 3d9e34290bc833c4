"""A fast PNG encoder for 8/16-bit samples: the Up filter and a streamed deflate.

libpng through OpenImageIO spends most of a large write choosing a filter per
row and deflating at zlib's level 6 on one core (17 s for a 4096 x 4096 16-bit
RGB normal map on the project's benchmark machine). Normal maps, height maps
and other smooth data compress about as well with the *Up* filter on every row
(PNG specification, 2nd edition, section 9.2: each byte minus the byte above)
at a low deflate level; with Intel's ISA-L deflate (the ``isal`` package)
level 1 takes a fraction of the time and gives a file about libpng's size.

Levels: 0 stores (zlib level 0, no compression), 1-3 are ISA-L's levels 1-3
(stdlib zlib's where ``isal`` is missing), 4-9 are zlib's levels. The file is
a plain PNG (IHDR, optional sRGB/gAMA/cHRM, IDAT, IEND) that every reader
decodes; the same pixels and level give the same bytes.
"""

from __future__ import annotations

import os
import struct
import zlib

import numpy as np

from envtool.errors import ImageIOError

__all__ = ["write_png", "PNG_LEVELS"]

PNG_LEVELS = tuple(range(10))
_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_COLOUR_TYPES = {1: 0, 2: 4, 3: 2, 4: 6}  # grey, grey + alpha, RGB, RGBA
#: the colour chunks OpenImageIO (libpng) writes, so both writers tag alike
_SRGB_CHUNKS = (
    (b"sRGB", b"\x03"),
    (b"gAMA", struct.pack(">I", 45455)),
    (b"cHRM", struct.pack(">8I", 31270, 32900, 64000, 33000, 30000, 60000, 15000, 6000)),
)
_LINEAR_CHUNKS = ((b"gAMA", struct.pack(">I", 100000)),)
#: bytes of filtered rows handed to deflate at a time
_BLOCK_BYTES = 1 << 22
#: bytes of compressed data per IDAT chunk
_IDAT_BYTES = 1 << 20


def _chunk(kind: bytes, data: bytes) -> bytes:
    return (
        struct.pack(">I", len(data))
        + kind
        + data
        + struct.pack(">I", zlib.crc32(data, zlib.crc32(kind)))
    )


def _compressor(level: int):
    if level in (1, 2, 3):
        try:
            from isal import isal_zlib
        except ImportError:  # pragma: no cover - isal is a dependency
            return zlib.compressobj(level)
        return isal_zlib.compressobj(level)
    return zlib.compressobj(level)


def write_png(
    path: str | os.PathLike, samples: np.ndarray, *, level: int, colorspace: str, name: str
) -> None:
    """Write ``samples`` (``uint8`` or ``uint16``, ``(H, W, C)``, ``C`` 1-4) to a PNG file.

    Parameters
    ----------
    path : path
        The file to create (the caller makes it atomic).
    samples : ndarray
        Integer codes, row 0 at the top; alpha (2 or 4 channels) straight.
    level : int
        0-9, see the module's notes.
    colorspace : {"auto", "srgb", "linear", "data"}
        ``"data"`` tags nothing; ``"linear"`` writes gAMA 1.0; the others the
        sRGB chunks.
    name : str
        The file named in an error (the target, where ``path`` is a temporary).

    Raises
    ------
    ImageIOError
        The file could not be written (a full disk, ...): one line naming it.
    """
    if samples.dtype not in (np.uint8, np.uint16) or samples.ndim != 3:
        raise ValueError(f"PNG samples must be (H, W, C) uint8 or uint16, got {samples.dtype}")
    height, width, channels = samples.shape
    depth = 8 if samples.dtype == np.uint8 else 16
    header = struct.pack(">IIBBBBB", width, height, depth, _COLOUR_TYPES[channels], 0, 0, 0)
    colour = {"data": (), "linear": _LINEAR_CHUNKS}.get(colorspace, _SRGB_CHUNKS)
    row_bytes = width * channels * (depth // 8)
    rows_per = max(1, _BLOCK_BYTES // (row_bytes + 1))
    big_endian = samples.dtype.newbyteorder(">")
    deflate = _compressor(level)
    try:
        with open(path, "wb") as file:
            file.write(_SIGNATURE + _chunk(b"IHDR", header))
            for kind, data in colour:
                file.write(_chunk(kind, data))
            pending = bytearray()
            previous = np.zeros(row_bytes, dtype=np.uint8)
            for r0 in range(0, height, rows_per):
                r1 = min(height, r0 + rows_per)
                raw = np.ascontiguousarray(samples[r0:r1], dtype=big_endian)
                raw = raw.view(np.uint8).reshape(r1 - r0, row_bytes)
                filtered = np.empty((r1 - r0, row_bytes + 1), dtype=np.uint8)
                filtered[:, 0] = 2  # Up
                np.subtract(raw[0], previous, out=filtered[0, 1:])
                np.subtract(raw[1:], raw[:-1], out=filtered[1:, 1:])
                previous = raw[-1].copy()
                pending += deflate.compress(filtered.data)
                while len(pending) >= _IDAT_BYTES:
                    file.write(_chunk(b"IDAT", bytes(pending[:_IDAT_BYTES])))
                    del pending[:_IDAT_BYTES]
            pending += deflate.flush()
            for start in range(0, len(pending), _IDAT_BYTES):
                file.write(_chunk(b"IDAT", bytes(pending[start : start + _IDAT_BYTES])))
            file.write(_chunk(b"IEND", b""))
    except OSError as exc:
        raise ImageIOError(
            f"writing failed: {exc.strerror or exc}; nothing was written", path=name
        ) from exc
