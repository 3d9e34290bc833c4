"""Running per-asset tasks: serially, in local processes, or on a Dask cluster.

A task is small and self-contained (for ``check``: a
:class:`envtool.io.discovery.CheckTask`, i.e. a path and a few settings); the
function that runs it reads the file itself, wherever it runs, and returns a
small result. So what crosses a process or network boundary is a path out and
a report back, never pixels: on a cluster the files must be on storage every
worker sees under the same path (an NFS/SMB share, a mounted bucket).

Results come back in the order of the tasks whatever order they finish in, so
a report is the same byte for byte however it was computed. Given a ``cost``
per task, the costliest start first; small tasks are sent in chunks of up to 8
(at least eight chunks per worker), so that one round trip carries several
assets.

Executors
---------
``"local"`` with ``jobs=1``
    In this process, one task after another.
``"local"`` with ``jobs=N``
    This process and a ``concurrent.futures.ProcessPoolExecutor`` of ``N - 1``
    processes: the pool takes the tasks from the front (the costliest), this
    process from the back, so ``N`` processes work and none waits. Where this
    process has one thread (the command-line tool), it imports the task's
    modules and forks the pool from itself: the workers start at once, with
    everything it has. Otherwise (a caller with threads, whose locks a fork
    could carry locked into a child) they are forked from a fork server that
    has imported the task's modules once (:func:`start_workers` starts it
    early), and nothing of the caller's state leaks into them. Windows, without
    either, spawns them.
``"dask"``
    ``distributed.Client(scheduler)`` on a running scheduler
    (``tcp://host:8786``), or, without an address, a ``LocalCluster`` of
    ``jobs`` single-threaded worker processes on 127.0.0.1. Needs the optional
    extra ``dask[distributed]``.
"""

from __future__ import annotations

import glob
import os
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from envtool.errors import ParameterError

__all__ = [
    "EXECUTORS",
    "run_tasks",
    "start_workers",
    "Progress",
    "dask_available",
    "worker_count",
    "expand_inputs",
    "output_for",
    "batch_outputs",
]


def expand_inputs(inputs: Sequence[str]) -> list[str]:
    """Inputs with globs expanded (sorted); a pattern that matches nothing is an error."""
    paths = []
    for item in inputs:
        if any(ch in item for ch in "*?[") and not os.path.exists(item):
            matches = sorted(glob.glob(item, recursive=True))
            if not matches:
                raise ParameterError(f"{item}: the pattern matches no file")
            paths.extend(matches)
        else:
            paths.append(item)
    return paths


def output_for(template: str, input: str) -> str:
    """``template`` with ``{stem}`` and ``{ext}`` filled in from ``input``.

    ``{stem}`` is the input's name without its extension (``sky`` for
    ``hdri/sky.hdr``, ``cube`` for ``{face}.exr``); ``{ext}`` its extension
    without the dot (``hdr``; for a folder of faces, the faces' extension).
    ``{face}`` is left for the writer of a cube.
    """
    name = os.path.basename(os.path.normpath(input.replace("{face}", "")))
    stem, ext = os.path.splitext(name)
    stem = stem.rstrip("_") or "cube"
    if os.path.isdir(input):
        stem, ext = name or "cube", _folder_extension(input)
    elif "{face}" in input:
        ext = os.path.splitext(input)[1]
    return template.replace("{stem}", stem).replace("{ext}", ext.lstrip("."))


def _folder_extension(folder: str) -> str:
    """The extension of the first image file in ``folder`` (a folder of cube faces)."""
    from envtool.io.formats import READ_EXTENSIONS

    try:
        names = sorted(os.listdir(folder))
    except OSError:
        return ""
    for name in names:
        ext = os.path.splitext(name)[1]
        if ext.lower() in READ_EXTENSIONS:
            return ext
    return ""


def batch_outputs(inputs: list[str], template: str) -> list[tuple[str, str]]:
    """``(input, output)`` pairs of a batch; the template must hold ``{stem}``."""
    if "{stem}" not in template:
        raise ParameterError(
            f"-o {template}: with several inputs the output needs {{stem}} "
            "(the input's name), e.g. -o 'out/{stem}_{face}.exr'"
        )
    pairs = [(path, output_for(template, path)) for path in inputs]
    outputs = [out for _, out in pairs]
    if len(set(outputs)) != len(outputs):
        raise ParameterError(
            f"-o {template}: two inputs have the same name; their outputs would collide"
        )
    return pairs


