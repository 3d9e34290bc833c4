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
import queue
import struct
import threading
import zlib
from collections.abc import Iterable

import numpy as np

from envtool.errors import ImageIOError

__all__ = ["write_png", "write_png_rows", "PNG_LEVELS"]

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
#: bytes of filtered rows per call of deflate
_FEED_BYTES = 1 << 20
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
    row_bytes = width * channels * samples.dtype.itemsize
    rows_per = max(1, _BLOCK_BYTES // (row_bytes + 1))
    blocks = (samples[r0 : r0 + rows_per] for r0 in range(0, height, rows_per))
    _write_blocks(path, blocks, (height, width, channels), samples.dtype, level, colorspace, name)


def write_png_rows(
    path: str | os.PathLike,
    blocks: Iterable[np.ndarray],
    *,
    shape: tuple[int, int, int],
    bits: int,
    level: int,
    colorspace: str = "data",
) -> None:
    """Write a PNG from blocks of float rows as they are computed, atomically.

    Parameters
    ----------
    path : path
        The PNG to write (its folder must exist).
    blocks : iterable of ndarray, each ``(rows, W, C)`` float
        The image top to bottom, in the units of :func:`envtool.io.images.write_image`
        (``[0, 1]``; with ``colorspace="data"`` stored as they are), quantised as
        it does (``rint(clip(v, 0, 1) * (2^bits - 1))``): the same pixels give the
        same bytes as ``write_image(..., compression=str(level))``. A block may be
        a buffer the producer reuses.
    shape : (H, W, C)
    bits : {8, 16}
    level : int
        0-9.
    colorspace : str
        As in ``write_image``; alpha is not supported here (C is 1 or 3).

    Notes
    -----
    Deflate and the file writes run on a second thread (ISA-L and zlib release
    the GIL), overlapping the producer's work, so a whole normal map never has to
    exist at full size, in float or in integers.
    """
    from envtool.io.atomic import atomic_path
    from envtool.io.image_write import quantise

    height, width, channels = shape
    if channels not in (1, 3) or bits not in (8, 16) or level not in PNG_LEVELS:
        raise ValueError(f"unsupported PNG rows: {channels} channels, {bits} bits, level {level}")
    quantised = (quantise(block, bits, colorspace, None) for block in blocks)
    dtype = np.dtype(np.uint8 if bits == 8 else np.uint16)
    with atomic_path(path) as temporary:
        _write_blocks(temporary, quantised, shape, dtype, level, colorspace, os.fspath(path))


def _write_blocks(path, blocks, shape, dtype, level, colorspace, name) -> None:
    """Filter each block of integer rows here, deflate and write on a second thread."""
    height, width, channels = shape
    depth = 8 * dtype.itemsize
    header = struct.pack(">IIBBBBB", width, height, depth, _COLOUR_TYPES[channels], 0, 0, 0)
    colour = {"data": (), "linear": _LINEAR_CHUNKS}.get(colorspace, _SRGB_CHUNKS)
    row_bytes = width * channels * dtype.itemsize
    big_endian = dtype.newbyteorder(">")
    work: queue.Queue = queue.Queue(maxsize=3)
    failure: list[BaseException] = []

    def deflate_and_write(file) -> None:
        deflate = _compressor(level)
        pending = bytearray()
        ended = False
        try:
            stream = bytearray()  # fed to deflate in fixed slices: the bytes do not
            # depend on how the producer cut its blocks
            while (data := work.get()) is not None:
                stream += data
                for start in range(0, len(stream) - _FEED_BYTES + 1, _FEED_BYTES):
                    pending += deflate.compress(stream[start : start + _FEED_BYTES])
                del stream[: len(stream) // _FEED_BYTES * _FEED_BYTES]
                while len(pending) >= _IDAT_BYTES:
                    file.write(_chunk(b"IDAT", bytes(pending[:_IDAT_BYTES])))
                    del pending[:_IDAT_BYTES]
            ended = True
            pending += deflate.compress(stream) + deflate.flush()
            for start in range(0, len(pending), _IDAT_BYTES):
                file.write(_chunk(b"IDAT", bytes(pending[start : start + _IDAT_BYTES])))
            file.write(_chunk(b"IEND", b""))
        except BaseException as exc:  # reported by the producer thread
            failure.append(exc)
            while not ended and work.get() is not None:  # let the producer finish putting
                pass

    try:
        with open(path, "wb") as file:
            file.write(_SIGNATURE + _chunk(b"IHDR", header))
            for kind, data in colour:
                file.write(_chunk(kind, data))
            writer = threading.Thread(target=deflate_and_write, args=(file,), daemon=True)
            writer.start()
            rows_done = 0
            previous = np.zeros(row_bytes, dtype=np.uint8)
            try:
                for block in blocks:
                    if failure:
                        break
                    n = block.shape[0]
                    raw = np.ascontiguousarray(block, dtype=big_endian).view(np.uint8)
                    raw = raw.reshape(n, row_bytes)
                    filtered = np.empty((n, row_bytes + 1), dtype=np.uint8)
                    filtered[:, 0] = 2  # Up
                    np.subtract(raw[0], previous, out=filtered[0, 1:])
                    np.subtract(raw[1:], raw[:-1], out=filtered[1:, 1:])
                    previous = raw[-1].copy()
                    rows_done += n
                    work.put(filtered.data)
            finally:
                work.put(None)
                writer.join()
            if failure:
                raise failure[0]
            if rows_done != height:
                raise ValueError(f"PNG rows: got {rows_done} rows for a {height}-row image")
    except OSError as exc:
        raise ImageIOError(
            f"writing failed: {exc.strerror or exc}; nothing was written", path=name
        ) from exc
