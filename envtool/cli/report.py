"""Reports of ``envtool check`` over many assets: a table, JSON, JUnit XML.

All three are functions of the list of :class:`envtool.io.assets.AssetReport`
alone (no times, no host names), so the same assets give the same bytes
whether they were checked serially, in processes or on a Dask cluster.
"""

from __future__ import annotations

import json
import math
import os
from xml.sax.saxutils import escape, quoteattr

__all__ = ["summary", "format_table", "format_json", "format_junit", "write_junit"]


def summary(reports) -> dict:
    """Counts per status and overall ``passed``."""
    counts = {s: 0 for s in ("passed", "failed", "error", "skipped")}
    warnings = 0
    for r in reports:
        counts[r.status] += 1
        warnings += sum(1 for x in r.results if not x.passed and x.severity == "warning")
    counts["warnings"] = warnings
    counts["assets"] = len(reports)
    counts["ok"] = counts["failed"] == 0 and counts["error"] == 0
    return counts


def _figure(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.3g}"


def format_table(reports, *, verbose: bool = False) -> str:
    """A readable table: one line per asset, one indented line per failed rule or warning.

    With ``verbose`` every rule is listed. The last line sums up.
    """
    lines = []
    width = max([len(r.path) for r in reports] + [5])
    width = min(width, 70)
    lines.append(f"{'asset':<{width}}  {'kind':<7}  {'result':<7}  note")
    for r in reports:
        note = r.message
        status = r.status.upper() if r.status in ("failed", "error") else r.status
        lines.append(f"{r.path:<{width}}  {r.kind or '-':<7}  {status:<7}  {note}")
        for x in r.results:
            if verbose or not x.passed:
                mark = "ok" if x.passed else ("FAIL" if x.severity == "error" else "warn")
                lines.append(
                    f"    {mark:<4}  {x.rule:<28} {_figure(x.figure):>9} "
                    f"(threshold {_figure(x.threshold)})  {x.message}"
                )
    s = summary(reports)
    lines.append(
        f"{s['assets']} asset(s): {s['passed']} passed, {s['failed']} failed, "
        f"{s['error']} unreadable, {s['skipped']} skipped, {s['warnings']} warning(s)"
    )
    return "\n".join(lines)


def format_json(reports) -> str:
    """``{"passed", "summary", "assets": [...]}`` as indented JSON (NaN as null)."""
    s = summary(reports)
    doc = {
        "passed": s["ok"],
        "summary": {k: v for k, v in s.items() if k != "ok"},
        "assets": [r.as_dict() for r in reports],
    }
    return json.dumps(doc, indent=2, allow_nan=False)


def format_junit(reports, *, suite: str = "envtool check") -> str:
    """JUnit XML: one ``<testcase>`` per asset and rule.

    ``classname`` is the asset path and ``name`` the rule; a failed error rule
    is a ``<failure>``, an unreadable asset one ``<error>`` test case named
    ``read``, a skipped asset one ``<skipped>`` test case named ``kind``; a
    failed warning rule passes with the message in ``<system-out>``. This is
    the form GitHub Actions test reporters and GitLab's ``artifacts:reports:
    junit`` render as one row per check.
    """
    cases = []
    failures = errors = skipped = 0
    for r in reports:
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
            detail = f"figure {_figure(x.figure)}, threshold {_figure(x.threshold)}: {x.message}"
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
    head = (
        f'<?xml version="1.0" encoding="UTF-8"?>\n'
        f'<testsuites name={quoteattr(suite)} tests="{total}" failures="{failures}" '
        f'errors="{errors}" skipped="{skipped}">\n'
        f'  <testsuite name={quoteattr(suite)} tests="{total}" failures="{failures}" '
        f'errors="{errors}" skipped="{skipped}">'
    )
    return "\n".join([head, *cases, "  </testsuite>", "</testsuites>"]) + "\n"


def write_junit(path: str | os.PathLike, reports) -> None:
    """Write :func:`format_junit` to ``path`` atomically (temporary file, then rename)."""
    from envtool.errors import ParameterError
    from envtool.io.atomic import atomic_path

    with atomic_path(path, error_class=ParameterError) as tmp:
        with open(tmp, "w", encoding="utf-8", newline="\n") as f:
            f.write(format_junit(reports))
