"""Flushing the standard streams before a process ends with :func:`os._exit`.

The command's process (:func:`envtool.cli.main.end_process`) and the fork
server of its batch workers (:mod:`envtool._forkserver`) both skip the
interpreter's teardown, which would otherwise flush ``sys.stdout`` and
``sys.stderr`` for them.
"""

from __future__ import annotations

import sys

__all__ = ["flush_standard_streams"]


def flush_standard_streams() -> bool:
    """Flush ``sys.stdout`` and ``sys.stderr``; False if one could not be (a closed pipe)."""
    flushed = True
    for stream in (sys.stdout, sys.stderr):
        try:
            if stream is not None:
                stream.flush()
        except (AttributeError, OSError, ValueError):
            flushed = False
    return flushed
