"""``envtool ibl`` end to end: sources, containers, diffuse outputs, bad input, the Python API."""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
from click.testing import CliRunner

import envtool
from envtool.cli.main import cli
from envtool.core import conventions as C
from envtool.io import dds, images, ktx2


def run(*args):
    return CliRunner().invoke(cli, ["ibl", *map(str, args)], catch_exceptions=False)


def _latlong(h=64):
    """A lat-long map of L = (2 + x, 1.5 + 0.8 y, 1 + 0.9 y^2), in the default (cmft) convention."""
    d = C.latlong_directions(h, 2 * h)
    x, y = d[..., 0], d[..., 1]
    return np.stack([2 + x, 1.5 + 0.8 * y, 1 + 0.9 * y * y], -1).astype(np.float32)


def _truth_irradiance(n):
    d = C.face_directions(n, dtype=np.float64)
    x, y = d[..., 0], d[..., 1]
    # E / pi: band 1 times 2/3, band 2 times 1/4 (y^2 = 1/3 + (y^2 - 1/3))
    return np.stack(
        [2 + 2 / 3 * x, 1.5 + 0.8 * 2 / 3 * y, 1 + 0.9 * (1 / 3 + (y * y - 1 / 3) / 4)], -1
    )


@pytest.fixture
def sky(tmp_path):
    path = tmp_path / "sky.exr"
    images.write_image(path, _latlong(), float_type="float")
    return path


def test_everything_from_a_latlong_to_ktx2(tmp_path, sky):
    out, irr, sh, lut = (tmp_path / n for n in ("s.ktx2", "i.ktx2", "sh.json", "lut.ktx2"))
    result = run(sky, "-o", out, "--size", 16, "--irradiance", irr, "--irradiance-size", 8,
                 "--sh", sh, "--brdf-lut", lut, "--brdf-lut-size", 8, "--quality", "draft",
                 "--json")  # fmt: skip
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert [lv["size"] for lv in report["levels"]] == [16, 8, 4]
    assert [lv["roughness"] for lv in report["levels"]] == [0, 0.5, 1]
    levels = ktx2.read_ktx2(out)
    assert [lv.shape for lv in levels] == [(6, 16, 16, 4), (6, 8, 8, 4), (6, 4, 4, 4)]
    (cube,) = ktx2.read_ktx2(irr)
    np.testing.assert_allclose(cube[..., :3], _truth_irradiance(8), rtol=0.01)
    coefficients = json.loads(sh.read_text())
    assert coefficients["order"][:3] == ["L00", "L1-1", "L10"]
    radiance = np.array(coefficients["radiance"])
    # L00 of (2, 1.5, 1 + 0.9 y^2) is sqrt(4 pi) times the mean: (2, 1.5, 1.3)
    np.testing.assert_allclose(radiance[0], np.sqrt(4 * np.pi) * np.array([2, 1.5, 1.3]), rtol=0.01)
    # L1-1 = 0.488603 * integral 0.8 y^2 = 0.488603 * 0.8 * 4 pi / 3 (the G channel)
    assert radiance[1, 1] == pytest.approx(0.488603 * 0.8 * 4 * np.pi / 3, rel=0.01)
    assert report["sh_radiance"] == coefficients["radiance"]
    vk_format, _, width, height, _, _, faces, levels = struct.unpack_from(
        "<8I", lut.read_bytes(), 12
    )
    assert (vk_format, width, height, faces, levels) == (83, 8, 8, 1, 1)  # R16G16_SFLOAT


