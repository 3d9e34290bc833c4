"""Check rules on generated assets: the exact normal maps and the mirrored panel.

Each test here checks on data envtool generates a behaviour that the tests marked
``shared_assets`` in test_rules.py check on third-party files.
"""

import numpy as np
import pytest

from envtool.core import samples as S
from envtool.core.check import meshes, normals
from envtool.core.normals.height import encode_normals
from envtool.core.tangents.mikktspace import vertex_tangents


@pytest.mark.parametrize("size", [128, 512])
@pytest.mark.parametrize("convention", ["opengl", "directx"])
def test_convention_detected_on_generated_maps(size, convention):
    enc = encode_normals(S.height_field_normals(size, convention=convention))
    enc = (np.round(enc * 255) / 255).astype(np.float32)  # as stored in 8 bits
    est = normals.detect_normal_convention(enc)
    assert est.convention == convention, est
    assert est.ratio > 1.6


def panel_with_tangents():
    """The mirrored panel, one vertex per corner, with envtool's MikkTSpace frames."""
    mesh = S.mirrored_panel()
    uv = np.stack([mesh.uvs[:, 0], 1 - mesh.uvs[:, 1]], axis=1)  # v up, as the core takes it
    frames = vertex_tangents(mesh.positions, mesh.normals, uv, mesh.faces)
    corners = mesh.faces.reshape(-1)
    faces = np.arange(corners.size).reshape(-1, 3)
    return mesh.positions[corners], frames.normals, uv[corners], faces, frames.tangents


def test_mirrored_panel_with_mikktspace_frames_passes():
    p, n, uv, f, t = panel_with_tangents()
    assert set(np.unique(t[:, 3])) == {-1.0, 1.0}
    results = meshes.mesh_rules(p, n, uv, f, t)
    assert all(r.passed for r in results), [r for r in results if not r.passed]


def test_tilted_tangents_fail_orthogonality_only_where_they_should():
    p, n, uv, f, t = panel_with_tangents()
    tilted = t.copy()
    tilted[:, :3] = np.cos(0.7) * t[:, :3] + np.sin(0.7) * n  # 40 degrees towards N
    results = {r.rule: r for r in meshes.mesh_rules(p, n, uv, f, tilted)}
    assert not results["mesh.tangent_orthogonal"].passed
    assert results["mesh.tangent_orthogonal"].figure > 0.5
    assert results["mesh.tangent_unit"].passed and results["mesh.tangent_w"].passed
