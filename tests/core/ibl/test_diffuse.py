"""Irradiance and spherical harmonics against Ramamoorthi and Hanrahan's analytic answers."""

import numpy as np
import pytest

from envtool.core import conventions as C
from envtool.core.ibl import diffuse as D
from envtool.errors import ParameterError


def _env(n, f):
    d = C.face_directions(n, dtype=np.float64)
    return f(d[..., 0], d[..., 1], d[..., 2]).astype(np.float32)


def _quadratic(x, y, z):
    return np.stack([2 + x, 1.5 + 0.8 * y, 1 + 0.9 * y * y + 0.4 * x * z], -1)


def test_irradiance_of_a_quadratic_environment_is_exact():
    # E / pi scales band 1 by A1 / pi = 2/3 and band 2 by A2 / pi = 1/4
    env = _env(64, _quadratic)
    got = D.irradiance_cube(env, size=16)

    def truth(x, y, z):
        return np.stack(
            [
                2 + 2 / 3 * x,
                1.5 + 0.8 * 2 / 3 * y,
                1 + 0.9 * (1 / 3 + 1 / 4 * (y * y - 1 / 3)) + 0.1 * x * z,
            ],
            -1,
        )

    np.testing.assert_allclose(got, _env(16, truth), rtol=2e-3)


def test_a_constant_environment_has_constant_irradiance():
    got = D.irradiance_cube(np.full((6, 32, 32, 3), 0.4, np.float32), size=8)
    np.testing.assert_allclose(got, 0.4, rtol=1e-5)


def test_basis_functions_come_back_as_unit_coefficients():
    d = C.face_directions(64, dtype=np.float64)
    basis = D.sh_basis(d)
    for k in range(9):
        coefficients = D.sh_coefficients(basis[..., k : k + 1].astype(np.float32))[:, 0]
        expected = np.zeros(9)
        expected[k] = 1
        np.testing.assert_allclose(coefficients, expected, atol=2e-3)


def test_a_constant_and_a_sky_from_above():
    one = np.ones((6, 16, 16, 1), np.float32)
    assert D.sh_coefficients(one)[0, 0] == pytest.approx(4 * np.pi * 0.282095, rel=1e-4)
    sky = _env(32, lambda x, y, z: np.maximum(y, 0)[..., None])
    c = D.sh_coefficients(sky)[:, 0]
    # only L00, L1-1 (y, up), L20 (z^2) and L22 (x^2 - y^2) survive; L10 is z, horizontal
    assert c[1] > 0.5 and abs(c[2]) < 1e-4 and abs(c[3]) < 1e-4
    assert abs(c[4]) < 1e-4 and abs(c[5]) < 1e-4 and abs(c[7]) < 1e-4


def test_sh_irradiance_matches_the_irradiance_cube_on_band_limited_light():
    env = _env(32, _quadratic)
    irradiance = D.sh_irradiance(D.sh_coefficients(env))
    d = C.face_directions(8, dtype=np.float64)
    np.testing.assert_allclose(
        D.sh_evaluate(irradiance, d) / np.pi, D.irradiance_cube(env, size=8), rtol=3e-3
    )


def test_windowing_reduces_the_ringing_of_a_sun():
    d = C.face_directions(32, dtype=np.float64)
    env = np.zeros((6, 32, 32, 1), np.float32)
    env[(d @ np.array([0.0, 0.6, 0.8])) > 0.999] = 1e4
    radiance = D.sh_coefficients(env)
    rings = {w: D.sh_ringing(D.sh_irradiance(radiance, window=w)) for w in D.SH_WINDOWS}
    # a delta light: E = 1/4 + cos(g)/2 + 5/16 P2(cos(g)), lowest at cos(g) = -8/15,
    # -0.0396 against 1.0625 at the light
    assert rings["none"] == pytest.approx(0.0396 / 1.0625, rel=0.05)
    assert rings["lanczos"] < rings["hann"] < 0.75 * rings["none"]
    assert rings["nonnegative"] < 1e-9
    # the non-negative kernel keeps any non-negative environment non-negative
    rng = np.random.default_rng(5)
    spiky = (rng.random((6, 16, 16, 1)) ** 40 * 1e3).astype(np.float32)
    assert D.sh_ringing(D.sh_irradiance(D.sh_coefficients(spiky), window="nonnegative")) < 1e-9
    with pytest.raises(ParameterError):
        D.sh_window("gauss")
