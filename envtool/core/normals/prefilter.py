"""A Gaussian blur of heights before differentiation: the cure for terracing."""

from __future__ import annotations

import math

import numpy as np

from envtool.core.normals.edges import (
    CHUNK_ELEMENTS,
    DEFAULT_WRAP,
    WrapMode,
    as_height,
    check_wrap,
    wrap_indices,
)
from envtool.errors import ParameterError

__all__ = ["gaussian_prefilter", "max_prefilter_sigma", "prefilter_radius"]

#: Above this radius (taps each side) a pass is a convolution by FFT, not tap by tap.
_FFT_RADIUS = 24


def max_prefilter_sigma(shape: tuple[int, int]) -> float:
    """The widest blur a map of ``shape`` ``(H, W)`` takes: ``sigma <= max(H, W)``.

    A Gaussian wider than the map itself leaves (with ``repeat``) nothing but the
    mean: such a sigma is refused, not computed.
    """
    return float(max(shape))


def prefilter_radius(sigma: float, n: int) -> int:
    """Taps each side of the blur along an axis of ``n`` texels: ``ceil(4 sigma)``, at most ``n``.

    Beyond ``4 sigma`` the weights are below ``exp(-8) = 3.4e-4`` of the centre; past
    ``n`` they would only revisit texels already under the kernel (the map is
    repeated, clamped or mirrored), so the kernel is cut there and renormalised.
    """
    return max(1, min(int(math.ceil(4 * sigma)), max(1, n)))


def gaussian_prefilter(height, sigma: float, *, wrap: WrapMode = DEFAULT_WRAP) -> np.ndarray:
    """Blur heights with a Gaussian, in float, before differentiation.

    The cure for terracing: an 8-bit height map whose slope is under one step
    per texel is a staircase; its derivative is zero on the treads and a spike
    on the risers. A Gaussian of ``sigma`` of one or two texels spreads each
    riser over the tread before
    :func:`envtool.core.normals.height.height_to_normals` differentiates.

    Parameters
    ----------
    height : array_like, shape ``(H, W)`` or ``(H, W, 1)``
        float64 stays float64, anything else is computed in float32.
    sigma : float
        Standard deviation in texels, ``0 <= sigma <= max(H, W)`` (0 returns a
        float copy; see :func:`max_prefilter_sigma`).
    wrap : {"repeat", "clamp", "mirror"}
        Edge handling, as in ``height_to_normals``.

    Returns
    -------
    ndarray, shape ``(H, W)``, float32 or float64

    Raises
    ------
    ParameterError
        ``sigma`` is NaN, infinite, negative or wider than the map.

    Notes
    -----
    Separable: the taps ``exp(-d^2 / (2 sigma^2))`` for
    ``|d| <= r = min(ceil(4 sigma), n)`` (:func:`prefilter_radius`), normalised
    to sum 1 (so a constant stays constant up to rounding and a ramp keeps its
    slope), applied along rows then along columns. Radii up to 24 are summed tap
    by tap; wider ones are one linear convolution by FFT (float64) per chunk of
    rows, the same sum up to rounding, in ``O(n log n)`` per row.
    """
    sigma = float(sigma)
    if not math.isfinite(sigma) or sigma < 0:
        raise ParameterError(f"prefilter sigma must be a finite number >= 0, got {sigma!r}")
    h = as_height(height)
    wrap = check_wrap(wrap)
    limit = max_prefilter_sigma(h.shape)
    if sigma > limit:
        raise ParameterError(
            f"prefilter sigma {sigma:g} is wider than the {h.shape[1]}x{h.shape[0]} map; "
            f"use at most {limit:g} texels (1 to 2 smooth 8-bit terraces)"
        )
    if sigma == 0:
        return np.array(h, copy=True)
    tmp = _blur_x(h, sigma, wrap)
    return _blur_y(tmp, sigma, wrap)


def _taps(sigma: float, radius: int, dtype) -> np.ndarray:
    d = np.arange(-radius, radius + 1, dtype=np.float64)
    taps = np.exp(-0.5 * (d / sigma) ** 2)
    taps /= taps.sum()
    return taps.astype(dtype)


def _fft_correlate(P: np.ndarray, taps: np.ndarray, n: int, axis: int) -> np.ndarray:
    """``out[j] = sum_t taps[t] P[j + t]`` for ``j < n`` along ``axis``, by FFT in float64."""
    radius = (len(taps) - 1) // 2
    size = 1 << (P.shape[axis] + 2 * radius).bit_length()  # holds the whole linear convolution
    spectrum = np.fft.rfft(taps[::-1], size)
    shape = [1, 1]
    shape[axis] = spectrum.size
    full = np.fft.irfft(np.fft.rfft(P, size, axis=axis) * spectrum.reshape(shape), size, axis=axis)
    return np.take(full, np.arange(2 * radius, 2 * radius + n), axis=axis)


def _blur_x(h: np.ndarray, sigma: float, wrap: str) -> np.ndarray:
    """The 1-D blur along each row (x)."""
    H, W = h.shape
    radius = prefilter_radius(sigma, W)
    cols = wrap_indices(np.arange(-radius, W + radius), W, wrap)
    out = np.empty((H, W), dtype=h.dtype)
    rows_per = max(1, CHUNK_ELEMENTS // (W + 2 * radius))
    fft = radius > _FFT_RADIUS
    taps = _taps(sigma, radius, np.float64 if fft else h.dtype)
    for r0 in range(0, H, rows_per):
        r1 = min(H, r0 + rows_per)
        P = h[r0:r1][:, cols]
        if fft:
            out[r0:r1] = _fft_correlate(P.astype(np.float64), taps, W, axis=1)
            continue
        acc = out[r0:r1]
        np.multiply(P[:, 0:W], taps[0], out=acc)
        for t in range(1, 2 * radius + 1):
            acc += taps[t] * P[:, t : t + W]
    return out


def _blur_y(h: np.ndarray, sigma: float, wrap: str) -> np.ndarray:
    """The 1-D blur along each column (y)."""
    H, W = h.shape
    radius = prefilter_radius(sigma, H)
    rows_idx = wrap_indices(np.arange(-radius, H + radius), H, wrap)
    out = np.empty((H, W), dtype=h.dtype)
    if radius > _FFT_RADIUS:
        taps = _taps(sigma, radius, np.float64)
        cols_per = max(1, CHUNK_ELEMENTS // (H + 2 * radius))
        for c0 in range(0, W, cols_per):
            c1 = min(W, c0 + cols_per)
            P = h[rows_idx, c0:c1].astype(np.float64)
            out[:, c0:c1] = _fft_correlate(P, taps, H, axis=0)
        return out
    taps = _taps(sigma, radius, h.dtype)
    rows_per = max(1, CHUNK_ELEMENTS // W)
    for r0 in range(0, H, rows_per):
        r1 = min(H, r0 + rows_per)
        acc = out[r0:r1]
        np.multiply(h[rows_idx[r0:r1]], taps[0], out=acc)
        for t in range(1, 2 * radius + 1):
            acc += taps[t] * h[rows_idx[r0 + t : r1 + t]]
    return out
