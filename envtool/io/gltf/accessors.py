"""glTF accessors: decoded to numpy, and new ones appended to a document.

Decoding follows the glTF 2.0 specification, section 3.6.2: elements ``byteStride``
apart in their buffer view (interleaved attributes), little-endian components,
sparse substitution (``sparse.indices`` and ``sparse.values`` replace elements of
the dense array, or of zeros without a ``bufferView``), and normalised integers
(``KHR_mesh_quantization``) mapped to ``[0, 1]`` or ``[-1, 1]`` as
``max(c / (2^(b-1) - 1), -1)`` for signed and ``c / (2^b - 1)`` for unsigned types.
"""

from __future__ import annotations

import numpy as np

from envtool.io.gltf.document import GltfDocument, view_bytes

__all__ = [
    "COMPONENT_TYPES",
    "WIDTHS",
    "accessor_raw",
    "accessor_values",
    "add_accessor",
    "normalized_to_float",
]

COMPONENT_TYPES = {
    5120: np.dtype("<i1"),
    5121: np.dtype("<u1"),
    5122: np.dtype("<i2"),
    5123: np.dtype("<u2"),
    5125: np.dtype("<u4"),
    5126: np.dtype("<f4"),
}
_TYPE_OF_DTYPE = {dtype.str: code for code, dtype in COMPONENT_TYPES.items()}
WIDTHS = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
_TYPE_OF_WIDTH = {1: "SCALAR", 2: "VEC2", 3: "VEC3", 4: "VEC4"}
#: Largest accessor envtool decodes (elements), a bound before any allocation.
MAX_ELEMENTS = 1 << 28


def _strided(document: GltfDocument, view_index: int, offset: int, count: int, dtype, width):
    view = document.json["bufferViews"][view_index]
    data = view_bytes(document, view_index)
    element = dtype.itemsize * width
    stride = view.get("byteStride") or element
    if not isinstance(stride, int) or stride < element:
        raise document.fail(f"bufferViews[{view_index}].byteStride {stride!r} is too small")
    need = offset + stride * (count - 1) + element if count else 0
    if offset < 0 or need > len(data):
        raise document.fail(
            f"an accessor of {count} elements runs past the end of bufferViews[{view_index}]"
        )
    if count == 0:
        return np.zeros((0, width), dtype=dtype)
    return np.ndarray(
        shape=(count, width),
        dtype=dtype,
        buffer=data,
        offset=offset,
        strides=(stride, dtype.itemsize),
    ).copy()


def accessor_raw(document: GltfDocument, index: int) -> np.ndarray:
    """The stored components of accessor ``index``, shape ``(count, width)``, its own dtype.

    Sparse values are substituted. Raises :class:`MeshIOError` (one line) for a
    malformed accessor: unknown type, out-of-range view, or data past the view's end.
    """
    acc = document.json["accessors"][index]
    try:
        dtype = COMPONENT_TYPES[acc["componentType"]]
        width = WIDTHS[acc["type"]]
        count = acc["count"]
    except (KeyError, TypeError) as exc:
        raise document.fail(
            f"accessors[{index}] has no valid componentType, type or count"
        ) from exc
    if isinstance(count, bool) or not isinstance(count, int) or not 0 <= count <= MAX_ELEMENTS:
        raise document.fail(f"accessors[{index}].count {count!r} is not a valid count")
    offset = acc.get("byteOffset", 0)
    if "bufferView" in acc:
        raw = _strided(document, acc["bufferView"], offset, count, dtype, width)
    else:
        raw = np.zeros((count, width), dtype=dtype)
    sparse = acc.get("sparse")
    if sparse is not None:
        try:
            n = sparse["count"]
            ind, val = sparse["indices"], sparse["values"]
            ind_dtype = COMPONENT_TYPES[ind["componentType"]]
            where = _strided(document, ind["bufferView"], ind.get("byteOffset", 0), n, ind_dtype, 1)
            values = _strided(
                document, val["bufferView"], val.get("byteOffset", 0), n, dtype, width
            )
        except (KeyError, TypeError, IndexError) as exc:
            raise document.fail(f"accessors[{index}].sparse is malformed") from exc
        where = where.reshape(-1).astype(np.int64)
        if where.size and (where.min() < 0 or where.max() >= count):
            raise document.fail(f"accessors[{index}].sparse.indices point past the accessor")
        raw[where] = values
    return raw


def normalized_to_float(raw: np.ndarray) -> np.ndarray:
    """Normalised integers to float64 (glTF 2.0, section 3.11)."""
    if raw.dtype.kind == "f":
        return raw.astype(np.float64)
    info = np.iinfo(raw.dtype)
    return np.maximum(raw.astype(np.float64) / info.max, -1.0)


def accessor_values(document: GltfDocument, index: int) -> np.ndarray:
    """Accessor ``index`` as float64 ``(count, width)``: normalised integers mapped to floats."""
    acc = document.json["accessors"][index]
    raw = accessor_raw(document, index)
    if acc.get("normalized") or raw.dtype.kind == "f":
        return normalized_to_float(raw)
    return raw.astype(np.float64)


def add_accessor(
    document: GltfDocument,
    values: np.ndarray,
    *,
    template: dict | None = None,
    target: int | None = None,
    bounds: bool = False,
) -> int:
    """Append ``values`` (``(count, width)``, stored dtype) as a new accessor; return its index.

    The data goes into a new buffer view of a new buffer (packed into one buffer
    on writing). ``template`` is the accessor it replaces: its ``type``, ``normalized``,
    ``name``, ``extras`` and ``extensions`` are kept. ``bounds`` writes ``min``/``max``
    (required for ``POSITION``). ``target`` is the view's ``target`` (34962 vertex
    data, 34963 indices).
    """
    values = np.ascontiguousarray(values)
    if values.ndim == 1:
        values = values[:, None]
    code = _TYPE_OF_DTYPE[np.dtype(values.dtype).newbyteorder("<").str]
    count, width = values.shape
    data = values.astype(COMPONENT_TYPES[code]).tobytes()
    doc = document.json
    document.buffers.append(data)
    doc.setdefault("buffers", []).append({"byteLength": len(data)})
    view = {"buffer": len(doc["buffers"]) - 1, "byteLength": len(data)}
    element = values.dtype.itemsize * width
    if target == 34962:
        view["byteStride"] = element if element % 4 == 0 else element + (-element % 4)
        if view["byteStride"] != element:
            padded = np.zeros((count, view["byteStride"]), np.uint8)
            padded[:, :element] = np.frombuffer(data, np.uint8).reshape(count, element)
            data = padded.tobytes()
            document.buffers[-1] = data
            doc["buffers"][-1]["byteLength"] = len(data)
            view["byteLength"] = len(data)
    if target is not None:
        view["target"] = target
    doc.setdefault("bufferViews", []).append(view)
    acc = {}
    template = template or {}
    for key in ("name", "normalized", "extras", "extensions"):
        if key in template:
            acc[key] = template[key]
    acc.update(
        {
            "bufferView": len(doc["bufferViews"]) - 1,
            "componentType": code,
            "count": int(count),
            "type": template.get("type", _TYPE_OF_WIDTH[width]),
        }
    )
    if bounds and count:  # in stored units, as the validator compares them
        as_number = float if values.dtype.kind == "f" else int
        acc["min"] = [as_number(x) for x in values.min(axis=0)]
        acc["max"] = [as_number(x) for x in values.max(axis=0)]
    doc.setdefault("accessors", []).append(acc)
    return len(doc["accessors"]) - 1
