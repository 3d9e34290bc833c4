"""DirectDraw Surface cube maps with a mip chain (DX10 header): writer and validating reader.

The layout of Microsoft's "Programming Guide for DDS" (DDS_HEADER,
DDS_PIXELFORMAT, DDS_HEADER_DXT10):

- ``"DDS "``, the 124-byte ``DDS_HEADER`` with ``DDSD_CAPS | DDSD_HEIGHT |
  DDSD_WIDTH | DDSD_PITCH | DDSD_PIXELFORMAT | DDSD_MIPMAPCOUNT``, the pitch of
  one row of level 0, ``dwMipMapCount``, a pixel format with ``DDPF_FOURCC``
  ``"DX10"``, ``DDSCAPS_COMPLEX | DDSCAPS_TEXTURE | DDSCAPS_MIPMAP`` and
  ``DDSCAPS2_CUBEMAP`` with all six ``DDSCAPS2_CUBEMAP_*`` face flags;
- ``DDS_HEADER_DXT10``: ``DXGI_FORMAT_R16G16B16A16_FLOAT`` (10, default) or
  ``DXGI_FORMAT_R32G32B32A32_FLOAT`` (2), ``D3D10_RESOURCE_DIMENSION_TEXTURE2D``,
  ``D3D10_RESOURCE_MISC_TEXTURECUBE``, ``arraySize`` 1 (one cube);
- the data face-major: face +X with its whole mip chain (largest first), then
  -X, ... -Z.

Faces are the same images as in KTX2 and the OpenGL face table (Direct3D
selects cube faces by the same table).
"""

from __future__ import annotations

import os
import struct

import numpy as np

from envtool.errors import ImageIOError, InvalidInputError
from envtool.io.atomic import atomic_path
from envtool.io.ktx2 import encode_levels_data, rgba_levels

__all__ = [
    "DXGI_FORMAT_R16G16B16A16_FLOAT",
    "DXGI_FORMAT_R32G32B32A32_FLOAT",
    "write_dds",
    "read_dds",
    "read_dds_header",
]

DXGI_FORMAT_R32G32B32A32_FLOAT = 2
DXGI_FORMAT_R16G16B16A16_FLOAT = 10
_FORMATS = {
    DXGI_FORMAT_R16G16B16A16_FLOAT: np.dtype("<f2"),
    DXGI_FORMAT_R32G32B32A32_FLOAT: np.dtype("<f4"),
}

_MAGIC = b"DDS "
_DDSD_CAPS, _DDSD_HEIGHT, _DDSD_WIDTH, _DDSD_PITCH = 0x1, 0x2, 0x4, 0x8
_DDSD_PIXELFORMAT, _DDSD_MIPMAPCOUNT = 0x1000, 0x20000
_DDPF_FOURCC = 0x4
_DDSCAPS_COMPLEX, _DDSCAPS_TEXTURE, _DDSCAPS_MIPMAP = 0x8, 0x1000, 0x400000
_DDSCAPS2_CUBEMAP = 0x200
_DDSCAPS2_ALL_FACES = 0x400 | 0x800 | 0x1000 | 0x2000 | 0x4000 | 0x8000
_DIMENSION_TEXTURE2D = 3
_MISC_TEXTURECUBE = 0x4
_HEADER = struct.Struct("<4s7I44x8I5I")  # magic, size..mipcount, reserved1, pixel format, caps
_DX10 = struct.Struct("<5I")


def write_dds(path: str | os.PathLike, levels, *, float32: bool = False) -> None:
    """Write a cube map mip chain as a DDS file with the DX10 header, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.dds`` file.
    levels : sequence of array_like, each ``(6, n, n, C)``, ``C`` in 1, 3, 4
        Level 0 first, sizes halving; linear RGB(A).
    float32 : bool, keyword-only
        ``DXGI_FORMAT_R32G32B32A32_FLOAT`` instead of the default
        ``DXGI_FORMAT_R16G16B16A16_FLOAT`` (values beyond 65504 clamped to it).
    """
    rgba = rgba_levels(levels)
    fmt = DXGI_FORMAT_R32G32B32A32_FLOAT if float32 else DXGI_FORMAT_R16G16B16A16_FLOAT
    dtype = _FORMATS[fmt]
    size = rgba[0].shape[1]
    flags = _DDSD_CAPS | _DDSD_HEIGHT | _DDSD_WIDTH | _DDSD_PITCH | _DDSD_PIXELFORMAT
    flags |= _DDSD_MIPMAPCOUNT
    caps = _DDSCAPS_COMPLEX | _DDSCAPS_TEXTURE | (_DDSCAPS_MIPMAP if len(rgba) > 1 else 0)
    header = _HEADER.pack(
        _MAGIC, 124, flags, size, size, size * 4 * dtype.itemsize, 0, len(rgba),
        32, _DDPF_FOURCC, struct.unpack("<I", b"DX10")[0], 0, 0, 0, 0, 0,
        caps, _DDSCAPS2_CUBEMAP | _DDSCAPS2_ALL_FACES, 0, 0, 0,
    )  # fmt: skip
    dx10 = _DX10.pack(fmt, _DIMENSION_TEXTURE2D, _MISC_TEXTURECUBE, 1, 0)
    with atomic_path(path) as temporary, open(temporary, "wb") as f:
        f.write(header + dx10)
        for face in range(6):
            for level in rgba:
                f.write(encode_levels_data(level[face], dtype))


