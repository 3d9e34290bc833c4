"""The reference MikkTSpace (npm ``mikktspace``, a WebAssembly build) run from the tests."""

import shutil
import struct
import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
from _paths import TESTS


def node_reference(p, n, uv):
    """Reference tangents from the npm ``mikktspace`` package (per corner, float32)."""
    if shutil.which("node") is None:
        pytest.skip("node is not installed: cannot run the reference MikkTSpace")
    if not (TESTS / "node_modules" / "mikktspace").is_dir():
        pytest.fail("tests/node_modules/mikktspace is missing: run `npm ci --prefix tests`")
    p, n, uv = (np.ascontiguousarray(a, dtype="<f4") for a in (p, n, uv))
    with tempfile.TemporaryDirectory() as folder:
        src, dst = Path(folder) / "in.bin", Path(folder) / "out.bin"
        src.write_bytes(struct.pack("<I", len(p)) + p.tobytes() + n.tobytes() + uv.tobytes())
        subprocess.run(
            ["node", str(TESTS / "mikktspace_reference.cjs"), str(src), str(dst)],
            check=True,
            timeout=60,
        )
        return np.fromfile(dst, dtype="<f4").reshape(-1, 4).astype(np.float64)


def unindexed(p, n, uv, faces):
    """Per-corner copies of indexed vertex arrays (the layout the reference reads)."""
    c = faces.reshape(-1)
    return p[c], n[c], uv[c]
