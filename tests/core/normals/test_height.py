"""Tests of envtool.core.normals.height: expected values worked out by hand or analytically."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from _paths import ASSETS as _ASSETS_ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

from envtool.core.normals.height import (
    KERNELS,
    WRAP_MODES,
    angular_error,
    count_nonfinite,
    decode_normals,
    encode_normals,
    fix_nonfinite,
    gaussian_prefilter,
    height_to_normals,
)
from envtool.core.normals.strength import (
    kernel_frequency_response,
    quantisation_step_tilt,
    strength_from_physical,
)
from envtool.errors import InvalidInputError, ParameterError

ASSETS = _ASSETS_ROOT / "height_normal"
KERNEL_NAMES = list(KERNELS)
EPS32 = float(np.finfo(np.float32).eps)


def grid(h, w):
    """Pixel coordinates x (to the right) and y (up: y = -row), float64, shape (h, w)."""
    rows, cols = np.mgrid[0:h, 0:w].astype(np.float64)
    return cols, -rows


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def max_deg(a, b):
    return float(np.degrees(angular_error(a, b)).max())


def reference_normals(h, kx, ky, kernel, wrap, ysign=1.0):
    """Straightforward 3x3 correlation on a padded array, in float64."""
    mode = {"repeat": "wrap", "clamp": "edge", "mirror": "reflect"}[wrap]
    P = np.pad(np.asarray(h, np.float64), 1, mode=mode)
    k = KERNELS[kernel]
    w = (k.side, k.centre, k.side)
    H, W = h.shape
    dx = sum(w[d] * (P[d : d + H, 2 : 2 + W] - P[d : d + H, 0:W]) for d in range(3)) / k.divisor
    # d/dy with y up: the row above minus the row below
    dy = sum(w[d] * (P[0:H, d : d + W] - P[2 : 2 + H, d : d + W]) for d in range(3)) / k.divisor
    return unit(np.stack([-kx * dx, -ysign * ky * dy, np.ones_like(dx)], axis=-1))


# ------------------------------------------------------------------ layering


def test_core_imports_neither_click_nor_openimageio():
    code = (
        "import sys, envtool.core.normals.height; "
        "print(any(m.split('.')[0] in ('click', 'OpenImageIO') for m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


# ------------------------------------------------------------------ exactness


@pytest.mark.parametrize("kernel", KERNEL_NAMES)
def test_ramp_is_exact(kernel):
    x, y = grid(20, 30)
    a, b, k = 0.37, -1.25, 1.5
    n = height_to_normals(a * x + b * y + 3.0, strength=k, kernel=kernel, wrap="clamp")
    assert n.dtype == np.float64 and n.shape == (20, 30, 3)
    expected = unit([-k * a, -k * b, 1.0])
    assert max_deg(n[1:-1, 1:-1], np.broadcast_to(expected, (18, 28, 3))) < 1e-6


@pytest.mark.parametrize("kernel", KERNEL_NAMES)
def test_paraboloid_is_exact(kernel):
    # every 3x3 kernel here is exact on any quadratic, cross term included
    x, y = grid(25, 31)
    x0, y0 = 15.3, -12.1
    h = 0.02 * (x - x0) ** 2 - 0.035 * (y - y0) ** 2 + 0.01 * (x - x0) * (y - y0)
    kx, ky = 2.0, 0.7
    n = height_to_normals(h, strength=(kx, ky), kernel=kernel, wrap="mirror")
    dhdx = 0.04 * (x - x0) + 0.01 * (y - y0)
    dhdy = -0.07 * (y - y0) + 0.01 * (x - x0)
    expected = unit(np.stack([-kx * dhdx, -ky * dhdy, np.ones_like(x)], -1))
    assert max_deg(n[1:-1, 1:-1], expected[1:-1, 1:-1]) < 1e-6


@pytest.mark.parametrize("kernel", KERNEL_NAMES)
def test_float32_ramp_within_a_few_ulps(kernel):
    x, y = grid(16, 16)
    h = (0.25 * x - 0.5 * y).astype(np.float32)
    n = height_to_normals(h, strength=3.0, kernel=kernel, wrap="clamp")
    assert n.dtype == np.float32
    expected = np.broadcast_to(unit([-0.75, 1.5, 1.0]), (14, 14, 3))
    assert float(angular_error(n[1:-1, 1:-1], expected).max()) < 8 * EPS32


@pytest.mark.parametrize("kernel", KERNEL_NAMES)
@pytest.mark.parametrize("periods", [(16, 0), (8, 12), (4, 6), (32, 3)])
def test_plane_waves_follow_the_kernels_discrete_response(kernel, periods):
    H, W = 48, 64
    px, py = periods
    wx = 2 * math.pi / px if px else 0.0
    wy = 2 * math.pi / py if py else 0.0
    x, y = grid(H, W)
    A, phase = 0.8, 0.3
    theta = wx * x + wy * y + phase
    n = height_to_normals(A * np.sin(theta), strength=1.7, kernel=kernel)
    gx, gy = kernel_frequency_response(kernel, wx, wy)
    expected = unit(
        np.stack(
            [-1.7 * A * gx * np.cos(theta), -1.7 * A * gy * np.cos(theta), np.ones_like(x)], -1
        )
    )
    assert max_deg(n, expected) < 1e-6
    # and the ideal derivative is approached at low frequency only
    if px and px >= 16 and kernel == "central":
        assert abs(gx - wx) / wx < (wx**2) / 6 + 1e-12


def test_frequency_response_closed_forms():
    w = np.linspace(0, math.pi, 9)
    z = np.zeros_like(w)
    assert np.allclose(kernel_frequency_response("sobel", z, w)[0], 0)
    assert np.allclose(
        kernel_frequency_response("sobel", np.full_like(w, 1.0), w)[0],
        math.sin(1.0) * np.cos(w / 2) ** 2,
    )
    assert np.allclose(
        kernel_frequency_response("central", np.full_like(w, 1.0), w)[0], math.sin(1.0)
    )
    # unit ramp response: d/dw at 0 is 1 for all kernels
    for kernel in KERNEL_NAMES:
        gx, _ = kernel_frequency_response(kernel, 1e-6, 0.0)
        assert gx == pytest.approx(1e-6, rel=1e-9)


@pytest.mark.parametrize("kernel", KERNEL_NAMES)
@pytest.mark.parametrize("wrap", WRAP_MODES)
def test_matches_a_padded_reference(kernel, wrap):
    rng = np.random.default_rng(3)
    h = rng.random((13, 17))
    n = height_to_normals(h, strength=(2.5, 0.5), kernel=kernel, wrap=wrap)
    assert max_deg(n, reference_normals(h, 2.5, 0.5, kernel, wrap)) < 1e-6
    nd = height_to_normals(h, strength=(2.5, 0.5), kernel=kernel, wrap=wrap, convention="directx")
    assert max_deg(nd, reference_normals(h, 2.5, 0.5, kernel, wrap, ysign=-1)) < 1e-6


def test_chunk_boundaries_are_invisible(monkeypatch):
    import envtool.core.normals.height as core

    rng = np.random.default_rng(4)
    h = rng.random((50, 40)).astype(np.float32)
    whole = height_to_normals(h, strength=4.0, kernel="sobel")
    monkeypatch.setattr(core, "CHUNK_ELEMENTS", 40 * 3)  # 3 rows per chunk
    chunked = height_to_normals(h, strength=4.0, kernel="sobel")
    assert np.array_equal(whole, chunked)


def test_huge_page_output_is_an_ordinary_array(monkeypatch):
    import envtool.core.normals.height as core

    rng = np.random.default_rng(11)
    h = rng.random((30, 20)).astype(np.float32)
    plain = height_to_normals(h, strength=2.0, kernel="scharr")
    monkeypatch.setattr(core, "_HUGE_PAGE_MIN_BYTES", 0)
    advised = height_to_normals(h, strength=2.0, kernel="scharr")
    assert advised.flags.c_contiguous and advised.flags.writeable
    assert advised.dtype == np.float32 and advised.shape == (30, 20, 3)
    assert np.array_equal(advised, plain)


# ------------------------------------------------------------------ signs


def gaussian_bump(size=33, sigma=5.0):
    x, y = grid(size, size)
    c = (size - 1) / 2
    return np.exp(-((x - c) ** 2 + (y + c) ** 2) / (2 * sigma**2))


@pytest.mark.parametrize("kernel", KERNEL_NAMES)
def test_gaussian_bump_pins_the_signs(kernel):
    enc = encode_normals(height_to_normals(gaussian_bump(), strength=5.0, kernel=kernel))
    c = 16
    upper, lower = enc[:c, c - 3 : c + 4, 1], enc[c + 1 :, c - 3 : c + 4, 1]
    left, right = enc[c - 3 : c + 4, :c, 0], enc[c - 3 : c + 4, c + 1 :, 0]
    inner = slice(2, -2)  # far tails round to flat
    assert (upper[inner] > 0.5).all() and (lower[inner] < 0.5).all()  # OpenGL: green up
    assert (left[:, inner] < 0.5).all() and (right[:, inner] > 0.5).all()
    dx = encode_normals(
        height_to_normals(gaussian_bump(), strength=5.0, kernel=kernel, convention="directx")
    )
    assert (dx[:c, c - 3 : c + 4, 1][inner] < 0.5).all()
    assert np.array_equal(dx[..., 0], enc[..., 0])


@pytest.mark.parametrize("kernel", KERNEL_NAMES)
def test_invert_directx_and_transpose(kernel):
    rng = np.random.default_rng(5)
    h = rng.random((12, 19))
    n = height_to_normals(h, strength=(1.5, 3.0), kernel=kernel)
    inv = height_to_normals(h, strength=(-1.5, -3.0), kernel=kernel)
    assert np.allclose(inv[..., :2], -n[..., :2], atol=1e-14)
    assert np.allclose(inv[..., 2], n[..., 2], atol=1e-14)
    assert np.allclose(height_to_normals(-h, strength=(1.5, 3.0), kernel=kernel), inv, atol=1e-14)
    d = height_to_normals(h, strength=(1.5, 3.0), kernel=kernel, convention="directx")
    assert np.array_equal(d[..., 0], n[..., 0]) and np.array_equal(d[..., 2], n[..., 2])
    assert np.array_equal(d[..., 1], -n[..., 1])
    # transposing the map swaps x and y (and kx, ky); with y up the image, x' = -y
    # and y' = -x; in DirectX (y down the image) they swap exactly
    t = height_to_normals(h.T, strength=(3.0, 1.5), kernel=kernel)
    assert np.allclose(t[..., 0], -n[..., 1].T, atol=1e-14)
    assert np.allclose(t[..., 1], -n[..., 0].T, atol=1e-14)
    td = height_to_normals(h.T, strength=(3.0, 1.5), kernel=kernel, convention="directx")
    assert np.allclose(td[..., 0], d[..., 1].T, atol=1e-14)
    assert np.allclose(td[..., 1], d[..., 0].T, atol=1e-14)


@pytest.mark.parametrize("kernel", KERNEL_NAMES)
def test_repeat_is_exactly_translation_equivariant(kernel):
    rng = np.random.default_rng(6)
    h = rng.random((24, 36)).astype(np.float32)
    n = height_to_normals(h, strength=7.0, kernel=kernel)
    shifted = height_to_normals(np.roll(h, (5, -11), axis=(0, 1)), strength=7.0, kernel=kernel)
    assert np.array_equal(shifted, np.roll(n, (5, -11), axis=(0, 1)))


# ------------------------------------------------------------------ units


def test_physical_units_equal_the_strength_they_imply():
    # a world surface z = 0.3 X - 0.1 Y (X, Y, z in metres) on 0.02 m x 0.05 m texels,
    # stored with heights 0..1 spanning 0.25 m
    H_range, sx, sy = 0.25, 0.02, 0.05
    x, y = grid(16, 24)
    h = (0.3 * x * sx - 0.1 * y * sy) / H_range
    kx, ky = strength_from_physical(H_range, shape=h.shape, texel_size=(sx, sy))
    assert (kx, ky) == pytest.approx((H_range / sx, H_range / sy))
    n = height_to_normals(h, strength=(kx, ky), wrap="clamp")
    expected = np.broadcast_to(unit([-0.3, 0.1, 1.0]), (14, 22, 3))
    assert max_deg(n[1:-1, 1:-1], expected) < 1e-6
    # the same map described by its whole size: 24 x 0.02 by 16 x 0.05 metres
    assert strength_from_physical(
        H_range, shape=h.shape, surface_size=(0.48, 0.8)
    ) == pytest.approx((kx, ky))


@pytest.mark.parametrize(
    "bad",
    [
        dict(),
        dict(texel_size=1, surface_size=(1, 1)),
        dict(texel_size=0),
        dict(texel_size=-1),
        dict(surface_size=(1, float("nan"))),
    ],
)
def test_physical_units_refuse_nonsense(bad):
    with pytest.raises(ParameterError):
        strength_from_physical(0.1, shape=(4, 4), **bad)
    with pytest.raises(ParameterError):
        strength_from_physical(float("nan"), shape=(4, 4), texel_size=1)


# ------------------------------------------------------------------ extremes


@pytest.mark.parametrize("kernel", KERNEL_NAMES)
@pytest.mark.parametrize("wrap", WRAP_MODES)
@pytest.mark.parametrize("strength", [0.0, 1.0, 1e30, float("inf"), -float("inf")])
def test_constant_map_is_exactly_flat(kernel, wrap, strength):
    for value in (0.0, 0.7, 3e38):
        n = height_to_normals(
            np.full((5, 7), value, np.float32), strength=strength, kernel=kernel, wrap=wrap
        )
        assert np.array_equal(n, np.broadcast_to(np.float32([0, 0, 1]), (5, 7, 3)))


@pytest.mark.parametrize("kernel", KERNEL_NAMES)
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_huge_and_infinite_strengths_give_finite_unit_normals(kernel, dtype):
    rng = np.random.default_rng(7)
    h = rng.random((9, 11)).astype(dtype)
    h[3:6, 3:6] = 0.5  # a flat patch: its inner texel stays (0, 0, 1) even at k = inf
    limit = reference_normals(h, 1.0, 1.0, kernel, "repeat")
    limit[..., 2] = 0
    with np.errstate(invalid="ignore"):  # the flat texel's limit is 0 / 0, not compared
        limit = unit(limit)
    for k in (1e15, 1e30, 1e300, float("inf")):
        n = height_to_normals(h, strength=k, kernel=kernel)
        assert np.isfinite(n).all() and (n[..., 2] >= 0).all()
        assert np.allclose(np.linalg.norm(n.astype(np.float64), axis=-1), 1, atol=4 * EPS32)
        assert n[4, 4].tolist() == [0, 0, 1]  # its whole 3x3 neighbourhood is flat
        steep = np.abs(limit[..., :2]).sum(-1) > 0
        assert max_deg(n[steep], limit[steep]) < 1e-3
    assert (
        height_to_normals(h, strength=float("inf"), kernel=kernel)[..., 2][
            np.abs(limit[..., :2]).sum(-1) > 0
        ]
        == 0
    ).all()


@settings(max_examples=60, deadline=None)
@given(
    log_k=st.floats(-40, 40),
    log_scale=st.floats(-37, 37),
    seed=st.integers(0, 2**16),
    kernel=st.sampled_from(KERNEL_NAMES),
    wrap=st.sampled_from(WRAP_MODES),
)
def test_any_finite_scale_gives_unit_normals(log_k, log_scale, seed, kernel, wrap):
    rng = np.random.default_rng(seed)
    h = (rng.standard_normal((6, 5)) * 10.0**log_scale).astype(np.float32)
    n = height_to_normals(h, strength=10.0**log_k, kernel=kernel, wrap=wrap)
    assert n.dtype == np.float32 and np.isfinite(n).all() and (n[..., 2] >= 0).all()
    assert np.allclose(np.linalg.norm(n.astype(np.float64), axis=-1), 1, atol=4 * EPS32)
    # the direction is that of the float64 reference wherever it is representable
    ref = reference_normals(h.astype(np.float64), 10.0**log_k, 10.0**log_k, kernel, wrap)
    assert max_deg(n, ref) < 1e-3


@pytest.mark.parametrize("kernel", KERNEL_NAMES)
@pytest.mark.parametrize("wrap", WRAP_MODES)
@pytest.mark.parametrize("shape", [(1, 1), (1, 9), (9, 1), (2, 9), (9, 2), (2, 2)])
def test_tiny_maps(kernel, wrap, shape):
    rng = np.random.default_rng(8)
    h = rng.random(shape)
    n = height_to_normals(h, strength=2.0, kernel=kernel, wrap=wrap)
    assert n.shape == shape + (3,) and np.isfinite(n).all()
    if shape == (1, 1):
        assert n.tolist() == [[[0.0, 0.0, 1.0]]]
    if 1 in shape:  # no slope across a single row or column
        axis = 1 if shape[0] == 1 else 0
        assert np.array_equal(n[..., axis], np.zeros(shape))
    if wrap == "repeat" and shape[0] == 2 and kernel == "central":
        assert np.array_equal(n[..., 1], np.zeros(shape))  # both neighbours are the other row
    assert max_deg(n, reference_normals(h, 2.0, 2.0, kernel, wrap)) < 1e-6


def test_one_by_n_accepts_three_d_input():
    h = np.arange(5, dtype=np.float32)[None, :, None]
    n = height_to_normals(h, wrap="clamp")
    assert n.shape == (1, 5, 3)
    assert np.allclose(n[0, 2], unit([-1.0, 0.0, 1.0]))  # a 45 degree slope at strength 1


def test_nonfinite_heights_are_refused_with_a_count():
    h = np.zeros((4, 4), np.float32)
    h[0, 0], h[1, 2], h[3, 3] = np.nan, np.inf, -np.inf
    assert count_nonfinite(h) == 3
    with pytest.raises(InvalidInputError, match="3 NaN or infinite"):
        height_to_normals(h)
    fixed = fix_nonfinite(h)
    assert np.isfinite(fixed).all() and np.isnan(h[0, 0])  # the input is left alone
    assert fixed[1, 2] == 0 and fixed[3, 3] == 0 and fixed[0, 0] == 0
    h2 = np.array([[1.0, np.inf], [np.nan, -2.0]])
    assert fix_nonfinite(h2).tolist() == [[1.0, 1.0], [-0.5, -2.0]]
    assert fix_nonfinite(np.full((2, 2), np.nan)).tolist() == [[0, 0], [0, 0]]


@pytest.mark.parametrize(
    "bad",
    [
        dict(kernel="laplace"),
        dict(wrap="wrap"),
        dict(convention="vulkan"),
        dict(strength=float("nan")),
        dict(strength=(1, 2, 3)),
    ],
)
def test_bad_options_are_usage_errors(bad):
    with pytest.raises(ParameterError):
        height_to_normals(np.zeros((3, 3)), **bad)


@pytest.mark.parametrize("bad", [np.zeros((0, 3)), np.zeros((2, 3, 2)), np.zeros(5), "abc"])
def test_bad_arrays_are_invalid_input(bad):
    with pytest.raises(InvalidInputError):
        height_to_normals(bad)


# ------------------------------------------------------------------ encoding


def test_encoding_round_trip_and_flat_code():
    n = unit(np.random.default_rng(9).standard_normal((50, 3)) * [1, 1, 0] + [0, 0, 0.5])
    enc = encode_normals(n)
    assert enc.min() >= 0 and enc.max() <= 1
    assert max_deg(decode_normals(enc), n) < 1e-12
    flat = encode_normals(np.float32([0, 0, 1]))
    assert np.rint(flat * 255).tolist() == [128, 128, 255]  # 127.5 rounds half to even: 128
    assert np.rint(flat * 65535).tolist() == [32768, 32768, 65535]


# ------------------------------------------------------------------ terracing


def test_step_tilt():
    assert quantisation_step_tilt(8, 1.0) == pytest.approx(math.atan(0.5 / 255))
    assert quantisation_step_tilt(8, (2.0, 10.0), "sobel") == pytest.approx(math.atan(2.5 / 255))
    assert quantisation_step_tilt(16, 1.0, "scharr") == pytest.approx(math.atan(10 / 32 / 65535))
    assert quantisation_step_tilt(8, float("inf")) == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("wrap", WRAP_MODES)
def test_prefilter_keeps_constants_means_and_equivariance(wrap):
    assert np.allclose(
        gaussian_prefilter(np.full((6, 9), 0.3), 1.5, wrap=wrap), 0.3, atol=1e-15, rtol=0
    )
    rng = np.random.default_rng(10)
    h = rng.random((20, 30))
    out = gaussian_prefilter(h, 2.0, wrap=wrap)
    assert out.shape == h.shape and out.std() < h.std()
    if wrap == "repeat":
        assert out.mean() == pytest.approx(h.mean(), abs=1e-14)
        rolled = gaussian_prefilter(np.roll(h, 3, axis=1), 2.0, wrap=wrap)
        assert np.allclose(rolled, np.roll(out, 3, axis=1), atol=1e-15)
    # a Gaussian of sigma leaves a sine of period P scaled by about exp(-sigma^2 w^2 / 2)
    x, _ = grid(4, 64)
    w = 2 * math.pi / 32
    s = gaussian_prefilter(np.sin(w * x), 2.0, wrap="repeat")
    # (the taps stop at 4 sigma and are renormalised: a few 1e-5 off the continuous value)
    assert np.allclose(s, np.exp(-((2.0 * w) ** 2) / 2) * np.sin(w * x), atol=2e-4)
    with pytest.raises(ParameterError):
        gaussian_prefilter(h, -1)


def test_prefilter_cures_terracing():
    # a gentle paraboloid quantised to 8 bits: staircase normals without the prefilter
    x, y = grid(128, 128)
    h = ((x - 64.0) ** 2 + (y + 64.0) ** 2) / (2 * 64.0**2) * 0.5
    k = 40.0
    exact = height_to_normals(h, strength=k, wrap="mirror")
    q = np.rint(h * 255) / 255
    raw = height_to_normals(q, strength=k, wrap="mirror")
    cured = height_to_normals(gaussian_prefilter(q, 2.0, wrap="mirror"), strength=k, wrap="mirror")
    inner = (slice(8, -8), slice(8, -8))
    err_raw = np.degrees(angular_error(raw[inner], exact[inner]))
    err_cured = np.degrees(angular_error(cured[inner], exact[inner]))
    assert err_raw.max() > 3.0  # one step over one texel tilts by atan(40 / 510) = 4.5 deg
    assert err_cured.max() < err_raw.max() / 3 and err_cured.mean() < err_raw.mean() / 3


# ------------------------------------------------------------------ real assets

# (height, reference normal map, convention of the reference, bound on the mean
# angular error in degrees at the fitted strength; measured values are in
# docs/bake-normals.md)
REAL_PAIRS = [
    (
        "ambientcg_Chip005/Chip005_1K_Displacement.jpg",
        "ambientcg_Chip005/Chip005_1K_NormalGL.jpg",
        "opengl",
        4.6,
    ),
    (
        "ambientcg_Chip005/Chip005_1K_Displacement.jpg",
        "ambientcg_Chip005/Chip005_1K_NormalDX.jpg",
        "directx",
        4.6,
    ),
    (
        "ambientcg_Moss002/Moss002_1K_Displacement.jpg",
        "ambientcg_Moss002/Moss002_1K_NormalGL.jpg",
        "opengl",
        10.5,
    ),
    (
        "ambientcg_Moss002/Moss002_1K_Displacement.jpg",
        "ambientcg_Moss002/Moss002_1K_NormalDX.jpg",
        "directx",
        10.5,
    ),
    (
        "ambientcg_Ice002/Ice002_1K-JPG_Displacement.jpg",
        "ambientcg_Ice002/Ice002_1K-JPG_NormalGL.jpg",
        "opengl",
        1.4,
    ),
    (
        "cc0textures_Metal08_2K/Metal08_disp.jpg",
        "cc0textures_Metal08_2K/Metal08_nrm.jpg",
        "directx",
        1.0,
    ),
]


def fit_strengths(height, reference):
    """Least-squares (kx, ky) such that OpenGL normals of ``height`` match ``reference``.

    In gradient space: the reference implies slopes ``-n_x / n_z`` and ``-n_y / n_z``;
    ours at unit strength are ``-n1_x / n1_z``...; ``k = <ours, theirs> / <ours, ours>``.
    A negative ``ky`` means the reference stores y down the image (DirectX).
    """
    n1 = height_to_normals(height, strength=1.0).astype(np.float64)
    gx1, gy1 = n1[..., 0] / n1[..., 2], n1[..., 1] / n1[..., 2]
    z = np.maximum(reference[..., 2], 0.05)
    gx, gy = reference[..., 0] / z, reference[..., 1] / z
    return float((gx1 * gx).sum() / (gx1 * gx1).sum()), float((gy1 * gy).sum() / (gy1 * gy1).sum())


@pytest.mark.shared_assets
@pytest.mark.parametrize(
    "height_file, normal_file, convention, bound",
    REAL_PAIRS,
    ids=[p[1].split("/")[1] for p in REAL_PAIRS],
)
def test_real_pairs_agree_and_tell_gl_from_dx(height_file, normal_file, convention, bound):
    if not (ASSETS / height_file).exists():
        pytest.skip(f"shared assets missing: {ASSETS / height_file}")
    from envtool.io.images import read_image

    height = read_image(ASSETS / height_file, colorspace="data").pixels[..., 0]
    reference = decode_normals(read_image(ASSETS / normal_file, colorspace="data").pixels)
    kx, ky = fit_strengths(height, reference)
    assert kx > 0
    assert (ky > 0) == (convention == "opengl"), (kx, ky)  # the y sign is told apart
    assert abs(abs(ky) / kx - 1) < 0.1  # square texels: both axes fit the same strength
    k = (kx + abs(ky)) / 2
    sub = (slice(None, None, 2), slice(None, None, 2))
    right = height_to_normals(height, strength=k, convention=convention)
    wrong = height_to_normals(
        height, strength=k, convention="directx" if convention == "opengl" else "opengl"
    )
    err_right = float(np.degrees(angular_error(right[sub], reference[sub])).mean())
    err_wrong = float(np.degrees(angular_error(wrong[sub], reference[sub])).mean())
    assert err_right < bound, err_right
    assert err_wrong > 1.3 * err_right, (err_right, err_wrong)


@pytest.mark.parametrize("strength", [0.0, 3.0, 1e30, float("inf")])
@pytest.mark.parametrize("kernel", ["central", "scharr"])
def test_rows_are_the_whole_map_bit_for_bit(monkeypatch, strength, kernel):
    import envtool.core.normals.height as core

    monkeypatch.setattr(core, "CHUNK_ELEMENTS", 33 * 5)  # 5 rows a block, a short last one
    h = np.random.default_rng(8).random((23, 33)).astype(np.float32)
    whole = height_to_normals(h, strength=strength, kernel=kernel)
    parts = np.empty_like(whole)
    starts = []
    for r0, block in core.height_to_normal_rows(h, strength=strength, kernel=kernel):
        parts[r0 : r0 + block.shape[0]] = block
        starts.append(r0)
    assert starts == list(range(0, 23, 5))
    assert np.array_equal(parts, whole)
