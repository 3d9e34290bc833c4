"""Where the tests find the project, their Node tools and the optional shared assets.

``ENVTOOL_SHARED_ASSETS`` points the tests at a folder of third-party assets; CI sets it
to an empty folder to run as a user's clone would (no ``../shared`` beside it).
"""

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TESTS = ROOT / "tests"
ASSETS = Path(os.environ.get("ENVTOOL_SHARED_ASSETS") or ROOT.parent / "shared" / "assets")
