"""Tests of the software renderer: camera, mirror sphere, tone mapping, sheet layout."""

import sys

import numpy as np
import pytest
from _paths import ASSETS as _ASSETS_ROOT

from envtool.core.conventions import directions_to_cube, face_directions
from envtool.core.render import mesh as rm
from envtool.core.render import normals as rn
from envtool.core.render import raster as rr
from envtool.core.render import scene as render
from envtool.core.render.sheet import (
    colour_bar_ramp,
    composite_label,
    downsample_to,
    label_font_size,
    sheet_layout,
)

ASSETS = _ASSETS_ROOT


def direction_colour(d):
    """An environment whose radiance is its own direction: the render shows what it looked up."""
    return np.asarray(d, dtype=np.float32)


def nearest_cube_lookup(faces):
    """A test-local nearest-texel cube lookup through the face table."""

    def lookup(d):
        f, s, t = directions_to_cube(d)
        n = faces.shape[1]
        i = np.minimum((t * n).astype(int), n - 1)
        j = np.minimum((s * n).astype(int), n - 1)
        return faces[f.astype(int), i, j]

    return lookup


# --------------------------------------------------------------------- camera


def test_look_at_is_orthonormal_right_handed_and_looks_at_target():
    rot = render.look_at((1.0, 2.0, 3.0), (0.0, 0.0, 0.0))
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    assert np.linalg.det(rot) == pytest.approx(1.0)
    np.testing.assert_allclose(-rot[:, 2], -np.array([1, 2, 3]) / np.sqrt(14), atol=1e-12)
    assert rot[1, 1] > 0  # camera up has a positive world-Y component


@pytest.mark.parametrize("target", [(0.0, 5.0, 0.0), (0.0, -5.0, 0.0)])
def test_look_at_straight_up_or_down_is_still_defined(target):
    rot = render.look_at((0.0, 0.0, 0.0), target)
    np.testing.assert_allclose(rot.T @ rot, np.eye(3), atol=1e-12)
    assert np.all(np.isfinite(rot))
    with pytest.raises(ValueError, match="same point"):
        render.look_at((1, 1, 1), (1, 1, 1))


def test_camera_rays_centre_corners_and_fov():
    cam = render.Camera(eye=(0.0, 0.0, 5.0), width=3, height=3, vertical_fov=np.radians(90))
    rays = render.camera_rays(cam)
    assert rays.shape == (3, 3, 3) and rays.dtype == np.float32
    np.testing.assert_allclose(rays[1, 1], [0, 0, -1], atol=1e-7)
    # pixel centres of a 3-pixel row at +-2/3 of the half-width tan(45 deg) = 1
    np.testing.assert_allclose(
        rays[0, 2], np.array([2 / 3, 2 / 3, -1]) / np.sqrt(17 / 9), rtol=1e-6
    )
    np.testing.assert_allclose(np.linalg.norm(rays, axis=-1), 1, rtol=1e-6)
    one = render.camera_rays(render.Camera(eye=(0.0, 0.0, 1.0), width=1, height=1))
    np.testing.assert_allclose(one[0, 0], [0, 0, -1], atol=1e-7)
    with pytest.raises(ValueError):
        render.camera_rays(render.Camera(eye=(0.0, 0.0, 1.0), vertical_fov=np.pi))


# ----------------------------------------------------------- sphere, reflect


def test_intersect_sphere_hit_miss_and_inside():
    d = np.array([[0, 0, -1], [0, 1, 0], [0, 0, 1]], dtype=np.float64)
    t, hit = render.intersect_sphere((0, 0, 3), d, (0, 0, 0), 1.0)
    assert hit.tolist() == [True, False, False]
    assert t[0] == pytest.approx(2.0) and np.isinf(t[1])
    t, hit = render.intersect_sphere((0, 0, 0), d, (0, 0, 0), 2.0)  # from inside
    assert hit.all() and t == pytest.approx([2.0, 2.0, 2.0])
    # grazing ray: tangent to the sphere at (1, 0, 0)
    t, hit = render.intersect_sphere((1, 0, 3), np.array([0, 0, -1.0]), (0, 0, 0), 1.0)
    assert hit and t == pytest.approx(3.0)


