"""Writing float arrays to image files, atomically and reproducibly.

The colour contract is in :mod:`envtool.io.images`.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Literal

import numpy as np

from envtool.core.colour import linear_to_srgb, unpremultiply
from envtool.errors import ImageIOError, InvalidInputError, ParameterError
from envtool.io._oiio import QuietStderr, first_line, oiio_name
from envtool.io.atomic import atomic_path
from envtool.io.formats import HALF_MAX, RGBE_MAX, check_write_options
from envtool.io.image_read import Colorspace

__all__ = ["quantise", "write_image"]


def write_image(
    path: str | os.PathLike,
    pixels,
    *,
    bits: int | None = None,
    float_type: Literal["half", "float"] = "half",
    compression: str | None = None,
    colorspace: Colorspace = "auto",
    alpha_channel: int | None = None,
) -> None:
    """Write a float ``(H, W, C)`` array to an image file, atomically and reproducibly.

    Parameters
    ----------
    path : str or os.PathLike
        Output file; the extension picks the format: ``.exr``, ``.hdr``,
        ``.png``, ``.tif``/``.tiff``, ``.jpg``/``.jpeg``. Its folder must exist.
    pixels : array_like, shape (H, W, C) or (H, W), float
        Linear light with premultiplied alpha (or plain numbers for
        ``colorspace="data"``); row 0 is the top row. ``(H, W)`` is one grey
        channel.
    bits : int, optional, keyword-only
        Bits per sample. ``.png``: 8 (default) or 16. ``.tif``: 16 (default), 8,
        or 32 (float). ``.jpg``: 8. ``.hdr``: 32 (RGBE, the only choice).
        ``.exr``: 16 (half) or 32 (float); when given it decides, otherwise
        ``float_type`` does.
    float_type : {"half", "float"}, keyword-only
        EXR sample type when ``bits`` is not given. Half is the default for HDR
        images; it holds ``|x| <= 65504`` with 11 significant bits.
    compression : str, optional, keyword-only
        EXR only: one of ``none, rle, zip, zips, piz, pxr24, b44, b44a, dwaa,
        dwab`` (default ``zip``, lossless, the same in every command). ``pxr24``, ``b44(a)`` and
        ``dwaa``/``dwab`` are lossy.
        PNG: a deflate level ``"0"``-``"9"`` (default
        ``formats.DEFAULT_PNG_LEVEL``, 1) for :func:`envtool.io.png.write_png`:
        the Up filter and ISA-L's deflate, several times faster than libpng.
    colorspace : {"auto", "srgb", "linear", "data"}, keyword-only
        For 8/16-bit output: ``"auto"`` and ``"srgb"`` unpremultiply (if there
        is alpha) and sRGB-encode the colour channels; ``"linear"`` stores the
        values without encoding; ``"data"`` stores the values without encoding
        or unpremultiplying and tags no colour space (a PNG gets no sRGB,
        gAMA, cHRM or iCCP chunk). Float output (EXR, HDR, 32-bit TIFF) stores
        the values untouched whatever the colorspace; ``"data"`` only tags it.
    alpha_channel : int, optional, keyword-only
        Index of the alpha channel. Default: channel 1 of a 2-channel image,
        channel 3 of a 4-channel image, none otherwise. PNG and TIFF need alpha
        last.

    Raises
    ------
    ParameterError
        Unknown extension, or an option value that is not valid for the format
        (the message lists the valid ones).
    InvalidInputError
        ``pixels`` is not a non-empty ``(H, W, C)`` numeric array.
    ImageIOError
        The format cannot hold this many channels, the folder does not exist or
        is not writable, or OpenImageIO failed to write. No partial file is left.

    Notes
    -----
    Quantisation for 8/16-bit output, ``m = 2**bits - 1``::

        v = linear_to_srgb(c / a)  (colour, "auto"/"srgb"; c / 0 -> 0)
        q = round(clip(v, 0, 1) * m)   (round half to even, numpy.rint)

    so the decoded value of a stored code is within ``0.5 / m`` of ``v`` in
    the encoded domain. NaN becomes 0 in integer files.

    Float output: negatives, values above 1 and NaN pass through. In a half
    EXR finite values beyond +-65504 saturate to +-65504 (they would otherwise
    become inf); +-inf stay +-inf. ``.hdr`` (RGBE) stores 3 channels with an
    8-bit mantissa shared by the pixel (each channel is truncated to a
    multiple of ``2**(e - 8)`` where ``2**(e - 1) <= max(r, g, b) < 2**e``, so
    the error is below ``max(r, g, b) / 128``); it cannot hold negatives, NaN or
    inf: negatives and NaN become 0, ``+inf`` and values from ``2**127`` up
    saturate just below ``2**127``. A 4-channel input loses its alpha (the
    premultiplied colour is kept, i.e. composited over black); 1, 2 or more
    than 4 channels are refused. JPEG is 8-bit, 1 or 3 channels (quality 100,
    4:4:4 chroma); alpha is dropped the same way.

    Reproducible: the same call writes the same bytes. No timestamp is written
    (OpenImageIO's ``DateTime`` is suppressed in EXR and TIFF; PNG gets no
    ``tIME``).

    Atomic: the file is written to a temporary file in the same folder and
    renamed onto ``path`` (:func:`envtool.io.atomic.atomic_path`).
    """
    target = Path(os.fspath(path))
    extension = target.suffix.lower()
    kind, bits, compression = check_write_options(
        target, bits=bits, float_type=float_type, compression=compression, colorspace=colorspace
    )

    values = _as_pixels(pixels, str(target))
    channels = values.shape[2]
    if alpha_channel is None:
        alpha_channel = {2: 1, 4: 3}.get(channels)
    elif not (isinstance(alpha_channel, (int, np.integer)) and 0 <= alpha_channel < channels):
        raise ParameterError(
            f"alpha_channel={alpha_channel!r} is not a channel of a {channels}-channel image; "
            f"use 0 .. {channels - 1} or None"
        )
    values, alpha_channel = _fit_channels(values, alpha_channel, kind, extension, str(target))

    is_float_output = kind in ("exr", "hdr") or (kind == "tiff" and bits == 32)
    if is_float_output:
        storage, oiio_format = _float_storage(values, kind, bits)
    else:
        storage = quantise(values, bits, colorspace, alpha_channel)
        oiio_format = "uint8" if bits == 8 else "uint16"
    del values

    _write_file(
        target,
        storage,
        oiio_format,
        kind=kind,
        compression=compression,
        colorspace=colorspace,
        alpha_channel=alpha_channel,
        float_output=is_float_output,
    )


def _as_pixels(pixels, name: str) -> np.ndarray:
    array = np.asarray(pixels)
    if (
        array.dtype == object
        or not (np.issubdtype(array.dtype, np.number) or array.dtype == np.bool_)
        or np.iscomplexobj(array)
    ):
        raise InvalidInputError(
            f"pixels must be a real numeric array, not {array.dtype}", path=name
        )
    if array.ndim == 2:
        array = array[:, :, np.newaxis]
    if array.ndim != 3 or min(array.shape) == 0:
        raise InvalidInputError(
            f"pixels must be a non-empty (H, W, C) array, got shape {array.shape}", path=name
        )
    return np.asarray(array, dtype=np.float32)


def _fit_channels(values, alpha, kind, extension, name):
    channels = values.shape[2]
    if kind in ("hdr", "jpeg"):
        allowed = (3,) if kind == "hdr" else (1, 3)
        if channels in (2, 4) and alpha is not None:
            keep = [c for c in range(channels) if c != alpha]
            if len(keep) in allowed:
                # alpha dropped; premultiplied colour kept (over black), as documented
                return np.ascontiguousarray(values[..., keep]), None
        if channels not in allowed:
            counts = " or ".join(str(c) for c in allowed)
            raise ImageIOError(
                f"{extension} files hold {counts} channels, these pixels have {channels}; "
                "write .exr or .tif instead",
                path=name,
            )
        return values, None
    if kind == "png" and channels > 4:
        raise ImageIOError(
            f".png files hold 1 to 4 channels, these pixels have {channels}; write .exr instead",
            path=name,
        )
    if kind in ("png", "tiff") and alpha is not None and alpha != channels - 1:
        raise ParameterError(
            f"alpha_channel={alpha} but {extension} files need alpha in the last channel "
            f"({channels - 1}); reorder the channels or write .exr"
        )
    if kind == "png" and alpha is not None and channels not in (2, 4):
        raise ParameterError(
            f"a {channels}-channel .png cannot have alpha; PNG alpha is channel 1 of 2 or 3 of 4"
        )
    return values, alpha


#: pixels converted per block when preparing samples for a file (bounds the
#: temporary float32 copies to a few MiB whatever the image size)
_BLOCK_PIXELS = 1 << 18


def _row_blocks(height: int, width: int):
    rows = max(1, _BLOCK_PIXELS // max(1, width))
    for start in range(0, height, rows):
        yield slice(start, min(height, start + rows))


def _float_storage(values: np.ndarray, kind: str, bits: int):
    if kind == "exr" and bits == 16:
        storage = np.empty(values.shape, dtype=np.float16)
        for rows in _row_blocks(*values.shape[:2]):
            block = values[rows]
            # finite values saturate at +-65504; inf and NaN stay what they are
            storage[rows] = np.where(np.isfinite(block), np.clip(block, -HALF_MAX, HALF_MAX), block)
        return storage, "half"
    if kind == "hdr":
        # RGBE holds neither negatives, NaN nor inf, and nothing from 2**127 up:
        # make that explicit instead of letting the encoder produce garbage.
        # Most images need nothing: two reductions (NaN fails both tests) cost
        # a third of the cleaning copy and allocate nothing.
        if values.min() >= 0.0 and values.max() <= RGBE_MAX:
            return values, "float"
        # fmax turns NaN, -inf and negatives into 0, fmin saturates
        clean = np.fmax(values, np.float32(0.0))
        return np.fmin(clean, np.float32(RGBE_MAX), out=clean), "float"
    return np.ascontiguousarray(values, dtype=np.float32), "float"


def quantise(values: np.ndarray, bits: int, colorspace: str, alpha) -> np.ndarray:
    """Float pixels -> straight, encoded, clipped, rounded integer codes."""
    top = np.float32(2**bits - 1)
    storage = np.empty(values.shape, dtype=np.uint8 if bits == 8 else np.uint16)
    colour = [c for c in range(values.shape[2]) if c != alpha]
    straighten = alpha is not None and colorspace != "data"
    encode = colorspace in ("auto", "srgb")
    for rows in _row_blocks(*values.shape[:2]):
        block = np.array(values[rows], dtype=np.float32)  # a copy: never touch the caller's
        if straighten:
            block = unpremultiply(block, alpha)
        if encode:
            if len(colour) == block.shape[2]:
                block = linear_to_srgb(block)
            else:
                block[..., colour] = linear_to_srgb(block[..., colour])
        np.nan_to_num(block, copy=False, nan=0.0)
        np.clip(block, 0.0, 1.0, out=block)
        block *= top
        np.rint(block, out=block)
        storage[rows] = block
    return storage


def _write_file(
    target: Path,
    storage: np.ndarray,
    oiio_format: str,
    *,
    kind: str,
    compression,
    colorspace: str,
    alpha_channel,
    float_output: bool,
) -> None:
    if kind == "png":  # envtool's encoder (envtool.io.png), at the level check_write_options set
        from envtool.io.png import write_png

        with atomic_path(target) as temporary:
            write_png(
                temporary, storage, level=int(compression), colorspace=colorspace, name=str(target)
            )
            _verify_written(temporary, kind, target)
        return
    import OpenImageIO as oiio

    height, width, channels = storage.shape
    spec = oiio.ImageSpec(width, height, channels, oiio_format)
    spec.channelnames = _channel_names(channels, alpha_channel)
    spec.alpha_channel = -1 if alpha_channel is None else int(alpha_channel)
    spec.attribute("DateTime", "")  # no timestamp: byte-identical rewrites
    if colorspace == "data":
        spec.attribute("oiio:ColorSpace", "data")
    elif float_output:
        spec.attribute("oiio:ColorSpace", "lin_rec709_scene")
    elif colorspace == "linear":
        spec.attribute("oiio:ColorSpace", "lin_rec709_scene")
    else:
        spec.attribute("oiio:ColorSpace", "srgb_rec709_scene")
    if kind == "exr":
        spec.attribute("compression", compression)
    elif kind == "tiff":
        spec.attribute("compression", "zip")
    elif kind == "jpeg":
        spec.attribute("compression", "jpeg:100")
        spec.attribute("jpeg:subsampling", "4:4:4")
    if not float_output and alpha_channel is not None:
        # the integers are straight (unassociated) alpha: tell OpenImageIO, so
        # that it tags it (TIFF ExtraSamples = unassociated)
        spec.attribute("oiio:UnassociatedAlpha", 1)

    with atomic_path(target) as temporary, oiio_name(temporary) as oiio_path:
        if kind == "jpeg":
            _ensure_space(target, storage)
        output = oiio.ImageOutput.create(oiio_path)
        if output is None:
            raise ImageIOError(
                f"OpenImageIO cannot write {target.suffix} files here: "
                f"{first_line(oiio.geterror())}",
                path=str(target),
            )
        with QuietStderr():
            if not output.open(oiio_path, spec):
                raise ImageIOError(
                    f"cannot write the file: {first_line(output.geterror())}", path=str(target)
                )
            ok = output.write_image(np.ascontiguousarray(storage))
            message = "" if ok else output.geterror()
            closed = output.close()
            if ok and not closed:
                message = output.geterror()
        if not (ok and closed):
            raise ImageIOError(
                f"writing failed: {first_line(message)}; nothing was written", path=str(target)
            )
        _verify_written(temporary, kind, target)


#: the last bytes of a complete file: PNG's IEND chunk (with its CRC), JPEG's EOI marker
_TRAILERS = {"png": b"IEND\xaeB`\x82", "jpeg": b"\xff\xd9"}


def _verify_written(temporary: str, kind: str, target: Path) -> None:
    """Refuse a file the writer reported as written but that is not all on disk.

    libpng reports success on a full disk and leaves a truncated file; so the
    file is flushed to the device (``fsync``, which also surfaces a delayed
    ``ENOSPC``), must not be empty, and a PNG or JPEG must end with its closing
    chunk or marker. A failure raises before :func:`envtool.io.atomic.atomic_path`
    renames anything, so a previous file at ``target`` is kept.
    """
    try:
        with open(temporary, "rb") as file:
            os.fsync(file.fileno())
            size = os.fstat(file.fileno()).st_size
            trailer = _TRAILERS.get(kind)
            if trailer is not None and size >= len(trailer):
                file.seek(size - len(trailer))
                complete = file.read() == trailer
            else:
                complete = size > 0
    except OSError as exc:
        raise ImageIOError(
            f"writing failed: {exc.strerror}; nothing was written", path=str(target)
        ) from None
    if not complete:
        raise ImageIOError(
            f"writing failed: the file on disk is incomplete ({size} bytes; is the disk "
            "full?); nothing was written",
            path=str(target),
        )


def _ensure_space(target: Path, storage: np.ndarray) -> None:
    """Refuse a JPEG that might not fit on the disk before libjpeg starts.

    libjpeg ends the whole process when a write fails, so the free space is
    checked against a generous bound of the compressed size first: twice the
    samples (quality 100 with 4:4:4 chroma stays well under it) plus 16 KiB.
    """
    need = 2 * storage.size + (1 << 14)
    try:
        stats = os.statvfs(target.parent if str(target.parent) else ".")
    except OSError:
        return
    free = stats.f_bavail * stats.f_frsize
    if free < need:
        raise ImageIOError(
            f"not enough free space for this JPEG ({free / 2**20:.1f} MiB free, up to "
            f"{need / 2**20:.1f} MiB needed); free some space or write elsewhere",
            path=str(target),
        )


def _channel_names(channels: int, alpha) -> tuple:
    if channels <= 2:
        names = ["Y", "A"][:channels]
    else:
        names = ["R", "G", "B"] + [f"channel{i}" for i in range(3, channels)]
        if channels == 4:
            names[3] = "A"
    if alpha is not None and names[alpha] != "A":
        if "A" in names:
            names[names.index("A")] = f"channel{names.index('A')}"
        names[alpha] = "A"
    return tuple(names)
