"""Imported first in the fork server of :func:`envtool.batch.run_tasks`, before numpy.

The local workers of a batch are forked from one server process that has
imported the modules a task needs (numpy, OpenImageIO, envtool's readers and
rules), so each worker starts in milliseconds instead of importing them again.

A process should be single-threaded when it forks: a lock another thread holds
at that moment stays locked in the child forever. OpenBLAS (numpy's BLAS) stops
its threads before a fork (a ``pthread_atfork`` handler) and starts them again
in the child on its next call; GNU OpenMP does not, and a child that uses it
after such a fork can hang. So this module asks BLAS and OpenMP for one thread
before anything loads them (a user's own setting is kept): no pool to carry
across the fork, and one thread per worker, which is what a process pool wants
anyway (the processes are the parallelism; two workers with a BLAS thread per
core would oversubscribe the cores); ``ENVTOOL_THREADS`` does the same for
envtool's own thread pools (:mod:`envtool.core._shared.parallel`). OpenImageIO
starts no thread until it decodes, and the workers set its pool to one thread
(:func:`envtool.local_workers._worker_init`).

The server keeps freed memory for reuse as the command does
(:func:`envtool._allocator.keep_freed_memory`); its workers inherit that.

When the command ends, the server sees its pipe close and exits; it then
skips the interpreter's teardown (30-40 ms of freeing numpy's and
OpenImageIO's objects, while the command's output pipe, which it holds too,
stays open) once the other exit handlers have run, as the command does
(:func:`envtool.cli.main.end_process`).

Never imported by the command's own process, whose environment it would change.
"""

import atexit
import os

from envtool._allocator import keep_freed_memory
from envtool._blas import one_thread_per_worker
from envtool._streams import flush_standard_streams

one_thread_per_worker()
keep_freed_memory()

_SERVER = os.getpid()


def _end_without_teardown() -> None:
    # registered before the modules the server preloads after this one, so it
    # runs after their exit handlers; the workers forked from the server
    # inherit it, but they end with os._exit and never run exit handlers
    if os.getpid() != _SERVER:
        return
    flush_standard_streams()
    os._exit(0)


atexit.register(_end_without_teardown)
