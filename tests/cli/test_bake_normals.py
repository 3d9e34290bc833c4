"""Tests of ``envtool bake-normals`` through click's CliRunner, on tmp_path."""

from __future__ import annotations

import hashlib
import json
import math

import numpy as np
import pytest
from _paths import ASSETS as _ASSETS
from click.testing import CliRunner

from envtool.cli.main import cli
from envtool.core.normals.height import angular_error, decode_normals, height_to_normals
from envtool.io.images import read_image, write_image


def run(*args):
    return CliRunner().invoke(cli, ["bake-normals", *map(str, args)])


def ok(*args):
    result = run(*args)
    assert result.exit_code == 0, (result.stdout, result.stderr, result.exception)
    return result


def smooth_field(h=48, w=64, seed=0, modes=4):
    """A periodic random field with slopes in every direction, float64 in [0, 1]."""
    rng = np.random.default_rng(seed)
    spectrum = np.zeros((h, w), complex)
    spectrum[:modes, :modes] = rng.standard_normal((modes, modes)) + 1j * rng.standard_normal(
        (modes, modes)
    )
    f = np.fft.ifft2(spectrum).real
    return (f - f.min()) / (f.max() - f.min())


@pytest.fixture
def exr_height(tmp_path):
    path = tmp_path / "height.exr"
    write_image(path, smooth_field().astype(np.float32), bits=32, colorspace="data")
    return path


@pytest.fixture
def png_height(tmp_path):
    path = tmp_path / "height.png"
    write_image(path, smooth_field(), bits=8, colorspace="data")
    return path


