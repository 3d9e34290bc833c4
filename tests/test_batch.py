"""Batch runs: serial, local processes and Dask give the same results in task order."""

from __future__ import annotations

import io

import numpy as np
import pytest

from envtool import batch
from envtool.errors import ParameterError
from envtool.io import discovery
from envtool.io.images import write_image
from envtool.pipelines.check_assets import check_asset


def slow_square(x):
    import time

    time.sleep(0.02 * ((7 * x) % 3))  # finish out of order
    return x * x


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    from _make import normal_map, smooth_latlong

    root = tmp_path_factory.mktemp("batch")
    for i in range(4):
        write_image(
            root / f"n{i}.png",
            normal_map(seed=i, convention="opengl" if i % 2 else "directx"),
            colorspace="data",
        )
        write_image(root / f"pano{i}.exr", smooth_latlong(8) * (i + 1))
    (root / "notes.txt").write_text("x")
    return root


def test_serial_and_processes_keep_task_order():
    tasks = list(range(8))
    assert batch.run_tasks(slow_square, tasks) == [x * x for x in tasks]
    assert batch.run_tasks(slow_square, tasks, jobs=2) == [x * x for x in tasks]


def test_reports_identical_serial_and_processes(folder):
    tasks = discovery.find_assets([folder])
    serial = batch.run_tasks(check_asset, tasks)
    parallel = batch.run_tasks(check_asset, tasks, jobs=2)
    assert serial == parallel
    assert [r.status for r in serial].count("failed") == 2  # the DirectX maps
    assert [r.status for r in serial if r.path.endswith("notes.txt")] == ["skipped"]


def test_progress_only_on_a_terminal():
    quiet = io.StringIO()
    p = batch.Progress(3, stream=quiet)
    for _ in range(3):
        p.advance()
    p.close()
    assert quiet.getvalue() == ""

    class Tty(io.StringIO):
        def isatty(self):
            return True

    tty = Tty()
    p = batch.Progress(2, stream=tty)
    batch.run_tasks(slow_square, [1, 2], progress=p)
    p.close()
    assert "2/2" in tty.getvalue() and tty.getvalue().endswith("\n")


def test_bad_options():
    with pytest.raises(ParameterError, match="--jobs"):
        batch.run_tasks(slow_square, [1], jobs=0)
    with pytest.raises(ParameterError, match="executor"):
        batch.run_tasks(slow_square, [1], executor="ray")


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed", reason="dask[distributed] not installed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=None
    ) as c:
        yield c


def test_dask_cluster_gives_the_same_reports(folder, cluster):
    tasks = discovery.find_assets([folder])
    local = batch.run_tasks(check_asset, tasks)
    remote = batch.run_tasks(check_asset, tasks, scheduler=cluster.scheduler_address)
    assert remote == local
    assert batch.run_tasks(slow_square, list(range(6)), scheduler=cluster.scheduler_address) == [
        x * x for x in range(6)
    ]


def test_unreachable_scheduler_is_a_usage_error():
    pytest.importorskip("distributed", reason="dask[distributed] not installed")
    with pytest.raises(ParameterError, match="cannot reach"):
        batch.run_tasks(slow_square, [1], scheduler="tcp://127.0.0.1:9")


def test_tasks_are_small(folder):
    import pickle

    tasks = discovery.find_assets([folder])
    assert max(len(pickle.dumps(t)) for t in tasks) < 2000  # paths and settings, no pixels
    report = check_asset(tasks[0])
    assert len(pickle.dumps(report)) < 4000
    assert not any(isinstance(v, np.ndarray) for v in vars(report).values())


def test_worker_count_never_exceeds_inputs_or_cores():
    import os

    from envtool.batch import worker_count

    cores = len(os.sched_getaffinity(0))
    assert worker_count(1000, 5000) == cores
    assert worker_count(1000, 1) == 1
    assert worker_count(2, 1000) == min(2, cores)
