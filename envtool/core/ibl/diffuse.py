"""Diffuse image-based lighting: irradiance cubes and order-2 spherical harmonics.

The irradiance cube holds ``E(n) / pi``, the radiance a white Lambertian
surface with normal ``n`` reflects:

    E(n) / pi = 1/pi integral L(l) (n.l)+ dl,

summed exactly over the texels of an area-filtered source level with their
exact solid angles (and divided by the sum of the weights over pi, which is 1
up to the quadrature error, so that a constant environment stays constant).

Spherical harmonics follow Ramamoorthi and Hanrahan (2001), "An efficient
representation for irradiance environment maps": the 9 real basis functions
in the order L00, L1-1, L10, L11, L2-2, L2-1, L20, L21, L22,

    Y00 = 0.282095
    Y1-1 = 0.488603 y     Y10 = 0.488603 z     Y11 = 0.488603 x
    Y2-2 = 1.092548 xy    Y2-1 = 1.092548 yz   Y21 = 1.092548 xz
    Y20 = 0.315392 (3 z^2 - 1)                 Y22 = 0.546274 (x^2 - y^2)

with ``x, y, z`` the world axes of ``docs/conventions.md`` (+Y up), the same
formulas three.js's ``SphericalHarmonics3`` evaluates. The irradiance
coefficients are ``A_l L_lm`` with ``A_0 = pi``, ``A_1 = 2 pi / 3``,
``A_2 = pi / 4``, so that ``E(n) = sum E_lm Y_lm(n)``.

Windowing against ringing (Sloan 2008, "Stupid spherical harmonics (SH)
tricks"; Sloan 2017, "Deringing spherical harmonics"): see ``sh_window``;
``sh_ringing`` measures what is left. Unwindowed, a single delta light rings
exactly to ``E = 1/4 + cos(g)/2 + 5/16 P2(cos g)`` (times the
light's power over pi), which dips to -0.0396 at ``cos g = -8/15`` against
1.0625 towards the light: 3.7 %.
"""

from __future__ import annotations

import numpy as np

from envtool.core import conventions
from envtool.core.ibl.chain import area_mip_chain
from envtool.errors import ParameterError

__all__ = [
    "SH_NAMES",
    "SH_WINDOWS",
    "BAND_OF",
    "LAMBERT_BANDS",
    "sh_basis",
    "sh_coefficients",
    "sh_irradiance",
    "sh_window",
    "sh_evaluate",
    "sh_ringing",
    "irradiance_cube",
    "cube_source_level",
]

SH_NAMES = ("L00", "L1-1", "L10", "L11", "L2-2", "L2-1", "L20", "L21", "L22")
BAND_OF = np.array([0, 1, 1, 1, 2, 2, 2, 2, 2])
#: Ramamoorthi and Hanrahan's A_l: the clamped cosine in SH, per band
LAMBERT_BANDS = np.array([np.pi, 2.0 * np.pi / 3.0, np.pi / 4.0])
SH_WINDOWS = ("none", "hann", "lanczos", "nonnegative")