def sha(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


# ------------------------------------------------------------------ results


def test_png_output_is_data_and_flat_is_128_128_255(tmp_path):
    src = tmp_path / "flat.png"
    write_image(src, np.full((8, 12), 0.4), bits=8, colorspace="data")
    out = tmp_path / "n.png"
    result = ok(src, "-o", out)
    assert "wrote" in result.stdout and result.stderr == ""
    image = read_image(out, colorspace="data")
    assert image.bits == 8 and image.pixels.shape == (8, 12, 3)
    codes = np.rint(image.pixels * 255).astype(int)
    assert (codes == [128, 128, 255]).all()
    data = out.read_bytes()
    for chunk in (b"sRGB", b"gAMA", b"iCCP", b"cHRM"):
        assert chunk not in data


def test_exr_raw_is_the_core_result_and_encoded_is_half_plus_half(exr_height, tmp_path):
    raw, enc = tmp_path / "raw.exr", tmp_path / "enc.exr"
    ok(exr_height, "-o", raw, "--raw", "--strength", "6", "--kernel", "sobel")
    ok(exr_height, "-o", enc, "--strength", "6", "--kernel", "sobel")
    h = read_image(exr_height, colorspace="data").pixels[..., 0]
    n = height_to_normals(h, strength=6.0, kernel="sobel")
    got = read_image(raw, colorspace="data")
    assert got.is_float and got.bits == 32
    assert np.array_equal(got.pixels, n)
    assert np.array_equal(read_image(enc, colorspace="data").pixels, (n + 1) * np.float32(0.5))


@pytest.mark.parametrize(
    "bits, ext, budget_deg",
    [(8, ".png", 0.4), (16, ".png", 0.002), (16, ".tif", 0.002), (8, ".tif", 0.4)],
)
def test_quantisation_budgets(exr_height, tmp_path, bits, ext, budget_deg):
    raw = tmp_path / "raw.exr"
    ok(exr_height, "-o", raw, "--raw", "--strength", "40")
    exact = read_image(raw, colorspace="data").pixels
    assert np.degrees(np.arccos(exact[..., 2].min())) > 45  # steep slopes are in the test
    out = tmp_path / f"n{ext}"
    ok(exr_height, "-o", out, "--strength", "40", "--bits", bits)
    image = read_image(out, colorspace="data")
    assert image.bits == bits
    err = np.degrees(angular_error(decode_normals(image.pixels), exact))
    assert err.max() <= budget_deg
    assert err.max() > budget_deg / 20  # it is measuring something


def test_half_exr(exr_height, tmp_path):
    out = tmp_path / "n.exr"
    ok(exr_height, "-o", out, "--bits", "16", "--strength", "5")
    image = read_image(out, colorspace="data")
    assert image.bits == 16 and image.is_float
    exact = height_to_normals(read_image(exr_height).pixels[..., 0], strength=5.0)
    assert np.degrees(angular_error(decode_normals(image.pixels), exact)).max() < 0.1


def test_same_input_same_bytes_and_input_untouched(png_height, tmp_path):
    before = sha(png_height)
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    ok(png_height, "-o", a, "--strength", "3", "--kernel", "scharr", "--wrap", "mirror")
    ok(png_height, "-o", b, "--strength", "3", "--kernel", "scharr", "--wrap", "mirror")
    assert a.read_bytes() == b.read_bytes()
    assert sha(png_height) == before


def test_json_report(png_height, tmp_path):
    out = tmp_path / "n.png"
    result = ok(
        png_height,
        "-o",
        out,
        "--json",
        "--kernel",
        "prewitt",
        "--normal-convention",
        "directx",
        "--wrap",
        "clamp",
        "--strength",
        "2.5",
    )
    report = json.loads(result.stdout)
    assert report["failed"] == 0 and report["errors"] == [] and len(report["results"]) == 1
    (item,) = report["results"]
    assert item["input"] == str(png_height) and item["output"] == str(out)
    assert (item["width"], item["height"]) == (64, 48)
    assert item["kernel"] == "prewitt" and item["normal_convention"] == "directx"
    assert item["wrap"] == "clamp" and item["strength"] == {"kx": 2.5, "ky": 2.5}
    assert item["warnings"] == [] and item["seconds"] >= 0 and item["match"] is None
    assert item["compression"] == "1"  # the fast PNG default
    inf = json.loads(ok(png_height, "-o", out, "--json", "--strength", "inf").stdout)
    assert inf["results"][0]["strength"] == {"kx": None, "ky": None}  # JSON has no inf
    text = ok(png_height, "-o", out, "--strength", "2.5").stdout
    assert text.startswith(f"wrote {out}: 64 x 48 opengl normal map (central, kx=2.5, ky=2.5")


def test_cli_matches_core_options(png_height, tmp_path):
    h = read_image(png_height, colorspace="data").pixels[..., 0]
    for options, core in [
        (["--invert", "--strength", "2"], dict(strength=-2.0)),
        (["--normal-convention", "directx"], dict(convention="directx")),
        (["--wrap", "clamp", "--kernel", "sobel"], dict(wrap="clamp", kernel="sobel")),
    ]:
        out = tmp_path / "n.exr"
        ok(png_height, "-o", out, "--raw", *options)
        assert np.array_equal(
            read_image(out, colorspace="data").pixels, height_to_normals(h, **core)
        )


def test_physical_units_equal_the_strength_they_imply(png_height, tmp_path):
    # 64 x 48 texels on a 3.2 m x 2.4 m surface: 0.05 m texels; 0.1 m of height -> k = 2
    outs = {}
    for name, options in {
        "strength": ["--strength", "2"],
        "surface": ["--height-range", "0.1", "--surface-size", "3.2x2.4"],
        "texel": ["--height-range", "0.1", "--texel-size", "0.05"],
    }.items():
        outs[name] = tmp_path / f"{name}.exr"
        ok(png_height, "-o", outs[name], "--raw", *options)
    ref = read_image(outs["strength"], colorspace="data").pixels
    for name in ("surface", "texel"):
        got = read_image(outs[name], colorspace="data").pixels
        assert np.degrees(angular_error(got, ref)).max() < 1e-4
    # non-square texels: kx = 0.1 / 0.05 = 2, ky = 0.1 / 0.2 = 0.5
    out = tmp_path / "ns.exr"
    report = json.loads(
        ok(
            png_height,
            "-o",
            out,
            "--raw",
            "--json",
            "--height-range",
            "0.1",
            "--texel-size",
            "0.05x0.2",
        ).stdout
    )
    assert report["results"][0]["strength"]["kx"] == pytest.approx(2.0)
    assert report["results"][0]["strength"]["ky"] == pytest.approx(0.5)


def test_channels(tmp_path):
    x = np.linspace(0, 1, 16)[None, :].repeat(12, 0)
    y = np.linspace(0, 1, 12)[:, None].repeat(16, 1)
    rgba = np.stack([x, y, 1 - x, 0.5 * y], -1)
    src = tmp_path / "rgba.png"
    write_image(src, rgba, bits=16, colorspace="data")
    stored = read_image(src, colorspace="data").pixels
    expect = {
        "r": stored[..., 0],
        "g": stored[..., 1],
        "b": stored[..., 2],
        "a": stored[..., 3],
        "luma": 0.2126 * stored[..., 0] + 0.7152 * stored[..., 1] + 0.0722 * stored[..., 2],
    }
    for channel, h in expect.items():
        out = tmp_path / f"{channel}.exr"
        ok(src, "-o", out, "--raw", "--channel", channel, "--strength", "9")
        got = read_image(out, colorspace="data").pixels
        assert np.degrees(angular_error(got, height_to_normals(h, strength=9.0))).max() < 1e-4
    # the default for a colour image is luma
    out = tmp_path / "default.exr"
    ok(src, "-o", out, "--raw", "--strength", "9")
    assert np.array_equal(
        read_image(out, colorspace="data").pixels,
        read_image(tmp_path / "luma.exr", colorspace="data").pixels,
    )


def test_terracing_warning_and_prefilter(png_height, tmp_path):
    out = tmp_path / "n.png"
    quiet = ok(png_height, "-o", out, "--strength", "3")  # atan(3 / 510) = 0.34 deg
    assert quiet.stderr == ""
    loud = ok(png_height, "-o", out, "--strength", "20", "--json")
    assert loud.stderr.count("\n") == 1 and "terraces" in loud.stderr
    assert "16-bit or float" in loud.stderr  # the advice measured to help (docs/bake-normals.md)
    assert json.loads(loud.stdout)["results"][0]["warnings"]
    cured = ok(png_height, "-o", out, "--strength", "20", "--prefilter", "1.5")
    assert cured.stderr == ""


def test_prefilter_is_closer_to_the_float_truth(tmp_path):
    # slow waves (periods >= 48 texels), so the blur itself changes the slopes little
    field = smooth_field(96, 96, seed=2, modes=2)
    exact = height_to_normals(field, strength=30.0)
    src = tmp_path / "h8.png"
    write_image(src, field, bits=8, colorspace="data")
    errs = {}
    for sigma in (None, "1.5"):
        out = tmp_path / "n.exr"
        extra = [] if sigma is None else ["--prefilter", sigma]
        ok(src, "-o", out, "--raw", "--strength", "30", *extra)
        got = read_image(out, colorspace="data").pixels
        err = np.degrees(angular_error(got, exact))
        errs[sigma] = (float(err.mean()), float(err.max()))
    # measured: mean 1.36 -> 0.26 degrees, max 4.1 -> 0.66 degrees
    assert errs["1.5"][0] < errs[None][0] / 3 and errs["1.5"][1] < errs[None][1] / 3, errs


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (7, 1), (2, 5)])
def test_tiny_maps(tmp_path, shape):
    src = tmp_path / "tiny.exr"
    write_image(
        src, np.random.default_rng(1).random(shape).astype(np.float32), bits=32, colorspace="data"
    )
    out = tmp_path / "n.png"
    ok(src, "-o", out, "--strength", "1e30")
    image = read_image(out, colorspace="data")
    assert image.pixels.shape == shape + (3,)
    if shape == (1, 1):
        assert np.rint(image.pixels * 255).astype(int).tolist() == [[[128, 128, 255]]]


