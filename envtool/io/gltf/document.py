"""A glTF 2.0 document in memory: the JSON, its buffers and its images, read and written.

Reading (:func:`read_document`) accepts ``.gltf`` (JSON with external or ``data:``
URIs) and ``.glb`` (JSON chunk plus one binary chunk), checks the shape of the JSON
that envtool relies on (Khronos, *glTF 2.0 Specification*, sections 3.6 and 4.4) and
confines every URI to the model's folder: an absolute path, a URI with a scheme
other than ``data:``, or one that leaves the folder (``../x``) is refused, as the
Khronos validator's ``URI_GLB`` rules and gltf-transform's ``NodeIO`` resolve them.

Writing (:func:`write_document`) rebuilds the binary data as one buffer: every
buffer view's bytes are copied unchanged, 4-byte aligned (8 for views used by
accessors of 8-byte elements do not exist in glTF); images keep their bytes. The
container follows the output's extension: a ``.glb`` embeds every image as a
buffer view, a ``.gltf`` embeds the buffer as a ``data:`` URI and keeps external
images external, copying them beside the output when it is in another folder
(what gltf-transform's ``write`` does). Output is byte-identical for identical
input; the JSON never holds NaN or infinities.
"""

from __future__ import annotations

import base64
import binascii
import copy
import json
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote

from envtool.errors import MeshIOError
from envtool.io.atomic import atomic_path, refuse_overwriting_inputs

__all__ = ["GltfDocument", "read_document", "write_document", "GLTF_EXTENSIONS"]

GLTF_EXTENSIONS = (".gltf", ".glb")
_GLB_MAGIC = 0x46546C67
_CHUNK_JSON = 0x4E4F534A
_CHUNK_BIN = 0x004E4942
_COMPRESSION_EXTENSIONS = (
    "KHR_draco_mesh_compression",
    "EXT_meshopt_compression",
    "KHR_meshopt_compression",
)
_ARRAYS = (
    "accessors",
    "animations",
    "buffers",
    "bufferViews",
    "cameras",
    "images",
    "materials",
    "meshes",
    "nodes",
    "samplers",
    "scenes",
    "skins",
    "textures",
)


@dataclass
class GltfDocument:
    """A glTF document: ``json`` as parsed, the bytes of every buffer and external image.

    Attributes
    ----------
    json : dict
        The document's JSON (edit it in place).
    buffers : list of bytes
        ``buffers[i]`` is the content of ``json["buffers"][i]``.
    image_files : dict of int to Path
        Images stored in external files: image index to the resolved file.
    path : Path
        The file the document was read from.
    """

    json: dict
    buffers: list
    image_files: dict = field(default_factory=dict)
    path: Path = Path(".")

    def fail(self, message: str) -> MeshIOError:
        """The one-line error about this document."""
        return MeshIOError(message, path=str(self.path))


def _parse_glb(data: bytes, path: Path) -> tuple[dict, bytes | None]:
    if len(data) < 20:
        raise MeshIOError("truncated GLB header; the file is incomplete", path=str(path))
    magic, version, length = struct.unpack_from("<III", data, 0)
    if version != 2:
        raise MeshIOError(f"GLB version {version}; only glTF 2.0 is supported", path=str(path))
    if length > len(data):
        raise MeshIOError(
            f"the GLB header says {length} bytes but the file has {len(data)}; the file is "
            "truncated",
            path=str(path),
        )
    pos, text, binary = 12, None, None
    while pos + 8 <= length:
        chunk_length, chunk_type = struct.unpack_from("<II", data, pos)
        body = data[pos + 8 : pos + 8 + chunk_length]
        if len(body) != chunk_length:
            raise MeshIOError("a GLB chunk runs past the end of the file", path=str(path))
        if chunk_type == _CHUNK_JSON and text is None:
            text = body
        elif chunk_type == _CHUNK_BIN and binary is None:
            binary = body
        pos += 8 + chunk_length
    if text is None:
        raise MeshIOError("the GLB has no JSON chunk", path=str(path))
    return _parse_json(text, path), binary


def _parse_json(text: bytes, path: Path) -> dict:
    try:
        doc = json.loads(text.decode("utf-8"), parse_constant=_refuse_constant)
    except (UnicodeDecodeError, ValueError) as exc:
        raise MeshIOError(
            f"not valid glTF JSON ({str(exc).splitlines()[0]}); is it a glTF file?",
            path=str(path),
        ) from exc
    if not isinstance(doc, dict):
        raise MeshIOError(
            f"the glTF JSON is a {type(doc).__name__}, not an object; is it a glTF file?",
            path=str(path),
        )
    return doc


def _refuse_constant(name: str):
    raise ValueError(f"the JSON holds {name}, which glTF does not allow")