def sh_basis(dirs: np.ndarray) -> np.ndarray:
    """The 9 real SH basis functions at unit directions ``(..., 3)``: ``(..., 9)``."""
    d = np.asarray(dirs, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack(
        [
            np.full_like(x, 0.282095),
            0.488603 * y,
            0.488603 * z,
            0.488603 * x,
            1.092548 * x * y,
            1.092548 * y * z,
            0.315392 * (3.0 * z * z - 1.0),
            1.092548 * x * z,
            0.546274 * (x * x - y * y),
        ],
        -1,
    )


def cube_source_level(faces: np.ndarray, size: int) -> np.ndarray:
    """The area mip of ``faces`` whose size is the largest at most ``size`` (or level 0)."""
    for level in area_mip_chain(faces):
        if level.shape[1] <= size:
            return level
    return level


def sh_coefficients(faces: np.ndarray, *, source_size: int = 128) -> np.ndarray:
    """The 9 SH coefficients of a cube map's radiance, by exact texel solid angles.

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``
        Linear radiance.
    source_size : int, keyword-only
        Integrate over the area mip at most this size (band 2 needs no more).

    Returns
    -------
    ndarray, shape ``(9, C)``, float64
        ``L_lm = sum L(d) Y_lm(d) omega(d)`` in the order of ``SH_NAMES``.

    References
    ----------
    Ramamoorthi and Hanrahan (2001), "An efficient representation for
    irradiance environment maps".
    """
    level = cube_source_level(np.asarray(faces, dtype=np.float32), source_size)
    n = level.shape[1]
    dirs = conventions.face_directions(n, dtype=np.float64).reshape(-1, 3)
    omega = np.tile(conventions.face_texel_solid_angles(n).ravel(), 6)
    basis = sh_basis(dirs) * omega[:, None]
    return basis.T @ level.reshape(-1, level.shape[3]).astype(np.float64)


def sh_window(window: str) -> np.ndarray:
    """Per-coefficient factors ``(9,)`` of a window against ringing.

    ``hann`` and ``lanczos`` are Sloan's (2008) windows of width 4 over the
    bands 0-2: ``(1 + cos(pi l / 4)) / 2`` and ``sinc(l / 4)``. ``nonnegative``
    scales the bands by ``(1, 3/4, 2/5)``: the irradiance kernel becomes
    ``3 (1 + cos g)^2 / (16 pi)``, which is nowhere negative, so the windowed
    irradiance of any non-negative environment is non-negative (no ringing at
    all, at the price of a wider lobe).
    """
    band = np.arange(3.0)
    if window == "none":
        factors = np.ones(3)
    elif window == "hann":
        factors = (1.0 + np.cos(np.pi * band / 4.0)) / 2.0
    elif window == "lanczos":
        factors = np.sinc(band / 4.0)
    elif window == "nonnegative":
        factors = np.array([1.0, 0.75, 0.4])
    else:
        raise ParameterError(f"unknown SH window {window!r}; use one of {', '.join(SH_WINDOWS)}")
    return factors[BAND_OF]


def sh_irradiance(radiance: np.ndarray, *, window: str = "none") -> np.ndarray:
    """Irradiance coefficients ``E_lm = w_l A_l L_lm`` of radiance coefficients ``(9, C)``."""
    scale = LAMBERT_BANDS[BAND_OF] * sh_window(window)
    return np.asarray(radiance, dtype=np.float64) * scale[:, None]


def sh_evaluate(coefficients: np.ndarray, dirs: np.ndarray) -> np.ndarray:
    """``sum c_lm Y_lm(d)`` at directions ``(..., 3)``: ``(..., C)``."""
    return sh_basis(dirs) @ np.asarray(coefficients, dtype=np.float64)


def sh_ringing(irradiance: np.ndarray, *, size: int = 16) -> float:
    """How far SH irradiance rings below zero: ``max(0, -min E) / max E``, over every channel.

    0 for a reconstruction that is nowhere negative; a bright sun with no
    windowing typically gives several percent.
    """
    dirs = conventions.face_directions(size, dtype=np.float64).reshape(-1, 3)
    e = sh_evaluate(irradiance, dirs)
    top = float(e.max())
    if top <= 0:
        return 0.0
    return max(0.0, -float(e.min())) / top


def irradiance_cube(
    faces: np.ndarray, *, size: int = 32, source_size: int = 32, block: int = 1 << 22
) -> np.ndarray:
    """Cube of ``E(n) / pi``: the radiance a white Lambertian surface reflects.

    Parameters
    ----------
    faces : ndarray, shape ``(6, N, N, C)``
        Linear radiance.
    size : int, keyword-only
        Face size of the result (default 32).
    source_size : int, keyword-only
        Integrate over the area mip at most this size: the cosine lobe is
        wide, so 32 holds its integral to about 1e-4 of a smooth environment.

    Returns
    -------
    ndarray, shape ``(6, size, size, C)``, float32

    References
    ----------
    Ramamoorthi and Hanrahan (2001); Karis (2013), the diffuse term of the
    split sum.
    """
    if int(size) < 1:
        raise ParameterError(f"the irradiance size must be at least 1, got {size}")
    level = cube_source_level(np.asarray(faces, dtype=np.float32), source_size)
    n = level.shape[1]
    channels = level.shape[3]
    src = conventions.face_directions(n, dtype=np.float32).reshape(-1, 3)
    omega = np.tile(conventions.face_texel_solid_angles(n).ravel(), 6).astype(np.float32)
    values = np.concatenate(
        [level.reshape(-1, channels), np.ones((src.shape[0], 1), np.float32)], 1
    )
    dirs = conventions.face_directions(int(size), dtype=np.float32).reshape(-1, 3)
    out = np.empty((dirs.shape[0], channels), np.float32)
    rows = max(1, block // src.shape[0])
    src_t = np.ascontiguousarray(src.T)
    for start in range(0, dirs.shape[0], rows):
        weight = np.maximum(dirs[start : start + rows] @ src_t, 0.0)
        weight *= omega
        acc = (weight @ values).astype(np.float64)
        out[start : start + rows] = acc[:, :channels] / np.maximum(acc[:, channels:], 1e-30)
    return out.reshape(6, int(size), int(size), channels)