def test_reflect_is_the_mirror_formula():
    n = np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(render.reflect([1.0, -1.0, 0.0], n), [1.0, 1.0, 0.0])
    np.testing.assert_allclose(render.reflect([0.0, -1.0, 0.0], n), [0.0, 1.0, 0.0])  # head-on
    rng = np.random.default_rng(4)
    i = rng.normal(size=(100, 3))
    i /= np.linalg.norm(i, axis=1, keepdims=True)
    nn = rng.normal(size=(100, 3))
    nn /= np.linalg.norm(nn, axis=1, keepdims=True)
    r = render.reflect(i, nn)
    np.testing.assert_allclose(np.linalg.norm(r, axis=1), 1, rtol=1e-12)
    np.testing.assert_allclose(np.sum(r * nn, 1), -np.sum(i * nn, 1), atol=1e-12)  # equal angles
    v = -i
    np.testing.assert_allclose(r, 2 * np.sum(nn * v, 1, keepdims=True) * nn - v, atol=1e-12)


def test_mirror_sphere_centre_reflects_back_and_background_shows_forward():
    view = render.PreviewView("corner", (1.0, 1.0, 1.0))
    out = render.render_mirror_sphere(direction_colour, render.view_camera(view, size=33))
    f = np.ones(3) / np.sqrt(3)
    np.testing.assert_allclose(out.radiance[16, 16], -f, atol=1e-6)  # sphere centre
    assert out.sphere_mask[16, 16] and not out.sphere_mask[0, 0]
    # with a 75 degree field of view the corner pixel is ~ 47 degrees from forward
    assert np.degrees(np.arccos(out.radiance[0, 0] @ f)) == pytest.approx(46.9, abs=0.5)


def test_mirror_sphere_covers_the_analytic_fraction_of_the_image():
    # a unit sphere at distance 3 projects to a disc of radius tan(asin(1/3)) = 1/sqrt(8)
    out = render.render_mirror_sphere(
        direction_colour, render.view_camera(render.PREVIEW_VIEWS[0], size=256)
    )
    half = np.tan(np.radians(37.5))
    expected = np.pi * (1 / np.sqrt(8) / half) ** 2 / 4
    assert out.sphere_mask.mean() == pytest.approx(expected, rel=0.01)
    # the rim reflects directions at grazing incidence: nearly the forward direction
    assert np.all(np.isfinite(out.radiance))


def test_constant_environment_gives_a_constant_image_and_same_bytes_every_run():
    faces = np.full((6, 4, 4, 3), 0.25, np.float32)
    cam = render.view_camera(render.PREVIEW_VIEWS[2], size=64)
    a = render.render_mirror_sphere(nearest_cube_lookup(faces), cam).radiance
    assert np.all(a == np.float32(0.25))
    faces = np.abs(face_directions(16)).astype(np.float32)
    b1 = render.display_to_srgb8(
        render.tone_map(render.render_mirror_sphere(nearest_cube_lookup(faces), cam).radiance)
    )
    b2 = render.display_to_srgb8(
        render.tone_map(render.render_mirror_sphere(nearest_cube_lookup(faces), cam).radiance)
    )
    assert b1.tobytes() == b2.tobytes()


def test_preview_views_look_at_faces_edges_and_corners():
    kinds = {int(np.count_nonzero(v.forward)) for v in render.PREVIEW_VIEWS}
    assert kinds == {1, 2, 3} and len(render.PREVIEW_VIEWS) >= 4
    # the edge view's central pixel lies exactly on the +X / +Z face edge
    cam = render.view_camera(render.PREVIEW_VIEWS[1], size=2)
    rays = render.camera_rays(cam)
    faces = {int(directions_to_cube(rays[i, j])[0]) for i in range(2) for j in range(2)}
    assert faces == {0, 4}


# ------------------------------------------------------------ tone, metrics


def test_tone_map_exposure_clip_and_extremes():
    x = np.array([0.0, 0.125, 0.25, 1.0, 4.0, np.nan, np.inf, -np.inf, -1.0], np.float32)
    out = render.tone_map(x, exposure_ev=2.0)
    assert out.tolist() == [0.0, 0.5, 1.0, 1.0, 1.0, 0.0, 1.0, 0.0, 0.0]
    aces = render.tone_map(np.array([0, 0.1, 1, 10, 1e30], np.float32), operator="aces")
    assert np.all(np.diff(aces) >= 0) and aces[0] == 0 and aces[-1] == 1
    assert aces[2] == pytest.approx(2.54 / 3.16, rel=1e-5)  # the fit at x = 1
    with pytest.raises(ValueError, match="operator"):
        render.tone_map(x, operator="reinhard")


