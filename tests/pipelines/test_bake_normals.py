"""``envtool.bake_normals``: the API is the command (same report), --match, limits, warnings."""

from __future__ import annotations

import json
import os
import struct
import time
import zlib

import numpy as np
import pytest
from click.testing import CliRunner

import envtool
from envtool.cli.main import cli
from envtool.core.normals.encoding import angular_error, decode_normals, encode_normals
from envtool.core.normals.height import height_to_normals
from envtool.errors import InvalidInputError, ParameterError
from envtool.io.images import read_image, write_image


def field(n=96, seed=0, modes=3, amplitude=1.0):
    """A periodic random field, float64 in [0, amplitude]."""
    rng = np.random.default_rng(seed)
    spectrum = np.zeros((n, n), complex)
    spectrum[:modes, :modes] = rng.standard_normal((modes, modes)) + 1j * rng.standard_normal(
        (modes, modes)
    )
    f = np.fft.ifft2(spectrum).real
    return amplitude * (f - f.min()) / (f.max() - f.min())


def cli_run(*args):
    return CliRunner().invoke(cli, ["bake-normals", *map(str, args)])


def strip_times(report: dict) -> dict:
    for item in report["results"]:
        item.pop("seconds")
        item.pop("compute_seconds")
    return report


@pytest.fixture
def height_file(tmp_path):
    path = tmp_path / "height.exr"
    write_image(path, field().astype(np.float32), bits=32, colorspace="data")
    return path


def test_the_api_returns_what_the_command_prints(height_file, tmp_path):
    out = tmp_path / "n.png"
    report = envtool.bake_normals(height_file, out, strength=5.0, kernel="sobel", bits=16)
    first = out.read_bytes()
    result = cli_run(
        height_file, "-o", out, "--strength", "5", "--kernel", "sobel", "--bits", 16, "--json"
    )
    assert result.exit_code == 0, result.output
    assert strip_times(json.loads(result.stdout)) == strip_times(report.as_dict())
    assert out.read_bytes() == first


def test_one_schema_for_one_input_and_a_batch(height_file, tmp_path):
    other = tmp_path / "other.exr"
    write_image(other, field(seed=1).astype(np.float32), bits=32, colorspace="data")
    single = envtool.bake_normals(height_file, tmp_path / "a.png", strength=5.0).as_dict()
    batch = envtool.bake_normals(
        [height_file, other], tmp_path / "{stem}_n.png", strength=5.0
    ).as_dict()
    assert set(single) == set(batch) == {"results", "errors", "failed"}
    assert set(single["results"][0]) == set(batch["results"][0])
    assert len(batch["results"]) == 2 and batch["failed"] == 0
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "height_n.png").read_bytes()


def test_strength_zero_is_a_usage_error(height_file, tmp_path):
    with pytest.raises(ParameterError, match="strength 0"):
        envtool.bake_normals(height_file, tmp_path / "n.png", strength=0)
    result = cli_run(height_file, "-o", tmp_path / "n.png", "--strength", "0")
    assert result.exit_code == 2 and result.stderr.count("\n") == 1
    assert not (tmp_path / "n.png").exists()


@pytest.mark.parametrize("bits, tolerance", [(16, 0.002), (8, 0.02)])
def test_match_recovers_the_strength_of_a_reference(height_file, tmp_path, bits, tolerance):
    h = read_image(height_file, colorspace="data").pixels[..., 0]
    reference = tmp_path / f"ref{bits}.png"
    write_image(
        reference, encode_normals(height_to_normals(h, strength=6.5)), bits=bits, colorspace="data"
    )
    report = envtool.bake_normals(height_file, tmp_path / "n.png", match=reference)
    (result,) = report.results
    assert result.match["strength"] == pytest.approx(6.5, rel=tolerance)
    assert result.strength[0] == result.strength[1] == pytest.approx(result.match["strength"])
    assert result.match["mean_error_deg"] < (0.01 if bits == 16 else 0.2)
    assert result.warnings == []


