"""Tests of envtool.io.meshes: loading with trimesh's gaps closed, glTF writing."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from _paths import ASSETS as _ASSETS
from _paths import TESTS as _TESTS
from gltf_validator import validator_report

from envtool.errors import MeshIOError
from envtool.io.meshes import (
    load_mesh,
    read_gltf,
    split_corners,
    unwrap_uvs,
    write_gltf,
)

TESTS = _TESTS
ASSETS = _ASSETS
MESHES = ASSETS / "meshes"


def need(path: Path) -> Path:
    if not path.exists():
        pytest.skip(f"asset missing: {path}")
    return path


def validate(path: Path) -> dict:
    """The Khronos glTF validator's report; fails the test on errors."""
    report = validator_report(path)
    errors = [m for m in report["issues"]["messages"] if m["severity"] == 0]
    assert report["issues"]["numErrors"] == 0, errors
    return report


def quad_mesh():
    p = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0]], float)
    n = np.tile([0.0, 0.0, 1.0], (4, 1))
    uv = p[:, :2].copy()
    t = np.tile([1.0, 0.0, 0.0, 1.0], (4, 1))
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    return p, n, uv, t, faces


@pytest.mark.parametrize("ext", [".glb", ".gltf"])
def test_write_then_read_round_trip_and_validate(tmp_path, ext):
    p, n, uv, t, faces = quad_mesh()
    t[2, 3] = -1.0
    out = tmp_path / f"quad{ext}"
    write_gltf(out, p, n, uv, t, faces)
    (prim,) = read_gltf(out)
    np.testing.assert_array_equal(prim.faces, faces)
    np.testing.assert_allclose(prim.attributes["POSITION"], p)
    np.testing.assert_allclose(prim.attributes["NORMAL"], n)
    np.testing.assert_allclose(prim.attributes["TANGENT"], t)
    # stored as glTF TEXCOORD_0 = (u, 1 - v) ...
    np.testing.assert_allclose(prim.attributes["TEXCOORD_0"], np.c_[uv[:, 0], 1 - uv[:, 1]])
    # ... and loaded back with v up
    mesh = load_mesh(out)
    np.testing.assert_allclose(mesh.uvs, uv)
    assert mesh.uvs_source == "file" and mesh.normals_source == "file"
    report = validate(out)
    assert report["info"]["totalTriangleCount"] == 2


def test_gltf_uvs_are_read_without_a_material(tmp_path):
    # Our writer adds no material. trimesh then drops TEXCOORD_0; envtool does not.
    import trimesh

    p, n, uv, t, faces = quad_mesh()
    out = tmp_path / "nomaterial.glb"
    write_gltf(out, p, n, uv, t, faces)
    scene = trimesh.load(out, process=False)
    geometry = next(iter(scene.geometry.values()))
    assert getattr(geometry.visual, "uv", None) is None  # the gap this module closes
    np.testing.assert_allclose(load_mesh(out).uvs, uv)


def test_writes_are_byte_identical_and_atomic(tmp_path):
    p, n, uv, t, faces = quad_mesh()
    a, b = tmp_path / "a.glb", tmp_path / "b.glb"
    write_gltf(a, p, n, uv, t, faces)
    write_gltf(b, p, n, uv, t, faces)
    assert a.read_bytes() == b.read_bytes()
    assert sorted(x.name for x in tmp_path.iterdir()) == ["a.glb", "b.glb"]  # no leftovers
    write_gltf(tmp_path / "missing" / "c.glb", p, n, uv, t, faces)  # the folder is created
    assert (tmp_path / "missing" / "c.glb").read_bytes() == a.read_bytes()
    (tmp_path / "file").write_text("x")
    with pytest.raises(MeshIOError, match="not a folder"):
        write_gltf(tmp_path / "file" / "c.glb", p, n, uv, t, faces)
    with pytest.raises(MeshIOError, match=".glb or .gltf"):
        write_gltf(tmp_path / "c.obj", p, n, uv, t, faces)


def test_far_positions_keep_millimetres_through_a_local_origin(tmp_path):
    p, n, uv, t, faces = quad_mesh()
    p = p * 1e-3 + [1e5, 2e5, -3e5]  # 1 mm quad, 1e5 m away: float32 alone keeps ~8 mm
    out = tmp_path / "far.glb"
    doc = write_gltf(out, p, n, uv, t, faces)
    assert doc["nodes"][0]["translation"] == [1e5, 2e5, -3e5]
    (prim,) = read_gltf(out)  # read_gltf applies the node transform, in float64
    np.testing.assert_allclose(prim.attributes["POSITION"], p, rtol=0, atol=1e-9)
    validate(out)


def test_split_corners_welds_equal_frames_and_splits_others():
    corner_ids = np.array([0, 1, 2, 0, 2, 3])
    frames = np.tile([1.0, 0, 0, 1], (6, 1))
    frames[4] = [-1, 0, 0, -1]  # corner 4 (vertex 2) differs from corner 2 (vertex 2)
    first, faces = split_corners(corner_ids[:, None], frames)
    np.testing.assert_array_equal(first, [0, 1, 2, 4, 5])  # in order of first appearance
    np.testing.assert_array_equal(faces, [[0, 1, 2], [0, 3, 4]])


