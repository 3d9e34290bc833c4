"""Tangent-space normal maps from height maps.

Everything here is pure numpy: an ndarray of heights in, an ndarray of unit
normals out. Reading and writing files is the business of ``envtool.io``; the
command ``envtool bake-normals`` (``envtool.cli.bake_normals``) is a thin layer
over :func:`height_to_normals`.

Convention
----------
Texel ``(row i, column j)`` of the height map ``h`` is the height at pixel
coordinates ``x = j`` (to the right, along columns) and ``y = -i``: **y points up
the image, towards row 0**, as in ``envtool.core.conventions`` (v grows down, so
y = -v). One texel is one unit of ``x`` and ``y``. The surface ``z = k h(x, y)``
has the unnormalised normal ``(-kx dh/dx, -ky dh/dy, 1)``; the OpenGL convention
(glTF, Blender, Unity) stores it as is, the DirectX convention (Unreal, 3ds Max,
Substance) negates its y ("green down"). Encoded maps store ``(n + 1) / 2``.
"""

from __future__ import annotations

import math
import mmap
from dataclasses import dataclass
from typing import Literal, cast

import numpy as np

from envtool.core import conventions
from envtool.core._shared.arrays import count_nonfinite, fix_nonfinite
from envtool.errors import InvalidInputError, ParameterError

__all__ = [
    "KERNELS",
    "WRAP_MODES",
    "NORMAL_MAP_CONVENTIONS",
    "DEFAULT_KERNEL",
    "DEFAULT_WRAP",
    "DEFAULT_CONVENTION",
    "Kernel",
    "height_to_normals",
    "encode_normals",
    "decode_normals",
    "gaussian_prefilter",
    "strength_from_physical",
    "count_nonfinite",
    "fix_nonfinite",
    "quantisation_step_tilt",
    "kernel_frequency_response",
    "angular_error",
]

KernelName = Literal["central", "sobel", "scharr", "prewitt"]
WrapMode = Literal["repeat", "clamp", "mirror"]
NormalMapConvention = Literal["opengl", "directx"]


@dataclass(frozen=True)
class Kernel:
    """A separable 3x3 derivative kernel: a central difference times a smoothing.

    The x derivative is ``D_x = (1 / (2 s)) [w0, w1, w0]^T (x) [-1, 0, 1]``, with
    ``s = 2 w0 + w1`` so that ``D_x`` of the ramp ``h = x`` is exactly 1 (unit ramp
    response); ``D_y`` is its transpose.

    Attributes
    ----------
    name : str
    side : float
        ``w0``, the weight of the rows above and below (0 for ``central``).
    centre : float
        ``w1``, the weight of the row through the texel.
    divisor : float
        ``2 (2 w0 + w1)``: the classic normalisation (8 for Sobel, 32 for Scharr).
    """

    name: str
    side: float
    centre: float

    @property
    def divisor(self) -> float:
        return 2.0 * (2.0 * self.side + self.centre)


#: The four kernels, normalised to unit response on a ramp.
KERNELS: dict[str, Kernel] = {
    "central": Kernel("central", 0.0, 1.0),  # [-1, 0, 1] / 2
    "sobel": Kernel("sobel", 1.0, 2.0),  # / 8
    "scharr": Kernel("scharr", 3.0, 10.0),  # / 32
    "prewitt": Kernel("prewitt", 1.0, 1.0),  # / 6
}
WRAP_MODES: tuple[str, ...] = ("repeat", "clamp", "mirror")
#: Sign of the stored y component relative to the "y up" normal.
NORMAL_MAP_CONVENTIONS = conventions.NORMAL_MAP_CONVENTIONS  # written once, in conventions
DEFAULT_KERNEL: KernelName = "central"
DEFAULT_WRAP: WrapMode = "repeat"
DEFAULT_CONVENTION: NormalMapConvention = conventions.DEFAULT_NORMAL_MAP_CONVENTION

