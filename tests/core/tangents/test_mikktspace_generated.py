"""MikkTSpace on the generated mirrored panel, against the reference implementation.

Each test here checks on data envtool generates a behaviour that the tests marked
``shared_assets`` in test_mikktspace.py check on third-party meshes.
"""

import numpy as np
import pytest
from mikktspace_reference import node_reference, unindexed

from envtool.core import samples as S
from envtool.core.tangents.mikktspace import angle_weighted_normals, vertex_tangents


def panel():
    mesh = S.mirrored_panel()
    uv = np.stack([mesh.uvs[:, 0], 1 - mesh.uvs[:, 1]], axis=1).astype(np.float32)  # v up
    return mesh.positions, mesh.normals, uv, mesh.faces


def test_mirrored_panel_against_the_analytic_frame_and_the_reference():
    p, n, uv, faces = panel()
    result = vertex_tangents(p, n, uv, faces)
    c = faces.reshape(-1)
    assert result.report.mirrored_triangles == 192  # the right half
    # T along +-(cos a, 0, -sin a) of the shell (sin a, y, cos a); w = +1 left, -1 right
    along = np.stack([n[c, 2], np.zeros(len(c)), -n[c, 0]], axis=1)
    right = (p[faces].mean(axis=1)[:, 0] > 0).repeat(3)
    sign = np.where(right, -1.0, 1.0)
    np.testing.assert_allclose(result.tangents[:, :3], along * sign[:, None], atol=1e-5)
    np.testing.assert_array_equal(result.tangents[:, 3], sign)
    ref = node_reference(*unindexed(p, n, uv, faces))
    np.testing.assert_allclose(result.tangents[:, :3], ref[:, :3], atol=1e-4, rtol=0)
    np.testing.assert_array_equal(result.tangents[:, 3], ref[:, 3])


@pytest.mark.parametrize("source", ["file", "computed normals", "xatlas"])
def test_generated_meshes_and_xatlas_charts_match_the_reference(meshes, source):
    from envtool.io.meshes import load_mesh, unwrap_uvs

    mesh = load_mesh(meshes["obj_no_normals" if source != "file" else "obj"])
    if source == "xatlas":
        mesh = unwrap_uvs(mesh)
    normals = mesh.normals
    if normals is None:
        normals = angle_weighted_normals(mesh.positions, mesh.faces)
    corners = [
        a.astype(np.float32) for a in unindexed(mesh.positions, normals, mesh.uvs, mesh.faces)
    ]
    ours = vertex_tangents(*corners)
    ref = node_reference(*corners)
    np.testing.assert_allclose(ours.tangents[:, :3], ref[:, :3], atol=1e-4, rtol=0)
    np.testing.assert_array_equal(ours.tangents[:, 3], ref[:, 3])


def test_indexed_and_unindexed_layouts_agree():
    p, n, uv, faces = panel()
    indexed = vertex_tangents(p, n, uv, faces).tangents
    flat = vertex_tangents(*unindexed(p, n, uv, faces)).tangents
    np.testing.assert_array_equal(indexed, flat)
