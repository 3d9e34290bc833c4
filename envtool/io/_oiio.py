"""What every OpenImageIO call here shares: one-line errors, a quiet stderr, safe file names."""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator

__all__ = ["QuietStderr", "first_line", "read_problem", "oiio_name"]


class QuietStderr:
    """Silence file descriptor 2 while a C library may print to it.

    libpng and libjpeg print their own "libpng error: ..." lines on stderr
    besides reporting the error to OpenImageIO; the CLI promises one line.
    """

    def __enter__(self):
        self._saved = None
        try:
            self._saved = os.dup(2)
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, 2)
            os.close(devnull)
        except OSError:
            self._saved = None
        return self

    def __exit__(self, *exc):
        if self._saved is not None:
            os.dup2(self._saved, 2)
            os.close(self._saved)
        return False


def first_line(message: str) -> str:
    lines = [line.strip() for line in str(message).splitlines() if line.strip()]
    return lines[0] if lines else "no detail given"


_TRUNCATION_HINTS = ("end of file", "premature end", "early end", "missing", "read error")


def read_problem(message: str, *, opened: bool) -> str:
    detail = first_line(message)
    lowered = str(message).lower()
    if opened or any(hint in lowered for hint in _TRUNCATION_HINTS):
        return (
            f"truncated or corrupt: {detail} (OpenImageIO); the file is incomplete or "
            "damaged, export or download it again"
        )
    return (
        f"not an image OpenImageIO can read ({detail}); check that the file is an "
        "EXR, HDR, PNG, TIFF or JPEG image"
    )


def _encodable(path: str) -> bool:
    try:
        path.encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


@contextlib.contextmanager
def oiio_name(path: str) -> Iterator[str]:
    """A name for ``path`` that OpenImageIO's Python binding can take.

    The binding takes UTF-8 text only; a POSIX file name may be any bytes
    (Python spells the undecodable ones as surrogates). Such a file is reached
    through a symbolic link with a plain name, in a temporary folder removed
    afterwards, keeping the extension (OpenImageIO picks the format by it). A
    file to be created is reached through a link to its folder.
    """
    if _encodable(path):
        yield path
        return
    folder = tempfile.mkdtemp(prefix="envtool-name-")
    try:
        parent, name = os.path.split(os.path.abspath(path))
        if os.path.lexists(path):
            extension = os.path.splitext(name)[1]
            link = os.path.join(folder, "file" + (extension if _encodable(extension) else ""))
            os.symlink(os.path.abspath(path), link)
        else:  # a file to create, under a plain name (atomic_path's temporaries are)
            link = os.path.join(folder, "folder")
            os.symlink(parent, link)
            link = os.path.join(link, name.encode("utf-8", "replace").decode("utf-8"))
        yield link
    finally:
        shutil.rmtree(folder, ignore_errors=True)
