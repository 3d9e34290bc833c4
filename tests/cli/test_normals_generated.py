"""`envtool normals` on the generated exact normal maps.

The twin, on generated data, of the ``shared_assets`` test in test_normals.py.
"""

import numpy as np
from click.testing import CliRunner

from envtool.cli.main import cli
from envtool.io.images import read_image


def test_exact_opengl_map_flipped_matches_the_exact_directx_map(tmp_path, height_pair):
    out = tmp_path / "dx.png"
    result = CliRunner().invoke(
        cli, ["normals", str(height_pair["opengl"]), "-o", str(out), "--to", "directx"]
    )
    assert result.exit_code == 0, result.output

    def codes(path):
        return np.rint(read_image(path, colorspace="data").pixels * 255).astype(int)

    ours, theirs, gl = codes(out), codes(height_pair["directx"]), codes(height_pair["opengl"])
    # both are 8-bit roundings of the same exact normals: a code apart at most (ties)
    assert np.abs(ours[..., 1] - theirs[..., 1]).max() <= 1
    np.testing.assert_array_equal(ours[..., [0, 2]], gl[..., [0, 2]])
    assert np.abs(gl[..., 1] - theirs[..., 1]).mean() > 10
