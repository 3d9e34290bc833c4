"""Which primitives of a glTF document need TANGENT, and the edit of one primitive.

A primitive needs tangents when its material has a ``normalTexture`` (glTF 2.0,
section 3.9.3): they are computed from the UV set that texture reads
(``texCoord``, or the ``texCoord`` of its ``KHR_texture_transform``), with the
texture transform applied, since the tangent follows the direction of increasing
``u`` in texture space. Vertices are split only where the tangent frame differs;
every other attribute is copied, as stored, to every new vertex, so each face
corner keeps its value.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from envtool.core._shared.arrays import fix_nonfinite
from envtool.core.tangents.mesh import split_corners, tangent32, unit32
from envtool.core.tangents.mikktspace import vertex_tangents
from envtool.errors import InvalidInputError
from envtool.io.gltf.accessors import accessor_raw, accessor_values, add_accessor
from envtool.io.gltf.document import GltfDocument
from envtool.io.gltf.flatten import check_attributes, normal_texture_uv, triangle_indices

__all__ = ["PrimitiveOutcome", "normal_texture_uv", "edit_primitive"]

_VERTEX_TARGET = 34962
_INDEX_TARGET = 34963


@dataclass
class PrimitiveOutcome:
    """What happened to one primitive (one row of the report)."""

    mesh: int
    primitive: int
    status: str  # "added", "recomputed", "kept", "skipped", "untouched"
    reason: str = ""
    texcoord: int | None = None
    triangles: int = 0
    vertices_in: int = 0
    vertices_out: int = 0
    changed_corners: int | None = None
    morph_targets: int = 0
    notes: list = field(default_factory=list)

    def as_dict(self) -> dict:
        return {
            "mesh": self.mesh,
            "primitive": self.primitive,
            "status": self.status,
            "reason": self.reason,
            "texcoord": self.texcoord,
            "triangles": self.triangles,
            "vertices_in": self.vertices_in,
            "vertices_out": self.vertices_out,
            "changed_corners": self.changed_corners,
            "morph_targets": self.morph_targets,
            "notes": list(self.notes),
        }


def apply_texture_transform(uv: np.ndarray, transform: dict | None) -> np.ndarray:
    """UVs through ``KHR_texture_transform``: ``T(offset) R(rotation) S(scale) uv``."""
    if not transform:
        return uv
    offset = np.asarray(transform.get("offset", [0.0, 0.0]), dtype=np.float64).reshape(2)
    rotation = float(transform.get("rotation", 0.0))
    scale = np.asarray(transform.get("scale", [1.0, 1.0]), dtype=np.float64).reshape(2)
    c, s = np.cos(rotation), np.sin(rotation)
    # the extension's matrix: [[c, s], [-s, c]] applied to the scaled uv, then offset
    scaled = uv * scale
    u = c * scaled[:, 0] + s * scaled[:, 1]
    v = -s * scaled[:, 0] + c * scaled[:, 1]
    return np.stack([u, v], axis=1) + offset


def _finite(document, values, what, where, fix):
    if np.isfinite(values).all():
        return values, 0
    bad = int(values.size - np.count_nonzero(np.isfinite(values)))
    if not fix:
        raise InvalidInputError(
            f"{where}: {bad} non-finite {what} value(s) (NaN or infinity); fix the input or "
            "pass --fix-nonfinite",
            path=str(document.path),
        )
    return fix_nonfinite(values), bad


def edit_primitive(
    document: GltfDocument,
    mesh: int,
    index: int,
    *,
    texcoord: int,
    transform: dict | None,
    method: str,
    fix_nonfinite_values: bool,
) -> PrimitiveOutcome:
    """Compute TANGENT of ``meshes[mesh].primitives[index]`` and write it into ``document``."""
    doc = document.json
    prim = doc["meshes"][mesh]["primitives"][index]
    attributes = prim["attributes"]
    where = f"meshes[{mesh}].primitives[{index}]"
    outcome = PrimitiveOutcome(mesh, index, "added", texcoord=texcoord)
    uv_name = f"TEXCOORD_{texcoord}"
    for needed, why in (
        ("POSITION", "it has no POSITION"),
        ("NORMAL", "it has no NORMAL (tangents need normals; add them first)"),
        (uv_name, f"it has no {uv_name}, the UV set its normal texture reads"),
    ):
        if needed not in attributes:
            outcome.status, outcome.reason = "skipped", why
            return outcome
    check_attributes(document, prim, where, replaced=("TANGENT",))
    positions = accessor_values(document, attributes["POSITION"])
    n_vertices = len(positions)
    faces = triangle_indices(document, prim, n_vertices)
    outcome.triangles, outcome.vertices_in = len(faces), n_vertices
    if len(faces) == 0:
        outcome.status, outcome.reason = "skipped", "it has no triangles"
        return outcome
    normals = accessor_values(document, attributes["NORMAL"])
    uvs = accessor_values(document, attributes[uv_name])
    if positions.shape[1] != 3 or normals.shape[1] != 3 or uvs.shape[1] != 2:
        raise document.fail(f"{where}: POSITION, NORMAL or {uv_name} has the wrong type")
    fixed = {}
    for name, values in (("POSITION", positions), ("NORMAL", normals), (uv_name, uvs)):
        values, bad = _finite(document, values, name, where, fix_nonfinite_values)
        if bad:
            fixed[name] = values
            outcome.notes.append(f"{bad} non-finite {name} value(s) replaced")
    if "NORMAL" in fixed:  # a replaced normal must still be a unit vector
        length = np.linalg.norm(fixed["NORMAL"], axis=1, keepdims=True)
        fixed["NORMAL"] = np.where(
            length > 0, fixed["NORMAL"] / np.where(length > 0, length, 1), [[0, 0, 1.0]]
        )
    positions = fixed.get("POSITION", positions)
    normals = fixed.get("NORMAL", normals)
    uvs = fixed.get(uv_name, uvs)
    uv_up = apply_texture_transform(uvs, transform)
    uv_up = np.stack([uv_up[:, 0], 1.0 - uv_up[:, 1]], axis=1)  # glTF v down -> v up
    result = vertex_tangents(positions, normals, uv_up, faces, method=method)
    outcome.notes.extend(result.report.problems())
    corner_tangents = tangent32(result.tangents)
    corner_vertex = faces.reshape(-1)

    old = attributes.get("TANGENT")
    if old is not None:
        outcome.status = "recomputed"
        before = accessor_values(document, old)
        if before.shape == (n_vertices, 4):
            before = before[corner_vertex]
            cos = np.einsum("ij,ij->i", unit32(before[:, :3]), corner_tangents[:, :3])
            turned = cos < np.cos(np.radians(1.0))
            flipped = np.sign(before[:, 3]) != corner_tangents[:, 3]
            outcome.changed_corners = int(np.count_nonzero(turned | flipped))
        else:
            outcome.notes.append("the old TANGENT was not VEC4 of one per vertex; replaced")
            outcome.changed_corners = len(corner_vertex)

    # where every corner of a vertex got the same tangent nothing is split and the
    # primitive keeps its accessors (vertices no triangle uses get the +x default)
    vertex_tangent = np.tile(np.array([1, 0, 0, 1], np.float32), (n_vertices, 1))
    vertex_tangent[corner_vertex] = corner_tangents
    unchanged_layout = np.array_equal(vertex_tangent[corner_vertex], corner_tangents)
    if unchanged_layout:
        source, new_corner_vertex = np.arange(n_vertices), corner_vertex
    else:
        first, new_faces = split_corners(corner_vertex[:, None], corner_tangents)
        source, vertex_tangent = corner_vertex[first], corner_tangents[first]
        new_corner_vertex = new_faces.reshape(-1)
    if unchanged_layout:
        for name, values in fixed.items():
            attributes[name] = _replace(document, attributes[name], values, name)
    else:
        for name in sorted(attributes):
            if name == "TANGENT":
                continue
            acc = attributes[name]
            raw = (
                fixed[name][source].astype(accessor_raw(document, acc).dtype)
                if name in fixed
                else None
            )
            if raw is None:
                raw = accessor_raw(document, acc)[source]
            attributes[name] = add_accessor(
                document,
                raw,
                template=doc["accessors"][acc],
                target=_VERTEX_TARGET,
                bounds=name == "POSITION",
            )
        index_type = np.uint16 if len(source) < 65535 else np.uint32
        prim["indices"] = add_accessor(
            document, new_corner_vertex.astype(index_type), target=_INDEX_TARGET
        )
    attributes["TANGENT"] = add_accessor(document, vertex_tangent, target=_VERTEX_TARGET)
    outcome.vertices_out = len(source)
    outcome.morph_targets = _morph_targets(
        document,
        prim,
        source,
        new_corner_vertex,
        positions,
        normals,
        uv_up,
        faces,
        vertex_tangent,
        method,
        keep_layout=unchanged_layout,
    )
    return outcome


def _replace(document, acc, values, name):
    raw = values.astype(accessor_raw(document, acc).dtype)
    return add_accessor(
        document,
        raw,
        template=document.json["accessors"][acc],
        target=_VERTEX_TARGET,
        bounds=name == "POSITION",
    )


def _morph_targets(
    document,
    prim,
    source,
    corner_vertex,
    positions,
    normals,
    uv_up,
    faces,
    tangents,
    method,
    *,
    keep_layout,
) -> int:
    """Split every morph target's deltas like the base, and give each a TANGENT delta.

    The TANGENT delta of a target is ``T(morphed) - T(base)`` per vertex, ``T(morphed)``
    computed by the same method on the morphed positions and normals with the same UVs
    (glTF 2.0, section 3.7.2.2: targets hold displacements of POSITION, NORMAL, TANGENT).
    """
    targets = prim.get("targets") or []
    for target in targets:
        moved_p = positions
        moved_n = normals
        if "POSITION" in target:
            moved_p = positions + np.nan_to_num(accessor_values(document, target["POSITION"]))
        if "NORMAL" in target:
            moved_n = normals + np.nan_to_num(accessor_values(document, target["NORMAL"]))
        if not keep_layout:
            for name in sorted(target):
                if name == "TANGENT":
                    continue
                acc = target[name]
                target[name] = add_accessor(
                    document,
                    accessor_raw(document, acc)[source],
                    template=document.json["accessors"][acc],
                    target=_VERTEX_TARGET,
                    bounds=name == "POSITION",
                )
        if "POSITION" in target or "NORMAL" in target:
            moved = vertex_tangents(moved_p, moved_n, uv_up, faces, method=method)
            morphed = tangents.copy()  # vertices no triangle uses: no change
            morphed[corner_vertex] = tangent32(moved.tangents)
            delta = morphed[:, :3] - tangents[:, :3]
            target["TANGENT"] = add_accessor(
                document, delta.astype(np.float32), target=_VERTEX_TARGET
            )
        elif "TANGENT" in target:
            del target["TANGENT"]
    return len(targets)
