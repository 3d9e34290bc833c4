"""Reading image files into float32 arrays (the colour contract is in :mod:`envtool.io.images`)."""

from __future__ import annotations

import functools
import os
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from envtool.core.colour import premultiply, srgb_to_linear, unpremultiply
from envtool.errors import EnvtoolError, ImageIOError
from envtool.io._oiio import QuietStderr, oiio_name, read_problem
from envtool.io.formats import COLORSPACES, check_choice

__all__ = ["Colorspace", "Image", "ImageStream", "read_image", "stream_image"]

Colorspace = Literal["auto", "srgb", "linear", "data"]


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
    file_format : str
        What the file is, for reports: ``"8-bit PNG, 3 channels"``,
        ``"half-float EXR, 4 channels"``, or for a JPEG with a gain map
        ``"Ultra HDR JPEG (...)"``.
    always_finite : bool
        True where the file's encoding cannot hold NaN or infinity: integer
        samples, and Radiance RGBE (whose largest value is finite), so a
        caller need not scan the pixels for them.
    """

    pixels: np.ndarray
    channel_names: tuple
    alpha_channel: int | None
    bits: int
    is_float: bool
    path: str
    colorspace: str
    file_format: str = ""
    always_finite: bool = False

    @property
    def height(self) -> int:
        return int(self.pixels.shape[0])

    @property
    def width(self) -> int:
        return int(self.pixels.shape[1])

    @property
    def channels(self) -> int:
        return int(self.pixels.shape[2])


@functools.lru_cache(maxsize=8)
def _int_lut(bits: int, decode_srgb: bool) -> np.ndarray:
    """Float32 value of every integer code ``0 .. 2**bits - 1``, read-only."""
    codes = np.arange(2**bits, dtype=np.float64) / (2**bits - 1)
    lut = srgb_to_linear(codes) if decode_srgb else codes.astype(np.float32)
    lut.setflags(write=False)
    return lut


#: codes per lookup block: numpy turns the indices of one ``take`` into a
#: temporary intp array (8 bytes per code), so the blocks keep it in cache
_LOOKUP_BLOCK = 1 << 18


def _look_up(lut: np.ndarray, codes: np.ndarray) -> np.ndarray:
    """``lut[codes]`` as float32, in row blocks on the resampler threads.

    One fancy index over a whole 6000 x 3000 RGB JPEG allocates a 432 MB intp
    copy of the codes and takes 0.75 s; blocks of a few hundred kB take 0.15 s
    on one thread, and run on two.
    """
    from envtool.core._shared import parallel

    out = np.empty(codes.shape, np.float32)
    flat_codes = codes.reshape(codes.shape[0], -1)
    flat_out = out.reshape(flat_codes.shape)
    rows = max(1, _LOOKUP_BLOCK // max(1, flat_codes.shape[1]))
    starts = range(0, flat_codes.shape[0], rows)

    def block(start: int) -> None:
        np.take(lut, flat_codes[start : start + rows], out=flat_out[start : start + rows])

    parallel.run_parallel(block, [(start,) for start in starts])
    return out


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
    to the HDR image it describes, half-float linear, and so arrives here as
    a float file (``bits=16, is_float=True``) with three channels: the
    constant alpha channel OpenImageIO adds is not read.
    """
    return stream_image(path, colorspace=colorspace).finish()


