"""The promise every command keeps on hostile input, as one assertion (see docs/reliability.md).

A run on bad input or with bad options ends with exit code 1 (bad input, failed check)
or 2 (usage), exactly one line on stderr that starts ``envtool: error:``, no traceback,
every input byte for byte as it was, and no file left behind: no output, no temporary.
"""

from __future__ import annotations

import hashlib
import os
import warnings
from pathlib import Path

from click.testing import CliRunner

from envtool.cli.main import cli


def snapshot(folder: Path) -> dict[str, str]:
    """``{relative path: sha256}`` of every file below ``folder``."""
    out = {}
    for root, _, files in os.walk(folder):
        for name in files:
            p = Path(root) / name
            if p.is_symlink():
                out[str(p.relative_to(folder))] = "link:" + os.readlink(p)
                continue
            out[str(p.relative_to(folder))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def run(args: list[str], folder: Path):
    """Run ``envtool ARGS`` in-process; return the click result.

    ``result.warnings`` lists the Python warnings the run emitted (numpy's
    "overflow encountered", say): in a real process each is more lines on
    stderr, so the promise allows none.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = CliRunner().invoke(cli, [str(a) for a in args], prog_name="envtool")
    result.warnings = [
        f"{w.category.__name__}: {w.message} ({w.filename}:{w.lineno})" for w in caught
    ]
    return result


#: the one stderr line of a refusal; ``check`` reports assets that fail as a verdict
PREFIXES = ("envtool: error:", "envtool: check failed:")


def assert_refused(args: list[str], folder: Path, *, codes=(1, 2), needle: str | None = None):
    """Run ``envtool ARGS`` on the files in ``folder`` and assert the promise of a refusal.

    ``check`` judges a broken asset rather than refusing it: exit 1 with its report
    on stdout and one ``envtool: check failed:`` line on stderr keeps the promise too.
    """
    before = snapshot(folder)
    result = run(args, folder)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise AssertionError(f"traceback for {args}") from result.exception
    assert result.exit_code in codes, (args, result.exit_code, result.output)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(PREFIXES), (args, lines)
    assert "Traceback" not in result.output
    assert not result.warnings, (args, result.warnings)
    if needle is not None:
        assert needle.lower() in lines[0].lower(), (args, lines[0])
    after = snapshot(folder)
    assert after == before, (args, sorted(set(after) ^ set(before)))
    return result


def assert_ok_or_refused(args: list[str], folder: Path):
    """Either a success (exit 0, no temporary left) or a refusal that keeps the promise."""
    before = snapshot(folder)
    result = run(args, folder)
    if result.exception is not None and not isinstance(result.exception, SystemExit):
        raise AssertionError(f"traceback for {args}") from result.exception
    after = snapshot(folder)
    assert not [p for p in after if ".tmp-" in p], (args, after)
    assert not result.warnings, (args, result.warnings)
    if result.exit_code == 0:
        for path, digest in before.items():
            assert after.get(path) == digest, (args, path)
        return result
    assert result.exit_code in (1, 2), (args, result.exit_code, result.output)
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(PREFIXES), (args, lines)
    assert after == before, (args, sorted(set(after) ^ set(before)))
    return result