def test_display_to_srgb8_reference_values():
    # sRGB(0.5) = 1.055 * 0.5 ** (1 / 2.4) - 0.055 = 0.735357 -> 187.5 -> 188
    out = render.display_to_srgb8(np.array([0.0, 0.5, 1.0, 2.0, np.nan, 0.0031308]))
    assert out.tolist() == [0, 188, 255, 255, 0, 10]


def test_psnr_db_analytic():
    a = np.zeros((8, 8, 3))
    assert render.psnr_db(a, a + 0.1) == pytest.approx(20.0)
    assert render.psnr_db(a, a) == float("inf")
    with pytest.raises(ValueError, match="shapes"):
        render.psnr_db(a, a[:4])


# ------------------------------------------------------------- sheets, text


def test_label_box_and_ink_are_composited_with_over():
    panel = np.full((40, 80, 3), 0.5, np.float32)
    coverage = np.zeros((6, 10), np.float32)
    coverage[2, 3] = 1.0
    coverage[4, 5] = 0.5
    out = composite_label(panel, coverage, top=1, left=2, pad=2)
    # the box: black at alpha 0.65 over grey 0.5 = 0.35 * 0.5
    assert out[1, 2] == pytest.approx([0.175] * 3)
    assert out[1 + 6 + 3, 2 + 10 + 3] == pytest.approx([0.175] * 3)  # last box pixel
    assert out[1 + 6 + 4, 2] == pytest.approx([0.5] * 3)  # below the box: untouched
    assert out[0, 0] == pytest.approx([0.5] * 3)
    # full ink: white; half ink: white at 0.5 over the box
    assert out[1 + 2 + 2, 2 + 2 + 3].tolist() == [1.0, 1.0, 1.0]
    assert out[1 + 2 + 4, 2 + 2 + 5] == pytest.approx([0.5 * 1.0 + 0.5 * 0.175] * 3)
    # a box larger than the panel is cut at the panel's edge, never wraps around
    tiny = composite_label(np.zeros((3, 3)), np.ones((8, 8), np.float32))
    assert tiny.shape == (3, 3, 3)


def test_sheet_layout_places_cells_row_by_row_under_the_header():
    layout = sheet_layout(3, 10, 20, columns=2, gap=2)
    assert (layout.height, layout.width) == (2 + 2 * 12, 2 + 2 * 22)
    assert layout.origins == ((2, 2), (2, 24), (14, 2))
    titled = sheet_layout(3, 10, 20, columns=2, gap=2, header_height=7)
    assert titled.height == layout.height + 7 + 2
    assert titled.origins[0] == (2 + 7 + 2, 2)
    assert sheet_layout(2, 5, 5, columns=9).width == 4 + 2 * 9  # never more columns than cells
    with pytest.raises(ValueError):
        sheet_layout(0, 10, 10, columns=1)


def test_label_font_size_grows_with_the_cell_and_stays_legible():
    assert label_font_size(64) == 11 and label_font_size(256) == 11
    assert label_font_size(512) == 21 and label_font_size(4096) == 28


def test_colour_bar_ramp_runs_from_zero_to_one():
    ramp = colour_bar_ramp(5, 2)
    assert ramp.shape == (2, 5)
    np.testing.assert_allclose(ramp[1], [0, 0.25, 0.5, 0.75, 1.0])
    assert colour_bar_ramp(1).tolist() == [[0.0]]


def test_core_render_does_not_import_click():
    # (OpenImageIO is not checked: colour-science's colour.io imports it when installed)
    import subprocess

    code = (
        "import sys, envtool.core.render.scene, envtool.core.render.sheet,"
        " envtool.core.render.blend,"
        " envtool.core.render.normals, envtool.core.render.raster, envtool.core.render.mesh;"
        "print('click' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False"]


# ------------------------------------------------------- normal-map shading

CHIP = ASSETS / "height_normal" / "ambientcg_Chip005" / "Chip005_1K"


def test_triangle_normals_of_a_plane_are_its_normal():
    i, j = np.mgrid[0:12, 0:10].astype(np.float64)
    h = 0.3 * j - 0.2 * (-i)  # dh/dx = 0.3, dh/dy = -0.2 (y = -i)
    upper, lower = rn.triangle_normals(h, strength=2.0)
    expected = np.array([-0.6, 0.4, 1.0]) / np.sqrt(0.36 + 0.16 + 1)
    np.testing.assert_allclose(upper[:-1, :-1], np.broadcast_to(expected, (11, 9, 3)), atol=1e-12)
    np.testing.assert_allclose(lower[:-1, :-1], np.broadcast_to(expected, (11, 9, 3)), atol=1e-12)


