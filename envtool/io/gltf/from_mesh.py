"""glTF documents built from mesh files: OBJ with its ``.mtl``, PLY and OFF.

OBJ is parsed here (Wavefront, *Advanced Visualizer* manual, appendix B): ``v``,
``vt``, ``vn``, faces of any number of corners (triangulated as fans, in order),
negative (relative) indices, ``usemtl`` (one primitive per material, in order of
first use) and ``mtllib``. Index 0 and indices past the end are refused with the
line number. Text is UTF-8 (with or without a byte-order mark), UTF-16 with a
byte-order mark, or Latin-1. A material's normal map (``norm``, ``map_Bump`` or
``bump``, with ``-bm`` as the normal scale) becomes its ``normalTexture``, its
``map_Kd`` the base colour texture, ``Kd`` and ``d`` the base colour factor.
PLY and OFF go through :func:`envtool.io.meshes.load_mesh`.
"""

from __future__ import annotations

import os
from pathlib import Path
from urllib.parse import quote

import numpy as np

from envtool.errors import InvalidInputError, MeshIOError
from envtool.io.gltf.accessors import add_accessor
from envtool.io.gltf.document import GltfDocument, resolve_uri

__all__ = ["MESH_FILE_EXTENSIONS", "read_mesh_document", "read_obj_document"]

MESH_FILE_EXTENSIONS = (".obj", ".ply", ".off")
_IMAGE_TYPES = {".png": "image/png", ".jpg": "image/jpeg", ".jpeg": "image/jpeg"}
# map options and how many values follow each (Wavefront MTL, "Options for texture maps")
_MAP_OPTIONS = {
    "-bm": 1,
    "-boost": 1,
    "-texres": 1,
    "-imfchan": 1,
    "-blendu": 1,
    "-blendv": 1,
    "-cc": 1,
    "-clamp": 1,
    "-mm": 2,
    "-o": 3,
    "-s": 3,
    "-t": 3,
}


def _text(path: Path) -> str:
    data = path.read_bytes()
    if data[:2] in (b"\xff\xfe", b"\xfe\xff"):
        return data.decode("utf-16")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        return data.decode("latin-1")


def _map_file(tokens: list[str]) -> tuple[str | None, dict]:
    options, i = {}, 0
    while i < len(tokens) and tokens[i] in _MAP_OPTIONS:
        n = _MAP_OPTIONS[tokens[i]]
        options[tokens[i]] = tokens[i + 1 : i + 1 + n]
        i += 1 + n
    name = " ".join(tokens[i:])
    return (name or None), options


def _read_mtl(path: Path, obj_path: Path) -> dict:
    materials: dict[str, dict] = {}
    current = None
    for line in _text(path).splitlines():
        tokens = line.strip().split()
        if not tokens or tokens[0].startswith("#"):
            continue
        key, rest = tokens[0], tokens[1:]
        if key == "newmtl":
            current = materials.setdefault(" ".join(rest), {})
        elif current is None:
            continue
        elif key in ("Kd", "d") and rest:
            try:
                current[key] = [float(x) for x in rest[:3]]
            except ValueError:
                continue
        elif key in ("map_Kd", "norm", "map_Bump", "bump", "map_bump"):
            name, options = _map_file(rest)
            if name:
                current.setdefault("normal" if key != "map_Kd" else "color", (name, options))
    return materials


def _image(document: GltfDocument, name: str, folder: Path, cache: dict) -> int | None:
    """Texture index of an image file of the MTL (confined to the model's folder)."""
    name = name.replace("\\", "/")
    if name in cache:
        return cache[name]
    ext = Path(name).suffix.lower()
    if ext not in _IMAGE_TYPES:
        cache[name] = None
        return None
    target = resolve_uri(quote(name), folder, document.path, "texture")
    doc = document.json
    doc.setdefault("images", []).append({"uri": quote(name), "mimeType": _IMAGE_TYPES[ext]})
    document.image_files[len(doc["images"]) - 1] = target
    doc.setdefault("textures", []).append({"source": len(doc["images"]) - 1})
    cache[name] = len(doc["textures"]) - 1
    return cache[name]


def _index(token: str, count: int, line: int, path: Path, what: str) -> int:
    try:
        i = int(token)
    except ValueError as exc:
        raise MeshIOError(f"line {line}: {token!r} is not a {what} index", path=str(path)) from exc
    if i == 0:
        raise MeshIOError(f"line {line}: {what} index 0 (OBJ indices start at 1)", path=str(path))
    resolved = i - 1 if i > 0 else count + i
    if not 0 <= resolved < count:
        raise MeshIOError(
            f"line {line}: {what} index {i} refers to one that does not exist ({count} so far)",
            path=str(path),
        )
    return resolved


