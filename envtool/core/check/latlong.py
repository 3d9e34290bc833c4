"""Rules for lat-long (equirectangular) maps.

The seam and pole measures work in the perceptual domain of the cube seam
check (:func:`envtool.core.cube.seams.perceptual`: exposure-normalised,
Reinhard-compressed colour) and walk the image in row blocks, so a 6000 x 3000
panorama needs no full-size float64 copy: the exposure is the median over a
fixed-stride sample of about 65,000 texels, and every other figure is a sum
over rows, which blocks add up exactly.
"""

from __future__ import annotations

import numpy as np

from envtool.core._shared.arrays import median
from envtool.core.check.common import (
    allowed_size_result,
    count_negative,
    count_nonfinite,
    power_of_two_result,
    row_blocks,
)
from envtool.core.check.registry import RuleResult, result, rule, threshold_of
from envtool.core.cube.seams import SEAM_FLOOR

__all__ = [
    "latlong_statistics",
    "latlong_seam_ratio",
    "latlong_pole_spread",
    "rule_latlong_aspect",
    "rule_latlong_size",
    "rule_latlong_power_of_two",
    "rule_latlong_finite",
    "rule_latlong_non_negative",
    "rule_latlong_seam",
    "rule_latlong_poles",
    "latlong_rules",
]


def _colour(x: np.ndarray, alpha_channel: int | None) -> list[int]:
    c = x.shape[-1]
    return [i for i in range(c) if i != alpha_channel] or list(range(c))


def _exposure(x: np.ndarray, keep: list[int], lut: np.ndarray | None) -> float:
    h, w = x.shape[:2]
    step = max(1, int(np.sqrt(h * w / 65536)))
    sample = x[::step, ::step][..., keep]
    if lut is not None:
        sample = lut[_codes(sample, lut)]
    sample = np.maximum(sample.astype(np.float64), 0.0)
    sample = np.where(np.isfinite(sample), sample, 0.0).mean(axis=-1)
    m = median(sample)
    if not m > 0:
        m = float(sample.mean())
    return m if m > 0 else 1.0


def _codes(values: np.ndarray, lut: np.ndarray) -> np.ndarray:
    # the integer code of stored values code / (2^b - 1); clipped so a value
    # outside [0, 1] (a float array passed by a caller) cannot index past the table
    top = len(lut) - 1
    scaled = values * np.float32(top)
    np.clip(scaled, 0, top, out=scaled)
    scaled += np.float32(0.5)
    return scaled.astype(np.int32)


def _tone(x: np.ndarray, keep: list[int], lut: np.ndarray | None):
    # block -> perceptual values p = y / (1 + y), y = max(linear, 0) / exposure
    m = np.float32(_exposure(x, keep, lut))
    if lut is None:

        def tone(block):
            y = np.maximum(block[..., keep].astype(np.float32), 0.0) / m
            return y / (1.0 + y)

        return tone
    y = np.maximum(lut.astype(np.float32), 0.0) / m
    toned = (y / (1.0 + y)).astype(np.float32)
    return lambda block: np.take(toned, _codes(block[..., keep], lut))


def latlong_statistics(
    pixels: np.ndarray, *, alpha_channel: int | None = None, codes_lut: np.ndarray | None = None
) -> tuple[float, float]:
    """:func:`latlong_seam_ratio` and :func:`latlong_pole_spread` in one pass of row blocks.

    Parameters
    ----------
    pixels : ndarray, shape ``(H, W, C)``, float, finite, ``W >= 2``
        Linear colour; or, with ``codes_lut``, the stored values of an integer
        file (``code / (2^b - 1)``).
    codes_lut : ndarray, shape ``(2^b,)``, optional
        Linear value of every code (:func:`envtool.core.colour.srgb_code_lut`):
        then no decoded copy of the image is made; each block is looked up in
        the table of perceptual values of the codes.
    """
    x = np.asarray(pixels)
    keep = _colour(x, alpha_channel)
    tone = _tone(x, keep, codes_lut)
    h, w = x.shape[:2]
    c = len(keep)
    cross = inner = 0.0
    total = np.zeros(c)
    squares = np.zeros(c)
    for rows in row_blocks(h, w * x.shape[-1]):
        p = tone(x[rows])
        cross += float(np.abs(p[:, 0] - p[:, -1]).sum(dtype=np.float64))
        inner += float(np.abs(p[:, 1:] - p[:, :-1]).sum(dtype=np.float64))
        flat = p.reshape(-1, c)
        total += flat.sum(axis=0, dtype=np.float64)
        squares += np.einsum("ij,ij->j", flat, flat, dtype=np.float64)
    seam = (cross / (h * c)) / (inner / (h * max(1, w - 1) * c) + SEAM_FLOOR)
    count = h * w
    mean = total / count
    s_img = float(np.mean(np.sqrt(np.maximum(squares / count - mean * mean, 0.0))))
    s_top = float(np.mean(np.std(tone(x[:1])[0].astype(np.float64), axis=0)))
    s_bot = float(np.mean(np.std(tone(x[-1:])[0].astype(np.float64), axis=0)))
    return seam, max(s_top, s_bot) / (s_img + SEAM_FLOOR)


