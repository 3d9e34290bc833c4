"""Exact area (box) resampling of a lat-long map onto cube faces.

A lat-long pixel is a box of constant radiance over its patch of sphere; a cube
texel's value is the mean of that piecewise-constant function over the texel's
footprint, weighted by solid angle::

    texel = (sum_p  v_p  Omega(p  intersect  texel)) / Omega(texel)

Instead of sampling the footprint, envtool integrates it along source columns:

* In the lat-long map a column is a strip of constant longitude whose mass
  above a latitude is a cumulative sum, exact in ``sin(latitude)`` (solid angle
  is ``dlon d(sin lat)``).
* On a side face (+X -X +Z -Z) the left and right edges of a texel column are
  meridians, so a texel is a strip of a few source columns between two curves
  of latitude: two cumulative-sum lookups per source column.
* On a polar face (+Y -Y) meridians are rays from the face centre; each source
  column (split into sub-wedges when texels are narrow) is walked along its ray
  through the texel grid (ray-box slabs) and each segment takes the column's
  mass between the segment's latitudes.

Every source column's mass is split among the texels without gap or overlap,
so the total ``sum texel Omega`` equals the source's ``sum pixel Omega`` up to
the midpoint rule across a column's width, and a constant map is reproduced
exactly. The work is proportional to the number of (texel, source column)
crossings, about ``6 N^2 (r + 2)``, not to the number of source pixels.
"""

from __future__ import annotations

import math

import numpy as np

from envtool.core import conventions
from envtool.core._shared import parallel

__all__ = ["latlong_to_cube_area"]

#: lookups per inner block (bounds the float64 temporaries to a few tens of MB)
_BLOCK = 1 << 19


def _row_edges_v(height: int, inclusive: bool) -> np.ndarray:
    if inclusive:
        if height == 1:
            return np.array([0.0, 1.0])
        inner = (np.arange(height - 1) + 0.5) / (height - 1)
        return np.concatenate([[0.0], inner, [1.0]])
    return np.arange(height + 1, dtype=np.float64) / height


def _column_bounds_u(width: int, inclusive: bool) -> tuple[np.ndarray, np.ndarray]:
    if inclusive and width > 1:
        c = np.arange(width, dtype=np.float64)
        lo = np.clip((c - 0.5) / (width - 1), 0, 1)
        hi = np.clip((c + 0.5) / (width - 1), 0, 1)
        return lo, hi
    c = np.arange(width, dtype=np.float64)
    return c / width, (c + 1) / width


