"""Tests of envtool.core.tangents.mikktspace: analytic frames, the reference, extremes."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from _paths import ASSETS as _ASSETS
from _paths import TESTS as _TESTS
from hypothesis import given, settings
from hypothesis import strategies as st
from mikktspace_reference import node_reference, unindexed

from envtool.core.tangents.mikktspace import (
    DEFAULT_TANGENT,
    angle_weighted_normals,
    vertex_tangents,
    weld_rows,
)
from envtool.errors import InvalidInputError, ParameterError

TESTS = _TESTS
ASSETS = _ASSETS
MIRROR_TEST = ASSETS / "meshes" / "NormalTangentMirrorTest" / "NormalTangentMirrorTest.gltf"
METHODS = ("mikktspace", "lengyel")


# --------------------------------------------------------------------- helpers


def grid(nx, ny, *, z=None, uv_scale=(1.0, 1.0), offset=(0.0, 0.0, 0.0), size=1.0):
    """A flat (or z(x, y)) grid in the xy plane, counter-clockwise seen from +z."""
    xs, ys = np.meshgrid(np.linspace(0, size, nx + 1), np.linspace(0, size, ny + 1))
    zs = np.zeros_like(xs) if z is None else z(xs, ys)
    p = np.stack([xs, ys, zs], -1).reshape(-1, 3) + np.asarray(offset)
    uv = np.stack([xs / size * uv_scale[0], ys / size * uv_scale[1]], -1).reshape(-1, 2)
    idx = np.arange((nx + 1) * (ny + 1)).reshape(ny + 1, nx + 1)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    n = np.tile([0.0, 0.0, 1.0], (len(p), 1))
    return p, n, uv, faces


def cylinder(n_around=16, n_up=4, radius=1.0, height=2.0):
    """Open cylinder about +z with a UV seam at phi = 0 (u = 0 and u = 1 split)."""
    phi = np.linspace(0, 2 * np.pi, n_around + 1)
    zs = np.linspace(0, height, n_up + 1)
    pp, zz = np.meshgrid(phi, zs, indexing="ij")
    p = np.stack([radius * np.cos(pp), radius * np.sin(pp), zz], -1).reshape(-1, 3)
    n = np.stack([np.cos(pp), np.sin(pp), np.zeros_like(pp)], -1).reshape(-1, 3)
    uv = np.stack([pp / (2 * np.pi), zz / height], -1).reshape(-1, 2)
    idx = np.arange((n_around + 1) * (n_up + 1)).reshape(n_around + 1, n_up + 1)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return p, n, uv, faces


def random_manifold_mesh(seed):
    """A wavy grid with shuffled triangles, mirrored islands, flipped, zero-UV-area and
    collapsed triangles (everything MikkTSpace treats specially), unindexed, float32."""
    rng = np.random.default_rng(seed)
    nx, ny = rng.integers(3, 12, size=2)
    p, _, uv, faces = grid(int(nx), int(ny), z=lambda x, y: 0.2 * np.sin(3 * x) * np.cos(2 * y))
    faces = faces[rng.permutation(len(faces))]
    cp, cuv = p[faces].copy(), uv[faces].copy() * rng.uniform(0.5, 2.0)
    right = cp.mean(axis=1)[:, 0] > 0.5
    cuv[right, :, 0] = 1.0 - cuv[right, :, 0]  # mirror seam at x = 0.5
    flip = rng.random(len(faces)) < rng.uniform(0, 0.4)
    cuv[flip, :, 1] *= -1.0
    zero = rng.random(len(faces)) < rng.uniform(0, 0.3)
    cuv[zero] = cuv[zero, :1]
    collapse = rng.random(len(faces)) < rng.uniform(0, 0.2)
    cp[collapse, 1] = cp[collapse, 0]
    x, y = cp[..., 0], cp[..., 1]
    cn = np.stack(
        [
            -0.6 * np.cos(3 * x) * np.cos(2 * y),
            0.4 * np.sin(3 * x) * np.sin(2 * y),
            np.ones_like(x),
        ],
        -1,
    )
    cn /= np.linalg.norm(cn, axis=-1, keepdims=True)
    return (
        cp.reshape(-1, 3).astype(np.float32),
        cn.reshape(-1, 3).astype(np.float32),
        cuv.reshape(-1, 2).astype(np.float32),
    )


def read_mirror_test():
    if not MIRROR_TEST.is_file():
        pytest.skip(f"asset missing: {MIRROR_TEST}")
    doc = json.loads(MIRROR_TEST.read_text())
    blob = (MIRROR_TEST.parent / doc["buffers"][0]["uri"]).read_bytes()

    def accessor(i):
        a = doc["accessors"][i]
        view = doc["bufferViews"][a["bufferView"]]
        dtype = {5126: "<f4", 5123: "<u2", 5125: "<u4"}[a["componentType"]]
        width = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4}[a["type"]]
        start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
        return np.frombuffer(blob, dtype, a["count"] * width, start).reshape(a["count"], width)

    prim = doc["meshes"][0]["primitives"][0]
    at = prim["attributes"]
    uv = accessor(at["TEXCOORD_0"]).copy()
    uv[:, 1] = 1.0 - uv[:, 1]  # glTF v down -> MikkTSpace v up, as Blender's exporter
    return (
        accessor(at["POSITION"]),
        accessor(at["NORMAL"]),
        uv,
        accessor(prim["indices"]).reshape(-1, 3).astype(np.int64),
        accessor(at["TANGENT"]),
    )


def angle_deg(a, b):
    a = a / np.linalg.norm(a, axis=1, keepdims=True)
    b = b / np.linalg.norm(b, axis=1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", a, b), -1, 1)))


# ---------------------------------------------------------------- analytic frames


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize(
    ("uv_scale", "expected"),
    [
        ((1, 1), (1, 0, 0, 1)),
        ((3, 0.5), (1, 0, 0, 1)),
        ((1, -1), (1, 0, 0, -1)),
        ((-1, 1), (-1, 0, 0, -1)),
        ((-2, -2), (-1, 0, 0, 1)),
    ],
)
def test_plane_frame_follows_uv_axes(method, uv_scale, expected):
    # On a plane with u = a x and v = b y, T points along +x where a > 0 and
    # B = w N x T points along +y where b > 0.
    p, n, uv, faces = grid(4, 3, uv_scale=uv_scale)
    result = vertex_tangents(p, n, uv, faces, method=method)
    np.testing.assert_allclose(result.tangents, np.tile(expected, (faces.size, 1)), atol=1e-12)
    flipped = (np.sign(uv_scale[0]) * np.sign(uv_scale[1])) < 0
    assert result.report.mirrored_triangles == (len(faces) if flipped else 0)
    assert result.report.default_tangent_corners == 0


def test_mirrored_quad_pair_splits_at_the_seam():
    # Two unit quads side by side, u = |x|: the left one is mirrored. The seam
    # vertices at x = 0 have the same (position, normal, uv) on both sides, so
    # they are welded, and only the orientation rule keeps the frames apart.
    p = np.array([[-1, 0, 0], [0, 0, 0], [1, 0, 0], [-1, 1, 0], [0, 1, 0], [1, 1, 0]], float)
    uv = np.stack([np.abs(p[:, 0]), p[:, 1]], axis=1)
    n = np.tile([0.0, 0.0, 1.0], (6, 1))
    faces = np.array([[0, 1, 4], [0, 4, 3], [1, 2, 5], [1, 5, 4]])
    mikk = vertex_tangents(p, n, uv, faces).tangents.reshape(4, 3, 4)
    np.testing.assert_allclose(mikk[:2], np.broadcast_to([-1, 0, 0, -1], (2, 3, 4)), atol=1e-12)
    np.testing.assert_allclose(mikk[2:], np.broadcast_to([1, 0, 0, 1], (2, 3, 4)), atol=1e-12)
    # Lengyel sums both sides into one frame per welded vertex: at vertex 1 (one
    # left triangle, two right ones) the sum points right, wrong for the left quad.
    lengyel = vertex_tangents(p, n, uv, faces, method="lengyel").tangents.reshape(4, 3, 4)
    np.testing.assert_allclose(lengyel[0, 1], [1, 0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(lengyel[2:, 0], [[1, 0, 0, 1]] * 2, atol=1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_cylinder_tangent_is_the_circle_direction(method):
    # u = phi / 2pi, v = z / h: T = (-sin phi, cos phi, 0) everywhere (each face's
    # chord projects exactly onto it), B = +z, so w = +1, also at the u = 0/1 seam.
    p, n, uv, faces = cylinder()
    result = vertex_tangents(p, n, uv, faces, method=method)
    c = faces.reshape(-1)
    phi = np.arctan2(p[c, 1], p[c, 0])
    expected = np.stack([-np.sin(phi), np.cos(phi), np.zeros_like(phi)], axis=1)
    np.testing.assert_allclose(result.tangents[:, :3], expected, atol=1e-12)
    np.testing.assert_array_equal(result.tangents[:, 3], 1.0)


# ------------------------------------------------------------------ the reference


@pytest.mark.parametrize("seed", range(12))
def test_matches_reference_mikktspace(seed):
    p, n, uv = random_manifold_mesh(seed)
    ours = vertex_tangents(p, n, uv).tangents
    ref = node_reference(p, n, uv)
    # the reference leaves a zero vector where a group's sum vanishes; envtool
    # gives the default tangent there (none occur in these meshes)
    assert np.all(np.linalg.norm(ref[:, :3], axis=1) > 0.5)
    np.testing.assert_allclose(ours[:, :3], ref[:, :3], atol=1e-4, rtol=0)
    np.testing.assert_array_equal(ours[:, 3], ref[:, 3])


def test_many_zero_uv_area_triangles_follow_the_reference_order():
    # Squash the UVs of every vertex of 10 % of the triangles of an indexed
    # cylinder onto one point: a third of the triangles get zero UV area, and
    # they bridge groups, whose orientation the first group to reach them fixes
    # (the reference's one order-dependent rule, replayed corner by corner).
    rng = np.random.default_rng(7)
    p, n, uv, faces = cylinder(40, 25)
    uv = uv.copy()
    squash = faces[rng.random(len(faces)) < 0.1]
    uv[squash[:, 1]] = uv[squash[:, 0]]
    uv[squash[:, 2]] = uv[squash[:, 0]]
    result = vertex_tangents(p, n, uv, faces)
    assert result.report.zero_uv_area_triangles > len(faces) // 5
    ref = node_reference(*unindexed(p, n, uv, faces))
    np.testing.assert_allclose(result.tangents[:, :3], ref[:, :3], atol=1e-4, rtol=0)
    np.testing.assert_array_equal(result.tangents[:, 3], ref[:, 3])


def test_opposite_derivatives_split_a_group_as_in_the_reference():
    # A fan of 8 triangles mapped by uv = z^2 (orientation kept, angles doubled):
    # triangles k and k + 4 are point reflections with the same UVs, so their
    # derivatives are exactly opposite. Under genTangSpaceDefault (180 degrees)
    # exactly opposite members fall into other subgroups: the centre corners get
    # the sum of their own subgroup, not the (zero) sum of the group.
    half = np.stack([np.cos(np.arange(4) * np.pi / 4), np.sin(np.arange(4) * np.pi / 4)], 1)
    xy = np.concatenate([[[0.0, 0.0]], half, -half]).astype(np.float32)
    p = np.c_[xy, np.zeros(9, np.float32)]
    uv = np.stack([xy[:, 0] ** 2 - xy[:, 1] ** 2, 2 * xy[:, 0] * xy[:, 1]], 1)
    n = np.tile(np.float32([0, 0, 1]), (9, 1))
    faces = np.array([[0, 1 + k, 1 + (k + 1) % 8] for k in range(8)])
    corners = unindexed(p, n, uv, faces)
    ours = vertex_tangents(*corners).tangents
    ref = node_reference(*corners)
    np.testing.assert_allclose(ours, ref, atol=1e-6, rtol=0)
    # triangle 0's subgroup drops 3, 4 (opposite vOs) and 4, 5 (opposite vOt):
    # (1, 0) + (0, -1) + (0, -1) + (0, 1) + (1, 0) = (2, -1)
    np.testing.assert_allclose(ours[0, :3], np.array([2, -1, 0]) / np.sqrt(5), atol=1e-6)


@pytest.mark.shared_assets
def test_mirror_test_asset_against_blender_and_reference():
    p, n, uv, faces, blender = read_mirror_test()
    result = vertex_tangents(p, n, uv, faces)
    c = faces.reshape(-1)
    assert result.report.mirrored_triangles > 0  # the asset's point: mirrored UVs
    assert angle_deg(result.tangents[:, :3], blender[c, :3].astype(float)).max() < 0.05
    np.testing.assert_array_equal(result.tangents[:, 3], blender[c, 3])
    ref = node_reference(*unindexed(p, n, uv.astype(np.float32), faces))
    np.testing.assert_allclose(result.tangents[:, :3], ref[:, :3], atol=1e-4, rtol=0)
    np.testing.assert_array_equal(result.tangents[:, 3], ref[:, 3])


@pytest.mark.shared_assets
@pytest.mark.parametrize(
    ("name", "unwrap"),
    [
        ("spot/spot_triangulated.obj", False),
        ("spot/spot_triangulated.obj", True),
        ("icosphere/icosphere3_smart_uv.obj", True),
        ("Suzanne_gltf/Suzanne.gltf", False),
    ],
)
def test_real_meshes_and_xatlas_charts_match_the_reference(name, unwrap):
    from envtool.io.meshes import load_mesh, unwrap_uvs

    path = ASSETS / "meshes" / name
    if not path.is_file():
        pytest.skip(f"asset missing: {path}")
    mesh = load_mesh(path)
    if unwrap:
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


@pytest.mark.shared_assets
def test_indexed_and_unindexed_layouts_agree():
    p, n, uv, faces, _ = read_mirror_test()
    indexed = vertex_tangents(p, n, uv, faces).tangents
    flat = vertex_tangents(*unindexed(p, n, uv, faces)).tangents
    np.testing.assert_array_equal(indexed, flat)


# ------------------------------------------------------------------- invariants


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), method=st.sampled_from(METHODS))
def test_frames_are_unit_orthogonal_signed_and_rotate_with_the_mesh(seed, method):
    rng = np.random.default_rng(seed)
    p, n, uv, faces = cylinder(int(rng.integers(5, 12)), int(rng.integers(1, 4)))
    uv = uv * rng.choice([-1.0, 1.0], size=2)
    result = vertex_tangents(p, n, uv, faces, method=method)
    t = result.tangents
    np.testing.assert_allclose(np.linalg.norm(t[:, :3], axis=1), 1.0, atol=1e-12)
    assert set(np.unique(t[:, 3])) <= {-1.0, 1.0}
    assert result.report.max_abs_tangent_dot_normal < 1e-12
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    q *= np.sign(np.linalg.det(q))  # a rotation
    rotated = vertex_tangents(p @ q.T, n @ q.T, uv, faces, method=method).tangents
    np.testing.assert_allclose(rotated[:, :3], t[:, :3] @ q.T, atol=1e-9)
    np.testing.assert_array_equal(rotated[:, 3], t[:, 3])


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_triangle_order_does_not_matter(seed):
    # MikkTSpace's groups do not depend on triangle order (without zero-UV-area
    # triangles): shuffling the triangles shuffles the corners' frames with them.
    rng = np.random.default_rng(seed)
    p, n, uv, faces = cylinder(9, 3)
    perm = rng.permutation(len(faces))
    a = vertex_tangents(p, n, uv, faces).tangents.reshape(-1, 3, 4)
    b = vertex_tangents(p, n, uv, faces[perm]).tangents.reshape(-1, 3, 4)
    np.testing.assert_allclose(b, a[perm], atol=1e-12)


def test_weld_rows_exact_equality():
    rows = np.array([[1, 2], [0.0, 0], [np.nan, 1], [1, 2], [-0.0, 0], [np.nan, 1], [3, 3]])
    ids, count = weld_rows(rows)
    # -0.0 == 0.0; NaN equals nothing; ids in order of first appearance
    np.testing.assert_array_equal(ids, [0, 1, 2, 0, 1, 3, 4])
    assert count == 5
    near = np.array([[1.0, 2.0], [np.nextafter(1.0, 2.0), 2.0]])
    assert weld_rows(near)[1] == 2


def test_angle_weighted_normals_of_a_cube_corner():
    # At a cube corner three faces meet at right angles: the normal is the
    # diagonal (1, 1, 1) / sqrt 3, whatever the triangulation of the faces.
    p = np.array(
        [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 0], [0, 1, 1], [1, 0, 1]], float
    )
    faces = np.array([[0, 2, 1], [2, 4, 1], [0, 1, 3], [1, 6, 3], [0, 3, 2], [3, 5, 2]])
    normal = angle_weighted_normals(p, faces)[0]
    np.testing.assert_allclose(normal, -np.ones(3) / np.sqrt(3), atol=1e-12)


# ----------------------------------------------------------------------- extremes


@pytest.mark.parametrize("method", METHODS)
def test_far_from_origin_with_millimetre_features(method):
    # 1e5 m from the origin, 1 mm triangles: the same frames as at the origin.
    near = grid(6, 6, size=1e-3, z=lambda x, y: 200 * x * x)
    far = grid(6, 6, size=1e-3, z=lambda x, y: 200 * x * x, offset=(1e5, -1e5, 1e5))
    a = vertex_tangents(*near, method=method).tangents
    b = vertex_tangents(*far, method=method).tangents
    assert np.isfinite(b).all()
    np.testing.assert_allclose(b, a, atol=1e-6)


@pytest.mark.parametrize("method", METHODS)
def test_tiny_triangles(method):
    p, n, uv, faces = grid(3, 3, size=1e-15)
    result = vertex_tangents(p, n, uv, faces, method=method)
    np.testing.assert_allclose(result.tangents, np.tile([1, 0, 0, 1], (faces.size, 1)), atol=1e-9)


@pytest.mark.parametrize("method", METHODS)
def test_zero_uv_area_gives_the_default_and_says_so(method):
    p, n, uv, faces = grid(2, 2)
    uv[:] = 0.25
    result = vertex_tangents(p, n, uv, faces, method=method)
    np.testing.assert_array_equal(result.tangents, np.tile(DEFAULT_TANGENT, (faces.size, 1)))
    assert result.report.zero_uv_area_triangles == len(faces)
    assert result.report.default_tangent_corners == faces.size
    assert any("default tangent" in note for note in result.report.problems())


def test_zero_uv_area_triangle_joins_its_neighbours():
    # Squash the UVs of one triangle's three vertices onto one point: that
    # triangle has zero UV area, adds nothing, and its corners join the groups of
    # the neighbours that reach them ("group with anything"), as in the reference.
    p, n, uv, faces = grid(4, 4, z=lambda x, y: 0.3 * x * y)
    uv = uv.copy()
    uv[faces[9]] = uv[faces[9, 0]]
    result = vertex_tangents(p, n, uv, faces)
    assert result.report.zero_uv_area_triangles >= 1
    ref = node_reference(*unindexed(p, n, uv, faces))
    np.testing.assert_allclose(result.tangents[:, :3], ref[:, :3], atol=1e-4, rtol=0)
    np.testing.assert_array_equal(result.tangents[:, 3], ref[:, 3])
    assert result.report.default_tangent_corners == 0


@pytest.mark.parametrize("method", METHODS)
def test_all_degenerate_triangles(method):
    p = np.zeros((9, 3))
    n = np.tile([0.0, 0.0, 1.0], (9, 1))
    uv = np.random.default_rng(0).random((9, 2))
    result = vertex_tangents(p, n, uv, method=method)
    assert np.isfinite(result.tangents).all()
    assert result.report.degenerate_triangles == 3
    np.testing.assert_array_equal(result.tangents, np.tile(DEFAULT_TANGENT, (9, 1)))


def test_degenerate_triangle_copies_its_neighbours_frame():
    p, n, uv, faces = grid(2, 2)
    faces = np.concatenate([faces, [[4, 4, 5]]])  # a sliver with two equal corners
    result = vertex_tangents(p, n, uv, faces)
    assert result.report.degenerate_triangles == 1
    np.testing.assert_allclose(result.tangents[-3:], np.tile([1, 0, 0, 1], (3, 1)), atol=1e-12)


@pytest.mark.parametrize("method", METHODS)
def test_nan_normals_are_repaired_and_reported(method):
    p, n, uv, faces = grid(3, 3, z=lambda x, y: 0.1 * x)
    n = n.copy()
    n[[0, 5]] = np.nan
    n[7] = 0.0
    result = vertex_tangents(p, n, uv, faces, method=method)
    assert np.isfinite(result.tangents).all() and np.isfinite(result.normals).all()
    assert result.report.repaired_normals == 3
    assert any("NaN" in note for note in result.report.problems())


@pytest.mark.parametrize("method", METHODS)
def test_nan_positions_and_uvs_do_not_spread(method):
    p, n, uv, faces = grid(3, 3)
    p = p.copy()
    uv = uv.copy()
    p[0] = np.nan
    uv[15] = np.inf
    result = vertex_tangents(p, n, uv, faces, method=method)
    assert np.isfinite(result.tangents).all()
    assert result.report.degenerate_triangles >= 2


@pytest.mark.parametrize("method", METHODS)
def test_no_faces(method):
    result = vertex_tangents(
        np.zeros((4, 3)), np.zeros((4, 3)), np.zeros((4, 2)), np.zeros((0, 3), int), method=method
    )
    assert result.tangents.shape == (0, 4)
    assert result.report.triangles == 0
    assert "no triangles" in " ".join(result.report.problems())


def test_bad_input_is_named():
    p, n, uv, faces = grid(1, 1)
    with pytest.raises(InvalidInputError, match="faces"):
        vertex_tangents(p, n, uv, faces + 10)
    with pytest.raises(InvalidInputError, match="uvs"):
        vertex_tangents(p, n, uv[:, :1], faces)
    with pytest.raises(InvalidInputError, match="multiple of 3"):
        vertex_tangents(p[:4], n[:4], uv[:4])
    with pytest.raises(ParameterError, match="method"):
        vertex_tangents(p, n, uv, faces, method="blender")


def test_core_imports_no_click_or_io():
    code = (
        "import sys, envtool.core.tangents.mikktspace; "
        "print(any(m in sys.modules for m in ('click', 'OpenImageIO', 'trimesh')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
