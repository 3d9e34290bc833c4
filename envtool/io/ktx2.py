"""KTX 2.0 cube maps with a mip chain: writer and validating reader.

Written as the Khronos KTX 2.0 specification (2021) lays the file out:

- the 80-byte header (identifier, ``vkFormat`` 97 ``VK_FORMAT_R16G16B16A16_SFLOAT``
  or 109 ``VK_FORMAT_R32G32B32A32_SFLOAT``, ``typeSize`` 2 or 4, width = height
  = the face size, ``pixelDepth`` 0, ``layerCount`` 0, ``faceCount`` 6,
  ``levelCount``, ``supercompressionScheme`` 0) and the index of the data
  format descriptor, key/value data and supercompression data;
- the level index: per level (level 0 first) its ``byteOffset``,
  ``byteLength`` and ``uncompressedByteLength``;
- a basic Data Format Descriptor (Khronos Data Format Specification 1.3):
  colour model RGBSDA, BT.709 primaries, linear transfer, four signed float
  samples R, G, B, A;
- key/value data ``KTXorientation = "rd"`` and ``KTXwriter``, sorted by key,
  each padded to 4 bytes;
- the levels, smallest first (as the specification requires), each starting
  at a multiple of ``lcm(texel block size, 4)`` (8 bytes for half, 16 for
  float); inside a level the six faces in the order +X -X +Y -Y +Z -Z, rows
  top first.

Pixels are RGBA; a 3-channel cube gets alpha 1. The reader accepts what the
writer writes (and the same layout from other tools) and refuses anything
else with one line naming the problem.
"""

from __future__ import annotations

import math
import os
import struct

import numpy as np

from envtool.errors import ImageIOError, InvalidInputError
from envtool.io.atomic import atomic_path

__all__ = [
    "KTX2_IDENTIFIER",
    "VK_FORMAT_R16G16B16A16_SFLOAT",
    "VK_FORMAT_R32G32B32A32_SFLOAT",
    "write_ktx2",
    "write_ktx2_image",
    "read_ktx2",
    "read_ktx2_header",
    "read_ktx2_image",
    "rgba_levels",
]

KTX2_IDENTIFIER = b"\xabKTX 20\xbb\r\n\x1a\n"
VK_FORMAT_R16G16B16A16_SFLOAT = 97
VK_FORMAT_R32G32B32A32_SFLOAT = 109
_FORMATS = {
    VK_FORMAT_R16G16B16A16_SFLOAT: np.dtype("<f2"),
    VK_FORMAT_R32G32B32A32_SFLOAT: np.dtype("<f4"),
}
_HEADER = struct.Struct("<12s9I4I2Q")  # identifier, 9 header words, dfd/kvd offsets, sgd
_WRITER = "envtool"

# Khronos Data Format Specification: basic descriptor block constants
_KHR_DF_MODEL_RGBSDA = 1
_KHR_DF_PRIMARIES_BT709 = 1
_KHR_DF_TRANSFER_LINEAR = 1
_KHR_DF_SAMPLE_DATATYPE_SIGNED = 0x40
_KHR_DF_SAMPLE_DATATYPE_FLOAT = 0x80
_CHANNEL_IDS = (0, 1, 2, 15)  # R, G, B, alpha


def rgba_levels(levels) -> list[np.ndarray]:
    """Levels as float32 ``(6, n, n, 4)``: 3 channels get alpha 1, 1 channel is grey."""
    out = []
    for index, level in enumerate(levels):
        a = np.asarray(level, dtype=np.float32)
        if (
            a.ndim != 4
            or a.shape[0] != 6
            or a.shape[1] != a.shape[2]
            or a.shape[3] not in (1, 3, 4)
        ):
            raise InvalidInputError(
                f"level {index} must be cube faces (6, n, n, 1|3|4); got {tuple(a.shape)}"
            )
        if a.shape[3] == 1:
            a = np.concatenate([a, a, a, np.ones_like(a)], -1)
        elif a.shape[3] == 3:
            a = np.concatenate([a, np.ones(a.shape[:3] + (1,), np.float32)], -1)
        out.append(a)
    if not out:
        raise InvalidInputError("a cube map needs at least one level")
    for index, level in enumerate(out):
        want = max(1, out[0].shape[1] >> index)
        if level.shape[1] != want:
            raise InvalidInputError(
                f"level {index} is {level.shape[1]}x{level.shape[1]}; a mip chain from "
                f"{out[0].shape[1]} needs {want}x{want} there"
            )
    return out


