"""What every pipeline report shares: ``as_dict()`` for ``--json``, and its JSON text."""

from __future__ import annotations

import json
import math
from typing import Any, Protocol


class Report(Protocol):
    """A pipeline's result: ``as_dict()`` is what the command's ``--json`` prints."""

    def as_dict(self) -> dict[str, Any]: ...


def json_number(value: float) -> float | None:
    """``value`` for JSON: NaN and infinities become ``null`` (JSON has neither)."""
    value = float(value)
    return value if math.isfinite(value) else None


def to_json(report: Report) -> str:
    """The JSON text of a report: indented, keys in the report's order, no NaN."""
    return json.dumps(report.as_dict(), indent=2, allow_nan=False)