def test_dds_and_image_templates(tmp_path, sky):
    assert run(sky, "-o", tmp_path / "s.dds", "--size", 8, "--float", "-q").exit_code == 0
    header = dds.read_dds_header(tmp_path / "s.dds")
    assert (header["dxgi_format"], header["size"], header["level_count"]) == (2, 8, 2)
    template = tmp_path / "s_{face}_{mip}.exr"
    assert run(sky, "-o", template, "--size", 8, "-q").exit_code == 0
    written = sorted(p.name for p in tmp_path.glob("s_*_*.exr"))
    assert len(written) == 12 and "s_nz_1.exr" in written
    chain = dds.read_dds(tmp_path / "s.dds")
    face = images.read_image(tmp_path / "s_py_1.exr").pixels
    np.testing.assert_allclose(face, chain[1][2][..., :3], rtol=2e-3)


def test_the_python_api_is_the_command(tmp_path, sky):
    report = envtool.ibl(sky, tmp_path / "a.ktx2", size=8, quality="draft")
    result = run(sky, "-o", tmp_path / "b.ktx2", "--size", 8, "--quality", "draft", "--json")
    printed = json.loads(result.stdout)
    expected = report.as_dict()
    for d in (printed, expected):
        d.pop("seconds")
        d.pop("outputs")
    assert printed == expected
    assert (tmp_path / "a.ktx2").read_bytes() == (tmp_path / "b.ktx2").read_bytes()


def test_cube_sources_faces_and_ktx2(tmp_path, sky):
    run(sky, "-o", tmp_path / "a.ktx2", "--size", 16, "-q")
    level0 = ktx2.read_ktx2(tmp_path / "a.ktx2")[0]
    # a KTX2 cube (the skybox from convert) is a source too, here resampled to 8
    assert run(tmp_path / "a.ktx2", "-o", tmp_path / "b.ktx2", "--size", 8, "-q").exit_code == 0
    smaller = ktx2.read_ktx2(tmp_path / "b.ktx2")[0]
    assert smaller.shape == (6, 8, 8, 4)
    np.testing.assert_allclose(smaller[0, 0, 0, :3], level0[0, :2, :2, :3].mean((0, 1)), rtol=0.01)


def _one_line_error(result, code):
    assert result.exit_code == code, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("envtool: error:"), result.stderr
    return lines[0]


def test_bad_input_is_one_line_and_writes_nothing(tmp_path, sky):
    out = tmp_path / "o.ktx2"
    line = _one_line_error(run(sky, "-o", out, "--size", 100), 2)
    assert "power of two" in line
    line = _one_line_error(run(sky, "-o", out, "--size", 4096), 2)  # refused before allocating
    assert "GiB" in line
    line = _one_line_error(run(sky, "-o", tmp_path / "o.png"), 2)
    assert "o.png" in line and ".ktx2" in line
    _one_line_error(run(sky, "-o", out, "--brdf-lut", tmp_path / "lut.jpg"), 2)
    _one_line_error(run(sky, "-o", tmp_path / "x_{face}.exr", "--size", 8), 2)  # no {mip}
    bad = _latlong(16)
    bad[3, 4, 1] = np.nan
    bad[5, 6] = np.inf
    images.write_image(tmp_path / "nan.exr", bad, float_type="float")
    line = _one_line_error(run(tmp_path / "nan.exr", "-o", out, "--size", 8), 1)
    assert "NaN or infinite" in line and "nan.exr" in line
    assert not out.exists() and not list(tmp_path.glob(".*tmp*"))
    fixed = run(tmp_path / "nan.exr", "-o", out, "--size", 8, "--fix-nonfinite", "--json")
    assert fixed.exit_code == 0 and json.loads(fixed.stdout)["nonfinite_fixed"] == 4
    line = _one_line_error(run(sky, "-o", sky.with_suffix(".ktx2"), "--irradiance", sky), 2)
    assert "input" in line


def test_an_ldr_source_is_a_warning(tmp_path):
    images.write_image(tmp_path / "ldr.png", np.clip(_latlong(16) / 4, 0, 1))
    result = run(tmp_path / "ldr.png", "-o", tmp_path / "o.ktx2", "--size", 8)
    assert result.exit_code == 0
    assert "warning" in result.stderr and "clipped highlights" in result.stderr
    assert (tmp_path / "o.ktx2").exists()
