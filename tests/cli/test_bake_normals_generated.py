"""`envtool bake-normals` end to end on the generated height maps.

The twin, on generated data, of the ``shared_assets`` test in test_bake_normals.py.
"""

import numpy as np
import pytest
from click.testing import CliRunner

from envtool.cli.main import cli
from envtool.core.normals.height import angular_error, decode_normals
from envtool.io.images import read_image


@pytest.mark.parametrize("key, bound", [("height", 1.3), ("height_jpg", 1.6)])
def test_generated_height_end_to_end(tmp_path, height_pair, key, bound):
    out = tmp_path / "n.png"
    k = str(height_pair["strength"])
    result = CliRunner().invoke(
        cli, ["bake-normals", str(height_pair[key]), "-o", str(out), "--strength", k]
    )
    assert result.exit_code == 0, result.output
    ours = decode_normals(read_image(out, colorspace="data").pixels)
    gl = decode_normals(read_image(height_pair["opengl"], colorspace="data").pixels)
    dx = decode_normals(read_image(height_pair["directx"], colorspace="data").pixels)
    err_gl = float(np.degrees(angular_error(ours, gl)).mean())
    err_dx = float(np.degrees(angular_error(ours, dx)).mean())
    # measured 1.0 (16-bit PNG) and 1.3 (8-bit JPEG) degrees against the exact map; 14 wrong
    assert err_gl < bound and err_dx > 5 * err_gl, (err_gl, err_dx)
