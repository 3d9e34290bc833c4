"""Read and write images as float32 ``(H, W, C)`` arrays, with colour handled once.

Formats (chosen by extension): OpenEXR ``.exr`` (half or float, any
compression including the lossy DWAA/DWAB), Radiance ``.hdr`` (RGBE), PNG
``.png`` (8 or 16 bit), TIFF ``.tif``/``.tiff`` (8, 16 bit or 32-bit float) and
JPEG ``.jpg``/``.jpeg`` (8 bit). OpenImageIO does the file work; it is imported
lazily, inside the functions, so importing this module is cheap.

Colour contract
---------------
In memory, an image is *linear light with premultiplied (associated) alpha*,
unless it was read or is written with ``colorspace="data"``, in which case the
numbers are the file's numbers, scaled to ``[0, 1]`` for integer files.

=============  ===================================  ===================================
colorspace     reading                              writing
=============  ===================================  ===================================
``"auto"``     8/16-bit: sRGB-decode colour,        8/16-bit: unpremultiply, sRGB-encode
               premultiply; float: as stored        colour, quantise; float: as given
``"srgb"``     sRGB-decode colour, even of float    as ``"auto"``
               files; premultiply
``"linear"``   no decode; premultiply straight      no encode; unpremultiply for files
               alpha                                with straight alpha, quantise
``"data"``     the stored numbers, nothing else     the numbers, clipped and quantised;
                                                    no colour tag in the file
=============  ===================================  ===================================

Alpha is never sRGB-encoded or decoded. The sRGB curve is
:func:`envtool.core.colour.srgb_to_linear` / :func:`~envtool.core.colour.linear_to_srgb`
(colour-science, IEC 61966-2-1).
"""

from __future__ import annotations

from envtool.io.formats import (
    COLORSPACES,
    EXR_COMPRESSIONS,
    FLOAT_TYPES,
    HALF_MAX,
    READ_EXTENSIONS,
    RGBE_MAX,
    WRITE_EXTENSIONS,
    check_write_options,
)
from envtool.io.image_read import Colorspace, Image, ImageStream, read_image, stream_image
from envtool.io.image_write import write_image

__all__ = [
    "COLORSPACES",
    "Colorspace",
    "EXR_COMPRESSIONS",
    "FLOAT_TYPES",
    "HALF_MAX",
    "Image",
    "ImageStream",
    "READ_EXTENSIONS",
    "RGBE_MAX",
    "WRITE_EXTENSIONS",
    "check_write_options",
    "read_image",
    "stream_image",
    "write_image",
]
