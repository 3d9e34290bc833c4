"""``envtool.core._shared.parallel``: every task once, the workers that wait for a
decoder, the threads a task sees, the first error."""

import os
import threading
import time

import pytest

from envtool.core._shared import parallel

two_cores = pytest.mark.skipif(
    len(os.sched_getaffinity(0)) < 2, reason="needs two CPUs for two workers"
)


def _recorder():
    seen = []
    lock = threading.Lock()

    def task(i):
        with lock:
            seen.append((i, threading.get_ident(), parallel.sharing_threads()))
        time.sleep(0.002)

    return task, seen


@pytest.mark.parametrize("threads", ["1", "2"])
def test_every_task_runs_once_in_order_taken_and_progress_ends_at_one(threads, monkeypatch):
    monkeypatch.setenv("ENVTOOL_THREADS", threads)
    task, seen = _recorder()
    fractions = []
    parallel.run_parallel(task, [(i,) for i in range(40)], fractions.append)
    assert sorted(i for i, _, _ in seen) == list(range(40))
    assert fractions == sorted(fractions) and fractions[-1] == 1.0 and len(fractions) == 40
    assert parallel.sharing_threads() == parallel.worker_count()  # outside the pool


@two_cores
def test_the_extra_workers_start_only_once_their_wait_returns(monkeypatch):
    monkeypatch.setenv("ENVTOOL_THREADS", "2")
    task, seen = _recorder()
    decoded = threading.Event()
    tasks = [(i,) for i in range(60)]

    def first_ten_then_decoded(i):
        task(i)
        if i == 9:
            decoded.set()

    parallel.run_parallel(first_ten_then_decoded, tasks, extra_workers_wait=decoded.wait)
    first = {ident for i, ident, _ in seen if i < 10}
    assert len(first) == 1  # one worker alone until the wait returned
    assert all(sharing == 1 for i, _, sharing in seen if i < 10)
    assert len({ident for _, ident, _ in seen}) == 2  # then the second joined it
    assert max(sharing for _, _, sharing in seen) == 2


@two_cores
def test_max_workers_one_keeps_every_task_on_one_thread(monkeypatch):
    monkeypatch.setenv("ENVTOOL_THREADS", "2")
    task, seen = _recorder()
    parallel.run_parallel(task, [(i,) for i in range(20)], max_workers=1)
    assert len({ident for _, ident, _ in seen}) == 1
    assert {sharing for _, _, sharing in seen} == {1}


@pytest.mark.parametrize("threads", ["1", "2"])
def test_the_first_error_is_raised_and_no_task_starts_after_it(threads, monkeypatch):
    monkeypatch.setenv("ENVTOOL_THREADS", threads)
    ran = []

    def task(i):
        ran.append(i)
        time.sleep(0.002)
        if i == 5:
            raise ValueError("task 5 failed")

    with pytest.raises(ValueError, match="task 5 failed"):
        parallel.run_parallel(task, [(i,) for i in range(100)])
    # the other worker ends the task it had taken (two or three, if the failing
    # one is descheduled before it raises); the old pool ran all 100
    assert 5 in ran and len(ran) <= 10
    assert not [t for t in threading.enumerate() if t.name.startswith("envtool-worker")]


@two_cores
def test_an_error_while_the_extra_workers_wait_still_ends_every_worker(monkeypatch):
    monkeypatch.setenv("ENVTOOL_THREADS", "2")
    decoded = threading.Event()

    def task(i):
        if i == 2:
            decoded.set()  # the decoder ends (here: at the failure)
            raise OSError("truncated")

    with pytest.raises(OSError, match="truncated"):
        parallel.run_parallel(task, [(i,) for i in range(10)], extra_workers_wait=decoded.wait)
    assert not [t for t in threading.enumerate() if t.name.startswith("envtool-worker")]
