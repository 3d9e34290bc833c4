"""What lies beyond the edges of a height map, and the checks every normals function shares.

A height map is a 2-D array; beyond its edges it is tiled (``repeat``), its edge
texel repeated (``clamp``) or reflected about its edge texels (``mirror``,
whole-sample symmetric: ``h[-1] = h[1]``), as OpenGL's ``GL_REPEAT``,
``GL_CLAMP_TO_EDGE`` and (for the mirror, the sample-centred variant) SciPy's
``mode="mirror"``.
"""

from __future__ import annotations

from typing import Literal, cast

import numpy as np

from envtool.errors import InvalidInputError, ParameterError

__all__ = [
    "WRAP_MODES",
    "DEFAULT_WRAP",
    "WrapMode",
    "check_wrap",
    "as_height",
    "wrap_indices",
    "padded_rows",
    "CHUNK_ELEMENTS",
]

WrapMode = Literal["repeat", "clamp", "mirror"]
WRAP_MODES: tuple[str, ...] = ("repeat", "clamp", "mirror")
DEFAULT_WRAP: WrapMode = "repeat"
#: Texels per chunk of rows: temporaries stay ~a few MB whatever the image size.
CHUNK_ELEMENTS = 1 << 19


def check_wrap(wrap: str) -> WrapMode:
    """``wrap`` if it is one of :data:`WRAP_MODES`, else :class:`ParameterError`."""
    if wrap not in WRAP_MODES:
        raise ParameterError(f"unknown wrap mode {wrap!r}; use one of {', '.join(WRAP_MODES)}")
    return cast(WrapMode, wrap)


def as_height(height) -> np.ndarray:
    """A height map as a 2-D float array (float64 stays float64, the rest becomes float32).

    Raises
    ------
    InvalidInputError
        Not a non-empty ``(H, W)`` or ``(H, W, 1)`` array of numbers.
    """
    h = np.asarray(height)
    if h.ndim == 3 and h.shape[2] == 1:
        h = h[:, :, 0]
    if h.ndim != 2:
        raise InvalidInputError(
            f"a height map must be a 2-D array (H, W) or (H, W, 1), got shape {h.shape}"
        )
    if h.shape[0] < 1 or h.shape[1] < 1:
        raise InvalidInputError(f"the height map is empty (shape {h.shape})")
    if h.dtype != np.float64:
        if not (np.issubdtype(h.dtype, np.number) or h.dtype == np.bool_):
            raise InvalidInputError(f"heights must be numbers, got dtype {h.dtype}")
        if h.dtype != np.float32:
            h = h.astype(np.float32)
    return h


def wrap_indices(idx: np.ndarray, n: int, wrap: str) -> np.ndarray:
    """Map integer indices (possibly outside ``[0, n)``) into ``[0, n)``."""
    if wrap == "repeat":
        return np.mod(idx, n)
    if wrap == "clamp":
        return np.clip(idx, 0, n - 1)
    # mirror: whole-sample symmetric (-1 -> 1), period 2 (n - 1)
    if n == 1:
        return np.zeros_like(idx)
    period = 2 * (n - 1)
    m = np.mod(idx, period)
    return np.where(m >= n, period - m, m)


def padded_rows(h: np.ndarray, r0: int, r1: int, wrap: str, pad: int, out: np.ndarray):
    """Rows ``r0 - pad .. r1 + pad`` of ``h`` with ``pad`` columns each side."""
    H, W = h.shape
    rows = wrap_indices(np.arange(r0 - pad, r1 + pad), H, wrap)
    cols = wrap_indices(np.concatenate([np.arange(-pad, 0), np.arange(W, W + pad)]), W, wrap)
    inner = r0 - pad >= 0 and r1 + pad <= H
    if inner:
        out[:, pad : pad + W] = h[r0 - pad : r1 + pad]
    else:
        np.take(h, rows, axis=0, out=out[:, pad : pad + W])
    if pad:
        sub = h[np.ix_(rows, cols)]
        out[:, :pad] = sub[:, :pad]
        out[:, pad + W :] = sub[:, pad:]
    return out