def _dfd(type_size: int, channel_ids: tuple[int, ...] = _CHANNEL_IDS) -> bytes:
    samples = len(channel_ids)
    block_size = 24 + 16 * samples
    words = [
        0,  # vendorId 0 (Khronos), descriptorType 0 (basic)
        2 | (block_size << 16),  # versionNumber 2 (KDFS 1.3), descriptorBlockSize
        _KHR_DF_MODEL_RGBSDA
        | (_KHR_DF_PRIMARIES_BT709 << 8)
        | (_KHR_DF_TRANSFER_LINEAR << 16),  # flags 0: straight alpha
        0,  # texel block 1x1x1x1 (dimensions minus one)
        samples * type_size,  # bytesPlane0: bytes per texel
        0,
    ]
    bits = 8 * type_size
    qualifiers = _KHR_DF_SAMPLE_DATATYPE_SIGNED | _KHR_DF_SAMPLE_DATATYPE_FLOAT
    for index, channel in enumerate(channel_ids):
        words += [
            (index * bits) | ((bits - 1) << 16) | ((channel | qualifiers) << 24),
            0,  # sample position
            0xBF800000,  # sampleLower: -1.0f
            0x3F800000,  # sampleUpper: 1.0f
        ]
    body = struct.pack(f"<{len(words)}I", *words)
    return struct.pack("<I", 4 + len(body)) + body


def _key_values(entries: dict[str, str]) -> bytes:
    out = b""
    for key in sorted(entries, key=lambda k: k.encode()):
        pair = key.encode() + b"\0" + entries[key].encode() + b"\0"
        out += struct.pack("<I", len(pair)) + pair
        out += b"\0" * (-len(pair) % 4)
    return out


#: largest finite half float; half files clamp to it instead of storing infinity
HALF_MAX = 65504.0


def encode_levels_data(level: np.ndarray, dtype: np.dtype) -> bytes:
    """Little-endian half or float bytes of a level (half clamped to +-65504)."""
    if dtype.itemsize == 2:
        level = np.clip(level, -HALF_MAX, HALF_MAX)
    return np.ascontiguousarray(level.astype(dtype)).tobytes()


def _align(offset: int, alignment: int) -> int:
    return offset + (-offset % alignment)


def write_ktx2(path: str | os.PathLike, levels, *, float32: bool = False) -> None:
    """Write a cube map mip chain as a KTX 2.0 file, atomically.

    Parameters
    ----------
    path : str or os.PathLike
        The ``.ktx2`` file.
    levels : sequence of array_like, each ``(6, n, n, C)``, ``C`` in 1, 3, 4
        Level 0 (largest) first, sizes halving; linear RGB(A).
    float32 : bool, keyword-only
        ``VK_FORMAT_R32G32B32A32_SFLOAT`` instead of the default
        ``VK_FORMAT_R16G16B16A16_SFLOAT`` (half floats hold up to 65504;
        larger values are clamped to it, not stored as infinity).

    Raises
    ------
    InvalidInputError
        ``levels`` is not a cube mip chain.
    ImageIOError
        The file cannot be written (then nothing is left at ``path``).
    """
    rgba = rgba_levels(levels)
    fmt = VK_FORMAT_R32G32B32A32_SFLOAT if float32 else VK_FORMAT_R16G16B16A16_SFLOAT
    payloads = [encode_levels_data(level, _FORMATS[fmt]) for level in rgba]
    size = rgba[0].shape[1]
    _write_container(path, payloads, fmt, _CHANNEL_IDS, (size, size), faces=6)


