"""height_to_normals against the generated height map's exact normal maps.

Each test here checks on data envtool generates a behaviour that the tests marked
``shared_assets`` in test_height.py check on third-party height/normal pairs.
"""

import numpy as np
import pytest

from envtool.core import samples as S
from envtool.core.normals.height import angular_error, decode_normals, height_to_normals
from envtool.io.images import read_image


def fit_strengths(height, reference):
    """Least-squares kx, ky in slope space between unit-strength normals and ``reference``."""
    n1 = height_to_normals(height, strength=1.0).astype(np.float64)
    gx1, gy1 = n1[..., 0] / n1[..., 2], n1[..., 1] / n1[..., 2]
    z = np.maximum(reference[..., 2], 0.05)
    gx, gy = reference[..., 0] / z, reference[..., 1] / z
    return float((gx1 * gx).sum() / (gx1 * gx1).sum()), float((gy1 * gy).sum() / (gy1 * gy1).sum())


@pytest.mark.parametrize("height_key", ["height", "height_jpg"])
@pytest.mark.parametrize("convention", ["opengl", "directx"])
def test_generated_pairs_agree_and_tell_gl_from_dx(height_pair, height_key, convention):
    height = read_image(height_pair[height_key], colorspace="data").pixels[..., 0]
    reference = decode_normals(read_image(height_pair[convention], colorspace="data").pixels)
    kx, ky = fit_strengths(height, reference)
    assert (ky > 0) == (convention == "opengl"), (kx, ky)  # the y sign is told apart
    assert abs(abs(ky) / kx - 1) < 0.1  # square texels: both axes fit the same strength
    # the fit is near the strength the maps are exact for (finite differences flatten
    # the rivets' steepest slopes, so it comes out a little higher: measured 8.9 and 9.0)
    assert kx == pytest.approx(height_pair["strength"], rel=0.15)
    k = height_pair["strength"]
    other = "directx" if convention == "opengl" else "opengl"
    right = height_to_normals(height, strength=k, convention=convention)
    wrong = height_to_normals(height, strength=k, convention=other)
    err_right = float(np.degrees(angular_error(right, reference)).mean())
    err_wrong = float(np.degrees(angular_error(wrong, reference)).mean())
    # measured 1.01 (16-bit PNG) and 1.27 (8-bit JPEG) degrees at 128 texels; wrong: 14.2
    assert err_right < (1.3 if height_key == "height" else 1.6), err_right
    assert err_wrong > 5 * err_right, (err_right, err_wrong)


def test_exact_normals_are_unit_and_the_conventions_mirror_green():
    gl = S.height_field_normals(64)
    dx = S.height_field_normals(64, convention="directx")
    np.testing.assert_allclose(np.linalg.norm(gl, axis=-1), 1.0, atol=1e-12)
    np.testing.assert_array_equal(dx * [1, -1, 1], gl)