def _check_shape(doc: dict, path: Path) -> None:
    """Types of the top-level properties and of the indices envtool follows."""

    def bad(message: str) -> MeshIOError:
        return MeshIOError(f"malformed glTF: {message}", path=str(path))

    asset = doc.get("asset")
    if not isinstance(asset, dict) or not isinstance(asset.get("version"), str):
        raise bad("'asset.version' is missing; every glTF 2.0 file has it")
    if not asset["version"].startswith("2."):
        raise bad(f"asset.version is {asset['version']!r}; only glTF 2.0 is supported")
    for name in _ARRAYS:
        value = doc.get(name, [])
        if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
            raise bad(f"'{name}' must be a list of objects")
    for name in ("extensionsUsed", "extensionsRequired"):
        value = doc.get(name, [])
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise bad(f"'{name}' must be a list of strings")

    def index(value, array: str, where: str) -> None:
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad(f"{where} must be an index into '{array}'; got {value!r}")
        if not 0 <= value < len(doc.get(array, [])):
            raise bad(f"{where} = {value} is out of range ({len(doc.get(array, []))} {array})")

    if "scene" in doc:
        index(doc["scene"], "scenes", "'scene'")
    for i, scene in enumerate(doc.get("scenes", [])):
        for k in _list(scene.get("nodes", []), f"scenes[{i}].nodes", bad):
            index(k, "nodes", f"scenes[{i}].nodes")
    for i, node in enumerate(doc.get("nodes", [])):
        for k in _list(node.get("children", []), f"nodes[{i}].children", bad):
            index(k, "nodes", f"nodes[{i}].children")
        for name, array in (("mesh", "meshes"), ("skin", "skins"), ("camera", "cameras")):
            if name in node:
                index(node[name], array, f"nodes[{i}].{name}")
    for i, mesh in enumerate(doc.get("meshes", [])):
        for j, prim in enumerate(_list(mesh.get("primitives"), f"meshes[{i}].primitives", bad)):
            where = f"meshes[{i}].primitives[{j}]"
            if not isinstance(prim, dict) or not isinstance(prim.get("attributes"), dict):
                raise bad(f"{where} has no 'attributes' object")
            for name, k in prim["attributes"].items():
                index(k, "accessors", f"{where}.attributes.{name}")
            if "indices" in prim:
                index(prim["indices"], "accessors", f"{where}.indices")
            if "material" in prim:
                index(prim["material"], "materials", f"{where}.material")
            for t, target in enumerate(_list(prim.get("targets", []), f"{where}.targets", bad)):
                if not isinstance(target, dict):
                    raise bad(f"{where}.targets[{t}] must be an object")
                for name, k in target.items():
                    index(k, "accessors", f"{where}.targets[{t}].{name}")
    for i, acc in enumerate(doc.get("accessors", [])):
        if "bufferView" in acc:
            index(acc["bufferView"], "bufferViews", f"accessors[{i}].bufferView")
    for i, view in enumerate(doc.get("bufferViews", [])):
        index(view.get("buffer"), "buffers", f"bufferViews[{i}].buffer")
    for i, image in enumerate(doc.get("images", [])):
        if "bufferView" in image:
            index(image["bufferView"], "bufferViews", f"images[{i}].bufferView")
    for i, texture in enumerate(doc.get("textures", [])):
        for name, array in (("source", "images"), ("sampler", "samplers")):
            if name in texture:
                index(texture[name], array, f"textures[{i}].{name}")
    for i, material in enumerate(doc.get("materials", [])):
        for where, info in _texture_infos(material, f"materials[{i}]"):
            index(info.get("index"), "textures", f"{where}.index")


def _texture_infos(value, where: str):
    """``(where, textureInfo)`` of every ``...Texture`` object in a material (extensions too)."""
    if isinstance(value, dict):
        for key, item in value.items():
            if key.endswith("Texture") and isinstance(item, dict):
                yield f"{where}.{key}", item
            elif isinstance(item, dict):
                yield from _texture_infos(item, f"{where}.{key}")


def _list(value, where: str, bad) -> list:
    if not isinstance(value, list):
        raise bad(f"'{where}' must be a list")
    return value


