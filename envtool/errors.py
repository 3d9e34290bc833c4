"""The one error hierarchy of envtool.

Nothing here imports click: the core and the I/O layer raise these, and the CLI
turns them into one line on stderr and an exit code (see ``envtool.cli.main``).
Any other exception escaping to the CLI is a bug and keeps its traceback.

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
        return f"{self.path}: {self.message}" if self.path else self.message


class InvalidInputError(EnvtoolError):
    """The input data is unusable: wrong shape, aspect ratio, NaN pixels, ..."""


class ImageIOError(EnvtoolError):
    """An image could not be read or written."""


class MeshIOError(EnvtoolError):
    """A mesh could not be read or written."""


class UsageError(EnvtoolError):
    """The options contradict each other or name something that does not exist."""

    exit_code = 2
