"""What a file's header says, without decoding its pixels.

:func:`image_shape` (OpenImageIO's header) and :func:`colour_tags` (the PNG
chunks and JPEG markers a loader would colour-decode by). ``check`` uses them
to compare face sizes and to judge normal maps without reading pixels twice.
"""

from __future__ import annotations

import os
import struct
from pathlib import Path

__all__ = ["image_shape", "colour_tags"]


def image_shape(path: str | os.PathLike) -> tuple[int, int, int] | None:
    """``(height, width, channels)`` from the file header, or None if it is no readable image."""
    import OpenImageIO as oiio

    inp = oiio.ImageInput.open(os.fspath(path))
    if inp is None:
        oiio.geterror()
        return None
    try:
        spec = inp.spec()
        return int(spec.height), int(spec.width), int(spec.nchannels)
    finally:
        inp.close()


def colour_tags(path: str | os.PathLike) -> list[str]:
    """Colour-space tags in an image file that would make a loader decode it.

    PNG: the ``sRGB``, ``gAMA``, ``iCCP`` and ``cHRM`` chunks before the
    image data. JPEG: an ICC profile (APP2 ``ICC_PROFILE``). Other formats:
    none looked for (empty list).
    """
    p = Path(path)
    ext = p.suffix.lower()
    tags: list[str] = []
    try:
        with open(p, "rb") as f:
            if ext == ".png":
                if f.read(8) != b"\x89PNG\r\n\x1a\n":
                    return tags
                while True:
                    head = f.read(8)
                    if len(head) < 8:
                        break
                    length, ctype = struct.unpack(">I4s", head)
                    name = ctype.decode("latin-1")
                    if name in ("IDAT", "IEND"):
                        break
                    if name in ("sRGB", "gAMA", "iCCP", "cHRM"):
                        tags.append(name)
                    f.seek(length + 4, os.SEEK_CUR)
            elif ext in (".jpg", ".jpeg"):
                if f.read(2) != b"\xff\xd8":
                    return tags
                while True:
                    marker = f.read(4)
                    if len(marker) < 4 or marker[0] != 0xFF:
                        break
                    kind, length = marker[1], struct.unpack(">H", marker[2:])[0]
                    if kind in (0xDA, 0xD9):  # start of scan / end of image
                        break
                    body = f.read(length - 2)
                    if kind == 0xE2 and body.startswith(b"ICC_PROFILE\0"):
                        if "ICC profile" not in tags:
                            tags.append("ICC profile")
    except OSError:
        return tags
    return tags
