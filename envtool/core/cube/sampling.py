"""Point samplers: images looked up at continuous pixel coordinates or directions.

Pixel coordinates follow ``envtool.core.conventions``: pixel centres sit on
integers, ``x = u W - 1/2``, ``y = v H - 1/2``. Every sampler returns float32
``(..., C)`` for coordinate arrays of shape ``(...)``.

Filters
-------
``nearest``
    The pixel whose centre is nearest.
``bilinear``
    Tent reconstruction from the 2 x 2 nearest centres.
``bicubic``
    Keys cubic convolution with ``a = -1/2`` (Catmull-Rom) over 4 x 4 centres.
    It overshoots at hard edges: HDR values next to a bright sun may come out
    negative (they are passed through, not clamped).

Boundaries
----------
``clamp``
    Coordinates outside the image use the nearest edge pixel.
``latlong``
    Columns wrap (period ``W``) and a row beyond a pole continues on the other
    side of the pole: row ``-1 - k`` is row ``k`` turned by half a revolution
    (column ``+ W / 2``), so bilinear lookups near a pole are continuous.

Cube maps are sampled across face edges from a padded copy of the faces
(``pad_cube``). ``mode="gpu"`` fills the border as GPUs filter seamless cube
maps (Vulkan 1.3, section 16.5.4, cube map edge handling): a tap beyond a face
edge reads the adjacent face's edge texel, a tap beyond a corner the mean of
the three corner texels; lookups are then exactly continuous across every
edge, and ``envtool preview`` uses it. ``mode="geometric"`` (the default, for
conversions) fills the border with the neighbour's value where the extended
face plane really points, which is closer to smooth content near edges
(``tests/test_core_sampling.py`` measures both).
"""

from __future__ import annotations

import numpy as np

from envtool.core import conventions
from envtool.core._shared.arrays import FLOAT32_MAX, as_rows, gather_rows
from envtool.core._shared.parallel import sharing_threads

#: option names, checked at run time (the CLI passes plain strings)
Filter = str  # "nearest", "bilinear" or "bicubic"
Boundary = str  # "clamp" or "latlong"
Projection = str  # "latlong", "sphere" or "angular"

__all__ = [
    "FILTERS",
    "sample_pixels",
    "sample_projection",
    "sample_cube",
    "pad_cube",
    "projection_pixel_coordinates",
]

FILTERS: tuple[str, ...] = ("nearest", "bilinear", "bicubic")

#: points per inner chunk where several threads may share the lookups: bounds
#: the temporaries to a few MiB, and keeps each numpy operation long enough that
#: the threads do not queue for the GIL between operations
CHUNK = 1 << 16
#: points per inner chunk where one thread does them all (ENVTOOL_THREADS=1, as
#: in a batch's processes): the temporaries stay in the core's L2 cache
CHUNK_ONE_THREAD = 1 << 13


def _chunk() -> int:
    return CHUNK_ONE_THREAD if sharing_threads() == 1 else CHUNK


