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

:mod:`envtool.io.gltf.from_mesh` parses OBJ too, into a glTF document with its
materials (n-gons, relative indices, ``.mtl``) for ``envtool tangents``; this
module gives :func:`envtool.io.meshes.load_mesh` trimesh's reading of plain files.
"""

from __future__ import annotations

import os
import re
import warnings

import numpy as np

__all__ = ["read_plain_obj"]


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

    Notes
    -----
    Whole-text regular expressions and ``np.fromstring`` (C loops, as trimesh's
    loader uses): the records are found by their ``"\\nkey "`` prefixes and
    parsed with sentinel values between lines and corners that prove every line
    has the same fields, so nothing loops over lines in Python. Tabs and runs
    of blanks count as one space; a line that starts with a blank is not
    plain.
    """
    with open(path, "rb") as handle:
        text = "\n" + handle.read().decode("utf-8", errors="replace") + "\n"
    if "\r" in text:
        text = text.replace("\r\n", "\n").replace("\r", "\n")
    if "\t" in text or "  " in text or " \n" in text:
        text = _BLANKS.sub(" ", text).replace(" \n", "\n")  # single spaces between fields
    if "\\\n" in text or _OTHER_LINE.search(text):
        return None  # a continuation, another record, a line that starts with a space
    if len(set(_record(text, "usemtl"))) > 1:
        return None  # trimesh splits the mesh by material
    found_positions = _record(text, "v")
    if not found_positions:
        return None
    try:
        positions = _numbers(found_positions, 3)
        found_uvs, found_normals = _record(text, "vt"), _record(text, "vn")
        uv_table = _numbers(found_uvs, 2) if found_uvs else None
        normal_table = _numbers(found_normals, 3) if found_normals else None
        faces_text = _record(text, "f")
        corners = _face_indices(faces_text) if faces_text else None
    except ValueError:
        return None
    if corners is None:
        return None
    tables = (positions, uv_table, normal_table)
    for index, table in zip(corners, tables, strict=True):
        if index is not None and (table is None or index.max() > len(table)):
            return None
    inverse, unique = _distinct_corners(
        [(c - 1, len(t)) for c, t in zip(corners, tables, strict=True) if c is not None]
    )
    faces = inverse.reshape(-1, 3)
    picked = iter(unique)
    vertices = positions[next(picked)]
    uvs = uv_table[next(picked)] if corners[1] is not None else None
    normals = normal_table[next(picked)] if corners[2] is not None else None
    return vertices, faces, normals, uvs


#: a line that is none of the records read here (``o g s mtllib`` carry nothing
#: a triangle mesh needs; ``usemtl`` may name one material), a comment or blank
_OTHER_LINE = re.compile(r"\n(?!(?:v|vt|vn|f|o|g|s|mtllib|usemtl) |#|\n|\Z)")

_BLANKS = re.compile(r"[ \t]+")

#: key -> the pattern of the rest of its lines
_RECORD_PATTERNS = {
    key: re.compile(rf"\n{key} ([^\n]*)") for key in ("v", "vt", "vn", "f", "usemtl")
}


def _record(text: str, key: str) -> list[str]:
    """The rest of every ``key`` line, in file order."""
    return _RECORD_PATTERNS[key].findall(text)


#: between the lines of numbers: a value no finite number parses to
_LINE_END = "1e999"


def _parse(joined: str, dtype) -> np.ndarray:
    """The numbers of ``joined`` (single spaces) by ``np.fromstring``; ValueError if one fails."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "string could not be read to its end"
        values = np.fromstring(joined, dtype=dtype, sep=" ")
    expected = joined.count(" ") + 1
    if values.size != expected:
        raise ValueError("a number does not parse")
    return values


def _numbers(lines: list[str], width: int) -> np.ndarray:
    """The first ``width`` numbers of every line, ``(len(lines), width)`` float64."""
    values = _parse(f" {_LINE_END} ".join(lines) + f" {_LINE_END}", np.float64)
    ends = np.isinf(values)
    per_line = values.size // len(lines)
    if values.size == per_line * len(lines) and per_line > width:
        table = values.reshape(len(lines), per_line)
        if ends[per_line - 1 :: per_line].all() and np.count_nonzero(ends) == len(lines):
            return table[:, :width].copy()
    rows = [line.split()[:width] for line in lines]  # lines of different lengths, or inf
    if min(len(row) for row in rows) < width:
        raise ValueError("a record has too few numbers")
    return np.array(rows, dtype=np.float64)


#: corner forms: (slashes, "//" in it) -> fields per corner
_CORNER_FIELDS = {(0, False): 1, (1, False): 2, (2, True): 2, (2, False): 3}


def _face_indices(lines: list[str]):
    """``v``, ``vt``, ``vn`` index arrays ``(F, 3)`` (1-based; None where absent), or None.

    Every face must be a triangle whose corners all have the form of the first
    (``v``, ``v/vt``, ``v//vn`` or ``v/vt/vn``) with positive indices: parsed with
    -2 between corners and -1 at each line's end, the numbers must fall into
    rows ``i i i -2 i i i -2 i i i -1`` exactly.
    """
    first = lines[0].split(" ")[0]
    form = first.count("/"), "//" in first
    step = _CORNER_FIELDS.get(form)
    body = "\n".join(lines)
    if step is None or "-" in body:
        return None
    body = body.replace(" ", " -2 ").replace("\n", " -1 ")
    body = body.replace("//", " ") if form[1] else body
    values = _parse(body.replace("/", " ") + " -1", np.int64)
    row = 3 * step + 3
    if values.size != row * len(lines):
        return None
    table = values.reshape(len(lines), row)
    separators = [step, 2 * step + 1, row - 1]
    fields = np.delete(table, separators, axis=1)
    if not (table[:, separators] == (-2, -2, -1)).all() or fields.min() < 1:
        return None  # a corner of another form, a quad, a negative index
    fields = fields.reshape(len(lines), 3, step)
    v = fields[..., 0]
    if form == (0, False):
        return v, None, None
    if form == (1, False):
        return v, fields[..., 1], None
    if form == (2, True):
        return v, None, fields[..., 1]
    return v, fields[..., 1], fields[..., 2]


def _distinct_corners(columns):
    """Faces over the distinct index tuples, and the tuples, in lexicographic order.

    ``columns``: ``(indices, table length)`` per attribute. Returns the inverse
    (one vertex per corner, ``int64``) and one index array per attribute.
    """
    key = np.zeros(columns[0][0].size, dtype=np.int64)
    capacity = 1
    for _, length in columns:
        capacity *= length
    if capacity < 2**62:  # one mixed-radix int64 key keeps the lexicographic order
        for indices, length in columns:
            key = key * np.int64(length) + indices.reshape(-1)
        distinct, inverse = np.unique(key, return_inverse=True)
        parts = []
        for _, length in reversed(columns):
            parts.append(distinct % length)
            distinct = distinct // length
        return inverse.reshape(-1).astype(np.int64), parts[::-1]
    stacked = np.stack([indices.reshape(-1) for indices, _ in columns], axis=1)
    distinct, inverse = np.unique(stacked, axis=0, return_inverse=True)
    return inverse.reshape(-1).astype(np.int64), list(distinct.T)
