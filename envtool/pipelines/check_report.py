"""The report of ``envtool check``: one schema for every input, as a table, JSON or JUnit.

``--json`` prints :meth:`CheckReport.as_dict`, for one cube as for a folder of
a hundred assets::

    {"passed": bool,
     "summary": {"passed": n, "failed": n, "error": n, "skipped": n,
                 "warnings": n, "assets": n},
     "assets": [{"path", "kind", "status", "message",
                 "rules": [{"rule", "passed", "severity", "figure", "threshold",
                            "message", ("details")}]}]}

Every text is a function of the asset reports alone (no times, no host
names), so the same assets give the same bytes whether they were checked
serially, in processes or on a Dask cluster.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from envtool.pipelines.report import to_json

__all__ = ["AssetReport", "CheckReport", "STATUSES"]

#: What one asset's check can end in.
STATUSES = ("passed", "failed", "error", "skipped")


@dataclass(frozen=True)
class AssetReport:
    """What ``check`` found for one asset.

    Attributes
    ----------
    path : str
        As displayed (:attr:`envtool.io.discovery.CheckTask.display`).
    kind : str
        ``cube``, ``latlong``, ``normal``, ``mesh``, or ``""`` when skipped or
        unreadable before its kind was known.
    status : {"passed", "failed", "error", "skipped"}
        ``failed``: a rule of severity error failed; ``error``: the file could
        not be read (counts as a failure); ``skipped``: no asset.
    results : tuple of RuleResult
    message : str
        Why it was skipped, what the error was, or a description of the asset.
    """

    path: str
    kind: str
    status: str
    results: tuple = ()
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.status in ("passed", "skipped")

    def as_dict(self) -> dict:
        return {
            "path": self.path,
            "kind": self.kind,
            "status": self.status,
            "message": self.message,
            "rules": [r.as_dict() for r in self.results],
        }


def _figure(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.3g}"


@dataclass(frozen=True)
class CheckReport:
    """The result of :func:`envtool.check`: every asset's report, in path order."""

    assets: tuple

    @property
    def summary(self) -> dict:
        """Counts per status, of warnings, and of assets."""
        counts = {s: 0 for s in STATUSES}
        warnings = 0
        for r in self.assets:
            counts[r.status] += 1
            warnings += sum(1 for x in r.results if not x.passed and x.severity == "warning")
        counts["warnings"] = warnings
        counts["assets"] = len(self.assets)
        return counts

    @property
    def passed(self) -> bool:
        """No asset failed and none was unreadable."""
        return all(r.ok for r in self.assets)

    @property
    def checked(self) -> int:
        return sum(1 for r in self.assets if r.status != "skipped")

    def as_dict(self) -> dict:
        return {
            "passed": self.passed,
            "summary": self.summary,
            "assets": [r.as_dict() for r in self.assets],
        }

    def to_json(self) -> str:
        return to_json(self)

    def failures(self) -> list[AssetReport]:
        return [r for r in self.assets if r.status in ("failed", "error")]

    def format_table(self, *, verbose: bool = False) -> str:
        """One line per asset, one indented line per failed rule or warning (every
        rule with ``verbose``; for a cube's seams also every edge); a summary line."""
        width = min(max([len(r.path) for r in self.assets] + [5]), 70)
        lines = [f"{'asset':<{width}}  {'kind':<7}  {'result':<7}  note"]
        for r in self.assets:
            status = r.status.upper() if r.status in ("failed", "error") else r.status
            lines.append(f"{r.path:<{width}}  {r.kind or '-':<7}  {status:<7}  {r.message}")
            for x in r.results:
                if verbose or not x.passed:
                    mark = "ok" if x.passed else ("FAIL" if x.severity == "error" else "warn")
                    lines.append(
                        f"    {mark:<4}  {x.rule:<24} {_figure(x.figure):>9} "
                        f"(threshold {_figure(x.threshold)})  {x.message}"
                    )
                if verbose and x.details and "edges" in x.details:
                    for e in x.details["edges"]:
                        lines.append(
                            f"          {e['name']:<22} score {e['score']:7.2f}  "
                            f"{'ok' if e['passed'] else 'FAIL'}"
                        )
        s = self.summary
        lines.append(
            f"{s['assets']} asset(s): {s['passed']} passed, {s['failed']} failed, "
            f"{s['error']} unreadable, {s['skipped']} skipped, {s['warnings']} warning(s)"
        )
        return "\n".join(lines)

    def format_junit(self, *, suite: str = "envtool check") -> str:
        """JUnit XML: one ``<testcase>`` per asset and rule.

        ``classname`` is the asset path and ``name`` the rule; a failed error
        rule is a ``<failure>``, an unreadable asset one ``<error>`` test case
        named ``read``, a skipped asset one ``<skipped>`` test case named
        ``kind``; a failed warning rule passes with the message in
        ``<system-out>``. This is the form GitHub Actions test reporters and
        GitLab's ``artifacts:reports:junit`` render as one row per check.
        """
        # imported here: xml.sax.saxutils brings urllib, http and email (35 ms of
        # every check's start-up, for a report most runs do not write)
        from xml.sax.saxutils import escape, quoteattr

        cases = []
        failures = errors = skipped = 0
        for r in self.assets:
            cls = quoteattr(r.path)
            if r.status == "skipped":
                skipped += 1
                cases.append(
                    f'    <testcase classname={cls} name="kind">\n'
                    f"      <skipped message={quoteattr(r.message)}/>\n    </testcase>"
                )
                continue
            if r.status == "error":
                errors += 1
                cases.append(
                    f'    <testcase classname={cls} name="read">\n'
                    f'      <error message={quoteattr(r.message)} type="unreadable">'
                    f"{escape(r.message)}</error>\n    </testcase>"
                )
                continue
            for x in r.results:
                head = f"    <testcase classname={cls} name={quoteattr(x.rule)}>"
                detail = (
                    f"figure {_figure(x.figure)}, threshold {_figure(x.threshold)}: {x.message}"
                )
                if not x.passed and x.severity == "error":
                    failures += 1
                    cases.append(
                        f"{head}\n      <failure message={quoteattr(x.message)} "
                        f"type={quoteattr(x.rule)}>{escape(detail)}</failure>\n"
                        "    </testcase>"
                    )
                elif not x.passed:
                    cases.append(
                        f"{head}\n      <system-out>warning: {escape(detail)}"
                        "</system-out>\n    </testcase>"
                    )
                else:
                    cases.append(
                        f"{head}\n      <system-out>{escape(detail)}</system-out>\n    </testcase>"
                    )
        total = len(cases)
        counts = f'tests="{total}" failures="{failures}" errors="{errors}" skipped="{skipped}"'
        head = (
            f'<?xml version="1.0" encoding="UTF-8"?>\n'
            f"<testsuites name={quoteattr(suite)} {counts}>\n"
            f"  <testsuite name={quoteattr(suite)} {counts}>"
        )
        return "\n".join([head, *cases, "  </testsuite>", "</testsuites>"]) + "\n"

    def write_junit(self, path: str | os.PathLike) -> None:
        """Write :meth:`format_junit` to ``path`` atomically.

        A missing or read-only folder is a :class:`~envtool.errors.ParameterError`;
        a failed write (a full disk) an :class:`~envtool.errors.EnvtoolError`, one
        line; either way any previous file at ``path`` is left as it was.
        """
        from envtool.errors import ParameterError
        from envtool.io.atomic import atomic_path

        text = self.format_junit().encode("utf-8")
        with atomic_path(path, error_class=ParameterError) as tmp:
            _write_all(tmp, text, path)


def _write_all(tmp: str, data: bytes, target) -> None:
    from envtool.errors import EnvtoolError

    try:
        with open(tmp, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
    except OSError as exc:
        raise EnvtoolError(
            f"could not write the report ({exc.strerror or exc}); free some space or choose "
            "another path",
            path=os.fspath(target),
        ) from None
