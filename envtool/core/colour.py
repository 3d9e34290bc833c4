"""Colour encodings of pixel arrays: the sRGB transfer curve and alpha association.

Pure functions, ndarray in and ndarray out (numpy only). The
I/O layer calls them to decode 8/16-bit sRGB files to linear light and to encode
linear pixels for 8/16-bit output; the filters in between always work on
linear, premultiplied values.

The sRGB curve is IEC 61966-2-1:1999 computed exactly as colour-science's
``colour.cctf_decoding(x, function="sRGB")`` and ``colour.cctf_encoding(x,
function="sRGB")`` compute it (the tests compare the two for every 8-bit and
16-bit code); it is written out in numpy because importing colour-science
takes seconds. This module fixes the dtype (float32 out) and works in bounded
chunks, so a large image does not cost several float64 copies of itself.
"""

from __future__ import annotations

import warnings

import numpy as np

__all__ = [
    "TONEMAP_CURVES",
    "linear_to_srgb",
    "premultiply",
    "srgb_code_lut",
    "srgb_to_linear",
    "tonemap",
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


#: where the encoded curve changes segment: encode(0.0031308), as colour-science has it
_SRGB_KNEE = 1.055 * 0.0031308 ** (1 / 2.4) - 0.055


def _srgb_decode(v, function="sRGB"):
    # colour-science's eotf_sRGB, float64, term for term (tests compare every code)
    v = np.asarray(v, dtype=np.float64)
    return np.where(v <= _SRGB_KNEE, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)


def _srgb_encode(x, function="sRGB"):
    # colour-science's eotf_inverse_sRGB, float64, term for term
    x = np.asarray(x, dtype=np.float64)
    return np.where(x <= 0.0031308, x * 12.92, 1.055 * np.abs(x) ** (1 / 2.4) - 0.055)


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
    IEC 61966-2-1:1999, section 5.2, computed as colour-science's
    ``cctf_decoding(x, function="sRGB")`` does (written out here in numpy:
    importing colour-science takes seconds; the tests compare the two)::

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
    return _apply_chunked(_srgb_decode, x)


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
    IEC 61966-2-1:1999, section 5.3, computed as colour-science's
    ``cctf_encoding(x, function="sRGB")`` does (in numpy; the tests compare)::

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
    return _apply_chunked(_srgb_encode, x)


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


# ---------------------------------------------------------------- tone mapping

#: the curves :func:`tonemap` knows
TONEMAP_CURVES = ("clip", "reinhard", "aces", "agx")
#: the largest exposure (in stops, either way) :func:`tonemap` takes
MAX_EXPOSURE_EV = 64.0

# AgX (Troy Sobotka 2022) as Benjamin Wrensch's "Minimal AgX" (2023) writes it
# for linear Rec.709 input: inset matrix, log2 encoding over [-12.47393,
# 4.026069] EV, a 6th-order polynomial fit of the default contrast sigmoid,
# outset matrix, 2.2 display exponent. GLSL's mat3 is column-major: the rows
# here are the columns there.
_AGX_INSET = np.array(
    [
        [0.842479062253094, 0.0784335999999992, 0.0792237451477643],
        [0.0423282422610123, 0.878468636469772, 0.0791661274605434],
        [0.0423756549057051, 0.0784336, 0.879142973793104],
    ],
    dtype=np.float32,
)
_AGX_OUTSET = np.array(
    [
        [1.19687900512017, -0.0980208811401368, -0.0990297440797205],
        [-0.0528968517574562, 1.15190312990417, -0.0989611768448433],
        [-0.0529716355144438, -0.0980434501171241, 1.15107367264116],
    ],
    dtype=np.float32,
)
_AGX_MIN_EV, _AGX_MAX_EV = -12.47393, 4.026069


def _agx_contrast(x: np.ndarray) -> np.ndarray:
    x2 = x * x
    x4 = x2 * x2
    return (
        15.5 * x4 * x2
        - 40.14 * x4 * x
        + 31.96 * x4
        - 6.868 * x2 * x
        + 0.4298 * x2
        + 0.1191 * x
        - 0.00232
    )


def _agx(x: np.ndarray) -> np.ndarray:
    rgb = x.shape[-1] == 3
    if rgb:
        x = x @ _AGX_INSET.T
    x = np.log2(np.maximum(x, np.float32(2.0**_AGX_MIN_EV)))
    x = (np.clip(x, _AGX_MIN_EV, _AGX_MAX_EV) - _AGX_MIN_EV) / (_AGX_MAX_EV - _AGX_MIN_EV)
    x = _agx_contrast(x.astype(np.float32))
    if rgb:
        x = x @ _AGX_OUTSET.T
    return np.power(np.maximum(x, 0), np.float32(2.2))


def tonemap(values, *, curve: str, exposure_ev: float = 0.0) -> np.ndarray:
    """Map linear scene light to linear display values in ``[0, 1]``.

    Parameters
    ----------
    values : array_like, shape ``(..., C)``, float
        Linear light, straight (not premultiplied) colour channels only: alpha
        is the caller's to keep apart.
    curve : {"clip", "reinhard", "aces", "agx"}, keyword-only
        ``clip``: ``min(max(x, 0), 1)``. ``reinhard``: ``x / (1 + x)`` per
        channel (Reinhard, Stark, Shirley and Ferwerda 2002, "Photographic
        tone reproduction for digital images", equation 3, without the key
        scaling: the exposure is that). ``aces``: Krzysztof Narkowicz's 2015 fit
        of the ACES RRT + sRGB ODT, ``x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)``,
        as published (it runs about 1/0.6 brighter than the ACES reference).
        ``agx``: Troy Sobotka's AgX (2022) in Benjamin Wrensch's "Minimal AgX"
        form (2023), for 3 channels (other channel counts get its curve per
        channel): it desaturates highlights towards white instead of
        clipping hues.
    exposure_ev : float, keyword-only
        Stops applied first: the values are multiplied by ``2 ** exposure_ev``.
        Finite, at most 64 either way.

    Returns
    -------
    ndarray, same shape, float32, in ``[0, 1]``
        Linear display values, for the sRGB encoding of an 8/16-bit file.
        NaN becomes 0.

    Raises
    ------
    ParameterError
        An unknown curve, or an exposure that is not finite or beyond 64 stops.
    """
    from envtool.errors import ParameterError

    if curve not in TONEMAP_CURVES:
        raise ParameterError(
            f"unknown tone curve {curve!r}; use one of {', '.join(TONEMAP_CURVES)}"
        )
    ev = float(exposure_ev)
    if not np.isfinite(ev) or abs(ev) > MAX_EXPOSURE_EV:
        raise ParameterError(
            f"exposure {exposure_ev!r} EV is not a finite number of stops between "
            f"-{MAX_EXPOSURE_EV:g} and {MAX_EXPOSURE_EV:g}"
        )
    x = np.array(values, dtype=np.float32)
    with np.errstate(over="ignore", invalid="ignore"):
        if ev:
            x *= np.float32(2.0**ev)
        np.nan_to_num(x, copy=False, nan=0.0, posinf=np.finfo(np.float32).max)
        np.maximum(x, 0, out=x)
        if curve == "reinhard":
            x = x / (1 + x)
        elif curve == "aces":
            x = np.minimum(x, np.float32(1e18))  # x*x stays finite; the curve is 1 there
            x = (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)
        elif curve == "agx":
            x = _agx(x)
    return np.clip(x, 0, 1).astype(np.float32, copy=False)
