"""The core is pure: importing and running it pulls in no CLI, file or mesh library."""

import subprocess
import sys

CODE = """
import sys
import numpy as np
import envtool.core.conventions, envtool.core.projections, envtool.core.sampling
import envtool.core.area, envtool.core.layouts, envtool.core.seams, envtool.core.normals
import envtool.core.tangents, envtool.core.blend
import envtool
faces = envtool.latlong_to_cube(np.ones((8, 16, 3), np.float32), 4)
envtool.cube_to_latlong(faces, 4)
envtool.height_to_normals(np.zeros((4, 4), np.float32))
heavy = [m for m in ("click", "OpenImageIO", "OpenEXR", "trimesh", "xatlas") if m in sys.modules]
print(",".join(heavy))
"""


def test_core_imports_no_cli_or_io_library():
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
