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


def _rows(rows: list, lines: list, width: int, key: str, path: Path) -> np.ndarray:
    """``(n, width)`` floats of the ``v``/``vt``/``vn`` rows; one line for a bad one."""
    if not rows:
        return np.zeros((0, width))
    try:
        return np.array(rows, dtype=np.float64).reshape(len(rows), width)
    except ValueError:
        for row, number in zip(rows, lines, strict=True):
            if len(row) < width:
                raise MeshIOError(
                    f"line {number}: {key} needs more numbers", path=str(path)
                ) from None
            try:
                [float(x) for x in row]
            except ValueError as exc:
                raise MeshIOError(
                    f"line {number}: {key} {' '.join(row)[:40]!r} is not numbers", path=str(path)
                ) from exc
        raise


_MISSING = -(2**62)  # stands for an empty field ("v//vn"): no real index is this


def _corner_columns(tokens: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """``(n, 3)`` int64 (v, vt, vn) of every corner token, and where each is given.

    When every token has the same shape (the usual file) the numbers are parsed in
    one pass by numpy; otherwise token by token. Raises ValueError for a bad token.
    """
    n = len(tokens)
    slashes = np.fromiter(map(_count_slashes, tokens), dtype=np.int64, count=n)
    width = int(slashes[0]) + 1 if n else 1
    values = None
    if n and width <= 3 and (slashes == width - 1).all():
        text = " ".join(tokens).replace("//", f"/{_MISSING}/").replace("/", " ")
        try:
            flat = np.fromstring(text, dtype=np.int64, sep=" ")
        except ValueError:
            flat = None
        if flat is not None and flat.size == n * width:
            values = flat.reshape(n, width)
    if values is None:  # mixed shapes, or something to report
        rows = []
        for token in tokens:
            parts = token.split("/")
            if not 1 <= len(parts) <= 3 or not parts[0]:
                raise ValueError(token)
            rows.append([int(x) if x else _MISSING for x in parts] + [_MISSING] * (3 - len(parts)))
        values = np.asarray(rows, dtype=np.int64).reshape(n, 3)
    if values.shape[1] < 3:
        pad = np.full((n, 3 - values.shape[1]), _MISSING, dtype=np.int64)
        values = np.concatenate([values, pad], axis=1)
    return values, values != _MISSING


def _count_slashes(token: str) -> int:
    return token.count("/")


def _resolve(values, given, so_far, total, corner_line, what, path, required):
    """0-based indices (-1 where not given): negatives count back from the rows so far."""
    if required and not given.all():
        raise MeshIOError(
            f"line {corner_line[np.flatnonzero(~given)[0]]}: a face corner has no {what} index",
            path=str(path),
        )
    zero = given & (values == 0)
    if zero.any():
        raise MeshIOError(
            f"line {corner_line[np.flatnonzero(zero)[0]]}: {what} index 0 (OBJ indices start at 1)",
            path=str(path),
        )
    resolved = np.where(values > 0, values - 1, so_far + values)
    bad = given & ((resolved < 0) | (resolved >= total))
    if bad.any():
        i = np.flatnonzero(bad)[0]
        raise MeshIOError(
            f"line {corner_line[i]}: {what} index {values[i]} refers to one that does not exist "
            f"({total} in the file)",
            path=str(path),
        )
    return np.where(given, resolved, -1)


def read_obj_document(path: str | os.PathLike) -> GltfDocument:
    """A glTF document of an OBJ file: one mesh, one primitive per material."""
    path = Path(os.fspath(path))
    rows = {"v": [], "vt": [], "vn": []}
    row_lines = {"v": [], "vt": [], "vn": []}
    face_tokens: list[str] = []
    face_size, face_line, face_material, face_counts = [], [], [], []
    material_names: list[str] = []
    current = -1
    libraries: list[str] = []
    for number, line in enumerate(_text(path).splitlines(), 1):
        tokens = line.split("#", 1)[0].split() if "#" in line else line.split()
        if not tokens:
            continue
        key = tokens[0]
        if key in rows:
            rows[key].append((tokens[1:] + ["0"])[:2] if key == "vt" else tokens[1:4])
            row_lines[key].append(number)
            if len(tokens) < 2:
                raise MeshIOError(f"line {number}: {key} needs more numbers", path=str(path))
        elif key == "f":
            if len(tokens) < 4:
                raise MeshIOError(f"line {number}: a face needs 3 corners or more", path=str(path))
            face_tokens.extend(tokens[1:])
            face_size.append(len(tokens) - 1)
            face_line.append(number)
            face_material.append(current)
            face_counts.append((len(rows["v"]), len(rows["vt"]), len(rows["vn"])))
        elif key == "mtllib":
            libraries.append(" ".join(tokens[1:]))
        elif key == "usemtl":
            name = " ".join(tokens[1:])
            if name not in material_names:
                material_names.append(name)
            current = material_names.index(name)
    if not face_size:
        raise MeshIOError("the OBJ has no faces", path=str(path))
    v = _rows(rows["v"], row_lines["v"], 3, "v", path)
    vt = _rows(rows["vt"], row_lines["vt"], 2, "vt", path)
    vn = _rows(rows["vn"], row_lines["vn"], 3, "vn", path)
    size = np.asarray(face_size, np.int64)
    face_of_corner = np.repeat(np.arange(size.size), size)
    corner_line = np.asarray(face_line, np.int64)[face_of_corner]
    counts = np.asarray(face_counts, np.int64)[face_of_corner]
    try:
        values, given = _corner_columns(face_tokens)
    except ValueError as exc:
        bad = next(i for i, t in enumerate(face_tokens) if not _is_corner(t))
        raise MeshIOError(
            f"line {corner_line[bad]}: {face_tokens[bad][:40]!r} is not a face corner "
            "(v, v/vt, v//vn or v/vt/vn)",
            path=str(path),
        ) from exc
    columns = [
        _resolve(values[:, f], given[:, f], counts[:, f], total, corner_line, what, path, f == 0)
        for f, (what, total) in enumerate(
            (("vertex", len(v)), ("texture", len(vt)), ("normal", len(vn)))
        )
    ]
    # fans (0, k, k + 1) in the file's winding: a triangle keeps its corners
    start = np.cumsum(size) - size
    tri_face = np.repeat(np.arange(size.size), size - 2)
    k = np.arange(tri_face.size) - np.repeat(np.cumsum(size - 2) - (size - 2), size - 2) + 1
    first = start[tri_face]
    corner = np.stack([first, first + k, first + k + 1], axis=1).reshape(-1)
    material = np.asarray(face_material, np.int64)[face_of_corner]
    corners = np.stack([material[corner], *(c[corner] for c in columns)], axis=1)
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
    _build(document, corners, v, vt, vn, material_names, materials)
    return document


def _is_corner(token: str) -> bool:
    try:
        _corner_columns([token])
    except ValueError:
        return False
    return True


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
        with np.errstate(over="ignore"):  # beyond float32 becomes inf: refused by the checks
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
