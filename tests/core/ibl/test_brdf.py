"""The split-sum table against an independent integration in l, and its limits."""

import numpy as np
import pytest

from envtool.core.ibl import brdf as B
from envtool.errors import ParameterError


def _integrate_in_l(nov, r, n=600):
    """A and B by a midpoint grid over the hemisphere of l, with the formulas written out."""
    a2 = r**4
    theta = (np.arange(n) + 0.5) / n * np.pi / 2
    phi = (np.arange(2 * n) + 0.5) / (2 * n) * 2 * np.pi
    t, p = np.meshgrid(theta, phi, indexing="ij")
    light = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1)
    dl = np.sin(t) * (np.pi / 2 / n) * (np.pi / n)
    v = np.array([np.sqrt(1 - nov * nov), 0, nov])
    h = (light + v) / np.linalg.norm(light + v, axis=-1, keepdims=True)
    nol, noh, voh = light[..., 2], h[..., 2], h @ v
    d = a2 / (np.pi * (noh * noh * (a2 - 1) + 1) ** 2)
    lam_v = nol * np.sqrt(nov * nov * (1 - a2) + a2)
    lam_l = nov * np.sqrt(nol * nol * (1 - a2) + a2)
    vis = 0.5 / (lam_v + lam_l)
    fc = (1 - voh) ** 5
    f = d * vis * nol * dl
    return (f * (1 - fc)).sum(), (f * fc).sum()


@pytest.mark.parametrize("nov, r", [(0.5, 0.5), (0.9, 0.3), (0.2, 0.8), (0.05, 1.0), (0.7, 0.65)])
def test_scale_and_bias_match_an_integration_over_l(nov, r):
    a, b = B.brdf_scale_bias(np.array([nov]), r)
    ref_a, ref_b = _integrate_in_l(nov, r)
    assert abs(a[0] - ref_a) < 0.01 and abs(b[0] - ref_b) < 0.01


def test_table_layout_and_limits():
    lut = B.brdf_lut(16, 8, quality="draft")
    assert lut.shape == (8, 16, 2) and lut.dtype == np.float32
    total = lut.sum(-1)
    # a mirror reflects everything: A + B -> 1 in the top row (r = 1/16) away from grazing
    np.testing.assert_allclose(total[0, 4:], 1.0, atol=0.01)
    # energy is lost to single scattering at high roughness, never gained
    assert total.max() <= 1.0 + 1e-3 and total[-1].mean() < total[0].mean() - 0.1
    # the bias B (Fresnel at grazing) is largest at grazing n.v
    assert np.all(lut[:, 0, 1] > lut[:, -1, 1])


def test_bad_sizes_are_refused():
    with pytest.raises(ParameterError):
        B.brdf_lut(0)
    with pytest.raises(ParameterError):
        B.brdf_lut(8, quality="best")
