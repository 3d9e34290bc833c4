"""envtool.core.colour: the sRGB curve (IEC 61966-2-1) and alpha association."""

from __future__ import annotations

import subprocess
import sys
import warnings

import numpy as np
import pytest

from envtool.core import colour as core_colour
from envtool.core.colour import linear_to_srgb, premultiply, srgb_to_linear, unpremultiply

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import colour


def _eotf(v: float) -> float:
    """IEC 61966-2-1 decoding written out in float64, for reference values."""
    return v / 12.92 if v <= 0.04045 else ((v + 0.055) / 1.055) ** 2.4


def _eotf_inverse(lin: float) -> float:
    return lin * 12.92 if lin <= 0.0031308 else 1.055 * lin ** (1 / 2.4) - 0.055


# ----------------------------------------------------------------------- reference values


@pytest.mark.parametrize(
    ("encoded", "linear"),
    [
        (0.0, 0.0),
        (1.0, 1.0),
        # the knee: colour-science puts it at encode(0.0031308) = 0.040449936, so
        # 0.04045 takes the power segment; both segments give 0.0031308 to 3e-9
        (0.04045, 0.04045 / 12.92),
        (0.5, 0.21404114048223255),  # ((0.5 + 0.055) / 1.055) ** 2.4
        (0.75, _eotf(0.75)),
        (0.01, 0.01 / 12.92),
    ],
)
def test_srgb_to_linear_reference_values(encoded, linear):
    got = srgb_to_linear(np.array([encoded]))
    assert got.dtype == np.float32
    assert got[0] == pytest.approx(linear, rel=2e-7, abs=3e-9)


def test_half_decodes_to_the_published_value():
    # 0.5 -> 0.214041140482232... (the value quoted in colour-science's docs)
    assert float(srgb_to_linear(0.5)) == pytest.approx(0.214041140482232, rel=1e-7)


@pytest.mark.parametrize("linear", [0.0, 1.0, 0.0031308, 0.214041140482232, 0.18, 1e-5])
def test_linear_to_srgb_reference_values(linear):
    assert float(linear_to_srgb(linear)) == pytest.approx(_eotf_inverse(linear), rel=2e-7, abs=1e-9)


def test_knee_is_continuous():
    # both segments meet at the knee: no jump larger than float32 rounding
    below, above = srgb_to_linear(np.array([0.04045 - 1e-7, 0.04045 + 1e-7]))
    assert abs(float(above) - float(below)) < 1e-7


def test_equals_colour_science_for_every_8bit_code():
    codes = np.arange(256) / 255
    expected = colour.cctf_decoding(codes, function="sRGB").astype(np.float32)
    np.testing.assert_array_equal(srgb_to_linear(codes), expected)


# ----------------------------------------------------------------------- round trips, shapes


def test_round_trip_encoded_to_linear_and_back():
    encoded = np.linspace(-0.5, 2.0, 10_001)
    back = linear_to_srgb(srgb_to_linear(encoded))
    # two float32 roundings; the curve's slope is at most 12.92
    np.testing.assert_allclose(back, encoded, rtol=4e-6, atol=4e-7)


def test_round_trip_linear_to_encoded_and_back():
    linear = np.geomspace(1e-6, 100.0, 5_001)
    back = srgb_to_linear(linear_to_srgb(linear))
    np.testing.assert_allclose(back, linear, rtol=1e-5)


def test_monotonic_over_the_unit_interval():
    decoded = srgb_to_linear(np.linspace(0, 1, 4096))
    assert np.all(np.diff(decoded) > 0)


@pytest.mark.parametrize("shape", [(), (5,), (3, 4), (2, 3, 4), (2, 2, 3, 3)])
def test_nd_input_keeps_its_shape(shape):
    rng = np.random.default_rng(7)
    x = rng.random(shape)
    decoded = srgb_to_linear(x)
    assert decoded.shape == np.shape(x)
    assert decoded.dtype == np.float32
    flat = srgb_to_linear(np.ravel(x))
    np.testing.assert_array_equal(np.ravel(decoded), flat)


