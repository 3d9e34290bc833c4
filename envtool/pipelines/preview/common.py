"""What the three preview pipelines share: exposure, inputs, memory limits, progress."""

from __future__ import annotations

import math
import os
from collections.abc import Callable

import numpy as np

from envtool.core._shared import arrays
from envtool.core.colour import MAX_EXPOSURE_EV, TONEMAP_CURVES
from envtool.errors import InvalidInputError, ParameterError

__all__ = [
    "MIDDLE_GREY",
    "MEMORY_LIMIT_BYTES",
    "TONEMAPS",
    "Progress",
    "auto_exposure_ev",
    "check_exposure",
    "check_memory",
    "as_rgb",
    "read_normal_map",
    "check_output",
    "background_grey",
]

#: display-linear grey the median of the source is exposed to (the 18% card of
#: photographic exposure; Reinhard et al. 2002 key the "middle grey" at 0.18)
MIDDLE_GREY = 0.18

#: a preview whose estimated peak memory passes this is refused before any work
MEMORY_LIMIT_BYTES = 6 * 2**30

#: tone curves the previews offer: convert's (envtool.core.colour.tonemap)
TONEMAPS = TONEMAP_CURVES

#: ``progress(done, total)``, called after each view
Progress = Callable[[int, int], None]

#: Rec. 709 luminance weights
_LUMA = np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)


def auto_exposure_ev(radiance: np.ndarray) -> float:
    """The exposure that shows the median luminance of ``radiance`` as middle grey.

    Parameters
    ----------
    radiance : ndarray, shape ``(..., 3)``, float, linear

    Returns
    -------
    float
        ``log2(0.18 / median(Y))`` in stops, with ``Y`` the Rec. 709 luminance of
        the finite texels (every texel counts once; a regular subsample of at
        most 2^18 texels of larger sources), rounded to 1/100 stop; 0 when
        the median is not positive (a black or empty source). The rule of a
        camera's averaging meter (and of Reinhard et al. 2002's key value):
        the typical texel lands on the 18% grey card, highlights above it clip
        or roll off with the tone curve.
    """
    values = np.asarray(radiance, dtype=np.float32).reshape(-1, radiance.shape[-1])[:, :3]
    # a regular subsample of at most 2^18 texels keeps it fast; the median barely moves
    step = max(1, values.shape[0] // (1 << 18))
    luminance = values[::step] @ _LUMA
    luminance = luminance[np.isfinite(luminance)]
    if luminance.size == 0:
        return 0.0
    median = arrays.median(luminance)
    if not median > 0:
        return 0.0
    return round(math.log2(MIDDLE_GREY / median), 2)


def check_exposure(exposure) -> float | None:
    """``None`` for ``"auto"`` (or None), else the exposure in stops, validated."""
    if exposure is None or (isinstance(exposure, str) and exposure.strip().lower() == "auto"):
        return None
    try:
        value = float(exposure)
    except (TypeError, ValueError):
        raise ParameterError(f"--exposure {exposure!r}: give a number of stops or 'auto'") from None
    if not math.isfinite(value) or abs(value) > MAX_EXPOSURE_EV:
        raise ParameterError(
            f"--exposure {exposure}: give a finite number of stops between "
            f"-{MAX_EXPOSURE_EV:g} and {MAX_EXPOSURE_EV:g} (or 'auto')"
        )
    return value


def check_tonemap(tonemap: str) -> str:
    if tonemap not in TONEMAPS:
        raise ParameterError(f"--tonemap {tonemap!r}: choose one of {', '.join(TONEMAPS)}")
    return tonemap


def check_size(size, *, low: int = 16, high: int = 4096) -> int:
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or not low <= size <= high:
        raise ParameterError(f"--size {size!r}: give a whole number of pixels from {low} to {high}")
    return int(size)


def check_memory(estimate: int, what: str) -> None:
    """Refuse work whose estimated peak memory passes :data:`MEMORY_LIMIT_BYTES`."""
    if estimate > MEMORY_LIMIT_BYTES:
        raise ParameterError(
            f"{what} would need about {estimate / 2**30:.1f} GiB of memory, more than the "
            f"{MEMORY_LIMIT_BYTES / 2**30:.0f} GiB a preview may use; choose a smaller --size "
            "or smaller inputs"
        )


def check_output(output, inputs) -> None:
    """Refuse a sheet path that is no PNG, cannot be written, or is one of the inputs."""
    from envtool.io.atomic import refuse_overwriting_inputs
    from envtool.io.sheets import check_sheet_path

    if output is None:
        return
    check_sheet_path(output)
    refuse_overwriting_inputs([output], [p for p in inputs if p is not None])


def as_rgb(pixels: np.ndarray) -> np.ndarray:
    """The first three channels, or the first channel three times (grey, grey + alpha)."""
    if pixels.shape[-1] >= 3:
        return pixels[..., :3]
    return np.repeat(pixels[..., :1], 3, axis=-1)


def read_normal_map(path: str | os.PathLike, convention: str) -> np.ndarray:
    """A tangent-space normal map as unit float32 vectors, OpenGL convention (green up)."""
    from envtool.core._shared.arrays import count_nonfinite
    from envtool.core.conventions import NORMAL_MAP_CONVENTIONS
    from envtool.io.images import read_image

    if convention not in NORMAL_MAP_CONVENTIONS:
        raise ParameterError(
            f"--normal-convention {convention!r}: choose one of {', '.join(NORMAL_MAP_CONVENTIONS)}"
        )
    encoded = read_image(path, colorspace="data").pixels
    if encoded.shape[2] < 3:
        raise InvalidInputError(
            f"a normal map needs 3 channels (RGB), this one has {encoded.shape[2]}",
            path=os.fspath(path),
        )
    rgb = encoded[..., :3]
    if count_nonfinite(rgb):
        bad = int(np.count_nonzero(~np.isfinite(rgb).all(axis=-1)))
        raise InvalidInputError(
            f"{bad} texels of the normal map are NaN or infinite", path=os.fspath(path)
        )
    # decode_normals' rule, normalize(2 c - 1) with zero read as +Z, kept in float32
    # (its float64 result costs 200 MiB for a 2K map); unit_vectors' arithmetic in place
    normals = np.asarray(rgb, np.float32) * np.float32(2.0) - np.float32(1.0)
    length = np.sqrt(np.einsum("...k,...k->...", normals, normals))
    short = length == 0
    length[short] = 1
    normals /= length[..., None]
    if short.any():
        flat = normals.reshape(-1, 3)
        candidates = np.flatnonzero(short)
        flat[candidates[~flat[candidates].any(axis=-1)]] = (0.0, 0.0, 1.0)
    normals[..., 1] *= np.float32(NORMAL_MAP_CONVENTIONS[convention])
    return normals


def background_grey(mask: np.ndarray, shading: np.ndarray, grey: float = 0.18) -> np.ndarray:
    """RGB picture of a grey shading on the mesh, ``grey`` off it."""
    return np.repeat(np.where(mask, shading, np.float32(grey))[..., None], 3, axis=-1).astype(
        np.float32
    )
