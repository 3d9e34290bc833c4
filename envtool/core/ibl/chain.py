"""Area-filtered mip chains of cube maps and fast seamless lookups in them.

Texels of a cube face nest exactly (a texel at size ``N`` is four texels at
``2N``), so averaging the four children weighted by their exact solid angles
(``envtool.core.conventions.face_texel_solid_angles``) is the exact area filter:
every level holds the mean radiance over each texel's solid angle, and the
total energy ``sum(L * omega)`` is the same at every level.

Lookups are bilinear on faces padded by one texel from their neighbours
(``envtool.core.cube.sampling.pad_cube``, geometric mode), so they are
continuous across face edges; ``CubeChain.lookup_lod`` blends two levels
(trilinear), as a GPU samples ``textureLod`` on a seamless cube map.
"""

from __future__ import annotations

import numpy as np

from envtool.core import conventions
from envtool.core._shared.arrays import as_rows, gather_rows
from envtool.core.cube.sampling import pad_cube

__all__ = ["area_mip", "area_mip_chain", "cube_faces_st", "CubeChain"]


def area_mip(faces: np.ndarray) -> np.ndarray:
    """One level down: each texel the solid-angle-weighted mean of its four children.

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``, ``N`` even

    Returns
    -------
    ndarray, shape ``(6, N/2, N/2, C)``, float32
    """
    faces = np.asarray(faces, dtype=np.float32)
    n = faces.shape[1]
    if n % 2:
        raise ValueError(f"area_mip needs an even face size, got {n}")
    omega = conventions.face_texel_solid_angles(n).astype(np.float32)
    m = n // 2
    weighted = (faces * omega[None, :, :, None]).reshape(6, m, 2, m, 2, -1).sum(axis=(2, 4))
    parent = omega.reshape(m, 2, m, 2).sum(axis=(1, 3))
    return (weighted / parent[None, :, :, None]).astype(np.float32)


def area_mip_chain(faces: np.ndarray, min_size: int = 1) -> list[np.ndarray]:
    """``[faces, area_mip(faces), ...]`` down to ``min_size`` (or the first odd size)."""
    chain = [np.asarray(faces, dtype=np.float32)]
    while chain[-1].shape[1] > min_size and chain[-1].shape[1] % 2 == 0:
        chain.append(area_mip(chain[-1]))
    return chain


def cube_faces_st(dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Face index and face coordinates ``(s, t)`` in ``[0, 1]`` of ``(M, 3)`` directions.

    The same face-selection table as ``conventions.directions_to_cube`` (ties to
    X, then Y, then Z), written with ``np.where`` alone for speed.
    """
    x, y, z = dirs[:, 0], dirs[:, 1], dirs[:, 2]
    ax, ay, az = np.abs(x), np.abs(y), np.abs(z)
    is_x = (ax >= ay) & (ax >= az)
    is_y = ~is_x & (ay >= az)
    face = np.where(
        is_x, (x < 0).astype(np.int32), np.where(is_y, 2 + (y < 0), 4 + (z < 0).astype(np.int32))
    )
    ma = np.where(is_x, ax, np.where(is_y, ay, az))
    ma = np.where(ma > 0, ma, 1)
    sc = np.where(is_x, np.where(x >= 0, -z, z), np.where(is_y, x, np.where(z >= 0, x, -x)))
    tc = np.where(is_y, np.where(y >= 0, z, -z), -y)
    s = np.clip((sc / ma + 1) * 0.5, 0, 1)
    t = np.clip((tc / ma + 1) * 0.5, 0, 1)
    return face, s, t


class CubeChain:
    """A mip chain of cube maps, padded once for repeated seamless lookups.

    Parameters
    ----------
    levels : list of ndarray, each ``(6, N_k, N_k, C)``
        Level 0 first, sizes halving.

    Notes
    -----
    Each padded level is stored as quads: row ``p`` holds the four bilinear
    taps whose top-left is texel ``p``, so one gather fetches all four.
    """

    def __init__(self, levels: list[np.ndarray]):
        self.levels = levels
        self.sizes = [int(level.shape[1]) for level in levels]
        self.channels = int(levels[0].shape[3])
        self._quads = []
        for level in levels:
            padded = pad_cube(level, 1, mode="geometric")
            m = padded.shape[1]
            quads = np.zeros((6, m, m, 4, self.channels), np.float32)
            quads[:, :-1, :-1, 0] = padded[:, :-1, :-1]
            quads[:, :-1, :-1, 1] = padded[:, :-1, 1:]
            quads[:, :-1, :-1, 2] = padded[:, 1:, :-1]
            quads[:, :-1, :-1, 3] = padded[:, 1:, 1:]
            self._quads.append(as_rows(quads.reshape(-1, 4, self.channels)))

    def _bilinear(self, face, s, t, level: int) -> np.ndarray:
        n = self.sizes[level]
        m = n + 2
        x = s * n + 0.5  # pixel coordinates in the padded face (centres on integers)
        y = t * n + 0.5
        x0 = np.minimum(x.astype(np.int32), m - 2)  # x >= 0.5: truncation is floor
        y0 = np.minimum(y.astype(np.int32), m - 2)
        fx = (x - x0).astype(np.float32)
        fy = (y - y0).astype(np.float32)
        taps = gather_rows(self._quads[level], (face * m + y0) * m + x0, (4, self.channels))
        gx = 1 - fx
        gy = 1 - fy
        out = taps[:, 0] * (gx * gy)[:, None]
        out += taps[:, 1] * (fx * gy)[:, None]
        out += taps[:, 2] * (gx * fy)[:, None]
        out += taps[:, 3] * (fx * fy)[:, None]
        return out

    def lookup(self, dirs: np.ndarray, level: int) -> np.ndarray:
        """Bilinear, seamless lookup of ``(M, 3)`` directions in one level: ``(M, C)``."""
        face, s, t = cube_faces_st(dirs)
        return self._bilinear(face, s, t, level)

    def lookup_lod(self, dirs: np.ndarray, lod: float) -> np.ndarray:
        """Trilinear lookup at a fractional level ``lod`` (clamped to the chain)."""
        lod = min(max(float(lod), 0.0), len(self.levels) - 1.0)
        lo = int(np.floor(lod))
        frac = np.float32(lod - lo)
        face, s, t = cube_faces_st(dirs)
        value = self._bilinear(face, s, t, lo)
        if frac > 1e-6 and lo + 1 < len(self.levels):
            value *= 1 - frac
            value += frac * self._bilinear(face, s, t, lo + 1)
        return value
