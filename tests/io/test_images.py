"""envtool.io.images and envtool.io.atomic: formats, colour, alpha, bad input, atomicity."""

from __future__ import annotations

import hashlib
import os
import struct
import subprocess
import sys
import time
import warnings
import zlib
from pathlib import Path

import numpy as np
import pytest
from _paths import ASSETS as _ASSETS_ROOT

from envtool.core.colour import linear_to_srgb, srgb_to_linear
from envtool.errors import ImageIOError, InvalidInputError, ParameterError
from envtool.io import image_write, images
from envtool.io.atomic import atomic_path
from envtool.io.images import HALF_MAX, Image, read_image, write_image

with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    import colour

import OpenImageIO as oiio

ASSETS = _ASSETS_ROOT
DWAB_EXRS = sorted((ASSETS / "equirect_hdr").glob("blender_studiolight_*.exr"))


def _asset(*parts: str) -> Path:
    path = ASSETS.joinpath(*parts)
    if not path.exists():
        pytest.skip(f"test asset {path} is missing (see ../shared/assets/MANIFEST.md)")
    return path


def _sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def _write_raw(path, array, fmt, **attributes):
    """Write ``array`` with OpenImageIO directly: the numbers, nothing else."""
    array = np.ascontiguousarray(array)
    if array.ndim == 2:
        array = array[:, :, None]
    spec = oiio.ImageSpec(array.shape[1], array.shape[0], array.shape[2], fmt)
    for key, value in attributes.items():
        spec.attribute(key, value)
    out = oiio.ImageOutput.create(str(path))
    assert out.open(str(path), spec), oiio.geterror()
    assert out.write_image(array), out.geterror()
    out.close()


def _read_raw(path, fmt="float", unassociated=True):
    """The stored numbers as OpenImageIO reads them, without any envtool logic."""
    config = oiio.ImageSpec()
    if unassociated:
        config.attribute("oiio:UnassociatedAlpha", 1)
    inp = oiio.ImageInput.open(str(path), config)
    assert inp is not None, oiio.geterror()
    spec = inp.spec()
    data = inp.read_image(0, 0, 0, spec.nchannels, fmt)
    attributes = {a.name: a.value for a in spec.extra_attribs}
    inp.close()
    return data, attributes


def _png_chunks(path) -> list[str]:
    """Chunk types of a PNG file, in order; checks the signature and every CRC."""
    data = Path(path).read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    kinds, at = [], 8
    while at < len(data):
        (length,) = struct.unpack(">I", data[at : at + 4])
        kind = data[at + 4 : at + 8]
        body = data[at + 8 : at + 8 + length]
        (crc,) = struct.unpack(">I", data[at + 8 + length : at + 12 + length])
        assert zlib.crc32(kind + body) == crc, f"bad CRC in chunk {kind!r}"
        kinds.append(kind.decode("ascii"))
        at += 12 + length
    return kinds


def _smooth_rgb(height=16, width=24, channels=3, seed=0):
    """Linear values in [0, 1] covering dark and bright, incl. the exact ends."""
    rng = np.random.default_rng(seed)
    pixels = rng.random((height, width, channels)).astype(np.float32) ** 2
    pixels[0, 0] = 0.0
    pixels[0, 1] = 1.0
    return pixels


def _straight_error_in_encoded_domain(read_pixels, written, alpha=None):
    """|encode(read) - encode(written)| of the colour channels, as straight colour."""

    def straight(p):
        p = p.astype(np.float64)
        if alpha is None:
            return p
        a = p[..., alpha : alpha + 1]
        colour_ = np.where(a > 0, p / np.where(a > 0, a, 1), 0)
        return np.delete(colour_, alpha, axis=-1)

    return np.abs(linear_to_srgb(straight(read_pixels)) - linear_to_srgb(straight(written)))


# ============================================================================ atomic_path


def test_atomic_path_renames_on_success_and_keeps_the_extension(tmp_path):
    target = tmp_path / "face.exr"
    with atomic_path(target) as temporary:
        assert Path(temporary).parent == tmp_path
        assert temporary.endswith(".exr")
        assert Path(temporary).name.startswith(".face.tmp-")
        Path(temporary).write_bytes(b"done")
    assert target.read_bytes() == b"done"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["face.exr"]


def test_atomic_path_removes_the_temporary_file_on_error_and_keeps_the_old_file(tmp_path):
    target = tmp_path / "out.png"
    target.write_bytes(b"old")
    with pytest.raises(RuntimeError, match="boom"):
        with atomic_path(target) as temporary:
            Path(temporary).write_bytes(b"half")
            raise RuntimeError("boom")
    assert target.read_bytes() == b"old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png"]


def test_atomic_path_creates_missing_folders_and_removes_them_on_failure(tmp_path):
    target = tmp_path / "no" / "such" / "out.exr"
    with pytest.raises(RuntimeError):
        with atomic_path(target) as temporary:
            Path(temporary).write_bytes(b"half")
            raise RuntimeError("the writer failed")
    assert list(tmp_path.iterdir()) == []  # the folders it made are gone again
    with atomic_path(target) as temporary:
        Path(temporary).write_bytes(b"whole")
    assert target.read_bytes() == b"whole"
    (tmp_path / "plain").write_text("x")
    with pytest.raises(ImageIOError) as caught:
        with atomic_path(tmp_path / "plain" / "out.exr"):
            pass
    assert "not a folder" in str(caught.value) and str(tmp_path / "plain") in str(caught.value)


