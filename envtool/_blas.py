"""numpy's BLAS on one thread in envtool's command-line processes, unless the user says otherwise.

numpy's OpenBLAS starts a thread per core when numpy is imported, and each of
them spins for about 0.1 s of CPU before it sleeps, at start-up and again after
every BLAS call. envtool makes no BLAS call worth a second thread (its array
work is element-wise numpy, OpenImageIO's threads and its own): the spinning
thread only takes CPU time from the decoder and resampler threads that share
the cores with it. So the command-line tool (:mod:`envtool.cli.main`) and the
fork server of its batch workers (:mod:`envtool._forkserver`) ask for one
thread before numpy is first imported; a user's own setting of these variables
wins, and a program using the Python API keeps its own.

Measured on the project's 2-core VM (2026-12-16, alternating fresh processes):
``python -c "import numpy"`` 0.20 -> 0.10 s of CPU; cmft's workload
(``convert`` 4096 x 2048 ``.hdr`` -> six 1024 faces) 0.62 -> 0.57 s and 1.07 ->
0.90 s of CPU (16 runs each); ``ibl`` of the sample 1.98 -> 1.62 s of CPU and
``preview ibl`` 5.8 -> 2.7 s, wall time the same or shorter. Figures with
dates: docs/performance.md, *One BLAS thread*.
"""

from __future__ import annotations

import os

__all__ = [
    "BLAS_THREAD_VARIABLES",
    "WORKER_THREAD_VARIABLES",
    "one_blas_thread",
    "one_thread_per_worker",
]

#: what OpenBLAS (numpy's wheels) and MKL (conda's numpy) read for their thread count
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
#: the same, GNU OpenMP's, and envtool's own pools' (:mod:`envtool.core._shared.parallel`)
WORKER_THREAD_VARIABLES = (*BLAS_THREAD_VARIABLES, "OMP_NUM_THREADS", "ENVTOOL_THREADS")


def one_blas_thread() -> None:
    """Ask BLAS for one thread, where the user has not said; effective before numpy's import."""
    for name in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(name, "1")


def one_thread_per_worker() -> None:
    """Ask BLAS, OpenMP and envtool's pools for one thread each, where the user has not said.

    For a batch's worker processes (forked from a fork server or from the
    command): the processes are the parallelism.
    """
    for name in WORKER_THREAD_VARIABLES:
        os.environ.setdefault(name, "1")
