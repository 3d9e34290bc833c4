"""Read and write images as float32 ``(H, W, C)`` arrays, with colour handled once.

Formats (chosen by extension): OpenEXR ``.exr`` (half or float, any
compression including the lossy DWAA/DWAB), Radiance ``.hdr`` (RGBE), PNG
``.png`` (8 or 16 bit), TIFF ``.tif``/``.tiff`` (8, 16 bit or 32-bit float) and
JPEG ``.jpg``/``.jpeg`` (8 bit). OpenImageIO does the file work; it is imported
lazily, inside the functions, so importing this module is cheap.

Colour contract
---------------
In memory, an image is *linear light with premultiplied (associated) alpha*,
unless it was read or is written with ``colorspace="data"``, in which case the
numbers are the file's numbers, scaled to ``[0, 1]`` for integer files.

=============  ===================================  ===================================
colorspace     reading                              writing
=============  ===================================  ===================================
``"auto"``     8/16-bit: sRGB-decode colour,        8/16-bit: unpremultiply, sRGB-encode
               premultiply; float: as stored        colour, quantise; float: as given
``"srgb"``     sRGB-decode colour, even of float    as ``"auto"``
               files; premultiply
``"linear"``   no decode; premultiply straight      no encode; unpremultiply for files
               alpha                                with straight alpha, quantise
``"data"``     the stored numbers, nothing else     the numbers, clipped and quantised;
                                                    no colour tag in the file
=============  ===================================  ===================================

Alpha is never sRGB-encoded or decoded. The sRGB curve is
:func:`envtool.core.colour.srgb_to_linear` / :func:`~envtool.core.colour.linear_to_srgb`
(colour-science, IEC 61966-2-1).
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from envtool.core.colour import linear_to_srgb, premultiply, srgb_to_linear, unpremultiply
from envtool.errors import ImageIOError, InvalidInputError, ParameterError
from envtool.io.atomic import atomic_path

__all__ = [
    "COLORSPACES",
    "EXR_COMPRESSIONS",
    "FLOAT_TYPES",
    "Image",
    "WRITE_EXTENSIONS",
    "read_image",
    "write_image",
]

Colorspace = Literal["auto", "srgb", "linear", "data"]

#: valid values of the ``colorspace`` option
COLORSPACES = ("auto", "srgb", "linear", "data")
#: valid values of ``float_type`` (EXR sample type)
FLOAT_TYPES = ("half", "float")
#: valid values of ``compression`` for EXR output
EXR_COMPRESSIONS = ("none", "rle", "zip", "zips", "piz", "pxr24", "b44", "b44a", "dwaa", "dwab")
#: extension -> format name, for writing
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


@dataclass
class Image:
    """An image read from a file.

    Attributes
    ----------
    pixels : numpy.ndarray, shape (H, W, C), float32, C-contiguous
        Row 0 is the top row. Linear light with premultiplied alpha, or the
        file's numbers when read with ``colorspace="data"`` (see the module
        docstring). Integer files are scaled to ``[0, 1]``.
    channel_names : tuple of str
        One name per channel, as the file calls them (``("R", "G", "B", "A")``,
        ``("Y",)``, ...).
    alpha_channel : int or None
        Index of the alpha channel in the last axis, or None.
    bits : int
        Bits per sample in the file: 8 or 16 for integer files, 16 for half
        float, 32 for float.
    is_float : bool
        True for half and float files.
    path : str
        The file it was read from.
    colorspace : str
        What was decoded: ``"srgb"`` (sRGB-decoded to linear), ``"linear"``
        (taken as linear, as stored) or ``"data"`` (no interpretation at all).
    """

    pixels: np.ndarray
    channel_names: tuple
    alpha_channel: int | None
    bits: int
    is_float: bool
    path: str
    colorspace: str

    @property
    def height(self) -> int:
        return int(self.pixels.shape[0])

    @property
    def width(self) -> int:
        return int(self.pixels.shape[1])

    @property
    def channels(self) -> int:
        return int(self.pixels.shape[2])


# --------------------------------------------------------------------------- helpers


def _check_choice(name: str, value, choices) -> None:
    if value not in choices:
        valid = ", ".join(repr(c) for c in choices)
        raise ParameterError(f"{name}={value!r} is not one of {valid}")


@functools.lru_cache(maxsize=8)
def _int_lut(bits: int, decode_srgb: bool) -> np.ndarray:
    """Float32 value of every integer code ``0 .. 2**bits - 1``, read-only."""
    codes = np.arange(2**bits, dtype=np.float64) / (2**bits - 1)
    lut = srgb_to_linear(codes) if decode_srgb else codes.astype(np.float32)
    lut.setflags(write=False)
    return lut


class _QuietStderr:
    """Silence file descriptor 2 while a C library may print to it.

    libpng and libjpeg print their own "libpng error: ..." lines on stderr
    besides reporting the error to OpenImageIO; the CLI promises one line.
    """

    def __enter__(self):
        self._saved = None
        try:
            self._saved = os.dup(2)
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 2)
            os.close(devnull)
        except OSError:
            self._saved = None
        return self

    def __exit__(self, *exc):
        if self._saved is not None:
            os.dup2(self._saved, 2)
            os.close(self._saved)
        return False


def _first_line(message: str) -> str:
    lines = [line.strip() for line in str(message).splitlines() if line.strip()]
    return lines[0] if lines else "no detail given"


_TRUNCATION_HINTS = ("end of file", "premature end", "early end", "missing", "read error")


def _read_problem(message: str, *, opened: bool) -> str:
    detail = _first_line(message)
    lowered = str(message).lower()
    if opened or any(hint in lowered for hint in _TRUNCATION_HINTS):
        return (
            f"truncated or corrupt: {detail} (OpenImageIO); the file is incomplete or "
            "damaged, export or download it again"
        )
    return (
        f"not an image OpenImageIO can read ({detail}); check that the file is an "
        "EXR, HDR, PNG, TIFF or JPEG image"
    )


# --------------------------------------------------------------------------- reading


def read_image(path: str | os.PathLike, *, colorspace: Colorspace = "auto") -> Image:
    """Read an image file into a float32 ``(H, W, C)`` array.

    Parameters
    ----------
    path : str or os.PathLike
        An EXR, Radiance HDR, PNG, TIFF or JPEG file (anything OpenImageIO
        reads; the first subimage, full resolution).
    colorspace : {"auto", "srgb", "linear", "data"}, keyword-only
        How to interpret the stored numbers. ``"auto"``: 8/16-bit files are
        sRGB-encoded colour, float files are linear. ``"srgb"``: decode the
        colour channels from sRGB whatever the sample type. ``"linear"``: take
        the numbers as linear light. ``"data"``: no decoding and no alpha
        premultiplication at all (heights, normal maps, masks).

    Returns
    -------
    Image
        ``pixels`` is float32 ``(H, W, C)``, C-contiguous; ``C`` is the file's
        channel count (grey stays 1 channel, grey+alpha 2, RGBA 4).

    Raises
    ------
    ImageIOError
        The file does not exist, is a folder, is empty, is not an image
        OpenImageIO can read, is truncated or corrupt, or has no pixels. The
        message names the file.
    ParameterError
        ``colorspace`` is not one of the four values.

    Notes
    -----
    Integer samples ``q`` of ``b`` bits become ``q / (2**b - 1)``; with sRGB
    decoding the colour channels become ``srgb_to_linear(q / (2**b - 1))``
    (looked up in a table of all ``2**b`` codes, so the result equals
    colour-science's for every code). Alpha is only scaled, never decoded.

    Alpha: PNG stores straight alpha; it is read unassociated (OpenImageIO's
    ``"oiio:UnassociatedAlpha"`` hint, so OpenImageIO does not premultiply in
    the encoded domain), decoded, then premultiplied here in linear light:
    ``c = srgb_to_linear(c_file) * a``. A TIFF with associated 8/16-bit alpha
    stores premultiplied encoded values: they are unpremultiplied, decoded and
    premultiplied again. EXR alpha is premultiplied already and left alone.
    With ``"data"`` alpha is returned as stored.

    Memory: integer files are read in their own sample type and converted in
    one table lookup, so the peak is about 1.25x (8-bit) or 1.5x (16-bit) the
    float32 result; float files cost about the float32 result. A file with
    alpha costs one more float32 copy while premultiplying.

    Float files: values are returned untouched, including negatives, values
    above 65504, NaN and inf (lossy DWAB files do hold small negatives).

    What OpenImageIO decides: an EXR's *data window* is returned (the usual
    case is data window = display window); the Exif orientation of a JPEG is
    not applied; a JPEG with an Ultra HDR gain map is decoded by OpenImageIO
    to the HDR image it describes, half-float linear RGBA with alpha 1, and
    so arrives here as a float file (``bits=16, is_float=True``).
    """
    _check_choice("colorspace", colorspace, COLORSPACES)
    import OpenImageIO as oiio

    file = Path(os.fspath(path))
    name = str(file)
    if not file.exists():
        raise ImageIOError("no such file; check the path", path=name)
    if file.is_dir():
        raise ImageIOError("this is a folder, not an image file", path=name)
    try:
        size = file.stat().st_size
    except OSError as exc:
        raise ImageIOError(f"cannot read the file: {exc.strerror}", path=name) from exc
    if size == 0:
        raise ImageIOError("file is empty (0 bytes); export or download it again", path=name)
    if not os.access(file, os.R_OK):
        raise ImageIOError("cannot read the file: permission denied", path=name)

    config = oiio.ImageSpec()
    config.attribute("oiio:UnassociatedAlpha", 1)
    with _QuietStderr():
        oiio.geterror()  # clear stale global errors
        image_input = oiio.ImageInput.open(name, config)
        if image_input is None:
            raise ImageIOError(_read_problem(oiio.geterror(), opened=False), path=name)
        try:
            spec = image_input.spec()
            width, height, channels = spec.width, spec.height, spec.nchannels
            if width <= 0 or height <= 0 or channels <= 0 or spec.depth > 1:
                raise ImageIOError(
                    f"the image has no pixels to use ({width}x{height}, {channels} channels"
                    f"{', a volume' if spec.depth > 1 else ''})",
                    path=name,
                )
            basetype = str(spec.format)
            is_float = basetype in ("half", "float", "double")
            native = basetype in ("uint8", "uint16")
            read_format = basetype if native else "float"
            stored = image_input.read_image(0, 0, 0, channels, read_format)
            failed = stored is None or image_input.has_error
            message = image_input.geterror() if failed else ""
            if failed:
                raise ImageIOError(
                    _read_problem(message or oiio.geterror(), opened=True), path=name
                )
            unassociated = bool(spec.get_int_attribute("oiio:UnassociatedAlpha", 0))
        finally:
            image_input.close()

    stored = np.asarray(stored)
    if stored.ndim == 2:
        stored = stored[:, :, np.newaxis]
    stored = stored.reshape(height, width, channels)
    bits = {"uint8": 8, "uint16": 16, "half": 16, "float": 32, "double": 64}.get(
        basetype, 8 * spec.format.size()
    )
    alpha = spec.alpha_channel if 0 <= spec.alpha_channel < channels else None
    if channels == 1:
        alpha = None

    if colorspace == "data":
        decoded_as = "data"
    elif colorspace == "srgb" or (colorspace == "auto" and not is_float):
        decoded_as = "srgb"
    else:
        decoded_as = "linear"

    pixels = _decode(
        stored, native=native, bits=bits, decode=decoded_as, alpha=alpha, unassociated=unassociated
    )
    return Image(
        pixels=np.ascontiguousarray(pixels, dtype=np.float32),
        channel_names=tuple(spec.channelnames),
        alpha_channel=alpha,
        bits=int(bits),
        is_float=is_float,
        path=name,
        colorspace=decoded_as,
    )


def _decode(stored, *, native: bool, bits: int, decode: str, alpha, unassociated: bool):
    """Stored samples -> float32 pixels as :func:`read_image` documents."""
    srgb = decode == "srgb"
    straight = unassociated and alpha is not None
    if native and (not srgb or alpha is None or unassociated):
        # one table lookup: codes -> (decoded) float32
        values = _int_lut(bits, srgb)[stored]
        if srgb and alpha is not None:
            values[..., alpha] = _int_lut(bits, False)[stored[..., alpha]]
    else:
        # OpenImageIO hands over a fresh float array: use it in place, no copy
        values = _int_lut(bits, False)[stored] if native else np.asarray(stored, np.float32)
        if srgb:
            if alpha is not None and not unassociated:
                # associated alpha in an sRGB-encoded file stores encode(c) * a
                values = unpremultiply(values, alpha)
                straight = True
            colour = [c for c in range(values.shape[-1]) if c != alpha]
            if len(colour) == values.shape[-1]:
                values = srgb_to_linear(values)
            else:
                values[..., colour] = srgb_to_linear(values[..., colour])
    del stored
    if decode == "data" or not straight:
        return values
    return premultiply(values, alpha)


# --------------------------------------------------------------------------- writing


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
        dwab`` (default ``zip``, lossless). ``pxr24``, ``b44(a)`` and
        ``dwaa``/``dwab`` are lossy.
        PNG: a zlib level ``"0"``-``"9"``; then the file is written by
        :func:`envtool.io.png.write_png` (the Up filter and ISA-L's deflate,
        several times faster than libpng); unset, by OpenImageIO (libpng's
        default).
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
        storage = _quantise(values, bits, colorspace, alpha_channel)
        oiio_format = "uint8" if bits == 8 else "uint16"
    del values

    _write_with_oiio(
        target,
        storage,
        oiio_format,
        kind=kind,
        compression=compression,
        colorspace=colorspace,
        alpha_channel=alpha_channel,
        float_output=is_float_output,
    )


def check_write_options(
    path: str | os.PathLike,
    *,
    bits: int | None = None,
    float_type: str = "half",
    compression: str | None = None,
    colorspace: str = "auto",
) -> tuple[str, int, str | None]:
    """Validate :func:`write_image`'s options for ``path`` without writing anything.

    Call it before expensive work so that a bad extension or option fails at once.

    Returns
    -------
    kind : str
        The format (``exr``, ``hdr``, ``png``, ``tiff``, ``jpeg``).
    bits : int
        The bits per sample that will be written.
    compression : str or None
        The EXR compression that will be used (None for other formats).

    Raises
    ------
    ParameterError
        An unknown extension, or an option value the format cannot take.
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
        _check_choice("colorspace", colorspace, COLORSPACES)
        _check_choice("float_type", float_type, FLOAT_TYPES)
        if kind == "exr" and compression is not None:
            _check_choice("compression", compression, EXR_COMPRESSIONS)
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
        compression = compression or "zip"
    elif kind == "png" and compression is not None:
        from envtool.io.png import PNG_LEVELS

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
    return kind, bits, compression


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
        # make that explicit instead of letting the encoder produce garbage
        clean = np.nan_to_num(values, nan=0.0, posinf=RGBE_MAX, neginf=0.0)
        return np.clip(clean, 0.0, RGBE_MAX, out=clean).astype(np.float32, copy=False), "float"
    return np.ascontiguousarray(values, dtype=np.float32), "float"