def latlong_seam_ratio(pixels: np.ndarray, *, alpha_channel: int | None = None) -> float:
    """Jump across the u seam relative to the jumps between neighbouring columns.

    Parameters
    ----------
    pixels : ndarray, shape ``(H, W, C)``, float, linear, finite, ``W >= 3``

    Returns
    -------
    float
        ``mean |p[:, 0] - p[:, W-1]| / (mean |p[:, j] - p[:, j+1]| + 1e-3)``
        (means over rows, channels and ``j = 0 .. W-2``) in the perceptual
        domain. About 1 for a full 360 degree panorama, far above 1 when the
        two ends do not meet (a cropped or shifted-by-part panorama).
    """
    return latlong_statistics(pixels, alpha_channel=alpha_channel)[0]


def latlong_pole_spread(pixels: np.ndarray, *, alpha_channel: int | None = None) -> float:
    """How far the top and bottom rows are from constant, relative to the image.

    Returns
    -------
    float
        ``max(s_top, s_bottom) / (s_image + 1e-3)`` with ``s`` the standard
        deviation over texels (averaged over channels) in the perceptual
        domain. Every texel of a pole row sees nearly the same direction, so
        this is near 0 for a lat-long map and near 1 for an image that is not
        one (a photograph that happens to be 2:1).
    """
    return latlong_statistics(pixels, alpha_channel=alpha_channel)[1]


@rule("latlong.aspect", figure="width / height - 2")
def rule_latlong_aspect(height: int, width: int) -> RuleResult:
    """The width is exactly twice the height (360 x 180 degrees)."""
    h, w = int(height), int(width)
    dev = w / h - 2.0 if h > 0 else float("inf")
    ok = h > 0 and w == 2 * h
    return result("latlong.aspect", ok, dev, 0, f"{w} x {h} is {'' if ok else 'not '}2:1")


@rule("latlong.size", figure="height (passes when allowed by the configured sizes)")
def rule_latlong_size(height: int, *, sizes=None, max_size=None) -> RuleResult:
    """The height is one of the configured sizes and at most the largest."""
    return allowed_size_result("latlong.size", height, sizes=sizes, max_size=max_size)


@rule("latlong.power_of_two", figure="height (only when configured)")
def rule_latlong_power_of_two(height: int) -> RuleResult:
    """The height is a power of two."""
    return power_of_two_result("latlong.power_of_two", height)


@rule("latlong.finite", figure="number of NaN or infinite samples")
def rule_latlong_finite(pixels: np.ndarray) -> RuleResult:
    """No NaN or infinite sample."""
    return count_nonfinite("latlong.finite", pixels)


@rule("latlong.non_negative", figure="number of negative colour samples", severity="warning")
def rule_latlong_non_negative(
    pixels: np.ndarray, *, alpha_channel: int | None = None
) -> RuleResult:
    """No negative colour sample."""
    return count_negative("latlong.non_negative", pixels, alpha_channel=alpha_channel)