def test_fix_nonfinite(tmp_path):
    h = smooth_field(16, 16).astype(np.float32)
    h[3, 4], h[10, 2] = np.nan, np.inf
    src = tmp_path / "bad.exr"
    write_image(src, h, bits=32, colorspace="data")
    out = tmp_path / "n.png"
    result = ok(src, "-o", out, "--fix-nonfinite")
    assert "replaced 2" in result.stderr
    assert np.isfinite(read_image(out, colorspace="data").pixels).all()


# ------------------------------------------------------------------ errors


def assert_fails(tmp_path, *args, code=None, match=None):
    before = sorted(p.name for p in tmp_path.rglob("*"))
    result = run(*args)
    assert result.exit_code != 0
    if code is not None:
        assert result.exit_code == code
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("envtool: error: ")
    assert "Traceback" not in result.output and result.stdout == ""
    if match is not None:
        assert match in lines[0], lines[0]
    assert isinstance(result.exception, SystemExit)  # handled, not a crash
    assert sorted(p.name for p in tmp_path.rglob("*")) == before  # no output, no temp file
    return lines[0]


def test_missing_file(tmp_path):
    line = assert_fails(tmp_path, tmp_path / "nope.png", "-o", tmp_path / "n.png", code=1)
    assert "nope.png" in line


def test_corrupt_file(tmp_path):
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + b"garbage" * 20)
    assert "bad.png" in assert_fails(tmp_path, bad, "-o", tmp_path / "n.png", code=1)


def test_nan_heights_are_counted(tmp_path):
    h = np.zeros((8, 8), np.float32)
    h[1, 1] = h[2, 5] = np.nan
    h[7, 7] = -np.inf
    src = tmp_path / "nan.exr"
    write_image(src, h, bits=32, colorspace="data")
    line = assert_fails(tmp_path, src, "-o", tmp_path / "n.png", code=1)
    assert "3 of 64" in line and "--fix-nonfinite" in line and "nan.exr" in line