def test_displaced_shading_of_flat_and_tilted_geometry_is_analytic():
    lights = rn.DEFAULT_LIGHTS
    flat = rn.displaced_shading(np.full((5, 7), 0.7), lights, strength=100.0)
    for index, light in enumerate(lights):
        np.testing.assert_allclose(flat[index], np.sin(light.elevation), rtol=1e-6)
    # a plane: interior texels (away from the wrap-around) see the plane's normal exactly
    i, j = np.mgrid[0:16, 0:16].astype(np.float64)
    h = 0.25 * j + 0.1 * i
    from envtool.core.normals.height import height_to_normals

    got = rn.displaced_shading(h, lights, strength=1.5)
    want = rn.normal_map_shading(height_to_normals(h, strength=1.5, kernel="central"), lights)
    np.testing.assert_allclose(got[:, 2:-2, 2:-2], want[:, 2:-2, 2:-2], atol=1e-6)
    one = rn.displaced_shading(np.zeros((1, 1)), lights)  # 1x1 tiles onto itself: flat
    assert one.shape == (4, 1, 1) and np.all(np.isfinite(one))


def test_fit_strength_recovers_k_and_sees_a_green_flip():
    from envtool.core.normals.height import height_to_normals

    i, j = np.mgrid[0:64, 0:64].astype(np.float64)
    h = np.sin(2 * np.pi * j / 16) * np.cos(2 * np.pi * i / 32)
    gl = height_to_normals(h, strength=3.0, kernel="central")
    dx = height_to_normals(h, strength=3.0, kernel="central", convention="directx")
    assert rn.fit_strength(h, gl) == pytest.approx((3.0, 3.0), rel=1e-4)
    assert rn.fit_strength(h, dx) == pytest.approx((3.0, -3.0), rel=1e-4)
    assert rn.fit_strength(np.zeros((4, 4)), gl[:4, :4]) == (1.0, 1.0)  # no slope


def test_shading_error_and_normal_map_shading_extremes():
    a = np.zeros((2, 3, 3))
    e = rn.shading_error(a, a + 0.1)
    assert e.rmse == pytest.approx([0.1, 0.1]) and e.psnr_db == pytest.approx([20.0, 20.0])
    assert np.all(np.isinf(rn.shading_error(a, a).psnr_db))
    down = rn.normal_map_shading(np.broadcast_to([0.0, 0.0, -1.0], (2, 2, 3)), rn.DEFAULT_LIGHTS)
    assert np.all(down == 0)  # facing away from every light: black, not negative


@pytest.mark.shared_assets
@pytest.mark.skipif(
    not CHIP.with_name("Chip005_1K_NormalGL.jpg").exists(), reason=f"test asset missing: {CHIP}"
)
def test_real_normal_map_scores_clearly_better_than_its_green_flip():
    from envtool.core.normals.height import decode_normals
    from envtool.io.images import read_image

    h = read_image(f"{CHIP}_Displacement.jpg", colorspace="data").pixels[:384, :384, 0]
    gl = decode_normals(read_image(f"{CHIP}_NormalGL.jpg", colorspace="data").pixels)[:384, :384]
    flipped = gl * np.array([1.0, -1.0, 1.0])
    k = rn.fit_strength(h, gl).kx
    reference = rn.displaced_shading(h, rn.DEFAULT_LIGHTS, strength=k)
    right = rn.shading_error(reference, rn.normal_map_shading(gl, rn.DEFAULT_LIGHTS)).rmse
    wrong = rn.shading_error(reference, rn.normal_map_shading(flipped, rn.DEFAULT_LIGHTS)).rmse
    assert np.all(wrong > 1.3 * right)  # every light has a y component
    assert wrong.mean() > 1.6 * right.mean()  # measured 0.117 against 0.064 on the full map
    assert rn.fit_strength(h, flipped).ky < 0 < rn.fit_strength(h, gl).ky