def read_obj_document(path: str | os.PathLike) -> GltfDocument:
    """A glTF document of an OBJ file: one mesh, one primitive per material."""
    path = Path(os.fspath(path))
    v, vt, vn = [], [], []
    corners: list[tuple[int, int, int, int]] = []  # (material, v, vt, vn)
    material_names: list[str] = []
    current = -1
    libraries: list[str] = []
    for number, line in enumerate(_text(path).splitlines(), 1):
        tokens = line.split("#", 1)[0].split()
        if not tokens:
            continue
        key, rest = tokens[0], tokens[1:]
        try:
            if key == "v":
                v.append([float(x) for x in rest[:3]])
            elif key == "vt":
                vt.append([float(x) for x in (rest + ["0"])[:2]])
            elif key == "vn":
                vn.append([float(x) for x in rest[:3]])
        except ValueError as exc:
            raise MeshIOError(
                f"line {number}: {line.strip()[:40]!r} is not numbers", path=str(path)
            ) from exc
        if key in ("v", "vn") and len(rest) < 3 or key == "vt" and not rest:
            raise MeshIOError(f"line {number}: {key} needs more numbers", path=str(path))
        if key == "mtllib":
            libraries.append(" ".join(rest))
        elif key == "usemtl":
            name = " ".join(rest)
            if name not in material_names:
                material_names.append(name)
            current = material_names.index(name)
        elif key == "f":
            if len(rest) < 3:
                raise MeshIOError(f"line {number}: a face needs 3 corners or more", path=str(path))
            face = []
            for token in rest:
                parts = token.split("/")
                vi = _index(parts[0], len(v), number, path, "vertex")
                ti = (
                    _index(parts[1], len(vt), number, path, "texture")
                    if len(parts) > 1 and parts[1]
                    else -1
                )
                ni = (
                    _index(parts[2], len(vn), number, path, "normal")
                    if len(parts) > 2 and parts[2]
                    else -1
                )
                face.append((current, vi, ti, ni))
            for k in range(1, len(face) - 1):  # a fan, in the file's winding
                corners.extend((face[0], face[k], face[k + 1]))
    if not corners:
        raise MeshIOError("the OBJ has no faces", path=str(path))
    document = GltfDocument(
        json={"asset": {"version": "2.0", "generator": "envtool tangents"}}, buffers=[], path=path
    )
    materials = {}
    for library in libraries:
        try:
            found = resolve_uri(
                quote(library.replace("\\", "/")), path.parent, path, "material library"
            )
        except MeshIOError:
            continue  # a missing .mtl leaves the mesh without materials, as Blender does
        materials.update(_read_mtl(found, path))
    _build(document, np.asarray(corners, np.int64), v, vt, vn, material_names, materials)
    return document


def local_origin(positions: np.ndarray) -> np.ndarray:
    """A node translation that keeps float32 positions precise far from 0 (whole units)."""
    if positions.size == 0:
        return np.zeros(3)
    lo, hi = positions.min(axis=0), positions.max(axis=0)
    centre = 0.5 * (lo + hi)
    if float(np.max(np.abs(centre))) <= 16.0 * max(float(np.max(hi - lo)), 1e-30):
        return np.zeros(3)
    return np.round(centre)


