"""Colour encodings of pixel arrays: the sRGB transfer curve and alpha association.

Pure functions, ndarray in and ndarray out (numpy and colour-science only). The
I/O layer calls them to decode 8/16-bit sRGB files to linear light and to encode
linear pixels for 8/16-bit output; the filters in between always work on
linear, premultiplied values.

The sRGB curve is colour-science's implementation of IEC 61966-2-1:1999
(``colour.cctf_decoding(x, function="sRGB")`` and
``colour.cctf_encoding(x, function="sRGB")``); this module only fixes the dtype
(float32 out), works in bounded chunks so a large image does not cost several
float64 copies of itself, and keeps colour-science's import-time notice about
optional plotting packages off stderr.
"""

from __future__ import annotations

import warnings

import numpy as np

_colour = None


def _colour_science():
    """colour-science, imported on first use: it takes about a second to import,
    and float (HDR) pipelines never need it."""
    global _colour
    if _colour is None:
        with warnings.catch_warnings():
            # colour-science warns on import that matplotlib is missing; plotting
            # is not used here, and the CLI must not print that line.
            warnings.simplefilter("ignore")
            import colour

        _colour = colour
    return _colour


__all__ = [
    "linear_to_srgb",
    "premultiply",
    "srgb_code_lut",
    "srgb_to_linear",
    "unpremultiply",
]

#: elements converted per call to colour-science (its float64 temporaries stay
#: at a few MiB whatever the image size)
_CHUNK = 1 << 20


def _apply_chunked(function, x) -> np.ndarray:
    values = np.asarray(x)
    if not np.issubdtype(values.dtype, np.floating):
        values = values.astype(np.float64)
    out = np.empty(values.shape, dtype=np.float32)
    flat_in = values.reshape(-1)
    flat_out = out.reshape(-1)
    with warnings.catch_warnings():
        # NaN and inf pass through; numpy's "invalid value" notices are noise here.
        warnings.simplefilter("ignore", RuntimeWarning)
        with np.errstate(invalid="ignore", over="ignore"):
            for start in range(0, flat_in.size, _CHUNK):
                stop = start + _CHUNK
                flat_out[start:stop] = function(flat_in[start:stop], function="sRGB")
    return out


def srgb_to_linear(x) -> np.ndarray:
    """Decode sRGB-encoded values to linear light (the sRGB EOTF).

    Parameters
    ----------
    x : array_like, any shape, float (or int, taken as is)
        Non-linear sRGB values ``V``, nominally in ``[0, 1]``.

    Returns
    -------
    numpy.ndarray, same shape as ``x``, float32
        Linear values ``L``, nominally in ``[0, 1]``.

    Notes
    -----
    IEC 61966-2-1:1999, section 5.2, as implemented by colour-science::

        L = V / 12.92                        if V <= 0.04045
        L = ((V + 0.055) / 1.055) ** 2.4     otherwise

    (colour-science places the knee at ``encode(0.0031308) = 0.040449936``,
    which agrees with 0.04045 to 7 digits.) Values outside ``[0, 1]`` are not
    clipped: negatives follow the linear segment (``L = V / 12.92``), values
    above 1 follow the power segment. NaN stays NaN, ``+inf`` stays ``+inf``,
    ``-inf`` stays ``-inf``. The arithmetic is float64; the result is rounded
    once to float32.

    References
    ----------
    IEC 61966-2-1:1999, Multimedia systems and equipment - Colour measurement
    and management - Part 2-1: Default RGB colour space - sRGB.
    """
    return _apply_chunked(_colour_science().cctf_decoding, x)


def srgb_code_lut(bits: int) -> np.ndarray:
    """Linear value of every integer code ``0 .. 2**bits - 1`` of an sRGB file.

    The formula of :func:`srgb_to_linear` (IEC 61966-2-1:1999, section 5.2) on
    ``code / (2**bits - 1)``, in numpy float64 and rounded once to float32,
    without importing colour-science (about a second), for callers that only
    need the integer codes of 8/16-bit files.

    Returns
    -------
    numpy.ndarray, shape ``(2**bits,)``, float32, read-only
    """
    v = np.arange(2**bits, dtype=np.float64) / (2**bits - 1)
    lut = np.where(v <= 0.040449936, v / 12.92, ((v + 0.055) / 1.055) ** 2.4).astype(np.float32)
    lut.setflags(write=False)
    return lut