def _wrap_rows(yi: np.ndarray, xi: np.ndarray, height: int, width: int, boundary: str):
    """Fold integer tap coordinates into the image; returns flat indices."""
    if boundary == "latlong":
        # rows beyond a pole: -1 -> 0, -2 -> 1, H -> H-1, ... with a half turn
        beyond = (yi < 0) | (yi >= height)
        if beyond.any():
            yi = np.where(yi < 0, -1 - yi, np.where(yi >= height, 2 * height - 1 - yi, yi))
            xi = np.where(beyond, xi + width // 2, xi)
            yi = np.clip(yi, 0, height - 1)
        xi = np.mod(xi, width)
    else:
        yi = np.clip(yi, 0, height - 1)
        xi = np.clip(xi, 0, width - 1)
    return yi * width + xi


def _bilinear_taps(yi, xi, height, width, boundary):
    """Flat indices of the 2 x 2 taps whose top-left tap is ``(yi, xi)``.

    The common case (all four taps inside the image) costs three additions;
    only the few taps across the seam, a pole or an edge go through
    ``_wrap_rows``.
    """
    # a lat-long column outside the image is one of the special taps, wrapped
    # by _wrap_rows: no integer division for the common case
    # (as unsigned, a negative coordinate is beyond every bound: one test per axis)
    special = (xi.view(np.uintp) >= width - 1) | (yi.view(np.uintp) >= height - 1)
    i00 = yi * width + xi
    i01 = i00 + 1
    i10 = i00 + width
    i11 = i10 + 1
    if special.any():
        k = np.flatnonzero(special)
        ys, xs = yi[k], xi[k]
        i00[k] = _wrap_rows(ys, xs, height, width, boundary)
        i01[k] = _wrap_rows(ys, xs + 1, height, width, boundary)
        i10[k] = _wrap_rows(ys + 1, xs, height, width, boundary)
        i11[k] = _wrap_rows(ys + 1, xs + 1, height, width, boundary)
    return i00, i01, i10, i11


def _per_channel(weights: np.ndarray, channels: int) -> np.ndarray:
    """``(n,)`` weights as ``(n, channels)``, each repeated along its row.

    (``np.stack`` of the same array: a third faster than ``np.repeat`` for a
    chunk of 8192.)
    """
    return np.stack([weights] * channels, axis=1)


def _lerp(a, b, t, out=None):
    """``a + t (b - a)`` computed in ``b`` and written to ``out`` (or ``a``), returned.

    The bilinear lookups are three of these (each row's pair across, then the
    two rows down), in this order in every path, so that every path gives the
    same bits; a row is blended as soon as its two taps are gathered, while
    they are still in the cache.
    """
    b -= a
    b *= t
    return np.add(a, b, out=a if out is None else out)


def _catmull_rom(t: np.ndarray) -> tuple[np.ndarray, ...]:
    # Keys (1981) cubic convolution, a = -1/2, taps at offsets -1, 0, 1, 2.
    t2 = t * t
    t3 = t2 * t
    w0 = -0.5 * t3 + t2 - 0.5 * t
    w1 = 1.5 * t3 - 2.5 * t2 + 1.0
    w2 = -1.5 * t3 + 2.0 * t2 + 0.5 * t
    w3 = 0.5 * t3 - 0.5 * t2
    return w0, w1, w2, w3


def _sample_chunk(texels, height, width, x, y, filter, boundary, precision=np.float32):
    """Lookups at the points ``(x, y)`` of one chunk.

    ``texels`` is the image's ``(H W, C)`` pixels as
    :func:`envtool.core._shared.arrays.as_rows`. ``precision``: the type the
    taps are blended in (float64 where float32 overflowed, see ``sample_pixels``).
    """
    channels = texels.itemsize // 4

    def taps(index):
        return gather_rows(texels, index, (channels,)).astype(precision, copy=False)

    if filter == "nearest":
        xi = np.floor(x + 0.5).astype(np.intp)
        yi = np.floor(y + 0.5).astype(np.intp)
        return gather_rows(texels, _wrap_rows(yi, xi, height, width, boundary), (channels,))
    x0 = np.floor(x)
    y0 = np.floor(y)
    # the fractions repeated per channel: the lerps below then run over whole
    # contiguous blocks instead of broadcasting over rows of ``channels`` items
    fx = _per_channel((x - x0).astype(precision, copy=False), channels)
    fy = _per_channel((y - y0).astype(precision, copy=False), channels)
    xi = x0.astype(np.intp)
    yi = y0.astype(np.intp)
    if filter == "bilinear":
        i00, i01, i10, i11 = _bilinear_taps(yi, xi, height, width, boundary)
        top = _lerp(taps(i00), taps(i01), fx)
        return _lerp(top, _lerp(taps(i10), taps(i11), fx), fy)
    if filter == "bicubic":
        wx = _catmull_rom(fx)
        wy = _catmull_rom(fy)
        out = np.zeros((x.shape[0], channels), precision)
        for a in range(4):
            row = np.zeros_like(out)
            for b in range(4):
                idx = _wrap_rows(yi + (a - 1), xi + (b - 1), height, width, boundary)
                row += taps(idx) * wx[b]
            out += row * wy[a]
        return out
    from envtool.errors import ParameterError

    raise ParameterError(f"unknown filter {filter!r}; use one of {', '.join(FILTERS)}")


def sample_pixels(
    image: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    *,
    filter: Filter = "bilinear",
    boundary: Boundary = "clamp",
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Sample an image at continuous pixel coordinates.

    Parameters
    ----------
    image : ndarray, shape ``(H, W, C)``
        Converted to float32 (C-contiguous) if it is not.
    x, y : array_like, same shape ``(...)``
        Pixel coordinates, centres on integers (``x = u W - 1/2``).
    filter : {"nearest", "bilinear", "bicubic"}
    boundary : {"clamp", "latlong"}
        See the module docstring.
    out : ndarray, shape ``(..., C)``, float32, optional
        Written in place and returned.

    Returns
    -------
    ndarray, shape ``(..., C)``, float32
    """
    img = np.ascontiguousarray(image, dtype=np.float32)
    if img.ndim == 2:
        img = img[:, :, None]
    height, width, channels = img.shape
    texels = as_rows(img.reshape(height * width, channels))
    x = np.asarray(x)
    y = np.asarray(y)
    shape = np.broadcast_shapes(x.shape, y.shape)
    if out is None:
        out = np.empty(shape + (channels,), np.float32)
    x_rows = np.broadcast_to(x, shape)
    overflow = _Overflow()
    # a blend of finite texels near the float32 range (3e38 beside -3e38, say)
    # can overflow in float32: numpy reports it to ``overflow``, and that
    # chunk is blended again in float64 and saturated to the float32 range
    with np.errstate(over="call", invalid="call", call=overflow):
        if filter == "bilinear" and len(shape) == 2 and x_rows.strides[0] == 0:
            # every row looks up the same columns (a cube's side face in a lat-long map)
            if _bilinear_by_columns(texels, height, width, x_rows[0], y, boundary, out, overflow):
                return out
        xs = x_rows.reshape(-1)
        ys = np.broadcast_to(y, shape).reshape(-1)
        res = out.reshape(-1, channels)
        chunk = _chunk()
        for start in range(0, xs.shape[0], chunk):
            sl = slice(start, start + chunk)
            overflow.seen = False
            res[sl] = _sample_chunk(texels, height, width, xs[sl], ys[sl], filter, boundary)
            if overflow.seen:
                res[sl] = _exactly(texels, height, width, xs[sl], ys[sl], filter, boundary)
    return out


class _Overflow:
    """numpy's floating-point error callback: notes that an operation overflowed."""

    def __init__(self):
        self.seen = False

    def __call__(self, kind: str, flag: int) -> None:
        self.seen = True


def _exactly(texels, height, width, x, y, filter, boundary) -> np.ndarray:
    """The chunk's lookups blended in float64, saturated to the float32 range.

    A finite blend beyond float32 (bicubic overshoot next to 3e38) becomes
    +-3.4e38, as an exposure saturates; NaN and infinity from non-finite
    texels stay what they are.
    """
    with np.errstate(over="ignore", invalid="ignore"):
        exact = _sample_chunk(texels, height, width, x, y, filter, boundary, np.float64)
        saturated = np.clip(exact, -FLOAT32_MAX, FLOAT32_MAX)
        return np.where(np.isfinite(exact), saturated, exact).astype(np.float32)


def _bilinear_by_columns(texels, height, width, x, y, boundary, out, overflow) -> bool:
    """Bilinear lookups at ``(x[j], y[i, j])``: every row at the same columns.

    The column taps and fractions are worked out once for all rows, so a
    chunk costs its four gathers and lerps and little else; the lerps are those
    of :func:`_sample_chunk`, in the same order, so the values are the same to
    the bit. Returns False, having written nothing, where a tap row leaves a
    lat-long map across a pole (the general path turns those taps by half a
    revolution). A chunk of rows whose blend overflowed (``overflow.seen``)
    is done again by :func:`_exactly`.
    """
    rows, n = out.shape[:2]
    channels = texels.itemsize // 4
    y = np.broadcast_to(y, (rows, n))
    x0 = np.floor(x)
    fx = _per_channel((x - x0).astype(np.float32, copy=False), channels)
    xi = x0.astype(np.intp)
    if boundary == "latlong":
        lowest, highest = np.floor(y.min()), np.floor(y.max())
        if not (lowest >= 0 and highest <= height - 2):
            return False
        left, right = np.mod(xi, width), np.mod(xi + 1, width)
    else:
        left, right = np.clip(xi, 0, width - 1), np.clip(xi + 1, 0, width - 1)

    def tap(index):
        return gather_rows(texels, index, (channels,))

    step = max(1, _chunk() // n)
    for r0 in range(0, rows, step):
        overflow.seen = False
        block = y[r0 : r0 + step]
        y0 = np.floor(block)
        fy = _per_channel((block - y0).astype(np.float32, copy=False).reshape(-1), channels)
        fy = fy.reshape(*block.shape, channels)
        yi = y0.astype(np.intp)
        if boundary == "latlong":
            upper = yi * width
            lower = upper + width
        else:
            upper = np.clip(yi, 0, height - 1) * width
            lower = np.clip(yi + 1, 0, height - 1) * width
        top = _lerp(tap(upper + left), tap(upper + right), fx)
        _lerp(top, _lerp(tap(lower + left), tap(lower + right), fx), fy, out=out[r0 : r0 + step])
        if overflow.seen:
            xs = np.broadcast_to(x, block.shape).reshape(-1)
            exact = _exactly(texels, height, width, xs, block.reshape(-1), "bilinear", boundary)
            out[r0 : r0 + step] = exact.reshape(*block.shape, channels)
    return True


def projection_pixel_coordinates(
    shape: tuple[int, int],
    projection: Projection,
    dirs: np.ndarray,
    *,
    convention: str | conventions.LatLongConvention = conventions.DEFAULT_LATLONG_CONVENTION,
) -> tuple[np.ndarray, np.ndarray, Boundary]:
    """Pixel coordinates, in an image of ``shape = (H, W)``, of world directions.

    Returns
    -------
    x, y : ndarray, shape ``dirs.shape[:-1]``
    boundary : str
        The boundary rule to sample with (``latlong`` or ``clamp``).
    """
    height, width = shape
    if projection == "latlong":
        conv = conventions.get_latlong_convention(convention)
        u, v = conventions.directions_to_latlong(dirs, conv)
        if conv.edge_inclusive:
            return np.mod(u, 1.0) * (width - 1), v * (height - 1), "clamp"
        return u * width - 0.5, v * height - 0.5, "latlong"
    if projection == "sphere":
        u, v = conventions.directions_to_sphere(dirs)
    elif projection == "angular":
        u, v = conventions.directions_to_angular(dirs)
    else:
        from envtool.errors import ParameterError

        raise ParameterError(f"unknown projection {projection!r}; use latlong, sphere or angular")
    return u * width - 0.5, v * height - 0.5, "clamp"


def sample_projection(
    image: np.ndarray,
    projection: Projection,
    dirs: np.ndarray,
    *,
    filter: Filter = "bilinear",
    convention: str | conventions.LatLongConvention = conventions.DEFAULT_LATLONG_CONVENTION,
) -> np.ndarray:
    """Look up a lat-long, sphere or angular map in world directions.

    Parameters
    ----------
    image : ndarray, shape ``(H, W, C)``
    projection : {"latlong", "sphere", "angular"}
    dirs : ndarray, shape ``(..., 3)``
        Unit world directions.
    filter : {"nearest", "bilinear", "bicubic"}
    convention : str or LatLongConvention
        Lat-long convention (ignored for the other projections).

    Returns
    -------
    ndarray, shape ``(..., C)``, float32
    """
    dirs = np.asarray(dirs)
    channels = int(image.shape[-1]) if image.ndim == 3 else 1
    out = np.empty((*dirs.shape[:-1], channels), np.float32)
    flat_dirs = dirs.reshape(-1, 3)
    flat_out = out.reshape(-1, out.shape[-1])
    for start in range(0, flat_dirs.shape[0], CHUNK * 4):
        sl = slice(start, start + CHUNK * 4)
        x, y, boundary = projection_pixel_coordinates(
            image.shape[:2], projection, flat_dirs[sl], convention=convention
        )
        sample_pixels(image, x, y, filter=filter, boundary=boundary, out=flat_out[sl])
    return out


def pad_cube(faces: np.ndarray, pad: int = 1, *, mode: str = "geometric") -> np.ndarray:
    """Faces with a border of ``pad`` texels taken from their neighbours.

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``
    pad : int
        Border width in texels (1 for bilinear, 2 for bicubic).
    mode : {"geometric", "gpu"}
        ``geometric``: a border texel holds the bilinear value of the adjacent
        face at the direction of the border texel's centre on the extended face
        plane (accurate to second order; for conversions). ``gpu``: it holds
        the adjacent face's nearest texel, and each corner of a 1-texel border
        the mean of the three texels meeting at that cube corner, as GPUs
        filter seamless cube maps (for previews that must look like an engine).

    Returns
    -------
    ndarray, shape ``(6, N + 2 pad, N + 2 pad, C)``, float32
    """
    faces = np.asarray(faces, dtype=np.float32)
    n = faces.shape[1]
    m = n + 2 * pad
    padded = np.empty((6, m, m, faces.shape[3]), np.float32)
    padded[:, pad : pad + n, pad : pad + n] = faces
    c = (np.arange(m, dtype=np.float64) - pad + 0.5) * (2.0 / n) - 1.0
    tc, sc = np.meshgrid(c, c, indexing="ij")
    border = np.ones((m, m), bool)
    border[pad : pad + n, pad : pad + n] = False
    for f in range(6):
        major, s_axis, t_axis = conventions.FACE_AXES[f]
        d = major + sc[border][:, None] * s_axis + tc[border][:, None] * t_axis
        g, s, t = conventions.directions_to_cube(d)
        g = g.astype(np.intp)
        if mode == "gpu":
            j = np.clip(np.floor(s * n).astype(np.intp), 0, n - 1)
            i = np.clip(np.floor(t * n).astype(np.intp), 0, n - 1)
            padded[f][border] = faces[g, i, j]
        else:
            # bilinear inside face g, clamped to it: x, y in face g's pixel coordinates
            x = np.clip(s * n - 0.5, 0, n - 1)
            y = np.clip(t * n - 0.5, 0, n - 1) + g * n
            stack = faces.reshape(6 * n, n, faces.shape[3])
            padded[f][border] = sample_pixels(stack, x, y, filter="bilinear", boundary="clamp")
    if mode == "gpu" and pad >= 1:
        lo, hi = pad - 1, pad + n
        for ci, cj, di, dj in ((lo, lo, 1, 1), (lo, hi, 1, -1), (hi, lo, -1, 1), (hi, hi, -1, -1)):
            padded[:, ci, cj] = (
                padded[:, ci + di, cj + dj] + padded[:, ci + di, cj] + padded[:, ci, cj + dj]
            ) / 3.0
    return padded


def sample_cube(
    faces: np.ndarray,
    dirs: np.ndarray,
    *,
    filter: Filter = "bilinear",
    padded: np.ndarray | None = None,
) -> np.ndarray:
    """Look up a cube map in world directions, seamlessly across face edges.

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``
        Faces in ``conventions.FACE_TOKENS`` order.
    dirs : ndarray, shape ``(..., 3)``
        Directions (need not be unit).
    filter : {"nearest", "bilinear", "bicubic"}
    padded : ndarray, optional
        ``pad_cube(faces, 2)`` computed once by the caller, for repeated lookups
        (``pad_cube(faces, 2, mode="gpu")`` to filter exactly as GPUs do).

    Returns
    -------
    ndarray, shape ``(..., C)``, float32
    """
    faces = np.asarray(faces)
    n = faces.shape[1]
    pad = 2
    if padded is None:
        padded = pad_cube(faces, pad)
    m = padded.shape[1]
    # all six padded faces stacked vertically into one image: face f occupies rows f*m..
    stack = padded.reshape(6 * m, m, padded.shape[3])
    dirs = np.asarray(dirs)
    out = np.empty((*dirs.shape[:-1], int(padded.shape[-1])), np.float32)
    flat_dirs = dirs.reshape(-1, 3)
    flat_out = out.reshape(-1, out.shape[-1])
    for start in range(0, flat_dirs.shape[0], CHUNK * 4):
        sl = slice(start, start + CHUNK * 4)
        face, s, t = conventions.directions_to_cube(flat_dirs[sl])
        x = s * n - 0.5 + pad
        # rows of the stacked image; clamping inside the padded face keeps taps on it
        y = t * n - 0.5 + pad
        y = y + face.astype(np.float64) * m
        sample_pixels(stack, x, y, filter=filter, boundary="clamp", out=flat_out[sl])
    return out
