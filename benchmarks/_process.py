"""One whole process of a benchmark, timed with ``os.wait4``: wall, CPU, peak RSS.

The benchmark process becomes a child subreaper (Linux
``PR_SET_CHILD_SUBREAPER``) so that descendants the command does not wait for
itself (the fork server of ``--jobs N`` and its workers, the resource
tracker) are adopted and their CPU time reaches ``wait4`` here instead of
being lost with ``init``.
"""

from __future__ import annotations

import os
import subprocess
import time
from dataclasses import dataclass


def become_subreaper() -> None:
    """Adopt orphaned descendants (no-op where the call does not exist)."""
    import ctypes

    try:
        ctypes.CDLL(None, use_errno=True).prctl(36, 1, 0, 0, 0)  # PR_SET_CHILD_SUBREAPER
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass


@dataclass
class ProcessRun:
    wall: float  #: seconds
    rss: float  #: MiB, the largest process of the run
    own_cpu: float  #: user + system seconds of the command's own process (and what it waited for)
    cpu: float  #: user + system seconds of every process of the run
    returncode: int
    stderr: str


def run_process(command: list[str], env: dict | None = None) -> ProcessRun:
    """Run ``command`` to its end; its figures and those of the descendants adopted meanwhile."""
    start = time.perf_counter()
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
    stderr = process.stderr.read().decode(errors="replace")
    process.stderr.close()
    _, status, usage = os.wait4(process.pid, 0)
    wall = time.perf_counter() - start
    process.returncode = os.waitstatus_to_exitcode(status)
    own = usage.ru_utime + usage.ru_stime
    rss, cpu = usage.ru_maxrss, own
    while True:  # the adopted: the fork server (and the workers it waited for), ...
        try:
            _, _, more = os.wait4(-1, 0)
        except ChildProcessError:
            break
        rss = max(rss, more.ru_maxrss)
        cpu += more.ru_utime + more.ru_stime
    return ProcessRun(wall, rss / 1024, own, cpu, process.returncode, stderr)
