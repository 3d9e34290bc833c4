"""Threads for the resamplers: numpy releases the GIL in its loops, so row
blocks and faces run in parallel on a thread pool without copying the source."""

from __future__ import annotations

import os
import queue
import threading

__all__ = ["worker_count", "sharing_threads", "run_parallel"]

#: the pool a worker thread of :func:`run_parallel` belongs to
_worker = threading.local()


def worker_count() -> int:
    """Threads used by the resamplers: the CPUs this process may run on, at most 8.

    ``ENVTOOL_THREADS=N`` caps them (the worker processes of a batch have 1: the
    processes are the parallelism).
    """
    try:
        available = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        available = os.cpu_count() or 1
    cap = os.environ.get("ENVTOOL_THREADS", "")
    if cap.isdigit() and int(cap) >= 1:
        available = min(available, int(cap))
    return max(1, min(8, available))


def sharing_threads() -> int:
    """Threads working on the caller's :func:`run_parallel` tasks right now.

    Inside a task: the workers that have started taking tasks (one while the
    others wait, see ``extra_workers_wait``); outside: :func:`worker_count`.
    """
    pool = getattr(_worker, "pool", None)
    return worker_count() if pool is None else pool.working


class _Pool:
    def __init__(self):
        self.working = 0


def run_parallel(func, tasks, progress=None, *, extra_workers_wait=None, max_workers=None) -> None:
    """Run ``func(*task)`` for every task on a thread pool (numpy releases the GIL).

    Tasks write disjoint parts of a preallocated output, so the result does not
    depend on the number of threads or the order in which they finish. The
    workers take the tasks in the order given; after a task raises, no new
    task starts, and the error is raised here once the running ones end.

    ``extra_workers_wait``: called by every worker but the first before it
    takes a task. A source decoded on a thread of its own passes a wait for
    the decoding to end: while the decoder holds a core, one worker holds the
    other, and the rest join it once the decoder is done (on two cores, a
    third busy thread slowed the decoder the lookups wait for).
    ``max_workers``: at most this many workers (default: :func:`worker_count`).
    """
    workers = min(worker_count(), len(tasks), max_workers or len(tasks))
    pool = _Pool()
    if workers <= 1:
        pool.working = 1
        outer, _worker.pool = getattr(_worker, "pool", None), pool
        try:
            for done, task in enumerate(tasks, 1):
                func(*task)
                if progress is not None:
                    progress(done / len(tasks))
        finally:
            _worker.pool = outer
        return
    pending = iter(tasks)
    taking = threading.Lock()
    finished: queue.SimpleQueue = queue.SimpleQueue()  # None per task done, or the error
    stop = threading.Event()

    def work(first: bool) -> None:
        _worker.pool = pool
        try:
            if not first and extra_workers_wait is not None:
                extra_workers_wait()
            with taking:
                pool.working += 1
            while not stop.is_set():
                with taking:
                    task = next(pending, None)
                if task is None:
                    return
                func(*task)
                finished.put(None)
        except BaseException as exc:  # noqa: BLE001 - raised again in the calling thread
            stop.set()
            finished.put(exc)

    threads = [
        threading.Thread(target=work, args=(k == 0,), name=f"envtool-worker-{k}")
        for k in range(workers)
    ]
    for thread in threads:
        thread.start()
    error = None
    try:
        for done in range(1, len(tasks) + 1):
            outcome = finished.get()
            if outcome is not None:
                error = outcome
                break
            if progress is not None:
                progress(done / len(tasks))
    except BaseException as exc:  # an interrupt, or the progress callback
        error = exc
    finally:
        stop.set()
        for thread in threads:
            thread.join()
    if error is not None:
        raise error
