"""A glTF scene flattened to world-space triangle primitives (for ``check`` and ``preview``)."""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from envtool.io.gltf.accessors import accessor_raw, accessor_values
from envtool.io.gltf.document import GltfDocument, read_document

__all__ = [
    "GltfPrimitive",
    "check_attributes",
    "node_matrix",
    "normal_texture_uv",
    "read_triangles",
    "scene_nodes",
    "triangle_indices",
]

_MAX_DEPTH = 256


@dataclass
class GltfPrimitive:
    """One triangle primitive of a glTF scene, in world space.

    Attributes
    ----------
    attributes : dict of str to ndarray
        ``POSITION`` ``(V, 3)``, ``NORMAL``, ``TANGENT`` ``(V, 4)``, ``TEXCOORD_n``
        ``(V, 2)`` as stored (glTF ``v`` down), float64, normalised integers
        mapped to floats. Positions, normals and tangents have the node's world
        transform applied.
    faces : ndarray, shape ``(F, 3)``, int64
    has_material : bool
    mesh, primitive : int
        Where it comes from in the document.
    needs_tangents : bool
        Its material has a map read in tangent space (a normal texture, a clearcoat
        normal texture, anisotropy): what ``envtool tangents`` gives TANGENT.
    """

    attributes: dict
    faces: np.ndarray
    has_material: bool
    mesh: int = 0
    primitive: int = 0
    needs_tangents: bool = False


def node_matrix(node: dict) -> np.ndarray:
    """The local 4x4 matrix of a node: ``matrix`` (column-major) or ``T R S``."""
    if "matrix" in node:
        m = np.asarray(node["matrix"], dtype=np.float64)
        if m.shape != (16,):
            raise ValueError("a node matrix must have 16 numbers")
        return m.reshape(4, 4).T
    t = np.asarray(node.get("translation", [0, 0, 0]), dtype=np.float64).reshape(3)
    x, y, z, w = np.asarray(node.get("rotation", [0, 0, 0, 1]), dtype=np.float64).reshape(4)
    s = np.asarray(node.get("scale", [1, 1, 1]), dtype=np.float64).reshape(3)
    r = np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )
    m = np.eye(4)
    m[:3, :3] = r * s[None, :]
    m[:3, 3] = t
    return m


def scene_nodes(document: GltfDocument) -> list[tuple[int, np.ndarray]]:
    """``(node, world matrix)`` for every node of the default scene, depth first.

    Without ``scenes`` every root node is visited. Raises :class:`MeshIOError` for a
    cycle or a node with non-numeric or non-finite transforms.
    """
    doc = document.json
    nodes = doc.get("nodes", [])
    scenes = doc.get("scenes", [])
    if scenes:
        roots = scenes[doc.get("scene", 0)].get("nodes", [])
    else:
        children = {c for node in nodes for c in node.get("children", [])}
        roots = [i for i in range(len(nodes)) if i not in children]
    out = []
    stack = [(root, np.eye(4), 0) for root in reversed(roots)]
    while stack:
        index, parent, depth = stack.pop()
        if depth > _MAX_DEPTH:
            raise document.fail(f"the node hierarchy is deeper than {_MAX_DEPTH} (a cycle?)")
        try:
            world = parent @ node_matrix(nodes[index])
        except (TypeError, ValueError) as exc:
            raise document.fail(f"nodes[{index}] has a malformed transform ({exc})") from exc
        if not np.isfinite(world).all():
            raise document.fail(f"nodes[{index}] has a non-finite transform (NaN or infinity)")
        out.append((index, world))
        for child in reversed(nodes[index].get("children", [])):
            stack.append((child, world, depth + 1))
    return out


def triangle_indices(document: GltfDocument, prim: dict, n_vertices: int) -> np.ndarray:
    """``(F, 3)`` int64 triangles of a ``mode`` 4 primitive, checked against ``n_vertices``."""
    if "indices" in prim:
        flat = accessor_raw(document, prim["indices"]).reshape(-1).astype(np.int64)
    else:
        flat = np.arange(n_vertices, dtype=np.int64)
    if flat.size % 3:
        raise document.fail(
            f"a triangle primitive has {flat.size} indices, not a multiple of 3; the file is "
            "malformed"
        )
    if flat.size and (flat.min() < 0 or flat.max() >= n_vertices):
        raise document.fail(
            f"an index ({int(flat.max())}) refers to a vertex that does not exist "
            f"({n_vertices} vertices)"
        )
    return flat.reshape(-1, 3)


_WIDTH_OF = {"POSITION": 3, "NORMAL": 3, "TANGENT": 4}


