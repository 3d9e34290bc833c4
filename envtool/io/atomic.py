"""Write files all at once or not at all.

:func:`atomic_path` hands out a temporary path in the folder of the target and
renames it onto the target when the ``with`` block succeeds, so a reader (or a
user looking at the folder after a failure) never sees a partial or empty file.

Every temporary file lives in a registry until it is renamed or removed, so that
nothing survives an exit of any kind: :func:`remove_temporary_files` runs at
interpreter exit, and :func:`install_signal_cleanup` (called by the CLI) makes
SIGTERM and SIGHUP remove them before the process dies. SIGINT raises
``KeyboardInterrupt``, which the ``with`` block of :func:`atomic_path` handles.
:func:`refuse_overwriting_inputs` keeps a command from writing onto its own input.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import secrets
import signal
import threading
from collections.abc import Iterable, Iterator
from pathlib import Path

from envtool.errors import ImageIOError, ParameterError

#: temporary files created and not yet renamed or removed
_LIVE: set[str] = set()
_LIVE_LOCK = threading.Lock()
#: longest file name most file systems take (bytes)
_NAME_MAX = 255


def remove_temporary_files() -> None:
    """Remove every temporary file :func:`atomic_path` handed out and has not finished."""
    with _LIVE_LOCK:
        paths = list(_LIVE)
        _LIVE.clear()
    for path in paths:
        with contextlib.suppress(OSError):
            os.unlink(path)


atexit.register(remove_temporary_files)


def _on_signal(signum, frame):  # pragma: no cover - exercised in a subprocess test
    remove_temporary_files()
    signal.signal(signum, signal.SIG_DFL)
    os.kill(os.getpid(), signum)


def install_signal_cleanup() -> None:
    """Remove unfinished temporary files on SIGTERM and SIGHUP, then die of the signal.

    For command-line use: a library caller keeps its own signal handlers. Only the
    main thread can install handlers; elsewhere this does nothing.
    """
    if threading.current_thread() is not threading.main_thread():
        return
    for name in ("SIGTERM", "SIGHUP"):
        sig = getattr(signal, name, None)
        if sig is not None and signal.getsignal(sig) in (signal.SIG_DFL, None):
            signal.signal(sig, _on_signal)


def _identity(path: str | os.PathLike) -> tuple:
    try:
        st = os.stat(path)
    except OSError:
        return ("path", os.path.realpath(os.fspath(path)))
    return ("inode", st.st_dev, st.st_ino)


def refuse_overwriting_inputs(
    outputs: Iterable[str | os.PathLike], inputs: Iterable[str | os.PathLike]
) -> None:
    """Raise :class:`ParameterError` when an output is one of the inputs.

    Compares device and inode where the files exist (so hard links, symbolic links
    and other spellings of the same file are caught), resolved paths otherwise.
    """
    seen = {}
    for item in inputs:
        seen.setdefault(_identity(item), os.fspath(item))
    for out in outputs:
        hit = seen.get(_identity(out))
        if hit is not None:
            raise ParameterError(
                f"the output is the input {hit!r}; writing it would destroy the input: "
                "choose another output path",
                path=os.fspath(out),
            )


def _temporary_name(target: Path) -> str:
    suffix = "".join(target.suffixes[-1:])
    stem = target.name[: len(target.name) - len(suffix)] if suffix else target.name
    # OpenImageIO's Python binding takes UTF-8 text only; a name that is not
    # (any bytes a POSIX name may hold) gets a temporary name that is
    suffix = suffix.encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    stem = stem.encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    token = secrets.token_hex(4)
    extra = len(os.fsencode(f"..tmp-{token}{suffix}"))
    # a legal 250-byte output name must not give an illegal temporary one
    budget = _NAME_MAX - extra
    while len(os.fsencode(stem)) > budget:
        stem = stem[:-1]
    return f".{stem}.tmp-{token}{suffix}"


def check_writable(path: str | os.PathLike, *, error_class: type = ImageIOError) -> Path:
    """Refuse an output path that cannot be written; return its folder.

    Raises ``error_class`` (one line naming the path and what to do) when the
    path is an existing folder, when a part of its folder path is a file, or
    when the folder (or, for a folder still to be created, its nearest existing
    parent) is not writable. A missing folder is fine: :func:`atomic_path`
    creates it. Call this before expensive work so that a bad output fails at
    once.
    """
    target = Path(os.fspath(path))
    folder = target.parent if str(target.parent) else Path(".")
    if target.is_dir():
        raise error_class(
            "the output path is an existing folder; give a file name instead", path=str(target)
        )
    existing = folder
    while not existing.exists() and existing != existing.parent:
        if existing.is_symlink():  # a dangling link cannot become a folder
            break
        existing = existing.parent
    if not existing.is_dir():
        raise error_class(
            f"cannot write here: {str(existing)!r} is not a folder; choose another output path",
            path=str(target),
        )
    if not os.access(existing, os.W_OK | os.X_OK):
        raise error_class(
            f"cannot write here: the folder {str(existing)!r} is not writable; check its "
            "permissions or choose another output path",
            path=str(target),
        )
    return folder


def _make_folders(folder: Path, target: Path, error_class: type) -> list[Path]:
    """Create ``folder`` and its missing parents; return those created, outermost first."""
    missing = []
    current = folder
    while not current.exists() and current != current.parent:
        missing.append(current)
        current = current.parent
    created = []
    for item in reversed(missing):
        try:
            item.mkdir()
        except FileExistsError:
            continue
        except OSError as exc:
            for done in reversed(created):
                with contextlib.suppress(OSError):
                    done.rmdir()
            raise error_class(
                f"cannot create the folder {str(item)!r} ({exc.strerror}); create it "
                "yourself or choose another output path",
                path=str(target),
            ) from None
        created.append(item)
    return created


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, *, error_class: type = ImageIOError) -> Iterator[str]:
    """Yield a temporary path beside ``path``; rename it onto ``path`` on success.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write in the end. Missing folders on its path are created
        (and removed again if the block fails); the nearest existing one must
        be writable.
    error_class : type, optional
        The :class:`envtool.errors.EnvtoolError` subclass raised when the
        folder is missing or not writable (``ImageIOError`` by default; a mesh
        writer passes ``MeshIOError``).

    Yields
    ------
    str
        ``<folder>/.<name>.tmp-<8 hex digits><ext>`` (the name shortened where the
        whole would pass 255 bytes): hidden, in the same folder
        (so that the final rename is atomic, on the same file system) and with
        the same extension as ``path`` (OpenImageIO and trimesh choose the file
        format by extension).

    Raises
    ------
    ImageIOError
        (or ``error_class``) when the folder of ``path`` cannot be created, is
        not a folder, or is not writable, or ``path`` is an existing folder.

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
    created = _make_folders(folder, target, error_class)
    temporary = folder / _temporary_name(target)
    with _LIVE_LOCK:
        _LIVE.add(str(temporary))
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
        for made in reversed(created):  # only if empty: another file may have landed there
            with contextlib.suppress(OSError):
                made.rmdir()
        raise
    finally:
        with _LIVE_LOCK:
            _LIVE.discard(str(temporary))
