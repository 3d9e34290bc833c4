"""Tangent-space normal maps from height maps.

Everything here is pure numpy: an ndarray of heights in, an ndarray of unit
normals out. Reading and writing files is the business of ``envtool.io``; the
command ``envtool bake-normals`` (``envtool.pipelines.bake_normals``) reads,
calls :func:`height_to_normals` and writes. Beside it: ``edges`` (wrap modes),
``prefilter`` (the Gaussian against terracing), ``encoding`` (colours, the
green sign, two-channel maps) and ``strength`` (physical units, terraces,
fitting a strength to a reference map).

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
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Literal

import numpy as np

from envtool.core import conventions
from envtool.core._shared.arrays import count_nonfinite, fix_nonfinite
from envtool.core.normals.edges import (
    CHUNK_ELEMENTS,
    DEFAULT_WRAP,
    WRAP_MODES,
    WrapMode,
    as_height,
    check_wrap,
    padded_rows,
)

# the encoding and the prefilter are used with the baking so often that they
# are importable from here too
from envtool.core.normals.encoding import angular_error, decode_normals, encode_normals
from envtool.core.normals.prefilter import gaussian_prefilter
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
    "height_to_normal_rows",
    "encode_normals",
    "decode_normals",
    "gaussian_prefilter",
    "count_nonfinite",
    "fix_nonfinite",
    "angular_error",
]

KernelName = Literal["central", "sobel", "scharr", "prewitt"]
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
#: Sign of the stored y component relative to the "y up" normal.
NORMAL_MAP_CONVENTIONS = conventions.NORMAL_MAP_CONVENTIONS  # written once, in conventions
DEFAULT_KERNEL: KernelName = "central"
DEFAULT_CONVENTION: NormalMapConvention = conventions.DEFAULT_NORMAL_MAP_CONVENTION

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
    plan = _plan(height, strength, kernel, wrap, convention)
    H, W = plan.h.shape
    out = _empty_output((H, W, 3), plan.h.dtype)
    if plan.flat:
        out[..., :2] = 0
        out[..., 2] = 1
        return out
    for _ in _normal_blocks(plan, out=out):
        pass
    return out


def height_to_normal_rows(
    height,
    *,
    strength=1.0,
    kernel: KernelName = DEFAULT_KERNEL,
    wrap: WrapMode = DEFAULT_WRAP,
    convention: NormalMapConvention = DEFAULT_CONVENTION,
) -> Iterator[tuple[int, np.ndarray]]:
    """:func:`height_to_normals` block of rows by block of rows, for streaming writers.

    Parameters
    ----------
    height, strength, kernel, wrap, convention
        As in :func:`height_to_normals` (checked before the first block).

    Yields
    ------
    (row, block) : (int, ndarray of shape ``(rows, W, 3)``)
        The normals of rows ``row .. row + rows`` (about half a million texels a
        block), bit for bit those of :func:`height_to_normals`. The block is a
        buffer reused for the next one: copy it to keep it.
    """
    plan = _plan(height, strength, kernel, wrap, convention)
    H, W = plan.h.shape
    if plan.flat:
        rows = max(1, min(H, CHUNK_ELEMENTS // max(W, 1)))
        block = np.zeros((rows, W, 3), dtype=plan.h.dtype)
        block[..., 2] = 1
        for r0 in range(0, H, rows):
            yield r0, block[: min(H, r0 + rows) - r0]
        return
    yield from _normal_blocks(plan)


@dataclass(frozen=True)
class _Plan:
    """Everything :func:`_normal_blocks` needs, checked and scaled once."""

    h: np.ndarray
    flat: bool
    kern: Kernel | None = None
    wrap: str = DEFAULT_WRAP
    cx: float = 0.0
    cy: float = 0.0
    cz: float = 1.0
    robust: bool = False


def _plan(height, strength, kernel, wrap, convention) -> _Plan:
    kern = _kernel(kernel)
    wrap = check_wrap(wrap)
    ysign = _convention_sign(convention)
    kx, ky = _strengths(strength)
    h = as_height(height)
    bad = count_nonfinite(h)
    if bad:
        raise InvalidInputError(
            f"the height map has {bad} NaN or infinite value{'s' if bad != 1 else ''} "
            f"(of {h.size}); fix them first (envtool bake-normals --fix-nonfinite)"
        )
    dtype = h.dtype
    big = max(abs(kx), abs(ky))
    if big == 0:
        return _Plan(h, True)
    hmax = max(float(h.max()), -float(h.min()))  # no full-size |h| temporary
    if hmax == 0:
        return _Plan(h, True)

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
    return _Plan(hs, False, kern, wrap, dtype.type(cx), dtype.type(cy), cz, not fast)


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


def _normal_blocks(plan: _Plan, *, out: np.ndarray | None = None):
    """Normals chunk of rows by chunk (every texel gets the same arithmetic).

    With ``out`` the blocks are written into it; without, into one reused buffer.
    """
    h, kern, wrap, cx, cy, cz, robust = (
        plan.h,
        plan.kern,
        plan.wrap,
        plan.cx,
        plan.cy,
        plan.cz,
        plan.robust,
    )
    assert kern is not None  # a flat plan has no blocks to compute
    H, W = h.shape
    dtype = h.dtype
    rows = max(1, min(H, CHUNK_ELEMENTS // max(W, 1)))
    starts = range(0, H, rows)
    pad = np.empty((rows + 2, W + 2), dtype=dtype)
    gx = np.empty((rows, W), dtype=dtype)
    gy = np.empty((rows, W), dtype=dtype)
    tmp = np.empty((rows, W), dtype=dtype)
    tmp2 = np.empty((rows, W), dtype=dtype) if kern.side else None
    buffer = np.empty((rows, W, 3), dtype=dtype) if out is None else None
    w0 = dtype.type(kern.side)
    w1 = dtype.type(kern.centre)
    for r0 in starts:
        r1 = min(H, r0 + rows)
        n = r1 - r0
        P = padded_rows(h, r0, r1, wrap, 1, pad[: n + 2])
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
        o = out[r0:r1] if buffer is None else buffer[:n]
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
        yield r0, o