@rule(
    "latlong.seam",
    figure="u-seam ratio: mean |first - last column| / (mean |column j - column j+1| + 1e-3)",
    threshold=3.0,
)
def rule_latlong_seam(
    pixels: np.ndarray,
    *,
    threshold: float | None = None,
    alpha_channel: int | None = None,
    ratio: float | None = None,
) -> RuleResult:
    """The first and last columns meet (see latlong_seam_ratio).

    ``ratio``: the figure when already measured (:func:`latlong_statistics`).
    """
    t = threshold_of(None, "latlong.seam") if threshold is None else float(threshold)
    if pixels.shape[1] < 3:
        return result("latlong.seam", True, float("nan"), t, "too narrow to measure")
    r = latlong_seam_ratio(pixels, alpha_channel=alpha_channel) if ratio is None else ratio
    ok = r <= t
    return result(
        "latlong.seam",
        ok,
        r,
        t,
        f"u-seam ratio {r:.3g} {'<=' if ok else '>'} {t:g}"
        + ("" if ok else ": the left and right edges do not meet"),
    )


@rule(
    "latlong.poles",
    figure="worst pole-row spread / image spread",
    threshold=0.5,
    severity="warning",
)
def rule_latlong_poles(
    pixels: np.ndarray,
    *,
    threshold: float | None = None,
    alpha_channel: int | None = None,
    spread: float | None = None,
) -> RuleResult:
    """The pole rows are nearly constant (see latlong_pole_spread).

    ``spread``: the figure when already measured (:func:`latlong_statistics`).
    """
    t = threshold_of(None, "latlong.poles") if threshold is None else float(threshold)
    s = latlong_pole_spread(pixels, alpha_channel=alpha_channel) if spread is None else spread
    ok = s <= t
    return result(
        "latlong.poles",
        ok,
        s,
        t,
        f"pole-row spread {s:.3g} of the image's {'<=' if ok else '>'} {t:g}"
        + ("" if ok else ": is this really a lat-long map?"),
    )


def latlong_rules(
    pixels: np.ndarray,
    *,
    alpha_channel: int | None = None,
    codes_lut: np.ndarray | None = None,
    power_of_two: bool = False,
    sizes=None,
    max_size=None,
    thresholds: dict | None = None,
    skip=(),
) -> list[RuleResult]:
    """All lat-long rules on one image ``(H, W, C)``, in registry order.

    Parameters
    ----------
    pixels : ndarray, shape ``(H, W, C)``, float
        Linear colour; with ``codes_lut``, the stored values of an 8/16-bit file.
    codes_lut : ndarray, optional
        Linear value of every integer code (an integer file: no NaN and no
        negative sample can be stored, so those rules pass without a scan).

    The seam and pole rules see non-finite samples as 0 (a copy is made only
    when there are any) and share one pass over the image.
    """
    x = np.asarray(pixels)
    h, w = x.shape[:2]
    out = []
    if "latlong.aspect" not in skip:
        out.append(rule_latlong_aspect(h, w))
    if power_of_two and "latlong.power_of_two" not in skip:
        out.append(rule_latlong_power_of_two(h))
    if (sizes or max_size is not None) and "latlong.size" not in skip:
        out.append(rule_latlong_size(h, sizes=sizes, max_size=max_size))
    if codes_lut is not None:
        finite = result("latlong.finite", True, 0, 0, "all samples finite (an integer file)")
        negative = result(
            "latlong.non_negative", True, 0, 0, "no negative samples (an integer file)"
        )
    else:
        finite = rule_latlong_finite(x)
        negative = None
    if "latlong.finite" not in skip:
        out.append(finite)
    if "latlong.non_negative" not in skip:
        out.append(negative or rule_latlong_non_negative(x, alpha_channel=alpha_channel))
    if not finite.passed:
        x = np.where(np.isfinite(x), x, 0).astype(x.dtype)
    wanted = {"latlong.seam", "latlong.poles"} - set(skip)
    if wanted and w >= 2:
        seam, spread = latlong_statistics(x, alpha_channel=alpha_channel, codes_lut=codes_lut)
    else:
        seam = spread = float("nan")
    if "latlong.seam" in wanted:
        out.append(
            rule_latlong_seam(
                x,
                threshold=threshold_of(thresholds, "latlong.seam"),
                alpha_channel=alpha_channel,
                ratio=seam,
            )
        )
    if "latlong.poles" in wanted:
        out.append(
            rule_latlong_poles(
                x,
                threshold=threshold_of(thresholds, "latlong.poles"),
                alpha_channel=alpha_channel,
                spread=spread,
            )
        )
    return out
