"""``envtool check`` over many assets: table, --json, --junit, --jobs, Dask, config, exits."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from _make import grid, normal_map, per_vertex_tangents, smooth_cube, smooth_latlong
from _paths import ASSETS as _ASSETS_ROOT
from click.testing import CliRunner

from envtool.cli.main import cli
from envtool.io.cubes import write_cube
from envtool.io.images import write_image
from envtool.io.meshes import write_gltf

ASSETS = _ASSETS_ROOT


def run(*args, cwd=None):
    return CliRunner().invoke(cli, ["check", *map(str, args)])


@pytest.fixture
def good(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no configuration file above tmp_path's own folder is used
    root = tmp_path / "good"
    (root / "sky").mkdir(parents=True)
    write_cube(root / "sky" / "{face}.exr", smooth_cube(8))
    write_image(root / "pano.exr", smooth_latlong(8))
    write_image(root / "rock_n.png", normal_map(), colorspace="data")
    p, n, uv, f = grid()
    write_gltf(root / "plane.gltf", p, n, uv, per_vertex_tangents(p, n, uv, f), f)
    (root / "LICENSE").write_text("CC0")
    return Path("good")


@pytest.fixture
def mixed(good):
    write_image(good / "rock_dx.png", normal_map("directx"), colorspace="data")
    (good / "tri.obj").write_text(
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"
    )
    return good


def test_all_pass(good):
    result = run(good)
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[0].split() == ["asset", "kind", "result", "note"]
    rows = {line.split()[0]: line.split()[1:3] for line in lines[1:-1]}
    assert rows == {
        "good/LICENSE": ["-", "skipped"],
        "good/pano.exr": ["latlong", "passed"],
        "good/plane.gltf": ["mesh", "passed"],
        "good/rock_n.png": ["normal", "passed"],
        "good/sky": ["cube", "passed"],
    }
    assert lines[-1].startswith("5 asset(s): 4 passed, 0 failed")
    assert result.stderr == ""


def test_failures_exit_1_with_rules_named(mixed):
    result = run(mixed)
    assert result.exit_code == 1
    assert "FAIL  normal.convention" in result.stdout
    assert "looks directx, expected opengl" in result.stdout
    assert "FAIL  mesh.tangent_present" in result.stdout
    err = result.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("envtool: check failed: 2 of 7 asset(s)")
    assert "rock_dx.png" in err[0] and "tri.obj" in err[0]


def test_json(mixed):
    result = run(mixed, "--json")
    assert result.exit_code == 1
    doc = json.loads(result.stdout)
    assert doc["passed"] is False and doc["summary"]["failed"] == 2
    by = {a["path"]: a for a in doc["assets"]}
    dx = {r["rule"]: r for r in by["good/rock_dx.png"]["rules"]}
    assert dx["normal.convention"]["passed"] is False and dx["normal.convention"]["figure"] > 1.25
    assert by["good/LICENSE"]["status"] == "skipped"


def test_junit(mixed, tmp_path):
    out = tmp_path / "report.xml"
    result = run(mixed, "--junit", out)
    assert result.exit_code == 1
    root = ET.parse(out).getroot()
    suite = root.find("testsuite")
    cases = suite.findall("testcase")
    assert int(suite.get("tests")) == len(cases)
    failed = {(c.get("classname"), c.get("name")) for c in cases if c.find("failure") is not None}
    assert failed == {
        ("good/rock_dx.png", "normal.convention"),
        ("good/tri.obj", "mesh.tangent_present"),
    }
    assert int(suite.get("failures")) == 2
    names = {c.get("name") for c in cases if c.get("classname") == "good/sky"}
    assert "cube.seams" in names and len(names) == 4
    skipped = [c for c in cases if c.find("skipped") is not None]
    assert [c.get("classname") for c in skipped] == ["good/LICENSE"]
    assert not list(tmp_path.glob(".report*"))  # no temporary file left


def test_jobs_and_dask_give_identical_output(mixed, tmp_path):
    serial = run(mixed, "--json", "--junit", tmp_path / "a.xml")
    parallel = run(mixed, "--json", "--jobs", "2", "--junit", tmp_path / "b.xml")
    assert serial.stdout == parallel.stdout
    assert (tmp_path / "a.xml").read_bytes() == (tmp_path / "b.xml").read_bytes()
    pytest.importorskip("distributed", reason="dask[distributed] not installed")
    dask = run(mixed, "--json", "--executor", "dask", "--jobs", "1")
    assert dask.exit_code == 1 and dask.stdout == serial.stdout


def test_config_changes_expectation(mixed):
    Path("envtool.toml").write_text(
        "[check]\nskip_rules = ['mesh.tangent_present']\n"
        "[[check.assets]]\npattern = '*_dx.png'\nnormal_convention = 'directx'\n"
    )
    result = run(mixed)
    assert result.exit_code == 0, result.output
    assert run(mixed, "--no-config").exit_code == 1
    result = run(mixed, "--normal-convention", "directx")
    assert result.exit_code == 1 and "rock_n.png" in result.stderr


def test_globs_and_several_paths(good):
    result = run("good/*.exr", "good/rock_n.png", "good/sky")
    assert result.exit_code == 0, result.output
    assert result.stdout.splitlines()[-1].startswith("3 asset(s): 3 passed")


def test_single_unreadable_file_is_one_error_line(tmp_path):
    bad = tmp_path / "n.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\nno")
    result = run(bad)
    assert result.exit_code == 1
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad) in lines[0] and "Traceback" not in result.output


def test_only_skipped_warns(tmp_path):
    (tmp_path / "README.md").write_text("x")
    result = run(tmp_path)
    assert result.exit_code == 0
    assert "no asset to check" in result.stderr


@pytest.mark.parametrize(
    "args, needle",
    [
        (["--jobs", "0"], "--jobs"),
        (["--jobs", "two"], "--jobs"),
        (["--executor", "ray"], "--executor"),
        (["--normal-convention", "metal"], "--normal-convention"),
        (["--config", "nowhere.toml"], "nowhere.toml"),
        (["--layout", "hcross", "good/pano.exr"], "one cube PATH"),
        (["--colorspace", "srgb", "good/pano.exr"], "--colorspace applies to one cube PATH"),
    ],
)
def test_usage_errors(good, args, needle):
    result = run(good, *args)
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0]


def test_bad_config_file_is_exit_2(good):
    Path("envtool.toml").write_text("[check]\nnormal_convention = 'up'\n")
    result = run(good)
    assert result.exit_code == 2 and "normal_convention" in result.stderr


def test_two_to_one_image_is_a_latlong(tmp_path):
    # (a single 2:1 image was a "no cube layout" error before check knew lat-long maps)
    path = tmp_path / "pano.exr"
    write_image(path, np.ones((16, 32, 3), np.float32))
    result = run(path)
    assert result.exit_code == 0 and "latlong" in result.stdout
    assert run(path, "--layout", "hcross").exit_code == 1


@pytest.mark.shared_assets
def test_real_assets():
    meshes = ASSETS / "meshes"
    if not meshes.exists():
        pytest.skip(f"test assets missing: {meshes}")
    result = run(
        meshes / "NormalTangentMirrorTest", meshes / "Suzanne_gltf", meshes / "spot", "--json"
    )
    doc = json.loads(result.stdout)
    status = {Path(a["path"]).name: a["status"] for a in doc["assets"]}
    assert status["NormalTangentMirrorTest.gltf"] == "passed"
    assert status["NormalTangentMirrorTest_Normal.png"] == "passed"
    assert status["Suzanne.gltf"] == "failed"
    assert status["spot_triangulated.obj"] == "failed"
    assert status["NormalTangentMirrorTest.bin"] == status["README.txt"] == "skipped"
    suzanne = next(a for a in doc["assets"] if a["path"].endswith("Suzanne.gltf"))
    failed = {r["rule"] for r in suzanne["rules"] if not r["passed"]}
    assert "mesh.tangent_orthogonal" in failed


def test_single_cube_has_the_one_schema_and_runs_the_other_rules(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cube = smooth_cube(12)
    cube[1, 0, 0, 0] = -0.5
    (tmp_path / "sky").mkdir()
    write_cube(tmp_path / "sky" / "{face}.exr", cube)
    result = run("sky", "--verbose")
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()
    assert lines[1].split()[:3] == ["sky", "cube", "passed"]
    seams = next(line for line in lines if "cube.seams" in line)
    assert seams.split()[0] == "ok" and "too small for a conclusive seam check" in seams
    assert any("cube.non_negative" in x and "1 negative sample(s), lowest -0.5" in x for x in lines)
    assert sum(1 for line in lines if "score" in line) == 12  # the per-edge table
    Path("envtool.toml").write_text("[check]\npower_of_two = true\n")
    result = run("sky", "--json")
    assert result.exit_code == 1
    doc = json.loads(result.stdout)
    assert set(doc) == {"passed", "summary", "assets"} and len(doc["assets"]) == 1
    asset = doc["assets"][0]
    assert set(asset) == {"path", "kind", "status", "message", "rules"}
    rules = {r["rule"]: r for r in asset["rules"]}
    assert doc["passed"] is False and rules["cube.power_of_two"]["figure"] == 12
    assert len(rules["cube.seams"]["details"]["edges"]) == 12
    assert "cube.power_of_two" in result.stderr
