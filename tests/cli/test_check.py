"""``envtool check`` on cube maps: exit codes, table, JSON, and every error path."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
from _paths import ASSETS as _ASSETS_ROOT
from click.testing import CliRunner

from envtool.cli.main import cli
from envtool.core import conventions as cv
from envtool.io.cubes import write_cube
from envtool.io.images import write_image

ASSETS = _ASSETS_ROOT


def run(*args):
    return CliRunner().invoke(cli, ["check", *map(str, args)])


def smooth_cube(n=64) -> np.ndarray:
    d = cv.face_directions(n, dtype=np.float64)
    x, y, z = d[..., 0], d[..., 1], d[..., 2]
    return np.stack(
        [
            np.exp(np.sin(2.1 * x + 0.7 * y) + 0.5 * z),
            np.exp(0.8 * np.cos(1.7 * z - 0.9 * x)),
            0.2 + np.exp(y + 0.3 * x),
        ],
        axis=-1,
    ).astype(np.float32)


@pytest.fixture
def good(tmp_path):
    (tmp_path / "good").mkdir()
    write_cube(tmp_path / "good" / "{face}.exr", smooth_cube())
    return tmp_path / "good"


@pytest.fixture
def rotated(tmp_path):
    cube = smooth_cube()
    cube[4] = np.rot90(cube[4])
    (tmp_path / "bad").mkdir()
    write_cube(tmp_path / "bad" / "{face}.exr", cube)
    return tmp_path / "bad"


def one_error_line(result) -> str:
    assert result.exception is None or isinstance(result.exception, SystemExit)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    assert "Traceback" not in result.output
    return lines[0]


def row(result, path) -> list[str]:
    """kind and result of ``path`` in the table."""
    for line in result.stdout.splitlines():
        if line.split()[:1] == [str(path)]:
            return line.split()[1:3]
    raise AssertionError(f"{path} not in {result.stdout}")


def test_passing_folder(good):
    result = run(good)
    assert result.exit_code == 0, result.output
    assert row(result, good) == ["cube", "passed"]
    assert "(faces, 64x64 faces" in result.stdout
    assert result.stderr == ""
    verbose = run(good, "--verbose").stdout.splitlines()
    edges = [line for line in verbose if "|" in line and "score" in line]
    assert len(edges) == 12 and all(line.endswith("ok") for line in edges)


def test_passing_template_and_layout_images(good, tmp_path):
    assert run(str(good / "{face}.exr")).exit_code == 0
    for layout in ("hcross", "vcross", "hstrip", "vstrip"):
        path = tmp_path / f"{layout}.exr"
        write_cube(path, smooth_cube(), layout=layout)
        result = run(path)
        assert result.exit_code == 0, result.output
        assert f"({layout}," in result.stdout and row(result, path) == ["cube", "passed"]
        assert run(path, "--layout", layout).exit_code == 0


def test_rotated_face_fails_with_exit_1(rotated):
    result = run(rotated)
    assert result.exit_code == 1
    assert row(result, rotated) == ["cube", "FAILED"]
    line = one_error_line(result)
    assert line.startswith(f"envtool: check failed: {rotated}: cube.seams:")
    # the diagnosis names the one face and the fault, not the four neighbours
    assert "likely +Z rotated 90° counter-clockwise" in line


def test_json_report(good, rotated):
    result = run(good, "--json")
    assert result.exit_code == 0
    doc = json.loads(result.stdout)
    assert set(doc) == {"passed", "summary", "assets"} and doc["passed"] is True
    assert doc["summary"] == {
        "passed": 1,
        "failed": 0,
        "error": 0,
        "skipped": 0,
        "warnings": 0,
        "assets": 1,
    }
    (asset,) = doc["assets"]
    assert asset["kind"] == "cube" and asset["status"] == "passed"
    seams = {r["rule"]: r for r in asset["rules"]}["cube.seams"]["details"]
    assert seams["size"] == 64 and len(seams["edges"]) == 12 and len(seams["corners"]) == 8
    assert {"name", "faces", "score", "passed", "cross", "inner"} <= set(seams["edges"][0])
    result = run(rotated, "--json")
    assert result.exit_code == 1
    doc = json.loads(result.stdout)  # stdout stays pure JSON when the check fails
    assert doc["passed"] is False and doc["assets"][0]["status"] == "failed"
    seams = {r["rule"]: r for r in doc["assets"][0]["rules"]}["cube.seams"]["details"]
    assert any(not e["passed"] and "+Z" in e["faces"] for e in seams["edges"])
    assert seams["suspect_faces"] == ["+Z"]
    assert seams["diagnosis"]["fault"] == "rotated 90° counter-clockwise"


def seam_details(path) -> dict:
    doc = json.loads(run(path, "--json").stdout)
    return {r["rule"]: r for r in doc["assets"][0]["rules"]}["cube.seams"]["details"]


def test_threshold_option(rotated, good):
    report = seam_details(rotated)
    edge, corner = report["max_edge_score"] * 1.01, report["max_corner_score"] * 1.01
    assert run(rotated, "--threshold", edge, "--corner-threshold", corner).exit_code == 0
    assert run(rotated, "--threshold", edge).exit_code == (0 if corner <= 4.0 else 1)
    assert run(good, "--threshold", "1e-6").exit_code == 1
    assert run(good, "--corner-threshold", "1e-6").exit_code == 1


@pytest.mark.shared_assets
def test_real_cube_passes():
    folder = ASSETS / "cubemaps" / "citrus_orchard_puresky_512"
    if not folder.exists():
        pytest.skip(f"test asset {folder} is missing")
    result = run(folder)
    assert result.exit_code == 0, result.output


# ------------------------------------------------------------------ errors


def test_missing_face(good):
    os.remove(good / "ny.exr")
    result = run(good)
    assert result.exit_code == 1
    line = one_error_line(result)
    assert str(good) in line and "lacks face(s) -Y (ny.exr)" in line
    assert row(result, good) == ["cube", "FAILED"]


def test_wrong_aspect(tmp_path):
    # a 2:1 image is a lat-long asset of its own; as a cube layout it has the wrong aspect
    path = tmp_path / "pano.exr"
    write_image(path, np.ones((16, 32, 3), np.float32))
    for layout, needle in (
        ("hcross", "hcross image must be 4:3"),
        ("vstrip", "vstrip image must be 1:6"),
    ):
        result = run(path, "--layout", layout)
        assert result.exit_code == 1
        line = one_error_line(result)
        assert str(path) in line and "32x16" in line and needle in line
    result = run(path, "--layout", "faces")
    assert result.exit_code == 1
    assert "six face files" in one_error_line(result)


def test_corrupt_file(tmp_path):
    path = tmp_path / "cross.png"
    path.write_bytes(b"\x89PNG\r\n\x1a\nthis is not a png")
    result = run(path)
    assert result.exit_code == 1
    assert str(path) in one_error_line(result)


def test_empty_file(tmp_path):
    path = tmp_path / "cross.exr"
    path.write_bytes(b"")
    result = run(path)
    assert result.exit_code == 1
    assert str(path) in one_error_line(result)


def test_corrupt_face_in_folder(good):
    (good / "pz.exr").write_bytes(b"v/1\x01 truncated")
    result = run(good)
    assert result.exit_code == 1
    assert "pz.exr" in one_error_line(result)


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--layout", "dice"], "unknown --layout value 'dice'"),
        (["--threshold", "0"], "--threshold"),
        (["--threshold", "abc"], "--threshold"),
        (["--threshold", "inf"], "--threshold"),
        (["--corner-threshold", "-2"], "--corner-threshold"),
        (["--colorspace", "rec2020"], "--colorspace"),
    ],
)
def test_usage_errors_exit_2(good, args, needle):
    result = run(good, *args)
    assert result.exit_code == 2
    assert needle in one_error_line(result)


def test_layout_contradicting_the_input_is_a_usage_error(good):
    result = run(good, "--layout", "hcross")
    assert result.exit_code == 2
    assert "single image" in one_error_line(result)


def test_no_such_path(tmp_path):
    result = run(tmp_path / "nothing")
    assert result.exit_code == 2
    assert "no such file or folder" in one_error_line(result)


def test_nan_faces_are_refused(tmp_path):
    cube = smooth_cube(8)
    cube[2, 1, 1] = np.nan
    write_cube(tmp_path / "{face}.exr", cube, float_type="float")
    result = run(tmp_path)
    assert result.exit_code == 1
    assert "3 NaN or infinite" in one_error_line(result)


def test_inputs_are_untouched(good):
    before = {p.name: p.read_bytes() for p in good.iterdir()}
    run(good, "--json")
    assert {p.name: p.read_bytes() for p in good.iterdir()} == before
