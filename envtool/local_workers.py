"""Local worker processes of :func:`envtool.batch.run_tasks`: a fork, a pool, a share.

``run_tasks(jobs=N)`` runs ``N`` processes that all work: the calling one and a
``concurrent.futures.ProcessPoolExecutor`` of ``N - 1``. Where the calling
process has one thread (the command-line tool, and most scripts that have not
imported numpy yet), the pool is forked from it once it has imported the
task's modules: each worker starts with everything the caller has, at once.
Otherwise the workers are forked from a fork server
(:mod:`multiprocessing.forkserver`) that has imported numpy, OpenImageIO and
the task's modules once (:mod:`envtool._forkserver` first).
"""

from __future__ import annotations

import os
from collections.abc import Sequence

from envtool.batch import _apply_chunk, _plan, worker_count
from envtool.errors import WorkerError

__all__ = ["start_workers", "run_processes"]


def start_workers(
    jobs: int, *, executor: str = "local", scheduler: str | None = None, preload=()
) -> None:
    """Start the fork server of local workers now, while the caller finds its tasks.

    Its start (a fresh interpreter importing ``preload``, a few tenths of a
    second) then overlaps the caller's own work instead of delaying the first
    task. Does nothing where :func:`envtool.batch.run_tasks` would start no local
    process, or where it would fork the workers from the caller (the caller has
    one thread: :func:`_can_fork_directly`).
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 2:
        return
    if scheduler or executor != "local" or worker_count(jobs, jobs) == 1:
        return
    if _can_fork_directly():
        return  # the pool is forked from this process when the tasks are known
    context = _context(preload)
    if context.get_start_method() == "forkserver":
        from multiprocessing import forkserver

        forkserver.ensure_running()


def _context(preload: Sequence[str]):
    """The start method of local workers for a caller with threads: a fork server.

    Forked from a server that has already imported numpy, OpenImageIO and the
    task's modules, a worker starts in milliseconds; spawned, it imports them
    again (a few tenths of a second each). The server is a fresh interpreter,
    so nothing of the caller's state leaks in: not its threads, unlike a plain
    ``fork`` of a caller whose OpenImageIO or BLAS thread pools may hold locks
    that would stay locked in the child. It is started once per process and
    reused. Elsewhere (Windows): spawn.
    """
    import multiprocessing

    if "forkserver" not in multiprocessing.get_all_start_methods():  # pragma: no cover
        return multiprocessing.get_context("spawn")
    from multiprocessing import forkserver

    context = multiprocessing.get_context("forkserver")
    if forkserver._forkserver._forkserver_pid is None:  # not started: it takes a preload
        modules = ["envtool._forkserver", "envtool.batch", "envtool.io.atomic", __name__, *preload]
        context.set_forkserver_preload(list(dict.fromkeys(modules)))
    return context


def _can_fork_directly() -> bool:
    """Whether the workers may be forked from this process itself.

    A fork copies the caller's memory, so a worker starts in a millisecond with
    every module the caller has imported, and neither a fork server nor its
    resource tracker (two more interpreters, 0.15-0.2 s of CPU beside the
    command's start) is needed. That is safe while the process has one thread:
    no other thread can hold a lock (OpenImageIO's, OpenBLAS's, malloc's) that
    would stay locked in the child. Linux tells the threads, native ones
    included, in ``/proc/self/task``; elsewhere, and once a fork server is
    running (it is reused), the answer is no.
    """
    import multiprocessing

    if "fork" not in multiprocessing.get_all_start_methods():  # pragma: no cover
        return False
    from multiprocessing import forkserver

    if forkserver._forkserver._forkserver_pid is not None:
        return False
    try:
        return len(os.listdir("/proc/self/task")) == 1
    except OSError:  # pragma: no cover - not Linux
        return False


def _forked_worker_init():
    # a worker forked from the caller: the one-thread settings envtool._forkserver
    # gives a fork server's workers (a user's own kept; numpy, if the caller has
    # imported it, has no BLAS thread: the caller had one thread), then the rest
    from envtool._blas import one_thread_per_worker

    one_thread_per_worker()
    _worker_init()


def _worker_init():
    # One thread per worker process: the processes are the parallelism, and
    # OpenImageIO's own thread pool (one thread per core by default) would
    # oversubscribe the cores N times over. SIGTERM and SIGHUP (a CI runner
    # stopping the job's process group) remove a worker's unfinished temporary
    # files before it dies, as they do for the command's own process.
    from envtool.io.atomic import install_signal_cleanup

    install_signal_cleanup()
    try:
        import OpenImageIO

        OpenImageIO.attribute("threads", 1)
    except ImportError:  # pragma: no cover - OpenImageIO is a dependency
        pass


def _oiio_threads(count: int | None) -> int | None:
    # set OpenImageIO's thread count; the previous one (None: no OpenImageIO)
    if count is None:
        return None
    try:
        import OpenImageIO
    except ImportError:  # pragma: no cover - OpenImageIO is a dependency
        return None
    previous = OpenImageIO.get_int_attribute("threads")
    OpenImageIO.attribute("threads", count)
    return previous


def run_processes(func, tasks, workers, progress, cost, preload):
    """``workers - 1`` pool processes and this one, sharing one queue of chunks.

    Where this process has one thread, it imports ``func``'s module and
    ``preload`` and forks the pool now, before it starts a thread of its own.
    A feeder thread starts the pool otherwise (which waits for the fork server
    to have imported its modules) and, once a pool process is up, keeps each with a
    chunk running and one queued, taken from the front: the costliest. This
    thread meanwhile works through the queue from the back, the cheapest
    first, so it starts at once and never waits while there is work; the two
    ends meet in the middle.
    """
    import threading
    from collections import deque

    chunks = _plan(tasks, workers, cost)
    module = getattr(func, "__module__", None)
    modules = [*([module] if module else []), *preload]
    from concurrent.futures import ProcessPoolExecutor

    forked_pool = None
    if _can_fork_directly():
        import importlib
        import multiprocessing

        for name in modules:
            importlib.import_module(name)
        forked_pool = ProcessPoolExecutor(
            max_workers=workers - 1,
            mp_context=multiprocessing.get_context("fork"),
            initializer=_forked_worker_init,
        )
        forked_pool.submit(os.getpid)  # the processes are forked here, on this thread
        context = None
    else:
        context = _context(modules)
    queue = deque(range(len(chunks)))
    results: list = [None] * len(tasks)
    lock = threading.Lock()
    stop = threading.Event()
    failure: list[BaseException] = []
    in_pool: set[int] = set()

    def collect(k, values):
        for i, r in zip(chunks[k], values, strict=True):
            results[i] = r
        if progress:
            with lock:
                progress.advance(len(chunks[k]))

    def feed():
        from concurrent.futures import FIRST_COMPLETED, wait

        try:
            with forked_pool or ProcessPoolExecutor(
                max_workers=workers - 1, mp_context=context, initializer=_worker_init
            ) as pool:
                # no chunk is committed to the pool before a process of it is up:
                # until then this thread takes them all
                pool.submit(os.getpid).result()
                running: dict = {}
                while True:
                    # two chunks per process (one running, one queued: no idle round
                    # trip), one near the end, where a queued chunk could no longer
                    # be taken back by the calling thread
                    while not stop.is_set() and len(running) < (workers - 1) * (
                        2 if len(queue) > 2 * workers else 1
                    ):
                        with lock:
                            if not queue:
                                break
                            k = queue.popleft()
                            in_pool.add(k)
                        fut = pool.submit(_apply_chunk, func, [tasks[i] for i in chunks[k]])
                        running[fut] = k
                    if not running:
                        return
                    done, _ = wait(running, return_when=FIRST_COMPLETED)
                    for fut in done:
                        k = running.pop(fut)
                        collect(k, fut.result())
                        in_pool.discard(k)
        except BaseException as exc:  # noqa: BLE001 - handed to the calling thread
            failure.append(exc)
            stop.set()

    feeder = threading.Thread(target=feed, name="envtool-batch-feeder", daemon=True)
    feeder.start()
    # like a worker: one decoding thread, one resampler thread (the processes
    # are the parallelism; their threads would take the other processes' cores)
    threads = _oiio_threads(1)
    envtool_threads = os.environ.get("ENVTOOL_THREADS")
    os.environ["ENVTOOL_THREADS"] = "1"
    try:
        while not stop.is_set():
            with lock:
                if not queue:
                    break
                k = queue.pop()
            collect(k, _apply_chunk(func, [tasks[i] for i in chunks[k]]))
    except BaseException:
        stop.set()
        raise
    finally:
        _oiio_threads(threads)
        if envtool_threads is None:
            os.environ.pop("ENVTOOL_THREADS", None)
        else:
            os.environ["ENVTOOL_THREADS"] = envtool_threads
        feeder.join()
    if failure:
        from concurrent.futures.process import BrokenProcessPool

        if isinstance(failure[0], BrokenProcessPool):
            lost = [tasks[i] for k in sorted(in_pool) for i in chunks[k]]
            left = sum(len(chunks[k]) for k in queue)
            raise WorkerError(_died_message(lost, left))
        raise failure[0]
    return results


def _died_message(lost, left: int) -> str:
    shown = [getattr(t, "display", None) or str(t) for t in lost[:3]]
    where = f" while it had {', '.join(shown)}" if shown else " as it started"
    if len(lost) > 3:
        where += f" and {len(lost) - 3} more"
    rest = f" ({left} more not done)" if left else ""
    return (
        "a worker process died (killed, out of memory, or a crash in a native library)"
        f"{where}{rest}; run with --jobs 1 to see which input and why"
    )