@pytest.mark.parametrize(
    "options, match",
    [
        (["--kernel", "laplace"], "--kernel"),
        (["--wrap", "tile"], "--wrap"),
        (["--channel", "x"], "--channel"),
        (["--strength", "abc"], "--strength"),
        (["--strength", "nan"], "--strength"),
        (["--strength", "-1"], "--invert"),
        (["--strength", "2", "--height-range", "0.1", "--texel-size", "1"], "not both"),
        (["--height-range", "0.1"], "--texel-size"),
        (["--texel-size", "0.1"], "--height-range"),
        (["--height-range", "0.1", "--texel-size", "1", "--surface-size", "2x2"], "exactly one"),
        (["--height-range", "0.1", "--surface-size", "2"], "WIDTHxHEIGHT"),
        (["--height-range", "0.1", "--surface-size", "0x2"], "--surface-size"),
        (["--height-range", "0.1", "--surface-size", "2xfoo"], "--surface-size"),
        (["--height-range", "0.1", "--texel-size", "-1"], "--texel-size"),
        (["--height-range", "-0.1", "--texel-size", "1"], "--height-range"),
        (["--height-range", "inf", "--texel-size", "1"], "--height-range"),
        (["--prefilter", "-2"], "--prefilter"),
        (["--prefilter", "wide"], "--prefilter"),
        (["--bits", "12"], "--bits"),
        (["--bits", "32"], "--bits"),
        (["--raw"], "--raw"),
    ],
)
def test_bad_options(png_height, tmp_path, options, match):
    line = assert_fails(tmp_path, png_height, "-o", tmp_path / "n.png", *options, code=2)
    assert match in line


def test_normal_convention_is_a_choice_and_convention_a_deprecated_alias(png_height, tmp_path):
    bad = run(png_height, "-o", tmp_path / "n.png", "--normal-convention", "vulkan")
    assert bad.exit_code == 2 and "'opengl', 'directx'" in bad.stderr
    assert not (tmp_path / "n.png").exists()
    old, new = tmp_path / "old.png", tmp_path / "new.png"
    legacy = ok(png_height, "-o", old, "--convention", "directx", "--strength", "3")
    assert "deprecated" in legacy.stderr and "--normal-convention" in legacy.stderr
    ok(png_height, "-o", new, "--normal-convention", "directx", "--strength", "3")
    assert old.read_bytes() == new.read_bytes()


def test_bad_output_extension(png_height, tmp_path):
    assert_fails(tmp_path, png_height, "-o", tmp_path / "n.bmp", code=2, match=".bmp")


def test_channel_not_in_the_image(png_height, tmp_path):
    assert_fails(
        tmp_path, png_height, "-o", tmp_path / "n.png", "--channel", "a", code=1, match="alpha"
    )
    assert_fails(
        tmp_path,
        png_height,
        "-o",
        tmp_path / "n.png",
        "--channel",
        "b",
        code=1,
        match="colour channel",
    )


def test_output_equal_to_input(png_height, tmp_path):
    before = sha(png_height)
    assert_fails(tmp_path, png_height, "-o", png_height, code=2, match="is the input")
    assert_fails(tmp_path, png_height, "-o", tmp_path / "." / "height.png", code=2)
    assert sha(png_height) == before


def test_unwritable_output(png_height, tmp_path):
    (tmp_path / "plain_file").write_text("not a folder")
    assert_fails(
        tmp_path, png_height, "-o", tmp_path / "plain_file" / "n.png", code=1, match="not a folder"
    )
    (tmp_path / "folder.png").mkdir()
    assert_fails(tmp_path, png_height, "-o", tmp_path / "folder.png", code=1, match="folder")


def test_existing_output_is_kept_on_failure(png_height, tmp_path):
    out = tmp_path / "n.png"
    out.write_bytes(b"precious")
    assert_fails(tmp_path, png_height, "-o", out, "--kernel", "nope")
    assert out.read_bytes() == b"precious"


@pytest.mark.parametrize("ext, bits", [(".tif", 16), (".tif", 32), (".tif", 8), (".png", 16)])
def test_tiff_and_16_bit_inputs(tmp_path, ext, bits):
    src = tmp_path / f"h{bits}{ext}"
    write_image(src, smooth_field().astype(np.float32), bits=bits, colorspace="data")
    stored = read_image(src, colorspace="data")
    assert stored.bits == bits
    out = tmp_path / "n.exr"
    result = ok(src, "-o", out, "--raw", "--strength", "7")
    assert result.stderr == ""  # 7 is below the 8-bit terracing threshold (about 8.9)
    expected = height_to_normals(stored.pixels[..., 0], strength=7.0)
    assert np.array_equal(read_image(out, colorspace="data").pixels, expected)


