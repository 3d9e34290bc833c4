"""The polar faces (+Y -Y) of the exact area filter, walked along rays.

On a polar face meridians are rays from the face centre. Every source column
is split into sub-wedges (rays) and each ray is walked through the texel grid
(the slab crossings of Kay and Kajiya 1986); a segment between two grid
crossings takes the column's mass between the crossings' latitudes.

+Y and -Y are mirror images: in the face plane -Y's ray of longitude ``phi``
is +Y's with ``tc`` negated, at the opposite latitude. The crossings, their
latitudes (up to sign), the texels (rows mirrored) and the solid angles are
computed once, in +Y's frame, for both faces; only the column masses differ.

The face is also symmetric in ``sc``: the ray of the column at ``u`` and the
ray of the column at ``1 - u`` (the same index from the other end of the
list, in both lat-long conventions) are mirror images, so only the rays with
``sc >= 0`` are walked and their walks serve the opposite rays too.

The rays are split by quadrant of the face (signs of ``sc`` and ``tc``):
a quadrant's rays touch only that quadrant's texels (for an odd ``N`` also
the middle row and column, shared with the neighbours), so each quadrant is
accumulated in its own array, in ray order, and written out on its own (for an
odd ``N`` the four are first added in a fixed order). The result does not
depend on the number of threads.
"""

from __future__ import annotations

import numpy as np

from envtool.core.cube.area_columns import TABLE_VALUES, ColumnTable, RowEdges, Scratch

__all__ = ["PolarRays", "half_sums", "merge_quadrants", "write_polar"]

#: F lookups per block of rays (bounds every temporary to a few MB)
_LOOKUPS = 1 << 16