#: Rows per chunk: temporaries stay ~a few MB whatever the image size.
_CHUNK_ELEMENTS = 1 << 19
_HUGE_PAGE_MIN_BYTES = 1 << 24
# Beyond these the plain formula could overflow or underflow in float32.
_FAST_MAX_STRENGTH = 2.0**50
_FAST_MAX_PRODUCT = 2.0**60
_FAST_MAX_HEIGHT = 2.0**100


# ------------------------------------------------------------------ validation


def _kernel(kernel: str) -> Kernel:
    try:
        return KERNELS[kernel]
    except (KeyError, TypeError):
        raise ParameterError(
            f"unknown kernel {kernel!r}; use one of {', '.join(KERNELS)}"
        ) from None


def _wrap(wrap: str) -> WrapMode:
    if wrap not in WRAP_MODES:
        raise ParameterError(f"unknown wrap mode {wrap!r}; use one of {', '.join(WRAP_MODES)}")
    return cast(WrapMode, wrap)


def _convention_sign(convention: str) -> float:
    try:
        return NORMAL_MAP_CONVENTIONS[convention]
    except (KeyError, TypeError):
        raise ParameterError(
            f"unknown normal-map convention {convention!r}; use one of "
            f"{', '.join(NORMAL_MAP_CONVENTIONS)}"
        ) from None


def _strengths(strength) -> tuple[float, float]:
    s = np.asarray(strength, dtype=np.float64)
    if s.shape == ():
        kx = ky = float(s)
    elif s.shape == (2,):
        kx, ky = float(s[0]), float(s[1])
    else:
        raise ParameterError(f"strength must be a number or a pair (kx, ky), got {strength!r}")
    if math.isnan(kx) or math.isnan(ky):
        raise ParameterError(f"strength must not be NaN, got {strength!r}")
    return kx, ky


def _as_height(height) -> np.ndarray:
    h = np.asarray(height)
    if h.ndim == 3 and h.shape[2] == 1:
        h = h[:, :, 0]
    if h.ndim != 2:
        raise InvalidInputError(
            f"a height map must be a 2-D array (H, W) or (H, W, 1), got shape {h.shape}"
        )
    if h.shape[0] < 1 or h.shape[1] < 1:
        raise InvalidInputError(f"the height map is empty (shape {h.shape})")
    if h.dtype != np.float64:
        if not (np.issubdtype(h.dtype, np.number) or h.dtype == np.bool_):
            raise InvalidInputError(f"heights must be numbers, got dtype {h.dtype}")
        if h.dtype != np.float32:
            h = h.astype(np.float32)
    return h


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


# --------------------------------------------------------------------- indices


def _wrap_indices(idx: np.ndarray, n: int, wrap: str) -> np.ndarray:
    """Map integer indices (possibly outside ``[0, n)``) into ``[0, n)``."""
    if wrap == "repeat":
        return np.mod(idx, n)
    if wrap == "clamp":
        return np.clip(idx, 0, n - 1)
    # mirror: whole-sample symmetric (-1 -> 1), period 2 (n - 1)
    if n == 1:
        return np.zeros_like(idx)
    period = 2 * (n - 1)
    m = np.mod(idx, period)
    return np.where(m >= n, period - m, m)


def _padded_rows(h: np.ndarray, r0: int, r1: int, wrap: str, pad: int, out: np.ndarray):
    """Rows ``r0 - pad .. r1 + pad`` of ``h`` with ``pad`` columns each side."""
    H, W = h.shape
    rows = _wrap_indices(np.arange(r0 - pad, r1 + pad), H, wrap)
    cols = _wrap_indices(np.concatenate([np.arange(-pad, 0), np.arange(W, W + pad)]), W, wrap)
    inner = r0 - pad >= 0 and r1 + pad <= H
    if inner:
        out[:, pad : pad + W] = h[r0 - pad : r1 + pad]
    else:
        np.take(h, rows, axis=0, out=out[:, pad : pad + W])
    if pad:
        sub = h[np.ix_(rows, cols)]
        out[:, :pad] = sub[:, :pad]
        out[:, pad + W :] = sub[:, pad:]
    return out


