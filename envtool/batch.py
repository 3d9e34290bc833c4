"""Running per-asset tasks: serially, in local processes, or on a Dask cluster.

A task is small and self-contained (for ``check``: a
:class:`envtool.io.discovery.CheckTask`, i.e. a path and a few settings); the
function that runs it reads the file itself, wherever it runs, and returns a
small result. So what crosses a process or network boundary is a path out and
a report back, never pixels: on a cluster the files must be on storage every
worker sees under the same path (an NFS/SMB share, a mounted bucket).

Results come back in the order of the tasks whatever order they finish in, so
a report is the same byte for byte however it was computed. Small tasks are
sent in chunks of up to 8 (at least four chunks per worker), so that one round
trip carries several assets.

Executors
---------
``"local"`` with ``jobs=1``
    In this process, one task after another.
``"local"`` with ``jobs=N``
    ``concurrent.futures.ProcessPoolExecutor`` with ``N`` processes (spawned,
    so nothing of the parent's state leaks in).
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
) -> list:
    """``[func(t) for t in tasks]``, run serially, in processes or on Dask.

    Parameters
    ----------
    func : callable
        A module-level function (it is pickled by reference).
    tasks : sequence
        Picklable, small arguments (paths, not arrays).
    jobs : int
        Local processes, or workers of the local Dask cluster (>= 1).
    executor : {"local", "dask"}
    scheduler : str, optional
        Address of a running Dask scheduler (implies ``executor="dask"``).
    progress : Progress, optional
        Advanced once per finished task.

    Returns
    -------
    list
        The results in the order of ``tasks``.

    Raises
    ------
    ParameterError
        ``jobs < 1``, an unknown executor, Dask asked for but not installed,
        or a scheduler that cannot be reached.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ParameterError(f"--jobs must be a whole number >= 1; got {jobs!r}")
    if scheduler:
        executor = "dask"
    if executor not in EXECUTORS:
        raise ParameterError(f"unknown executor {executor!r}; use one of {', '.join(EXECUTORS)}")
    tasks = list(tasks)
    if executor == "dask":
        return _run_dask(func, tasks, jobs, scheduler, progress)
    if worker_count(jobs, len(tasks)) == 1:
        out = []
        for t in tasks:
            out.append(func(t))
            if progress:
                progress.advance()
        return out
    return _run_processes(func, tasks, jobs, progress)


def _apply_chunk(func, chunk):
    # One round trip for several small tasks.
    return [func(t) for t in chunk]


def _worker_init():
    # One thread per worker process: the processes are the parallelism, and
    # OpenImageIO's own thread pool (one thread per core by default) would
    # oversubscribe the cores N times over.
    try:
        import OpenImageIO

        OpenImageIO.attribute("threads", 1)
    except ImportError:  # pragma: no cover - OpenImageIO is a dependency
        pass


def _chunks(tasks, workers: int) -> list[list[int]]:
    # Indices of tasks in chunks of at most 8, at least 4 chunks per worker
    # (so a slow chunk cannot leave the other workers idle for long).
    size = max(1, min(8, len(tasks) // (4 * workers)))
    return [list(range(i, min(i + size, len(tasks)))) for i in range(0, len(tasks), size)]


def _run_processes(func, tasks, jobs, progress):
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor, as_completed

    context = multiprocessing.get_context("spawn")
    results: list = [None] * len(tasks)
    workers = worker_count(jobs, len(tasks))
    with ProcessPoolExecutor(
        max_workers=workers, mp_context=context, initializer=_worker_init
    ) as pool:
        futures = {
            pool.submit(_apply_chunk, func, [tasks[i] for i in idx]): idx
            for idx in _chunks(tasks, workers)
        }
        for fut in as_completed(futures):
            idx = futures[fut]
            for i, r in zip(idx, fut.result(), strict=True):
                results[i] = r
            if progress:
                progress.advance(len(idx))
    return results


def _run_dask(func, tasks, jobs, scheduler, progress):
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
        chunks = _chunks(tasks, workers)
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
