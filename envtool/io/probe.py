"""An image's size from its header, without decoding pixels: for memory estimates."""

from __future__ import annotations

import os

__all__ = ["image_shape"]


def image_shape(path: str | os.PathLike) -> tuple[int, int, int] | None:
    """``(height, width, channels)`` from the file's header, or None if it cannot be opened.

    Only the header is read (OpenImageIO's ``ImageInput.open``), so a huge
    declared size costs nothing; a file that cannot be opened is left for
    :func:`envtool.io.images.read_image` to report.
    """
    import OpenImageIO as oiio

    from envtool.io._oiio import QuietStderr, oiio_name

    name = os.fspath(path)
    if not os.path.isfile(name):
        return None
    with QuietStderr(), oiio_name(name) as oiio_path:
        image_input = oiio.ImageInput.open(oiio_path)
        if image_input is None:
            oiio.geterror()
            return None
        try:
            spec = image_input.spec()
            return int(spec.height), int(spec.width), int(spec.nchannels)
        finally:
            image_input.close()
