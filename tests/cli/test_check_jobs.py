"""``envtool check --jobs N``: one report whatever the jobs and the work order; dead workers."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from _make import grid, normal_map, per_vertex_tangents, smooth_cube, smooth_latlong
from _paths import ROOT
from click.testing import CliRunner

from envtool import batch
from envtool.cli.main import cli
from envtool.io.cubes import write_cube
from envtool.io.images import write_image
from envtool.io.meshes import write_gltf


def run(*args):
    return CliRunner().invoke(cli, ["check", "--no-config", *map(str, args)])


@pytest.fixture(scope="module")
def every_kind(tmp_path_factory) -> Path:
    """Every asset kind, passing and failing, broken files and skipped files: 26 assets."""
    root = tmp_path_factory.mktemp("kinds")
    p, n, uv, f = grid(16)
    for i in range(4):
        write_image(root / f"a_pano{i}.exr", smooth_latlong(256 - 32 * i) * (i + 1))
        write_image(root / f"rock{i}_n.png", normal_map(n=256, seed=i), colorspace="data")
        write_image(
            root / f"dx{i}_n.png", normal_map("directx", n=64, seed=i), colorspace="data"
        )  # fails normal.convention
        write_cube(root / f"sky{i}_{{face}}.exr", smooth_cube(32 + 8 * i))
        write_gltf(root / f"mesh{i}.gltf", p, n, uv, per_vertex_tangents(p, n, uv, f), f)
    write_cube(root / "gap_{face}.exr", smooth_cube(16))
    (root / "gap_nz.exr").unlink()  # a cube with a face missing
    obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\nf 1/1 2/2 3/3\n"
    (root / "tri.obj").write_text(obj)  # fails mesh.tangent_present
    (root / "z_broken.png").write_bytes(b"\x89PNG\r\n\x1a\n" + b"\0" * 40)  # error: unreadable
    (root / "z_cut.exr").write_bytes((root / "a_pano0.exr").read_bytes()[:600])  # truncated
    (root / "LICENSE").write_text("CC0")  # skipped
    (root / "notes.txt").write_text("x")  # skipped
    return root


def test_same_report_for_one_and_two_jobs(every_kind):
    serial = run(every_kind, "--json", "--jobs", "1")
    parallel = run(every_kind, "--json", "--jobs", "2")
    assert serial.exit_code == parallel.exit_code == 1
    assert parallel.stdout == serial.stdout  # byte for byte: order and content
    doc = json.loads(serial.stdout)
    status = {Path(a["path"]).name: a["status"] for a in doc["assets"]}
    assert {s for s in status.values()} == {"passed", "failed", "error", "skipped"}
    assert status["z_broken.png"] == status["z_cut.exr"] == "error"
    assert status["gap_{face}.exr"] == status["tri.obj"] == status["dx0_n.png"] == "failed"
    assert run(every_kind, "--jobs", "2").stdout == run(every_kind, "--jobs", "1").stdout


def test_biggest_first_does_not_reorder_the_report(every_kind):
    from envtool.io.discovery import find_assets
    from envtool.pipelines.check import _cost

    tasks = find_assets([every_kind])
    by_size = sorted(tasks, key=lambda t: -_cost(t))
    assert by_size[0].display != tasks[0].display  # the work order is not the path order
    doc = json.loads(run(every_kind, "--json", "--jobs", "2").stdout)
    assert [a["path"] for a in doc["assets"]] == [t.display for t in tasks]  # path order


def test_dask_gives_the_same_report(every_kind):
    pytest.importorskip("distributed", reason="dask[distributed] not installed")
    dask = run(every_kind, "--json", "--executor", "dask", "--jobs", "2")
    assert dask.stdout == run(every_kind, "--json", "--jobs", "1").stdout


def _children(pid: int) -> list[int]:
    try:
        return [int(c) for c in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except OSError:
        return []


@pytest.mark.skipif(
    not Path(f"/proc/{os.getpid()}/task/{os.getpid()}/children").exists(),
    reason="needs Linux /proc/PID/task/TID/children",
)
def test_a_killed_worker_is_one_line_and_exit_1(tmp_path):
    root = tmp_path / "maps"
    root.mkdir()
    write_image(root / "rock00_n.png", normal_map(n=512), colorspace="data")
    for i in range(1, 40):  # about 2 s for one process: the workers are up long before
        (root / f"rock{i:02d}_n.png").write_bytes((root / "rock00_n.png").read_bytes())
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen(
        [sys.executable, "-m", "envtool", "check", "--no-config", "--jobs", "2", str(root)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        env=env,
        text=True,
    )
    killed = []
    deadline = time.monotonic() + 30
    while not killed and proc.poll() is None and time.monotonic() < deadline:
        # the command has one thread when it forks its workers: they are its children
        for worker in _children(proc.pid):
            os.kill(worker, signal.SIGKILL)
            killed.append(worker)
        time.sleep(0.01)
    out, err = proc.communicate(timeout=60)
    assert killed, "no worker process was seen"
    assert proc.returncode == 1
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith("envtool: error: a worker process died")
    assert "--jobs 1" in lines[0]
    # killed while it checked: the maps it had are named; killed first: none were sent
    assert "while it had " in lines[0] and "rock" in lines[0] or "as it started" in lines[0]
    assert out == ""  # no partial report


def test_no_worker_for_jobs_1_or_one_asset(monkeypatch, every_kind):
    started = []
    monkeypatch.setattr(
        "envtool.local_workers.run_processes", lambda *a, **k: started.append(a) or []
    )
    assert run(every_kind / "a_pano0.exr", "--jobs", "2").exit_code == 0
    assert run(every_kind / "rock0_n.png", every_kind / "rock1_n.png", "--jobs", "1").exit_code == 0
    assert started == []
    assert batch.worker_count(2, 1) == 1
