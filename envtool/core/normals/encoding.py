"""Normal maps as colours: encoding, decoding, the green sign and two-channel maps.

A tangent-space normal ``n`` in ``[-1, 1]^3`` is stored as ``(n + 1) / 2``
(``envtool.core.conventions``: OpenGL stores y up the image, DirectX its
negation, so changing convention is ``g' = 1 - g`` on the stored values).
Two-channel (BC5-style) maps keep only x and y; z is rebuilt on reading as
``sqrt(1 - x^2 - y^2)``, as the shaders of Unreal, Unity and Godot do for BC5.
Everything here is pure numpy.
"""

from __future__ import annotations

import numpy as np

from envtool.core import conventions
from envtool.errors import ParameterError

__all__ = [
    "encode_normals",
    "decode_normals",
    "angular_error",
    "flip_green",
    "reconstruct_z",
    "tilt_degrees",
    "convention_flip_needed",
]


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


def convention_flip_needed(source: str, target: str) -> bool:
    """True when the green channel must be flipped to go from ``source`` to ``target``.

    Parameters
    ----------
    source, target : {"opengl", "directx"}

    Raises
    ------
    ParameterError
        An unknown convention name.
    """
    signs = []
    for name in (source, target):
        if name not in conventions.NORMAL_MAP_CONVENTIONS:
            raise ParameterError(
                f"unknown normal-map convention {name!r}; use one of "
                f"{', '.join(conventions.NORMAL_MAP_CONVENTIONS)}"
            )
        signs.append(conventions.NORMAL_MAP_CONVENTIONS[name])
    return signs[0] != signs[1]


def flip_green(encoded, *, out=None) -> np.ndarray:
    """OpenGL <-> DirectX on stored values: ``g' = 1 - g``, the other channels unchanged.

    Parameters
    ----------
    encoded : ndarray, shape ``(..., C)``, ``C >= 2``, float in ``[0, 1]``
        A normal map as read from a file (channel 1 is green).
    out : ndarray, optional
        Where to write (may be ``encoded`` itself).

    Returns
    -------
    ndarray, same shape and dtype

    Notes
    -----
    Exact on integer codes: a code ``c`` of ``b`` bits reads as ``c / m``
    (``m = 2^b - 1``); ``1 - c / m`` rounds back (``rint(v m)``) to ``m - c``
    for every code, as ``g' = 255 - g`` in 8 bits. The flip is its own inverse.
    """
    encoded = np.asarray(encoded)
    if encoded.ndim < 1 or encoded.shape[-1] < 2:
        raise ParameterError(f"a normal map needs at least 2 channels, got shape {encoded.shape}")
    if out is None:
        out = np.array(encoded, copy=True)
    elif out is not encoded:
        out[...] = encoded
    np.subtract(out.dtype.type(1), out[..., 1], out=out[..., 1])
    return out


def reconstruct_z(encoded_xy) -> np.ndarray:
    """Unit normals from the two stored channels of a BC5-style map.

    Parameters
    ----------
    encoded_xy : array_like, shape ``(..., >=2)``, float in ``[0, 1]``
        Channels 0 and 1 are the stored x and y; any others are ignored.

    Returns
    -------
    ndarray, shape ``(..., 3)``, float32
        ``x = 2 r - 1``, ``y = 2 g - 1``, ``z = sqrt(max(0, 1 - x^2 - y^2))``;
        where ``x^2 + y^2 > 1`` (quantisation, or a map that was never unit)
        ``(x, y)`` is scaled onto the unit circle and ``z = 0``.
    """
    c = np.asarray(encoded_xy, dtype=np.float32)
    if c.ndim < 1 or c.shape[-1] < 2:
        raise ParameterError(f"a two-channel normal map needs 2 channels, got shape {c.shape}")
    n = np.empty(c.shape[:-1] + (3,), dtype=np.float32)
    np.multiply(c[..., :2], np.float32(2), out=n[..., :2])
    n[..., :2] -= np.float32(1)
    r2 = np.einsum("...k,...k->...", n[..., :2], n[..., :2])
    over = r2 > 1
    if over.any():
        n[over, :2] /= np.sqrt(r2[over])[:, None]
        r2[over] = 1
    np.sqrt(np.float32(1) - r2, out=n[..., 2])
    return n


def tilt_degrees(normals) -> np.ndarray:
    """Angle of each normal from the surface normal ``(0, 0, 1)``, in degrees.

    Parameters
    ----------
    normals : array_like, shape ``(..., 3)``, unit vectors

    Returns
    -------
    ndarray, shape ``(...)``, float64, in ``[0, 180]``
        ``atan2(sqrt(x^2 + y^2), z)`` (accurate near 0, unlike ``acos(z)``).
    """
    n = np.asarray(normals)
    x = n[..., 0].astype(np.float64)
    y = n[..., 1].astype(np.float64)
    return np.degrees(np.arctan2(np.hypot(x, y), n[..., 2].astype(np.float64)))
