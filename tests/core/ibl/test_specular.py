"""GGX prefiltering against analytic answers (Funk-Hecke), constancy, energy, seams and suns."""

import warnings

import numpy as np
import pytest

from envtool.core import conventions as C
from envtool.core.ibl import specular as S
from envtool.core.ibl.chain import area_mip, area_mip_chain
from envtool.errors import ParameterError


def _legendre_factors(roughness):
    """Funk-Hecke: the normalised zonal lobe scales band l by lambda_l (1-D quadrature)."""
    a2 = roughness**4
    mu = (np.arange(200000) + 0.5) / 200000  # n.l in (0, 1); the lobe is 0 below
    noh2 = (1 + mu) / 2
    w = a2 / (np.pi * (noh2 * (a2 - 1) + 1) ** 2) * mu
    return 1.0, (w * mu).sum() / w.sum(), (w * (3 * mu * mu - 1) / 2).sum() / w.sum()


def _quadratic_env(n):
    d = C.face_directions(n, dtype=np.float64)
    x, y = d[..., 0], d[..., 1]
    return np.stack([2 + x, 1.5 + 0.8 * y, 1 + 0.9 * y * y], -1).astype(np.float32)


def _quadratic_truth(n, roughness):
    _, k1, k2 = _legendre_factors(roughness)
    d = C.face_directions(n, dtype=np.float64)
    x, y = d[..., 0], d[..., 1]
    # y^2 = 1/3 + 2/3 P2(y)
    return np.stack(
        [2 + k1 * x, 1.5 + 0.8 * k1 * y, 1 + 0.9 * (1 / 3 + 2 / 3 * k2 * (3 * y * y - 1) / 2)], -1
    )


def _relative_rmse(got, truth):
    return float(np.sqrt(np.mean((got - truth) ** 2)) / np.sqrt(np.mean(truth**2)))


@pytest.mark.parametrize("quality", ["draft", "default", "high", "reference"])
def test_every_level_matches_funk_hecke_on_a_quadratic_environment(quality):
    n = 32
    env = _quadratic_env(n)
    levels = S.prefilter_specular(env, quality=quality)
    assert [lv.shape for lv in levels] == [(6, n >> i, n >> i, 3) for i in range(4)]
    np.testing.assert_array_equal(levels[0], env)  # level 0 is the area-filtered cube itself
    rough = S.level_roughness(len(levels))
    limit = {"draft": 0.02, "default": 0.01, "high": 0.006, "reference": 0.003}[quality]
    for i in range(1, len(levels)):
        truth = _quadratic_truth(n >> i, rough[i])
        assert _relative_rmse(levels[i], truth) < limit, (quality, i)
        # the texels along face edges are as good as the rest (seam-aware)
        edge = np.zeros(levels[i].shape[1:3], bool)
        edge[[0, -1], :] = edge[:, [0, -1]] = True
        assert _relative_rmse(levels[i][:, edge], truth[:, edge]) < 1.7 * limit, (quality, i)


@pytest.mark.parametrize("quality", S.QUALITIES)
def test_a_constant_environment_stays_constant_at_every_level(quality):
    env = np.full((6, 32, 32, 3), 0.75, np.float32)
    for level in S.prefilter_specular(env, quality=quality):
        assert np.abs(level - 0.75).max() < 0.75e-3


def test_the_mean_radiance_is_preserved_at_every_level():
    rng = np.random.default_rng(3)
    env = area_mip(rng.random((6, 64, 64, 3)).astype(np.float32) ** 4 * 10)
    omega = {n: C.face_texel_solid_angles(n)[None, :, :, None] for n in (32, 16, 8, 4)}
    mean = (env * omega[32]).sum((0, 1, 2))
    for level in S.prefilter_specular(env):
        n = level.shape[1]
        np.testing.assert_allclose((level * omega[n]).sum((0, 1, 2)), mean, rtol=0.02)


def test_a_sun_of_1e5_leaves_no_fireflies():
    n = 64
    d = C.face_directions(n, dtype=np.float64)
    sun_dir = np.array([0.3, 0.7, 0.64]) / np.linalg.norm([0.3, 0.7, 0.64])
    env = np.full((6, n, n, 1), 0.5, np.float32)
    env[(d @ sun_dir) > np.cos(0.02)] = 1e5  # a few texels
    assert (env > 1).sum() >= 1
    levels = S.prefilter_specular(env)
    rough = S.level_roughness(len(levels))
    for i in range(1, len(levels)):
        dirs = C.face_directions(n >> i).reshape(-1, 3)
        truth = S.ggx_convolve_exact(env, dirs, rough[i]).reshape(levels[i].shape)
        # no texel far above the truth: a firefly would be orders of magnitude off
        ratio = levels[i] / truth
        assert ratio.max() < 1.5, (i, ratio.max())
        if rough[i] >= 0.5:
            assert _relative_rmse(levels[i], truth) < 0.05, i


@pytest.mark.parametrize("quality", S.QUALITIES)
def test_radiance_near_the_float32_range_prefilters_to_finite_levels(quality):
    # 3e38 texels (legal float EXR values): float32 sums of weighted texels
    # overflowed to inf; the levels must stay finite (a sum beyond float32
    # saturates at 3.4e38), the texels far from the patch untouched
    env = np.full((6, 16, 16, 3), 1.0, np.float32)
    env[4, 4:12, 4:12] = 3e38
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "overflow encountered" either
        levels = S.prefilter_specular(env, quality=quality)
    for level in levels:
        assert np.isfinite(level).all()
    assert levels[-1].max() > 1e36  # the bright patch still dominates the roughest level
    np.testing.assert_allclose(levels[1][5, 4], 1.0, rtol=1e-3)  # -Z, opposite +Z's patch


def test_area_mips_keep_the_energy_and_the_chain_ends_at_one_texel():
    rng = np.random.default_rng(4)
    env = rng.random((6, 16, 16, 2)).astype(np.float32)
    chain = area_mip_chain(env)
    assert [c.shape[1] for c in chain] == [16, 8, 4, 2, 1]
    energy = [(c * C.face_texel_solid_angles(c.shape[1])[None, :, :, None]).sum() for c in chain]
    np.testing.assert_allclose(energy, energy[0], rtol=1e-5)


def test_level_counts_and_roughness():
    assert S.level_count(256) == 7 and S.level_count(64) == 5 and S.level_count(4) == 1
    assert S.level_roughness(5) == [0, 0.25, 0.5, 0.75, 1.0]


def test_bad_options_are_refused():
    env = np.ones((6, 8, 8, 3), np.float32)
    with pytest.raises(ParameterError, match="quality"):
        S.prefilter_specular(env, quality="best")
    with pytest.raises(ParameterError, match="levels"):
        S.prefilter_specular(env, levels=5)
    with pytest.raises(ParameterError, match="weight evaluations"):
        S.prefilter_specular(np.ones((6, 1024, 1024, 1), np.float32), quality="reference")
