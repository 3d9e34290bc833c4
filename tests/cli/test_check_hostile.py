"""``envtool check`` under hostile input and faults (issue 16): one line, no loss, bounded."""

from __future__ import annotations

import errno
import os
from pathlib import Path

import numpy as np
import pytest
from _make import smooth_cube, smooth_latlong
from click.testing import CliRunner

from envtool.cli.main import cli
from envtool.io.cubes import write_cube
from envtool.io.images import write_image


def run(*args):
    return CliRunner().invoke(cli, ["check", *map(str, args)])


def one_line(result) -> str:
    assert "Traceback" not in result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1, result.stderr
    return lines[0]


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    root = Path("assets")
    (root / "sky").mkdir(parents=True)
    write_cube(root / "sky" / "{face}.exr", smooth_cube(8))
    write_image(root / "pano.exr", smooth_latlong(8))
    return root


def snapshot(root: Path) -> dict:
    return {p: p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


@pytest.mark.parametrize("target", ["pano.exr", "sky/px.exr"])
def test_junit_onto_a_checked_asset_is_refused(folder, target):
    before = snapshot(folder)
    result = run(folder, "--junit", folder / target)
    assert result.exit_code == 2
    assert "would destroy the input" in one_line(result)
    assert snapshot(folder) == before


def test_a_previous_report_in_the_checked_folder_is_replaced(folder):
    assert run(folder, "--junit", folder / "report.xml").exit_code == 0
    assert "report.xml" not in (folder / "report.xml").read_text()
    result = run(folder, "--junit", folder / "report.xml")  # found as a (skipped) file now
    assert result.exit_code == 0, result.output
    assert 'classname="assets/report.xml" name="kind"' in (folder / "report.xml").read_text()
    (folder / "notes.xml").write_text("<notes/>")
    assert run(folder, "--junit", folder / "notes.xml").exit_code == 2


def test_junit_through_a_hard_link_is_refused(folder):
    os.link(folder / "pano.exr", "report.xml")
    result = run(folder, "--junit", "report.xml")
    assert result.exit_code == 2 and "would destroy the input" in one_line(result)


def test_junit_on_a_full_disk_is_one_line_and_keeps_the_old_report(folder, monkeypatch):
    Path("report.xml").write_text("previous")

    def full(fd):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(os, "fsync", full)
    result = run(folder, "--junit", "report.xml")
    assert result.exit_code == 1
    line = one_line(result)
    assert "report.xml" in line and "No space left on device" in line
    assert Path("report.xml").read_text() == "previous"
    assert [p.name for p in Path().iterdir() if p.name.startswith(".")] == []


@pytest.mark.parametrize(
    "text, needle",
    [
        ("assets = 5\n", "assets must be a list of tables"),
        ('[thresholds]\n"cube.seams" = 0\n', "cube.seams must be a finite number > 0; got 0"),
        ('[thresholds]\n"normal.length" = -1\n', "normal.length must be a finite number >= 0"),
        ('[thresholds]\n"cube.seams" = "high"\n', "cube.seams must be a finite number"),
        ("check = 5\n", "must be a table"),
        ("sizes = [0]\n", "sizes must be positive integers"),
        ("[[assets]]\nkind = 'cube'\n", 'needs a pattern = "..."'),
        ("exclude = 'build'\n", "exclude must be a list"),
    ],
)
def test_bad_configuration_values_name_the_file(folder, text, needle):
    Path("envtool.toml").write_text(text)
    result = run(folder)
    assert result.exit_code == 2, result.output
    line = one_line(result)
    assert "envtool.toml" in line and needle in line


def test_a_threshold_of_zero_for_a_fraction_is_accepted_and_applied(folder):
    Path("envtool.toml").write_text('[thresholds]\n"cube.non_negative" = 0\n')
    assert run(folder).exit_code == 0


def test_scheduler_that_is_no_address(folder):
    pytest.importorskip("distributed")
    result = run(folder, "--scheduler", "notanaddress")
    assert result.exit_code == 2
    assert "--scheduler notanaddress" in one_line(result)


def test_unlistable_subfolder_is_an_error_row_not_a_traceback(folder, monkeypatch):
    locked = folder / "locked"
    locked.mkdir()
    write_image(locked / "x.exr", smooth_latlong(8))
    real_scandir = os.scandir

    def scandir(path="."):
        if os.path.abspath(path) == os.path.abspath(locked):
            raise PermissionError(errno.EACCES, "Permission denied", str(path))
        return real_scandir(path)

    if os.geteuid() == 0:  # root reads a chmod-000 folder: make the OS refuse as it would
        monkeypatch.setattr(os, "scandir", scandir)
    else:
        locked.chmod(0)
    try:
        result = run(folder, "--json")
    finally:
        locked.chmod(0o755)
    assert result.exit_code == 1
    assert "cannot list the folder (Permission denied)" in one_line(result)
    assert '"status": "passed"' in result.stdout  # the rest was checked


def test_jobs_1000_starts_no_more_workers_than_cores(folder, monkeypatch):
    from envtool import batch

    seen = []
    real = batch.worker_count

    def counting(jobs, tasks):
        seen.append(real(jobs, tasks))
        return seen[-1]

    monkeypatch.setattr(batch, "worker_count", counting)
    result = run(folder, "--jobs", "1000", "--json")
    assert result.exit_code == 0, result.output
    assert seen and max(seen) <= min(len(os.sched_getaffinity(0)), 2)


@pytest.mark.parametrize(
    "text",
    [
        "{not json",
        "[1, 2]",
        '{"asset": {"version": "2.0"}, "scenes": [{"nodes": [5]}], "scene": 3}',
        '{"asset": {"version": "2.0"}, '
        '"buffers": [{"uri": "data:application/gltf-buffer;base64,@@"}]}',
    ],
)
def test_broken_gltf_is_one_line(tmp_path, text):
    path = tmp_path / "broken.gltf"
    path.write_text(text)
    result = run(path)
    assert result.exit_code in (0, 1)  # an empty scene has nothing to check
    if result.exit_code == 1:
        assert "broken.gltf" in one_line(result)
    else:
        assert "Traceback" not in result.output


def test_corrupt_and_truncated_images_are_error_rows(tmp_path):
    write_image(tmp_path / "pano.exr", smooth_latlong(8))
    data = (tmp_path / "pano.exr").read_bytes()
    (tmp_path / "half.exr").write_bytes(data[: len(data) // 2])
    (tmp_path / "garbage.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(256)))
    (tmp_path / "empty.jpg").write_bytes(b"")
    result = run(tmp_path, "--json")
    assert result.exit_code == 1
    assert "3 of 4 asset(s)" in one_line(result)
    assert result.stdout.count('"status": "error"') == 3


def test_inputs_are_never_changed(folder):
    before = snapshot(folder)
    run(folder, "--json", "--junit", "r.xml", "--jobs", "2")
    assert snapshot(folder) == before and Path("r.xml").stat().st_size > 0


def test_a_file_name_that_is_not_utf8(tmp_path):
    write_image(tmp_path / "pano.exr", smooth_latlong(8))
    try:
        os.rename(tmp_path / "pano.exr", os.fsencode(tmp_path) + b"/\xff\xfe.exr")
    except (OSError, ValueError):
        pytest.skip("the file system refuses names that are not UTF-8")
    result = run(tmp_path, "--json")
    assert result.exit_code == 1
    assert "not valid UTF-8" in one_line(result)


def _triangle_gltf(path: Path, *, normal_mapped: bool) -> None:
    import base64
    import json
    import struct

    data = struct.pack("<9f", 0, 0, 0, 1, 0, 0, 0, 1, 0) + struct.pack("<6f", 0, 0, 1, 0, 0, 1)
    doc = {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "buffers": [
            {
                "byteLength": len(data),
                "uri": "data:application/octet-stream;base64," + base64.b64encode(data).decode(),
            }
        ],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": 36},
            {"buffer": 0, "byteOffset": 36, "byteLength": 24},
        ],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": 3,
                "type": "VEC3",
                "min": [0, 0, 0],
                "max": [1, 1, 0],
            },
            {"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC2"},
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0, "TEXCOORD_0": 1}}]}],
    }
    if normal_mapped:
        write_image(path.parent / "n.png", np.full((4, 4, 3), 0.5, np.float32))
        doc["images"] = [{"uri": "n.png"}]
        doc["textures"] = [{"source": 0}]
        doc["materials"] = [{"normalTexture": {"index": 0}}]
        doc["meshes"][0]["primitives"][0]["material"] = 0
    path.write_text(json.dumps(doc))


def test_tangent_asked_for_only_where_a_normal_map_reads_it(tmp_path):
    _triangle_gltf(tmp_path / "plain.gltf", normal_mapped=False)
    _triangle_gltf(tmp_path / "mapped.gltf", normal_mapped=True)
    result = run(tmp_path, "--json")
    assert result.exit_code == 1, result.output
    import json

    status = {Path(a["path"]).name: a for a in json.loads(result.stdout)["assets"]}
    assert status["plain.gltf"]["status"] == "skipped"
    assert "no material uses a normal map" in status["plain.gltf"]["message"]
    mapped = status["mapped.gltf"]
    assert mapped["status"] == "failed" and mapped["rules"][0]["rule"] == "mesh.tangent_present"
