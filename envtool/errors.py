"""The one error hierarchy of envtool.

Nothing here imports click: the core, the I/O layer and the pipelines raise these,
and the CLI turns them into one line on stderr and an exit code (see
``envtool.cli.main``). Any other exception escaping to the CLI is a bug and keeps
its traceback.

They are also the built-in exceptions a Python caller expects: a
:class:`ParameterError` or :class:`InvalidInputError` is a ``ValueError``, an
:class:`ImageIOError` or :class:`MeshIOError` an ``OSError``, so ``except
ValueError`` works without knowing envtool's classes.

Exit codes: 0 success, 1 failed check or error in the input, 2 usage error.
"""

from __future__ import annotations


class EnvtoolError(Exception):
    """Base class of every error envtool reports to a user.

    Parameters
    ----------
    message : str
        What is wrong and, where it helps, what to do about it.
    path : str, optional
        The file the problem is in; the CLI prefixes the message with it.
    """

    exit_code = 1

    def __init__(self, message: str, *, path: str | None = None):
        super().__init__(message)
        self.message = message
        self.path = None if path is None else str(path)

    def __str__(self) -> str:
        text = f"{self.path}: {self.message}" if self.path else self.message
        # one line whatever the file name holds: newlines escaped, bytes that are
        # not UTF-8 (Python's surrogate escapes) shown as \xNN
        text = text.replace("\r", "\\r").replace("\n", "\\n")
        return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")


class InvalidInputError(EnvtoolError, ValueError):
    """The input data is unusable: wrong shape, aspect ratio, NaN pixels, ..."""


class ImageIOError(EnvtoolError, OSError):
    """An image could not be read or written."""


class MeshIOError(EnvtoolError, OSError):
    """A mesh could not be read or written."""


class WorkerError(EnvtoolError, RuntimeError):
    """A worker process of a batch died before it returned (killed, out of memory, a crash)."""


class ParameterError(EnvtoolError, ValueError):
    """A parameter is out of range, contradicts another or names something that does not exist.

    The CLI reports it as a usage error (exit code 2).
    """

    exit_code = 2