class PolarRays:
    """The sub-wedges of every source column, in increasing longitude."""

    def __init__(self, n: int, col_lo: np.ndarray, col_hi: np.ndarray, rays_per_column: int):
        q = rays_per_column
        width = col_lo.size
        frac = (np.arange(q) + 0.5) / q
        u_mid = col_lo[:, None] + (col_hi - col_lo)[:, None] * frac[None, :]
        du = np.broadcast_to(((col_hi - col_lo) / q)[:, None], u_mid.shape)
        column = np.broadcast_to(np.arange(width)[:, None], u_mid.shape)
        u_mid, du, column = u_mid.reshape(-1), du.reshape(-1), column.reshape(-1)
        keep = du > 0
        self.n = n
        self.du, self.column = du[keep], column[keep]
        # +Y: (sc, tc) = t (sin phi, cos phi); -Y: (sc, -tc); lat = +-atan(1/t)
        phi = (u_mid[keep] - 0.5) * 2 * np.pi
        self.ds, self.dt = np.sin(phi), np.cos(phi)

    def quadrant_box(self, quadrant: int) -> tuple[slice, slice]:
        """Rows and columns of +Y that the rays of ``quadrant`` can touch.

        Quadrant ``q``: ``tc < 0`` if ``q & 1``, ``sc < 0`` if ``q & 2``.
        """
        n = self.n
        upper = slice(0, (n + 1) // 2)  # the half of negative coordinate (and the middle)
        lower = slice(n // 2, n)
        return (upper if quadrant & 1 else lower), (upper if quadrant & 2 else lower)


def _walk(rays: PolarRays, sel: np.ndarray, n: int):
    """Crossings ``t`` (sorted, ``(rays, m)``) of the rays ``sel`` and their segments' texels."""
    ds, dt = rays.ds[sel], rays.dt[sel]
    # a ray from the centre crosses only the grid lines on its own side: |edge| / |direction|
    edges = np.linspace(-1.0, 1.0, n + 1)
    edges = edges[edges > 1e-12]
    with np.errstate(divide="ignore", invalid="ignore"):
        t_exit = 1.0 / np.maximum(np.abs(ds), np.abs(dt))
        ts = edges[None, :] / np.abs(ds)[:, None]
        tt = edges[None, :] / np.abs(dt)[:, None]
    cand = np.concatenate([np.zeros((ds.size, 1)), ts, tt, t_exit[:, None]], axis=1)
    inside = np.isfinite(cand) & (cand < t_exit[:, None])
    crossings = int(inside.sum(axis=1).max()) + 1  # with the exit
    cand = np.where(inside, cand, t_exit[:, None])
    cand.sort(axis=1)
    cand = cand[:, :crossings]  # the rest repeats t_exit: zero-length segments
    tm = 0.5 * (cand[:, :-1] + cand[:, 1:])
    jj = np.floor((tm * ds[:, None] + 1) * (0.5 * n)).astype(np.intp)
    ii = np.floor((tm * dt[:, None] + 1) * (0.5 * n)).astype(np.intp)
    return cand, ii, jj


def half_sums(image, rows: RowEdges, rays: PolarRays, lower: bool, scratch: Scratch) -> dict:
    """Sums of mass (+Y and -Y, in +Y's texel frame) and solid angle over two quadrants.

    The rays of the quadrant ``sc >= 0`` and ``tc >= 0`` (``tc < 0`` if
    ``lower``) are walked; their mirror images in ``sc`` (the rays of the
    opposite columns, ``u -> 1 - u``) reuse the walk for the quadrant on the
    other side. Returns ``{quadrant: (rows, columns, 2 C + 1) sums}``.
    """
    n = rays.n
    channels = image.shape[2]
    right, left = int(lower), int(lower) + 2
    box_rows, box_cols = rays.quadrant_box(right)
    i0, j0 = box_rows.start, box_cols.start
    height, width = box_rows.stop - i0, box_cols.stop - j0
    left_width = rays.quadrant_box(left)[1].stop
    # per texel: north masses, south masses, solid angle (a texel's sums share a cache line)
    sums = {
        right: np.zeros((height * width, 2 * channels + 1)),
        left: np.zeros((height * left_width, 2 * channels + 1)),
    }
    # the rays are in increasing longitude, ray k mirrors ray total - 1 - k; the
    # right half (sc >= 0) starts with the middle ray (phi = 0) when total is odd
    total = rays.column.size
    members = np.arange(total // 2, total)
    members = members[(rays.dt[members] < 0) == lower]
    blocks = []
    if total % 2 and members.size and members[0] == total // 2:
        # the ray at phi = 0 is its own mirror: half of its wedge on either side
        # (for an even N it runs along the grid line sc = 0 between two columns)
        blocks.append((members[:1], 0.5))
        members = members[1:]
    # rays per block: their crossings (at most N + 2 each) and the columns they
    # walk (over at most 0.31 H rows: latitudes above atan(1 / sqrt 2))
    rays_per_column = max(1, round(total / image.shape[1]))
    table_columns = TABLE_VALUES / (0.31 * image.shape[0] * channels + 1.0)
    block = max(1, int(min(_LOOKUPS / (n + 2), table_columns * rays_per_column)))
    blocks += [(members[r0 : r0 + block], 1.0) for r0 in range(0, members.size, block)]
    for sel, share in blocks:
        cand, ii, jj = _walk(rays, sel, n)
        np.clip(ii, i0, box_rows.stop - 1, out=ii)
        np.clip(jj, j0, box_cols.stop - 1, out=jj)
        middle = sel[sel.size // 2]
        cells = _WedgeCells(n, ii, jj, rays.ds[middle], rays.dt[middle], box_rows, box_cols)
        du = rays.du[sel][:, None] * share
        s_at = 1.0 / np.sqrt(1.0 + cand * cand)  # sin(latitude) of +Y along each ray
        v_north = np.arctan(cand) * (1 / np.pi)  # v = 1/2 - lat / pi
        omega = (s_at[:, :-1] - s_at[:, 1:]) * du
        omega_sums = np.bincount(cells.cell, weights=omega.reshape(-1), minlength=cells.size)
        walks = [(0, v_north, s_at, 1.0), (1, 1.0 - v_north, -s_at, -1.0)]
        walks = [(face, rows.row_of_v(v), s.reshape(-1), sign) for face, v, s, sign in walks]
        sides = [(sel, right, cells.texel), (total - 1 - sel, left, cells.mirror_texel)]
        for members_of_side, quadrant, texel in sides:
            block_sums = np.empty((2 * channels + 1, cells.size))
            block_sums[2 * channels] = omega_sums
            column = rays.column[members_of_side]
            first_column = int(column.min())
            local = np.broadcast_to((column - first_column)[:, None], cand.shape)
            local = local.reshape(-1)
            for face, row, s, sign in walks:
                table = ColumnTable(
                    image,
                    rows,
                    first_column,
                    int(column.max()) - first_column + 1,
                    int(row.min()),
                    int(row.max()) + 1,
                    scratch,
                )
                f = table(local, row.reshape(-1), s).reshape((channels,) + cand.shape)
                # +Y: F grows along the ray (away from the pole); -Y: it shrinks
                mass = np.subtract(f[:, :, 1:], f[:, :, :-1])
                mass *= sign * du
                for c in range(channels):
                    cells.count(mass[c].reshape(-1), out=block_sums[face * channels + c])
            sums[quadrant][texel] += block_sums.T.take(cells.inside, axis=0)
    return {
        right: sums[right].reshape(height, width, -1),
        left: sums[left].reshape(height, left_width, -1),
    }


class _WedgeCells:
    """The texels a block of neighbouring rays crosses, numbered compactly.

    The rays fan out from the face centre within a narrow wedge, so along the
    wedge's major axis (rows when ``|dt| >= |ds|``) every row holds a short run
    of texels around ``minor = (major - N/2 + 1/2) k``, ``k`` the middle ray's
    slope. Sheared cells ``(major, minor - floor(...))`` number them with a
    span of about ``N/2 (k_max - k_min) + 2`` per row instead of the quadrant's
    width, so a ``bincount`` over them costs what the wedge holds, and the
    cells map back to distinct texels of the quadrant.
    """

    def __init__(self, n: int, ii, jj, ds, dt, box_rows: slice, box_cols: slice):
        rows_major = abs(dt) >= abs(ds)
        major, minor = (ii, jj) if rows_major else (jj, ii)
        slope = ds / dt if rows_major else dt / ds
        shift = np.floor((np.arange(n) - 0.5 * n + 0.5) * slope).astype(np.intp)
        sheared = minor - shift.take(major)
        m0, m1 = int(major.min()), int(major.max()) + 1
        d0, d1 = int(sheared.min()), int(sheared.max()) + 1
        self.size = (m1 - m0) * (d1 - d0)
        self.cell = ((major - m0) * (d1 - d0) + (sheared - d0)).reshape(-1)
        cell_major = np.arange(m0, m1)[:, None]
        cell_minor = np.arange(d0, d1)[None, :] + shift[m0:m1, None]
        cell_ii, cell_jj = (cell_major, cell_minor) if rows_major else (cell_minor, cell_major)
        cell_ii, cell_jj = np.broadcast_arrays(cell_ii, cell_jj)
        inside = (
            (cell_ii >= box_rows.start)
            & (cell_ii < box_rows.stop)
            & (cell_jj >= box_cols.start)
            & (cell_jj < box_cols.stop)
        ).reshape(-1)
        self.inside = np.flatnonzero(inside)
        width = box_cols.stop - box_cols.start
        texel = (cell_ii - box_rows.start) * width + (cell_jj - box_cols.start)
        self.texel = texel.reshape(-1).take(self.inside)  # distinct texels of the quadrant
        # the same texels mirrored in sc (column N - 1 - jj), in the quadrant on the left
        left_width = (n + 1) // 2
        mirror = (cell_ii - box_rows.start) * left_width + (n - 1 - cell_jj)
        self.mirror_texel = mirror.reshape(-1).take(self.inside)

    def count(self, weights: np.ndarray, out: np.ndarray) -> None:
        """Sums of ``weights`` (one per crossing segment) per cell, into ``out``."""
        out[...] = np.bincount(self.cell, weights=weights, minlength=self.size)


def merge_quadrants(rays: PolarRays, quadrants: list) -> np.ndarray:
    """The four quadrants' sums added over the whole face, in a fixed order (odd ``N``)."""
    n = rays.n
    total = np.zeros((n, n, quadrants[0].shape[-1]))
    for quadrant, sums in enumerate(quadrants):
        box_rows, box_cols = rays.quadrant_box(quadrant)
        total[box_rows, box_cols] += sums
    return total


def write_polar(faces: tuple, box: tuple, sums: np.ndarray) -> None:
    """Write the texels ``box`` of +Y and mirrored -Y (``faces``, ``(N, N, C)``) from ``sums``."""
    channels = faces[0].shape[-1]
    box_rows, box_cols = box
    omega = sums[..., 2 * channels :]
    with np.errstate(invalid="ignore", divide="ignore"):
        for face, out in enumerate(faces):
            mass = sums[..., face * channels : (face + 1) * channels]
            np.divide(mass, omega, out=out[box_rows, box_cols])
