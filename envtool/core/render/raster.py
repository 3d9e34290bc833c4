"""A vectorised triangle rasteriser with a z-buffer and perspective-correct interpolation.

Pure numpy and deterministic. Triangles are projected with the pinhole
:class:`envtool.core.render.scene.Camera` (pixel centres at +1/2, row 0 at the top),
grouped by the size of their pixel bounding box (rounded up to a power of two),
and every group is tested against all pixel centres of its boxes at once; the
z-buffer keeps, at each pixel, the fragment nearest to the eye (the largest
``1 / w``), ties to the lowest triangle index. Barycentric coordinates are made
perspective-correct before they are returned, so attributes interpolated with
:func:`interpolate` are exact on the 3-D triangle.

Limits, by design: no clipping (a triangle with a vertex at or behind the eye
plane ``w <= near`` is dropped whole), and a pixel centre exactly on an edge
shared by two triangles belongs to both (the z-buffer then picks one), so there
are no holes along shared edges. Also here: :func:`torus_mesh` (the classic
normal-mapping test shape), :func:`sample_texture` (bilinear, tiling) and
:func:`rasterize_lines` (segments as depth-tested fragments for
:func:`envtool.core.render.blend.composite_fragments`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from envtool.core.render.scene import Camera

__all__ = [
    "ProjectedVertices",
    "project_vertices",
    "RasterBuffer",
    "rasterize",
    "interpolate",
    "TorusMesh",
    "torus_mesh",
    "sample_texture",
    "rasterize_lines",
]

#: candidate pixels tested per chunk (bounds the temporary memory to ~100 MiB)
_CANDIDATES_PER_CHUNK = 1 << 20
#: distance in front of the eye below which a vertex counts as behind it
NEAR = 1e-6


class ProjectedVertices(NamedTuple):
    """Vertices in screen space.

    Attributes
    ----------
    xy : ndarray, shape ``(V, 2)``, float64
        Continuous pixel coordinates ``(x, y)``: ``x`` right, ``y`` down, pixel
        ``(i, j)`` covering ``[j, j + 1) x [i, i + 1)``, its centre at
        ``(j + 1/2, i + 1/2)``.
    w : ndarray, shape ``(V,)``, float64
        Distance in front of the eye along the viewing axis (camera ``-z``).
    """

    xy: np.ndarray
    w: np.ndarray


def project_vertices(positions, camera: Camera) -> ProjectedVertices:
    """Project world positions with a pinhole camera.

    Parameters
    ----------
    positions : array_like, shape ``(V, 3)``, float
    camera : Camera

    Returns
    -------
    ProjectedVertices

    Notes
    -----
    Camera space ``c = R^T (p - eye)`` with ``R = camera.rotation``;
    ``w = -c_z``; ``x = (c_x / (w a h) + 1) W / 2``,
    ``y = (1 - c_y / (w h)) H / 2`` with ``h = tan(fov / 2)``, ``a = W / H``:
    the inverse of :func:`envtool.core.render.scene.camera_rays`.
    """
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    rot = camera.rotation
    c = (p - np.asarray(camera.eye, dtype=np.float64)) @ rot
    w = -c[:, 2]
    h = np.tan(camera.vertical_fov / 2)
    aspect = camera.width / camera.height
    safe_w = np.where(w > NEAR, w, 1.0)
    x = (c[:, 0] / (safe_w * aspect * h) + 1.0) * (camera.width / 2)
    y = (1.0 - c[:, 1] / (safe_w * h)) * (camera.height / 2)
    return ProjectedVertices(np.stack([x, y], axis=1), w)


class RasterBuffer(NamedTuple):
    """What the rasteriser saw at every pixel.

    Attributes
    ----------
    triangle : ndarray of int32, shape ``(H, W)``
        Index of the visible triangle, -1 where there is none.
    barycentric : ndarray, shape ``(H, W, 3)``, float64
        Perspective-correct barycentric coordinates of the pixel centre on that
        triangle (sum 1; 0 where there is no triangle).
    depth : ndarray, shape ``(H, W)``, float64
        ``w`` (distance along the viewing axis) of the visible point, ``inf``
        where there is none.
    """

    triangle: np.ndarray
    barycentric: np.ndarray
    depth: np.ndarray


def rasterize(
    projected: ProjectedVertices,
    faces,
    width: int,
    height: int,
    *,
    cull_backfaces: bool = False,
) -> RasterBuffer:
    """Rasterise triangles with a z-buffer.

    Parameters
    ----------
    projected : ProjectedVertices
        From :func:`project_vertices`.
    faces : array_like of int, shape ``(F, 3)``
        Vertex indices; counter-clockwise seen from the front.
    width, height : int
        Image size in pixels.
    cull_backfaces : bool
        Drop triangles seen from behind (clockwise on screen).

    Returns
    -------
    RasterBuffer

    Notes
    -----
    A pixel centre ``p`` is inside when its screen-space barycentric
    coordinates ``l_k`` (ratios of signed areas) are all ``>= 0``. ``1 / w`` is
    affine in screen space, so the depth test compares
    ``q = sum_k l_k / w_k`` (larger is nearer) and the perspective-correct
    coordinates are ``b_k = (l_k / w_k) / q``.
    """
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    xy = projected.xy
    w = projected.w
    triangle = np.full((height, width), -1, dtype=np.int32)
    bary = np.zeros((height, width, 3), dtype=np.float64)
    depth = np.full((height, width), np.inf, dtype=np.float64)
    if f.shape[0] == 0:
        return RasterBuffer(triangle, bary, depth)
    tri_xy = xy[f]  # (F, 3, 2)
    tri_q = 1.0 / np.where(w[f] > NEAR, w[f], np.inf)  # 1 / w, 0 behind the eye
    x0, y0 = tri_xy[:, 0, 0], tri_xy[:, 0, 1]
    x1, y1 = tri_xy[:, 1, 0], tri_xy[:, 1, 1]
    x2, y2 = tri_xy[:, 2, 0], tri_xy[:, 2, 1]
    area = (x1 - x0) * (y2 - y0) - (x2 - x0) * (y1 - y0)  # < 0: counter-clockwise (y down)
    with np.errstate(invalid="ignore"):
        keep = np.all(w[f] > NEAR, axis=1) & np.isfinite(area) & (area != 0)
        if cull_backfaces:
            keep &= area < 0
        jmin = np.ceil(np.min(tri_xy[..., 0], axis=1) - 0.5)
        jmax = np.floor(np.max(tri_xy[..., 0], axis=1) - 0.5)
        imin = np.ceil(np.min(tri_xy[..., 1], axis=1) - 0.5)
        imax = np.floor(np.max(tri_xy[..., 1], axis=1) - 0.5)
    keep &= (jmax >= 0) & (imax >= 0) & (jmin <= width - 1) & (imin <= height - 1)
    ids = np.flatnonzero(keep)
    if ids.size == 0:
        return RasterBuffer(triangle, bary, depth)
    jmin = np.clip(jmin[ids], 0, width - 1).astype(np.int64)
    jmax = np.clip(jmax[ids], 0, width - 1).astype(np.int64)
    imin = np.clip(imin[ids], 0, height - 1).astype(np.int64)
    imax = np.clip(imax[ids], 0, height - 1).astype(np.int64)
    box_w = jmax - jmin + 1
    box_h = imax - imin + 1
    ok = (box_w > 0) & (box_h > 0)
    ids, jmin, imin, box_w, box_h = ids[ok], jmin[ok], imin[ok], box_w[ok], box_h[ok]
    side = np.maximum(box_w, box_h)
    bucket = np.left_shift(1, np.ceil(np.log2(side)).astype(np.int64))

    pixels, tris, lambdas, qs = [], [], [], []
    for size in np.unique(bucket):
        in_bucket = np.flatnonzero(bucket == size)
        oy, ox = np.divmod(np.arange(size * size, dtype=np.int64), size)
        per_chunk = max(1, _CANDIDATES_PER_CHUNK // int(size * size))
        for start in range(0, in_bucket.size, per_chunk):
            sel = in_bucket[start : start + per_chunk]
            t = ids[sel]
            px = jmin[sel, None] + ox[None, :]
            py = imin[sel, None] + oy[None, :]
            in_box = (ox[None, :] < box_w[sel, None]) & (oy[None, :] < box_h[sel, None])
            cx = px + 0.5
            cy = py + 0.5
            a = area[t, None]
            l0 = (
                (x1[t, None] - cx) * (y2[t, None] - cy) - (x2[t, None] - cx) * (y1[t, None] - cy)
            ) / a
            l1 = (
                (x2[t, None] - cx) * (y0[t, None] - cy) - (x0[t, None] - cx) * (y2[t, None] - cy)
            ) / a
            l2 = 1.0 - l0 - l1
            inside = in_box & (l0 >= 0) & (l1 >= 0) & (l2 >= 0)
            rows, cols = np.nonzero(inside)
            tt = t[rows]
            lam = np.stack([l0[rows, cols], l1[rows, cols], l2[rows, cols]], axis=1)
            pixels.append(py[rows, cols] * width + px[rows, cols])
            tris.append(tt)
            lambdas.append(lam)
            qs.append(np.sum(lam * tri_q[tt], axis=1))
    pixel = np.concatenate(pixels)
    if pixel.size == 0:
        return RasterBuffer(triangle, bary, depth)
    tri = np.concatenate(tris)
    lam = np.concatenate(lambdas)
    q = np.concatenate(qs)
    order = np.lexsort((tri, -q, pixel))
    pixel, tri, lam, q = pixel[order], tri[order], lam[order], q[order]
    first = np.r_[True, pixel[1:] != pixel[:-1]]
    pixel, tri, lam, q = pixel[first], tri[first], lam[first], q[first]
    weighted = lam * tri_q[tri]
    triangle.reshape(-1)[pixel] = tri
    bary.reshape(-1, 3)[pixel] = weighted / q[:, None]
    depth.reshape(-1)[pixel] = 1.0 / q
    return RasterBuffer(triangle, bary, depth)


def interpolate(corner_values, buffer: RasterBuffer) -> np.ndarray:
    """Interpolate per-corner attributes at every pixel.

    Parameters
    ----------
    corner_values : array_like, shape ``(F, 3, K)``
        The attribute at the three corners of every triangle (for per-vertex
        attributes ``A`` of shape ``(V, K)``: ``A[faces]``).
    buffer : RasterBuffer

    Returns
    -------
    ndarray, shape ``(H, W, K)``, float64
        ``sum_k b_k A[t, k]`` with the perspective-correct ``b``; 0 where no
        triangle is visible.
    """
    values = np.asarray(corner_values, dtype=np.float64)
    height, width = buffer.triangle.shape
    out = np.zeros((height, width, values.shape[2]), dtype=np.float64)
    mask = buffer.triangle >= 0
    t = buffer.triangle[mask]
    b = buffer.barycentric[mask]
    out[mask] = np.einsum("nk,nkc->nc", b, values[t])
    return out


class TorusMesh(NamedTuple):
    """An indexed torus (see :func:`torus_mesh`).

    Attributes
    ----------
    positions, normals : ndarray, shape ``(V, 3)``, float64
    uvs : ndarray, shape ``(V, 2)``, float64
        ``v`` up; ``u`` runs around the ring, ``v`` around the tube.
    faces : ndarray of int64, shape ``(F, 3)``
        Counter-clockwise seen from outside.
    """

    positions: np.ndarray
    normals: np.ndarray
    uvs: np.ndarray
    faces: np.ndarray


def torus_mesh(
    major_radius: float = 1.0,
    minor_radius: float = 0.4,
    *,
    ring_segments: int = 100,
    tube_segments: int = 100,
    uv_repeat: tuple[float, float] = (4.0, 1.0),
) -> TorusMesh:
    """A torus around the +Y axis, the classic normal-mapping test shape.

    Parameters
    ----------
    major_radius, minor_radius : float
        Ring and tube radii.
    ring_segments, tube_segments : int, >= 3
        ``2 * ring_segments * tube_segments`` triangles (100 x 100: 20,000).
    uv_repeat : (float, float)
        How many times the texture wraps around the ring and around the tube.

    Returns
    -------
    TorusMesh
        ``(ring_segments + 1) (tube_segments + 1)`` vertices (the seams are
        duplicated so that UVs are continuous).

    Notes
    -----
    ``p(a, b) = ((R + r cos b) cos a, r sin b, -(R + r cos b) sin a)`` with
    ``a = 2 pi u / repeat_u``, ``b = 2 pi v / repeat_v``, normal
    ``(cos b cos a, sin b, -cos b sin a)``. ``dp/du`` (the tangent of ``u``) then
    has a positive ``(x, z)`` turn counter-clockwise seen from +Y.
    """
    if ring_segments < 3 or tube_segments < 3:
        raise ValueError("torus_mesh needs at least 3 segments each way")
    s = np.linspace(0.0, 1.0, ring_segments + 1)
    t = np.linspace(0.0, 1.0, tube_segments + 1)
    ss, tt = np.meshgrid(s, t, indexing="ij")
    a = 2 * np.pi * ss
    b = 2 * np.pi * tt
    ring = major_radius + minor_radius * np.cos(b)
    positions = np.stack([ring * np.cos(a), minor_radius * np.sin(b), -ring * np.sin(a)], -1)
    normals = np.stack([np.cos(b) * np.cos(a), np.sin(b), -np.cos(b) * np.sin(a)], -1)
    uvs = np.stack([ss * uv_repeat[0], tt * uv_repeat[1]], -1)
    index = np.arange(positions.shape[0] * positions.shape[1]).reshape(positions.shape[:2])
    v00 = index[:-1, :-1].ravel()
    v10 = index[1:, :-1].ravel()
    v01 = index[:-1, 1:].ravel()
    v11 = index[1:, 1:].ravel()
    faces = np.concatenate([np.stack([v00, v10, v11], 1), np.stack([v00, v11, v01], 1)])
    positions = positions.reshape(-1, 3)
    normals = normals.reshape(-1, 3)
    # make every triangle counter-clockwise seen from outside (along its normal)
    e1 = positions[faces[:, 1]] - positions[faces[:, 0]]
    e2 = positions[faces[:, 2]] - positions[faces[:, 0]]
    outward = np.sum(np.cross(e1, e2) * normals[faces].sum(axis=1), axis=1) >= 0
    faces = np.where(outward[:, None], faces, faces[:, ::-1])
    return TorusMesh(positions, normals, uvs.reshape(-1, 2), faces.astype(np.int64))


def sample_texture(texture, uv) -> np.ndarray:
    """Bilinear lookup of a tiling texture at UVs (``v`` up).

    Parameters
    ----------
    texture : array_like, shape ``(H, W, C)``, float
    uv : array_like, shape ``(..., 2)``, float
        ``u`` right, ``v`` up (``v = 0`` is the bottom row); the texture repeats.

    Returns
    -------
    ndarray, shape ``(..., C)``, float64

    Notes
    -----
    Image coordinates ``(u, 1 - v)`` as in :mod:`envtool.core.conventions`,
    pixel coordinates ``x = u W - 1/2``, ``y = (1 - v) H - 1/2``, neighbours
    taken modulo the size.
    """
    tex = np.asarray(texture)
    if not np.issubdtype(tex.dtype, np.floating):
        tex = tex.astype(np.float64)
    height, width = tex.shape[:2]
    uv = np.asarray(uv, dtype=np.float64)
    x = uv[..., 0] * width - 0.5
    y = (1.0 - uv[..., 1]) * height - 0.5
    x0 = np.floor(x)
    y0 = np.floor(y)
    fx = (x - x0)[..., None]
    fy = (y - y0)[..., None]
    x0 = x0.astype(np.int64) % width
    y0 = y0.astype(np.int64) % height
    x1 = (x0 + 1) % width
    y1 = (y0 + 1) % height
    # only the four taps become float64 (exactly), not the whole texture

    def tap(rows, cols):
        return tex[rows, cols].astype(np.float64, copy=False)

    top = tap(y0, x0) * (1 - fx) + tap(y0, x1) * fx
    bottom = tap(y1, x0) * (1 - fx) + tap(y1, x1) * fx
    return top * (1 - fy) + bottom * fy


def rasterize_lines(
    starts, ends, camera: Camera, buffer: RasterBuffer | None = None, *, depth_bias: float = 1e-3
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Sample 3-D line segments into pixel fragments, depth-tested.

    Parameters
    ----------
    starts, ends : array_like, shape ``(n, 3)``
        World-space end points.
    camera : Camera
    buffer : RasterBuffer, optional
        When given, fragments behind the visible surface (by more than
        ``depth_bias`` times its depth) are dropped.
    depth_bias : float
        Relative tolerance of that test, so that lines on the surface show.

    Returns
    -------
    rows, cols : ndarray of int64, shape ``(m,)``
    depths : ndarray, shape ``(m,)``, float64
        Distance along the viewing axis of each fragment.
    segment : ndarray of int64, shape ``(m,)``
        Index of the segment each fragment came from.

    Notes
    -----
    Each segment is sampled at ``ceil(2 L) + 1`` evenly spaced points, ``L`` its
    length in pixels (so no pixel along it is skipped), each point
    perspective-interpolated; one fragment per pixel and segment. Segments with
    an end behind the eye are dropped.
    """
    a = np.asarray(starts, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(ends, dtype=np.float64).reshape(-1, 3)
    pa = project_vertices(a, camera)
    pb = project_vertices(b, camera)
    ok = (pa.w > NEAR) & (pb.w > NEAR)
    length = np.linalg.norm(pb.xy - pa.xy, axis=1)
    ok &= np.isfinite(length)
    ids = np.flatnonzero(ok)
    if ids.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return empty, empty, np.zeros(0), empty
    counts = np.ceil(2 * length[ids]).astype(np.int64) + 1
    segment = np.repeat(ids, counts)
    start = np.repeat(np.cumsum(counts) - counts, counts)
    s = (np.arange(segment.size) - start) / np.maximum(np.repeat(counts, counts) - 1, 1)
    # screen-space parameter s -> perspective-correct point: 1/w is affine on screen
    qa, qb = 1 / pa.w[segment], 1 / pb.w[segment]
    q = (1 - s) * qa + s * qb
    xy = (1 - s)[:, None] * pa.xy[segment] + s[:, None] * pb.xy[segment]
    cols = np.floor(xy[:, 0]).astype(np.int64)
    rows = np.floor(xy[:, 1]).astype(np.int64)
    depth = 1 / q
    keep = (rows >= 0) & (rows < camera.height) & (cols >= 0) & (cols < camera.width)
    rows, cols, depth, segment = rows[keep], cols[keep], depth[keep], segment[keep]
    if buffer is not None:
        visible = depth <= buffer.depth[rows, cols] * (1 + depth_bias)
        rows, cols, depth, segment = rows[visible], cols[visible], depth[visible], segment[visible]
    key = (segment * camera.height + rows) * camera.width + cols
    _, first = np.unique(key, return_index=True)
    first.sort()
    return rows[first], cols[first], depth[first], segment[first]