def resolve_uri(uri, folder: Path, path: Path, what: str) -> bytes | Path:
    """The bytes of a ``data:`` URI, or the file a relative URI names inside ``folder``."""
    if not isinstance(uri, str):
        raise MeshIOError(f"the {what} uri must be a string; got {uri!r}", path=str(path))
    if uri.startswith("data:"):
        head, sep, payload = uri.partition(",")
        if not sep or not head.endswith(";base64"):
            raise MeshIOError(
                f"the {what} has a data URI that is not base64 ('data:...;base64,...')",
                path=str(path),
            )
        try:
            return base64.b64decode(payload, validate=True)
        except (binascii.Error, ValueError) as exc:
            raise MeshIOError(
                f"the {what} has a malformed base64 data URI ({exc})", path=str(path)
            ) from exc
    name = unquote(uri)
    if ":" in name.split("/", 1)[0] or name.startswith(("/", "\\")) or os.path.isabs(name):
        raise MeshIOError(
            f"the {what} uri {uri!r} is absolute or has a scheme; only paths inside the "
            "model's folder are read",
            path=str(path),
        )
    root = folder.resolve()
    target = (root / name).resolve()
    if target != root and root not in target.parents:
        raise MeshIOError(
            f"the {what} uri {uri!r} leaves the model's folder; only files inside it are read",
            path=str(path),
        )
    if not target.is_file():
        raise MeshIOError(f"the {what} file {uri!r} it refers to is missing", path=str(path))
    return target


def read_document(path: str | os.PathLike) -> GltfDocument:
    """Read a ``.gltf`` or ``.glb`` file with its buffers.

    Raises
    ------
    MeshIOError
        One line naming the file: missing or unreadable, not glTF 2.0, malformed
        JSON or shape, a buffer shorter than declared, a URI outside the model's
        folder, or geometry compressed with Draco or meshopt (decompress it first,
        e.g. ``gltf-transform copy``).
    """
    path = Path(os.fspath(path))
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MeshIOError(
            f"cannot read the file ({exc.strerror}); check the path", path=str(path)
        ) from exc
    if data[:4] == b"glTF":
        doc, chunk = _parse_glb(data, path)
    else:
        doc, chunk = _parse_json(data, path), None
    _check_shape(doc, path)
    required = set(doc.get("extensionsRequired", [])) | set(doc.get("extensionsUsed", []))
    for name in _COMPRESSION_EXTENSIONS:
        if name in required:
            raise MeshIOError(
                f"the geometry is compressed with {name}, which envtool does not decode; "
                "decompress it first (gltf-transform copy IN OUT)",
                path=str(path),
            )
    buffers = []
    for i, buf in enumerate(doc.get("buffers", [])):
        length = buf.get("byteLength")
        if isinstance(length, bool) or not isinstance(length, int) or length < 0:
            raise MeshIOError(f"buffers[{i}].byteLength is not a size", path=str(path))
        if "uri" not in buf:
            if i != 0 or chunk is None:
                raise MeshIOError(
                    f"buffer {i} has no uri and there is no GLB binary chunk", path=str(path)
                )
            content = chunk
        else:
            found = resolve_uri(buf["uri"], path.parent, path, f"buffer {i}")
            content = found if isinstance(found, bytes) else found.read_bytes()
        if len(content) < length:
            raise MeshIOError(
                f"buffer {i} holds {len(content)} bytes but declares {length}; the file is "
                "truncated",
                path=str(path),
            )
        buffers.append(bytes(content[:length]))
    image_files = {}
    for i, image in enumerate(doc.get("images", [])):
        if "uri" in image and not str(image["uri"]).startswith("data:"):
            image_files[i] = resolve_uri(image["uri"], path.parent, path, f"image {i}")
        elif "uri" in image:
            resolve_uri(image["uri"], path.parent, path, f"image {i}")
    for i, view in enumerate(doc.get("bufferViews", [])):
        start, size = view.get("byteOffset", 0), view.get("byteLength")
        ints = all(isinstance(v, int) and not isinstance(v, bool) for v in (start, size))
        if not ints or start < 0 or size < 0 or start + size > len(buffers[view["buffer"]]):
            raise MeshIOError(
                f"bufferViews[{i}] runs past the end of buffer {view['buffer']}", path=str(path)
            )
    return GltfDocument(json=doc, buffers=buffers, image_files=image_files, path=path)


def view_bytes(document: GltfDocument, index: int) -> bytes:
    """The bytes of buffer view ``index``."""
    view = document.json["bufferViews"][index]
    start = view.get("byteOffset", 0)
    return document.buffers[view["buffer"]][start : start + view["byteLength"]]