def _fail(path, message: str):
    raise InvalidInputError(message, path=str(path))


def _parse(path) -> tuple[dict, bytes]:
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        raise ImageIOError(f"cannot read the DDS file ({exc.strerror})", path=str(path)) from exc
    if len(data) < _HEADER.size or not data.startswith(_MAGIC):
        _fail(path, "not a DDS file (no 'DDS ' magic)")
    fields = _HEADER.unpack_from(data)
    size, flags, height, width, _pitch, _depth, mips = fields[1:8]
    pf_size, pf_flags, fourcc = fields[8:11]
    _caps, caps2 = fields[16:18]
    if size != 124 or pf_size != 32:
        _fail(path, f"DDS header size {size} / pixel format size {pf_size} (want 124 / 32)")
    if not pf_flags & _DDPF_FOURCC or struct.pack("<I", fourcc) != b"DX10":
        _fail(path, "no DX10 header (FourCC is not 'DX10'); envtool reads DX10 DDS files only")
    if len(data) < _HEADER.size + _DX10.size:
        _fail(path, "the file ends inside the DX10 header (truncated)")
    fmt, dimension, misc, array_size, _misc2 = _DX10.unpack_from(data, _HEADER.size)
    if fmt not in _FORMATS:
        _fail(
            path, f"DXGI format {fmt} is not supported; envtool reads 10 (RGBA16F) and 2 (RGBA32F)"
        )
    cube = (caps2 & _DDSCAPS2_CUBEMAP) and (caps2 & _DDSCAPS2_ALL_FACES) == _DDSCAPS2_ALL_FACES
    if not cube or not misc & _MISC_TEXTURECUBE or dimension != _DIMENSION_TEXTURE2D:
        _fail(path, "not a cube map with all six faces (DDSCAPS2_CUBEMAP, TEXTURECUBE, 2D)")
    if array_size != 1:
        _fail(path, f"arraySize {array_size}: envtool reads one cube per file")
    if width != height or width < 1:
        _fail(path, f"cube faces must be square, got {width}x{height}")
    mips = mips if flags & _DDSD_MIPMAPCOUNT and mips else 1
    if (width >> (mips - 1)) < 1:
        _fail(path, f"dwMipMapCount {mips} does not fit {width}x{width} faces")
    texel = 4 * _FORMATS[fmt].itemsize
    need = 6 * sum(max(1, width >> k) ** 2 for k in range(mips)) * texel
    start = _HEADER.size + _DX10.size
    if len(data) - start < need:
        _fail(
            path,
            f"the file holds {len(data) - start} bytes of pixels; the cube chain needs "
            f"{need} (truncated)",
        )
    header = {
        "dxgi_format": fmt,
        "size": width,
        "level_count": mips,
        "caps2": caps2,
        "misc_flag": misc,
    }
    return header, data


def read_dds_header(path: str | os.PathLike) -> dict:
    """The validated header of a DDS cube map: ``dxgi_format``, ``size``, ``level_count``, flags."""
    return _parse(path)[0]


def read_dds(path: str | os.PathLike) -> list[np.ndarray]:
    """Read a DX10 DDS cube map: a list of float32 ``(6, n, n, 4)`` levels, level 0 first.

    Raises
    ------
    InvalidInputError
        Not a DX10 cube map of RGBA16F or RGBA32F with six faces, or truncated.
    ImageIOError
        The file cannot be read.
    """
    header, data = _parse(path)
    dtype = _FORMATS[header["dxgi_format"]]
    sizes = [max(1, header["size"] >> k) for k in range(header["level_count"])]
    levels = [np.empty((6, n, n, 4), np.float32) for n in sizes]
    offset = _HEADER.size + _DX10.size
    for face in range(6):
        for level, n in enumerate(sizes):
            count = n * n * 4
            pixels = np.frombuffer(data, dtype=dtype, count=count, offset=offset)
            levels[level][face] = pixels.reshape(n, n, 4)
            offset += count * dtype.itemsize
    return levels
