"""Run the Khronos glTF validator (npm gltf-validator, via tests/gltf_validate.cjs)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent


def validator_report(path: Path) -> dict:
    """The validator's JSON report of ``path``; skips without node, fails without the package."""
    if shutil.which("node") is None:
        pytest.skip("node is not installed: cannot run the Khronos glTF validator")
    if not (TESTS / "node_modules" / "gltf-validator").is_dir():
        pytest.fail("tests/node_modules/gltf-validator is missing: run `npm ci --prefix tests`")
    out = subprocess.run(
        ["node", str(TESTS / "gltf_validate.cjs"), str(path)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode in (0, 1), out.stderr
    return json.loads(out.stdout)
