"""Projections to and from cube maps: direction maps, constants, energy, round trips."""

import numpy as np
import pytest
from _paths import ASSETS as _ASSETS_ROOT

from envtool.core import conventions as C
from envtool.core.cube import projections as P

ASSETS = _ASSETS_ROOT


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def angle(a, b):
    a, b = unit(a), unit(b)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=-1), (a * b).sum(-1))


def smooth_env(d):
    """A smooth analytic environment of direction: three low-order harmonics."""
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack([1.5 + x + 0.5 * y * z, 1.2 + y - 0.3 * x * x, 1.0 + 0.7 * z + 0.2 * x * y], -1)


def test_area_filter_chosen_for_downsampling():
    assert P.choose_filter("auto", 1.0) == ("bilinear", 1)
    f, k = P.choose_filter("auto", 8.1)
    assert f == "area" and k == 9
    assert P.default_cube_size((512, 1024), "latlong") == 256
    assert P.source_ratio((2048, 4096), "latlong", "cube", 1024) == pytest.approx(4 / np.pi)


@pytest.mark.parametrize("convention", ["cmft", "gltf", "blender", "openexr"])
@pytest.mark.parametrize("filter", ["nearest", "bilinear", "bicubic", "area"])
def test_latlong_direction_map(convention, filter):
    n = 33  # odd: the face centres (poles, seam) are exact texels
    conv = C.get_latlong_convention(convention)
    width = 257 if conv.edge_inclusive else 256
    image = C.latlong_directions(128, width, convention).astype(np.float32)
    faces = P.latlong_to_cube(image, n, filter=filter, convention=convention)
    err = angle(faces, C.face_directions(n, dtype=np.float64))
    texel = np.pi / 2 / n
    source_pixel = 2 * np.pi / 256
    # nearest is off by at most half a source pixel diagonal; the point filters
    # interpolate a smooth field and are exact to float32 (the pole too); area
    # returns the mean of the source's piecewise-constant pixels over the
    # footprint, within a fifth of a source pixel of the texel centre
    budget = {"nearest": 0.75 * source_pixel, "area": 0.2 * source_pixel}.get(filter, 1e-3 * texel)
    assert np.isfinite(faces).all()
    assert err.max() < budget, (err.max(), budget)