def _pack(document: GltfDocument, embed_images: bool) -> tuple[dict, bytes]:
    """A copy of the JSON whose buffer views all point into one new buffer 0."""
    doc = copy.deepcopy(document.json)
    blob = bytearray()
    views = doc.get("bufferViews", [])
    for i, view in enumerate(views):
        data = view_bytes(document, i)
        blob += b"\0" * (-len(blob) % 4)
        view["buffer"] = 0
        view["byteOffset"] = len(blob)
        if view["byteOffset"] == 0:
            del view["byteOffset"]
        blob += data
    if embed_images:
        for i, image in enumerate(doc.get("images", [])):
            if "uri" not in image:
                continue
            if i in document.image_files:
                data = document.image_files[i].read_bytes()
            else:
                data = resolve_uri(image["uri"], document.path.parent, document.path, "image")
                if isinstance(data, Path):  # a file beside the model (not a data URI)
                    data = data.read_bytes()
            mime = image.get("mimeType") or _mime_type(data)
            blob += b"\0" * (-len(blob) % 4)
            views.append({"buffer": 0, "byteOffset": len(blob), "byteLength": len(data)})
            blob += data
            del image["uri"]
            image["bufferView"] = len(views) - 1
            image["mimeType"] = mime
        if views:
            doc["bufferViews"] = views
    blob += b"\0" * (-len(blob) % 4)
    if blob:
        buffer = {"byteLength": len(blob)}
        old = document.json.get("buffers", [])
        for key in ("name", "extras", "extensions"):
            if old and key in old[0]:
                buffer[key] = copy.deepcopy(old[0][key])
        doc["buffers"] = [buffer]
    else:
        doc.pop("buffers", None)
    return doc, bytes(blob)


def _mime_type(data: bytes) -> str:
    if data[:8] == b"\x89PNG\r\n\x1a\n":
        return "image/png"
    if data[:3] == b"\xff\xd8\xff":
        return "image/jpeg"
    if data[:4] == b"RIFF" and data[8:12] == b"WEBP":
        return "image/webp"
    if data[4:12] == b"ftypavif":
        return "image/avif"
    return "application/octet-stream"


def _dumps(doc: dict, **kwargs) -> str:
    try:
        return json.dumps(doc, allow_nan=False, ensure_ascii=False, **kwargs)
    except ValueError as exc:
        raise MeshIOError(
            "the glTF would hold NaN or infinity (a non-finite value in the JSON); fix the "
            "input or use --fix-nonfinite"
        ) from exc


def write_document(document: GltfDocument, path: str | os.PathLike) -> list[Path]:
    """Write ``document`` to ``path`` (``.glb`` or ``.gltf``, by extension), atomically.

    Returns the files written (the model, then any images copied beside a ``.gltf``).

    Raises
    ------
    MeshIOError
        Unknown extension, folder missing or not writable, a write failing (the
        previous file is kept), or an image that would be copied onto an input.
    """
    path = Path(os.fspath(path))
    ext = path.suffix.lower()
    if ext not in GLTF_EXTENSIONS:
        raise MeshIOError(
            f"the output must end in .glb or .gltf; got {ext or '(no extension)'!r}",
            path=str(path),
        )
    doc, blob = _pack(document, embed_images=ext == ".glb")
    copies: list[tuple[Path, Path]] = []
    if ext == ".gltf":
        if blob:
            doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + base64.b64encode(
                blob
            ).decode("ascii")
        out_folder = path.parent.resolve()
        for index, source in sorted(document.image_files.items()):
            uri = doc["images"][index]["uri"]
            destination = out_folder / unquote(uri)
            if destination.resolve() != source.resolve():
                copies.append((source, destination))
        content = (_dumps(doc, indent=2) + "\n").encode("utf-8")
    else:
        text = _dumps(doc, separators=(",", ":")).encode("utf-8")
        text += b" " * (-len(text) % 4)
        total = 12 + 8 + len(text) + (8 + len(blob) if blob else 0)
        content = struct.pack("<III", _GLB_MAGIC, 2, total)
        content += struct.pack("<II", len(text), _CHUNK_JSON) + text
        if blob:
            content += struct.pack("<II", len(blob), _CHUNK_BIN) + blob
    inputs = [document.path, *document.image_files.values()]
    refuse_overwriting_inputs([path, *(d for _, d in copies)], inputs)
    for _, destination in copies:
        if not destination.parent.is_dir():
            destination.parent.mkdir(parents=True, exist_ok=True)
    written = []
    for source, destination in copies:
        data = source.read_bytes()
        if destination.is_file() and destination.read_bytes() == data:
            continue
        _write_bytes(destination, data)
        written.append(destination)
    _write_bytes(path, content)
    return [path, *written]


def _write_bytes(path: Path, content: bytes) -> None:
    with atomic_path(path, error_class=MeshIOError) as tmp:
        try:
            with open(tmp, "wb") as handle:
                handle.write(content)
        except OSError as exc:
            raise MeshIOError(
                f"could not write the file ({exc.strerror}); check the free space and permissions",
                path=str(path),
            ) from exc
        if os.path.getsize(tmp) != len(content):
            raise MeshIOError("the file was written short; check the free space", path=str(path))