def check_attributes(
    document: GltfDocument, prim: dict, where: str, *, replaced: tuple[str, ...] = ()
) -> int:
    """The vertex count of a primitive; one-line error for a wrong type or count.

    ``POSITION`` and ``NORMAL`` must be VEC3, ``TANGENT`` VEC4, ``TEXCOORD_n`` VEC2,
    and every attribute as long as ``POSITION`` (glTF 2.0, section 3.7.2.1).
    Attributes named in ``replaced`` (about to be rewritten) are not checked.
    """
    accessors = document.json.get("accessors", [])
    attributes = prim["attributes"]
    if "POSITION" not in attributes:
        raise document.fail(f"{where} has no POSITION")
    count = accessors[attributes["POSITION"]].get("count")
    for name, index in attributes.items():
        if name in replaced:
            continue
        acc = accessors[index]
        width = _WIDTH_OF.get(name, 2 if name.startswith("TEXCOORD_") else None)
        kind = acc.get("type")
        if width is not None and kind != {2: "VEC2", 3: "VEC3", 4: "VEC4"}[width]:
            raise document.fail(
                f"{where}.attributes.{name} is {kind}; glTF requires "
                f"{ {2: 'VEC2', 3: 'VEC3', 4: 'VEC4'}[width] }"
            )
        if acc.get("count") != count:
            raise document.fail(
                f"{where}.attributes.{name} has {acc.get('count')} elements but POSITION has "
                f"{count}; every attribute needs one value per vertex"
            )
    return count


def normal_texture_uv(doc: dict, prim: dict) -> tuple[int, dict | None] | None:
    """``(texCoord, KHR_texture_transform or None)`` of the map that needs tangents, or None.

    The material's ``normalTexture``; else the ``clearcoatNormalTexture`` of
    ``KHR_materials_clearcoat``; else ``(0, None)`` for ``KHR_materials_anisotropy``,
    whose direction is given in the tangent space of the primitive.
    """
    material = prim.get("material")
    if material is None:
        return None
    entry = doc.get("materials", [])[material]
    extensions = entry.get("extensions") if isinstance(entry.get("extensions"), dict) else {}
    clearcoat = extensions.get("KHR_materials_clearcoat")
    info = entry.get("normalTexture")
    if not isinstance(info, dict) and isinstance(clearcoat, dict):
        info = clearcoat.get("clearcoatNormalTexture")
    if not isinstance(info, dict):
        return (0, None) if isinstance(extensions.get("KHR_materials_anisotropy"), dict) else None
    transform = (info.get("extensions") or {}).get("KHR_texture_transform")
    texcoord = info.get("texCoord", 0)
    if isinstance(transform, dict) and "texCoord" in transform:
        texcoord = transform["texCoord"]
    if isinstance(texcoord, bool) or not isinstance(texcoord, int) or texcoord < 0:
        texcoord = 0
    return texcoord, transform if isinstance(transform, dict) else None


def _cofactor(linear: np.ndarray) -> np.ndarray:
    """The normal matrix without an inverse: the cofactor of the linear part (works for scale 0)."""
    a, b, c = linear[:, 0], linear[:, 1], linear[:, 2]
    return np.stack([np.cross(b, c), np.cross(c, a), np.cross(a, b)], axis=1)


def _unit(v: np.ndarray) -> np.ndarray:
    length = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(length > 0, v / np.where(length > 0, length, 1.0), 0.0)


def read_triangles(path: str | os.PathLike) -> list[GltfPrimitive]:
    """Every triangle primitive of a glTF file's default scene, in world space.

    The one flattener of envtool (``check`` and ``preview`` read glTF through it).
    Nodes are visited depth first; a node's world matrix is applied to
    ``POSITION``, its cofactor matrix (the inverse transpose up to scale, defined
    for a zero scale too) to ``NORMAL``, its linear part to ``TANGENT`` ``xyz``; a
    mirroring matrix reverses the winding back to counter-clockwise. Primitives with
    another ``mode`` than triangles (4) are skipped.

    Raises
    ------
    MeshIOError
        One line for every malformed input.
    """
    document = read_document(path)
    doc = document.json
    out: list[GltfPrimitive] = []
    for node_index, world in scene_nodes(document):
        node = doc["nodes"][node_index]
        if "mesh" not in node:
            continue
        linear = world[:3, :3]
        identity = np.array_equal(world, np.eye(4))
        for p, prim in enumerate(doc["meshes"][node["mesh"]].get("primitives", [])):
            if prim.get("mode", 4) != 4 or "POSITION" not in prim["attributes"]:
                continue
            check_attributes(document, prim, f"meshes[{node['mesh']}].primitives[{p}]")
            attrs = {}
            for name, index in prim["attributes"].items():
                if name in ("POSITION", "NORMAL", "TANGENT") or name.startswith("TEXCOORD_"):
                    attrs[name] = accessor_values(document, index)
            faces = triangle_indices(document, prim, len(attrs["POSITION"]))
            if not identity:
                attrs["POSITION"] = attrs["POSITION"] @ linear.T + world[:3, 3]
                if "NORMAL" in attrs:
                    sign = -1.0 if np.linalg.det(linear) < 0 else 1.0
                    attrs["NORMAL"] = _unit(sign * attrs["NORMAL"] @ _cofactor(linear).T)
                if "TANGENT" in attrs and attrs["TANGENT"].shape[1] == 4:
                    t = _unit(attrs["TANGENT"][:, :3] @ linear.T)
                    attrs["TANGENT"] = np.concatenate([t, attrs["TANGENT"][:, 3:]], axis=1)
                if np.linalg.det(linear) < 0:
                    faces = faces[:, ::-1].copy()
            mapped = normal_texture_uv(doc, prim) is not None
            out.append(GltfPrimitive(attrs, faces, "material" in prim, node["mesh"], p, mapped))
    return out