def test_chunked_conversion_equals_one_call(monkeypatch):
    monkeypatch.setattr(core_colour, "_CHUNK", 1000)
    x = np.random.default_rng(3).random((37, 41, 3)).astype(np.float32)
    expected = colour.cctf_encoding(x.astype(np.float64), function="sRGB").astype(np.float32)
    np.testing.assert_array_equal(linear_to_srgb(x), expected)


def test_integer_and_float64_input_give_float32():
    assert srgb_to_linear(np.array([0, 1])).dtype == np.float32
    assert linear_to_srgb(np.array([0.5], dtype=np.float64)).dtype == np.float32


def test_input_is_not_modified():
    x = np.array([0.2, 0.5, 0.9], dtype=np.float32)
    kept = x.copy()
    srgb_to_linear(x)
    linear_to_srgb(x)
    np.testing.assert_array_equal(x, kept)


# ----------------------------------------------------------------------- extremes


def test_nan_and_inf_pass_through():
    special = np.array([np.nan, np.inf, -np.inf], dtype=np.float32)
    for function in (srgb_to_linear, linear_to_srgb):
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no RuntimeWarning escapes
            out = function(special)
        assert np.isnan(out[0])
        assert out[1] == np.inf
        assert out[2] == -np.inf


def test_negatives_follow_the_linear_segment_and_large_values_the_power_segment():
    assert float(srgb_to_linear(-0.5)) == pytest.approx(-0.5 / 12.92, rel=1e-6)
    assert float(linear_to_srgb(-0.01)) == pytest.approx(-0.01 * 12.92, rel=1e-6)
    assert float(srgb_to_linear(2.0)) == pytest.approx(((2.0 + 0.055) / 1.055) ** 2.4, rel=1e-6)


def test_huge_values_do_not_overflow_to_nan():
    out = linear_to_srgb(np.array([1e30, 3e38], dtype=np.float32))
    assert np.all(np.isfinite(out))


# ----------------------------------------------------------------------- alpha


def test_premultiply_then_unpremultiply_is_identity_where_alpha_is_positive():
    rng = np.random.default_rng(11)
    straight = rng.random((8, 9, 4)).astype(np.float32)
    straight[..., 3] = rng.uniform(0.05, 1.0, (8, 9))
    associated = premultiply(straight, 3)
    np.testing.assert_allclose(
        associated[..., :3], straight[..., :3] * straight[..., 3:], rtol=1e-7
    )
    np.testing.assert_array_equal(associated[..., 3], straight[..., 3])
    np.testing.assert_allclose(unpremultiply(associated, 3), straight, rtol=2e-6, atol=1e-7)


