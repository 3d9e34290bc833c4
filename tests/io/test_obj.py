"""The plain-OBJ reader (envtool.io.obj) against trimesh's OBJ loader, on generated files."""

from __future__ import annotations

import numpy as np
import pytest

from envtool.core.render.raster import torus_mesh
from envtool.io import meshes
from envtool.io.obj import read_plain_obj

pytest.importorskip("trimesh")


@pytest.fixture()
def by_trimesh(monkeypatch):
    """What load_mesh gives with trimesh's loader for every OBJ (as before the plain reader)."""
    import envtool.io.obj as obj_module

    def load(path):
        with monkeypatch.context() as patch:
            patch.setattr(obj_module, "read_plain_obj", lambda _path: None)
            return meshes.load_mesh(path)

    return load


def assert_same_corners(ours, theirs):
    assert ours.faces.shape == theirs.faces.shape and len(ours.positions) == len(theirs.positions)
    for mine, reference in zip(corners(ours), corners(theirs), strict=True):
        assert (mine is None) == (reference is None)
        if mine is not None:
            assert np.array_equal(mine, reference)
    assert ours.normals_source == theirs.normals_source
    assert ours.uvs_source == theirs.uvs_source


def corners(mesh):
    """Per corner, in triangle order: position, UV and normal (None when absent)."""
    f = mesh.faces.reshape(-1)
    return (
        mesh.positions[f],
        None if mesh.uvs is None else mesh.uvs[f],
        None if mesh.normals is None else mesh.normals[f],
    )


def torus_obj(path, form: str, extra: tuple[str, ...] = (), seams: bool = True):
    """A small torus as OBJ: ``form`` is one of v, v/vt, v//vn, v/vt/vn."""
    mesh = torus_mesh(ring_segments=7, tube_segments=5)
    rng = np.random.default_rng(len(form))
    positions = mesh.positions + 1e-3 * rng.standard_normal(mesh.positions.shape)
    lines = list(extra)
    lines += [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in positions]
    lines += [f"vt {u:.9g} {v:.9g}" for u, v in mesh.uvs]
    lines += [f"vn {x:.9g} {y:.9g} {z:.9g}" for x, y, z in mesh.normals]
    count = len(mesh.positions)
    for face in mesh.faces:
        # UVs reached from two sides (the seam): reuse a UV of another vertex on some corners
        uv = [(i + 3) % count if seams and i % 4 == 0 else i for i in face]
        tokens = {
            "v": [f"{i + 1}" for i in face],
            "v/vt": [f"{i + 1}/{t + 1}" for i, t in zip(face, uv, strict=True)],
            "v//vn": [f"{i + 1}//{i + 1}" for i in face],
            "v/vt/vn": [f"{i + 1}/{t + 1}/{i + 1}" for i, t in zip(face, uv, strict=True)],
        }[form]
        lines.append("f " + " ".join(tokens))
    path.write_text("\n".join(lines) + "\n")
    return path


@pytest.mark.parametrize("form", ["v", "v/vt", "v//vn", "v/vt/vn"])
def test_plain_obj_gives_every_corner_what_trimesh_gives(tmp_path, form, by_trimesh):
    extra = ("# a comment", "mtllib torus.mtl", "o Torus", "g body", "usemtl metal", "s off")
    path = torus_obj(tmp_path / "torus.obj", form, extra)
    assert read_plain_obj(path) is not None
    ours, theirs = meshes.load_mesh(path), by_trimesh(path)
    assert_same_corners(ours, theirs)
    # the same vertices, each distinct (position, UV, normal) once
    rows = np.concatenate([a for a in corners(ours) if a is not None], axis=1)
    assert len(np.unique(rows, axis=0)) == len(ours.positions)


def test_plain_obj_takes_the_first_numbers_of_longer_records(tmp_path, by_trimesh):
    path = tmp_path / "coloured.obj"
    path.write_text(
        "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nvt 0 0 0\nvt 1 0 0\nvt 0 1 0\nf 1/1 2/2 3/3\n"
    )  # vertex colours after the positions, UVW texture coordinates
    ours, theirs = meshes.load_mesh(path), by_trimesh(path)
    assert ours.positions.tolist() == [[0, 0, 0], [1, 0, 0], [0, 1, 0]]
    assert ours.uvs.tolist() == [[0, 0], [1, 0], [0, 1]]
    assert_same_corners(ours, theirs)


@pytest.mark.shared_assets
@pytest.mark.parametrize(
    "name", ["spot/spot_triangulated.obj", "icosphere/icosphere3_smart_uv.obj"]
)
def test_the_shared_obj_meshes_read_as_trimesh_reads_them(name, by_trimesh):
    from _paths import ASSETS

    path = ASSETS / "meshes" / name
    if not path.is_file():
        pytest.skip(f"{path} is missing")
    assert read_plain_obj(path) is not None
    assert_same_corners(meshes.load_mesh(path), by_trimesh(path))


@pytest.mark.parametrize(
    "text",
    [
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 4 3\n",  # a quad
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -3 -2 -1\n",  # relative indices
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\nusemtl b\nf 3 2 1\n",  # two materials
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nf 1/1 2/1 3/1\nf 1 2 3\n",  # mixed forms
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nl 1 2\nf 1 2 3\n",  # a line record
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",  # out of range
        "v 0 0 0\nv 1 0 \\\n0\nv 0 1 0\nf 1 2 3\n",  # a continuation
    ],
)
def test_anything_else_is_left_to_trimesh(tmp_path, text):
    path = tmp_path / "other.obj"
    path.write_text(text)
    assert read_plain_obj(path) is None