def stream_image(path: str | os.PathLike, *, colorspace: Colorspace = "auto") -> ImageStream:
    """Start reading an image file; its rows may still be arriving when this returns.

    A Radiance HDR file whose float samples are used as stored (``colorspace``
    ``"auto"``, ``"linear"`` or ``"data"``) is decoded on a thread, 64 rows at
    a time, into the array ``stream.image.pixels``, so that the caller can work
    on the top rows while the rest is decoded (:meth:`ImageStream.wait_rows`);
    every other file is read whole before this returns. ``stream.finish()`` is
    then exactly :func:`read_image`'s result. Errors of a file that cannot be
    opened are raised here; those of its pixels (a truncated file) by
    ``wait_rows`` and ``finish``.

    Parameters and errors as :func:`read_image`.

    Returns
    -------
    ImageStream
    """
    check_choice("colorspace", colorspace, COLORSPACES)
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
    with QuietStderr(), oiio_name(name) as oiio_path:
        oiio.geterror()  # clear stale global errors
        image_input = oiio.ImageInput.open(oiio_path, config)
        if image_input is None:
            raise ImageIOError(read_problem(oiio.geterror(), opened=False), path=name)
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
            file_format = image_input.format_name()
            # an Ultra HDR JPEG (ISO 21496-1 / Adobe gain map): OpenImageIO applies
            # the gain map and hands over RGB plus a constant alpha it invents
            ultra_hdr = file_format == "jpeg" and spec.getattribute("hdrgm:Version") is not None
            if ultra_hdr and channels == 4:
                channels = 3
            is_float = basetype in ("half", "float", "double")
            native = basetype in ("uint8", "uint16")
            read_format = basetype if native else "float"
            bits = {"uint8": 8, "uint16": 16, "half": 16, "float": 32, "double": 64}.get(
                basetype, 8 * spec.format.size()
            )
            has_alpha = channels > 1 and 0 <= spec.alpha_channel < channels
            alpha = spec.alpha_channel if has_alpha else None
            if colorspace == "data":
                decoded_as = "data"
            elif colorspace == "srgb" or (colorspace == "auto" and not is_float):
                decoded_as = "srgb"
            else:
                decoded_as = "linear"
            fields = dict(
                channel_names=tuple(spec.channelnames)[:channels],
                alpha_channel=alpha,
                bits=int(bits),
                is_float=is_float,
                path=name,
                colorspace=decoded_as,
                file_format=_describe(file_format, basetype, channels, ultra_hdr),
                always_finite=not is_float or (file_format == "hdr" and basetype == "float"),
            )
            if file_format == "hdr" and basetype == "float" and decoded_as != "srgb":
                # float samples used as stored: decoded straight into the final array
                header = Image(pixels=np.empty((height, width, channels), np.float32), **fields)
                stream = ImageStream(header, rows=0)
                stream.decode_on_a_thread(image_input)
                image_input = None  # the thread closes it
                return stream
            stored = image_input.read_image(0, 0, 0, channels, read_format)
            failed = stored is None or image_input.has_error
            message = image_input.geterror() if failed else ""
            if failed:
                raise ImageIOError(read_problem(message or oiio.geterror(), opened=True), path=name)
            unassociated = bool(spec.get_int_attribute("oiio:UnassociatedAlpha", 0))
        finally:
            if image_input is not None:
                image_input.close()

    stored = np.asarray(stored)
    if stored.ndim == 2:
        stored = stored[:, :, np.newaxis]
    stored = stored.reshape(height, width, channels)
    pixels = _decode(
        stored, native=native, bits=bits, decode=decoded_as, alpha=alpha, unassociated=unassociated
    )
    image = Image(pixels=np.ascontiguousarray(pixels, dtype=np.float32), **fields)
    return ImageStream(image, rows=image.height)


#: scanlines per ``read_scanlines`` call of :meth:`ImageStream.decode_on_a_thread`
_STRIP_ROWS = 64


