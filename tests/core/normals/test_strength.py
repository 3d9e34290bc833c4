"""fit_strength: it recovers a known strength, tells conventions apart, measures the error."""

from __future__ import annotations

import numpy as np
import pytest
from _paths import ASSETS

from envtool.core.normals.encoding import angular_error, decode_normals
from envtool.core.normals.height import height_to_normals
from envtool.core.normals.strength import fit_strength
from envtool.errors import InvalidInputError


def field(n=128, seed=0):
    rng = np.random.default_rng(seed)
    spectrum = np.zeros((n, n), complex)
    spectrum[:4, :4] = rng.standard_normal((4, 4)) + 1j * rng.standard_normal((4, 4))
    f = np.fft.ifft2(spectrum).real
    return (f - f.min()) / (f.max() - f.min())


@pytest.mark.parametrize("k", [0.5, 7.0, 60.0])
@pytest.mark.parametrize("kernel", ["central", "sobel"])
def test_exact_reference_gives_its_strength(k, kernel):
    h = field()
    fit = fit_strength(h, height_to_normals(h, strength=k, kernel=kernel), kernel=kernel)
    assert fit.strength == pytest.approx(k, rel=1e-3)
    assert fit.mean_error_deg < 0.01
    assert fit.least_squares[0] == pytest.approx(k, rel=0.05)
    assert not fit.other_convention


def test_the_error_is_the_minimum_of_the_mean_angle():
    h = field(seed=1)
    noisy = height_to_normals(h, strength=5.0) + np.random.default_rng(2).normal(
        0, 0.05, (128, 128, 3)
    )
    noisy /= np.linalg.norm(noisy, axis=-1, keepdims=True)
    fit = fit_strength(h, noisy)
    for k in (fit.strength * 0.9, fit.strength * 1.1):
        other = np.degrees(angular_error(height_to_normals(h, strength=k), noisy)).mean()
        assert other > fit.mean_error_deg
    assert fit.strength == pytest.approx(5.0, rel=0.05)


def test_other_convention_and_inversion_are_noticed():
    h = field(seed=3)
    dx = height_to_normals(h, strength=3.0, convention="directx")
    assert fit_strength(h, dx).other_convention
    assert fit_strength(h, dx, convention="directx").strength == pytest.approx(3.0, rel=1e-3)
    inverted = fit_strength(h, height_to_normals(-h, strength=3.0))
    assert inverted.strength == pytest.approx(-3.0, rel=1e-3)


def test_refusals():
    with pytest.raises(InvalidInputError, match="same size"):
        fit_strength(field(), np.zeros((4, 4, 3)))
    with pytest.raises(InvalidInputError, match="constant"):
        fit_strength(np.ones((8, 8)), np.dstack([np.zeros((8, 8, 2)), np.ones((8, 8))]))


REAL = [
    # height, the authors' normal map, convention, fitted k and mean error measured here
    (
        "ambientcg_Chip005/Chip005_1K_Displacement.jpg",
        "ambientcg_Chip005/Chip005_1K_NormalGL.jpg",
        "opengl",
        4.55,
        4.18,
    ),
    (
        "ambientcg_Moss002/Moss002_1K_Displacement.jpg",
        "ambientcg_Moss002/Moss002_1K_NormalGL.jpg",
        "opengl",
        17.98,
        9.71,
    ),
    (
        "ambientcg_Ice002/Ice002_1K-JPG_Displacement.jpg",
        "ambientcg_Ice002/Ice002_1K-JPG_NormalGL.jpg",
        "opengl",
        1.53,
        1.19,
    ),
]


@pytest.mark.shared_assets
@pytest.mark.parametrize(
    "height_file, normal_file, convention, k, error", REAL, ids=[r[0].split("/")[0] for r in REAL]
)
def test_real_maps_fit_and_prefilter_does_not_help(height_file, normal_file, convention, k, error):
    base = ASSETS / "height_normal"
    if not (base / height_file).exists():
        pytest.skip(f"shared assets missing: {base / height_file}")
    from envtool.core.normals.prefilter import gaussian_prefilter
    from envtool.io.images import read_image

    h = read_image(base / height_file, colorspace="data").pixels[..., 0]
    reference = decode_normals(read_image(base / normal_file, colorspace="data").pixels)
    fit = fit_strength(h, reference, convention=convention)
    assert fit.strength == pytest.approx(k, rel=0.02) and fit.mean_error_deg < error * 1.02
    # the least-squares slope fit alone is worse than the search (or as good)
    kx, ky = fit.least_squares
    ls = height_to_normals(h, strength=(kx + ky) / 2, convention=convention)
    assert np.degrees(angular_error(ls, reference)).mean() >= fit.mean_error_deg - 1e-6
    # the measurement behind the terrace advice: a prefilter moves the result away
    # from the authors' map, even refitted (docs/bake-normals.md)
    blurred = fit_strength(gaussian_prefilter(h, 1.0), reference, convention=convention)
    assert blurred.mean_error_deg > fit.mean_error_deg
