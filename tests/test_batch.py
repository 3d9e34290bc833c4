"""Batch runs: serial, local processes and Dask give the same results in task order."""

from __future__ import annotations

import io
import os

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


def sleep_and_report(x):
    import os
    import time

    time.sleep(0.03)
    return x, os.getpid()


def die_in_a_worker(x):
    import os
    import signal
    import time

    parent, value = x
    if os.getpid() != parent:
        os.kill(os.getpid(), signal.SIGKILL)
    time.sleep(0.03)
    return value


def test_costliest_first_keeps_the_task_order_and_every_process_works():
    import os

    tasks = list(range(60))
    cost = [(7 * t) % 11 for t in tasks]  # a shuffle of sizes, ties included
    out = batch.run_tasks(sleep_and_report, tasks, jobs=2, cost=lambda t: cost[t])
    assert [x for x, _ in out] == tasks
    pids = {pid for _, pid in out}
    # this process took a share, and the pool the rest
    assert os.getpid() in pids and len(pids) == 2


def test_one_job_runs_costliest_first_and_keeps_the_task_order():
    ran = []
    out = batch.run_tasks(lambda t: ran.append(t) or -t, [3, 9, 1, 9, 5], cost=float)
    assert out == [-3, -9, -1, -9, -5]
    assert ran == [9, 9, 5, 3, 1]


def test_plan_sends_costly_tasks_first_and_alone():
    costs = [1, 50, 1, 1, 30, 1, 1, 1, 1, 1, 1, 1, 0, 0, 1, 1, 1, 1, 1, 1]
    chunks = batch._plan(costs, 2, float)
    flat = [i for c in chunks for i in c]
    assert sorted(flat) == list(range(len(costs)))  # each task once
    assert chunks[0] == [1] and chunks[1] == [4]  # the two big ones, alone, first
    assert [costs[i] for i in flat] == sorted(costs, reverse=True)
    assert max(len(c) for c in chunks) <= 8
    # without costs: the given order, in equal chunks, eight per worker at least
    assert batch._plan(list(range(40)), 2, None)[:2] == [[0, 1], [2, 3]]
    assert len(batch._plan(list(range(400)), 2, None)) == 50  # at most 8 tasks a chunk


def test_a_worker_that_dies_is_one_error_naming_the_tasks():
    import os

    from envtool.errors import WorkerError

    tasks = [(os.getpid(), i) for i in range(80)]  # 2.4 s alone: the pool gets some
    with pytest.raises(WorkerError) as info:
        batch.run_tasks(die_in_a_worker, tasks, jobs=2)
    text = str(info.value)
    assert "\n" not in text and "a worker process died" in text and "--jobs 1" in text
    assert "while it had (" in text  # names the tasks it had


def threads_after_blas(n):
    import time

    import numpy as np

    time.sleep(0.03)  # 1.2 s for 40 alone: the pool gets some
    a = np.ones((n, n))
    a @ a  # OpenBLAS starts its thread pool here unless asked for one thread
    from envtool.core._shared.parallel import worker_count

    return (len(os.listdir("/proc/self/task")), worker_count()), os.getpid()


