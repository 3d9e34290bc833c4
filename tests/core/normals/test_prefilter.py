"""The Gaussian prefilter: the FFT path is the tap sum, wide blurs are bounded, limits refused."""

from __future__ import annotations

import time

import numpy as np
import pytest

import envtool.core.normals.prefilter as prefilter
from envtool.core.normals.prefilter import gaussian_prefilter, prefilter_radius
from envtool.errors import ParameterError


def reference_blur(h, sigma, wrap):
    """Direct 2-D sum over a padded array with the same truncated, normalised taps."""
    mode = {"repeat": "wrap", "clamp": "edge", "mirror": "reflect"}[wrap]
    H, W = h.shape
    out = np.asarray(h, np.float64)
    for axis, n in ((1, W), (0, H)):
        r = prefilter_radius(sigma, n)
        d = np.arange(-r, r + 1)
        taps = np.exp(-0.5 * (d / sigma) ** 2)
        taps /= taps.sum()
        pad = [(0, 0), (0, 0)]
        pad[axis] = (r, r)
        # np.pad's wrap/reflect repeat as often as needed, like wrap_indices
        P = np.pad(out, pad, mode=mode)
        acc = np.zeros_like(out)
        for t, w in enumerate(taps):
            acc += w * np.take(P, np.arange(t, t + n), axis=axis)
        out = acc
    return out


@pytest.mark.parametrize("wrap", ["repeat", "clamp", "mirror"])
@pytest.mark.parametrize("sigma", [0.7, 3.0, 9.0, 40.0])
def test_both_paths_equal_the_direct_sum(wrap, sigma):
    h = np.random.default_rng(int(sigma * 10)).random((37, 53))
    got = gaussian_prefilter(h, sigma, wrap=wrap)
    assert np.allclose(got, reference_blur(h, sigma, wrap), atol=1e-10)


def test_fft_and_tap_paths_agree(monkeypatch):
    h = np.random.default_rng(2).random((40, 60)).astype(np.float32)
    taps = gaussian_prefilter(h, 5.0, wrap="mirror")  # radius 20: tap by tap
    monkeypatch.setattr(prefilter, "_FFT_RADIUS", 0)
    fft = gaussian_prefilter(h, 5.0, wrap="mirror")
    assert fft.dtype == np.float32
    assert np.abs(fft - taps).max() < 2e-6


def test_radius_is_capped_at_the_map():
    assert prefilter_radius(0.1, 64) == 1
    assert prefilter_radius(2.0, 64) == 8
    assert prefilter_radius(30.0, 64) == 64
    assert prefilter_radius(30.0, 1) == 1


def test_the_widest_blur_answers_at_once_and_keeps_the_mean():
    h = np.random.default_rng(3).random((64, 64)).astype(np.float32)
    started = time.perf_counter()
    wide = gaussian_prefilter(h, 64.0)
    assert time.perf_counter() - started < 2
    assert abs(float(wide.mean()) - float(h.mean())) < 1e-5
    assert float(wide.std()) < 0.05 * float(h.std())


@pytest.mark.parametrize("sigma", [1e6, 1e12, 65.0, float("nan"), float("inf"), -1.0])
def test_impossible_sigmas_are_refused_before_any_work(sigma):
    h = np.zeros((64, 64), np.float32)
    started = time.perf_counter()
    with pytest.raises(ParameterError):
        gaussian_prefilter(h, sigma)
    assert time.perf_counter() - started < 0.5