class ImageStream:
    """An image being read: ``image.pixels`` fills from the top while the caller works.

    Attributes
    ----------
    image : Image
        Everything :func:`read_image` returns; the rows of ``image.pixels``
        below those :meth:`wait_rows` has returned for may not be decoded yet.

    decoded : threading.Event
        Set once the decoding has ended, every row read or not: a thread
        that is to start work only once the decoder's core is free waits on
        it, without holding the stream (and its pixels).

    A caller that stops using a stream before :meth:`finish` calls
    :meth:`close` (or uses it in a ``with`` block), so that the decoding
    stops at the next strip.
    """

    def __init__(self, image: Image, *, rows: int):
        self.image = image
        self._rows = rows
        self._error: BaseException | None = None
        self._stop = False
        self._ready = threading.Condition()
        self._thread: threading.Thread | None = None
        self.decoded = threading.Event()
        if rows >= image.height:
            self.decoded.set()

    def __enter__(self) -> ImageStream:
        return self

    def __exit__(self, *exc) -> bool:
        self.close()
        return False

    def wait_rows(self, rows: int) -> None:
        """Return once rows ``0 .. rows - 1`` are decoded; the reader's error if it failed."""
        rows = min(int(rows), self.image.height)
        with self._ready:
            self._ready.wait_for(lambda: self._rows >= rows or self._error is not None)
            error = self._error
        if error is not None:
            raise _raised_anew(error)

    def finish(self) -> Image:
        """The whole image, once every row is decoded (or the reader's error)."""
        try:
            self.wait_rows(self.image.height)
        finally:
            self.close()  # after an error or an interrupt, the decoding stops here
        return self.image

    def close(self) -> None:
        """Stop the decoding at the next strip, and wait until its thread has ended."""
        self._stop = True
        if self._thread is not None:
            self._thread.join()

    def decode_on_a_thread(self, image_input) -> None:
        """Decode the float scanlines of ``image_input`` (then close it) on a thread.

        The strips land straight in ``image.pixels``, an array numpy allocated:
        numpy asks for transparent huge pages for large arrays, where the
        buffer OpenImageIO's ``read_image`` returns is faulted in 4 KiB at a
        time (a 4096 x 2048 Radiance file: 25,000 page faults and 0.16-0.38 s
        that way, 3,000 and 0.12-0.14 s in strips, on the project's 2-core VM).
        Not a daemon thread: the interpreter must not exit while it is inside
        OpenImageIO (that aborts the process).
        """
        self._thread = threading.Thread(
            target=self._decode, args=(image_input,), name="envtool-decode"
        )
        self._thread.start()

    def _decode(self, image_input) -> None:
        pixels = self.image.pixels
        height, width, channels = pixels.shape
        try:
            for top in range(0, height, _STRIP_ROWS):
                if self._stop:
                    raise ImageIOError(
                        f"reading was stopped at row {top} of {height}", path=self.image.path
                    )
                bottom = min(height, top + _STRIP_ROWS)
                strip = image_input.read_scanlines(0, 0, top, bottom, 0, 0, channels, "float")
                if strip is None or image_input.has_error:
                    import OpenImageIO as oiio

                    message = image_input.geterror() or oiio.geterror()
                    raise ImageIOError(read_problem(message, opened=True), path=self.image.path)
                pixels[top:bottom] = np.asarray(strip).reshape(bottom - top, width, channels)
                with self._ready:
                    self._rows = bottom
                    self._ready.notify_all()
        except BaseException as exc:  # noqa: BLE001 - wait_rows raises it in the caller's thread
            with self._ready:
                # without its traceback, whose frame holds this stream and its pixels
                self._error = exc.with_traceback(None)
                self._ready.notify_all()
        finally:
            image_input.close()
            self.decoded.set()


def _raised_anew(error: BaseException) -> BaseException:
    # A new exception for each raise: the frames a raise attaches then never keep
    # the stream (and its pixels) in a reference cycle with the stored error.
    if isinstance(error, EnvtoolError):
        return type(error)(error.message, path=error.path)
    return error.with_traceback(None)


def _describe(file_format: str, basetype: str, channels: int, ultra_hdr: bool) -> str:
    if ultra_hdr:
        return "Ultra HDR JPEG (8-bit sRGB base with a gain map, decoded to linear HDR)"
    sample = {"uint8": "8-bit", "uint16": "16-bit", "half": "half-float", "float": "float"}
    kind = {"openexr": "EXR", "hdr": "Radiance HDR", "jpeg": "JPEG"}.get(
        file_format, file_format.upper()
    )
    return f"{sample.get(basetype, basetype)} {kind}, {channels} channel{'s' * (channels > 1)}"


def _decode(stored, *, native: bool, bits: int, decode: str, alpha, unassociated: bool):
    """Stored samples -> float32 pixels as :func:`read_image` documents."""
    srgb = decode == "srgb"
    straight = unassociated and alpha is not None
    if native and (not srgb or alpha is None or unassociated):
        # one table lookup: codes -> (decoded) float32
        values = _look_up(_int_lut(bits, srgb), stored)
        if srgb and alpha is not None:
            values[..., alpha] = _look_up(_int_lut(bits, False), stored[..., alpha])
    else:
        # OpenImageIO hands over a fresh float array: use it in place, no copy
        values = (
            _look_up(_int_lut(bits, False), stored) if native else np.asarray(stored, np.float32)
        )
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