def write_ktx2_image(path: str | os.PathLike, pixels, *, float32: bool = False) -> None:
    """Write one 2-D image (no mips) as KTX 2.0: RG or RGBA, half or float.

    Parameters
    ----------
    pixels : array_like, shape ``(H, W, 2)`` or ``(H, W, 4)``
        Row 0 at the top (``KTXorientation`` "rd"). Two channels are written
        as ``VK_FORMAT_R16G16_SFLOAT`` (83) or ``R32G32_SFLOAT`` (103), four as
        97 or 109: the split-sum BRDF table is an RG16F texture.
    """
    a = np.asarray(pixels, dtype=np.float32)
    if a.ndim != 3 or a.shape[2] not in (2, 4):
        raise InvalidInputError(f"a KTX2 image must be (H, W, 2|4); got {tuple(a.shape)}")
    formats = {(2, False): 83, (2, True): 103, (4, False): 97, (4, True): 109}
    fmt = formats[(a.shape[2], bool(float32))]
    dtype = np.dtype("<f4" if float32 else "<f2")
    channel_ids = _CHANNEL_IDS if a.shape[2] == 4 else (0, 1)
    payload = encode_levels_data(a, dtype)
    _write_container(path, [payload], fmt, channel_ids, (a.shape[1], a.shape[0]), faces=1)


def _write_container(path, payloads, fmt, channel_ids, shape, *, faces) -> None:
    # payloads: level 0 first
    type_size = 4 if fmt in (VK_FORMAT_R32G32B32A32_SFLOAT, 103) else 2
    block = len(channel_ids) * type_size
    alignment = block * 4 // math.gcd(block, 4)
    count = len(payloads)
    dfd = _dfd(type_size, channel_ids)
    kvd = _key_values({"KTXorientation": "rd", "KTXwriter": _WRITER})
    dfd_offset = _HEADER.size + 24 * count
    kvd_offset = dfd_offset + len(dfd)
    offset = kvd_offset + len(kvd)
    offsets = [0] * count
    for index in reversed(range(count)):  # smallest level first in the file
        offset = _align(offset, alignment)
        offsets[index] = offset
        offset += len(payloads[index])
    width, height = shape
    header = _HEADER.pack(
        KTX2_IDENTIFIER, fmt, type_size, width, height, 0, 0, faces, count, 0,
        dfd_offset, len(dfd), kvd_offset, len(kvd), 0, 0,
    )  # fmt: skip
    index = b"".join(
        struct.pack("<3Q", o, len(p), len(p)) for o, p in zip(offsets, payloads, strict=True)
    )
    with atomic_path(path) as temporary, open(temporary, "wb") as f:
        f.write(header + index + dfd + kvd)
        for level in reversed(range(count)):
            f.write(b"\0" * (offsets[level] - f.tell()))
            f.write(payloads[level])


def _fail(path, message: str):
    raise InvalidInputError(message, path=str(path))


def read_ktx2_header(path: str | os.PathLike) -> dict:
    """The header, level index and key/value data of a KTX 2.0 file, validated.

    Returns
    -------
    dict with ``vk_format``, ``type_size``, ``size``, ``face_count``,
    ``layer_count``, ``level_count``, ``levels`` (list of ``(byte_offset,
    byte_length)``, level 0 first), ``key_values`` (dict of str) and
    ``dfd`` (the descriptor's words).
    """
    return _parse(path)[0]