def test_downsample_to_box_filters_by_an_integer_factor():
    p = np.arange(16, dtype=np.float32).reshape(4, 4)
    assert downsample_to(p, 2).tolist() == [[2.5, 4.5], [10.5, 12.5]]
    assert downsample_to(p, 3).shape == (2, 2)
    assert downsample_to(p, 8) is not None and downsample_to(p, 8).shape == (4, 4)


@pytest.mark.parametrize("shape, size", [((61, 47), 8), ((96, 64, 3), 16), ((300, 90, 1), 25)])
def test_downsample_to_is_the_mean_of_each_block(shape, size):
    rng = np.random.default_rng(len(shape) + size)
    p = rng.random(shape, dtype=np.float32)
    f = -(-max(shape[:2]) // size)
    got = downsample_to(p, size)
    rows, cols = shape[0] // f, shape[1] // f
    assert got.shape == (rows, cols, *shape[2:]) and got.dtype == np.float32
    mean = np.array(
        [
            [p[i * f : (i + 1) * f, j * f : (j + 1) * f].mean(axis=(0, 1)) for j in range(cols)]
            for i in range(rows)
        ]
    )  # float64 means, block by block
    np.testing.assert_allclose(got, mean.reshape(got.shape), rtol=0, atol=2e-6)


# ------------------------------------------------------------- rasteriser


def test_perspective_correct_interpolation_matches_ray_plane_intersection():
    # a tilted quad; interpolated world positions must lie where the pixel rays hit its plane
    quad = np.array([[-2.0, -1.0, -1.0], [2.0, -1.0, -1.0], [2.0, 1.5, -6.0], [-2.0, 1.5, -6.0]])
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    cam = render.Camera(
        eye=(0.0, 0.0, 2.0),
        target=(0.0, 0.0, -3.0),
        width=48,
        height=40,
        vertical_fov=np.radians(70),
    )
    buf = rr.rasterize(rr.project_vertices(quad, cam), faces, cam.width, cam.height)
    hit = buf.triangle >= 0
    assert hit.mean() > 0.15
    points = rr.interpolate(quad[faces], buf)[hit]
    rays = render.camera_rays(cam).astype(np.float64)[hit]
    normal = np.cross(quad[1] - quad[0], quad[3] - quad[0])
    t = ((quad[0] - np.array(cam.eye)) @ normal) / (rays @ normal)
    np.testing.assert_allclose(points, np.array(cam.eye) + t[:, None] * rays, atol=1e-5)
    # depth is the distance along the viewing axis
    forward = -cam.rotation[:, 2]
    np.testing.assert_allclose(buf.depth[hit], (points - cam.eye) @ forward, rtol=1e-9)
    np.testing.assert_allclose(buf.barycentric[hit].sum(axis=1), 1.0, atol=1e-12)


def test_shared_edges_leave_no_holes_and_the_nearest_triangle_wins():
    cam = render.Camera(eye=(0.0, 0.0, 3.0), width=31, height=29, vertical_fov=np.radians(60))
    big = np.array([[-9.0, -9.0, 0.0], [9.0, -9.0, 0.0], [9.0, 9.0, 0.0], [-9.0, 9.0, 0.0]])
    buf = rr.rasterize(rr.project_vertices(big, cam), [[0, 1, 2], [0, 2, 3]], 31, 29)
    assert np.all(buf.triangle >= 0)  # a screen-filling quad split in two: every pixel
    near = big * 0.1 + np.array([0.0, 0.0, 1.0])
    both = np.concatenate([near, big])
    for faces in (
        [[4, 5, 6], [4, 6, 7], [0, 1, 2], [0, 2, 3]],
        [[0, 1, 2], [0, 2, 3], [4, 5, 6], [4, 6, 7]],
    ):
        buf = rr.rasterize(rr.project_vertices(both, cam), faces, 31, 29)
        centre = buf.triangle[14, 15]
        assert min(faces[centre]) == 0  # the small near quad, whatever the order
        assert buf.depth[14, 15] == pytest.approx(2.0)


def test_rasterize_drops_back_faces_behind_eye_and_degenerate_triangles():
    cam = render.Camera(eye=(0.0, 0.0, 3.0), width=16, height=16)
    tri = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    proj = rr.project_vertices(tri, cam)
    assert (rr.rasterize(proj, [[0, 1, 2]], 16, 16).triangle >= 0).any()
    assert (rr.rasterize(proj, [[0, 2, 1]], 16, 16).triangle >= 0).any()  # two-sided
    assert not (rr.rasterize(proj, [[0, 2, 1]], 16, 16, cull_backfaces=True).triangle >= 0).any()
    behind = rr.project_vertices(tri + np.array([0.0, 0.0, 5.0]), cam)
    assert not (rr.rasterize(behind, [[0, 1, 2]], 16, 16).triangle >= 0).any()
    flat = rr.project_vertices(np.array([[0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0]]), cam)
    assert not (rr.rasterize(flat, [[0, 1, 2]], 16, 16).triangle >= 0).any()
    empty = rr.rasterize(proj, np.zeros((0, 3), int), 1, 1)
    assert empty.triangle.tolist() == [[-1]] and np.isinf(empty.depth[0, 0])


def test_torus_mesh_is_closed_outward_and_20k_triangles():
    mesh = rr.torus_mesh()
    assert mesh.faces.shape == (20000, 3)
    p = mesh.positions[mesh.faces]
    face_n = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    assert np.all(np.sum(face_n * mesh.normals[mesh.faces].sum(axis=1), axis=1) > 0)
    # every vertex on the torus surface: (sqrt(x^2 + z^2) - R)^2 + y^2 = r^2
    x, y, z = mesh.positions.T
    np.testing.assert_allclose((np.hypot(x, z) - 1.0) ** 2 + y**2, 0.16, atol=1e-12)
    cam = rm.frame_camera(mesh.positions, (0.0, -0.6, -1.0), size=96)
    buf = rr.rasterize(rr.project_vertices(mesh.positions, cam), mesh.faces, 96, 96)
    n = rr.interpolate(mesh.normals[mesh.faces], buf)[buf.triangle >= 0]
    assert np.all(np.linalg.norm(n, axis=1) > 0.99)  # smooth normals barely shrink
    assert 0.3 < (buf.triangle >= 0).mean() < 0.8


def test_sample_texture_of_float32_is_that_of_its_float64_copy():
    rng = np.random.default_rng(8)
    tex = rng.random((37, 53, 3), dtype=np.float32)
    uv = rng.uniform(-2, 3, (500, 2))
    got = rr.sample_texture(tex, uv)
    assert got.dtype == np.float64
    assert np.array_equal(got, rr.sample_texture(tex.astype(np.float64), uv))


def test_sample_texture_is_bilinear_and_tiles():
    tex = np.arange(8, dtype=np.float64).reshape(2, 4, 1)  # rows [0..3], [4..7]
    # texel centre of row 0 (top), column 1: u = 1.5 / 4, v = 1 - 0.5 / 2
    assert rr.sample_texture(tex, [0.375, 0.75])[0] == pytest.approx(1.0)
    assert rr.sample_texture(tex, [1.375, 2.75])[0] == pytest.approx(1.0)  # tiling
    assert rr.sample_texture(tex, [0.5, 0.75])[0] == pytest.approx(1.5)  # between columns
    assert rr.sample_texture(tex, [0.0, 0.75])[0] == pytest.approx(1.5)  # across the u seam


def test_lines_are_gap_free_and_hidden_behind_surfaces():
    cam = render.Camera(eye=(0.0, 0.0, 5.0), width=64, height=64, vertical_fov=np.radians(60))
    rows, cols, depth, seg = rr.rasterize_lines([[-1.0, 0.1, 0.0]], [[1.0, 0.1, 0.0]], cam)
    assert len(set(rows.tolist())) == 1
    assert sorted(cols.tolist()) == list(range(cols.min(), cols.max() + 1))  # no gaps
    assert depth == pytest.approx(5.0)
    wall = np.array([[-3.0, -3.0, 1.0], [3.0, -3.0, 1.0], [0.0, 3.0, 1.0]])
    buf = rr.rasterize(rr.project_vertices(wall, cam), [[0, 1, 2]], 64, 64)
    hidden = rr.rasterize_lines([[-1.0, 0.1, 0.0]], [[1.0, 0.1, 0.0]], cam, buf)
    assert hidden[0].size == 0


def test_normal_mapping_through_frames_flat_map_equals_plain_lambert_and_flipped_w_differs():
    mesh = rr.torus_mesh(ring_segments=40, tube_segments=24)
    from envtool.core.tangents.mikktspace import vertex_tangents

    frames = vertex_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.faces)
    cam = rm.frame_camera(mesh.positions, (0.0, -0.6, -1.0), size=96)
    args = (mesh.positions, mesh.faces, frames.normals.reshape(-1, 3, 3))
    flat_map = np.broadcast_to([0.0, 0.0, 1.0], (4, 4, 3))
    flat = rm.render_normal_mapped(
        *args, frames.tangents.reshape(-1, 3, 4), mesh.uvs[mesh.faces], flat_map, cam, ambient=0.0
    )
    n = rr.interpolate(frames.normals.reshape(-1, 3, 3), flat.buffer)[flat.mask]
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    light = np.array([0.4, 0.8, 0.45]) / np.linalg.norm([0.4, 0.8, 0.45])
    np.testing.assert_allclose(flat.shading[flat.mask], np.maximum(n @ light, 0), atol=1e-6)
    bumps = rm.procedural_bump_normals(64, bumps=4)
    good = rm.render_normal_mapped(
        *args, frames.tangents.reshape(-1, 3, 4), mesh.uvs[mesh.faces], bumps, cam
    )
    wrong_t = frames.tangents.copy()
    wrong_t[:, 3] *= -1  # bitangents flipped: bumps lit from the wrong side
    wrong = rm.render_normal_mapped(
        *args, wrong_t.reshape(-1, 3, 4), mesh.uvs[mesh.faces], bumps, cam
    )
    assert render.psnr_db(good.shading, wrong.shading) < 30
    a = rm.render_normal_mapped(
        *args, frames.tangents.reshape(-1, 3, 4), mesh.uvs[mesh.faces], bumps, cam
    )
    assert a.shading.tobytes() == good.shading.tobytes()  # deterministic