@pytest.mark.parametrize("filter", ["bilinear", "area"])
def test_angular_direction_map(filter):
    n = 33
    d, _ = C.angular_directions(512)
    faces = P.angular_to_cube(d.astype(np.float32), n, filter=filter)
    ref = C.face_directions(n, dtype=np.float64)
    err = angle(faces, ref)
    assert np.isfinite(faces).all()
    # exact except within a few source pixels of the rim (+Z), where the rim's
    # outside-the-disc pixels are mixed in; the +Z face centre is the singular texel
    away = angle(ref, [0, 0, 1]) > np.radians(20)
    assert err[away].max() < 0.02 * (np.pi / 2 / n)
    assert err[4, n // 2, n // 2] < np.radians(5)


@pytest.mark.parametrize("filter", ["bilinear", "area"])
def test_sphere_direction_map(filter):
    n = 33
    d, _ = C.sphere_directions(512)
    faces = P.sphere_to_cube(d.astype(np.float32), n, filter=filter)
    ref = C.face_directions(n, dtype=np.float64)
    err = angle(faces, ref)
    assert np.isfinite(faces).all()
    away = angle(ref, [0, 0, -1]) > np.radians(30)
    assert err[away].max() < 0.02 * (np.pi / 2 / n)
    # the -Z face centre is the sphere map's singular point (its whole rim)
    assert np.isfinite(faces[5, n // 2, n // 2]).all()


@pytest.mark.parametrize("projection", ["latlong", "sphere", "angular"])
@pytest.mark.parametrize("filter", ["nearest", "bilinear", "bicubic", "area"])
def test_constant_map_gives_constant_faces(projection, filter):
    shape = (64, 128) if projection == "latlong" else (100, 100)
    image = np.full(shape + (4,), [0.25, 3.0, 1e4, 1.0], np.float32)
    faces = P.projection_to_cube(image, projection, 9, filter=filter)
    np.testing.assert_allclose(faces, np.broadcast_to(image[0, 0], faces.shape), rtol=2e-6)


def test_cube_to_latlong_constant_and_directions():
    n = 32
    cube = np.broadcast_to(np.float32([2.0, -1.0, 7.0]), (6, n, n, 3))
    for filter in ("nearest", "bilinear", "bicubic", "area"):
        out = P.cube_to_latlong(cube, 17, filter=filter)
        assert out.shape == (17, 34, 3)
        np.testing.assert_allclose(out, np.broadcast_to([2.0, -1.0, 7.0], out.shape), rtol=2e-6)
    faces = C.face_directions(n).astype(np.float32)
    for convention in ("cmft", "openexr", "blender"):
        out = P.cube_to_latlong(faces, 64, filter="bilinear", convention=convention)
        conv = C.get_latlong_convention(convention)
        ref = C.latlong_directions(64, 128, conv)
        if conv.edge_inclusive:
            ref = C.latlong_directions(64, 128, conv)
        err = angle(out, ref)
        # bilinear interpolation of unit vectors across a texel: the chord error
        # (texel angle)^2 / 8 and the corner average; well under a tenth of a texel
        assert err.max() < 0.1 * (np.pi / 2 / n)


def test_energy_is_conserved_by_the_area_filter():
    rng = np.random.default_rng(7)
    image = rng.gamma(0.5, 2.0, (256, 512, 3)).astype(np.float32)
    omega = C.latlong_pixel_solid_angles(256, 512)
    source = (image * omega[:, None, None]).sum(axis=(0, 1))
    faces = P.latlong_to_cube(image, 24, filter="area")
    cube = (faces * C.face_texel_solid_angles(24)[None, :, :, None]).sum(axis=(0, 1, 2))
    np.testing.assert_allclose(cube, source, rtol=1e-3)


@pytest.mark.shared_assets
def test_energy_of_a_real_hdri_with_a_sun():
    oiio = pytest.importorskip("OpenImageIO")
    path = ASSETS / "equirect_hdr" / "royal_esplanade_1k.hdr"
    if not path.exists():
        pytest.skip(f"asset missing: {path}")
    image = oiio.ImageBuf(str(path)).get_pixels(oiio.FLOAT)
    assert image.max() > 4e4  # the sun
    omega = C.latlong_pixel_solid_angles(*image.shape[:2])
    source = (image * omega[:, None, None]).sum(axis=(0, 1))
    for size in (64, 32):
        faces = P.latlong_to_cube(image, size)  # auto picks area here
        cube = (faces * C.face_texel_solid_angles(size)[None, :, :, None]).sum(axis=(0, 1, 2))
        np.testing.assert_allclose(cube, source, rtol=1e-3)
        assert faces.max() < image.max()  # averaging never overshoots


def test_latlong_cube_latlong_round_trip():
    h = 128
    image = smooth_env(C.latlong_directions(h, 2 * h)).astype(np.float32)
    faces = P.latlong_to_cube(image, 64, filter="bilinear")
    back = P.cube_to_latlong(faces, h, filter="bilinear")
    # two bilinear resamplings of a smooth field: second-order error, here < 1e-3
    assert np.abs(back - image).max() < 1e-3


def test_sphere_cube_sphere_round_trip_away_from_rim():
    s = 256
    d, inside = C.sphere_directions(s)
    image = smooth_env(d).astype(np.float32)
    faces = P.sphere_to_cube(image, 128, filter="bilinear")
    back = P.cube_to_projection(faces, "sphere", s, filter="bilinear")
    p = (np.arange(s) + 0.5) * 2 / s - 1
    r = np.hypot(p[None, :], p[:, None])
    interior = r < 0.9  # 0.9 of the radius: the reflection is 130 degrees from +Z
    assert np.abs(back - image)[interior].max() < 2e-3
    assert (back[~inside] == 0).all()


def test_single_pixel_and_tiny_inputs():
    image = np.float32([[[1.0, 2.0, 3.0], [3.0, 2.0, 1.0]]])  # 1 x 2 lat-long
    for filter in ("nearest", "bilinear", "bicubic", "area"):
        faces = P.latlong_to_cube(image, 1, filter=filter)
        assert faces.shape == (6, 1, 1, 3) and np.isfinite(faces).all()
        assert faces.min() >= 1 - 1e-6 or filter == "bicubic"
    one = np.float32([[[5.0]]])
    assert (P.sphere_to_cube(one, 3) == 5).all()
    assert (P.angular_to_cube(one, 2) == 5).all()
    cube = np.ones((6, 1, 1, 1), np.float32)
    assert (P.cube_to_latlong(cube, 1) == 1).all()


def test_default_size_never_upsamples():
    image = np.zeros((100, 200, 1), np.float32)
    assert P.latlong_to_cube(image).shape == (6, 50, 50, 1)
    cube = np.zeros((6, 8, 8, 1), np.float32)
    assert P.cube_to_latlong(cube).shape == (16, 32, 1)


def test_result_does_not_depend_on_thread_count(monkeypatch):
    rng = np.random.default_rng(3)
    image = rng.random((64, 128, 3), dtype=np.float32)
    monkeypatch.setattr(P, "_BLOCK_SAMPLES", 64)  # many small blocks
    from envtool.core._shared import parallel

    results = []
    for workers in (1, 4):
        monkeypatch.setattr(parallel, "worker_count", lambda w=workers: w)
        results.append(
            [
                P.latlong_to_cube(image, 16, filter="area").tobytes(),  # exact, per face
                P.latlong_to_cube(image, 16, filter="bilinear").tobytes(),  # row blocks
                P.angular_to_cube(image[:, :64], 16, filter="area").tobytes(),  # sub-texels
                P.cube_to_latlong(np.ones((6, 8, 8, 3), np.float32) * image[0, 0], 16).tobytes(),
            ]
        )
    assert results[0] == results[1]


def test_bad_arguments():
    from envtool.errors import InvalidInputError, ParameterError

    image = np.zeros((4, 8, 3), np.float32)
    with pytest.raises(ParameterError, match="size"):
        P.latlong_to_cube(image, 0)
    with pytest.raises(ParameterError, match="filter"):
        P.latlong_to_cube(image, 2, filter="lanczos")
    with pytest.raises(ParameterError, match="convention"):
        P.latlong_to_cube(image, 2, convention="maya")
    with pytest.raises(InvalidInputError):
        P.cube_to_latlong(np.zeros((5, 4, 4, 3)))
