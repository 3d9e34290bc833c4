"""Numeric options and memory checked before any work: what every pipeline refuses up front."""

from __future__ import annotations

import math
import os

from envtool.errors import ParameterError

__all__ = ["finite_number", "physical_memory", "refuse_if_too_big"]

#: share of the machine's memory one command may plan to use
MEMORY_SHARE = 0.8


def finite_number(value, option: str, *, allow_inf: bool = False) -> float:
    """``value`` as a float; NaN (and infinities unless ``allow_inf``) raise ParameterError."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ParameterError(f"{option} must be a number, got {value!r}") from None
    if math.isnan(number) or (math.isinf(number) and not allow_inf):
        raise ParameterError(f"{option} must be a finite number, got {value!r}")
    return number


def physical_memory() -> int:
    """Bytes of RAM of this machine (``sysconf``), or 0 where the OS does not say."""
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):  # pragma: no cover - not POSIX
        return 0


def refuse_if_too_big(
    nbytes: int, what: str, *, path: str | None = None, error_class: type = ParameterError
) -> None:
    """Raise ``error_class`` naming the estimate when ``nbytes`` passes 80% of the RAM.

    ``ParameterError`` (exit 2) where an option asked for the size,
    ``InvalidInputError`` (exit 1) where an input file declares it.
    """
    total = physical_memory()
    if total and nbytes > MEMORY_SHARE * total:
        raise error_class(
            f"{what} would need about {nbytes / 2**30:.1f} GiB of memory, more than this "
            f"machine's {total / 2**30:.1f} GiB allows; use a smaller image",
            path=path,
        )
