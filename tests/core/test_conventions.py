"""The conventions module against the specs it cites, derived by hand."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from envtool.core import conventions as C


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angle(a, b):
    """Angle between direction arrays, robust near 0 (atan2 of cross and dot)."""
    a, b = unit(a), unit(b)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), (a * b).sum(-1))


@pytest.mark.parametrize(
    "direction, face, s, t",
    [
        # OpenGL 4.6 table 8.19, worked by hand for points inside each face
        ((1, 0.5, 0.25), 0, (-0.25 + 1) / 2, (-0.5 + 1) / 2),
        ((-1, 0.5, 0.25), 1, (0.25 + 1) / 2, (-0.5 + 1) / 2),
        ((0.5, 1, 0.25), 2, (0.5 + 1) / 2, (0.25 + 1) / 2),
        ((0.5, -1, 0.25), 3, (0.5 + 1) / 2, (-0.25 + 1) / 2),
        ((0.5, 0.25, 1), 4, (0.5 + 1) / 2, (-0.25 + 1) / 2),
        ((0.5, 0.25, -1), 5, (-0.5 + 1) / 2, (-0.25 + 1) / 2),
    ],
)
def test_face_table_matches_opengl(direction, face, s, t):
    f, ss, tt = C.directions_to_cube(np.array([direction], float))
    assert f[0] == face
    assert ss[0] == pytest.approx(s)
    assert tt[0] == pytest.approx(t)


def test_face_directions_invert_face_selection():
    n = 7
    d = C.face_directions(n, dtype=np.float64)
    f, s, t = C.directions_to_cube(d)
    assert (f == np.arange(6)[:, None, None]).all()
    centres = (np.arange(n) + 0.5) / n
    np.testing.assert_allclose(s, np.broadcast_to(centres[None, None, :], s.shape), atol=1e-12)
    np.testing.assert_allclose(t, np.broadcast_to(centres[None, :, None], t.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(d, axis=-1), 1, atol=1e-12)
    assert not d.flags.writeable


def test_top_row_of_side_faces_looks_up():
    d = C.face_directions(4, dtype=np.float64)
    for f in (0, 1, 4, 5):
        assert (d[f, 0, :, 1] > d[f, -1, :, 1]).all()
    # +Y's first row is towards -Z (tc = +rz grows down the face)
    assert (d[2, 0, :, 2] < 0).all() and (d[3, 0, :, 2] > 0).all()


@pytest.mark.parametrize("n", [1, 2, 5, 64])
def test_texel_solid_angles_sum_to_a_sixth_of_the_sphere(n):
    omega = C.face_texel_solid_angles(n)
    assert omega.sum() == pytest.approx(4 * np.pi / 6, rel=1e-12)
    if n == 1:
        assert omega[0, 0] == pytest.approx(2 * np.pi / 3)


def test_texel_solid_angle_matches_jacobian_at_centre():
    n = 1001  # the centre texel is tiny: Omega ~ (2/n)^2 (1 + 0)^(-3/2)
    omega = C.face_texel_solid_angles(n)
    assert omega[500, 500] == pytest.approx((2 / n) ** 2, rel=1e-5)


def test_default_latlong_convention():
    # +Z at the centre, +X at u = 3/4, -X at 1/4, +Y top, seam at -Z
    u, v = C.directions_to_latlong(np.array([[0, 0, 1], [1, 0, 0], [-1, 0, 0], [0, 1, 0.0]]))
    np.testing.assert_allclose(u[:3], [0.5, 0.75, 0.25])
    assert v[3] == 0
    u, _ = C.directions_to_latlong(np.array([[1e-9, 0, -1], [-1e-9, 0, -1]]))
    assert u[0] == pytest.approx(1.0) and u[1] == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize(
    "name, centre, three_quarter",
    [
        ("cmft", (0, 0, 1), (1, 0, 0)),
        ("gltf", (1, 0, 0), (0, 0, 1)),
        ("blender", (1, 0, 0), (0, -1, 0)),
        ("openexr", (0, 0, 1), (-1, 0, 0)),
    ],
)
def test_latlong_presets(name, centre, three_quarter):
    conv = C.get_latlong_convention(name)
    # an odd size puts a pixel centre exactly on u = 1/2 and on the equator
    h, w = 9, 17 if conv.edge_inclusive else 16
    d = C.latlong_directions(h, w, name)
    if conv.edge_inclusive:
        np.testing.assert_allclose(d[4, 8], centre, atol=1e-12)
        np.testing.assert_allclose(d[4, 12], three_quarter, atol=1e-12)
        # the first and last columns are the same seam; rows 0 and -1 the poles
        np.testing.assert_allclose(d[:, 0], d[:, -1], atol=1e-12)
        up = (0, 0, 1) if name == "blender" else (0, 1, 0)
        np.testing.assert_allclose(d[0, 3], up, atol=1e-12)
    u, v = C.directions_to_latlong(np.array([centre, three_quarter], float), name)
    np.testing.assert_allclose(u, [0.5, 0.75], atol=1e-12)
    np.testing.assert_allclose(v, [0.5, 0.5], atol=1e-12)


def test_blender_preset_puts_z_up():
    u, v = C.directions_to_latlong(np.array([[0, 0, 1.0]]), "blender")
    assert v[0] == 0


@pytest.mark.parametrize("name", ["cmft", "gltf", "blender", "openexr"])
def test_latlong_round_trip(name):
    h, w = 32, 64
    conv = C.get_latlong_convention(name)
    d = C.latlong_directions(h, w, name)
    u, v = C.directions_to_latlong(d, name)
    if conv.edge_inclusive:
        uu = np.arange(w) / (w - 1)
        # the seam column may come back as 0 or 1
        du = np.minimum(np.abs(u - uu[None, :]), 1 - np.abs(u - uu[None, :]))
        vv = np.arange(h) / (h - 1)
    else:
        du = u - ((np.arange(w) + 0.5) / w)[None, :]
        vv = (np.arange(h) + 0.5) / h
    # at the poles u is arbitrary; elsewhere exact
    interior = slice(1, -1) if conv.edge_inclusive else slice(None)
    assert np.abs(du[interior]).max() < 1e-12
    assert np.abs(v - vv[:, None]).max() < 1e-12


def test_latlong_solid_angles():
    for name, h, w in (("cmft", 8, 16), ("openexr", 9, 17)):
        omega = C.latlong_pixel_solid_angles(h, w, name)
        columns = w - 1 if name == "openexr" else w
        assert omega.sum() * columns == pytest.approx(4 * np.pi)


def test_sphere_map_centre_rim_and_up():
    d, inside = C.sphere_directions(5)
    np.testing.assert_allclose(d[2, 2], (0, 0, 1), atol=1e-12)  # centre faces the viewer
    assert d[0, 2, 1] > 0  # row 0 shows +Y
    assert inside[2, 2] and not inside[0, 0]
    # the rim maps to -Z: pixel centres outside the disc clamp onto it
    np.testing.assert_allclose(d[0, 0], (0, 0, -1), atol=1e-12)


def test_sphere_map_formula_of_gl_sphere_map():
    r = unit([[0.3, -0.4, 0.5]])
    m = 2 * np.sqrt(r[0, 0] ** 2 + r[0, 1] ** 2 + (r[0, 2] + 1) ** 2)
    u, v = C.directions_to_sphere(r)
    assert u[0] == pytest.approx(r[0, 0] / m + 0.5)
    assert 1 - v[0] == pytest.approx(r[0, 1] / m + 0.5)


def test_sphere_map_singular_point_is_finite():
    u, v = C.directions_to_sphere(np.array([[0, 0, -1.0]]))
    assert np.isfinite(u).all() and np.isfinite(v).all()
    assert (u[0] - 0.5) ** 2 + (v[0] - 0.5) ** 2 == pytest.approx(0.25)


def test_angular_map_centre_rim_and_right():
    d, inside = C.angular_directions(5)
    np.testing.assert_allclose(d[2, 2], (0, 0, -1), atol=1e-12)  # centre: forward -Z
    assert d[2, 4, 0] > 0 and d[0, 2, 1] > 0  # +X right, +Y up
    # rho = 1/2 is 90 degrees from -Z
    d2, _ = C.angular_directions(4)
    assert np.isfinite(d2).all()
    u, v = C.directions_to_angular(np.array([[0, 0, 1.0], [0, 0, -1.0], [1, 0, 0]]))
    assert np.isfinite(u).all() and np.isfinite(v).all()
    assert (u[0] - 0.5) ** 2 + (v[0] - 0.5) ** 2 == pytest.approx(0.25)  # +Z: the rim
    assert (u[1], v[1]) == (0.5, 0.5)  # -Z: the centre
    assert u[2] == pytest.approx(0.75) and v[2] == pytest.approx(0.5)  # +X at rho = 1/2


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-1, 1),
    st.floats(-1, 1),
    st.floats(-1, 1),
)
def test_direction_uv_direction_round_trips(x, y, z):
    d = np.array([[x, y, z]])
    if np.linalg.norm(d) < 1e-3:
        return
    d = unit(d)
    # cube
    f, s, t = C.directions_to_cube(d)
    major, s_axis, t_axis = C.FACE_AXES[f[0]]
    back = major + (2 * s[0] - 1) * s_axis + (2 * t[0] - 1) * t_axis
    assert angle(back, d[0]) < 1e-9
    # lat-long, default convention
    u, v = C.directions_to_latlong(d)
    phi, lat = (u[0] - 0.5) * 2 * np.pi, (0.5 - v[0]) * np.pi
    back = np.array([np.cos(lat) * np.sin(phi), np.sin(lat), np.cos(lat) * np.cos(phi)])
    assert angle(back, d[0]) < 1e-9
    # angular: theta = pi rho
    u, v = C.directions_to_angular(d)
    p, q = 2 * u[0] - 1, 1 - 2 * v[0]
    rho = np.hypot(p, q)
    assert rho * np.pi == pytest.approx(angle(d[0], [0, 0, -1]), abs=1e-9)