def worker_count(jobs: int, tasks: int) -> int:
    """Local worker processes for ``jobs`` asked and ``tasks`` to run.

    Never more than the tasks, nor than the CPU cores this process may use
    (``os.sched_getaffinity`` where the OS has it): ``--jobs 1000`` on two cores
    starts two processes, not a thousand.
    """
    try:
        cores = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - macOS, Windows
        cores = os.cpu_count() or 1
    return max(1, min(jobs, tasks, cores))


EXECUTORS = ("local", "dask")


def start_workers(jobs: int, *, executor: str = "local", scheduler: str | None = None, preload=()):
    """Start the local workers' fork server now (:func:`envtool.local_workers.start_workers`)."""
    from envtool.local_workers import start_workers as start

    start(jobs, executor=executor, scheduler=scheduler, preload=preload)


def dask_available() -> bool:
    """True when ``distributed`` can be imported."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


class Progress:
    """A one-line progress bar on a stream (stderr), drawn only on a terminal.

    Parameters
    ----------
    total : int
    stream : file, optional
        Default ``sys.stderr``.
    enabled : bool, optional
        Default: whether ``stream`` is a terminal.
    delay : float, optional
        Seconds before the bar is first drawn (default 0): a job that
        finishes sooner shows nothing.
    """

    def __init__(
        self,
        total: int,
        *,
        stream=None,
        enabled: bool | None = None,
        label="check",
        delay: float = 0.0,
    ):
        self.total = total
        self.done = 0
        self.stream = stream if stream is not None else sys.stderr
        if enabled is None:
            isatty = getattr(self.stream, "isatty", None)
            enabled = bool(isatty and isatty())
        self.enabled = enabled and total > 0
        self.label = label
        self.start = time.perf_counter()
        self.delay = delay
        self.drawn = False
        self._last = 0.0

    def advance(self, n: int = 1) -> None:
        self.done += n
        if not self.enabled:
            return
        now = time.perf_counter()
        if now - self.start < self.delay:
            return
        if self.done < self.total and now - self._last < 0.1:
            return
        self.drawn = True
        self._last = now
        width = 30
        filled = int(width * self.done / self.total)
        rate = self.done / max(now - self.start, 1e-9)
        self.stream.write(
            f"\r{self.label} [{'#' * filled}{'.' * (width - filled)}] "
            f"{self.done}/{self.total} {rate:.1f}/s"
        )
        self.stream.flush()

    def close(self) -> None:
        if self.enabled and self.drawn:
            self.stream.write("\n")
            self.stream.flush()


def run_tasks(
    func: Callable[[Any], Any],
    tasks: Sequence[Any],
    *,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    progress: Progress | None = None,
    cost: Callable[[Any], float] | None = None,
    preload: Sequence[str] = (),
) -> list:
    """``[func(t) for t in tasks]``, run serially, in processes or on Dask.

    Parameters
    ----------
    func : callable
        A module-level function (it is pickled by reference).
    tasks : sequence
        Picklable, small arguments (paths, not arrays).
    jobs : int
        Processes working on the tasks, this one included (>= 1), or workers
        of the local Dask cluster.
    executor : {"local", "dask"}
    scheduler : str, optional
        Address of a running Dask scheduler (implies ``executor="dask"``).
    progress : Progress, optional
        Advanced once per finished task.
    cost : callable, optional
        An estimate of a task's work (bytes to read, say): the costliest tasks
        start first and alone, so that no worker is left with a big one at the
        end (Graham's longest-processing-time-first rule). The results keep the
        order of ``tasks`` whatever the order of work.
    preload : sequence of str
        Modules imported before the local workers are forked (by this process,
        or by their fork server), besides ``func``'s own, so that each worker
        starts without importing them again.

    Returns
    -------
    list
        The results in the order of ``tasks``.

    Raises
    ------
    ParameterError
        ``jobs < 1``, an unknown executor, Dask asked for but not installed,
        or a scheduler that cannot be reached.
    WorkerError
        A local worker process died (killed, out of memory, a crash in a
        native library); the message names the tasks it left unfinished.

    References
    ----------
    Graham, R. L. (1969). Bounds on multiprocessing timing anomalies. *SIAM
    Journal on Applied Mathematics* 17(2), 416-429.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ParameterError(f"--jobs must be a whole number >= 1; got {jobs!r}")
    if scheduler:
        executor = "dask"
    if executor not in EXECUTORS:
        raise ParameterError(f"unknown executor {executor!r}; use one of {', '.join(EXECUTORS)}")
    tasks = list(tasks)
    if executor == "dask":
        return _run_dask(func, tasks, jobs, scheduler, progress, cost)
    workers = worker_count(jobs, len(tasks))
    if workers == 1:
        out: list = [None] * len(tasks)
        for i in [i for chunk in _plan(tasks, 1, cost) for i in chunk]:
            out[i] = func(tasks[i])
            if progress:
                progress.advance()
        return out
    from envtool.local_workers import run_processes

    return run_processes(func, tasks, workers, progress, cost, preload)


def _apply_chunk(func, chunk):
    # One round trip for several small tasks.
    return [func(t) for t in chunk]


def _chunks(order: list[int], workers: int, costs: list[float] | None) -> list[list[int]]:
    """``order`` cut into consecutive chunks, one round trip each.

    At most 8 tasks, and at least eight chunks per worker where there are that
    many tasks; with costs, a chunk also ends before it would exceed a
    sixteenth of a worker's share, so the costly tasks (first in ``order``)
    travel alone and the cheap ones together.
    The lanes of :func:`envtool.local_workers.run_processes` finish at most
    one chunk apart, so the chunks are small: on 64 small assets on 2 cores the
    lanes ended 0.01-0.02 s apart instead of 0.03-0.06 s with half as many.
    """
    cap = max(1, min(8, len(order) // (8 * workers)))
    budget = sum(costs) / (16 * workers) if costs else 0.0
    chunks: list[list[int]] = []
    current: list[int] = []
    weight = 0.0
    for i in order:
        extra = costs[i] if costs else 0.0
        if current and (len(current) == cap or (budget and weight + extra > budget)):
            chunks.append(current)
            current, weight = [], 0.0
        current.append(i)
        weight += extra
    if current:
        chunks.append(current)
    return chunks


def _plan(tasks, workers: int, cost) -> list[list[int]]:
    # the chunks of task indices, costliest first (stable: equal costs keep their order)
    if cost is None:
        return _chunks(list(range(len(tasks))), workers, None)
    costs = [float(cost(t)) for t in tasks]
    order = sorted(range(len(tasks)), key=lambda i: -costs[i])
    return _chunks(order, workers, costs)


def _run_dask(func, tasks, jobs, scheduler, progress, cost):
    if not dask_available():
        raise ParameterError(
            "the Dask executor needs the optional dependency: pip install 'envtool[dask]' "
            "(dask[distributed])"
        )
    import contextlib

    from distributed import Client, LocalCluster, as_completed

    with contextlib.ExitStack() as stack:
        if scheduler:
            try:
                client = stack.enter_context(Client(scheduler, timeout="10s"))
            except (OSError, TimeoutError, ValueError) as exc:
                # ValueError: not an address at all ("missing port number")
                raise ParameterError(
                    f"--scheduler {scheduler}: cannot reach the Dask scheduler ({exc}); "
                    "give its address as tcp://host:8786"
                ) from None
        else:
            cluster = stack.enter_context(
                LocalCluster(
                    n_workers=worker_count(jobs, len(tasks)),
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                )
            )
            client = stack.enter_context(Client(cluster))
        workers = max(1, len(client.scheduler_info().get("workers", {})) or jobs)
        chunks = _plan(tasks, workers, cost)
        # pure=False: a task is re-run if asked twice (the files may have changed)
        futures = client.map(
            _apply_chunk,
            [func] * len(chunks),
            [[tasks[i] for i in idx] for idx in chunks],
            pure=False,
        )
        index = {f.key: idx for f, idx in zip(futures, chunks, strict=True)}
        results: list = [None] * len(tasks)
        for fut in as_completed(futures):
            idx = index[fut.key]
            for i, r in zip(idx, fut.result(), strict=True):
                results[i] = r
            if progress:
                progress.advance(len(idx))
        return results
