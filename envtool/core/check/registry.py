"""The registry of ``envtool check`` rules: each rule's metadata beside its function.

A rule is a pure function (numpy only) decorated with :func:`rule`, which
records its name (``<kind>.<rule>``), the asset kind, what its *figure*
measures, its default threshold, its severity and its documentation (the first
line of the docstring) in :data:`RULES`, the way colour-science keeps its
method registries beside the methods. The kind modules
(:mod:`~envtool.core.check.cube`, :mod:`~envtool.core.check.latlong`,
:mod:`~envtool.core.check.normals`, :mod:`~envtool.core.check.meshes`) register
their rules on import; ``import envtool.core.check`` imports all four.

Every rule returns a :class:`RuleResult`. Severity: an ``"error"`` that does
not pass fails the asset; a ``"warning"`` that does not pass is reported and
the asset still passes. A configuration can skip any rule by name and change
any threshold by name (:data:`DEFAULT_THRESHOLDS`, docs/check-ci.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Literal

__all__ = [
    "Severity",
    "RuleResult",
    "RuleInfo",
    "RULES",
    "DEFAULT_THRESHOLDS",
    "KINDS",
    "rule",
    "register_threshold",
    "result",
    "threshold_of",
]

Severity = Literal["error", "warning"]

#: The asset kinds that have rules.
KINDS = ("cube", "latlong", "normal", "mesh")


@dataclass(frozen=True)
class RuleResult:
    """The outcome of one rule on one asset.

    Attributes
    ----------
    rule : str
        ``<kind>.<rule>``, e.g. ``"cube.seams"``.
    passed : bool
    severity : {"error", "warning"}
        What a failure means: an error fails the asset, a warning does not.
    figure : float
        The number the rule measured (NaN when there was nothing to measure).
    threshold : float
        The limit the figure was compared with.
    message : str
        One sentence for the report, naming the figure and the threshold.
    details : dict or None
        Rule-specific detail for ``--json`` (``cube.seams``: every edge and
        corner, and the diagnosis); None for most rules.
    """

    rule: str
    passed: bool
    severity: Severity
    figure: float
    threshold: float
    message: str
    details: dict | None = field(default=None, compare=False)

    def as_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "rule": self.rule,
            "passed": self.passed,
            "severity": self.severity,
            "figure": self.figure if math.isfinite(self.figure) else None,
            "threshold": self.threshold if math.isfinite(self.threshold) else None,
            "message": self.message,
        }
        if self.details is not None:
            d["details"] = self.details
        return d


@dataclass(frozen=True)
class RuleInfo:
    """What a rule is: registered by :func:`rule` beside its function."""

    name: str
    kind: str
    figure: str
    threshold: float
    severity: Severity
    doc: str
    function: Callable[..., RuleResult] | None = field(default=None, compare=False)


#: Every rule by name, in the order the kind modules register them.
RULES: dict[str, RuleInfo] = {}

#: Rule (and sub-threshold) name -> default threshold; a configuration overrides them by name.
DEFAULT_THRESHOLDS: dict[str, float] = {}


def rule(name: str, *, figure: str, threshold: float = 0.0, severity: Severity = "error"):
    """Register the decorated function as the rule ``name`` (``<kind>.<rule>``).

    Parameters
    ----------
    name : str
        ``<kind>.<rule>`` with ``<kind>`` one of :data:`KINDS`.
    figure : str
        What the number in the result measures.
    threshold : float
        The default limit.
    severity : {"error", "warning"}
    """
    kind = name.split(".", 1)[0]
    if kind not in KINDS:
        raise ValueError(f"rule {name!r}: kind {kind!r} is not one of {KINDS}")

    def register(function: Callable[..., RuleResult]) -> Callable[..., RuleResult]:
        doc = (function.__doc__ or "").strip().splitlines()
        RULES[name] = RuleInfo(
            name, kind, figure, float(threshold), severity, doc[0] if doc else "", function
        )
        DEFAULT_THRESHOLDS[name] = float(threshold)
        return function

    return register


def register_threshold(name: str, value: float) -> None:
    """A second configurable number of a rule (``cube.seams.corner``, ...)."""
    DEFAULT_THRESHOLDS[name] = float(value)


def result(
    name: str,
    passed: bool,
    figure,
    threshold,
    message: str,
    *,
    severity: Severity | None = None,
    details: dict | None = None,
) -> RuleResult:
    """A :class:`RuleResult` of the registered rule ``name`` (its severity unless given)."""
    return RuleResult(
        name,
        bool(passed),
        severity or RULES[name].severity,
        float(figure),
        float(threshold),
        message,
        details,
    )


def threshold_of(thresholds: dict | None, name: str) -> float:
    """``thresholds[name]`` if configured, else the rule's default."""
    if thresholds and name in thresholds:
        return float(thresholds[name])
    return float(DEFAULT_THRESHOLDS[name])
