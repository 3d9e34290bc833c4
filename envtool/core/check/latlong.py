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


def _exposure(x: np.ndarray, keep: list[int]) -> float:
    h, w = x.shape[:2]
    step = max(1, int(np.sqrt(h * w / 65536)))
    sample = np.maximum(x[::step, ::step][..., keep].astype(np.float64), 0.0)
    sample = np.where(np.isfinite(sample), sample, 0.0).mean(axis=-1)
    m = float(np.median(sample))
    if not m > 0:
        m = float(sample.mean())
    return m if m > 0 else 1.0


def _toned(block: np.ndarray, keep: list[int], m: float) -> np.ndarray:
    y = np.maximum(block[..., keep].astype(np.float32), 0.0) / np.float32(m)
    return y / (1.0 + y)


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
    x = np.asarray(pixels)
    keep = _colour(x, alpha_channel)
    m = _exposure(x, keep)
    h, w = x.shape[:2]
    cross = inner = 0.0
    for rows in row_blocks(h, w * len(keep)):
        p = _toned(x[rows], keep, m)
        cross += float(np.abs(p[:, 0] - p[:, -1]).sum(dtype=np.float64))
        inner += float(np.abs(np.diff(p, axis=1)).sum(dtype=np.float64))
    c = len(keep)
    return (cross / (h * c)) / (inner / (h * (w - 1) * c) + SEAM_FLOOR)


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
    x = np.asarray(pixels)
    keep = _colour(x, alpha_channel)
    m = _exposure(x, keep)
    h, w = x.shape[:2]
    total = np.zeros(len(keep))
    squares = np.zeros(len(keep))
    for rows in row_blocks(h, w * len(keep)):
        p = _toned(x[rows], keep, m).reshape(-1, len(keep)).astype(np.float64)
        total += p.sum(axis=0)
        squares += (p * p).sum(axis=0)
    count = h * w
    mean = total / count
    s_img = float(np.mean(np.sqrt(np.maximum(squares / count - mean * mean, 0.0))))
    s_top = float(np.mean(np.std(_toned(x[0], keep, m).astype(np.float64), axis=0)))
    s_bot = float(np.mean(np.std(_toned(x[-1], keep, m).astype(np.float64), axis=0)))
    return max(s_top, s_bot) / (s_img + SEAM_FLOOR)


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
    pixels: np.ndarray, *, threshold: float | None = None, alpha_channel: int | None = None
) -> RuleResult:
    """The first and last columns meet (see latlong_seam_ratio)."""
    t = threshold_of(None, "latlong.seam") if threshold is None else float(threshold)
    if pixels.shape[1] < 3:
        return result("latlong.seam", True, float("nan"), t, "too narrow to measure")
    r = latlong_seam_ratio(pixels, alpha_channel=alpha_channel)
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
    pixels: np.ndarray, *, threshold: float | None = None, alpha_channel: int | None = None
) -> RuleResult:
    """The pole rows are nearly constant (see latlong_pole_spread)."""
    t = threshold_of(None, "latlong.poles") if threshold is None else float(threshold)
    s = latlong_pole_spread(pixels, alpha_channel=alpha_channel)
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
    power_of_two: bool = False,
    sizes=None,
    max_size=None,
    thresholds: dict | None = None,
    skip=(),
) -> list[RuleResult]:
    """All lat-long rules on one image ``(H, W, C)`` (float, linear), in registry order.

    The seam and pole rules see non-finite samples as 0 (a copy is made only
    when there are any).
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
    finite = rule_latlong_finite(x)
    if "latlong.finite" not in skip:
        out.append(finite)
    if "latlong.non_negative" not in skip:
        out.append(rule_latlong_non_negative(x, alpha_channel=alpha_channel))
    if not finite.passed:
        x = np.where(np.isfinite(x), x, 0).astype(x.dtype)
    if "latlong.seam" not in skip:
        out.append(
            rule_latlong_seam(
                x, threshold=threshold_of(thresholds, "latlong.seam"), alpha_channel=alpha_channel
            )
        )
    if "latlong.poles" not in skip:
        out.append(
            rule_latlong_poles(
                x, threshold=threshold_of(thresholds, "latlong.poles"), alpha_channel=alpha_channel
            )
        )
    return out