def test_match_notices_the_other_convention(height_file, tmp_path):
    h = read_image(height_file, colorspace="data").pixels[..., 0]
    reference = tmp_path / "dx.png"
    dx = height_to_normals(h, strength=4.0, convention="directx")
    write_image(reference, encode_normals(dx), bits=16, colorspace="data")
    warnings = []
    envtool.bake_normals(
        height_file, tmp_path / "n.png", match=reference, on_warning=warnings.append
    )
    assert any("--normal-convention directx" in w for w in warnings), warnings
    right = envtool.bake_normals(
        height_file, tmp_path / "n.png", match=reference, normal_convention="directx"
    ).results[0]
    assert right.match["strength"] == pytest.approx(4.0, rel=0.002) and right.warnings == []


def test_match_refuses_a_reference_of_another_size(height_file, tmp_path):
    reference = tmp_path / "small.png"
    write_image(reference, np.full((8, 8, 3), 0.5), bits=8, colorspace="data")
    with pytest.raises(InvalidInputError, match="same size"):
        envtool.bake_normals(height_file, tmp_path / "n.png", match=reference)
    with pytest.raises(ParameterError, match="not both"):
        envtool.bake_normals(height_file, tmp_path / "n.png", match=reference, strength=2.0)
    assert not (tmp_path / "n.png").exists()


def test_nearly_flat_result_warns_with_what_to_do(tmp_path):
    src = tmp_path / "gentle.exr"
    write_image(src, field(256, modes=2).astype(np.float32), bits=32, colorspace="data")
    warnings = []
    result = envtool.bake_normals(src, tmp_path / "n.png", on_warning=warnings.append).results[0]
    assert result.mean_tilt_deg < 2.0
    (warning,) = warnings
    assert "nearly flat" in warning and "--height-range" in warning and "--match" in warning
    steep = envtool.bake_normals(src, tmp_path / "n.png", strength=100.0).results[0]
    assert steep.mean_tilt_deg > 2.0 and steep.warnings == []


def assert_one_line_refusal(result, tmp_path, before, *words, code=2):
    assert result.exit_code == code, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("envtool: error: "), result.stderr
    for word in words:
        assert word in lines[0], lines[0]
    assert sorted(os.listdir(tmp_path)) == before


def test_prefilter_limits_answer_at_once(tmp_path):
    src = tmp_path / "h64.png"
    write_image(src, field(64), bits=8, colorspace="data")
    before = sorted(os.listdir(tmp_path))
    for sigma in ("1e6", "1e12", "nan", "inf"):
        started = time.perf_counter()
        result = cli_run(src, "-o", tmp_path / "n.png", "--prefilter", sigma)
        assert time.perf_counter() - started < 5
        assert_one_line_refusal(result, tmp_path, before, "--prefilter")
    # the widest blur the map takes is computed (by FFT), not refused
    wide = envtool.bake_normals(src, tmp_path / "n.png", prefilter=64.0, strength=1e4)
    assert wide.results[0].prefilter == 64.0


def test_numeric_options_refuse_nan_and_inf(height_file, tmp_path):
    before = sorted(os.listdir(tmp_path))
    for option, value in [
        ("--strength", "nan"),
        ("--height-range", "inf"),
        ("--texel-size", "nan"),
        ("--surface-size", "1xinf"),
    ]:
        extra = (
            []
            if option == "--strength"
            else ["--height-range", "1"]
            if option != "--height-range"
            else ["--texel-size", "1"]
        )
        result = cli_run(height_file, "-o", tmp_path / "n.png", option, value, *extra)
        assert_one_line_refusal(result, tmp_path, before, option)


def test_output_onto_an_input_is_refused_links_included(height_file, tmp_path):
    link = tmp_path / "link.exr"
    os.link(height_file, link)
    data = height_file.read_bytes()
    for output, extra in [(link, []), (height_file, [])]:
        result = cli_run(height_file, "-o", output, *extra)
        assert result.exit_code == 2 and "input" in result.stderr
    reference = tmp_path / "ref.png"
    write_image(reference, np.full((96, 96, 3), 0.5), bits=8, colorspace="data")
    ref_bytes = reference.read_bytes()
    result = cli_run(height_file, "-o", reference, "--match", reference)
    assert result.exit_code == 2 and reference.read_bytes() == ref_bytes
    assert height_file.read_bytes() == data


