"""A cube map at another face size, seamless across face edges."""

from __future__ import annotations

import numpy as np

from envtool.core import conventions
from envtool.core.cube import sampling
from envtool.core.cube.projections import ResampleFilter, area_weights, choose_filter
from envtool.errors import InvalidInputError, ParameterError

__all__ = ["resize_cube"]


def resize_cube(faces, size: int, *, filter: ResampleFilter = "auto") -> np.ndarray:
    """Resample a cube map to faces of ``size`` texels.

    Each new texel centre is looked up in the old cube along its direction
    (lookups cross face edges, :func:`envtool.core.cube.sampling.sample_cube`),
    or, for the area filter, the mean of ``k x k`` such lookups weighted by
    their exact solid angles (``projections.area_weights``).

    Parameters
    ----------
    faces : array_like, shape ``(6, N, N, C)``
        Float, linear light (premultiplied alpha if any).
    size : int
        The new face size.
    filter : {"auto", "nearest", "bilinear", "bicubic", "area"}, keyword-only
        ``auto``: area when shrinking by more than ``projections.AREA_RATIO``,
        else bilinear (``projections.choose_filter``).

    Returns
    -------
    ndarray, shape ``(6, size, size, C)``, float32
        ``faces`` itself (as float32) when ``size == N``.

    Raises
    ------
    InvalidInputError
        ``faces`` is not ``(6, N, N, C)``.
    ParameterError
        ``size`` is not a positive integer, or an unknown filter.

    References
    ----------
    The texel solid angles are the closed form of a face-plane rectangle's
    solid angle (Driscoll 2012, "Cubemap texel solid angle"), as cmft uses.
    """
    cube = np.asarray(faces)
    if cube.ndim == 3:
        cube = cube[..., None]
    if cube.ndim != 4 or cube.shape[0] != 6 or cube.shape[1] != cube.shape[2]:
        raise InvalidInputError(f"a cube map must be (6, N, N, C), got {cube.shape}")
    if isinstance(size, bool) or int(size) != size or size < 1:
        raise ParameterError(f"size must be a positive integer, got {size!r}")
    cube = np.ascontiguousarray(cube, dtype=np.float32)
    size = int(size)
    if size == cube.shape[1]:
        return cube
    method, k = choose_filter(filter, cube.shape[1] / size)
    tap = "bilinear" if method == "area" else method
    dirs = conventions.face_directions(size * k)
    padded = sampling.pad_cube(cube, 2)
    out = sampling.sample_cube(cube, dirs, filter=tap, padded=padded)
    if k > 1:
        w = area_weights(size, k)
        out = np.einsum("faibjc,aibj->fabc", out.reshape(6, size, k, size, k, -1), w)
    return np.ascontiguousarray(out, dtype=np.float32)
