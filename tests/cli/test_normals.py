"""``envtool normals``: exact green flips, two-channel maps, renormalisation, errors."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from _paths import ASSETS
from click.testing import CliRunner

import envtool
from envtool.cli.main import cli
from envtool.core.normals.encoding import angular_error, decode_normals, encode_normals
from envtool.core.normals.height import height_to_normals
from envtool.io.images import read_image, write_image


def run(*args):
    return CliRunner().invoke(cli, ["normals", *map(str, args)])


def ok(*args):
    result = run(*args)
    assert result.exit_code == 0, (result.stdout, result.stderr, result.exception)
    return result


def codes_of(path, bits):
    image = read_image(path, colorspace="data")
    assert image.bits == bits
    return np.rint(image.pixels * (2**bits - 1)).astype(np.int64)


def smooth_normals(n=64, strength=8.0, seed=0):
    rng = np.random.default_rng(seed)
    spectrum = np.zeros((n, n), complex)
    spectrum[:3, :3] = rng.standard_normal((3, 3)) + 1j * rng.standard_normal((3, 3))
    h = np.fft.ifft2(spectrum).real
    h = (h - h.min()) / (h.max() - h.min())
    return height_to_normals(h, strength=strength)


@pytest.mark.parametrize("bits", [8, 16])
def test_flip_is_exact_on_every_code(tmp_path, bits):
    top = 2**bits - 1
    n = 256
    rng = np.random.default_rng(bits)
    codes = rng.integers(1, top + 1, size=(n, n, 3))
    codes[..., 1] = (np.arange(n * n).reshape(n, n) * (top + 1) // (n * n)) % (top + 1)
    if bits == 8:
        codes[0, :256, 1] = np.arange(256)  # every 8-bit code, in one row
    src, out, back = tmp_path / "gl.png", tmp_path / "dx.png", tmp_path / "back.png"
    write_image(src, codes / top, bits=bits, colorspace="data")
    ok(src, "-o", out, "--to", "directx")
    got = codes_of(out, bits)
    assert np.array_equal(got[..., 1], top - codes[..., 1])  # g' = 255 - g exactly
    assert np.array_equal(got[..., [0, 2]], codes[..., [0, 2]])
    ok(out, "-o", back, "--from", "directx", "--to", "opengl")
    assert np.array_equal(codes_of(back, bits), codes)


def test_no_change_of_convention_rewrites_the_same_codes(tmp_path):
    codes = np.random.default_rng(1).integers(1, 256, size=(16, 16, 3))
    src, same, wide = tmp_path / "n.png", tmp_path / "same.png", tmp_path / "wide.png"
    write_image(src, codes / 255, bits=8, colorspace="data")
    ok(src, "-o", same, "--from", "directx", "--to", "directx")
    assert np.array_equal(codes_of(same, 8), codes)
    ok(src, "-o", wide, "--bits", "16")
    assert np.array_equal(codes_of(wide, 16), codes * 257)  # 8 -> 16 bits exactly


def test_two_channel_output_and_z_rebuilt_on_read(tmp_path):
    truth = smooth_normals()
    src, rg, rgb = tmp_path / "n.png", tmp_path / "rg.png", tmp_path / "rgb.exr"
    write_image(src, encode_normals(truth), bits=16, colorspace="data")
    report = json.loads(ok(src, "-o", rg, "--channels", "rg", "--json").stdout)
    assert report["results"][0]["channels"] == "rg"
    stored = codes_of(rg, 16)
    assert (stored[..., 2] == 0).all()
    assert np.array_equal(stored[..., :2], codes_of(src, 16)[..., :2])
    back = json.loads(ok(rg, "-o", rgb, "--json").stdout)["results"][0]
    assert back["input_channels"] == "rg" and back["bits"] == 32
    rebuilt = read_image(rgb, colorspace="data").pixels
    assert np.degrees(angular_error(decode_normals(rebuilt), truth)).max() < 0.01


def test_a_two_channel_exr_is_read_as_x_and_y(tmp_path):
    truth = smooth_normals(seed=3)
    src, out = tmp_path / "xy.exr", tmp_path / "n.exr"
    write_image(src, encode_normals(truth)[..., :2], bits=32, colorspace="data", alpha_channel=None)
    ok(src, "-o", out, "--to", "directx")
    got = decode_normals(read_image(out, colorspace="data").pixels)
    expected = truth * np.array([1, -1, 1], np.float32)
    assert np.degrees(angular_error(got, expected)).max() < 1e-3


def test_renormalize_restores_unit_length_and_reports_how_far_off(tmp_path):
    truth = smooth_normals(seed=5)
    src, out = tmp_path / "short.exr", tmp_path / "n.exr"
    write_image(src, encode_normals(0.8 * truth), bits=32, colorspace="data")
    plain = json.loads(ok(src, "-o", out, "--json").stdout)["results"][0]
    assert plain["max_length_error"] == pytest.approx(0.2, abs=1e-5)
    assert plain["renormalized"] is False
    fixed = json.loads(ok(src, "-o", out, "--renormalize", "--json").stdout)["results"][0]
    assert fixed["renormalized"] is True
    n = 2 * read_image(out, colorspace="data").pixels - 1
    assert np.abs(np.linalg.norm(n, axis=-1) - 1).max() < 1e-5
    assert np.degrees(angular_error(n, truth)).max() < 1e-3


def test_api_is_the_command(tmp_path):
    src, out = tmp_path / "n.png", tmp_path / "dx.png"
    write_image(src, encode_normals(smooth_normals()), bits=8, colorspace="data")
    report = envtool.convert_normals(src, out, source="opengl", target="directx")
    first = out.read_bytes()
    printed = json.loads(ok(src, "-o", out, "--to", "directx", "--json").stdout)
    expected = report.as_dict()
    for item in printed["results"] + expected["results"]:
        item.pop("seconds")
    assert printed == expected and out.read_bytes() == first
    text = ok(src, "-o", out, "--to", "directx").stdout
    assert text.startswith(f"wrote {out}: 64 x 64 opengl -> directx normal map")


def test_batch_with_stem(tmp_path):
    for name in ("a", "b"):
        write_image(
            tmp_path / f"{name}.png", encode_normals(smooth_normals()), bits=8, colorspace="data"
        )
    (tmp_path / "out").mkdir()
    report = json.loads(
        ok(
            tmp_path / "[ab].png",
            "-o",
            tmp_path / "out" / "{stem}_dx.png",
            "--to",
            "directx",
            "--json",
            "-j",
            "2",
        ).stdout
    )
    assert report["failed"] == 0 and len(report["results"]) == 2
    assert sorted(os.listdir(tmp_path / "out")) == ["a_dx.png", "b_dx.png"]


def one_line_failure(tmp_path, *args, code):
    before = sorted(os.listdir(tmp_path))
    result = run(*args)
    assert result.exit_code == code, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("envtool: error: ") and result.stdout == ""
    assert sorted(os.listdir(tmp_path)) == before
    return lines[0]


def test_errors_are_one_line_and_write_nothing(tmp_path):
    grey, rgb = tmp_path / "grey.png", tmp_path / "n.png"
    write_image(grey, np.full((4, 4), 0.5), bits=8, colorspace="data")
    write_image(rgb, np.full((4, 4, 3), 0.5), bits=8, colorspace="data")
    assert "colour channels" in one_line_failure(tmp_path, grey, "-o", tmp_path / "o.png", code=1)
    assert "input" in one_line_failure(tmp_path, rgb, "-o", rgb, code=2)
    assert "--bits" in one_line_failure(
        tmp_path, rgb, "-o", tmp_path / "o.png", "--bits", "32", code=2
    )
    assert ".bmp" in one_line_failure(tmp_path, rgb, "-o", tmp_path / "o.bmp", code=2)
    assert "missing.png" in one_line_failure(
        tmp_path, tmp_path / "missing.png", "-o", tmp_path / "o.png", code=1
    )
    bad = run(rgb, "-o", tmp_path / "o.png", "--to", "vulkan")
    assert bad.exit_code == 2 and not (tmp_path / "o.png").exists()


@pytest.mark.shared_assets
def test_authors_opengl_map_flipped_matches_their_directx_map(tmp_path):
    base = ASSETS / "height_normal" / "ambientcg_Chip005"
    if not base.exists():
        pytest.skip(f"shared assets missing: {base}")
    out = tmp_path / "dx.png"
    ok(base / "Chip005_1K_NormalGL.jpg", "-o", out, "--to", "directx")
    ours = codes_of(out, 8)
    theirs = codes_of(base / "Chip005_1K_NormalDX.jpg", 8)
    gl = codes_of(base / "Chip005_1K_NormalGL.jpg", 8)
    # the authors' two maps are separate JPEG encodes: our flip must be as close to
    # their DX map as JPEG noise allows, and far closer than the unflipped map
    ours_off = np.abs(ours[..., 1] - theirs[..., 1]).mean()
    unflipped_off = np.abs(gl[..., 1] - theirs[..., 1]).mean()
    assert ours_off < 2.0 and unflipped_off > 10 * ours_off, (ours_off, unflipped_off)
