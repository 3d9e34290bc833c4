"""The rules of ``envtool check``, by asset kind, in one registry.

:mod:`~envtool.core.check.registry` holds :data:`RULES` (each rule's name,
kind, figure, default threshold, severity and documentation, registered beside
its function); the kind modules :mod:`~envtool.core.check.cube`,
:mod:`~envtool.core.check.latlong`, :mod:`~envtool.core.check.normals` and
:mod:`~envtool.core.check.meshes` define the rules and register them on import;
:mod:`~envtool.core.check.kinds` decides an image's kind. Pure numpy: files are
read by :mod:`envtool.io` and the pipeline (:mod:`envtool.pipelines.check`).
"""

from envtool.core.check import cube, latlong, meshes, normals  # noqa: F401  (registers the rules)
from envtool.core.check.registry import DEFAULT_THRESHOLDS, KINDS, RULES, RuleInfo, RuleResult

__all__ = ["RULES", "DEFAULT_THRESHOLDS", "KINDS", "RuleInfo", "RuleResult"]
