"""Threads for the resamplers: numpy releases the GIL in its loops, so row
blocks and faces run in parallel on a thread pool without copying the source."""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor, as_completed

__all__ = ["worker_count", "run_parallel"]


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


def run_parallel(func, tasks, progress=None) -> None:
    """Run ``func(*task)`` for every task on a thread pool (numpy releases the GIL).

    Tasks write disjoint parts of a preallocated output, so the result does not
    depend on the number of threads or the order in which they finish.
    """
    workers = worker_count()
    done = 0
    if workers == 1 or len(tasks) == 1:
        for task in tasks:
            func(*task)
            done += 1
            if progress is not None:
                progress(done / len(tasks))
        return
    with ThreadPoolExecutor(max_workers=workers) as pool:
        for future in as_completed([pool.submit(func, *task) for task in tasks]):
            future.result()
            done += 1
            if progress is not None:
                progress(done / len(tasks))