def test_a_map_too_big_for_the_machine_is_refused_before_reading(
    height_file, tmp_path, monkeypatch
):
    import envtool.pipelines.limits as limits

    # 96 x 96 one-channel float EXR: about 26 bytes a texel to bake, 240 KB in all
    monkeypatch.setattr(limits, "physical_memory", lambda: 200_000)
    read = []
    monkeypatch.setattr("envtool.io.images.read_image", lambda *a, **k: read.append(a))
    with pytest.raises(InvalidInputError, match=r"96 x 96 map would need about 0\.0 GiB"):
        envtool.bake_normals(height_file, tmp_path / "n.png")
    assert read == [] and not (tmp_path / "n.png").exists()


def test_a_huge_corrupt_header_is_one_line(tmp_path):
    src = tmp_path / "huge.png"
    write_image(src, np.zeros((4, 4)), bits=8, colorspace="data")
    data = bytearray(src.read_bytes())
    # IHDR is the first chunk: length, type, then width and height (big-endian)
    data[16:24] = struct.pack(">II", 200_000, 200_000)
    data[29:33] = struct.pack(">I", zlib.crc32(bytes(data[12:29])))
    src.write_bytes(bytes(data))
    before = sorted(os.listdir(tmp_path))
    started = time.perf_counter()
    result = cli_run(src, "-o", tmp_path / "n.png")
    assert time.perf_counter() - started < 5
    assert_one_line_refusal(result, tmp_path, before, "huge.png", code=1)


def test_compression_levels_and_defaults(height_file, tmp_path):
    import OpenImageIO as oiio

    sizes = {}
    for level in ("0", "1", "9"):
        out = tmp_path / f"n{level}.png"
        envtool.bake_normals(height_file, out, strength=5.0, bits=16, compression=level)
        sizes[level] = out.stat().st_size
        assert read_image(out, colorspace="data").bits == 16
    assert sizes["9"] < sizes["0"] and sizes["1"] < sizes["0"]
    pixels = [read_image(tmp_path / f"n{lv}.png", colorspace="data").pixels for lv in sizes]
    assert all(np.array_equal(pixels[0], p) for p in pixels[1:])  # lossless at any level
    exr = tmp_path / "n.exr"
    report = envtool.bake_normals(height_file, exr, strength=5.0)
    assert report.results[0].compression == "zip"
    spec = oiio.ImageInput.open(str(exr)).spec()
    assert spec.get_string_attribute("compression") == "zip"
    with pytest.raises(ParameterError, match="zlib level"):
        envtool.bake_normals(height_file, tmp_path / "x.png", compression="fast")
    with pytest.raises(ParameterError, match="EXR method"):
        envtool.bake_normals(height_file, tmp_path / "x.exr", compression="7")


def test_baked_png_decodes_to_the_core_normals(height_file, tmp_path):
    out = tmp_path / "n.png"
    envtool.bake_normals(height_file, out, strength=5.0, bits=16)
    h = read_image(height_file, colorspace="data").pixels[..., 0]
    got = decode_normals(read_image(out, colorspace="data").pixels)
    assert np.degrees(angular_error(got, height_to_normals(h, strength=5.0))).max() < 0.005


def test_streamed_png_is_the_whole_image_written_at_once(tmp_path):
    # 700 rows of 800: more than one block of rows (2^19 texels) on the way
    h = field(800, seed=4)[:700].astype(np.float32)
    src = tmp_path / "h.exr"
    write_image(src, h, bits=32, colorspace="data")
    for bits in (8, 16):
        streamed, whole = tmp_path / f"s{bits}.png", tmp_path / f"w{bits}.png"
        envtool.bake_normals(src, streamed, strength=30.0, bits=bits)
        n = encode_normals(height_to_normals(h, strength=30.0))
        write_image(whole, n, bits=bits, colorspace="data", compression="1")
        assert streamed.read_bytes() == whole.read_bytes()
    report = envtool.bake_normals(src, tmp_path / "n.exr", strength=30.0)
    tilt_exr = report.results[0].mean_tilt_deg
    tilt_png = envtool.bake_normals(src, tmp_path / "n.png", strength=30.0).results[0].mean_tilt_deg
    assert tilt_png == pytest.approx(tilt_exr, abs=1e-9)
