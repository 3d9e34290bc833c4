"""What the image I/O reads and writes: the one table of file extensions and options.

Every module that needs to know which files are images (cube folders, asset
discovery, output checks) imports the tables here instead of keeping its own.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from envtool.errors import ImageIOError, ParameterError

__all__ = [
    "COLORSPACES",
    "DEFAULT_EXR_COMPRESSION",
    "EXR_COMPRESSIONS",
    "FLOAT_TYPES",
    "HALF_MAX",
    "READ_EXTENSIONS",
    "RGBE_MAX",
    "WRITE_EXTENSIONS",
    "check_write_options",
]


#: valid values of the ``colorspace`` option
COLORSPACES = ("auto", "srgb", "linear", "data")
#: valid values of ``float_type`` (EXR sample type)
FLOAT_TYPES = ("half", "float")
#: valid values of ``compression`` for EXR output
EXR_COMPRESSIONS = ("none", "rle", "zip", "zips", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab")
#: the EXR compression of every command unless --compression says otherwise: lossless
#: zlib on blocks of 16 scanlines; measured against zips (one scanline a block) on
#: 2026-12-16 it wrote 1024^2 half faces in 0.05-0.075 s against 0.07-0.13 s and
#: 23% smaller, a 4096^2 float map in 1.6 s against 1.7-2.1 s, and read faster
DEFAULT_EXR_COMPRESSION = "zip"
#: the PNG deflate level of every command unless --compression says otherwise:
#: ISA-L's level 1 with the Up filter (envtool/io/png.py), 4x faster than
#: libpng's default and 0-20% larger (docs/convert.md, step 6)
DEFAULT_PNG_LEVEL = 1
#: extension -> format name; envtool reads and writes the same formats
WRITE_EXTENSIONS = {
    ".exr": "exr",
    ".hdr": "hdr",
    ".png": "png",
    ".tif": "tiff",
    ".tiff": "tiff",
    ".jpg": "jpeg",
    ".jpeg": "jpeg",
}
#: bit depths each output format accepts (the first is the default)
_BITS = {"exr": (16, 32), "hdr": (32,), "png": (8, 16), "tiff": (16, 8, 32), "jpeg": (8,)}
#: the largest finite half-float value
HALF_MAX = 65504.0
#: the largest value Radiance RGBE holds (exponent byte 255: just below 2**127)
RGBE_MAX = float(np.nextafter(np.float32(2.0**127), np.float32(0)))

#: file extensions read as images (lower case), the same as those written
READ_EXTENSIONS: tuple[str, ...] = tuple(WRITE_EXTENSIONS)
#: channels each format holds (after dropping alpha where the format drops it)
_CHANNELS = {"exr": None, "hdr": (3,), "png": (1, 2, 3, 4), "tiff": None, "jpeg": (1, 3)}


def check_choice(name: str, value, choices) -> None:
    if value not in choices:
        valid = ", ".join(repr(c) for c in choices)
        raise ParameterError(f"{name}={value!r} is not one of {valid}")


def check_write_options(
    path: str | os.PathLike,
    *,
    bits: int | None = None,
    float_type: str = "half",
    compression: str | None = None,
    colorspace: str = "auto",
    channels: int | None = None,
    has_alpha: bool = False,
) -> tuple[str, int, str | None]:
    """Validate :func:`envtool.io.images.write_image`'s options for ``path`` without writing.

    Call it before expensive work so that a bad extension or option fails at once.

    Parameters
    ----------
    path : str or os.PathLike
    bits, float_type, compression, colorspace : keyword-only
        As :func:`envtool.io.images.write_image`.
    channels : int, optional, keyword-only
        The channel count that will be written; checked against the format
        (a 5-channel cube to PNG is refused here, before any resampling).
    has_alpha : bool, keyword-only
        Whether one of those channels is alpha (HDR and JPEG drop it).

    Returns
    -------
    kind : str
        The format (``exr``, ``hdr``, ``png``, ``tiff``, ``jpeg``).
    bits : int
        The bits per sample that will be written.
    compression : str or None
        The EXR compression or the PNG deflate level that will be used (None
        for other formats).

    Raises
    ------
    ParameterError
        An unknown extension, or an option value the format cannot take.
    ImageIOError
        The format cannot hold ``channels`` channels.
    """
    target = Path(os.fspath(path))
    extension = target.suffix.lower()
    if extension not in WRITE_EXTENSIONS:
        valid = ", ".join(sorted(WRITE_EXTENSIONS))
        raise ParameterError(
            f"cannot write images with the extension {extension or '(none)'!r}; use one of {valid}",
            path=str(target),
        )
    kind = WRITE_EXTENSIONS[extension]
    try:
        check_choice("colorspace", colorspace, COLORSPACES)
        check_choice("float_type", float_type, FLOAT_TYPES)
        if kind == "exr" and compression is not None:
            check_choice("compression", compression, EXR_COMPRESSIONS)
    except ParameterError as exc:
        raise ParameterError(exc.message, path=str(target)) from None
    if bits is None:
        bits = (16 if float_type == "half" else 32) if kind == "exr" else _BITS[kind][0]
    if bits not in _BITS[kind]:
        valid = ", ".join(str(b) for b in sorted(_BITS[kind]))
        raise ParameterError(
            f"bits={bits!r} is not possible for {extension} files; use {valid}", path=str(target)
        )
    if kind == "exr":
        compression = compression or DEFAULT_EXR_COMPRESSION
    elif kind == "png":
        from envtool.io.png import PNG_LEVELS

        compression = DEFAULT_PNG_LEVEL if compression is None else compression
        if str(compression) not in {str(level) for level in PNG_LEVELS}:
            raise ParameterError(
                f"compression={compression!r} is not a PNG zlib level; use 0 to 9",
                path=str(target),
            )
        compression = str(compression)
    elif compression is not None:
        raise ParameterError(
            f"compression={compression!r} applies to .exr and .png output only; leave it unset "
            f"for {extension}",
            path=str(target),
        )
    if channels is not None:
        check_channels(kind, channels, has_alpha, str(target))
    return kind, bits, compression


def check_channels(kind: str, channels: int, has_alpha: bool, name: str) -> None:
    """Refuse a channel count the format ``kind`` cannot store (alpha dropped where it must be)."""
    allowed = _CHANNELS[kind]
    if allowed is None or channels in allowed:
        return
    if kind in ("hdr", "jpeg") and has_alpha and channels - 1 in allowed:
        return
    counts = (
        f"{allowed[0]} to {allowed[-1]}" if len(allowed) > 2 else " or ".join(map(str, allowed))
    )
    extension = Path(name).suffix.lower() or kind
    raise ImageIOError(
        f"{extension} files hold {counts} channels, these pixels have {channels}; "
        "write .exr or .tif instead",
        path=name,
    )