def _quantise(values: np.ndarray, bits: int, colorspace: str, alpha) -> np.ndarray:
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


def _write_with_oiio(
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
        # that it does not divide by alpha again (PNG) and tags it (TIFF
        # ExtraSamples = unassociated)
        spec.attribute("oiio:UnassociatedAlpha", 1)

    if kind == "png" and compression is not None:
        from envtool.io.png import write_png

        with atomic_path(target) as temporary:
            write_png(
                temporary, storage, level=int(compression), colorspace=colorspace, name=str(target)
            )
        return
    with atomic_path(target) as temporary:
        output = oiio.ImageOutput.create(temporary)
        if output is None:
            raise ImageIOError(
                f"OpenImageIO cannot write {target.suffix} files here: "
                f"{_first_line(oiio.geterror())}",
                path=str(target),
            )
        with _QuietStderr():
            if not output.open(temporary, spec):
                raise ImageIOError(
                    f"cannot write the file: {_first_line(output.geterror())}", path=str(target)
                )
            ok = output.write_image(np.ascontiguousarray(storage))
            message = "" if ok else output.geterror()
            closed = output.close()
            if ok and not closed:
                message = output.geterror()
        if not (ok and closed):
            raise ImageIOError(
                f"writing failed: {_first_line(message)}; nothing was written", path=str(target)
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
