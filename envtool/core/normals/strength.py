"""How strong a normal map is: physical units, quantisation terraces, kernel response, fitting.

Pure numpy. ``strength`` is the factor ``k`` of
:func:`envtool.core.normals.height.height_to_normals`: the surface is
``z = k h(x, y)`` with ``x``, ``y`` in texels.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from envtool.core.normals.edges import DEFAULT_WRAP, WrapMode
from envtool.core.normals.encoding import angular_error
from envtool.core.normals.height import (
    DEFAULT_CONVENTION,
    DEFAULT_KERNEL,
    _kernel,
    _strengths,
    height_to_normals,
)
from envtool.errors import InvalidInputError, ParameterError

__all__ = [
    "strength_from_physical",
    "quantisation_step_tilt",
    "kernel_frequency_response",
    "StrengthFit",
    "fit_strength",
]


def strength_from_physical(
    height_range: float,
    *,
    shape: tuple[int, int],
    texel_size=None,
    surface_size=None,
) -> tuple[float, float]:
    """Strengths ``(kx, ky)`` of a map with physical dimensions.

    Parameters
    ----------
    height_range : float
        World units spanned by the heights 0 -> 1.
    shape : (int, int)
        ``(H, W)`` of the height map in texels.
    texel_size : float or (float, float), optional
        World units per texel, one for both axes or ``(sx, sy)``.
    surface_size : (float, float), optional
        ``(width, height)`` of the whole map in world units; then
        ``sx = width / W`` and ``sy = height / H``.

    Returns
    -------
    (kx, ky) : (float, float)
        ``kx = height_range / sx``, ``ky = height_range / sy``.

    Notes
    -----
    A height map whose heights ``h`` in ``[0, 1]`` mean ``z = H h`` world units,
    sampled every ``sx`` by ``sy`` world units, has the slope
    ``dz/dX = (H / sx) dh/dx`` along world ``X`` (``x`` in texels): the strength
    is ``H / sx``, so non-square texels get different ``kx`` and ``ky``.
    """
    if (texel_size is None) == (surface_size is None):
        raise ParameterError("give exactly one of texel_size and surface_size with height_range")
    hr = float(height_range)
    if not math.isfinite(hr) or hr < 0:
        raise ParameterError(f"height range must be a finite number >= 0, got {height_range!r}")
    if texel_size is not None:
        ts = np.broadcast_to(np.asarray(texel_size, dtype=np.float64), (2,))
        sx, sy = float(ts[0]), float(ts[1])
        what = f"texel size {texel_size!r}"
    else:
        ss = np.asarray(surface_size, dtype=np.float64)
        if ss.shape != (2,):
            raise ParameterError(f"surface size must be (width, height), got {surface_size!r}")
        sx, sy = float(ss[0]) / shape[1], float(ss[1]) / shape[0]
        what = f"surface size {surface_size!r}"
    if not (math.isfinite(sx) and math.isfinite(sy) and sx > 0 and sy > 0):
        raise ParameterError(f"{what} must be finite and > 0")
    return hr / sx, hr / sy


def quantisation_step_tilt(bits: int, strength, kernel: str = DEFAULT_KERNEL) -> float:
    """Tilt of the normal caused by one quantisation step of the height, in radians.

    Parameters
    ----------
    bits : int
        Bits per height sample (8, 16); heights are integers over ``2^bits - 1``.
    strength : float or (float, float)
    kernel : str

    Returns
    -------
    float
        ``atan(k w q)`` with ``q = 1 / (2^bits - 1)``, ``k = max(|kx|, |ky|)``
        and ``w`` the kernel's largest tap (``1/2`` central, ``1/4`` Sobel,
        ``10/32`` Scharr, ``1/6`` Prewitt): the terrace a smooth slope of less than
        one step per texel shows.
    """
    kx, ky = _strengths(strength)
    kern = _kernel(kernel)
    q = 1.0 / (2.0**bits - 1.0)
    w = kern.centre / kern.divisor
    k = max(abs(kx), abs(ky))
    return math.atan(k * w * q) if math.isfinite(k) else math.pi / 2


def kernel_frequency_response(kernel: str, wx, wy) -> tuple[np.ndarray, np.ndarray]:
    """Response of the kernel's ``d/dx`` and ``d/dy`` to a plane wave.

    Parameters
    ----------
    kernel : str
    wx, wy : array_like
        Angular frequencies in radians per texel (``2 pi / period``), ``y`` up.

    Returns
    -------
    gx, gy : ndarray, float64
        The kernel turns ``exp(i (wx x + wy y))`` into
        ``i gx exp(i (wx x + wy y))`` for ``d/dx`` (the ideal is ``gx = wx``),
        likewise ``gy`` for ``d/dy``.

    Notes
    -----
    ``gx = sin(wx) S(wy)`` and ``gy = sin(wy) S(wx)`` with the cross smoothing
    ``S(w) = (w1 + 2 w0 cos w) / (w1 + 2 w0)``: ``1`` (central),
    ``cos^2(w / 2)`` (Sobel), ``(5 + 3 cos w) / 8`` (Scharr),
    ``(1 + 2 cos w) / 3`` (Prewitt).
    """
    kern = _kernel(kernel)
    wx = np.asarray(wx, dtype=np.float64)
    wy = np.asarray(wy, dtype=np.float64)

    def smooth(w):
        return (kern.centre + 2 * kern.side * np.cos(w)) / (kern.centre + 2 * kern.side)

    return np.sin(wx) * smooth(wy), np.sin(wy) * smooth(wx)


@dataclass(frozen=True)
class StrengthFit:
    """The strength that makes baked normals match a reference normal map.

    Attributes
    ----------
    strength : float
        The fitted ``k`` (negative: the reference's slopes run against the heights,
        i.e. it needs ``--invert``).
    mean_error_deg : float
        Mean angle between the normals baked at ``strength`` and the reference.
    least_squares : (float, float)
        ``(kx, ky)`` of the least-squares fit on the slopes of each axis, the
        starting point of the search. Opposite signs mean the reference has the
        other green convention.
    """

    strength: float
    mean_error_deg: float
    least_squares: tuple[float, float]

    @property
    def other_convention(self) -> bool:
        """The y slopes fit with the opposite sign of the x slopes (green flipped)."""
        kx, ky = self.least_squares
        return kx * ky < 0


#: texels used by the search (a regular subsample of bigger maps)
_FIT_TEXELS = 1 << 18
#: a reference normal's z is clamped at this when its slope is taken
_FIT_MIN_Z = 0.05


def fit_strength(
    height,
    reference,
    *,
    kernel: str = DEFAULT_KERNEL,
    wrap: WrapMode = DEFAULT_WRAP,
    convention: str = DEFAULT_CONVENTION,
) -> StrengthFit:
    """Fit the strength of a height map to a reference normal map of the same size.

    Parameters
    ----------
    height : array_like, shape ``(H, W)``
        Finite heights (prefiltered already, if a prefilter is wanted).
    reference : array_like, shape ``(H, W, 3)``
        Unit normals of the reference, in ``convention`` (decoded, e.g. with
        :func:`envtool.core.normals.encoding.decode_normals`).
    kernel, wrap, convention : str, keyword-only
        As in ``height_to_normals``.

    Returns
    -------
    StrengthFit

    Raises
    ------
    InvalidInputError
        The shapes differ, or the heights are constant (nothing to fit).

    Notes
    -----
    Two steps, as xNormal and Substance users do it by eye, here by numbers:

    1. Least squares on the slopes. At strength 1 the baked normal is
       ``normalize(-g, 1)`` with ``g`` the kernel's gradient; the reference
       implies the slope ``s = -(n_x, n_y) / n_z`` (``n_z`` clamped at 0.05).
       ``k = <g, s> / <g, g>`` per axis.
    2. A golden-section search of the mean angular error over
       ``k in [k0 / 8, 8 k0]`` (``k0`` the mean of the two axes' fits), on a
       regular subsample of at most 262144 texels: the slope fit weighs steep
       texels most, the angular error is what a viewer sees. The error at the
       result is then measured on every texel.
    """
    h = np.asarray(height)
    ref = np.asarray(reference, dtype=np.float32)
    if ref.ndim != 3 or ref.shape[2] < 3 or ref.shape[:2] != h.shape[:2]:
        raise InvalidInputError(
            f"the reference normal map is {_size(ref.shape)} but the height map is "
            f"{_size(h.shape)}; give a reference of the same size"
        )
    n1 = height_to_normals(h, strength=1.0, kernel=kernel, wrap=wrap, convention=convention)
    gx = n1[..., 0] / n1[..., 2]  # = -dh/dx (with the convention's y sign)
    gy = n1[..., 1] / n1[..., 2]
    z = np.maximum(ref[..., 2], np.float32(_FIT_MIN_Z))
    sx, sy = ref[..., 0] / z, ref[..., 1] / z
    gxx = float(np.dot(gx.ravel(), gx.ravel()))
    gyy = float(np.dot(gy.ravel(), gy.ravel()))
    if gxx == 0 and gyy == 0:
        raise InvalidInputError("the heights are constant: there is no strength to fit")
    kx = float(np.dot(gx.ravel(), sx.ravel())) / gxx if gxx else 0.0
    ky = float(np.dot(gy.ravel(), sy.ravel())) / gyy if gyy else 0.0
    k0 = (kx + ky) / 2 if kx * ky > 0 else (kx if abs(kx) >= abs(ky) else ky)
    sign = -1.0 if k0 < 0 else 1.0
    k0 = abs(k0) or 1.0

    step = max(1, math.ceil(math.sqrt(h.size / _FIT_TEXELS)))
    sub = (slice(None, None, step), slice(None, None, step))
    ref64 = ref[sub].astype(np.float64)
    ref64 /= np.linalg.norm(ref64, axis=-1, keepdims=True)
    gx64, gy64 = gx[sub].astype(np.float64).ravel(), gy[sub].astype(np.float64).ravel()
    # n(k) = (k g, 1) / sqrt(k^2 |g|^2 + 1), so n(k) . r = (k <g, r_xy> + r_z) / |(k g, 1)|
    g_dot_r = gx64 * ref64[..., 0].ravel() + gy64 * ref64[..., 1].ravel()
    g_sq = gx64 * gx64 + gy64 * gy64
    r_z = ref64[..., 2].ravel()

    def error(log_k: float) -> float:
        k = sign * math.exp(log_k)
        cosine = (k * g_dot_r + r_z) / np.sqrt(k * k * g_sq + 1)
        return float(np.arccos(np.clip(cosine, -1, 1)).mean())

    best = _golden_minimum(error, math.log(k0 / 8), math.log(k0 * 8), tolerance=1e-3)
    strength = sign * math.exp(best)
    baked = height_to_normals(h, strength=strength, kernel=kernel, wrap=wrap, convention=convention)
    mean_error = float(np.degrees(angular_error(baked, ref)).mean())
    return StrengthFit(strength, mean_error, (kx, ky))


def _golden_minimum(f, lo: float, hi: float, *, tolerance: float) -> float:
    """The minimum of a unimodal ``f`` on ``[lo, hi]`` by golden-section search (Kiefer 1953)."""
    ratio = (math.sqrt(5) - 1) / 2
    a, b = lo, hi
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    fc, fd = f(c), f(d)
    while b - a > tolerance:
        if fc < fd:
            b, d, fd = d, c, fc
            c = b - ratio * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + ratio * (b - a)
            fd = f(d)
    return (a + b) / 2


def _size(shape) -> str:
    return f"{shape[1]}x{shape[0]}" if len(shape) >= 2 else str(shape)
