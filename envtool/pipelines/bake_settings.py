"""The options of ``bake-normals``, validated once before any file is read.

:func:`validate` turns keyword options into a frozen, picklable
:class:`BakeSettings` (it crosses process boundaries in a batch) or raises a
one-line :class:`envtool.errors.ParameterError`; the helpers here turn settings
and an image into what the core needs.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

from envtool.errors import InvalidInputError, ParameterError
from envtool.io.formats import DEFAULT_EXR_COMPRESSION, DEFAULT_PNG_LEVEL
from envtool.pipelines.limits import finite_number

__all__ = [
    "BakeSettings",
    "validate",
    "strengths",
    "select_channel",
    "terrace_warning",
    "OUTPUT_BITS",
    "CHANNELS",
    "DEFAULT_PNG_LEVEL",
    "DEFAULT_EXR_COMPRESSION",
]

#: output extension -> (allowed bits, default bits); 32 and 16 mean float for EXR
OUTPUT_BITS = {
    ".png": ((8, 16), 8),
    ".tif": ((8, 16, 32), 8),
    ".tiff": ((8, 16, 32), 8),
    ".jpg": ((8,), 8),
    ".jpeg": ((8,), 8),
    ".exr": ((16, 32), 32),
}
CHANNELS = ("r", "g", "b", "a", "luma")
#: Rec. 709 luma weights, applied to the stored (data) values.
LUMA = (0.2126, 0.7152, 0.0722)
#: warn about terracing when one quantisation step tilts a normal by more than this
TERRACE_WARNING_DEG = 1.0


@dataclass(frozen=True)
class BakeSettings:
    """The validated options of a bake (picklable, for batches)."""

    strength: float | None
    height_range: float | None
    texel_size: tuple[float, float] | None
    surface_size: tuple[float, float] | None
    match: str | None
    invert: bool
    kernel: str
    wrap: str
    convention: str
    channel: str | None
    prefilter: float | None
    bits: int
    raw: bool
    compression: str | None
    fix_nonfinite: bool


def _pair(value, option: str) -> tuple[float, float]:
    if isinstance(value, (int, float, str)):
        number = finite_number(value, option)
        return number, number
    try:
        a, b = value
    except (TypeError, ValueError):
        raise ParameterError(f"{option} must be a number or a pair, got {value!r}") from None
    return finite_number(a, option), finite_number(b, option)


def validate(
    output,
    *,
    strength=None,
    height_range=None,
    texel_size=None,
    surface_size=None,
    match=None,
    invert=False,
    kernel="central",
    wrap="repeat",
    normal_convention="opengl",
    channel=None,
    prefilter=None,
    bits=None,
    raw=False,
    compression=None,
    fix_nonfinite=False,
) -> BakeSettings:
    """Check every option of :func:`envtool.pipelines.bake_normals.bake_normals`."""
    from envtool.core.conventions import NORMAL_MAP_CONVENTIONS
    from envtool.core.normals.edges import WRAP_MODES
    from envtool.core.normals.height import KERNELS
    from envtool.io.images import EXR_COMPRESSIONS

    if kernel not in KERNELS:
        raise ParameterError(f"--kernel {kernel!r} is unknown; use one of {', '.join(KERNELS)}")
    if wrap not in WRAP_MODES:
        raise ParameterError(f"--wrap {wrap!r} is unknown; use one of {', '.join(WRAP_MODES)}")
    if normal_convention not in NORMAL_MAP_CONVENTIONS:
        raise ParameterError(
            f"--normal-convention {normal_convention!r} is unknown; use one of "
            f"{', '.join(NORMAL_MAP_CONVENTIONS)}"
        )
    if channel is not None and channel not in CHANNELS:
        raise ParameterError(f"--channel {channel!r} is unknown; use one of {', '.join(CHANNELS)}")
    physical = height_range is not None or texel_size is not None or surface_size is not None
    given = [
        name
        for name, on in (
            ("--strength", strength is not None),
            ("--height-range", physical),
            ("--match", match is not None),
        )
        if on
    ]
    if len(given) > 1:
        raise ParameterError(f"give one of {' and '.join(given)}, not both")
    k = None
    if strength is not None:
        k = finite_number(strength, "--strength", allow_inf=True)
        if k < 0:
            raise ParameterError(f"--strength must be > 0, got {strength!r}; use --invert to flip")
        if k == 0:
            raise ParameterError(
                "--strength 0 gives a flat map whatever the heights; give a strength > 0"
            )
    hr = ts = ss = None
    if physical:
        if height_range is None:
            raise ParameterError("--texel-size and --surface-size need --height-range")
        if (texel_size is None) == (surface_size is None):
            raise ParameterError(
                "--height-range needs exactly one of --texel-size and --surface-size"
            )
        hr = finite_number(height_range, "--height-range")
        if hr <= 0:
            raise ParameterError(f"--height-range must be > 0, got {height_range!r}")
        if texel_size is not None:
            ts = _pair(texel_size, "--texel-size")
            if min(ts) <= 0:
                raise ParameterError(f"--texel-size must be > 0, got {texel_size!r}")
        else:
            if isinstance(surface_size, (int, float, str)):
                raise ParameterError(
                    f"--surface-size must be WIDTHxHEIGHT (e.g. 2x2), got {surface_size!r}"
                )
            ss = _pair(surface_size, "--surface-size")
            if min(ss) <= 0:
                raise ParameterError(f"--surface-size must be > 0, got {surface_size!r}")
    if match is not None:
        match = os.fspath(match)
        if not os.path.isfile(match):
            raise InvalidInputError(
                "the reference normal map does not exist; check the path", path=match
            )
    sigma = None
    if prefilter is not None:
        sigma = finite_number(prefilter, "--prefilter")
        if sigma < 0:
            raise ParameterError(f"--prefilter must be >= 0 (texels), got {prefilter!r}")
        if sigma > 65536:
            raise ParameterError(
                f"--prefilter {prefilter} is wider than any map envtool reads; 1 to 2 texels "
                "smooth 8-bit terraces"
            )
    ext = Path(os.fspath(output)).suffix.lower()
    if ext not in OUTPUT_BITS:
        raise ParameterError(
            f"cannot tell the output format from {os.fspath(output)!r}; use one of "
            f"{', '.join(sorted(OUTPUT_BITS))}"
        )
    allowed, default_bits = OUTPUT_BITS[ext]
    if bits is None:
        out_bits = default_bits
    else:
        try:
            out_bits = int(bits)
        except (TypeError, ValueError):
            raise ParameterError(f"--bits must be 8, 16 or 32, got {bits!r}") from None
        if out_bits not in allowed:
            raise ParameterError(
                f"--bits {bits} is not possible for {ext} output; use one of "
                f"{', '.join(map(str, allowed))}"
            )
    if raw and not (ext == ".exr" or out_bits == 32):
        raise ParameterError("--raw needs a float output (.exr, or .tif with --bits 32)")
    comp = _compression(compression, ext, EXR_COMPRESSIONS)
    return BakeSettings(
        strength=k,
        height_range=hr,
        texel_size=ts,
        surface_size=ss,
        match=match,
        invert=bool(invert),
        kernel=kernel,
        wrap=wrap,
        convention=normal_convention,
        channel=channel,
        prefilter=sigma,
        bits=out_bits,
        raw=bool(raw),
        compression=comp,
        fix_nonfinite=bool(fix_nonfinite),
    )


def _compression(value, ext: str, exr_methods) -> str | None:
    """The compression for ``ext``: a zlib level for PNG, a method for EXR, none elsewhere."""
    if ext == ".png":
        if value is None:
            return str(DEFAULT_PNG_LEVEL)
        text = str(value).strip()
        if not (text.isdigit() and 0 <= int(text) <= 9):
            raise ParameterError(f"--compression for .png is a zlib level 0-9, got {value!r}")
        return str(int(text))
    if ext == ".exr":
        if value is None:
            return DEFAULT_EXR_COMPRESSION
        if value not in exr_methods:
            raise ParameterError(
                f"--compression {value!r} is not an EXR method; use one of {', '.join(exr_methods)}"
            )
        return str(value)
    if value is not None:
        raise ParameterError(f"--compression applies to .png and .exr output, not {ext}")
    return None


def strengths(settings: BakeSettings, shape: tuple[int, int]) -> tuple[float, float]:
    """``(kx, ky)`` from the settings for a map of ``shape`` ``(H, W)`` (default 1)."""
    from envtool.core.normals.strength import strength_from_physical

    s = settings
    if s.height_range is not None:
        return strength_from_physical(
            s.height_range, shape=shape, texel_size=s.texel_size, surface_size=s.surface_size
        )
    k = 1.0 if s.strength is None else s.strength
    return k, k


def select_channel(image, channel: str | None, path: str):
    """The heights of ``image`` and the name of the channel they came from."""
    import numpy as np

    px = image.pixels
    nch = px.shape[2]
    alpha = image.alpha_channel
    colour = [c for c in range(nch) if c != alpha]
    if channel is None:
        channel = "luma" if len(colour) >= 3 else "r"
        if channel == "r" and colour:
            return px[:, :, colour[0]], "grey" if len(colour) == 1 else "r"
    if channel == "luma":
        if len(colour) < 3:
            return px[:, :, colour[0] if colour else 0], "grey"
        h = np.multiply(px[:, :, colour[0]], np.float32(LUMA[0]))
        h += np.float32(LUMA[1]) * px[:, :, colour[1]]
        h += np.float32(LUMA[2]) * px[:, :, colour[2]]
        return h, "luma"
    if channel == "a":
        if alpha is None:
            raise InvalidInputError("--channel a: the image has no alpha channel", path=path)
        return px[:, :, alpha], "a"
    index = "rgb".index(channel)
    if index >= len(colour):
        raise InvalidInputError(
            f"--channel {channel}: the image has only {len(colour)} colour channel(s)", path=path
        )
    return px[:, :, colour[index]], channel


def terrace_warning(bits: int, strength: tuple[float, float], kernel: str) -> str | None:
    """The warning for integer heights whose quantisation step shows as terraces, or None."""
    from envtool.core.normals.strength import quantisation_step_tilt

    tilt = math.degrees(quantisation_step_tilt(bits, strength, kernel))
    if tilt <= TERRACE_WARNING_DEG:
        return None
    k = max(abs(strength[0]), abs(strength[1]))
    return (
        f"{bits}-bit heights at strength {k:g}: one height step tilts the normal by "
        f"{tilt:.2g} degrees, which shows as terraces on smooth slopes; a 16-bit or float "
        "height map avoids them (--prefilter hides them but blurs real detail, see "
        "docs/bake-normals.md)"
    )