def test_two_sided_lighting_lights_the_back_of_a_quad_as_the_front():
    # a unit quad in z = 0 facing +z, a flat normal map, seen from both sides
    positions = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], np.float64)
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    normals = np.broadcast_to([0.0, 0.0, 1.0], (2, 3, 3))
    tangents = np.broadcast_to([1.0, 0.0, 0.0, 1.0], (2, 3, 4))
    uvs = (positions[faces][..., :2] + 1) / 2
    flat_map = np.broadcast_to([0.0, 0.0, 1.0], (4, 4, 3))
    front = render.Camera(eye=(0.0, 0.0, 4.0), width=32, height=32)
    back = render.Camera(eye=(0.0, 0.0, -4.0), width=32, height=32)
    args = (positions, faces, normals, tangents, uvs, flat_map)
    seen_front = rm.render_normal_mapped(*args, front, light=(0, 0, 1), ambient=0.0)
    seen_back = rm.render_normal_mapped(*args, back, light=(0, 0, -1), ambient=0.0)
    lit_back = rm.render_normal_mapped(*args, back, light=(0, 0, -1), ambient=0.0, two_sided=True)
    assert seen_front.shading[seen_front.mask] == pytest.approx(1.0)  # n . l = 1
    assert seen_back.mask.sum() == seen_front.mask.sum() > 50
    assert seen_back.shading[seen_back.mask].max() == 0.0  # one-sided: the back is black
    assert lit_back.shading[lit_back.mask] == pytest.approx(1.0)  # reversed frame: n . l = 1


