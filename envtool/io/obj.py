"""Plain Wavefront OBJ triangle meshes read in numpy, without importing trimesh.

``import trimesh`` takes 0.6 s (it imports scipy.spatial and scipy.special),
more than a preview spends rendering a 20,000-triangle mesh. Most OBJ files a
pipeline meets are plain: ``v``, ``vt`` and ``vn`` records, triangles that all
reference the same attributes, at most one material. :func:`read_plain_obj`
reads those and gives what trimesh's OBJ loader gives for them (the triangles
in file order, one vertex per distinct ``v/vt/vn`` triple, ``vt`` with ``v``
up as the file has it); for anything else it returns None and
:mod:`envtool.io.meshes` hands the file to trimesh.

The vertices are the distinct ``(v, vt, vn)`` triples in increasing order of
``v``, then ``vt``, then ``vn``: trimesh's ``unmerge_faces`` sorts them by ``v``
too, leaving the order of triples that share a ``v`` to numpy's unstable
argsort. Every corner gets the same position, UV and normal either way.

References
----------
Wavefront Technologies, "Appendix B1. Object Files (.obj)", Advanced
Visualizer manual, version 3.0.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["read_plain_obj"]

#: records that carry nothing a triangle mesh needs here (grouping, smoothing,
#: the material library); ``usemtl`` is allowed once (trimesh groups by material)
_IGNORED = frozenset({"o", "g", "s", "mtllib"})


def read_plain_obj(path: str | os.PathLike):
    """Positions, faces, normals and UVs of a plain OBJ file, or None when it is not plain.

    Parameters
    ----------
    path : path

    Returns
    -------
    tuple ``(positions, faces, normals, uvs)`` or None
        ``positions`` ``(V, 3)`` float64, ``faces`` ``(F, 3)`` int64, ``normals``
        ``(V, 3)`` float64 or None (when the faces reference no ``vn``), ``uvs``
        ``(V, 2)`` float64 or None (no ``vt``). None: the file has polygons
        other than triangles, faces of mixed forms, negative (relative) or
        out-of-range indices, more than one material, line continuations,
        records other than ``v vt vn f o g s mtllib usemtl`` and comments, or
        numbers that do not parse: trimesh reads it instead.
    """
    with open(path, "rb") as handle:
        text = handle.read().decode("utf-8", errors="replace")
    if "\\\n" in text or "\\\r\n" in text:
        return None
    records: dict[str, list[str]] = {"v": [], "vt": [], "vn": [], "f": []}
    materials = set()
    for line in text.splitlines():
        stripped = line.strip()
        if not stripped or stripped[0] == "#":
            continue
        key, _, rest = stripped.partition(" ")
        bucket = records.get(key)
        if bucket is not None:
            bucket.append(rest)
        elif key == "usemtl":
            materials.add(rest.strip())
        elif key not in _IGNORED:
            return None
    if len(materials) > 1 or not records["f"] or not records["v"]:
        return None
    try:
        positions = _numbers(records["v"], 3)
        uv_table = _numbers(records["vt"], 2) if records["vt"] else None
        normal_table = _numbers(records["vn"], 3) if records["vn"] else None
        corners = _face_indices(records["f"])
    except ValueError:
        return None
    if corners is None:
        return None
    v, vt, vn = corners
    tables = (positions, uv_table, normal_table)
    for index, table in zip((v, vt, vn), tables, strict=True):
        if index is not None and (table is None or index.min() < 1 or index.max() > len(table)):
            return None
    columns = [c - 1 for c in (v, vt, vn) if c is not None]
    keys = np.stack([c.reshape(-1) for c in columns], axis=1)
    unique, inverse = np.unique(keys, axis=0, return_inverse=True)
    faces = inverse.reshape(-1, 3).astype(np.int64)
    picked = iter(unique.T)
    vertices = positions[next(picked)]
    uvs = uv_table[next(picked)] if vt is not None else None
    normals = normal_table[next(picked)] if vn is not None else None
    return vertices, faces, normals, uvs


def _numbers(lines: list[str], width: int) -> np.ndarray:
    """The first ``width`` numbers of every line, ``(len(lines), width)`` float64."""
    counts = {len(line.split()) for line in lines}
    if min(counts) < width:
        raise ValueError("a record has too few numbers")
    if len(counts) == 1:
        values = np.array(" ".join(lines).split(), dtype=np.float64)
        return values.reshape(len(lines), -1)[:, :width].copy()
    return np.array([line.split()[:width] for line in lines], dtype=np.float64)


def _face_indices(lines: list[str]):
    """``v``, ``vt``, ``vn`` index arrays ``(F, 3)`` (1-based; None where absent), or None.

    Every face must be a triangle of the same form (``v``, ``v/vt``, ``v//vn`` or
    ``v/vt/vn``).
    """
    first = lines[0].split()
    if len(first) != 3:
        return None
    form = first[0].count("/"), "//" in first[0]
    if form not in ((0, False), (1, False), (2, True), (2, False)):
        return None
    joined = " ".join(lines)
    tokens = joined.split()
    if len(tokens) != 3 * len(lines):
        return None  # a polygon other than a triangle
    slashes = joined.count("/")
    per_corner = form[0]
    if slashes != per_corner * len(tokens) or joined.count("//") != (len(tokens) if form[1] else 0):
        return None  # faces of mixed forms
    fields = np.array(joined.replace("//", " ").replace("/", " ").split(), dtype=np.int64)
    step = {(0, False): 1, (1, False): 2, (2, True): 2, (2, False): 3}[form]
    if fields.size != step * len(tokens):
        return None
    fields = fields.reshape(len(lines), 3, step)
    v = fields[..., 0]
    if form == (0, False):
        return v, None, None
    if form == (1, False):
        return v, fields[..., 1], None
    if form == (2, True):
        return v, None, fields[..., 1]
    return v, fields[..., 1], fields[..., 2]
