"""glibc's allocator asked to keep freed memory for reuse, in envtool's own processes.

glibc's ``malloc`` maps a block above its mmap threshold (128 KiB at first,
raised to the size of a freed mapped block, at most 32 MiB) on its own, and
gives the top of the heap back to the kernel once more than twice that is
free there; the next temporary of the same size is then faulted in again, one
4 KiB page at a time. envtool's commands allocate and free such temporaries in
every row block and for every asset, and page faults are dear on a virtual
machine. Here the mmap threshold is fixed at its 32 MiB maximum, up to 32 MiB
of freed heap is kept, and there is one arena per core (glibc gives each
thread that meets a locked arena a new one, up to eight per core, each keeping
its own freed memory; envtool's few threads allocate large blocks rarely).
Blocks of 32 MiB and more are still mapped on their own and returned when
freed (numpy asks for transparent huge pages for its arrays of 4 MiB and more,
which the kernel grants where THP is enabled, as in this VM's ``madvise``
mode: they fault in 2 MiB at a time).

Measured on the project's 2-core VM (2026-12-16, medians of 3, glibc's
defaults -> these): ``check`` of 64 small assets 155,000 -> 21,000 page faults,
1.74 -> 1.35 s; ``bake-normals`` of a 4096 x 4096 16-bit PNG 117,000 -> 34,000,
1.25 -> 0.93 s; cmft's workload 45,000 -> 25,000 faults. ``ibl``, ``preview
normals`` and ``check`` of ESO's 6000 x 3000 JPEG take the same time either
way. The price is memory held for reuse: ``convert`` of that JPEG (area
filter) peaks at 443 MiB instead of 382 MiB, the area filter's freed working
arrays staying in the heap; a fixed 8 MiB threshold avoided that but mapped
the 8-32 MiB blocks of the IBL, preview and check code afresh every time. With
the default arenas the decoder thread of a streamed Radiance read kept an
arena of its own: cmft's workload peaked at 310 MB, 299 MB with one per core.

Applied by the command-line tool (:mod:`envtool.cli.main`) and the fork server
of its batch workers (:mod:`envtool._forkserver`), never on ``import envtool``:
a program using the Python API keeps its own allocator settings. A user's
``MALLOC_MMAP_THRESHOLD_``, ``MALLOC_TRIM_THRESHOLD_``, ``MALLOC_ARENA_MAX`` or
``glibc.malloc`` tunable (``GLIBC_TUNABLES``) wins. Other C libraries (musl,
macOS, Windows) are left alone. See mallopt(3).
"""

from __future__ import annotations

import os
import sys

__all__ = ["MMAP_THRESHOLD", "TRIM_THRESHOLD", "keep_freed_memory"]

#: blocks below this come from the heap and are reused once freed (glibc's maximum)
MMAP_THRESHOLD = 32 << 20
#: freed memory at the top of the heap kept for reuse instead of returned
TRIM_THRESHOLD = 32 << 20

_M_TRIM_THRESHOLD = -1  # glibc's malloc.h
_M_MMAP_THRESHOLD = -3
_M_ARENA_MAX = -8
_USER_SETTINGS = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_", "MALLOC_ARENA_MAX")

_applied: bool | None = None


def keep_freed_memory() -> bool:
    """Set glibc's mmap and trim thresholds and arena count once per process; True if set.

    False, changing nothing, on another C library or when the user set any of
    these in the environment.
    """
    global _applied
    if _applied is not None:
        return _applied
    _applied = False
    user_set = any(name in os.environ for name in _USER_SETTINGS)
    if user_set or "glibc.malloc." in os.environ.get("GLIBC_TUNABLES", ""):
        return False
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL(None)  # the C library this process runs on
        if not hasattr(libc, "gnu_get_libc_version"):  # not glibc
            return False
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    # both or neither: setting either stops glibc moving both thresholds; the mmap
    # threshold is the one glibc can refuse (above its maximum), so it goes first
    if mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD):
        _applied = bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
        mallopt(_M_ARENA_MAX, len(os.sched_getaffinity(0)))  # one arena per core
    return _applied