@pytest.mark.shared_assets
def test_real_jpeg_height_end_to_end(tmp_path):

    base = _ASSETS / "height_normal" / "ambientcg_Chip005"
    if not base.exists():
        pytest.skip(f"shared assets missing: {base}")
    out = tmp_path / "chip_gl.png"
    ok(base / "Chip005_1K_Displacement.jpg", "-o", out, "--strength", "4.2")
    ours = decode_normals(read_image(out, colorspace="data").pixels)
    theirs = decode_normals(read_image(base / "Chip005_1K_NormalGL.jpg", colorspace="data").pixels)
    dx = decode_normals(read_image(base / "Chip005_1K_NormalDX.jpg", colorspace="data").pixels)
    sub = (slice(None, None, 2), slice(None, None, 2))
    err_gl = float(np.degrees(angular_error(ours[sub], theirs[sub])).mean())
    err_dx = float(np.degrees(angular_error(ours[sub], dx[sub])).mean())
    assert err_gl < 4.6 and err_dx > 1.3 * err_gl, (err_gl, err_dx)  # measured 4.2 vs 6.4


def test_heights_are_read_as_data_not_srgb(tmp_path):
    # codes 0, 10, 20, ... along x: a constant slope of 10 / 255 per texel, unless
    # something sRGB-decoded them (then the slope would grow along x)
    codes = np.arange(0, 250, 10, dtype=np.float64)[None, :].repeat(6, 0)
    src = tmp_path / "ramp.png"
    write_image(src, codes / 255, bits=8, colorspace="data")
    out = tmp_path / "n.exr"
    ok(src, "-o", out, "--raw", "--wrap", "clamp", "--strength", "25.5")
    n = read_image(out, colorspace="data").pixels[:, 1:-1]
    expected = np.array([-1.0, 0.0, 1.0]) / math.sqrt(2)  # 25.5 * 10 / 255 = 1: 45 degrees
    assert np.degrees(angular_error(n, np.broadcast_to(expected, n.shape))).max() < 1e-4


def test_folder_as_input(tmp_path):
    (tmp_path / "dir.png").mkdir()
    assert_fails(tmp_path, tmp_path / "dir.png", "-o", tmp_path / "n.png", code=1, match="folder")


def test_batch_of_height_maps_with_stem_and_jobs(tmp_path):
    import hashlib

    from envtool.io.images import write_image

    rng = np.random.default_rng(5)
    for name in ("rock", "moss"):
        write_image(
            tmp_path / f"{name}.exr", rng.random((16, 24, 1)).astype(np.float32), float_type="float"
        )
    (tmp_path / "bad.exr").write_bytes(b"not an image")
    (tmp_path / "out").mkdir()
    runner = CliRunner()
    r = runner.invoke(
        cli,
        [
            "bake-normals",
            str(tmp_path / "[mr]*.exr"),
            "-o",
            str(tmp_path / "out" / "{stem}_n.png"),
            "--jobs",
            "2",
            "--json",
        ],
    )
    assert r.exit_code == 0, r.output
    report = json.loads(r.stdout)
    assert report["failed"] == 0 and len(report["results"]) == 2
    single = runner.invoke(
        cli, ["bake-normals", str(tmp_path / "rock.exr"), "-o", str(tmp_path / "rock_single.png")]
    )
    assert single.exit_code == 0, single.output
    digest = [
        hashlib.sha256(p.read_bytes()).hexdigest()
        for p in (tmp_path / "out" / "rock_n.png", tmp_path / "rock_single.png")
    ]
    assert digest[0] == digest[1]
    # a bad file fails alone, the others are written, the exit code says so
    r = runner.invoke(
        cli,
        [
            "bake-normals",
            str(tmp_path / "bad.exr"),
            str(tmp_path / "moss.exr"),
            "-o",
            str(tmp_path / "{stem}.png"),
        ],
    )
    assert r.exit_code == 1 and "bad.exr" in r.stderr
    assert (tmp_path / "moss.png").exists() and not (tmp_path / "bad.png").exists()
    r = runner.invoke(
        cli,
        [
            "bake-normals",
            str(tmp_path / "rock.exr"),
            str(tmp_path / "moss.exr"),
            "-o",
            str(tmp_path / "x.png"),
        ],
    )
    assert r.exit_code == 2 and "{stem}" in r.stderr
