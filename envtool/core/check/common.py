"""Measurements several asset kinds share: non-finite and negative samples, sizes.

Each function takes the rule name it reports under (``cube.finite``,
``latlong.finite``, ...): the kind modules register those names with their
metadata and call these. Large images are counted in row blocks, so no
full-size boolean or float temporary is made.
"""

from __future__ import annotations

import numpy as np

from envtool.core.check.registry import RuleResult, result

__all__ = [
    "count_nonfinite",
    "count_negative",
    "is_power_of_two",
    "power_of_two_result",
    "allowed_size_result",
    "row_blocks",
]

#: Samples per block when a rule walks a large array: a block's temporaries are
#: 4 MiB (float32), so a few of them stay in cache and in reused heap memory
#: (ESO's 6000 x 3000 JPEG: 4 Mi samples a block peaked at 370 MiB, these at 333)
BLOCK_SAMPLES = 1 << 20


def row_blocks(rows: int, samples_per_row: int):
    """Slices of at most :data:`BLOCK_SAMPLES` samples over ``rows`` rows."""
    step = max(1, BLOCK_SAMPLES // max(1, samples_per_row))
    for start in range(0, rows, step):
        yield slice(start, min(rows, start + step))


def _rows(x: np.ndarray) -> np.ndarray:
    # a view whose first axis is walked in blocks
    return x.reshape(-1, x.shape[-1]) if x.ndim > 1 else x.reshape(-1, 1)


def count_nonfinite(name: str, pixels: np.ndarray) -> RuleResult:
    """``name`` passes when no sample is NaN or infinite (integer arrays: none can be)."""
    x = np.asarray(pixels)
    bad = 0
    if not np.issubdtype(x.dtype, np.integer):
        flat = _rows(x)
        for rows in row_blocks(flat.shape[0], flat.shape[1]):
            bad += int(np.count_nonzero(~np.isfinite(flat[rows])))
    return result(
        name, bad == 0, bad, 0, f"{bad} NaN or infinite sample(s)" if bad else "all samples finite"
    )


def count_negative(
    name: str, pixels: np.ndarray, *, alpha_channel: int | None = None
) -> RuleResult:
    """``name`` passes when no colour sample (alpha left out) is below 0."""
    x = np.asarray(pixels)
    count, lowest = 0, 0.0
    if not np.issubdtype(x.dtype, np.unsignedinteger):
        flat = _rows(x)
        keep = [c for c in range(flat.shape[1]) if c != alpha_channel] or list(range(flat.shape[1]))
        for rows in row_blocks(flat.shape[0], flat.shape[1]):
            block = flat[rows][:, keep]
            with np.errstate(invalid="ignore"):
                neg = block < 0
            n = int(np.count_nonzero(neg))
            if n:
                count += n
                lowest = min(lowest, float(np.min(block[neg])))
    return result(
        name,
        count == 0,
        count,
        0,
        f"{count} negative sample(s), lowest {lowest:.3g}" if count else "no negative samples",
    )


def is_power_of_two(n: int) -> bool:
    """1, 2, 4, 8, ...: a mip chain reaches 1 x 1."""
    return n > 0 and n & (n - 1) == 0


def power_of_two_result(name: str, size: int) -> RuleResult:
    """``name`` passes when ``size`` is a power of two."""
    ok = is_power_of_two(int(size))
    return result(name, ok, size, 0, f"size {size} is {'' if ok else 'not '}a power of two")


def allowed_size_result(name: str, size: int, *, sizes=None, max_size=None) -> RuleResult:
    """``name`` passes when ``size`` is one of ``sizes`` (if given) and at most ``max_size``."""
    size = int(size)
    why = []
    if sizes:
        allowed = sorted(int(s) for s in sizes)
        if size not in allowed:
            why.append(f"not one of {allowed}")
    if max_size is not None and size > int(max_size):
        why.append(f"above the largest allowed {int(max_size)}")
    limit = float(max_size) if max_size is not None else float("nan")
    return result(
        name, not why, size, limit, f"size {size} " + (" and ".join(why) if why else "allowed")
    )
