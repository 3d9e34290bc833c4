"""Mesh I/O on the generated mirrored panel: glTF with a material, OBJ, PLY.

Each test here checks on data envtool generates a behaviour that the tests marked
``shared_assets`` in test_meshes.py check on third-party files.
"""

import numpy as np
from click.testing import CliRunner

from envtool.cli.main import cli
from envtool.io.meshes import load_mesh, read_gltf


def test_generated_gltf_loads_with_its_material_and_tangents(tmp_path, meshes):
    (prim,) = read_gltf(meshes["gltf"])
    assert prim.has_material and "TANGENT" not in prim.attributes
    assert prim.attributes["POSITION"].shape == (225, 3) and prim.faces.shape == (384, 3)
    out = tmp_path / "panel_t.gltf"
    assert CliRunner().invoke(cli, ["tangents", str(meshes["gltf"]), "-o", str(out)]).exit_code == 0
    (prim,) = read_gltf(out)
    assert prim.attributes["TANGENT"].shape == (234, 4)
    assert set(np.unique(prim.attributes["TANGENT"][:, 3])) == {-1.0, 1.0}


def test_obj_keeps_file_normals_and_uv_seams(tmp_path, meshes):
    # per-face normals in the file: the loader must split every vertex by its corners
    mesh = meshes["mesh"]
    p = mesh.positions.astype(np.float64)
    face_normal = np.cross(
        p[mesh.faces[:, 1]] - p[mesh.faces[:, 0]], p[mesh.faces[:, 2]] - p[mesh.faces[:, 0]]
    )
    face_normal /= np.linalg.norm(face_normal, axis=1, keepdims=True)
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.positions]
    lines += [f"vt {u:.9g} {1 - v:.9g}" for u, v in mesh.uvs]
    lines += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in face_normal]
    lines += [
        "f " + " ".join(f"{i + 1}/{i + 1}/{k + 1}" for i in face)
        for k, face in enumerate(mesh.faces)
    ]
    path = tmp_path / "flat.obj"
    path.write_text("\n".join(lines) + "\n")
    loaded = load_mesh(path)
    assert loaded.faces.shape == (384, 3)
    assert loaded.normals_source == "file" and loaded.uvs_source == "file"
    assert len(loaded.positions) > 225  # split where the face normals differ
    corner_normals = loaded.normals[loaded.faces[:, 0]]
    assert np.all(np.einsum("ij,ij->i", corner_normals, face_normal) > 0.99)


def test_obj_without_normals_and_triangle_order(meshes):
    path = meshes["obj_no_normals"]
    mesh = load_mesh(path)
    assert mesh.normals is None and mesh.uvs is not None
    lines = path.read_text().splitlines()
    v = np.array([[float(x) for x in ln.split()[1:4]] for ln in lines if ln.startswith("v ")])
    first_face = next(ln for ln in lines if ln.startswith("f "))
    idx = [int(tok.split("/")[0]) - 1 for tok in first_face.split()[1:4]]
    np.testing.assert_allclose(mesh.positions[mesh.faces[0]], v[idx])


def test_ply_texture_coordinates(meshes):
    ply = load_mesh(meshes["ply"])
    obj = load_mesh(meshes["obj"])
    np.testing.assert_allclose(ply.uvs, obj.uvs, atol=1e-7)
    np.testing.assert_array_equal(ply.faces, obj.faces)
    np.testing.assert_allclose(ply.positions, obj.positions, atol=1e-7)