def _parse(path: str | os.PathLike) -> tuple[dict, bytes]:
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        raise ImageIOError(f"cannot read the KTX2 file ({exc.strerror})", path=str(path)) from exc
    if len(data) < _HEADER.size or not data.startswith(KTX2_IDENTIFIER):
        _fail(
            path, "not a KTX 2.0 file (no KTX2 identifier); write one with envtool ibl or convert"
        )
    fields = _HEADER.unpack_from(data)
    fmt, type_size, width, height, depth, layers, faces, count, scheme = fields[1:10]
    dfd_offset, dfd_length, kvd_offset, kvd_length = fields[10:14]
    if fmt not in _FORMATS:
        _fail(
            path, f"vkFormat {fmt} is not supported; envtool reads 97 (RGBA16F) and 109 (RGBA32F)"
        )
    if type_size != _FORMATS[fmt].itemsize:
        _fail(path, f"typeSize {type_size} does not match vkFormat {fmt}")
    if faces != 6 or width != height or depth != 0 or layers != 0:
        _fail(
            path,
            f"not a cube map: faceCount {faces}, {width}x{height}, depth {depth}, layerCount "
            f"{layers} (a cube has faceCount 6, square faces, depth 0 and layerCount 0)",
        )
    if scheme != 0:
        _fail(path, f"supercompressionScheme {scheme} is not supported (envtool reads 0, none)")
    count = max(count, 1)
    if width < 1 or (width >> (count - 1)) < 1:
        _fail(path, f"levelCount {count} does not fit {width}x{width} faces")
    index_end = _HEADER.size + 24 * count
    if len(data) < index_end:
        _fail(path, "the file ends inside the level index (truncated)")
    texel = 4 * type_size
    alignment = texel * 4 // math.gcd(texel, 4)
    levels = []
    for level in range(count):
        offset, length, _ = struct.unpack_from("<3Q", data, _HEADER.size + 24 * level)
        n = max(1, width >> level)
        if length != 6 * n * n * texel:
            _fail(
                path,
                f"level {level} holds {length} bytes; {n}x{n}x6 texels need {6 * n * n * texel}",
            )
        if offset % alignment:
            _fail(path, f"level {level} starts at byte {offset}, not a multiple of {alignment}")
        if offset + length > len(data):
            _fail(path, f"level {level} runs past the end of the file (truncated)")
        levels.append((offset, length))
    if dfd_offset + dfd_length > len(data) or kvd_offset + kvd_length > len(data):
        _fail(path, "the data format descriptor or key/value data run past the end of the file")
    dfd = list(struct.unpack_from(f"<{dfd_length // 4}I", data, dfd_offset)) if dfd_length else []
    key_values = {}
    pos, end = kvd_offset, kvd_offset + kvd_length
    while pos + 4 <= end:
        (length,) = struct.unpack_from("<I", data, pos)
        pair = data[pos + 4 : pos + 4 + length]
        if b"\0" not in pair:
            _fail(path, "a key/value entry has no NUL after its key")
        key, value = pair.split(b"\0", 1)
        key_values[key.decode("utf-8", "replace")] = value.rstrip(b"\0").decode("utf-8", "replace")
        pos = _align(pos + 4 + length, 4)
    return {
        "vk_format": fmt,
        "type_size": type_size,
        "size": width,
        "face_count": faces,
        "layer_count": layers,
        "level_count": count,
        "levels": levels,
        "key_values": key_values,
        "dfd": dfd,
    }, data


def read_ktx2(path: str | os.PathLike) -> list[np.ndarray]:
    """Read a KTX 2.0 cube map: a list of float32 ``(6, n, n, 4)`` levels, level 0 first.

    Raises
    ------
    InvalidInputError
        Not a KTX 2.0 cube map of RGBA16F or RGBA32F, or truncated; the message
        names the problem.
    ImageIOError
        The file cannot be read.
    """
    header, data = _parse(path)
    dtype = _FORMATS[header["vk_format"]]
    out = []
    for level, (offset, length) in enumerate(header["levels"]):
        n = max(1, header["size"] >> level)
        pixels = np.frombuffer(data, dtype=dtype, count=length // dtype.itemsize, offset=offset)
        out.append(pixels.reshape(6, n, n, 4).astype(np.float32))
    return out


def read_ktx2_image(path: str | os.PathLike) -> np.ndarray:
    """Level 0 of a 2-D KTX 2.0 image, RG or RGBA half/float (the BRDF table): ``(H, W, C)``."""
    try:
        with open(path, "rb") as f:
            data = f.read()
    except OSError as exc:
        raise ImageIOError(f"cannot read the KTX2 file ({exc.strerror})", path=str(path)) from exc
    if len(data) < _HEADER.size + 24 or not data.startswith(KTX2_IDENTIFIER):
        _fail(path, "not a KTX 2.0 file (no KTX2 identifier)")
    fields = _HEADER.unpack_from(data)
    fmt, _, width, height, depth, layers, faces = fields[1:8]
    formats = {83: ("<f2", 2), 103: ("<f4", 2), 97: ("<f2", 4), 109: ("<f4", 4)}
    if fmt not in formats or faces != 1 or depth or layers or fields[9]:
        _fail(path, f"not a 2-D RG/RGBA float image (vkFormat {fmt}, faceCount {faces})")
    dtype, channels = formats[fmt]
    offset, length, _ = struct.unpack_from("<3Q", data, _HEADER.size)
    if length != width * height * channels * np.dtype(dtype).itemsize or offset + length > len(
        data
    ):
        _fail(path, "level 0 does not hold the image it describes (truncated?)")
    pixels = np.frombuffer(
        data, dtype=dtype, count=length // np.dtype(dtype).itemsize, offset=offset
    )
    return pixels.reshape(height, width, channels).astype(np.float32)
