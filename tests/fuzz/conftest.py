"""The fuzz helpers beside this file (_contract, _corpus) are importable by plain name."""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
