"""Regenerate the committed samples in this folder with envtool's own code.

    python samples/make_samples.py [FOLDER]

Writes sky.hdr, height.png, normal_gl.png and panel.gltf (see README.md) into
FOLDER (default: this folder; created if missing). The output is byte-identical on every run;
tests/test_samples.py checks the committed files against a fresh run.
"""

from __future__ import annotations

import sys
from pathlib import Path

from envtool.io.samples import write_samples

if __name__ == "__main__":
    folder = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parent
    folder.mkdir(parents=True, exist_ok=True)
    for path in write_samples(folder):
        print("wrote", path, f"({path.stat().st_size:,} bytes)")