def test_atomic_path_refuses_a_folder_that_is_not_writable(tmp_path, monkeypatch):
    real_access = os.access
    monkeypatch.setattr(
        os, "access", lambda p, mode: False if Path(p) == tmp_path else real_access(p, mode)
    )
    with pytest.raises(ImageIOError, match="not writable"):
        with atomic_path(tmp_path / "out.png"):
            pass


@pytest.mark.skipif(
    os.geteuid() == 0 if hasattr(os, "geteuid") else True,
    reason="root writes into read-only folders; the monkeypatched test covers it",
)
def test_atomic_path_refuses_a_read_only_folder(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        with pytest.raises(ImageIOError, match="not writable"):
            with atomic_path(folder / "out.png"):
                pass
    finally:
        folder.chmod(0o755)


def test_atomic_path_refuses_a_folder_as_target(tmp_path):
    with pytest.raises(ImageIOError, match="existing folder"):
        with atomic_path(tmp_path):
            pass


def test_atomic_path_with_nothing_written_is_an_error(tmp_path):
    with pytest.raises(ImageIOError, match="nothing was written"):
        with atomic_path(tmp_path / "x.png"):
            pass
    assert list(tmp_path.iterdir()) == []


# ============================================================================ round trips


@pytest.mark.parametrize(
    ("name", "options", "bits"),
    [
        ("a.png", {}, 8),
        ("a.png", {"bits": 16}, 16),
        ("a.tif", {"bits": 8}, 8),
        ("a.tif", {}, 16),
        ("a.tiff", {"bits": 16}, 16),
    ],
)
@pytest.mark.parametrize("channels", [1, 3])
def test_integer_round_trip_is_within_half_a_code_in_the_encoded_domain(
    tmp_path, name, options, bits, channels
):
    pixels = _smooth_rgb(channels=channels)
    write_image(tmp_path / name, pixels, **options)
    image = read_image(tmp_path / name)
    assert image.pixels.shape == pixels.shape
    assert (image.bits, image.is_float, image.colorspace) == (bits, False, "srgb")
    error = _straight_error_in_encoded_domain(image.pixels, pixels)
    # rounding to nearest: half a code, plus float32 slack of the two curves
    assert error.max() <= 0.5 / (2**bits - 1) + 2e-6
    # the exact ends survive exactly
    assert image.pixels[0, 0].tolist() == [0.0] * channels
    assert image.pixels[0, 1].tolist() == [1.0] * channels


def test_integer_output_stores_round_to_nearest_codes(tmp_path):
    encoded = np.array([0.0, 0.2, 0.5, 0.77, 1.0], dtype=np.float64)
    pixels = srgb_to_linear(encoded).reshape(1, 5, 1)
    write_image(tmp_path / "g.png", pixels)
    codes, _ = _read_raw(tmp_path / "g.png", "uint8")
    expected = np.rint(linear_to_srgb(pixels).astype(np.float64) * 255)
    np.testing.assert_array_equal(codes.reshape(-1), expected.reshape(-1))
    assert codes.reshape(-1).tolist() == [0, 51, 128, 196, 255]


@pytest.mark.parametrize("compression", images.EXR_COMPRESSIONS)
def test_exr_half_round_trip_for_every_compression(tmp_path, compression):
    pixels = _smooth_rgb(channels=4) * 4 - 1  # negatives and values above 1
    path = tmp_path / "a.exr"
    write_image(path, pixels, compression=compression)
    image = read_image(path)
    assert (image.bits, image.is_float, image.colorspace) == (16, True, "linear")
    assert image.channel_names == ("R", "G", "B", "A") and image.alpha_channel == 3
    as_half = pixels.astype(np.float16).astype(np.float32)
    if compression in ("none", "rle", "zip", "zips", "piz"):
        np.testing.assert_array_equal(image.pixels, as_half)  # lossless: exactly the halves
    else:
        # lossy codecs are made for smooth images: on a smooth ramp from -1 to 3
        # they stay within 2 % of the range (pxr24 keeps 15 of 16 bits, b44
        # 4x4 blocks of 6-bit deltas, dwa a quantised DCT); the sign survives
        y, x = np.mgrid[0:32, 0:32] / 31.0
        ramp = np.stack([x * 4 - 1, y * 4 - 1, (x + y) * 2 - 1, x * y], axis=-1)
        write_image(path, ramp, compression=compression)
        smooth = read_image(path).pixels
        assert np.abs(smooth - ramp).max() < 0.02 * 4
        assert np.all(np.sign(smooth[ramp < -0.1]) == -1)
    _, attributes = _read_raw(path)
    assert attributes["compression"] == compression


def test_exr_float_round_trip_is_exact_including_negatives_and_huge_values(tmp_path):
    pixels = _smooth_rgb() * 2 - 1
    pixels[1, 1] = [1e6, 3e38, -7e4]
    write_image(tmp_path / "a.exr", pixels, float_type="float")
    image = read_image(tmp_path / "a.exr")
    assert (image.bits, image.is_float) == (32, True)
    np.testing.assert_array_equal(image.pixels, pixels)
    write_image(tmp_path / "b.exr", pixels, bits=32)  # bits decides over float_type
    np.testing.assert_array_equal(read_image(tmp_path / "b.exr").pixels, pixels)


def test_half_exr_saturates_above_65504_and_keeps_inf_and_nan(tmp_path):
    pixels = np.array([[[70000.0, -1e9, 65504.0], [np.inf, -np.inf, np.nan]]], dtype=np.float32)
    write_image(tmp_path / "h.exr", pixels)
    stored = read_image(tmp_path / "h.exr").pixels
    assert stored[0, 0].tolist() == [HALF_MAX, -HALF_MAX, HALF_MAX]
    assert stored[0, 1, 0] == np.inf and stored[0, 1, 1] == -np.inf and np.isnan(stored[0, 1, 2])


def test_rgbe_largest_exponent_decodes_finite_so_hdr_files_are_always_finite(tmp_path):
    # every mantissa and the largest exponent byte (255): RGBE's largest values
    # must decode finite, which lets convert skip its NaN/inf scan of .hdr input
    path = tmp_path / "top.hdr"
    scanline = bytes([255, 255, 255, 255, 1, 2, 3, 255])  # two flat RGBE pixels
    path.write_bytes(b"#?RADIANCE\nFORMAT=32-bit_rle_rgbe\n\n-Y 1 +X 2\n" + scanline)
    image = read_image(path)
    assert image.always_finite
    assert np.isfinite(image.pixels).all() and image.pixels.max() > 1e37
    # a float EXR can hold both, an 8-bit PNG neither
    write_image(tmp_path / "nan.exr", np.array([[[np.nan, np.inf, 0]]], np.float32))
    assert not read_image(tmp_path / "nan.exr").always_finite
    write_image(tmp_path / "a.png", np.zeros((2, 2, 3), np.float32))
    assert read_image(tmp_path / "a.png").always_finite


def test_tiff_float_round_trip_is_exact(tmp_path):
    pixels = _smooth_rgb(channels=4) * 100 - 5
    write_image(tmp_path / "f.tif", pixels, bits=32)
    image = read_image(tmp_path / "f.tif")
    assert (image.bits, image.is_float, image.colorspace) == (32, True, "linear")
    np.testing.assert_array_equal(image.pixels, pixels)


def test_hdr_round_trip_within_the_rgbe_mantissa(tmp_path):
    pixels = _smooth_rgb() * 1000
    pixels[2, 2] = [1e6, 2.5e5, 70000]  # above the half range
    write_image(tmp_path / "a.hdr", pixels)
    image = read_image(tmp_path / "a.hdr")
    assert (image.bits, image.is_float, image.colorspace) == (32, True, "linear")
    # RGBE: a shared exponent e with 2**(e-1) <= max < 2**e, 8-bit mantissas
    # truncated: every channel within max / 128 below the truth, never above
    peak = pixels.max(axis=-1, keepdims=True)
    difference = pixels - image.pixels
    assert np.all(difference >= -1e-6 * peak)
    assert np.all(difference <= peak / 128)
    assert image.pixels[2, 2, 0] > 65504 * 10  # huge values survive


def test_hdr_cannot_hold_negatives_nan_or_inf_and_says_what_it_does(tmp_path):
    pixels = np.array([[[-1.0, np.nan, 0.5], [np.inf, 3e38, 1.0]]], dtype=np.float32)
    write_image(tmp_path / "n.hdr", pixels)
    stored = read_image(tmp_path / "n.hdr").pixels
    assert stored[0, 0, 0] == 0.0 and stored[0, 0, 1] == 0.0
    assert stored[0, 0, 2] == pytest.approx(0.5, rel=1 / 128)
    assert stored[0, 1, 0] == pytest.approx(images.RGBE_MAX, rel=1 / 128)
    assert np.isfinite(stored).all()


def test_hdr_drops_alpha_and_keeps_premultiplied_colour(tmp_path):
    pixels = np.full((2, 2, 4), 0.25, dtype=np.float32)
    write_image(tmp_path / "a.hdr", pixels)
    image = read_image(tmp_path / "a.hdr")
    assert image.pixels.shape == (2, 2, 3) and image.alpha_channel is None
    np.testing.assert_allclose(image.pixels, 0.25, rtol=1 / 128)


def test_jpeg_round_trip(tmp_path):
    # a smooth image: at quality 100 the only losses are the DCT/YCbCr roundings
    y, x = np.mgrid[0:32, 0:48] / 48.0
    pixels = srgb_to_linear(np.stack([x, y, (x + y) / 2], axis=-1))
    write_image(tmp_path / "a.jpg", pixels)
    image = read_image(tmp_path / "a.jpg")
    assert (image.bits, image.is_float, image.colorspace) == (8, False, "srgb")
    error = _straight_error_in_encoded_domain(image.pixels, pixels)
    # JPEG is lossy even at quality 100: the DCT and the 8-bit YCbCr round trip
    # each round; most codes come back exact or one off, none more than a few
    assert error.max() <= 5 / 255
    assert np.quantile(error, 0.99) <= 2.5 / 255
    assert error.mean() <= 1 / 255  # includes the 8-bit rounding of the input


def test_jpeg_grey_and_alpha_dropped(tmp_path):
    write_image(tmp_path / "g.jpg", np.full((4, 4), 0.5, np.float32))
    assert read_image(tmp_path / "g.jpg").pixels.shape == (4, 4, 1)
    write_image(tmp_path / "rgba.jpg", np.full((4, 4, 4), 0.5, np.float32))
    assert read_image(tmp_path / "rgba.jpg").pixels.shape == (4, 4, 3)


@pytest.mark.parametrize(
    ("name", "options"),
    [
        ("p.png", {}),
        ("p.png", {"bits": 16}),
        ("p.tif", {}),
        ("p.tif", {"bits": 32}),
        ("p.exr", {}),
        ("p.exr", {"float_type": "float"}),
        ("p.hdr", {}),
        ("p.jpg", {}),
    ],
)
def test_a_1x1_image_in_every_format(tmp_path, name, options):
    pixels = np.array([[[0.25, 0.5, 0.75]]], dtype=np.float32)
    write_image(tmp_path / name, pixels, **options)
    image = read_image(tmp_path / name)
    assert image.pixels.shape == (1, 1, 3)
    assert image.pixels.flags["C_CONTIGUOUS"] and image.pixels.dtype == np.float32
    np.testing.assert_allclose(image.pixels, pixels, atol=0.02)


# ============================================================================ colour


def test_srgb_decode_of_a_known_8bit_value_equals_colour_science(tmp_path):
    codes = np.array([[[0, 10, 128], [200, 254, 255]]], dtype=np.uint8)
    _write_raw(tmp_path / "k.png", codes, "uint8")
    image = read_image(tmp_path / "k.png")
    expected = colour.cctf_decoding(codes / 255.0, function="sRGB").astype(np.float32)
    np.testing.assert_array_equal(image.pixels, expected)
    assert image.pixels[0, 0, 2] == pytest.approx(0.2158605, rel=1e-6)  # code 128


def test_16bit_decode_equals_colour_science(tmp_path):
    codes = np.array([[[0, 1, 32768], [40000, 65534, 65535]]], dtype=np.uint16)
    _write_raw(tmp_path / "k.png", codes, "uint16")
    expected = colour.cctf_decoding(codes / 65535.0, function="sRGB").astype(np.float32)
    np.testing.assert_array_equal(read_image(tmp_path / "k.png").pixels, expected)


def test_colorspace_options_when_reading(tmp_path):
    codes = np.array([[[51, 128, 255]]], dtype=np.uint8)
    _write_raw(tmp_path / "c.png", codes, "uint8")
    scaled = codes.astype(np.float32) / 255
    data = read_image(tmp_path / "c.png", colorspace="data")
    linear = read_image(tmp_path / "c.png", colorspace="linear")
    srgb = read_image(tmp_path / "c.png", colorspace="srgb")
    np.testing.assert_array_equal(data.pixels, scaled)
    np.testing.assert_array_equal(linear.pixels, scaled)
    np.testing.assert_array_equal(srgb.pixels, srgb_to_linear(codes / 255.0))
    assert (data.colorspace, linear.colorspace, srgb.colorspace) == ("data", "linear", "srgb")
    # float files: "srgb" forces a decode, "auto" does not
    float_values = np.array([[[0.5, 0.04045, 2.0]]], dtype=np.float32)
    write_image(tmp_path / "c.exr", float_values, float_type="float")
    np.testing.assert_array_equal(read_image(tmp_path / "c.exr").pixels, float_values)
    forced = read_image(tmp_path / "c.exr", colorspace="srgb")
    np.testing.assert_array_equal(forced.pixels, srgb_to_linear(float_values))
    assert forced.colorspace == "srgb"


def test_colorspace_options_when_writing(tmp_path):
    values = np.array([[[0.2, 0.5, 1.5]]], dtype=np.float32)
    write_image(tmp_path / "d.png", values, colorspace="data")
    write_image(tmp_path / "l.png", values, colorspace="linear")
    write_image(tmp_path / "s.png", values, colorspace="srgb")
    write_image(tmp_path / "a.png", values)
    clipped = np.rint(np.clip(values, 0, 1) * 255)
    assert _read_raw(tmp_path / "d.png", "uint8")[0].tolist() == clipped.tolist()
    assert _read_raw(tmp_path / "l.png", "uint8")[0].tolist() == clipped.tolist()
    encoded = np.rint(np.clip(linear_to_srgb(values), 0, 1) * 255)
    assert _read_raw(tmp_path / "s.png", "uint8")[0].tolist() == encoded.tolist()
    assert _read_raw(tmp_path / "a.png", "uint8")[0].tolist() == encoded.tolist()
    # float output is untouched whatever the colorspace
    write_image(tmp_path / "s.exr", values, colorspace="srgb", float_type="float")
    np.testing.assert_array_equal(read_image(tmp_path / "s.exr").pixels, values)


def test_nan_becomes_zero_in_integer_files(tmp_path):
    pixels = np.array([[[np.nan, np.inf, -np.inf]]], dtype=np.float32)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        write_image(tmp_path / "n.png", pixels)
    assert _read_raw(tmp_path / "n.png", "uint8")[0].tolist() == [[[0, 255, 0]]]


def test_data_png_has_no_colour_chunks_and_colour_png_has_srgb(tmp_path):
    normals = np.full((4, 4, 3), 0.5, dtype=np.float32)
    write_image(tmp_path / "n.png", normals, colorspace="data")
    write_image(tmp_path / "n16.png", normals, colorspace="data", bits=16)
    write_image(tmp_path / "na.png", np.full((4, 4, 4), 0.5, np.float32), colorspace="data")
    for name in ("n.png", "n16.png", "na.png"):
        kinds = _png_chunks(tmp_path / name)
        assert not {"sRGB", "gAMA", "cHRM", "iCCP", "tIME"} & set(kinds), (name, kinds)
    colour_kinds = _png_chunks(_write_and_return(tmp_path / "c.png", normals))
    assert "sRGB" in colour_kinds and "tIME" not in colour_kinds
    # and a normal map keeps its exact codes: 0.5 -> 128
    assert (_read_raw(tmp_path / "n.png", "uint8")[0] == 128).all()


def _write_and_return(path, pixels, **options):
    write_image(path, pixels, **options)
    return path


def test_data_files_carry_no_srgb_tag(tmp_path):
    values = np.full((2, 2, 3), 0.5, dtype=np.float32)
    for name, options in [("d.exr", {}), ("d.tif", {}), ("d.tif", {"bits": 32}), ("d.jpg", {})]:
        write_image(tmp_path / name, values, colorspace="data", **options)
        _, attributes = _read_raw(tmp_path / name)
        # OpenImageIO's JPEG reader reports its sRGB guess for every JPEG; the
        # file's own tags are Exif ColorSpace (1 = sRGB) and the EXR header
        tags = [str(attributes.get(key, "")) for key in ("colorInteropID", "Exif:ColorSpace")]
        if not name.endswith(".jpg"):
            tags.append(str(attributes.get("oiio:ColorSpace", "")))
        assert not any("srgb" in tag.lower() or tag == "1" for tag in tags), (name, attributes)
    assert _read_raw(tmp_path / "d.exr")[1].get("oiio:ColorSpace") == "data"
    # a colour TIFF/JPEG does say sRGB, so the check above can fail
    write_image(tmp_path / "c.jpg", values)
    assert _read_raw(tmp_path / "c.jpg")[1].get("Exif:ColorSpace") == 1


# ============================================================================ alpha


def test_png_alpha_is_straight_in_the_file_and_premultiplied_in_memory(tmp_path):
    codes = np.array([[[200, 100, 50, 128], [255, 255, 255, 0], [10, 20, 30, 255]]], np.uint8)
    # the hint stops OpenImageIO's PNG writer from dividing these codes by alpha
    _write_raw(tmp_path / "in.png", codes, "uint8", **{"oiio:UnassociatedAlpha": 1})
    assert _read_raw(tmp_path / "in.png", "uint8")[0].tolist() == codes.tolist()
    image = read_image(tmp_path / "in.png")
    assert image.alpha_channel == 3 and image.channel_names == ("R", "G", "B", "A")
    alpha = codes[..., 3:] / 255.0
    expected = colour.cctf_decoding(codes[..., :3] / 255.0, function="sRGB") * alpha
    np.testing.assert_allclose(image.pixels[..., :3], expected, rtol=1e-6, atol=1e-8)
    np.testing.assert_array_equal(image.pixels[..., 3], (codes[..., 3] / 255.0).astype(np.float32))
    # written back: the same straight codes, except colour under alpha 0 (no colour)
    write_image(tmp_path / "out.png", image.pixels, alpha_channel=image.alpha_channel)
    stored, _ = _read_raw(tmp_path / "out.png", "uint8")
    expected_codes = codes.copy()
    expected_codes[0, 1, :3] = 0
    np.testing.assert_array_equal(stored, expected_codes)
    # "data" reads the file's numbers, straight
    data = read_image(tmp_path / "in.png", colorspace="data")
    np.testing.assert_array_equal(data.pixels, (codes / 255.0).astype(np.float32))


@pytest.mark.parametrize("bits", [8, 16])
def test_rgba_round_trip_through_png_and_tiff(tmp_path, bits):
    rng = np.random.default_rng(5)
    straight = rng.random((8, 8, 4)).astype(np.float32)
    straight[..., 3] = rng.uniform(0.2, 1.0, (8, 8))
    pixels = straight.copy()
    pixels[..., :3] *= pixels[..., 3:]
    for name in ("a.png", "a.tif"):
        write_image(tmp_path / name, pixels, bits=bits)
        image = read_image(tmp_path / name)
        assert image.alpha_channel == 3
        assert np.abs(image.pixels[..., 3] - pixels[..., 3]).max() <= 0.5 / (2**bits - 1) + 1e-7
        error = _straight_error_in_encoded_domain(image.pixels, pixels, alpha=3)
        # colour code error half a code, plus the alpha code's rounding seen
        # through c / a in the encoded domain (a >= 0.2: slope <= 5 * 12.92)
        assert error.max() <= (0.5 + 0.5 * 5) / (2**bits - 1)


def test_grey_alpha_png(tmp_path):
    pixels = np.array([[[0.25, 0.5], [0.0, 0.0]]], dtype=np.float32)  # Y, A premultiplied
    write_image(tmp_path / "ya.png", pixels)
    image = read_image(tmp_path / "ya.png")
    assert image.pixels.shape == (1, 2, 2) and image.alpha_channel == 1
    assert image.channel_names == ("Y", "A")
    assert image.pixels[0, 0, 0] == pytest.approx(0.25, abs=0.004)


def test_associated_alpha_tiff_is_decoded_in_the_right_order(tmp_path):
    # an 8-bit TIFF with associated alpha stores encode(c) * a
    codes = np.array([[[64, 64, 64, 128]]], dtype=np.uint8)
    _write_raw(tmp_path / "assoc.tif", codes, "uint8")
    attributes = _read_raw(tmp_path / "assoc.tif")[1]
    assert "oiio:UnassociatedAlpha" not in attributes
    image = read_image(tmp_path / "assoc.tif")
    a = 128 / 255
    expected = float(srgb_to_linear((64 / 255) / a)) * a
    assert image.pixels[0, 0, 0] == pytest.approx(expected, rel=1e-5)
    assert image.pixels[0, 0, 3] == pytest.approx(a, rel=1e-6)


def test_exr_alpha_is_already_premultiplied_and_left_alone(tmp_path):
    pixels = np.array([[[0.1, 0.2, 0.3, 0.5]]], dtype=np.float32)
    write_image(tmp_path / "a.exr", pixels, float_type="float")
    np.testing.assert_array_equal(read_image(tmp_path / "a.exr").pixels, pixels)
    stored, _ = _read_raw(tmp_path / "a.exr")
    np.testing.assert_array_equal(stored, pixels)


def test_grey_stays_one_channel_and_rgba_four(tmp_path):
    write_image(tmp_path / "g.png", np.full((3, 5), 0.5, np.float32))
    write_image(tmp_path / "g.exr", np.full((3, 5, 1), 0.5, np.float32))
    for name in ("g.png", "g.exr"):
        image = read_image(tmp_path / name)
        assert image.pixels.shape == (3, 5, 1) and image.channel_names == ("Y",)
        assert image.alpha_channel is None
    write_image(tmp_path / "c.exr", np.zeros((3, 5, 4), np.float32))
    assert read_image(tmp_path / "c.exr").pixels.shape == (3, 5, 4)


# ============================================================================ real assets


@pytest.mark.shared_assets
@pytest.mark.parametrize("name", [p.name for p in DWAB_EXRS] or ["missing"])
def test_dwab_negatives_come_through_untouched(name, tmp_path):
    path = _asset("equirect_hdr", name)
    before = _sha256(path)
    image = read_image(path)
    raw, attributes = _read_raw(path)
    assert attributes["compression"] == "dwab"
    np.testing.assert_array_equal(image.pixels, raw)
    assert image.pixels.min() < 0, "the asset is known to hold small negative values"
    assert image.pixels.max() > 100
    # and they survive a float rewrite and a half rewrite (they are tiny)
    write_image(tmp_path / "copy.exr", image.pixels, float_type="float")
    np.testing.assert_array_equal(read_image(tmp_path / "copy.exr").pixels, image.pixels)
    assert _sha256(path) == before


@pytest.mark.shared_assets
def test_real_hdr_keeps_its_sun_peak():
    path = _asset("equirect_hdr", "royal_esplanade_1k.hdr")
    image = read_image(path)
    assert image.pixels.shape == (512, 1024, 3)
    assert image.pixels.max() == pytest.approx(49664, rel=1 / 128)


@pytest.mark.shared_assets
def test_real_jpeg_and_png_read_as_srgb_colour():
    jpeg = read_image(_asset("equirect_ldr", "nasa_blue_marble_land_ocean_ice_cloud_2048.jpg"))
    assert jpeg.pixels.shape == (1024, 2048, 3) and jpeg.bits == 8 and jpeg.colorspace == "srgb"
    png = read_image(_asset("sphere_maps", "blender_matcap_reflection_check_horizontal.png"))
    assert png.alpha_channel == 3
    # premultiplied: colour never exceeds alpha
    assert np.all(png.pixels[..., :3] <= png.pixels[..., 3:] + 1e-6)


@pytest.mark.shared_assets
def test_reading_never_changes_the_input(tmp_path):
    paths = [
        _asset("equirect_hdr", "studio_small_03_1k.exr"),
        _asset("equirect_hdr", "studio_small_03_1k.hdr"),
        _asset("cubemaps", "citrus_orchard_puresky_512", "px.png"),
    ]
    before = [(_sha256(p), p.stat().st_mtime_ns) for p in paths]
    for path in paths:
        image = read_image(path)
        write_image(tmp_path / ("copy" + path.suffix), image.pixels)
    assert [(_sha256(p), p.stat().st_mtime_ns) for p in paths] == before


@pytest.mark.shared_assets
def test_exr_and_hdr_of_the_same_asset_agree():
    exr = read_image(_asset("equirect_hdr", "studio_small_03_1k.exr")).pixels
    hdr = read_image(_asset("equirect_hdr", "studio_small_03_1k.hdr")).pixels
    # the manifest says pixel-identical
    np.testing.assert_array_equal(exr, hdr)


# ============================================================================ bad files


def test_missing_file(tmp_path):
    with pytest.raises(ImageIOError) as caught:
        read_image(tmp_path / "nope.exr")
    assert "nope.exr" in str(caught.value) and "no such file" in str(caught.value)


def test_empty_file(tmp_path):
    (tmp_path / "empty.png").write_bytes(b"")
    with pytest.raises(ImageIOError, match="file is empty"):
        read_image(tmp_path / "empty.png")


def test_folder_is_not_an_image(tmp_path):
    with pytest.raises(ImageIOError, match="folder"):
        read_image(tmp_path)


@pytest.mark.parametrize(
    "name", ["junk.png", "junk.exr", "junk.jpg", "junk.hdr", "junk.tif", "junk.xyz"]
)
def test_not_an_image(tmp_path, name):
    (tmp_path / name).write_bytes(b"this is plain text, not pixels\n" * 4)
    with pytest.raises(ImageIOError) as caught:
        read_image(tmp_path / name)
    message = str(caught.value)
    assert name in message
    assert "not an image OpenImageIO can read" in message or "truncated or corrupt" in message
    assert "\n" not in message


@pytest.mark.parametrize("extension", [".png", ".exr", ".jpg", ".hdr", ".tif"])
@pytest.mark.parametrize("fraction", [0.5, 0.05])
def test_truncated_files(tmp_path, extension, fraction):
    pixels = np.random.default_rng(2).random((64, 64, 3)).astype(np.float32)
    whole = tmp_path / ("whole" + extension)
    write_image(whole, pixels)
    data = whole.read_bytes()
    cut = tmp_path / ("cut" + extension)
    cut.write_bytes(data[: max(20, int(len(data) * fraction))])
    before = _sha256(cut)
    with pytest.raises(ImageIOError) as caught:
        read_image(cut)
    message = str(caught.value)
    assert str(cut) in message
    assert "truncated" in message, message
    assert "\n" not in message
    assert _sha256(cut) == before
    # nothing else broke: the whole file still reads
    np.testing.assert_allclose(read_image(whole).pixels, pixels, atol=0.05)


def test_truncated_png_prints_nothing_on_stderr(tmp_path):
    write_image(tmp_path / "whole.png", np.random.default_rng(2).random((64, 64, 3)))
    data = (tmp_path / "whole.png").read_bytes()
    (tmp_path / "cut.png").write_bytes(data[: len(data) // 2])
    code = (
        "import sys\n"
        "from envtool.io.images import read_image\n"
        "from envtool.errors import ImageIOError\n"
        "try:\n"
        f"    read_image({str(tmp_path / 'cut.png')!r})\n"
        "except ImageIOError as e:\n"
        "    print(e)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    assert "truncated" in result.stdout
    assert result.stderr == ""  # libpng's own "libpng error" line is silenced


def test_zero_pixel_image_is_refused(tmp_path, monkeypatch):
    # no writer makes a 0x0 file, so give the reader a spec that says so
    path = tmp_path / "z.png"
    _write_raw(path, np.zeros((1, 1, 3), np.uint8), "uint8")
    real_open = oiio.ImageInput.open

    class ZeroSpecInput:
        def __init__(self, real):
            self._real = real

        def spec(self):
            spec = self._real.spec()
            spec.width = 0
            return spec

        def __getattr__(self, name):
            return getattr(self._real, name)

    monkeypatch.setattr(oiio.ImageInput, "open", lambda *a: ZeroSpecInput(real_open(*a)))
    with pytest.raises(ImageIOError, match="no pixels"):
        read_image(path)


# ============================================================================ bad options


@pytest.mark.parametrize(
    ("name", "options", "match"),
    [
        ("a.bmp", {}, "extension '.bmp'"),
        ("noext", {}, r"extension '\(none\)'"),
        ("a.png", {"colorspace": "rec2020"}, "colorspace='rec2020' is not one of 'auto', 'srgb'"),
        ("a.exr", {"float_type": "double"}, "float_type='double'"),
        ("a.exr", {"compression": "lzw"}, "compression='lzw' is not one of 'none'.*'dwab'"),
        ("a.png", {"compression": "zip"}, "not a PNG zlib level; use 0 to 9"),
        ("a.tif", {"compression": "zip"}, "applies to .exr and .png output only"),
        ("a.png", {"bits": 32}, "bits=32 is not possible for .png files; use 8, 16"),
        ("a.jpg", {"bits": 16}, "bits=16 is not possible for .jpg"),
        ("a.exr", {"bits": 8}, "bits=8 is not possible for .exr"),
        ("a.hdr", {"bits": 16}, "bits=16 is not possible for .hdr"),
        ("a.tif", {"bits": 12}, "use 8, 16, 32"),
        ("a.png", {"alpha_channel": 5}, "alpha_channel=5"),
        ("a.png", {"alpha_channel": 0}, "alpha in the last channel"),
    ],
)
def test_bad_options_are_usage_errors_naming_the_value(tmp_path, name, options, match):
    with pytest.raises(ParameterError, match=match):
        write_image(tmp_path / name, np.zeros((2, 2, 4), np.float32), **options)
    assert list(tmp_path.iterdir()) == []


def test_bad_read_colorspace(tmp_path):
    with pytest.raises(ParameterError, match="colorspace='sRGB'"):
        read_image(tmp_path / "whatever.png", colorspace="sRGB")


@pytest.mark.parametrize(
    ("name", "shape", "match"),
    [
        ("a.hdr", (2, 2, 2), ".hdr files hold 3 channels"),
        ("a.hdr", (2, 2, 1), ".hdr files hold 3 channels"),
        ("a.jpg", (2, 2, 5), ".jpg files hold 1 or 3 channels"),
        ("a.png", (2, 2, 5), ".png files hold 1 to 4 channels"),
    ],
)
def test_channel_counts_a_format_cannot_hold(tmp_path, name, shape, match):
    with pytest.raises(ImageIOError, match=match):
        write_image(tmp_path / name, np.zeros(shape, np.float32), alpha_channel=None)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(
    "pixels",
    [
        np.zeros((0, 4, 3)),
        np.zeros(5),
        np.zeros((2, 2, 2, 2)),
        np.array([["a"]]),
        np.zeros((2, 2, 3), complex),
    ],
)
def test_bad_pixel_arrays(tmp_path, pixels):
    with pytest.raises(InvalidInputError):
        write_image(tmp_path / "a.exr", pixels)


# ============================================================================ atomic, deterministic


def test_failed_write_into_a_missing_folder_leaves_nothing(tmp_path):
    target = tmp_path / "missing" / "out.png"
    with pytest.raises(ImageIOError, match="1 to 4 channels"):
        write_image(target, np.zeros((2, 2, 5), np.float32))
    assert list(tmp_path.iterdir()) == []


class _FullDisk:
    """A deflate stream whose output never reaches the disk (ENOSPC)."""

    def compress(self, data):
        raise OSError(28, "No space left on device")

    flush = compress


@pytest.mark.parametrize("name", ["out.png", "out.exr", "out.tif"])
def test_failed_write_leaves_no_temporary_and_keeps_the_old_file(tmp_path, monkeypatch, name):
    target = tmp_path / name
    target.write_bytes(b"previous")
    # PNG goes through envtool's own encoder, the others through OpenImageIO
    monkeypatch.setattr("envtool.io.png._compressor", lambda level: _FullDisk())
    monkeypatch.setattr(oiio.ImageOutput, "write_image", lambda self, *a, **k: False)
    with pytest.raises(ImageIOError, match="writing failed"):
        write_image(target, np.zeros((4, 4, 3), np.float32))
    assert sorted(p.name for p in tmp_path.iterdir()) == [name]
    assert target.read_bytes() == b"previous"


def test_interrupted_write_leaves_no_temporary(tmp_path, monkeypatch):
    def interrupted(self, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(oiio.ImageOutput, "write_image", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_image(tmp_path / "x.exr", np.zeros((4, 4, 3), np.float32))
    assert list(tmp_path.iterdir()) == []


WRITE_CASES = [
    ("a.png", {}),
    ("a16.png", {"bits": 16}),
    ("d.png", {"colorspace": "data"}),
    ("a.tif", {}),
    ("a8.tif", {"bits": 8}),
    ("a32.tif", {"bits": 32}),
    ("a.exr", {}),
    ("f.exr", {"float_type": "float"}),
    ("p.exr", {"compression": "piz"}),
    ("w.exr", {"compression": "dwab"}),
    ("a.hdr", {}),
    ("a.jpg", {}),
]


def test_rewrites_are_byte_identical_across_time(tmp_path):
    pixels = _smooth_rgb(channels=4)
    first, second = tmp_path / "one", tmp_path / "two"
    first.mkdir()
    second.mkdir()
    for name, options in WRITE_CASES:
        write_image(first / name, pixels, **options)
    time.sleep(1.1)  # any timestamp with one-second resolution would now differ
    for name, options in WRITE_CASES:
        write_image(second / name, pixels, **options)
    for name, _ in WRITE_CASES:
        assert _sha256(first / name) == _sha256(second / name), name
    # and OpenImageIO wrote no DateTime into the formats that carry one
    for name in ("a.exr", "a.tif", "a32.tif"):
        assert "DateTime" not in _read_raw(first / name)[1], name
    assert "tIME" not in _png_chunks(first / "a.png")


def test_overwrite_replaces_the_file(tmp_path):
    target = tmp_path / "o.exr"
    write_image(target, np.zeros((2, 2, 3), np.float32))
    write_image(target, np.ones((3, 3, 3), np.float32))
    assert read_image(target).pixels.shape == (3, 3, 3)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["o.exr"]


def test_image_dataclass_fields(tmp_path):
    write_image(tmp_path / "i.png", np.zeros((2, 3, 4), np.float32))
    image = read_image(tmp_path / "i.png")
    assert isinstance(image, Image)
    assert (image.height, image.width, image.channels) == (2, 3, 4)
    assert image.path == str(tmp_path / "i.png")
    assert isinstance(image.channel_names, tuple)


def test_importing_the_io_layer_does_not_import_click():
    code = "import sys, envtool.io.images\nassert 'click' not in sys.modules\n"
    subprocess.run([sys.executable, "-c", code], check=True)


@pytest.mark.shared_assets
def test_reading_a_6000x3000_jpeg_peaks_below_three_times_its_float32_size():
    path = _asset("equirect_ldr", "eso0932a_milky_way_6000x3000.jpg")
    small = _asset("equirect_ldr", "nasa_blue_marble_land_ocean_ice_cloud_2048.jpg")
    code = (
        "import resource\n"
        "from envtool.io.images import read_image\n"
        f"read_image({str(small)!r})\n"  # warm up: libraries, tables
        "base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        f"image = read_image({str(path)!r})\n"
        "peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss\n"
        "print((peak - base) * 1024, image.pixels.nbytes)\n"
    )
    result = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    )
    grown, result_bytes = map(int, result.stdout.split())
    assert result_bytes == 3000 * 6000 * 3 * 4
    assert grown <= 3 * result_bytes, f"peak grew by {grown / 2**20:.0f} MiB"


@pytest.mark.parametrize("name", ["b.png", "b.exr", "b.tif"])
def test_block_wise_conversion_gives_the_same_bytes(tmp_path, monkeypatch, name):
    pixels = _smooth_rgb(37, 41, 4) * 1.2 - 0.1
    write_image(tmp_path / ("whole_" + name), pixels)
    monkeypatch.setattr(image_write, "_BLOCK_PIXELS", 50)  # one row per block, uneven
    write_image(tmp_path / ("blocks_" + name), pixels)
    assert _sha256(tmp_path / ("whole_" + name)) == _sha256(tmp_path / ("blocks_" + name))


@pytest.mark.parametrize("colorspace", images.COLORSPACES)
@pytest.mark.parametrize("name", ["c.png", "c.exr", "c.hdr", "c.jpg"])
def test_writing_never_changes_the_callers_array(tmp_path, colorspace, name):
    pixels = _smooth_rgb(5, 6, 4) * 2 - 0.5
    pixels[0, 0, 0] = np.nan
    kept = pixels.copy()
    write_image(tmp_path / name, pixels, colorspace=colorspace)
    np.testing.assert_array_equal(pixels, kept)
