"""The core is pure: importing and running it pulls in no CLI, file or mesh library."""

import subprocess
import sys

CODE = """
import importlib, pkgutil, sys
import numpy as np
import envtool, envtool.core
modules = [m.name for m in pkgutil.walk_packages(envtool.core.__path__, "envtool.core.")]
for name in modules:
    importlib.import_module(name)
faces = envtool.latlong_to_cube(np.ones((8, 16, 3), np.float32), 4)
envtool.cube_to_latlong(faces, 4)
envtool.height_to_normals(np.zeros((4, 4), np.float32))
heavy = [m for m in ("click", "OpenImageIO", "OpenEXR", "trimesh", "xatlas") if m in sys.modules]
print(len(modules), ",".join(heavy))
"""


def test_core_imports_no_cli_or_io_library():
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, check=True)
    count, heavy = out.stdout.split(" ", 1)
    assert int(count) >= 20  # every module of every domain was imported
    assert heavy.strip() == ""