@pytest.mark.shared_assets
def test_obj_keeps_file_normals_and_uv_seams():
    # trimesh.load(maintain_order=True) merges corners by position index (162
    # vertices, UV seams lost) and a processed load forgets the file's normals.
    mesh = load_mesh(need(MESHES / "icosphere" / "icosphere3_smart_uv.obj"))
    assert mesh.faces.shape == (320, 3)
    assert mesh.normals_source == "file" and mesh.uvs_source == "file"
    assert len(mesh.positions) > 162  # split at the UV seams
    # per-face normals in the file: every corner carries its face's normal
    p = mesh.positions[mesh.faces]
    face_normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    face_normal /= np.linalg.norm(face_normal, axis=1, keepdims=True)
    assert np.all(np.einsum("ij,ij->i", mesh.normals[mesh.faces[:, 0]], face_normal) > 0.99)


@pytest.mark.shared_assets
def test_obj_without_normals_and_triangle_order():
    path = need(MESHES / "spot" / "spot_triangulated.obj")
    mesh = load_mesh(path)
    assert mesh.normals is None and mesh.uvs is not None
    # triangle order and winding: the first face of the file, by position
    lines = path.read_text().splitlines()
    v = np.array([[float(x) for x in ln.split()[1:4]] for ln in lines if ln.startswith("v ")])
    first_face = next(ln for ln in lines if ln.startswith("f "))
    idx = [int(tok.split("/")[0]) - 1 for tok in first_face.split()[1:4]]
    np.testing.assert_allclose(mesh.positions[mesh.faces[0]], v[idx])


@pytest.mark.parametrize("ext", ["ply", "off"])
def test_ply_and_off(tmp_path, ext):
    import trimesh

    sphere = trimesh.creation.icosphere(1)
    path = tmp_path / f"ico.{ext}"
    sphere.export(path)
    mesh = load_mesh(path)
    np.testing.assert_array_equal(mesh.faces, sphere.faces)
    np.testing.assert_allclose(mesh.positions, sphere.vertices, atol=1e-6)
    assert mesh.uvs is None


@pytest.mark.shared_assets
def test_ply_texture_coordinates(tmp_path):
    import trimesh

    src = need(MESHES / "spot" / "spot_triangulated.obj")
    obj = load_mesh(src)
    mesh = trimesh.Trimesh(
        obj.positions, obj.faces, process=False, visual=trimesh.visual.TextureVisuals(uv=obj.uvs)
    )
    path = tmp_path / "spot.ply"
    mesh.export(path)
    ply = load_mesh(path)
    np.testing.assert_allclose(ply.uvs, obj.uvs, atol=1e-12)
    np.testing.assert_array_equal(ply.faces, obj.faces)


def test_unwrap_keeps_order_and_is_deterministic(tmp_path):
    import trimesh

    sphere = trimesh.creation.icosphere(2)
    path = tmp_path / "ico.off"
    sphere.export(path)
    mesh = load_mesh(path)
    a, b = unwrap_uvs(mesh), unwrap_uvs(mesh)
    np.testing.assert_allclose(a.positions[a.faces], mesh.positions[mesh.faces])
    np.testing.assert_array_equal(a.uvs, b.uvs)
    assert a.uvs_source == "xatlas" and np.all((a.uvs >= 0) & (a.uvs <= 1))


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("bad.glb", b"glTF\x02\x00\x00\x00", "GLB"),
        ("bad.gltf", b"{not json", "glTF"),
        ("bad.obj", b"v 0 0 0\nf 1 2 3\n", "valid OBJ"),
        ("x.stl", b"", "extension"),
    ],
)
def test_bad_files_are_named(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(MeshIOError, match=message) as info:
        load_mesh(path)
    assert name in str(info.value)


def test_missing_file():
    with pytest.raises(MeshIOError, match="no such file"):
        load_mesh("/nonexistent/mesh.obj")


@pytest.mark.shared_assets
def test_mirror_test_asset_loads_with_tangent():
    path = need(MESHES / "NormalTangentMirrorTest" / "NormalTangentMirrorTest.gltf")
    (prim,) = read_gltf(path)
    assert prim.has_material
    assert prim.attributes["TANGENT"].shape == (2770, 4)
    assert set(np.unique(prim.attributes["TANGENT"][:, 3])) == {-1.0, 1.0}


def test_compressed_gltf_is_refused_by_name(tmp_path):
    p, n, uv, t, faces = quad_mesh()
    path = tmp_path / "draco.gltf"
    doc = write_gltf(path, p, n, uv, t, faces)
    doc["extensionsUsed"] = doc["extensionsRequired"] = ["KHR_draco_mesh_compression"]
    path.write_text(json.dumps(doc))
    with pytest.raises(MeshIOError, match="KHR_draco_mesh_compression"):
        load_mesh(path)
