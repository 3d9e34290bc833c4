"""Normal maps judged against the geometry they stand for.

A height map is real geometry: the surface ``z = k h(x, y)`` (one texel is one
unit of ``x`` and ``y``, ``y`` up the image, as in :mod:`envtool.core.normals.height`).
:func:`displaced_shading` shades that surface *as a triangle mesh* (one vertex
per texel centre, each grid square split into two triangles along its
top-left/bottom-right diagonal, flat-shaded with each triangle's exact normal)
and box-filters it into texels, exactly as an orthographic camera looking
straight down would see it. :func:`normal_map_shading` shades a flat square
wearing the normal map under the same lights. Where the normal map is right the
two pictures agree; the difference is the normal map's error, per light.

Lights are directional, Lambertian (``max(0, n . l)``), white, unshadowed: the
flat surface cannot shadow itself, so the displaced one is not allowed to
either, and the comparison stays about normals alone.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = [
    "Light",
    "DEFAULT_LIGHTS",
    "light_direction",
    "triangle_normals",
    "displaced_shading",
    "normal_map_shading",
    "StrengthFit",
    "fit_strength",
    "ShadingError",
    "shading_error",
]


class Light(NamedTuple):
    """A directional light over a height field.

    Attributes
    ----------
    name : str
    azimuth : float
        Radians, counter-clockwise from +x (the image's right) towards +y (up
        the image).
    elevation : float
        Radians above the surface plane; small values graze.
    """

    name: str
    azimuth: float
    elevation: float


#: Four lights from different sides, from steep to grazing (5 degrees).
DEFAULT_LIGHTS: tuple[Light, ...] = (
    Light("NE 45", np.radians(45.0), np.radians(45.0)),
    Light("NW 30", np.radians(135.0), np.radians(30.0)),
    Light("S 15", np.radians(270.0), np.radians(15.0)),
    Light("SE 5 grazing", np.radians(315.0), np.radians(5.0)),
)


def light_direction(light: Light) -> np.ndarray:
    """Unit vector towards the light, shape ``(3,)``, float64.

    ``(cos e cos a, cos e sin a, sin e)`` for azimuth ``a`` and elevation ``e``.
    """
    a, e = float(light.azimuth), float(light.elevation)
    return np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])


def _as_height(height) -> np.ndarray:
    h = np.asarray(height, dtype=np.float64)
    if h.ndim == 3 and h.shape[2] >= 1:
        h = h[..., 0]
    if h.ndim != 2 or h.size == 0:
        raise ValueError(f"height must be a non-empty (H, W) array, got shape {np.shape(height)}")
    return h


def _unit_from_slopes(gx: np.ndarray, gy: np.ndarray) -> np.ndarray:
    n = np.stack([-gx, -gy, np.ones_like(gx)], axis=-1)
    return n / np.sqrt(1.0 + gx * gx + gy * gy)[..., None]


def triangle_normals(height, *, strength: float = 1.0) -> tuple[np.ndarray, np.ndarray]:
    """Exact normals of the two triangles of every grid square, wrapping around.

    Parameters
    ----------
    height : array_like, shape ``(H, W)``, float
    strength : float
        ``k`` in ``z = k h``.

    Returns
    -------
    upper, lower : ndarray, shape ``(H, W, 3)``, float64
        Unit normals of the triangles of the square whose top-left vertex is
        texel ``(i, j)`` (its neighbours ``(i, j+1)``, ``(i+1, j)``,
        ``(i+1, j+1)`` taken modulo the size: the map tiles). ``upper`` is the
        triangle ``(i, j), (i, j+1), (i+1, j+1)``, ``lower`` is
        ``(i, j), (i+1, j+1), (i+1, j)``.

    Notes
    -----
    With ``x = j`` and ``y = -i``: on ``upper``,
    ``dz/dx = k (h[i, j+1] - h[i, j])`` and ``dz/dy = -k (h[i+1, j+1] - h[i, j+1])``;
    on ``lower``, ``dz/dx = k (h[i+1, j+1] - h[i+1, j])`` and
    ``dz/dy = -k (h[i+1, j] - h[i, j])``; ``n = normalize(-dz/dx, -dz/dy, 1)``.
    """
    h = _as_height(height) * float(strength)
    right = np.roll(h, -1, axis=1)  # h[i, j+1]
    down = np.roll(h, -1, axis=0)  # h[i+1, j]
    diagonal = np.roll(right, -1, axis=0)  # h[i+1, j+1]
    upper = _unit_from_slopes(right - h, -(diagonal - right))
    lower = _unit_from_slopes(diagonal - down, -(down - h))
    return upper, lower


def displaced_shading(height, lights, *, strength: float = 1.0) -> np.ndarray:
    """Lambert shading of the displaced height field, box-filtered into texels.

    Parameters
    ----------
    height : array_like, shape ``(H, W)``, float
        Heights; the surface is ``z = strength * h`` and tiles (repeat).
    lights : sequence of Light
    strength : float

    Returns
    -------
    ndarray, shape ``(len(lights), H, W)``, float32, in ``[0, 1]``
        Mean of ``max(0, n_t . l)`` over the part of each triangle ``t`` that
        lies in the texel's footprint ``[x - 1/2, x + 1/2] x [y - 1/2, y + 1/2]``
        seen straight down (orthographic; a Lambertian surface looks the same
        from every direction, so this is what a camera above it records).

    Notes
    -----
    The footprint of texel ``(i, j)`` covers a quarter of each of the four
    squares around it. In the squares whose diagonal passes through the texel
    (top-left square ``(i, j)`` and the square ``(i-1, j-1)``) the quarter is
    split evenly between the two triangles; in the square ``(i, j-1)`` it lies
    in the upper triangle, in ``(i-1, j)`` in the lower one. Weights: 1/8, 1/8,
    1/8, 1/8, 1/4, 1/4.
    """
    h = _as_height(height).astype(np.float32) * np.float32(strength)
    right = np.roll(h, -1, axis=1)  # h[i, j+1]
    down = np.roll(h, -1, axis=0)  # h[i+1, j]
    diagonal = np.roll(right, -1, axis=0)  # h[i+1, j+1]
    # slopes of the two triangles (see triangle_normals), kept as slopes: n . l is
    # (-gx lx - gy ly + lz) / sqrt(1 + gx^2 + gy^2), no (H, W, 3) normals needed
    upper_gx, upper_gy = right - h, diagonal - right
    lower_gx, lower_gy = diagonal - down, down - h
    del right, down, diagonal, h
    upper_inv = 1.0 / np.sqrt(1.0 + upper_gx * upper_gx + upper_gy * upper_gy)
    lower_inv = 1.0 / np.sqrt(1.0 + lower_gx * lower_gx + lower_gy * lower_gy)
    out = np.empty((len(lights), *upper_gx.shape), dtype=np.float32)
    for index, light in enumerate(lights):
        lx, ly, lz = (np.float32(c) for c in light_direction(light))
        # dz/dy = -(slope down the image): the y terms change sign
        su = np.maximum((lz - lx * upper_gx + ly * upper_gy) * upper_inv, 0.0)
        sl = np.maximum((lz - lx * lower_gx + ly * lower_gy) * lower_inv, 0.0)
        both = su + sl
        shade = 0.125 * (both + np.roll(both, (1, 1), axis=(0, 1)))
        shade += 0.25 * np.roll(su, 1, axis=1) + 0.25 * np.roll(sl, 1, axis=0)
        out[index] = shade
    return out


def normal_map_shading(normals, lights) -> np.ndarray:
    """Lambert shading of a flat surface wearing a tangent-space normal map.

    Parameters
    ----------
    normals : array_like, shape ``(H, W, 3)``, float
        Unit tangent-space normals in the OpenGL convention (x right, y up the
        image, z out of the surface); decode a DirectX map by negating y first.
    lights : sequence of Light

    Returns
    -------
    ndarray, shape ``(len(lights), H, W)``, float32, in ``[0, 1]``
        ``max(0, n . l)``: on a flat surface the tangent frame is the identity.
    """
    n = np.asarray(normals, dtype=np.float32)[..., :3]
    out = np.empty((len(lights),) + n.shape[:2], dtype=np.float32)
    for index, light in enumerate(lights):
        np.maximum(n @ light_direction(light).astype(np.float32), 0.0, out=out[index])
    return out


class StrengthFit(NamedTuple):
    """Least-squares strengths relating a height map to a normal map.

    Attributes
    ----------
    kx : float
        From the x slopes (red channel), the same in the OpenGL and DirectX
        conventions, so a green flip cannot fool it.
    ky : float
        From the y slopes (green channel): about ``kx`` for a map in the
        OpenGL convention, about ``-kx`` for a green-flipped (DirectX) map.
    """

    kx: float
    ky: float


def fit_strength(height, normals) -> StrengthFit:
    """The strengths ``k`` whose height slopes best match a normal map's.

    Parameters
    ----------
    height : array_like, shape ``(H, W)``
    normals : array_like, shape ``(H, W, 3)``
        Unit normals, read in the OpenGL convention.

    Returns
    -------
    StrengthFit
        ``kx = sum(s_x g_x) / sum(g_x^2)`` and likewise ``ky``, between the
        normal map's slopes ``s = (-n_x / n_z, -n_y / n_z)`` and the
        central-difference gradient ``g`` of the height (wrapping; ``y`` up).
        1.0 where the height has no slope. Texels with ``n_z <= 0.05`` are left
        out.
    """
    h = _as_height(height).astype(np.float32)
    n = np.asarray(normals, dtype=np.float32)[..., :3]
    if n.shape[:2] != h.shape:
        raise ValueError(f"fit_strength: height {h.shape} and normals {n.shape[:2]} differ")
    # float32 arrays, float64 sums (numpy's pairwise summation)
    gx = (np.roll(h, -1, axis=1) - np.roll(h, 1, axis=1)) * np.float32(0.5)
    gy = (np.roll(h, 1, axis=0) - np.roll(h, -1, axis=0)) * np.float32(0.5)
    ok = n[..., 2] > 0.05
    nz = np.where(ok, n[..., 2], np.float32(1.0))
    sx, sy = -n[..., 0] / nz, -n[..., 1] / nz

    def fit(s, g):
        g = np.where(ok, g, np.float32(0.0))
        den = float(np.sum(g * g, dtype=np.float64))
        return float(np.sum(s * g, dtype=np.float64) / den) if den > 0 else 1.0

    return StrengthFit(fit(sx, gx), fit(sy, gy))


class ShadingError(NamedTuple):
    """Per-light error of a normal map's shading against the geometry's.

    Attributes
    ----------
    rmse : ndarray, shape ``(L,)``, float64
        Root-mean-square difference of the shading values (0..1 scale).
    mean_abs : ndarray, shape ``(L,)``, float64
    psnr_db : ndarray, shape ``(L,)``, float64
        ``20 log10(1 / rmse)`` (``inf`` when equal).
    """

    rmse: np.ndarray
    mean_abs: np.ndarray
    psnr_db: np.ndarray


def shading_error(reference, test) -> ShadingError:
    """Per-light RMSE, mean absolute error and PSNR of two ``(L, H, W)`` shadings."""
    a = np.asarray(reference)
    b = np.asarray(test)
    if a.shape != b.shape:
        raise ValueError(f"shading_error: shapes differ, {a.shape} and {b.shape}")
    squares = np.empty(a.shape[0], np.float64)
    absolute = np.empty(a.shape[0], np.float64)
    for index in range(a.shape[0]):  # one light at a time, float64 sums of float32 terms
        d = np.subtract(a[index], b[index], dtype=np.float32).reshape(-1)
        count = max(d.size, 1)
        squares[index] = np.sum(d * d, dtype=np.float64) / count
        absolute[index] = np.sum(np.abs(d), dtype=np.float64) / count
    rmse = np.sqrt(squares)
    with np.errstate(divide="ignore"):
        psnr = np.where(rmse > 0, -20.0 * np.log10(np.where(rmse > 0, rmse, 1.0)), np.inf)
    return ShadingError(rmse, absolute, psnr)
