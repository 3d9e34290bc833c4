"""resize_cube, cube_to_sphere and cube_to_angular against analytic answers."""

import numpy as np
import pytest

from envtool.core import conventions as C
from envtool.core.cube.projections import cube_to_angular, cube_to_sphere
from envtool.core.cube.resize import resize_cube
from envtool.errors import InvalidInputError, ParameterError


def _face_colours(n):
    faces = np.zeros((6, n, n, 3), np.float32)
    for f in range(6):
        faces[f] = [f + 1, 10 * (f + 1), 0.5]
    return faces


def test_same_size_is_the_cube_itself():
    faces = np.random.default_rng(1).random((6, 8, 8, 2), dtype=np.float32)
    np.testing.assert_array_equal(resize_cube(faces, 8), faces)


def test_area_halving_keeps_the_energy_exactly():
    # 2N -> N with k = 2: the sub-texel centres are the source texel centres, so
    # each new texel is the solid-angle-weighted mean of its four source texels
    rng = np.random.default_rng(2)
    faces = rng.random((6, 32, 32, 3), dtype=np.float32)
    small = resize_cube(faces, 16, filter="area")
    fine = C.face_texel_solid_angles(32)[None, ..., None]
    coarse = C.face_texel_solid_angles(16)[None, ..., None]
    np.testing.assert_allclose((small * coarse).sum(), (faces * fine).sum(), rtol=1e-5)
    omega = C.face_texel_solid_angles(32)
    block = faces[0, :2, :2] * omega[:2, :2, None]
    expected = block.sum(axis=(0, 1)) / omega[:2, :2].sum()
    np.testing.assert_allclose(small[0, 0, 0], expected, rtol=1e-5)


def test_constant_cube_stays_constant_up_and_down():
    faces = np.full((6, 12, 12, 1), 0.25, np.float32)
    for size, filt in [(5, "area"), (30, "bilinear"), (7, "bicubic"), (3, "nearest")]:
        np.testing.assert_allclose(resize_cube(faces, size, filter=filt), 0.25, atol=1e-6)


def test_bad_arguments():
    with pytest.raises(InvalidInputError):
        resize_cube(np.zeros((5, 4, 4, 3)), 2)
    with pytest.raises(ParameterError):
        resize_cube(np.zeros((6, 4, 4, 3)), 0)
    with pytest.raises(ParameterError):
        resize_cube(np.zeros((6, 4, 4, 3)), 2, filter="lanczos")


def test_sphere_and_angular_centres_and_rims():
    faces = _face_colours(16)
    pz, nz = C.FACE_TOKENS.index("pz"), C.FACE_TOKENS.index("nz")
    sphere = cube_to_sphere(faces, 33, filter="nearest")
    np.testing.assert_allclose(sphere[16, 16], faces[pz, 0, 0])  # a GL sphere map sees +Z
    assert (sphere[0, 0] == 0).all()  # outside the disc
    angular = cube_to_angular(faces, 33, filter="nearest")
    np.testing.assert_allclose(angular[16, 16], faces[nz, 0, 0])  # Debevec: centre -Z
    # the top of either disc looks up (+Y)
    py = C.FACE_TOKENS.index("py")
    np.testing.assert_allclose(angular[8, 16], faces[py, 0, 0])
    np.testing.assert_allclose(sphere[2, 16], faces[py, 0, 0])
