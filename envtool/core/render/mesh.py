"""Meshes lit through their tangent frames, and the frames drawn as lines.

Built on :mod:`envtool.core.render.raster`. The shading is tangent-space normal
mapping (Blinn 1978's bump mapping in the TBN form of Lengyel 2001 and Mikkelsen
2008): the normal-map normal ``n_ts`` is taken out of tangent space with the
per-pixel frame ``(T, B, N)`` (``B = w cross(N, T)``, the MikkTSpace and glTF
convention) and lit with a directional light. Tangent-frame lines are red (T),
green (B) and blue (N), composited with :func:`envtool.core.render.blend.over` in
back-to-front order.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from envtool.core._shared.arrays import unit_vectors
from envtool.core.render.blend import composite_fragments
from envtool.core.render.raster import (
    RasterBuffer,
    interpolate,
    project_vertices,
    rasterize,
    rasterize_lines,
    sample_texture,
)
from envtool.core.render.scene import Camera, camera_rays

__all__ = [
    "frame_camera",
    "procedural_bump_normals",
    "MeshRender",
    "render_normal_mapped",
    "frame_segments",
    "draw_frames",
]

#: straight-alpha RGBA of the T, B and N lines
FRAME_COLOURS = np.array(
    [[1.0, 0.1, 0.1, 0.85], [0.1, 1.0, 0.1, 0.85], [0.2, 0.4, 1.0, 0.85]], dtype=np.float32
)


def frame_camera(
    positions, forward, *, size: int = 512, vertical_fov_deg: float = 40.0, margin: float = 1.1
) -> Camera:
    """A camera looking along ``forward`` that fits a mesh's bounding sphere.

    Parameters
    ----------
    positions : array_like, shape ``(V, 3)``
    forward : array_like, shape ``(3,)``
        Viewing direction.
    size : int
    vertical_fov_deg : float
    margin : float
        The sphere's radius is enlarged by this factor.

    Returns
    -------
    Camera
        Centre: the middle of the bounding box; distance
        ``margin r / sin(fov / 2)``, ``r`` the largest distance of a vertex
        from the centre (1 for an empty or single-point mesh).
    """
    p = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
    centre = (p.min(axis=0) + p.max(axis=0)) / 2 if p.size else np.zeros(3)
    radius = float(np.max(np.linalg.norm(p - centre, axis=1))) if p.size else 1.0
    radius = radius if radius > 0 else 1.0
    f = np.asarray(forward, dtype=np.float64)
    f = f / np.linalg.norm(f)
    distance = margin * radius / np.sin(np.radians(vertical_fov_deg) / 2)
    eye = centre - distance * f
    return Camera(
        eye=tuple(eye.tolist()),
        target=tuple(centre.tolist()),
        vertical_fov=np.radians(vertical_fov_deg),
        width=size,
        height=size,
    )


def procedural_bump_normals(size: int = 256, *, bumps: int = 8, strength: float = 4.0):
    """A tiling normal map of round bumps (OpenGL convention), for meshes without one.

    Returns
    -------
    ndarray, shape ``(size, size, 3)``, float64
        Unit tangent-space normals of the height (in texels)
        ``h = 0.05 strength (size / bumps) max(0, 1 - (d / 0.4)^2)``, ``d`` the
        distance to the nearest bump centre in bump units (``bumps x bumps``
        bumps per tile), by central differences (tiling). A frame whose
        bitangent is flipped shows its bumps lit from the wrong side.
    """
    c = (np.arange(size) + 0.5) / size * bumps
    fx = c - np.floor(c) - 0.5
    d2 = (fx[None, :] ** 2 + fx[:, None] ** 2) / 0.16
    h = strength * (size / bumps) * 0.05 * np.maximum(0.0, 1.0 - d2)
    gx = (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1)) / 2
    gy = (np.roll(h, 1, axis=0) - np.roll(h, -1, axis=0)) / 2
    n = np.stack([-gx, -gy, np.ones_like(h)], axis=-1)
    return n / np.linalg.norm(n, axis=-1, keepdims=True)


class MeshRender(NamedTuple):
    """Result of :func:`render_normal_mapped`.

    Attributes
    ----------
    shading : ndarray, shape ``(H, W)``, float32, in ``[0, 1]``
        ``ambient + (1 - ambient) max(0, n . l)``; 0 off the mesh.
    mask : ndarray of bool, shape ``(H, W)``
    buffer : RasterBuffer
    """

    shading: np.ndarray
    mask: np.ndarray
    buffer: RasterBuffer


def render_normal_mapped(
    positions,
    faces,
    corner_normals,
    corner_tangents,
    corner_uvs,
    normal_map,
    camera: Camera,
    *,
    light=(0.4, 0.8, 0.45),
    ambient: float = 0.08,
    two_sided: bool = False,
) -> MeshRender:
    """Rasterise a mesh and light it through its tangent frames.

    Parameters
    ----------
    positions : array_like, shape ``(V, 3)``
    faces : array_like of int, shape ``(F, 3)``
    corner_normals : array_like, shape ``(F, 3, 3)``
        Normal at each corner of each triangle.
    corner_tangents : array_like, shape ``(F, 3, 4)``
        Tangent ``xyz`` and sign ``w`` at each corner (``B = w cross(N, T)``).
    corner_uvs : array_like, shape ``(F, 3, 2)``
        UVs with ``v`` up.
    normal_map : array_like, shape ``(h, w, 3)``
        Unit tangent-space normals, OpenGL convention (y up the image), tiling.
    camera : Camera
    light : array_like, shape ``(3,)``
        Direction towards the light (world space); normalised here.
    ambient : float
    two_sided : bool
        Light back faces too: where the interpolated normal faces away from the
        camera, the whole frame ``(T, B, N)`` is reversed before lighting (glTF
        2.0's ``doubleSided`` rule; three.js flips its TBN by the face direction
        the same way).

    Returns
    -------
    MeshRender

    Notes
    -----
    Per pixel: ``N = normalize(interp N)``, ``T = normalize(t - (N . t) N)``
    with ``t = interp T``, ``w = sign(interp w)`` (``+1`` at 0),
    ``B = w cross(N, T)``, ``n = normalize(n_x T + n_y B + n_z N)`` with
    ``n_ts`` the bilinear (tiling) normal-map lookup at the interpolated UV.
    """
    proj = project_vertices(positions, camera)
    buffer = rasterize(proj, faces, camera.width, camera.height)
    mask = buffer.triangle >= 0
    shading = np.zeros(mask.shape, dtype=np.float32)
    if not mask.any():
        return MeshRender(shading, mask, buffer)
    n = unit_vectors(interpolate(corner_normals, buffer)[mask])
    t4 = interpolate(corner_tangents, buffer)[mask]
    uv = interpolate(corner_uvs, buffer)[mask]
    t = unit_vectors(t4[:, :3] - np.sum(n * t4[:, :3], axis=1, keepdims=True) * n)
    w = np.where(t4[:, 3] < 0, -1.0, 1.0)[:, None]
    b = w * np.cross(n, t)
    nts = unit_vectors(sample_texture(normal_map, uv))
    shaded_n = unit_vectors(nts[:, :1] * t + nts[:, 1:2] * b + nts[:, 2:3] * n)
    if two_sided:
        rays = camera_rays(camera)[mask]
        back = np.einsum("ij,ij->i", n, rays) > 0
        shaded_n[back] = -shaded_n[back]
    to_light = np.asarray(light, dtype=np.float64)
    to_light = to_light / np.linalg.norm(to_light)
    shading[mask] = ambient + (1 - ambient) * np.maximum(shaded_n @ to_light, 0.0)
    return MeshRender(shading, mask, buffer)


def _spread_corners(p: np.ndarray, count: int) -> np.ndarray:
    if count <= 0 or p.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    if p.shape[0] <= count:
        return np.arange(p.shape[0])
    lo = p.min(axis=0)
    extent = float(np.max(p.max(axis=0) - lo)) or 1.0
    chosen = np.zeros(0, dtype=np.int64)
    for cells in (4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128):
        key = np.floor((p - lo) / extent * (cells - 1e-9)).astype(np.int64)
        flat = (key[:, 0] * (cells + 1) + key[:, 1]) * (cells + 1) + key[:, 2]
        _, first = np.unique(flat, return_index=True)
        if first.size > count:
            break
        chosen = np.sort(first)
    if chosen.size == 0:
        chosen = np.sort(first)[:count]
    return chosen


def frame_segments(
    corner_positions, corner_normals, corner_tangents, *, length: float, max_frames: int = 400
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Line segments of the tangent frames at (a subset of) the corners.

    Parameters
    ----------
    corner_positions, corner_normals : array_like, shape ``(n, 3)``
    corner_tangents : array_like, shape ``(n, 4)``
    length : float
        World length of each line.
    max_frames : int
        At most this many frames, spread over the mesh: the first corner in
        each cell of a grid of cubes (the grid is made finer until it has
        about ``max_frames`` occupied cells), the same on every run.

    Returns
    -------
    starts, ends : ndarray, shape ``(3 m, 3)``, float64
        T, B and N of each drawn frame, in that order.
    kind : ndarray of int64, shape ``(3 m,)``
        0 for T, 1 for B, 2 for N (index into ``FRAME_COLOURS``).
    """
    p = np.asarray(corner_positions, dtype=np.float64).reshape(-1, 3)
    n = unit_vectors(np.asarray(corner_normals, dtype=np.float64).reshape(-1, 3))
    t4 = np.asarray(corner_tangents, dtype=np.float64).reshape(-1, 4)
    sel = _spread_corners(p, max(int(max_frames), 0))
    p, n, t4 = p[sel], n[sel], t4[sel]
    t = unit_vectors(t4[:, :3])
    b = np.where(t4[:, 3:] < 0, -1.0, 1.0) * np.cross(n, t)
    axes = np.stack([t, b, n], axis=1)  # (m, 3, 3)
    starts = np.repeat(p, 3, axis=0)
    ends = starts + length * axes.reshape(-1, 3)
    kind = np.tile(np.arange(3), p.shape[0])
    return starts, ends, kind


def draw_frames(image, starts, ends, kind, camera: Camera, buffer: RasterBuffer | None = None):
    """Composite tangent-frame lines onto an image with "over", back to front.

    Parameters
    ----------
    image : array_like, shape ``(H, W, 3)``, float, display-linear
    starts, ends, kind : from :func:`frame_segments`
    camera : Camera
    buffer : RasterBuffer, optional
        Hide lines behind the surface.

    Returns
    -------
    ndarray, shape ``(H, W, 3)``, float32
    """
    rgb = np.asarray(image, dtype=np.float32)
    rgba = np.concatenate([rgb, np.ones(rgb.shape[:2] + (1,), np.float32)], axis=-1)
    rows, cols, depths, segment = rasterize_lines(starts, ends, camera, buffer)
    colours = FRAME_COLOURS[np.asarray(kind)[segment]]
    return composite_fragments(rgba, rows, cols, colours, depths)[..., :3]