# --------------------------------------------------------------------- normals


def height_to_normals(
    height,
    *,
    strength=1.0,
    kernel: KernelName = DEFAULT_KERNEL,
    wrap: WrapMode = DEFAULT_WRAP,
    convention: NormalMapConvention = DEFAULT_CONVENTION,
) -> np.ndarray:
    """Unit tangent-space normals of a height map.

    Parameters
    ----------
    height : array_like, shape ``(H, W)`` or ``(H, W, 1)``
        Heights in any unit (1.0 over one texel is a 45 degree slope at strength
        1). float64 input is computed in float64, anything else in float32.
        Must be finite (see :func:`fix_nonfinite`).
    strength : float or (float, float), keyword-only
        ``k`` or ``(kx, ky)``: the height is scaled by ``kx`` for x slopes and ``ky``
        for y slopes (physical units: :func:`strength_from_physical`). May be
        huge or infinite (the limit, a vertical wall, is returned) or negative
        (the same as inverting the height).
    kernel : {"central", "sobel", "scharr", "prewitt"}, keyword-only
        Derivative kernel, each with unit ramp response (see :data:`KERNELS`).
    wrap : {"repeat", "clamp", "mirror"}, keyword-only
        What lies beyond the edges: the map tiled (default, exactly
        translation-equivariant), the edge texel repeated, or the map reflected
        about its edge texels (``h[-1] = h[1]``).
    convention : {"opengl", "directx"}, keyword-only
        OpenGL stores y up the image (green up); DirectX stores its negation.

    Returns
    -------
    ndarray, shape ``(H, W, 3)``, float32 (float64 for float64 input)
        Unit normals ``(nx, ny, nz)``, all finite, ``nz >= 0``, C-contiguous.

    Raises
    ------
    InvalidInputError
        The heights are not a 2-D array or hold NaN or infinite values.
    ParameterError
        Unknown kernel, wrap mode or convention, or a NaN strength.

    Notes
    -----
    With ``x`` to the right (columns) and ``y`` up the image (towards row 0)::

        n = normalize(-kx dh/dx, -ky dh/dy, 1)          (OpenGL)
        n = normalize(-kx dh/dx, +ky dh/dy, 1)          (DirectX)

    where, for a kernel with side weight ``w0`` and centre weight ``w1``
    (``s = 2 w0 + w1``) and ``h[i, j]`` the height at row ``i``, column ``j``::

        dh/dx = sum_{d=-1..1} w_d (h[i+d, j+1] - h[i+d, j-1]) / (2 s)
        dh/dy = sum_{d=-1..1} w_d (h[i-1, j+d] - h[i+1, j+d]) / (2 s)

    Both are exact for any quadratic height, so ramps and paraboloids give exact
    normals. The normalisation is done as ``v / max(|v|)`` first, then
    ``v / |v|`` when the strength or the heights are extreme, so no component
    overflows and no vector is zero: the limit of an infinite strength is
    ``normalize(-dh/dx, -dh/dy, 0)``, or ``(0, 0, 1)`` where the map is flat.

    The work is done in row chunks of about half a million texels, so the only
    full-size array is the result; a large result is allocated with huge pages
    where the system offers them (its ``base`` is then an anonymous ``mmap``).

    References
    ----------
    .. [1] I. Sobel, G. Feldman, "A 3x3 isotropic gradient operator for image
       processing", 1968.
    .. [2] H. Scharr, "Optimal operators in digital image processing", PhD thesis,
       Heidelberg, 2000.
    """
    kern = _kernel(kernel)
    wrap = _wrap(wrap)
    ysign = _convention_sign(convention)
    kx, ky = _strengths(strength)
    h = _as_height(height)
    bad = count_nonfinite(h)
    if bad:
        raise InvalidInputError(
            f"the height map has {bad} NaN or infinite value{'s' if bad != 1 else ''} "
            f"(of {h.size}); fix them first (envtool bake-normals --fix-nonfinite)"
        )
    dtype = h.dtype
    H, W = h.shape
    out = _empty_output((H, W, 3), dtype)

    big = max(abs(kx), abs(ky))
    if big == 0:
        out[..., :2] = 0
        out[..., 2] = 1
        return out
    hmax = max(float(h.max()), -float(h.min()))  # no full-size |h| temporary
    if hmax == 0:
        out[..., :2] = 0
        out[..., 2] = 1
        return out

    fast = (
        big <= _FAST_MAX_STRENGTH and big * hmax <= _FAST_MAX_PRODUCT and hmax <= _FAST_MAX_HEIGHT
    )
    if fast:
        # n ∝ (cx Dx, cy Dy, 1) with Dx, Dy the raw (unnormalised) kernel sums.
        cx = -kx / kern.divisor
        cy = ysign * ky / kern.divisor  # Dy is taken along rows (down): dh/dy = -Drow
        cz = 1.0
        hs = h
    else:
        # Scale the heights by a power of two (exact) so that |h| <= 1, and the
        # strengths by their maximum, so every component is <= 1 in magnitude.
        e = math.frexp(hmax)[1]
        hs = np.ldexp(h, -e).astype(dtype, copy=False)

        def ratio(k):
            if math.isinf(big):
                return math.copysign(1.0, k) if math.isinf(k) else 0.0
            return k / big

        cx = -ratio(kx) / kern.divisor
        cy = ysign * ratio(ky) / kern.divisor
        # the z component: 1 / (big 2^e), in the same units
        cz = 0.0 if math.isinf(big) else math.ldexp(1.0 / big, -e)
        if cz < np.finfo(dtype).tiny:
            cz = 0.0
    _normals_chunked(hs, out, kern, wrap, dtype.type(cx), dtype.type(cy), cz, robust=not fast)
    return out


