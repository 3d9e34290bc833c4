"""`envtool tangents` on the generated mirrored panel.

The twin, on generated data, of the ``shared_assets`` test in test_tangents.py (the
mirror seam of a mesh whose halves share one UV island); the other behaviours of the
command are tested there on generated scenes.
"""

import json

import numpy as np
from click.testing import CliRunner
from gltf_validator import validator_report

from envtool.cli.main import cli
from envtool.io.meshes import read_gltf


def run(*args):
    return CliRunner().invoke(cli, ["tangents", *map(str, args)], catch_exceptions=False)


def validator_errors(path) -> int:
    return validator_report(path)["issues"]["numErrors"]


def test_mirrored_panel_splits_the_seam_and_flips_w(tmp_path, meshes):
    out = tmp_path / "panel.glb"
    result = run(meshes["gltf"], "-o", out, "--json")
    assert result.exit_code == 0, result.output
    summary = json.loads(result.output)
    assert summary["triangles"] == 384 and summary["vertices_in"] == 225
    assert summary["vertices_out"] == 225 + 9  # the 9 seam vertices, once per half
    assert summary["primitives"][0]["status"] == "added" and summary["problems"] == []
    assert validator_errors(out) == 0
    (prim,) = read_gltf(out)
    p, n, t = (prim.attributes[k] for k in ("POSITION", "NORMAL", "TANGENT"))
    # the shell (sin a, y, cos a): u grows with a on the left half and falls on the right,
    # so T = +-(cos a, 0, -sin a); glTF's green-up normal maps need B = w N x T = +Y
    along = np.stack([n[:, 2], np.zeros(len(n)), -n[:, 0]], axis=1)
    left, right = p[:, 0] < -1e-6, p[:, 0] > 1e-6
    np.testing.assert_allclose(t[left, :3], along[left], atol=1e-5)
    np.testing.assert_allclose(t[right, :3], -along[right], atol=1e-5)
    assert np.all(t[left, 3] == 1) and np.all(t[right, 3] == -1)
    bitangent = t[:, 3:] * np.cross(n, t[:, :3])
    np.testing.assert_allclose(bitangent, np.broadcast_to([0, 1, 0], bitangent.shape), atol=1e-5)