def linear_to_srgb(x) -> np.ndarray:
    """Encode linear light to sRGB values (the inverse sRGB EOTF).

    Parameters
    ----------
    x : array_like, any shape, float
        Linear values ``L``, nominally in ``[0, 1]``.

    Returns
    -------
    numpy.ndarray, same shape as ``x``, float32
        Non-linear sRGB values ``V``, nominally in ``[0, 1]``.

    Notes
    -----
    IEC 61966-2-1:1999, section 5.3, as implemented by colour-science::

        V = 12.92 L                          if L <= 0.0031308
        V = 1.055 L ** (1 / 2.4) - 0.055     otherwise

    No clipping: negatives follow the linear segment, values above 1 the power
    segment; NaN, ``+inf`` and ``-inf`` pass through. Float64 arithmetic, one
    rounding to float32. ``linear_to_srgb(srgb_to_linear(v))`` returns ``v`` to
    float32 precision.

    References
    ----------
    IEC 61966-2-1:1999.
    """
    return _apply_chunked(_colour_science().cctf_encoding, x)


def _check_alpha_channel(pixels: np.ndarray, alpha_channel: int) -> int:
    if pixels.ndim < 1 or pixels.shape[-1] < 2:
        raise ValueError(
            f"pixels of shape {pixels.shape} have no room for an alpha channel besides colour"
        )
    channels = pixels.shape[-1]
    if not -channels <= alpha_channel < channels:
        raise ValueError(f"alpha_channel={alpha_channel} is out of range for {channels} channels")
    return alpha_channel % channels


def premultiply(pixels, alpha_channel: int) -> np.ndarray:
    """Multiply every colour channel by alpha (straight to associated alpha).

    Parameters
    ----------
    pixels : array_like, shape (..., C), C >= 2, float
        Straight-alpha pixels, linear light; channels last.
    alpha_channel : int
        Index of the alpha channel in the last axis (usually ``C - 1``).

    Returns
    -------
    numpy.ndarray, shape (..., C), float32
        A new array: ``c' = c * a`` for every channel except alpha, alpha
        unchanged.

    Notes
    -----
    Premultiply in linear light: sRGB-decode first, then premultiply.
    """
    values = np.array(pixels, dtype=np.float32, copy=True)
    index = _check_alpha_channel(values, alpha_channel)
    alpha = values[..., index : index + 1].copy()
    values *= alpha
    values[..., index] = alpha[..., 0]
    return values


def unpremultiply(pixels, alpha_channel: int) -> np.ndarray:
    """Divide every colour channel by alpha (associated to straight alpha).

    Parameters
    ----------
    pixels : array_like, shape (..., C), C >= 2, float
        Premultiplied pixels, linear light; channels last.
    alpha_channel : int
        Index of the alpha channel in the last axis.

    Returns
    -------
    numpy.ndarray, shape (..., C), float32
        A new array: ``c' = c / a`` where ``a != 0``, ``c' = 0`` where
        ``a == 0``; alpha unchanged.

    Notes
    -----
    A fully transparent pixel carries no colour, so it becomes colour 0 rather
    than NaN or inf. Where ``a`` is NaN the colour becomes NaN (the input was
    not a number to begin with). Negative alpha divides like any other value.
    """
    values = np.array(pixels, dtype=np.float32, copy=True)
    index = _check_alpha_channel(values, alpha_channel)
    alpha = values[..., index : index + 1].copy()
    transparent = alpha == 0
    with np.errstate(divide="ignore", invalid="ignore"):
        np.divide(values, alpha, out=values, where=~transparent)
    values[np.broadcast_to(transparent, values.shape)] = 0.0
    values[..., index] = alpha[..., 0]
    return values