def _empty_output(shape, dtype) -> np.ndarray:
    """``np.empty`` that asks the kernel for huge pages when the array is large.

    First-touching a fresh 200 MB array page by page costs more than computing
    the normals on some machines (one page fault per 4 KiB); with transparent
    huge pages in ``madvise`` mode, anonymous memory advised ``MADV_HUGEPAGE``
    faults in 2 MiB at a time. Falls back to ``np.empty`` where that is
    unavailable. The array owns its memory through its ``base`` (an anonymous
    ``mmap``), which is freed with the array.
    """
    dtype = np.dtype(dtype)
    nbytes = int(np.prod(shape)) * dtype.itemsize
    advice = getattr(mmap, "MADV_HUGEPAGE", None)
    if nbytes < _HUGE_PAGE_MIN_BYTES or advice is None:
        return np.empty(shape, dtype=dtype)
    try:
        memory = mmap.mmap(-1, nbytes)
        memory.madvise(advice)
    except (OSError, ValueError):
        return np.empty(shape, dtype=dtype)
    return np.frombuffer(memory, dtype=dtype).reshape(shape)


def _normals_chunked(h, out, kern: Kernel, wrap: str, cx, cy, cz: float, *, robust: bool):
    """Fill ``out`` chunk of rows by chunk; every texel gets the same arithmetic."""
    H, W = h.shape
    dtype = h.dtype
    rows = max(1, min(H, _CHUNK_ELEMENTS // max(W, 1)))
    starts = range(0, H, rows)
    pad = np.empty((rows + 2, W + 2), dtype=dtype)
    gx = np.empty((rows, W), dtype=dtype)
    gy = np.empty((rows, W), dtype=dtype)
    tmp = np.empty((rows, W), dtype=dtype)
    tmp2 = np.empty((rows, W), dtype=dtype) if kern.side else None
    w0 = dtype.type(kern.side)
    w1 = dtype.type(kern.centre)
    for r0 in starts:
        r1 = min(H, r0 + rows)
        n = r1 - r0
        P = _padded_rows(h, r0, r1, wrap, 1, pad[: n + 2])
        X, Y, T = gx[:n], gy[:n], tmp[:n]
        # x: difference along columns, smoothed across rows
        if kern.side:
            assert tmp2 is not None  # allocated whenever the kernel smooths
            T2 = tmp2[:n]
            np.subtract(P[1:-1, 2:], P[1:-1, :-2], out=X)
            if w1 != 1:
                X *= w1
            np.subtract(P[:-2, 2:], P[:-2, :-2], out=T)
            np.subtract(P[2:, 2:], P[2:, :-2], out=T2)
            T += T2
            if w0 != 1:
                T *= w0
            X += T
            # y: difference along rows (down), smoothed across columns
            np.subtract(P[2:, 1:-1], P[:-2, 1:-1], out=Y)
            if w1 != 1:
                Y *= w1
            np.subtract(P[2:, :-2], P[:-2, :-2], out=T)
            np.subtract(P[2:, 2:], P[:-2, 2:], out=T2)
            T += T2
            if w0 != 1:
                T *= w0
            Y += T
        else:
            np.subtract(P[1:-1, 2:], P[1:-1, :-2], out=X)
            np.subtract(P[2:, 1:-1], P[:-2, 1:-1], out=Y)
        X *= cx
        Y *= cy
        o = out[r0:r1]
        if robust:
            # scale by the largest magnitude first so nothing under/overflows
            M = np.abs(X, out=T)
            np.maximum(M, np.abs(Y), out=M)
            if cz:
                np.maximum(M, dtype.type(cz), out=M)
            flat = M == 0
            M[flat] = 1
            np.divide(X, M, out=X)
            np.divide(Y, M, out=Y)
            Z = np.divide(dtype.type(cz), M)
            Z[flat] = 1
        else:
            Z = None
        # T = 1 / sqrt(X^2 + Y^2 + Z^2)
        np.multiply(X, X, out=T)
        if robust:
            T += Y * Y
            T += Z * Z
        else:
            T += np.square(Y, out=o[..., 2])  # o[..., 2] as scratch, overwritten below
            T += dtype.type(cz * cz)
        np.sqrt(T, out=T)
        np.divide(dtype.type(1), T, out=T)
        np.multiply(X, T, out=o[..., 0])
        np.multiply(Y, T, out=o[..., 1])
        if robust:
            np.multiply(Z, T, out=o[..., 2])
        else:
            if cz == 1:
                o[..., 2] = T
            else:
                np.multiply(T, dtype.type(cz), out=o[..., 2])


def encode_normals(normals, *, out=None) -> np.ndarray:
    """Encode unit normals as colours: ``(n + 1) / 2``.

    Parameters
    ----------
    normals : ndarray, shape ``(..., 3)``, float
        Unit normals in ``[-1, 1]``.
    out : ndarray, optional
        Where to write (may be ``normals`` itself, to encode in place).

    Returns
    -------
    ndarray, same shape and dtype, in ``[0, 1]``
        Linear data values, not colours: never sRGB-encode them.
    """
    n = np.asarray(normals)
    res = np.add(n, 1, out=out)
    res *= res.dtype.type(0.5)
    return res


def decode_normals(encoded) -> np.ndarray:
    """Decode ``[0, 1]`` colours into unit normals: ``normalize(2 c - 1)``.

    Parameters
    ----------
    encoded : array_like, shape ``(..., >=3)``, float in ``[0, 1]``
        Only the first three channels are used.

    Returns
    -------
    ndarray, shape ``(..., 3)``, float64
        Unit vectors; a zero vector (impossible from :func:`encode_normals`)
        decodes to ``(0, 0, 1)``.
    """
    c = np.asarray(encoded, dtype=np.float64)[..., :3]
    n = 2.0 * c - 1.0
    length = np.sqrt(np.sum(n * n, axis=-1, keepdims=True))
    zero = length[..., 0] == 0
    n = n / np.where(length == 0, 1.0, length)
    n[zero] = (0.0, 0.0, 1.0)
    return n


def angular_error(a, b) -> np.ndarray:
    """Angle between two fields of unit vectors, in radians.

    Parameters
    ----------
    a, b : array_like, shape ``(..., 3)``
        Unit vectors (float32 or float64).

    Returns
    -------
    ndarray, shape ``(...)``, float64, in ``[0, pi]``

    Notes
    -----
    ``atan2(|a x b|, a . b)``: accurate for tiny angles, unlike ``acos(a . b)``.
    """
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    cross = np.cross(a, b)
    return np.arctan2(np.sqrt(np.sum(cross * cross, axis=-1)), np.sum(a * b, axis=-1))


# ------------------------------------------------------------------ prefilter


def gaussian_prefilter(height, sigma: float, *, wrap: WrapMode = DEFAULT_WRAP) -> np.ndarray:
    """Blur heights with a Gaussian, in float, before differentiation.

    The cure for terracing: an 8-bit height map whose slope is under one step
    per texel is a staircase; its derivative is zero on the treads and a spike
    on the risers. A Gaussian of ``sigma`` of one or two texels spreads each
    riser over the tread before :func:`height_to_normals` differentiates.

    Parameters
    ----------
    height : array_like, shape ``(H, W)`` or ``(H, W, 1)``
        float64 stays float64, anything else is computed in float32.
    sigma : float
        Standard deviation in texels, ``>= 0`` (0 returns a float copy).
    wrap : {"repeat", "clamp", "mirror"}
        Edge handling, as in :func:`height_to_normals`.

    Returns
    -------
    ndarray, shape ``(H, W)``, float32 or float64

    Notes
    -----
    Separable: the taps ``exp(-d^2 / (2 sigma^2))`` for ``|d| <= ceil(4 sigma)``,
    normalised to sum 1 (so a constant stays exactly constant up to rounding
    and a ramp keeps its slope), applied along rows then along columns.
    """
    sigma = float(sigma)
    if not math.isfinite(sigma) or sigma < 0:
        raise ParameterError(f"prefilter sigma must be a finite number >= 0, got {sigma!r}")
    h = _as_height(height)
    wrap = _wrap(wrap)
    if sigma == 0:
        return np.array(h, copy=True)
    radius = max(1, int(math.ceil(4 * sigma)))
    d = np.arange(-radius, radius + 1, dtype=np.float64)
    taps = np.exp(-0.5 * (d / sigma) ** 2)
    taps /= taps.sum()
    taps = taps.astype(h.dtype)
    H, W = h.shape
    # along x (columns)
    cols = _wrap_indices(np.arange(-radius, W + radius), W, wrap)
    tmp = np.empty((H, W), dtype=h.dtype)
    rows_per = max(1, _CHUNK_ELEMENTS // (W + 2 * radius))
    for r0 in range(0, H, rows_per):
        r1 = min(H, r0 + rows_per)
        P = h[r0:r1][:, cols]
        acc = tmp[r0:r1]
        np.multiply(P[:, 0:W], taps[0], out=acc)
        for t in range(1, 2 * radius + 1):
            acc += taps[t] * P[:, t : t + W]
    # along y (rows)
    out = np.empty((H, W), dtype=h.dtype)
    rows_idx = _wrap_indices(np.arange(-radius, H + radius), H, wrap)
    rows_per = max(1, _CHUNK_ELEMENTS // W)
    for r0 in range(0, H, rows_per):
        r1 = min(H, r0 + rows_per)
        acc = out[r0:r1]
        np.multiply(tmp[rows_idx[r0:r1]], taps[0], out=acc)
        for t in range(1, 2 * radius + 1):
            acc += taps[t] * tmp[rows_idx[r0 + t : r1 + t]]
    return out
