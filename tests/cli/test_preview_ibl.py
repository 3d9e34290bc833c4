"""``envtool preview ibl``: the split sum is exact where it must be, and a broken table shows."""

from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from envtool.cli.main import cli
from envtool.core import conventions as C
from envtool.io import images
from envtool.pipelines.ibl import ibl


def run(*args):
    return CliRunner().invoke(cli, ["preview", "ibl", *map(str, args)], catch_exceptions=False)


def _write_latlong(path, f, h=32):
    d = C.latlong_directions(h, 2 * h)
    images.write_image(
        path, f(d[..., 0], d[..., 1], d[..., 2]).astype(np.float32), float_type="float"
    )


def test_a_constant_environment_is_reproduced_exactly(tmp_path):
    _write_latlong(tmp_path / "grey.exr", lambda x, y, z: np.full(x.shape + (3,), 0.5))
    ibl(tmp_path / "grey.exr", tmp_path / "g.ktx2", size=16, brdf_lut=tmp_path / "lut.exr",
        brdf_lut_size=32, irradiance=tmp_path / "irr.ktx2")  # fmt: skip
    result = run(tmp_path / "g.ktx2", "--irradiance", tmp_path / "irr.ktx2", "--brdf-lut",
                 tmp_path / "lut.exr", "--diameter", 24, "-o", tmp_path / "sheet.png",
                 "--json")  # fmt: skip
    assert result.exit_code == 0, result.output
    report = json.loads(result.stdout)
    assert len(report["spheres"]) == 10
    # with constant light the split sum is no approximation: only the tables' resolution
    # differs (r = 1 reads the table's last row centre, r = 63/64, as a GPU clamps)
    assert all(s["psnr"] > 35 and s["flip_mean"] < 0.08 for s in report["spheres"])
    assert sum(s["flip_mean"] < 0.01 for s in report["spheres"]) >= 8
    sheet = images.read_image(tmp_path / "sheet.png").pixels
    assert sheet.shape[0] > 6 * 24 and sheet.shape[1] > 5 * 24


def test_a_swapped_brdf_table_is_caught_by_the_gate(tmp_path):
    _write_latlong(
        tmp_path / "sky.exr", lambda x, y, z: np.stack([2 + x, 1.5 + y, 1 + 0.5 * z], -1)
    )
    ibl(tmp_path / "sky.exr", tmp_path / "s.ktx2", size=16, brdf_lut=tmp_path / "lut.exr",
        brdf_lut_size=32)  # fmt: skip
    good = run(tmp_path / "s.ktx2", "--brdf-lut", tmp_path / "lut.exr", "--diameter", 24,
               "-o", tmp_path / "good.png", "--json")  # fmt: skip
    lut = images.read_image(tmp_path / "lut.exr", colorspace="data").pixels
    images.write_image(tmp_path / "swapped.exr", lut[..., [1, 0, 2]], colorspace="data")
    bad = run(tmp_path / "s.ktx2", "--brdf-lut", tmp_path / "swapped.exr", "--diameter", 24,
              "-o", tmp_path / "bad.png", "--json", "--max-flip", 0.1)  # fmt: skip
    good_worst = max(s["flip_mean"] for s in json.loads(good.stdout)["spheres"])
    bad_report = json.loads(bad.stdout)
    bad_worst = max(s["flip_mean"] for s in bad_report["spheres"])
    assert good_worst < 0.1 < bad_worst
    assert bad.exit_code == 1 and bad_report["passed"] is False
    assert "max-flip" in bad.stderr


def test_bad_options(tmp_path):
    result = run(tmp_path / "none.ktx2", "-o", tmp_path / "x.png")
    assert result.exit_code == 1 and "envtool: error:" in result.stderr
    result = run(tmp_path / "none.ktx2", "-o", tmp_path / "x.png", "--max-flip", "nan")
    assert result.exit_code == 2