def threads_and_parent(n):
    threads, pid = threads_after_blas(n)
    return threads, pid, os.getppid()


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="needs Linux /proc")
def test_the_fork_server_is_single_threaded_and_so_are_its_workers():
    import json
    import subprocess
    import sys
    import textwrap

    from _paths import ROOT, TESTS

    # a fresh process: this one's fork server was started by an earlier test;
    # with a second thread, which a fork could leave holding a lock
    code = textwrap.dedent(
        f"""
        import json, os, sys, threading
        sys.path.insert(0, {str(TESTS)!r})
        from multiprocessing import forkserver
        from envtool import batch
        from test_batch import threads_after_blas
        done = threading.Event()
        threading.Thread(target=done.wait, daemon=True).start()
        batch.start_workers(2, preload=("numpy", "OpenImageIO"))
        out = batch.run_tasks(threads_after_blas, [400] * 40, jobs=2)
        pid = forkserver._forkserver._forkserver_pid
        print(json.dumps({{
            "numpy": "numpy" in open(f"/proc/{{pid}}/maps").read(),
            "server": len(os.listdir(f"/proc/{{pid}}/task")),
            "workers": sorted({{n for n, worker in out if worker != os.getpid()}}),
        }}))
        """
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    seen = json.loads(done.stdout)
    assert seen["numpy"]  # the server preloaded numpy ...
    assert seen["server"] == 1  # ... and holds one thread: safe to fork
    # the workers' BLAS and envtool's resampler pools have one thread (envtool._forkserver)
    assert seen["workers"] == [[1, 1]]  # threads after a matmul, resampler threads


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="needs Linux /proc")
def test_a_single_threaded_caller_forks_its_workers_itself():
    import json
    import subprocess
    import sys
    import textwrap

    from _paths import ROOT, TESTS

    # the command line's case: one thread, the task's modules imported before the
    # fork; no fork server, no resource tracker: the workers are its children
    code = textwrap.dedent(
        f"""
        import json, os, sys
        sys.path.insert(0, {str(TESTS)!r})
        from multiprocessing import forkserver
        from envtool import batch
        from test_batch import threads_and_parent
        batch.start_workers(2, preload=("OpenImageIO",))
        assert forkserver._forkserver._forkserver_pid is None  # nothing started early
        out = batch.run_tasks(threads_and_parent, [400] * 40, jobs=2, preload=("colorsys",))
        me = os.getpid()
        print(json.dumps({{
            "server": forkserver._forkserver._forkserver_pid,
            "preloaded": "colorsys" in sys.modules,
            "workers": sorted({{n for n, worker, _ in out if worker != me}}),
            "parents": sorted({{parent for _, worker, parent in out if worker != me}}),
            "me": me,
        }}))
        """
    )
    # (numpy is imported with one BLAS thread, as the command line asks for)
    env = dict(os.environ, PYTHONPATH=str(ROOT), OPENBLAS_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    seen = json.loads(done.stdout)
    assert seen["server"] is None
    assert seen["preloaded"]  # the preload was imported here, before the fork
    assert seen["workers"] == [[1, 1]]  # one BLAS thread after a matmul, one resampler
    assert seen["parents"] == [seen["me"]]  # forked from the caller itself


PROBE = """
import atexit, os

class _Teardown:
    # what __del__ needs is bound now: the teardown clears module globals first
    def __init__(self):
        self.path, self.line, self.open = os.environ["PROBE_FILE"], f"teardown {os.getpid()}", open

    def __del__(self):
        with self.open(self.path, "a") as f:
            f.write(self.line + "\\n")

kept = _Teardown()

def _handler():
    with open(os.environ["PROBE_FILE"], "a") as f:
        f.write(f"handler {os.getpid()}\\n")

atexit.register(_handler)
"""


def test_the_fork_server_runs_its_exit_handlers_and_skips_the_teardown(tmp_path):
    import subprocess
    import sys
    import textwrap

    from _paths import ROOT

    (tmp_path / "teardown_probe.py").write_text(PROBE)
    probe = tmp_path / "probe.txt"
    code = textwrap.dedent(
        """
        import threading
        from multiprocessing import forkserver
        from envtool import batch
        done = threading.Event()  # a second thread: the workers come from a fork server
        threading.Thread(target=done.wait, daemon=True).start()
        out = batch.run_tasks(abs, [-1] * 8, jobs=2, preload=("teardown_probe",))
        assert out == [1] * 8
        print(forkserver._forkserver._forkserver_pid)
        """
    )
    # (on PYTHONPATH: Python 3.11's fork server does not take its parent's sys.path)
    path = os.pathsep.join((str(ROOT), str(tmp_path)))
    env = dict(os.environ, PYTHONPATH=path, PROBE_FILE=str(probe))
    # run() returns once stdout closes: the fork server holds it until it has exited
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    server = done.stdout.split()[-1]
    assert probe.read_text().split("\n")[:-1] == [f"handler {server}"]


def write_for_a_long_time(path):
    import time

    from envtool.io.atomic import atomic_path

    with atomic_path(path) as tmp:
        with open(tmp, "wb") as f:
            f.write(b"partial")
        time.sleep(60)


def test_sigterm_to_the_job_removes_every_process_temporary_files(tmp_path):
    import signal
    import subprocess
    import sys
    import textwrap
    import time

    from _paths import ROOT, TESTS

    outputs = [str(tmp_path / "a.bin"), str(tmp_path / "b.bin")]
    code = textwrap.dedent(
        f"""
        import sys
        sys.path.insert(0, {str(TESTS)!r})
        from envtool import batch
        from envtool.io.atomic import install_signal_cleanup
        from test_batch import write_for_a_long_time
        install_signal_cleanup()
        batch.run_tasks(write_for_a_long_time, {outputs!r}, jobs=2)
        """
    )
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    proc = subprocess.Popen([sys.executable, "-c", code], env=env, start_new_session=True)
    deadline = time.monotonic() + 30
    while len(os.listdir(tmp_path)) < 2 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert sorted(n[:6] for n in os.listdir(tmp_path)) == [".a.tmp", ".b.tmp"]  # both writing
    os.killpg(proc.pid, signal.SIGTERM)  # what a CI runner does to a job it stops
    assert proc.wait(timeout=20) == -signal.SIGTERM
    deadline = time.monotonic() + 10
    while os.listdir(tmp_path) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert os.listdir(tmp_path) == []  # no temporary file, no partial output