def test_frame_lines_are_composited_over_the_picture():
    mesh = rr.torus_mesh(ring_segments=20, tube_segments=12)
    from envtool.core.tangents.mikktspace import vertex_tangents

    frames = vertex_tangents(mesh.positions, mesh.normals, mesh.uvs, mesh.faces)
    starts, ends, kind = rm.frame_segments(
        mesh.positions[mesh.faces].reshape(-1, 3),
        frames.normals,
        frames.tangents,
        length=0.1,
        max_frames=50,
    )
    assert 0 < len(starts) // 3 <= 50 and kind.tolist()[:3] == [0, 1, 2]
    np.testing.assert_allclose(np.linalg.norm(ends - starts, axis=1), 0.1, rtol=1e-9)
    cam = rm.frame_camera(mesh.positions, (0.0, -0.6, -1.0), size=64)
    picture = np.full((64, 64, 3), 0.5, np.float32)
    out = rm.draw_frames(picture, starts, ends, kind, cam)
    changed = np.any(out != picture, axis=-1)
    assert changed.any()
    # a single red line pixel over grey 0.5: 0.85 * (1, 0.1, 0.1) + 0.15 * 0.5
    single_red = np.all(np.isclose(out, [0.925, 0.16, 0.16], atol=1e-5), axis=-1)
    assert single_red.any()