def _build(document, corners, v, vt, vn, material_names, materials) -> None:
    from envtool.core.tangents.mesh import angle_weighted_normals, weld_rows

    doc = document.json
    positions = np.asarray(v, np.float64).reshape(-1, 3)
    uvs = np.asarray(vt, np.float64).reshape(-1, 2)
    normals = np.asarray(vn, np.float64).reshape(-1, 3)
    texture_cache: dict = {}
    material_index = {}
    origin = local_origin(positions[np.isfinite(positions).all(axis=1)])
    primitives = []
    for m in sorted(set(corners[:, 0].tolist()), key=lambda k: (k < 0, k)):
        mine = corners[corners[:, 0] == m][:, 1:]
        ids, count = weld_rows(mine.astype(np.float64))
        first = np.zeros(count, np.int64)
        first[ids[::-1]] = np.arange(len(ids) - 1, -1, -1)
        vertex = mine[first]
        faces = ids.reshape(-1, 3)
        p = positions[vertex[:, 0]]
        local = (p - origin).astype(np.float32)
        attributes = {"POSITION": add_accessor(document, local, target=34962, bounds=True)}
        smooth = angle_weighted_normals(p, faces)
        n = normals[np.maximum(vertex[:, 2], 0)] if len(normals) else smooth
        with np.errstate(invalid="ignore"):
            length = np.linalg.norm(n, axis=1, keepdims=True)
            usable = (vertex[:, 2:3] >= 0) & np.isfinite(length) & (length > 0)
            n = np.where(usable, n / np.where(usable, length, 1.0), smooth)
        attributes["NORMAL"] = add_accessor(document, n.astype(np.float32), target=34962)
        if (vertex[:, 1] >= 0).any():
            uv = np.where((vertex[:, 1] >= 0)[:, None], uvs[np.maximum(vertex[:, 1], 0)], 0.0)
            gltf_uv = np.stack([uv[:, 0], 1.0 - uv[:, 1]], axis=1).astype(np.float32)
            attributes["TEXCOORD_0"] = add_accessor(document, gltf_uv, target=34962)
        index_type = np.uint16 if count < 65535 else np.uint32
        prim = {
            "attributes": attributes,
            "indices": add_accessor(document, faces.reshape(-1).astype(index_type), target=34963),
            "mode": 4,
        }
        if m >= 0 and material_names[m] in materials:
            if m not in material_index:
                material_index[m] = _material(
                    document, material_names[m], materials[material_names[m]], texture_cache
                )
            prim["material"] = material_index[m]
        primitives.append(prim)
    doc["meshes"] = [{"primitives": primitives}]
    doc["nodes"] = [{"mesh": 0}]
    if np.any(origin != 0):
        doc["nodes"][0]["translation"] = [float(x) for x in origin]
    doc["scenes"] = [{"nodes": [0]}]
    doc["scene"] = 0


def _material(document, name, entry, cache) -> int:
    folder = document.path.parent
    colour = list(entry.get("Kd", [1.0, 1.0, 1.0])) + [entry.get("d", [1.0])[0]]
    pbr = {"baseColorFactor": [min(max(c, 0.0), 1.0) for c in colour], "metallicFactor": 0.0}
    material = {"name": name, "pbrMetallicRoughness": pbr}
    if "color" in entry:
        texture = _image(document, entry["color"][0], folder, cache)
        if texture is not None:
            pbr["baseColorTexture"] = {"index": texture}
    if "normal" in entry:
        file, options = entry["normal"]
        texture = _image(document, file, folder, cache)
        if texture is not None:
            material["normalTexture"] = {"index": texture}
            try:
                scale = float(options.get("-bm", ["1"])[0])
            except ValueError:
                scale = 1.0
            if scale != 1.0 and np.isfinite(scale):
                material["normalTexture"]["scale"] = scale
    document.json.setdefault("materials", []).append(material)
    return len(document.json["materials"]) - 1


def read_mesh_document(
    path: str | os.PathLike, *, unwrap: bool = False
) -> tuple[GltfDocument, bool]:
    """A document of a mesh file, and whether every primitive should get tangents.

    The second value is True when the file has no materials (nothing says which
    primitives are normal-mapped, so all are). Raises :class:`InvalidInputError`
    when the mesh has no UVs and ``unwrap`` is False.
    """
    from envtool.io.meshes import load_mesh, unwrap_uvs

    path = Path(os.fspath(path))
    if path.suffix.lower() == ".obj" and not unwrap:
        document = read_obj_document(path)
    else:
        mesh = load_mesh(path)
        if unwrap:
            mesh = unwrap_uvs(mesh)
        document = GltfDocument(
            json={"asset": {"version": "2.0", "generator": "envtool tangents"}},
            buffers=[],
            path=path,
        )
        corners = np.stack(
            [
                np.full(mesh.faces.size, -1),
                mesh.faces.reshape(-1),
                mesh.faces.reshape(-1),
                mesh.faces.reshape(-1)
                if mesh.normals is not None
                else np.full(mesh.faces.size, -1),
            ],
            axis=1,
        )
        if mesh.uvs is None:
            corners[:, 2] = -1
        uvs = [] if mesh.uvs is None else mesh.uvs
        normals = [] if mesh.normals is None else mesh.normals
        _build(document, corners, mesh.positions, uvs, normals, [], {})
    prims = [p for mesh in document.json["meshes"] for p in mesh["primitives"]]
    if not any("TEXCOORD_0" in p["attributes"] for p in prims):
        raise InvalidInputError(
            "the mesh has no texture coordinates, and tangents follow the UVs; add --unwrap "
            "to generate UVs with xatlas",
            path=str(path),
        )
    return document, not document.json.get("materials")
