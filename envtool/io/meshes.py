"""Triangle meshes in and out: OBJ, PLY, OFF and glTF 2.0 (.gltf/.glb).

Reading
-------
OBJ, PLY and OFF go through trimesh's format loaders (``trimesh.exchange``),
called directly so that none of trimesh's gaps get in the way:

* ``trimesh.load(..., process=False)`` builds a ``Trimesh`` whose cache forgets
  the file's vertex normals, and ``maintain_order=True`` merges OBJ corners by
  position index and so loses UV seams; the loader's own output keeps both.
* glTF: trimesh reads ``TEXCOORD_0`` only when the primitive has a material and
  drops ``TANGENT``. envtool reads glTF itself (:mod:`envtool.io.gltf`;
  :func:`read_gltf` is :func:`envtool.io.gltf.read_triangles`): every triangle
  primitive of the default scene, with node transforms applied.

UVs are returned with ``v`` up, trimesh's and MikkTSpace's convention: a glTF
``TEXCOORD_0`` ``(u, v)`` becomes ``(u, 1 - v)``; OBJ ``vt`` is already ``v`` up.
Triangle order and winding are those of the file.

Writing
-------
:func:`write_gltf` writes glTF 2.0 itself (trimesh can only write ``_TANGENT``):
one mesh, one primitive with ``POSITION``, ``NORMAL``, ``TANGENT`` (VEC4 float,
unit ``xyz``, ``w = +-1``), ``TEXCOORD_0`` and ``uint32`` indices, atomically and
byte for byte the same on every run.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from envtool.errors import MeshIOError

__all__ = [
    "MESH_EXTENSIONS",
    "GLTF_EXTENSIONS",
    "MeshData",
    "load_mesh",
    "unwrap_uvs",
    "read_gltf",
    "write_gltf",
    "split_corners",
]

MESH_EXTENSIONS = (".obj", ".ply", ".off", ".gltf", ".glb")
GLTF_EXTENSIONS = (".gltf", ".glb")


@dataclass
class MeshData:
    """A triangle mesh as envtool uses it.

    Attributes
    ----------
    positions : ndarray, shape ``(V, 3)``, float64
    normals : ndarray, shape ``(V, 3)``, float64, or None
        From the file; None when the file has none.
    uvs : ndarray, shape ``(V, 2)``, float64, or None
        ``v`` up. None when the file has none.
    faces : ndarray, shape ``(F, 3)``, int64
        Counter-clockwise triangles, in file order.
    path : str
    normals_source, uvs_source : str
        ``"file"``, ``"computed"`` (angle-weighted smooth normals),
        ``"xatlas"`` (generated UVs) or ``"none"``.
    """

    positions: np.ndarray
    normals: np.ndarray | None
    uvs: np.ndarray | None
    faces: np.ndarray
    path: str
    normals_source: str = "file"
    uvs_source: str = "file"


# ------------------------------------------------------------------------ reading


def load_mesh(path: str | os.PathLike) -> MeshData:
    """Read a triangle mesh: OBJ, PLY, OFF, glTF or GLB (chosen by extension).

    Raises
    ------
    MeshIOError
        Missing or unreadable file, unknown extension, no vertices, malformed
        content.
    """
    path = Path(os.fspath(path))
    ext = path.suffix.lower()
    if ext not in MESH_EXTENSIONS:
        raise MeshIOError(
            f"unknown mesh extension {ext or '(none)'!r}; use one of " + ", ".join(MESH_EXTENSIONS),
            path=str(path),
        )
    if not path.is_file():
        raise MeshIOError("no such file; check the path", path=str(path))
    try:
        if ext in GLTF_EXTENSIONS:
            mesh = _load_gltf_mesh(path)
        else:
            mesh = _load_trimesh(path, ext[1:])
    except MeshIOError:
        raise
    except Exception as exc:  # malformed files raise anything from the parsers
        raise MeshIOError(
            f"could not read the mesh ({type(exc).__name__}: {exc}); is it a valid "
            f"{ext[1:].upper()} file?",
            path=str(path),
        ) from exc
    if mesh.positions.shape[0] == 0 and mesh.faces.shape[0] == 0:
        raise MeshIOError("the file holds no vertices", path=str(path))
    if mesh.faces.size and (mesh.faces.min() < 0 or mesh.faces.max() >= len(mesh.positions)):
        raise MeshIOError("a face refers to a vertex that does not exist", path=str(path))
    return mesh


def _load_trimesh(path: Path, file_type: str) -> MeshData:
    from trimesh.exchange.load import mesh_loaders

    with open(path, "rb") as handle:
        loaded = mesh_loaders[file_type](handle, file_type=file_type, resolver=None)
    if "geometry" in loaded:  # OBJ: one entry per object/group, in file order
        parts = list(loaded["geometry"].values())
    else:
        parts = [loaded]
    positions, normals, uvs, faces = [], [], [], []
    offset = 0
    for part in parts:
        v = np.asarray(part.get("vertices", np.zeros((0, 3))), dtype=np.float64).reshape(-1, 3)
        f = np.asarray(part.get("faces", np.zeros((0, 3))), dtype=np.int64)
        if f.size and f.shape[1] != 3:
            raise MeshIOError("faces are not triangles after loading", path=str(path))
        f = f.reshape(-1, 3)
        vn = part.get("vertex_normals")
        visual = part.get("visual")
        uv = getattr(visual, "uv", None) if visual is not None else None
        positions.append(v)
        normals.append(None if vn is None else np.asarray(vn, dtype=np.float64).reshape(-1, 3))
        uvs.append(None if uv is None else np.asarray(uv, dtype=np.float64).reshape(-1, 2))
        faces.append(f + offset)
        offset += len(v)
    return _combine(path, positions, normals, uvs, faces)


def _combine(path, positions, normals, uvs, faces) -> MeshData:
    has_normals = all(
        n is not None and len(n) == len(p) for n, p in zip(normals, positions, strict=True)
    )
    has_uvs = all(u is not None and len(u) == len(p) for u, p in zip(uvs, positions, strict=True))
    return MeshData(
        positions=np.concatenate(positions) if positions else np.zeros((0, 3)),
        normals=np.concatenate(normals) if has_normals and normals else None,
        uvs=np.concatenate(uvs) if has_uvs and uvs else None,
        faces=np.concatenate(faces) if faces else np.zeros((0, 3), np.int64),
        path=str(path),
        normals_source="file" if has_normals and normals else "none",
        uvs_source="file" if has_uvs and uvs else "none",
    )


# ------------------------------------------------------------------- glTF reader


def read_gltf(path: str | os.PathLike) -> list:
    """Every triangle primitive of a glTF file's default scene, in world space.

    The same as :func:`envtool.io.gltf.read_triangles` (the one glTF flattener),
    kept under this name for the callers that use it.
    """
    from envtool.io.gltf.flatten import read_triangles

    return read_triangles(path)


def _load_gltf_mesh(path: Path) -> MeshData:
    prims = read_gltf(path)
    if not prims:
        raise MeshIOError("the file has no triangle primitives", path=str(path))
    positions, normals, uvs, faces = [], [], [], []
    offset = 0
    for prim in prims:
        p = prim.attributes["POSITION"]
        positions.append(p)
        normals.append(prim.attributes.get("NORMAL"))
        uv = prim.attributes.get("TEXCOORD_0")
        if uv is not None:
            uv = np.stack([uv[:, 0], 1.0 - uv[:, 1]], axis=1)  # glTF v down -> v up
        uvs.append(uv)
        faces.append(prim.faces + offset)
        offset += len(p)
    return _combine(path, positions, normals, uvs, faces)


# -------------------------------------------------------------------------- xatlas


def unwrap_uvs(mesh: MeshData) -> MeshData:
    """Generate UVs with xatlas; vertices are split along the new chart seams.

    Triangle order and winding are kept (checked). Normals follow their
    vertices. Returns a new :class:`MeshData` with ``uvs_source="xatlas"``.
    """
    import xatlas

    if mesh.faces.shape[0] == 0:
        return mesh
    vmapping, indices, uvs = xatlas.parametrize(
        mesh.positions.astype(np.float32), mesh.faces.astype(np.uint32)
    )
    indices = indices.astype(np.int64)
    vmapping = vmapping.astype(np.int64)
    if indices.shape != mesh.faces.shape or not np.array_equal(vmapping[indices], mesh.faces):
        raise MeshIOError(
            "xatlas changed the triangle order; cannot unwrap this mesh", path=mesh.path
        )
    return MeshData(
        positions=mesh.positions[vmapping],
        normals=None if mesh.normals is None else mesh.normals[vmapping],
        uvs=np.asarray(uvs, dtype=np.float64),
        faces=indices,
        path=mesh.path,
        normals_source=mesh.normals_source,
        uvs_source="xatlas",
    )


# ------------------------------------------------------------------------ writing


def split_corners(*corner_arrays: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`envtool.core.tangents.mesh.split_corners` (welding lives in the core)."""
    from envtool.core.tangents.mesh import split_corners as weld

    return weld(*corner_arrays)


