"""Write files all at once or not at all.

:func:`atomic_path` hands out a temporary path in the folder of the target and
renames it onto the target when the ``with`` block succeeds, so a reader (or a
user looking at the folder after a failure) never sees a partial or empty file.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path

from envtool.errors import ImageIOError


def check_writable(path: str | os.PathLike, *, error_class: type = ImageIOError) -> Path:
    """Refuse an output path that cannot be written; return its folder.

    Raises ``error_class`` (one line naming the path and what to do) when the
    path is an existing folder, or its folder is missing or not writable. Call it
    before expensive work so that a bad output fails at once.
    """
    target = Path(os.fspath(path))
    folder = target.parent if str(target.parent) else Path(".")
    if target.is_dir():
        raise error_class(
            "the output path is an existing folder; give a file name instead", path=str(target)
        )
    if not folder.is_dir():
        raise error_class(
            f"cannot write here: the folder {str(folder)!r} does not exist; create it first "
            "or choose another output path",
            path=str(target),
        )
    if not os.access(folder, os.W_OK | os.X_OK):
        raise error_class(
            f"cannot write here: the folder {str(folder)!r} is not writable; check its "
            "permissions or choose another output path",
            path=str(target),
        )
    return folder


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, *, error_class: type = ImageIOError) -> Iterator[str]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write in the end. Its folder must exist and be writable.
    error_class : type, optional
        The :class:`envtool.errors.EnvtoolError` subclass raised when the
        folder is missing or not writable (``ImageIOError`` by default; a mesh
        writer passes ``MeshIOError``).

    Yields
    ------
    str
        ``<folder>/.<name>.tmp-<8 hex digits><ext>``: hidden, in the same folder
        (so that the final rename is atomic, on the same file system) and with
        the same extension as ``path`` (OpenImageIO and trimesh choose the file
        format by extension).

    Raises
    ------
    ImageIOError
        (or ``error_class``) when the folder of ``path`` does not exist, is not
        a folder, or is not writable, or ``path`` is an existing folder.

    Notes
    -----
    On success the temporary file is moved onto ``path`` with
    :func:`os.replace` (atomic on POSIX and on Windows within one volume; an
    existing ``path`` is replaced). If the block raises anything, including
    ``KeyboardInterrupt``, the temporary file is removed (if it was created) and
    the exception propagates unchanged; ``path`` is then left as it was. If the
    block finishes without creating the temporary file, that is an error too:
    nothing is renamed and ``error_class`` is raised.
    """
    target = Path(os.fspath(path))
    folder = check_writable(target, error_class=error_class)
    suffix = "".join(target.suffixes[-1:])
    stem = target.name[: len(target.name) - len(suffix)] if suffix else target.name
    temporary = folder / f".{stem}.tmp-{secrets.token_hex(4)}{suffix}"
    try:
        yield str(temporary)
        if not temporary.exists():
            raise error_class(
                "internal error: nothing was written to the temporary file", path=str(target)
            )
        try:
            os.replace(temporary, target)
        except OSError as exc:
            raise error_class(
                f"could not move the finished file into place ({exc.strerror}); check the "
                "permissions of the output path",
                path=str(target),
            ) from exc
    except BaseException:
        with contextlib.suppress(OSError):
            temporary.unlink()
        raise