class _ColumnIntegral:
    """Mass of source column ``j`` north of ``sin(latitude) = s``, per unit longitude.

    ``F_j(s) = P[i, j] + (s_top[i] - s) v[i, j]`` where row ``i`` holds ``s``,
    ``s_top[i]`` is the sine of its northern edge and ``P`` the cumulative mass
    of the rows above it.

    ``P`` is kept in two levels so that it costs one float32 image instead of a
    float64 one: a float64 sum at the start of every block of ``BLOCK_ROWS`` rows
    plus a float32 running sum inside the block. A difference of two ``F`` thus
    loses at most float32 rounding of the mass of one block (relative 6e-8 of
    it), never of the whole column above.
    """

    BLOCK_ROWS = 8

    def __init__(self, image: np.ndarray, inclusive: bool):
        height, width, channels = image.shape
        self.height, self.width = height, width
        v_edges = _row_edges_v(height, inclusive)
        self.s_edges = np.cos(np.pi * v_edges)  # sin(lat), lat = (1/2 - v) pi; decreasing
        ds = self.s_edges[:-1] - self.s_edges[1:]
        self.values = image.reshape(height * width, channels)
        b = self.BLOCK_ROWS
        blocks = -(-height // b)
        coarse = np.zeros((blocks, width, channels))  # float64: mass above each block
        fine = np.empty((height, width, channels), np.float32)  # mass above, within the block
        row = np.empty((width, channels), np.float32)
        total = np.zeros((width, channels))
        for i in range(height):  # row by row: contiguous, unlike cumsum over axis 0
            if i % b == 0:
                coarse[i // b] = total
                fine[i] = 0.0
            else:
                np.add(fine[i - 1], row, out=fine[i])
            np.multiply(image[i], np.float32(ds[i]), out=row)
            total += row
        self.coarse = coarse.reshape(blocks * width, channels)
        self.fine = fine.reshape(height * width, channels)
        self.neg_s_edges = -self.s_edges  # increasing, for searchsorted
        self.uniform_rows = not inclusive

    def __call__(self, s: np.ndarray, column: np.ndarray) -> np.ndarray:
        """``F`` at ``s`` (any shape) in ``column`` (broadcastable): ``(..., C)``, float64."""
        if self.uniform_rows:
            # v = 1/2 - asin(s) / pi; rounding at a row edge is harmless: F is continuous
            v = 0.5 - np.arcsin(np.clip(s, -1.0, 1.0)) * (1 / np.pi)
            row = (v * self.height).astype(np.intp)
        else:
            row = np.searchsorted(self.neg_s_edges, -s, side="right") - 1
        np.clip(row, 0, self.height - 1, out=row)
        column = np.broadcast_to(column, row.shape).reshape(-1)
        row = row.reshape(-1)
        flat = row * self.width + column
        # take() releases the GIL; fancy indexing may not
        out = self.coarse.take((row // self.BLOCK_ROWS) * self.width + column, axis=0)
        out += self.fine.take(flat, axis=0)
        frac = (self.s_edges.take(row) - np.reshape(s, -1)).reshape(-1, 1)
        out += frac * self.values.take(flat, axis=0)
        return out.reshape(np.shape(s) + (out.shape[-1],))


def _side_face(
    integral: _ColumnIntegral,
    n: int,
    offset: float,
    col_lo: np.ndarray,
    col_hi: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Mass and solid angle of every texel of a side face (canonical frame).

    ``offset`` is the face's longitude offset in ``u`` (+Z 0, +X 1/4, -Z 1/2,
    -X -1/4); the face spans longitudes ``atan(sc)`` around it.
    """
    width = integral.width
    edges = np.linspace(-1.0, 1.0, n + 1)
    u_edges = np.arctan(edges) / (2 * np.pi) + 0.5 + offset  # texel-column edges, unwrapped
    span = int(np.ceil(np.diff(u_edges).max() * width)) + 3
    block = max(1, _BLOCK // (span * (n + 1)))
    masses, omegas = [], []
    for c0 in range(0, n, block):
        m, o = _side_columns(
            integral, edges, u_edges[c0 : c0 + block + 1], offset, span, col_lo, col_hi
        )
        masses.append(m)
        omegas.append(o)
    return np.concatenate(masses, axis=1), np.concatenate(omegas, axis=1)


def _side_columns(integral, edges, u_edges, offset, span, col_lo, col_hi):
    """``_side_face`` for the texel columns between ``u_edges``."""
    width = integral.width
    ua, ub = u_edges[:-1], u_edges[1:]
    # source columns in "extended" index J (J // width turns of the seam)
    turns_a = np.floor(ua)
    first = np.searchsorted(col_hi, ua - turns_a, side="right") + width * turns_a.astype(np.int64)
    first = first - 1
    J = first[:, None] + np.arange(span)[None, :]  # (n, span)
    j = np.mod(J, width)
    turn = np.floor_divide(J, width)
    lo = col_lo[j] + turn
    hi = col_hi[j] + turn
    a = np.maximum(lo, ua[:, None])
    b = np.minimum(hi, ub[:, None])
    overlap = np.clip(b - a, 0.0, None)  # in u; (n, span)
    u_mid = 0.5 * (a + b)
    sc_mid = np.tan(2 * np.pi * (u_mid - 0.5 - offset))
    # edge latitudes of every texel row at that longitude: sin(lat) = -tc / sqrt(1 + sc^2 + tc^2)
    tc = edges[None, None, :]
    s = -tc / np.sqrt(1.0 + sc_mid[..., None] ** 2 + tc * tc)  # (n, span, n + 1)
    f = integral(s, j[..., None])  # (n, span, n + 1, C)
    mass = (f[:, :, 1:] - f[:, :, :-1]) * overlap[..., None, None]  # (n cols, span, n rows, C)
    omega = (s[:, :, :-1] - s[:, :, 1:]) * overlap[..., None]
    mass = mass.sum(axis=1).transpose(1, 0, 2)  # (rows, cols, C)
    omega = omega.sum(axis=1).T
    return mass, omega


def _polar_face(
    integral: _ColumnIntegral,
    n: int,
    north: bool,
    col_lo: np.ndarray,
    col_hi: np.ndarray,
    rays_per_column: int,
) -> tuple[np.ndarray, np.ndarray]:
    """Mass and solid angle of every texel of +Y (``north``) or -Y."""
    width = integral.width
    channels = integral.values.shape[1]
    q = rays_per_column
    # sub-wedges of every column: centre longitude and width in u
    frac = (np.arange(q) + 0.5) / q
    u_mid = col_lo[:, None] + (col_hi - col_lo)[:, None] * frac[None, :]
    du = np.broadcast_to(((col_hi - col_lo) / q)[:, None], u_mid.shape)
    column = np.broadcast_to(np.arange(width)[:, None], u_mid.shape)
    u_mid, du, column = u_mid.reshape(-1), du.reshape(-1), column.reshape(-1)
    keep = du > 0
    u_mid, du, column = u_mid[keep], du[keep], column[keep]
    out_mass = np.zeros((channels, n * n))  # channel-major: each channel's sums contiguous
    out_omega = np.zeros(n * n)
    block = max(1, _BLOCK // (2 * n + 3))
    for r0 in range(0, u_mid.size, block):
        sl = slice(r0, r0 + block)
        _polar_rays(integral, n, north, u_mid[sl], du[sl], column[sl], out_mass, out_omega)
    return out_mass.T.reshape(n, n, channels), out_omega.reshape(n, n)


def _polar_rays(integral, n, north, u_mid, du, column, out_mass, out_omega):
    """Walk the rays of sub-wedges ``u_mid`` through the polar face; accumulate."""
    channels = out_mass.shape[0]
    phi = (u_mid - 0.5) * 2 * np.pi
    # +Y: (sc, tc) = t (sin phi, cos phi); -Y: (sc, tc) = t (sin phi, -cos phi); lat = +-atan(1/t)
    ds = np.sin(phi)
    dt = np.cos(phi) if north else -np.cos(phi)
    # a ray from the centre crosses only the grid lines on its own side: |edge| / |direction|
    edges = np.linspace(-1.0, 1.0, n + 1)
    edges = edges[edges > 1e-12]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_exit = 1.0 / np.maximum(np.abs(ds), np.abs(dt))
        ts = edges[None, :] / np.abs(ds)[:, None]
        tt = edges[None, :] / np.abs(dt)[:, None]
    cand = np.concatenate([np.zeros((ds.size, 1)), ts, tt, t_exit[:, None]], axis=1)
    cand = np.where(np.isfinite(cand) & (cand < t_exit[:, None]), cand, t_exit[:, None])
    cand.sort(axis=1)
    # F once per crossing: a segment's mass is the difference of F at its two ends
    sign = 1.0 if north else -1.0
    s_at = sign / np.sqrt(1.0 + cand * cand)  # sin(latitude) along each ray
    f = integral(s_at, column[:, None])  # (rays, crossings, C)
    t0, t1 = cand[:, :-1], cand[:, 1:]
    tm = 0.5 * (t0 + t1)
    jj = np.clip(np.floor((tm * ds[:, None] + 1) * 0.5 * n), 0, n - 1).astype(np.int64)
    ii = np.clip(np.floor((tm * dt[:, None] + 1) * 0.5 * n), 0, n - 1).astype(np.int64)
    # north: F grows along the ray (away from the pole); south: it shrinks
    m = (sign * du[:, None, None]) * (f[:, 1:] - f[:, :-1])
    omega = (sign * du[:, None]) * (s_at[:, :-1] - s_at[:, 1:])
    m = m.reshape(-1, channels)
    omega = omega.reshape(-1)
    texel = (ii * n + jj).reshape(-1)
    # a block of neighbouring rays touches one wedge of the face: count over the
    # span of texels it touches, not the whole face (same sums, in the same order)
    first, stop = int(texel.min()), int(texel.max()) + 1
    local = texel - first
    for c in range(channels):
        out_mass[c, first:stop] += np.bincount(local, weights=m[:, c], minlength=stop - first)
    out_omega[first:stop] += np.bincount(local, weights=omega.reshape(-1), minlength=stop - first)


def latlong_to_cube_area(
    image: np.ndarray,
    size: int,
    convention: conventions.LatLongConvention,
    *,
    canonical_to_world,
    progress=None,
) -> np.ndarray:
    """Exact box-filtered cube faces of a lat-long image.

    Parameters
    ----------
    image : ndarray, shape ``(H, W, C)``, float32
    size : int
        Face size ``N``.
    convention : LatLongConvention
        Its ``to_canonical`` must be a signed permutation.
    canonical_to_world : callable
        Maps the list of six canonical faces to the six world faces (the
        flips and transpositions of ``latlong_tables.face_in_canonical``).

    Returns
    -------
    ndarray, shape ``(6, N, N, C)``, float32
    """
    height, width, channels = image.shape
    n = size
    inclusive = convention.edge_inclusive
    integral = _ColumnIntegral(np.asarray(image, dtype=np.float32), inclusive)
    col_lo, col_hi = _column_bounds_u(width, inclusive)
    # polar texels near the face edge are ~1.4 / N wide in longitude: give
    # each at least two rays
    rays = max(1, int(math.ceil(2.0 * 2 * math.pi / width / (1.4 / n))))
    rays = min(rays, 64)
    canonical: list = [None] * 6

    def run_face(g: int) -> None:
        if g in (2, 3):
            mass, omega = _polar_face(integral, n, g == 2, col_lo, col_hi, rays)
        else:
            offset = {0: 0.25, 1: -0.25, 4: 0.0, 5: 0.5}[g]
            mass, omega = _side_face(integral, n, offset, col_lo, col_hi)
        with np.errstate(invalid="ignore", divide="ignore"):
            face = mass / omega[..., None]
        canonical[g] = face.astype(np.float32)

    # the polar faces are the longest tasks: start them first
    parallel.run_parallel(run_face, [(2,), (3,), (0,), (1,), (4,), (5,)], progress)
    return canonical_to_world(canonical)