def write_gltf(
    path: str | os.PathLike,
    positions: np.ndarray,
    normals: np.ndarray,
    uvs: np.ndarray,
    tangents: np.ndarray,
    faces: np.ndarray,
    *,
    generator: str = "envtool",
) -> dict:
    """Write one triangle mesh as glTF 2.0 with a real ``TANGENT`` attribute.

    Parameters
    ----------
    path : str or os.PathLike
        ``.glb`` (binary) or ``.gltf`` (JSON with the buffer embedded as a
        base64 data URI, so that the result is one file).
    positions : ndarray, shape ``(V, 3)``, float
        Object space. Far from the origin (centre beyond 16 extents) the
        rounded centre goes into the node's ``translation`` and the stored
        float32 positions are relative to it, so that millimetre features at
        1e5 survive.
    normals : ndarray, shape ``(V, 3)``
        Unit normals (normalised again in float32).
    uvs : ndarray, shape ``(V, 2)``
        ``v`` up; written as glTF ``TEXCOORD_0 = (u, 1 - v)``.
    tangents : ndarray, shape ``(V, 4)``
        Unit ``xyz`` and ``w = +-1``, written as they are (glTF's convention with
        ``v`` up UVs, as Blender's exporter writes them).
    faces : ndarray of int, shape ``(F, 3)``

    Returns
    -------
    dict
        The glTF JSON document written.

    Raises
    ------
    MeshIOError
        Unknown extension, folder missing or not writable.
    """
    from envtool.core.tangents.mesh import tangent32, unit32
    from envtool.io.gltf import GltfDocument, add_accessor, read_document, write_document
    from envtool.io.gltf.from_mesh import local_origin

    path = Path(os.fspath(path))
    if path.suffix.lower() not in GLTF_EXTENSIONS:
        ext = path.suffix.lower()
        raise MeshIOError(
            f"the output must be .glb or .gltf; got {ext or '(no extension)'!r}",
            path=str(path),
        )
    positions = np.asarray(positions, dtype=np.float64)
    origin = local_origin(positions)
    uv = np.asarray(uvs, dtype=np.float64)
    document = GltfDocument(
        json={"asset": {"version": "2.0", "generator": generator}},
        buffers=[],
        path=path.with_name(path.name + ".source"),
    )
    attributes = {
        "POSITION": add_accessor(
            document, (positions - origin).astype(np.float32), target=34962, bounds=True
        ),
        "NORMAL": add_accessor(document, unit32(normals), target=34962),
        "TANGENT": add_accessor(document, tangent32(tangents), target=34962),
        "TEXCOORD_0": add_accessor(
            document, np.stack([uv[:, 0], 1.0 - uv[:, 1]], axis=1).astype(np.float32), target=34962
        ),
    }
    indices = np.asarray(faces, dtype=np.uint32).reshape(-1)
    node: dict = {"mesh": 0}
    if np.any(origin != 0):
        node["translation"] = [float(x) for x in origin]
    document.json.update(
        {
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [node],
            "meshes": [
                {
                    "primitives": [
                        {
                            "attributes": attributes,
                            "indices": add_accessor(document, indices, target=34963),
                            "mode": 4,
                        }
                    ]
                }
            ],
        }
    )
    write_document(document, path)
    return read_document(path).json