def test_zero_alpha_gives_zero_colour_and_no_nan():
    pixels = np.array([[[0.3, 0.2, 0.1, 0.0], [0.0, 0.0, 0.0, 0.0]]], dtype=np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        straight = unpremultiply(pixels, 3)
    np.testing.assert_array_equal(straight, np.zeros_like(pixels))
    np.testing.assert_array_equal(premultiply(pixels, 3)[..., :3], 0.0)


def test_alpha_in_another_channel_and_grey_alpha():
    grey_alpha = np.array([[0.5, 0.25]], dtype=np.float32)  # (1, 2): Y, A
    np.testing.assert_allclose(premultiply(grey_alpha, 1), [[0.125, 0.25]])
    alpha_first = np.array([[0.5, 0.2, 0.4]], dtype=np.float32)
    np.testing.assert_allclose(unpremultiply(alpha_first, 0), [[0.5, 0.4, 0.8]], rtol=1e-6)
    np.testing.assert_allclose(premultiply(alpha_first, -3), [[0.5, 0.1, 0.2]], rtol=1e-6)


def test_alpha_functions_do_not_modify_their_input():
    pixels = np.array([[0.2, 0.4, 0.6, 0.5]], dtype=np.float32)
    kept = pixels.copy()
    premultiply(pixels, 3)
    unpremultiply(pixels, 3)
    np.testing.assert_array_equal(pixels, kept)


def test_alpha_channel_out_of_range_or_missing_is_refused():
    with pytest.raises(ValueError, match="out of range"):
        premultiply(np.zeros((2, 2, 4)), 4)
    with pytest.raises(ValueError, match="no room"):
        unpremultiply(np.zeros((2, 2, 1)), 0)


# ----------------------------------------------------------------------- layering


def test_core_colour_works_without_click_and_openimageio_and_prints_nothing():
    # colour-science itself imports OpenImageIO when it is installed, so the
    # layering check blocks both packages: the core must import and run without.
    code = (
        "import sys\n"
        "sys.modules['OpenImageIO'] = None\n"
        "sys.modules['click'] = None\n"
        "from envtool.core.colour import srgb_to_linear\n"
        "assert abs(float(srgb_to_linear(0.5)) - 0.2140411) < 1e-6\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=False
    )
    assert result.returncode == 0, result.stderr
    assert result.stderr == ""


def test_srgb_code_lut_is_srgb_to_linear_of_the_codes():
    from envtool.core.colour import srgb_code_lut, srgb_to_linear

    for bits in (8, 16):
        codes = np.arange(2**bits) / (2**bits - 1)
        # bit for bit: the reader's sRGB table (colour-science) and this one agree
        np.testing.assert_array_equal(srgb_code_lut(bits), srgb_to_linear(codes))


# ---------------------------------------------------------------- tone mapping

from envtool.core.colour import tonemap  # noqa: E402
from envtool.errors import ParameterError  # noqa: E402


def test_reinhard_and_aces_follow_their_published_formulas():
    x = np.array([0.0, 0.18, 1.0, 4.0, 100.0], np.float32)[:, None]
    np.testing.assert_allclose(
        tonemap(x, curve="reinhard")[:, 0], [0, 0.18 / 1.18, 0.5, 0.8, 100 / 101], rtol=1e-6
    )
    # Narkowicz 2015 at 1: (2.51 + 0.03) / (2.43 + 0.59 + 0.14) = 2.54 / 3.16
    np.testing.assert_allclose(tonemap(x[2:3], curve="aces")[0, 0], 2.54 / 3.16, rtol=1e-6)
    assert tonemap(x[4:], curve="aces")[0, 0] == 1.0  # saturates (2.51 / 2.43 > 1, clipped)


def test_exposure_is_a_power_of_two():
    x = np.full((1, 3), 0.25, np.float32)
    np.testing.assert_allclose(tonemap(x, curve="clip", exposure_ev=2), 1.0)
    np.testing.assert_allclose(
        tonemap(x, curve="reinhard", exposure_ev=-2), 0.0625 / 1.0625, rtol=1e-6
    )


@pytest.mark.parametrize("curve", ["reinhard", "aces", "agx"])
def test_curves_are_monotonic_bounded_and_keep_grey_neutral(curve):
    ramp = np.geomspace(1e-4, 1e4, 400, dtype=np.float32)
    grey = np.repeat(ramp[:, None], 3, axis=1)
    out = tonemap(grey, curve=curve)
    assert out.min() >= 0 and out.max() <= 1
    assert (np.diff(out[:, 0]) >= -1e-6).all()
    np.testing.assert_allclose(out[:, 0], out[:, 1], atol=2e-3)  # grey stays grey
    np.testing.assert_allclose(out[:, 0], out[:, 2], atol=2e-3)
    assert out[-1, 0] > 0.9  # very bright is near white, not clipped to a hue


def test_agx_desaturates_a_saturated_highlight_and_maps_black_to_black():
    red = np.array([[64.0, 0.0, 0.0]], np.float32)
    out = tonemap(red, curve="agx")[0]
    assert out[0] > 0.9 and out[1] > 0.2 and out[2] > 0.2  # towards white, as AgX intends
    assert tonemap(np.zeros((1, 3), np.float32), curve="agx").max() < 1e-3
    # clip keeps the hue and loses the highlight
    np.testing.assert_array_equal(tonemap(red, curve="clip")[0], [1, 0, 0])


def test_nan_and_bad_arguments():
    x = np.array([[np.nan, np.inf, -1.0]], np.float32)
    np.testing.assert_array_equal(tonemap(x, curve="reinhard"), [[0, 1, 0]])
    for bad in (np.nan, np.inf, 1e308, 65):
        with pytest.raises(ParameterError, match="exposure"):
            tonemap(x, curve="clip", exposure_ev=bad)
    with pytest.raises(ParameterError, match="tone curve"):
        tonemap(x, curve="filmic")
