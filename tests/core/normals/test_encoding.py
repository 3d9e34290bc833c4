"""Normal-map encoding: the green flip, two-channel maps, tilt."""

from __future__ import annotations

import math

import numpy as np
import pytest

from envtool.core.normals.encoding import (
    convention_flip_needed,
    decode_normals,
    encode_normals,
    flip_green,
    reconstruct_z,
    tilt_degrees,
)
from envtool.errors import ParameterError


@pytest.mark.parametrize("bits", [8, 16])
def test_flip_green_is_exact_on_every_code(bits):
    top = 2**bits - 1
    codes = np.arange(top + 1)
    values = np.stack([codes, codes, codes], -1).astype(np.float32) / np.float32(top)
    flipped = flip_green(values)
    got = np.rint(flipped * np.float32(top)).astype(np.int64)
    assert np.array_equal(got[:, 1], top - codes)
    assert np.array_equal(got[:, [0, 2]], np.stack([codes, codes], -1))
    twice = np.rint(flip_green(flipped) * np.float32(top)).astype(np.int64)
    assert np.array_equal(twice[:, 1], codes)  # its own inverse, on codes
    assert values[0, 1] == 0  # the input is untouched


def test_flip_in_place_and_conventions():
    v = np.full((2, 2, 3), 0.25, np.float32)
    assert flip_green(v, out=v) is v and (v[..., 1] == 0.75).all()
    assert convention_flip_needed("opengl", "directx") and convention_flip_needed(
        "directx", "opengl"
    )
    assert not convention_flip_needed("opengl", "opengl")
    with pytest.raises(ParameterError, match="vulkan"):
        convention_flip_needed("opengl", "vulkan")
    with pytest.raises(ParameterError):
        flip_green(np.zeros((3, 1)))


def test_reconstruct_z_inverts_dropping_it():
    rng = np.random.default_rng(0)
    n = rng.normal(size=(500, 3))
    n[:, 2] = np.abs(n[:, 2]) + 0.05
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    rebuilt = reconstruct_z(encode_normals(n)[:, :2])
    assert rebuilt.dtype == np.float32
    assert np.abs(rebuilt - n).max() < 2e-5 * (1 / n[:, 2].min())


def test_reconstruct_z_puts_overlong_xy_on_the_horizon():
    rebuilt = reconstruct_z(np.array([[1.0, 1.0], [0.5, 0.5]]))
    s = 1 / math.sqrt(2)
    assert np.allclose(rebuilt, [[s, s, 0], [0, 0, 1]], atol=1e-7)


def test_tilt():
    n = np.array([[0, 0, 1], [1, 0, 0], [0, -1, 1] / np.sqrt(2), [0, 0, -1]], float)
    assert np.allclose(tilt_degrees(n), [0, 90, 45, 180])
    tiny = np.array([1e-9, 0, 1.0])
    assert tilt_degrees(tiny) == pytest.approx(math.degrees(1e-9), rel=1e-6)


def test_decode_renormalises():
    assert np.allclose(
        decode_normals(encode_normals(np.array([0.0, 0.6, 0.6]))), [0, 1, 1] / np.sqrt(2)
    )
